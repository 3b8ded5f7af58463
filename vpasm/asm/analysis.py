"""Static facts about a program: which registers it reads and writes, and which instructions and
components a given set of outputs actually depends on (liveness over components).

The executors use `live_masks` to compute only what the requested outputs need.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from .ir import Instruction, Program, RegFile
from .isa import COMPONENTS, OUTPUT_NAMES

# For each opcode whose destination components depend on different source components, the
# source slots (per source) each destination component needs; the others are componentwise
# (component i needs slot i of every source) or replicated scalars (every live component
# needs every slot the instruction reads).
_SPECIAL: dict[str, dict[int, tuple[tuple[int, ...], ...]]] = {
    # §2.14.1.10.10 DST: (1, t.y*u.y, t.z, u.w)
    "DST": {0: ((), ()), 1: ((1,), (1,)), 2: ((2,), ()), 3: ((), (3,))},
    # §2.14.1.10.17 LIT: (1, x, pow, 1)
    "LIT": {0: ((),), 1: ((0,),), 2: ((0, 1, 3),), 3: ((),)},
}
_REPLICATED = {"DP3": ((0, 1, 2), (0, 1, 2)), "DP4": ((0, 1, 2, 3), (0, 1, 2, 3)),
               "DPH": ((0, 1, 2), (0, 1, 2, 3))}
_SCALAR_VECTOR_RESULT = {"EXP", "LOG"}  # w is the constant 1.0; x, y, z need the scalar


def needed_slots(ins: Instruction, comps: Iterable[int]) -> list[set[int]]:
    """For the destination components ``comps``, the swizzle slots each source must supply."""
    comps = list(comps)
    out: list[set[int]] = [set() for _ in ins.srcs]
    info = ins.info
    if not comps:
        return out
    if ins.opcode in _SPECIAL:
        for c in comps:
            for k, slots in enumerate(_SPECIAL[ins.opcode][c]):
                out[k].update(slots)
    elif ins.opcode in _REPLICATED:
        for k, slots in enumerate(_REPLICATED[ins.opcode]):
            out[k].update(slots)
    elif info.scalar_source:
        if ins.opcode not in _SCALAR_VECTOR_RESULT or any(c != 3 for c in comps):
            out[0].add(0)  # a scalar operand replicates one component in all slots
    else:
        for k in range(len(ins.srcs)):
            out[k].update(comps)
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
