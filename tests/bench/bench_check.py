"""Benchmarks (pytest-benchmark) of checking long programs, each at 1 MB and 10 MB, so that the
two medians show the cost is linear in the length (issue 11): a text far over the instruction
limit (the 66.7 s / 2.4 GB case before), a non-ASCII text with many diagnostics (quadratic
before), a valid program of mostly comment lines, one of a repeated option, a syntax error at
the very end of a long program, and rendering a diagnostic on a 5 MB line. Run by ``make
bench``; never part of the unit test run (no timed assertions there)."""

from __future__ import annotations

from collections.abc import Callable

import pytest

import vpasm
from vpasm.asm.errors import render_all

MB = 1_000_000
SIZES = [1 * MB, 10 * MB]


def _repeat(head: str, body: str, tail: str, size: int) -> str:
    return head + body * max(1, (size - len(head) - len(tail)) // len(body)) + tail


def over_the_limit(size: int) -> str:
    return _repeat("!!VP1.0\n", "MOV o[HPOS], v[0];\n", "END\n", size)


def non_ascii_many_diagnostics(size: int) -> str:
    """128 instructions with two errors each, then comments in Cyrillic up to the size."""
    body = "MOV R12, c[96];  # регистр вне диапазона\n" * 128
    return _repeat("!!VP1.0\n" + body, "# комментарий: ещё одна строка текста\n",
                   "MOV o[HPOS], v[0];\nEND\n", size)


def comment_lines(size: int) -> str:
    return _repeat("!!VP1.0\n", "#\n", "MOV o[HPOS], v[0];\nEND\n", size)


def syntax_error_at_end(size: int) -> str:
    """100 instructions spread over the size by blank lines, END missing."""
    gap = "\n" * max(1, size // 100 - 20)
    return "!!VP1.0\n" + ("MOV o[HPOS], v[0];" + gap) * 100


def repeated_options(size: int) -> str:
    """A valid !!VP1.1 program of one option repeated (the grammar allows any number)."""
    return _repeat("!!VP1.1\n", "OPTION NV_position_invariant;\n", "MOV o[COL0], v[0];\nEND\n",
                   size)


CASES: dict[str, Callable[[int], str]] = {
    "over_the_limit": over_the_limit, "non_ascii_many_diagnostics": non_ascii_many_diagnostics,
    "comment_lines": comment_lines, "syntax_error_at_end": syntax_error_at_end,
    "repeated_options": repeated_options,
}


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s // MB}MB")
@pytest.mark.parametrize("case", sorted(CASES))
def test_check(benchmark, case: str, size: int) -> None:  # type: ignore[no-untyped-def]
    text = CASES[case](size)
    benchmark.extra_info.update(bytes=len(text.encode()))
    diagnostics = benchmark.pedantic(vpasm.check, (text,), rounds=5, iterations=1)
    assert bool(diagnostics) == (case not in ("comment_lines", "repeated_options"))


@pytest.mark.parametrize("size", [5 * MB])
def test_render_on_a_long_line(benchmark, size: int) -> None:  # type: ignore[no-untyped-def]
    text = "!!VP1.0 MOV o[HPOS], v[0];" + " " * size + "MOV R0, R1.q; END"
    diagnostics = vpasm.check(text)
    rendered = benchmark.pedantic(render_all, (diagnostics, text), rounds=5, iterations=1)
    assert len(rendered) < 1000
