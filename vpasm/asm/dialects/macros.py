"""Direct3D's macro instructions, each lowered to the VP1.x instructions it stands for.

The matrix macros expand as Microsoft's vs_1_1 reference shows them: ``m4x4 d, s, cN`` is four
DP4s of s with cN, cN+1, cN+2, cN+3 into d.x, d.y, d.z, d.w; m4x3 is three DP4s (d.xyz); m3x4,
m3x3 and m3x2 are four, three and two DP3s. The reference asks the destination mask to be the
one the macro writes (.xyzw, .xyz or .xy), no modifier on the matrix operand, and a destination
that is not the vector operand (d is written row by row while s is still read).

``frc d, s`` (d.y or d.xy only in vs_1_1) takes EXP's y, the fraction s - floor(s): one EXP for
d.y, and for d.x one more EXP into a scratch temporary and a MOV.

``exp`` and ``log`` are full precision (the reference asks at least 21 bits): NV_vertex_program's
refinement macros, EXP/LOG then a degree-7 polynomial, as `programs/exp_macro.vp` and
`programs/log_macro.vp` write them out. They need a scratch temporary and the polynomial's
constants: the highest-numbered temporary and constants the program never names, the constants
set through `Program.defines` as a driver would load them.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from ..ir import IDENTITY, DstReg, Instruction, RegFile, SrcReg
from ..isa import COMPONENTS, NUM_PARAMS, NUM_TEMPS
from .common import EXP_CONSTANTS, LOG_CONSTANTS

#: A d3d.Statement (not imported: d3d imports this module).
Statement = Any

#: name -> (dot product size, rows, the destination mask it writes).
MATRIX = {"m4x4": (4, 4, "xyzw"), "m4x3": (4, 3, "xyz"), "m3x4": (3, 4, "xyzw"),
          "m3x3": (3, 3, "xyz"), "m3x2": (3, 2, "xy")}
MACROS = frozenset(MATRIX) | {"exp", "log", "frc"}

Vec4 = tuple[float, float, float, float]


@dataclass
class Scratch:
    """The registers a macro may take: temporaries and constants the program never names."""

    free_temps: list[int]
    free_constants: list[int]
    relative: bool
    constants: dict[int, Vec4] = field(default_factory=dict)
    _groups: dict[str, tuple[int, ...]] = field(default_factory=dict)

    @classmethod
    def of(cls, statements: Iterable[Statement], defines: dict[int, Vec4]) -> Scratch:
        temps: set[int] = set()
        consts: set[int] = set(defines)
        relative = False
        for s in statements:
            for k, o in enumerate(s.operands):
                rows = MATRIX[s.op][1] if s.op in MATRIX and k == 2 else 1
                if o.file is RegFile.TEMP:
                    temps.update(range(o.index, o.index + rows))
                elif o.file is RegFile.PARAM and o.relative:
                    relative = True
                elif o.file is RegFile.PARAM:
                    consts.update(range(o.index, o.index + rows))
        return cls([t for t in reversed(range(NUM_TEMPS)) if t not in temps],
                   [c for c in reversed(range(NUM_PARAMS)) if c not in consts], relative)

    def temp(self) -> int | None:
        return self.free_temps[0] if self.free_temps else None

    def group(self, name: str, values: tuple[Vec4, ...]) -> tuple[int, ...] | None:
        """Constants holding ``values`` (taken once per program, shared by every use)."""
        if name not in self._groups:
            if len(self.free_constants) < len(values):
                return None
            taken = tuple(self.free_constants[: len(values)])
            del self.free_constants[: len(values)]
            for index, v in zip(taken, values, strict=True):
                self.constants[index] = v
            self._groups[name] = taken
        return self._groups[name]


def _rep(src: SrcReg, comp: int) -> SrcReg:
    return SrcReg(src.file, src.index, (comp,) * 4, src.negate, src.relative, src.span)


def _t(index: int, comp: str | None = None, mask: str = "xyzw") -> Any:
    if comp is not None:
        return SrcReg(RegFile.TEMP, index, (COMPONENTS.index(comp),) * 4)
    return DstReg(RegFile.TEMP, index, mask)


def _c(index: int, comp: str) -> SrcReg:
    return SrcReg(RegFile.PARAM, index, (COMPONENTS.index(comp),) * 4)


def expand(b: Any, s: Statement, dst: DstReg, scratch: Scratch) -> list[Instruction]:
    """The instructions statement ``s`` (a macro) stands for; problems go to ``b`` (the
    front end's builder) with their codes."""
    op = s.op
    if op in MATRIX:
        return _matrix(b, s, dst)
    if op == "frc":
        return _frc(b, s, dst, scratch)
    return _exp_log(b, s, dst, scratch)


def _matrix(b: Any, s: Statement, dst: DstReg) -> list[Instruction]:
    size, rows, mask = MATRIX[s.op]
    vec_op, mat_op = s.operands[1], s.operands[2]
    if dst.mask != mask:
        given = "no mask (.xyzw)" if dst.mask == "xyzw" else f".{dst.mask}"
        b.error("d3d-macro-mask", f"{s.op} writes .{mask}: give its destination that mask, "
                f"not {given}", s.operands[0].span)
    if mat_op.negate or mat_op.letters is not None:
        b.error("d3d-macro-matrix-modifier", f"{s.op}'s matrix operand takes no swizzle or "
                "negation: it names the first of its rows", mat_op.span)
    if (vec_op.file, vec_op.index) == (dst.file, dst.index) and dst.index >= 0:
        b.error("d3d-macro-overlap", f"{s.op}'s destination is its vector operand: the first "
                "row's result would be read by the next rows; write to another register",
                s.operands[0].span)
    if mat_op.file is RegFile.TEMP and dst.file is RegFile.TEMP and \
            mat_op.index <= dst.index < mat_op.index + rows:
        b.error("d3d-macro-overlap", f"{s.op}'s destination r{dst.index} is a row of its "
                "matrix", s.operands[0].span)
    limit = NUM_PARAMS if mat_op.file is RegFile.PARAM else NUM_TEMPS
    if mat_op.file in (RegFile.PARAM, RegFile.TEMP) and not mat_op.relative and \
            mat_op.index >= 0 and mat_op.index + rows > limit:
        b.error("d3d-macro-matrix-range", f"{s.op} reads {rows} rows from {mat_op.text}: "
                f"the last is past the end of its register file", mat_op.span)
        return []
    if mat_op.file not in (RegFile.PARAM, RegFile.TEMP, RegFile.ATTRIB):
        b.error("d3d-macro-matrix", f"{s.op}'s matrix is in constants or temporaries",
                mat_op.span)
        return []
    vec = b.src(vec_op, False, s.op)
    out = []
    for k in range(rows):
        row = SrcReg(mat_op.file, mat_op.index + k, IDENTITY, False, mat_op.relative,
                     mat_op.span)
        out.append(Instruction(f"DP{size}", DstReg(dst.file, dst.index, mask[k], dst.span),
                               (vec, row), s.span))
    return out


def _frc(b: Any, s: Statement, dst: DstReg, scratch: Scratch) -> list[Instruction]:
    if dst.mask not in ("y", "xy"):
        b.error("d3d-frc-mask", f"frc writes .y or .xy in vs_1_1, not .{dst.mask}",
                s.operands[0].span)
        return []
    src = b.src(s.operands[1], False, s.op)
    y = Instruction("EXP", DstReg(dst.file, dst.index, "y", dst.span), (_rep(src, src.swizzle[1]),),
                    s.span)
    if dst.mask == "y":
        return [y]
    t = scratch.temp()
    if t is None:
        b.error("d3d-macro-no-temp", "frc of .xy needs a temporary the program does not use; "
                "all twelve are used", s.span)
        return []
    return [Instruction("EXP", _t(t, mask="y"), (_rep(src, src.swizzle[0]),), s.span), y,
            Instruction("MOV", DstReg(dst.file, dst.index, "x", dst.span), (_t(t, "y"),),
                        s.span)]


def _exp_log(b: Any, s: Statement, dst: DstReg, scratch: Scratch) -> list[Instruction]:
    src = b.src(s.operands[1], True, s.op)
    t = scratch.temp()
    if t is None:
        if dst.file is RegFile.TEMP and dst.mask == "xyzw":
            t = dst.index  # the destination itself: it is written whole at the end
        else:
            b.error("d3d-macro-no-temp", f"{s.op} needs a temporary the program does not "
                    "use; all twelve are used", s.span)
            return []
    values = EXP_CONSTANTS if s.op == "exp" else LOG_CONSTANTS
    group = scratch.group(s.op, values)
    if group is None:
        b.error("d3d-macro-no-constant", f"{s.op} needs {len(values)} constants the program "
                "does not use for its polynomial; none are left", s.span)
        return []
    if scratch.relative:
        b.sink.warn("d3d-macro-constant", f"{s.op}'s polynomial is in "
                    + ", ".join(f"c{i}" for i in group) + "; the program also reads c[a0.x + "
                    "n], which could reach them", s.span)
    a, bb = group[0], group[1]
    first = "EXP" if s.op == "exp" else "LOG"
    out = [Instruction(first, _t(t), (src,), s.span)]
    if s.op == "log":  # the mantissa m in [1, 2): the polynomial is in m - 1
        out.append(Instruction("ADD", _t(t, mask="y"), (_t(t, "y"), SrcReg(
            RegFile.PARAM, group[2], (0, 0, 0, 0), True)), s.span))
    out.append(Instruction("MAD", _t(t, mask="w"), (_c(a, "w"), _t(t, "y"), _c(a, "z")),
                           s.span))
    for reg, comp in ((a, "y"), (a, "x"), (bb, "w"), (bb, "z"), (bb, "y"), (bb, "x")):
        out.append(Instruction("MAD", _t(t, mask="w"), (_t(t, "w"), _t(t, "y"), _c(reg, comp)),
                               s.span))
    if s.op == "exp":  # 2^x = 2^floor(x) / p(frac(x))
        out += [Instruction("RCP", _t(t, mask="w"), (_t(t, "w"),), s.span),
                Instruction("MUL", dst, (_t(t, "w"), _t(t, "x")), s.span)]
    else:  # log2(x) = exponent + (m - 1) p(m - 1)
        out.append(Instruction("MAD", dst, (_t(t, "w"), _t(t, "y"), _t(t, "x")), s.span))
    return out
