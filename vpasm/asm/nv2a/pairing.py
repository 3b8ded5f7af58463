"""Pairing: co-issue a MAC and an ILU operation in one slot, which vp20compiler never does.

Two instructions share a slot when moving one next to the other changes nothing any
instruction reads or writes, neither reads what the other writes (both read before either
writes), and the slot's rules hold (`slots.slot_problem`: one c[] and one v[] register, port C
shared with ADD and MAD, one o[]/c[] destination, a paired ILU operation's temporary is R1).

Because the paired ILU writes its temporary only to R1, an ILU result is first moved to R1 where
that is safe and lets it pair: the instruction writes R1 instead, and every reader of that
result reads R1, when nothing between them touches those components of R1 and R1's old value
is not read afterwards.

The method is greedy, in program order: for each unpaired instruction, the nearest later one it
can share a slot with. It keeps every instruction's arithmetic; the tests decode the paired
code and run it against the original, bit for bit under ``spec``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from functools import lru_cache

from ..analysis import needed_slots
from ..ir import DstReg, Instruction, Program, RegFile
from .layout import ILU_OPS, MAC_OPS
from .slots import Access, Slot, conflict, reads, slot_problem, writes


def rename_to_r1(body: Sequence[Instruction], i: int) -> list[Instruction] | None:
    """``body`` with instruction ``i``'s temporary result in R1 (and its readers reading R1),
    or None where that could change what the program computes."""
    ins = body[i]
    dst = ins.dst
    if dst.file is not RegFile.TEMP or dst.index == 1:
        return None
    t, mask = dst.index, set(dst.mask_indices)
    alive = set(mask)  # components of Rt still holding ins's result
    new = list(body)
    new[i] = replace(ins, dst=DstReg(RegFile.TEMP, 1, dst.mask, dst.span))
    last = i  # the last reader of the result
    for j in range(i + 1, len(body)):
        if not alive:
            break
        cur = body[j]
        srcs = list(cur.srcs)
        for k, (src, slots) in enumerate(zip(
                cur.srcs, needed_slots(cur, cur.dst.mask_indices), strict=True)):
            if src.file is not RegFile.TEMP or src.index != t or not slots:
                continue
            comps = {src.swizzle[s] for s in slots}
            if comps <= alive:
                srcs[k] = replace(src, index=1)
                last = j
            elif comps & alive:
                return None  # one operand reads components of two results
        if srcs != list(cur.srcs):
            new[j] = replace(cur, srcs=tuple(srcs))
        if cur.dst.file is RegFile.TEMP and cur.dst.index == t:
            alive -= set(cur.dst.mask_indices)
    r1 = {(RegFile.TEMP, 1, c) for c in mask}
    # Nothing may use those components of R1 while they hold the result ...
    if any((reads(x) | writes(x)) & r1 for x in body[i + 1:last + 1]):
        return None
    # ... and their old values must not be read afterwards (before being written again).
    pending = set(r1)
    for cur in body[last + 1:]:
        if reads(cur) & pending:
            return None
        pending -= writes(cur)
        if not pending:
            break
    return new


@lru_cache(maxsize=4096)
def _access(slot: Slot) -> tuple[frozenset[Access], frozenset[Access]]:
    r: frozenset[Access] = frozenset()
    w: frozenset[Access] = frozenset()
    for ins in slot.instructions:
        r, w = r | reads(ins), w | writes(ins)
    return r, w


def _independent(a: Slot, b: Slot) -> bool:
    """Whether the order of ``a`` and ``b`` can be swapped."""
    ar, aw = _access(a)
    br, bw = _access(b)
    return not (conflict(aw, br) or conflict(bw, ar) or aw & bw)


def _assignments(x: Instruction, y: Instruction) -> list[Slot]:
    """The ways ``x`` and ``y`` could share a slot (MOV runs on either unit). Two MOVs are put
    as nv2a-vsh puts them: the one writing R1, else the one writing o[], on the ILU."""
    if x.opcode == y.opcode == "MOV" and x.srcs == y.srcs:
        # One MOV with two destinations (a temporary and o[]/c[]) is the hardware's way to
        # write one value twice; nv2a-vsh reads two MOVs of one operand as that.
        return []
    out = []
    for mac, ilu in ((x, y), (y, x)):
        if mac.opcode in MAC_OPS and ilu.opcode in ILU_OPS:
            out.append(Slot(mac=mac, ilu=ilu))
    if x.opcode == y.opcode == "MOV":
        def ilu_rank(s: Slot) -> int:
            d = s.ilu.dst  # type: ignore[union-attr]
            return 0 if (d.file is RegFile.TEMP and d.index == 1) else (
                1 if d.file is not RegFile.TEMP else 2)
        out.sort(key=ilu_rank)
    return [s for s in out if slot_problem(s) is None]


def _merge(slots: list[Slot], e: int, f: int) -> bool:
    """Put singleton slots ``e`` < ``f`` into one slot if they can share it; whether it did."""
    (x,), (y,) = slots[e].instructions, slots[f].instructions
    if conflict(writes(x), reads(y)):
        return False  # y reads x's result: they cannot be read together
    choices = _assignments(x, y)
    if not choices:
        return False
    between = slots[e + 1:f]
    if all(_independent(slots[f], s) for s in between):
        slots[e] = choices[0]  # y moves up to x
        del slots[f]
        return True
    if all(_independent(slots[e], s) for s in between):
        slots[f] = choices[0]  # x moves down to y
        del slots[e]
        return True
    return False


def _can_pair(slots: list[Slot], k: int) -> bool:
    for other in range(len(slots)):
        if other == k:
            continue
        if _merge(list(slots), min(k, other), max(k, other)):
            return True
    return False


def pair_slots(program: Program) -> tuple[Slot, ...]:
    """The slots of a lowered ``program`` with MAC and ILU operations paired."""
    body = list(program.instructions)
    # ILU results to R1 where that is safe and lets the instruction pair.
    for i in range(len(body)):
        ins = body[i]
        if ins.opcode not in ILU_OPS or ins.dst.file is not RegFile.TEMP or ins.dst.index == 1:
            continue
        renamed = rename_to_r1(body, i)
        if renamed is not None and _can_pair([Slot(mac=x) if x.opcode in MAC_OPS else
                                              Slot(ilu=x) for x in renamed], i):
            body = renamed
    slots = [Slot(mac=x) if x.opcode in MAC_OPS else Slot(ilu=x) for x in body]
    a = 0
    while a < len(slots):
        merged = not slots[a].paired and any(
            not slots[b].paired and _merge(slots, a, b) for b in range(a + 1, len(slots)))
        if not merged:  # after a merge, look at position a again (its slot may be new)
            a += 1
    return tuple(slots)
