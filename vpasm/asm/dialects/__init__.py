"""The other texts the same vertex engine is programmed in, each read into vpasm's one IR
(so check, run, trace, crosscheck, encode and the page take them unchanged) and written back
out of it (`format_as`, ``vpasm fmt --to``):

* ``vs.1.0`` / ``vs.1.1`` (DirectX 8; DirectX 9 writes ``vs_1_1``) and the Xbox's ``xvs.1.1``
  and ``xvss.1.1``: `d3d`, with its macros in `macros` and its C preprocessor in `preprocess`;
* the nv2a-vsh text (abaire's nv2a-vsh assembler), marked by a first line ``// nv2a-vsh``:
  `nv2a_vsh`.

A text's dialect is named by its header (``!!VP1.0`` ..., ``vs.1.1`` ..., the nv2a-vsh marker)
or by the caller (``--dialect``); spec/ISA.md has a section for each.
"""

from __future__ import annotations

from ..errors import Diagnostic, InputError
from ..ir import Program
from ..isa import Version
from ..text import Positions
from . import d3d, nv2a_vsh
from .common import D3D_DIALECTS, DIALECTS, NV2A_VSH, VP
from .printers import TARGETS, format_as

__all__ = ["DIALECTS", "TARGETS", "detect", "dialect_name", "format_as", "load", "own_target"]

_VP_HEADERS = tuple(v.value for v in Version)


def detect(text: str) -> str | None:
    """The dialect a text's header names, or None when it names none."""
    if text.lstrip(" \t\r\n").startswith(_VP_HEADERS):
        return VP
    if nv2a_vsh.detect(text):  # its first line says so: the cheap test first
        return NV2A_VSH
    return d3d.detect(text)


def check_name(dialect: object) -> str:
    if not isinstance(dialect, str) or dialect not in DIALECTS:
        raise InputError(f"unknown dialect {dialect!r}; dialects are " + ", ".join(DIALECTS))
    return dialect


def load(text: str, filename: str, dialect: str, pos: Positions, comments: bool = True
         ) -> tuple[Program | None, list[Diagnostic]]:
    """Read ``text`` as ``dialect`` (not "vp": the VP1.x parser reads that); ``comments``
    as `parser.load`. The validator is run by the caller."""
    if dialect == NV2A_VSH:
        return nv2a_vsh.load(text, filename, pos, comments)
    assert dialect in D3D_DIALECTS
    # A D3D text names its version itself; --dialect only insists on it.
    return d3d.load(text, filename, pos, dialect, comments)


def dialect_name(program: Program) -> str:
    """What ``vpasm info`` calls the dialect a program was read from."""
    return {VP: program.version.value}.get(program.dialect, program.dialect)


def own_target(program: Program) -> str:
    """The `format_as` target of the dialect a program was read from."""
    return {VP: "vp", NV2A_VSH: "nv2a-vsh"}.get(program.dialect, "d3d")
