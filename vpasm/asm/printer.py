"""IR -> canonical program text (the disassembler), keeping the program's comments.

Canonical form: the header on its own line, one instruction per line as
``OPCODE dst, src, src;`` with a single space after the opcode and after each comma,
attribute registers by mnemonic where they have one, swizzles in their shortest form
(none for .xyzw, one letter for a replicated component), and END on the last line.
"""

from __future__ import annotations

import re

from .ir import Comment, DstReg, Instruction, Program, SrcReg
from .isa import COMPONENTS

_LINE_BREAK = re.compile(r"\r\n|\r|\n")


def format_src(src: SrcReg, scalar: bool) -> str:
    sign = "-" if src.negate else ""
    swz = src.swizzle
    if scalar or len(set(swz)) == 1:
        suffix = "." + COMPONENTS[swz[0]]
    elif swz == (0, 1, 2, 3):
        suffix = ""
    else:
        suffix = "." + "".join(COMPONENTS[i] for i in swz)
    return f"{sign}{src.register_text()}{suffix}"


def format_dst(dst: DstReg) -> str:
    text = dst.register_text()
    return text if dst.mask == "xyzw" else f"{text}.{dst.mask}"


def format_instruction(ins: Instruction) -> str:
    scalar = ins.info.scalar_source
    operands = [format_dst(ins.dst)] + [format_src(s, scalar) for s in ins.srcs]
    return f"{ins.opcode} {', '.join(operands)};"


def format_program(program: Program, comments: bool = True) -> str:
    """Canonical text of ``program``; with ``comments``, each comment is put back on the line
    of the instruction it followed, or on its own line before the next instruction."""
    pending = list(program.comments) if comments else []

    def take(before_line: int) -> list[Comment]:
        nonlocal pending
        taken = [c for c in pending if c.line < before_line]
        pending = [c for c in pending if c.line >= before_line]
        return taken

    def trailing(line: int) -> str:
        nonlocal pending
        same = [c for c in pending if c.line == line]
        pending = [c for c in pending if c.line != line]
        return "".join(f"  {c.text}" for c in same)

    header_line = 1
    lines = [program.version.value + trailing(header_line)]
    lines += [c.text for c in take(header_line + 1)]
    for option in program.options:
        lines.append(f"OPTION {option};")
    for ins in program.instructions:
        lines += [c.text for c in take(ins.span.line)]
        last = _last_line(program, ins)
        lines.append(format_instruction(ins) + trailing(last))
    end_line = program.end_span.line
    lines += [c.text for c in take(end_line)]
    lines.append("END" + trailing(end_line))
    lines += [c.text for c in pending]
    return "\n".join(lines) + "\n"


def _last_line(program: Program, ins: Instruction) -> int:
    """The line on which an instruction's ';' stands (an instruction may span lines)."""
    if ins.span.end < 0 or not program.source:
        return ins.span.line
    text = program.source.encode("utf-8")[: ins.span.end].decode("utf-8", "replace")
    return len(_LINE_BREAK.findall(text)) + 1
