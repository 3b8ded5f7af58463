"""Ancestry: the instructions, and which of their components, that an output component depends
on (what nv2a-debug's debugger calls ancestry tracing), for ``vpasm info --slice``.

No walk of its own: outputs are write-only, so narrowing every write of the wanted output
registers to the wanted components changes nothing any instruction reads, and liveness
(`analysis.live_masks`) of the narrowed program for those registers is the slice.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import replace

from .analysis import live_masks
from .errors import InputError
from .ir import Program, RegFile
from .isa import COMPONENTS, OUTPUT_INDEX
from .printer import format_instruction

_TARGET = re.compile(r"\s*(?:o\[\s*(\w+)\s*\]|(\w+))(?:\.([xyzw]{1,4}))?\s*")


def parse_target(text: str) -> tuple[int, str]:
    """``o[COL0].x``, ``COL0.xy`` or ``o[HPOS]`` -> (output index, components in xyzw order)."""
    m = _TARGET.fullmatch(text)
    if m is None or (m.group(1) or m.group(2)).upper() not in OUTPUT_INDEX:
        raise InputError(f"{text!r} is no output component; write o[NAME].xyzw with NAME one of "
                         + ", ".join(OUTPUT_INDEX))
    comps = m.group(3) or COMPONENTS
    return OUTPUT_INDEX[(m.group(1) or m.group(2)).upper()], "".join(
        c for c in COMPONENTS if c in comps)


def slice_masks(program: Program, targets: Mapping[int, str]) -> list[str]:
    """For each instruction, the components of its result that the ``targets`` (output index
    -> components) depend on ('' where none)."""
    narrowed = tuple(
        replace(i, dst=replace(i.dst, mask="".join(c for c in i.dst.mask
                                                   if c in targets[i.dst.index])))
        if i.dst.file is RegFile.OUTPUT and i.dst.index in targets else i
        for i in program.instructions)
    return live_masks(replace(program, instructions=narrowed), targets.keys())


def describe(program: Program, targets: Sequence[str]) -> list[str]:
    """One line per contributing instruction: where it is, what it is, which components."""
    if program.is_state_program:
        raise InputError("a vertex state program writes no o[] registers to slice")
    wanted: dict[int, str] = {}
    for text in targets:
        index, comps = parse_target(text)
        wanted[index] = "".join(c for c in COMPONENTS if c in wanted.get(index, "") + comps)
    masks = slice_masks(program, wanted)
    return [f"line {ins.span.line}: {format_instruction(ins)}  (.{mask})"
            for ins, mask in zip(program.instructions, masks, strict=True) if mask]
