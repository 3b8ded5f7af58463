"""NV2A microcode: VP1.x programs to the 128-bit slots of the Xbox's (and GeForce3's) vertex
engine and back. Pure Python.

* `encode` (program -> `Microcode`), with ``pair=True`` co-issuing MAC and ILU operations
  (`pairing`); `lower` rewrites VP1.1's SUB and ABS, which the NV2A lacks, exactly;
* `write` / `read`: the C include nxdk projects ``#include``, hex, binary;
* `decode` (words -> program), so that ``decode(encode(p)) == lower(p)``;
* `to_vsh`: the same slots as input for the nv2a-vsh assembler.

Register mapping (spec/ISA.md, "Microcode"): c[k] is hardware constant 96 + k, outputs by name,
attributes by the nxdk map (vp20compiler's) or by index.
"""

from __future__ import annotations

from .decode import decode
from .encode import Microcode, encode, encode_slot, plain_slots
from .formats import FORMATS, Listing, format_for, listing, read, write
from .layout import ATTRIBUTE_MAPS, CONSTANT_BASE, DEFAULT_ATTRIBUTES
from .slots import Slot, lower
from .vsh import to_vsh

__all__ = [
    "ATTRIBUTE_MAPS", "CONSTANT_BASE", "DEFAULT_ATTRIBUTES", "FORMATS", "Listing", "Microcode",
    "Slot", "decode", "encode", "encode_slot", "format_for", "listing", "lower", "plain_slots",
    "read", "to_vsh", "write",
]
