"""Static facts about a program: which registers it reads and writes, and which instructions and
components a given set of outputs actually depends on (liveness over components).

Which source components an instruction reads is not tabulated here: it is found by running the
instruction's own definition (`vpasm.asm.semantics`) under an arithmetic of dependencies. The
executors use `live_masks` to compute only what the requested outputs need.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from .ir import Instruction, Program, RegFile
from .isa import COMPONENTS, OPCODES, OUTPUT_NAMES
from .semantics import SEMANTICS, Arithmetic, Vec


class Dependencies(Arithmetic):
    """The instructions' arithmetic over dependencies: a value is the set of source components
    it is computed from, so running an instruction's definition (`SEMANTICS`) on one-element
    sets tells which source components each destination component reads."""

    def const(self, x: float) -> frozenset[Any]:
        return frozenset()

    def _union(self, *xs: frozenset[Any]) -> frozenset[Any]:
        return frozenset().union(*xs)

    add = mul = min = max = slt = sge = _union

    def _same(self, x: frozenset[Any]) -> frozenset[Any]:
        return x

    neg = abs = rcp = rcc = rsq = arl = _same

    def exp(self, x: frozenset[Any]) -> tuple[frozenset[Any], ...]:
        return (x, x, x)

    log = exp

    def lit(self, x: frozenset[Any], y: frozenset[Any], w: frozenset[Any]
            ) -> tuple[frozenset[Any], frozenset[Any]]:
        return x, x | y | w  # §2.14.1.10.17: destination.y = max(t.x, 0); .z needs all three


DEPENDENCIES = Dependencies()


@functools.cache
def _reads(opcode: str) -> tuple[tuple[frozenset[int], ...], ...]:
    """For each destination component of ``opcode``, the swizzle slots each source supplies."""
    nsrc = OPCODES[opcode].nsrc
    sources = [Vec(*(frozenset({(k, s)}) for s in range(4))) for k in range(nsrc)]
    result = SEMANTICS[opcode](DEPENDENCIES, *sources)
    comps = list(result) if isinstance(result, Vec) else [result] * 4
    return tuple(tuple(frozenset(s for j, s in deps if j == k) for k in range(nsrc))
                 for deps in comps)


def needed_slots(ins: Instruction, comps: Iterable[int]) -> list[set[int]]:
    """For the destination components ``comps``, the swizzle slots each source must supply."""
    out: list[set[int]] = [set() for _ in ins.srcs]
    table = _reads(ins.opcode)
    for c in comps:
        for k, slots in enumerate(table[c]):
            out[k].update(slots)
    return out


def live_masks(program: Program, outputs: Iterable[int] | None = None) -> list[str]:
    """For each instruction, the destination components that the wanted ``outputs`` (output
    register indices; None = every output the program writes) depend on, as a mask string in
    xyzw order; '' marks a dead instruction."""
    written = {i.dst.index for i in program.instructions if i.dst.file is RegFile.OUTPUT}
    wanted = set(written if outputs is None else outputs)
    live: set[tuple[RegFile, int, int]] = {(RegFile.OUTPUT, o, c) for o in wanted
                                           for c in range(4)}
    if program.is_state_program:
        live |= {(RegFile.PARAM, i.dst.index, c) for i in program.instructions
                 if i.dst.file is RegFile.PARAM for c in range(4)}
    masks: list[str] = []
    for ins in reversed(program.instructions):
        dst = ins.dst
        comps = [c for c in dst.mask_indices if (dst.file, dst.index, c) in live]
        if dst.file is RegFile.PARAM and program.is_state_program:
            # A state program's c[] writes are its result, and later reads may see them.
            comps = list(dst.mask_indices)
        masks.append("".join(COMPONENTS[c] for c in comps))
        if not comps:
            continue
        if dst.file in (RegFile.TEMP, RegFile.OUTPUT, RegFile.ADDRESS):
            for c in comps:
                live.discard((dst.file, dst.index, c))
        for src, slots in zip(ins.srcs, needed_slots(ins, comps), strict=True):
            if src.relative:
                live.add((RegFile.ADDRESS, 0, 0))
            if src.file in (RegFile.TEMP, RegFile.PARAM):
                live.update((src.file, src.index, src.swizzle[s]) for s in slots)
    masks.reverse()
    return masks


@dataclass(frozen=True)
class Usage:
    """What a program touches, for ``vpasm info`` and for the run front end."""

    temps_read: tuple[int, ...]
    temps_written: tuple[int, ...]
    attributes: tuple[int, ...]
    params: tuple[int, ...]
    relative: bool
    params_written: tuple[int, ...]
    outputs: dict[str, str]  # output name -> components written
    uses_address: bool


def usage(program: Program) -> Usage:
    temps_r: set[int] = set()
    temps_w: set[int] = set()
    attribs: set[int] = set()
    params: set[int] = set()
    params_w: set[int] = set()
    outputs: dict[int, set[str]] = {}
    relative = False
    address = False
    for ins in program.instructions:
        for src in ins.srcs:
            if src.file is RegFile.TEMP:
                temps_r.add(src.index)
            elif src.file is RegFile.ATTRIB:
                attribs.add(src.index)
            elif src.file is RegFile.PARAM and src.relative:
                relative = True
            elif src.file is RegFile.PARAM:
                params.add(src.index)
        d = ins.dst
        if d.file is RegFile.TEMP:
            temps_w.add(d.index)
        elif d.file is RegFile.OUTPUT:
            outputs.setdefault(d.index, set()).update(d.mask)
        elif d.file is RegFile.PARAM:
            params_w.add(d.index)
        elif d.file is RegFile.ADDRESS:
            address = True
    return Usage(
        tuple(sorted(temps_r)), tuple(sorted(temps_w)), tuple(sorted(attribs)),
        tuple(sorted(params)), relative, tuple(sorted(params_w)),
        {OUTPUT_NAMES[o]: "".join(c for c in COMPONENTS if c in m)
         for o, m in sorted(outputs.items())},
        address)


def reads_before_write(program: Program) -> list[tuple[int, int, str]]:
    """(instruction number, temp, component) where a temporary is read before any write: legal
    (it reads 0.0) but usually a mistake worth a note."""
    written: set[tuple[int, int]] = set()
    notes = []
    for n, ins in enumerate(program.instructions):
        for src, slots in zip(ins.srcs, needed_slots(ins, ins.dst.mask_indices), strict=True):
            if src.file is RegFile.TEMP:
                for s in sorted(slots):
                    comp = src.swizzle[s]
                    if (src.index, comp) not in written:
                        notes.append((n, src.index, COMPONENTS[comp]))
        if ins.dst.file is RegFile.TEMP:
            written.update((ins.dst.index, c) for c in ins.dst.mask_indices)
    return sorted(set(notes))
