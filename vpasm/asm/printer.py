"""IR -> canonical program text (the disassembler), keeping the program's comments.

Canonical form: the header on its own line, one instruction per line as
``OPCODE dst, src, src;`` with a single space after the opcode and after each comma,
attribute registers by mnemonic where they have one, swizzles in their shortest form
(none for .xyzw, one letter for a replicated component), and END on the last line.
"""

from __future__ import annotations

from .ir import DstReg, Instruction, Program, SrcReg
from .isa import COMPONENTS
from .text import to_bytes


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
    """Canonical text of ``program``. With ``comments``, a comment that ends a line of the
    program stays at the end of the line of the statement (header, option, instruction or END)
    that ends on that line, two spaces after it; every other comment gets a line of its own,
    before the statement it came before or inside of. A comment runs to the end of its line, so
    a line has at most one."""
    items = _items(program)
    before: list[list[str]] = [[] for _ in items]
    after: list[str] = []
    trailing: dict[int, str] = {}
    j = 0
    for c in program.comments if comments else ():
        while j < len(items) and items[j][1] < c.line:
            j += 1
        if j == len(items):
            after.append(c.text)
        elif items[j][1] == c.line:
            k = j
            while k + 1 < len(items) and items[k + 1][1] == c.line:
                k += 1
            trailing[k] = c.text
        else:
            before[j].append(c.text)
    lines: list[str] = []
    for n, (text, _) in enumerate(items):
        lines += before[n]
        lines.append(text + (f"  {trailing[n]}" if n in trailing else ""))
    lines += after
    return "\n".join(lines) + "\n"


def _items(program: Program) -> list[tuple[str, int]]:
    """The program's statements in order, each with the line it ends on."""
    header_line = 1
    option_line = program.option_lines[0] if program.option_lines else header_line
    items = [(program.version.value, header_line)]
    items += [(f"OPTION {option};", option_line) for option in program.options]
    ends = _last_lines(program)
    items += [(format_instruction(ins), end) for ins, end in zip(
        program.instructions, ends, strict=True)]
    items.append(("END", program.end_span.line))
    return items


def _last_lines(program: Program) -> list[int]:
    """The line on which each instruction's ';' stands (an instruction may span lines), in one
    pass over the program's bytes (spans hold byte offsets)."""
    data = to_bytes(program.source) if program.source else b""
    out = []
    line, prev = 1, 0
    for ins in program.instructions:
        end = ins.span.end - 1  # the ';'
        if end < prev or end > len(data) or not data:
            out.append(ins.span.line)
            continue
        # Breaks in [prev, end): "\r\n" counts once (§2.14.1.7 ends lines at either).
        line += (data.count(b"\n", prev, end) + data.count(b"\r", prev, end)
                 - data.count(b"\r\n", prev, min(end + 1, len(data))))
        prev = end
        out.append(line)
    return out
