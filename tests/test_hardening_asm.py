"""Issue 11, the assembler's half: every bad input to parse/check/format and to the check, fmt
and info commands is one clear error, positions are right for any text, checking is linear
(the parser reads a bounded amount of any text; the times are in tests/bench/bench_check.py),
and fmt -i writes what the path is. Each test is named after the item it pins."""

from __future__ import annotations

import errno
import io
import json
import os
import re
import stat
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

import vpasm
from vpasm._io import write_atomic
from vpasm.asm import parser
from vpasm.asm.text import Positions, to_bytes
from vpasm.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = sorted((ROOT / "programs").glob("*.vp"))
VALID = "!!VP1.0\nMOV o[HPOS], v[OPOS];\nEND\n"
LINE_BREAK = re.compile(r"\r\n|\r|\n")


def codes(source: str | bytes) -> list[str]:
    return [d.code for d in vpasm.check(source)]


def byte_offset(text: str, line: int, column: int) -> int:
    """The byte offset of 1-based line:column, computed the plain (quadratic) way."""
    starts = [0] + [m.end() for m in LINE_BREAK.finditer(text)]
    return len(to_bytes(text[: starts[line - 1] + column - 1]))


# ------------------------------------------------------------------------ the API's inputs

@pytest.mark.parametrize("call", [
    lambda: vpasm.parse(None), lambda: vpasm.check(123), lambda: vpasm.check(["!!VP1.0"]),
    lambda: vpasm.parse(1.5), lambda: vpasm.format(123), lambda: vpasm.format(None),
    lambda: vpasm.check(VALID, filename=3), lambda: vpasm.format(VALID, comments="no"),
], ids=["parse-None", "check-int", "check-list", "parse-float", "format-int", "format-None",
        "filename-int", "comments-str"])
def test_api_non_text_is_input_error(call) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(vpasm.InputError) as info:
        call()
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("kind", [bytes, bytearray, lambda b: memoryview(bytearray(b))])
def test_api_bytearray_and_memoryview_are_program_text(kind) -> None:  # type: ignore[no-untyped-def]
    assert vpasm.check(kind(VALID.encode())) == []
    bad = "!!VP1.0 # é\nMOV o[HPOS], R1.q;\nEND\n"
    assert vpasm.check(kind(bad.encode())) == vpasm.check(bad.encode())
    assert vpasm.parse(kind(VALID.encode())) == vpasm.parse(VALID)


def test_format_takes_bytes() -> None:
    text = "!!VP1.0 # hi\nMOV   o[HPOS],v[0];\nEND\n"
    assert vpasm.format(text.encode()) == vpasm.format(text) == vpasm.format(bytearray(
        text.encode()))
    with pytest.raises(vpasm.ProgramError):
        vpasm.format(b"!!VP1.0 END")


def test_bytes_that_are_not_utf8_survive_format() -> None:
    """A latin-1 comment byte comes back as itself (a PEP 383 escape in the str)."""
    data = b"!!VP1.0 # caf\xe9\nMOV o[HPOS], v[0];\nEND\n"
    text = vpasm.format(data)
    assert to_bytes(text) == b"!!VP1.0  # caf\xe9\nMOV o[HPOS], v[OPOS];\nEND\n"
    assert vpasm.parse(text) == vpasm.parse(data)


# ------------------------------------------------------------------------ numbers and characters

HUGE = "9" * 5000


@pytest.mark.parametrize(("operand", "code"), [
    (f"R{HUGE}", "temp-out-of-range"), (f"c[{HUGE}]", "param-out-of-range"),
    (f"c[A0.x+{HUGE}]", "offset-out-of-range"), (f"c[A0.x-{HUGE}]", "offset-out-of-range"),
    (f"v[{HUGE}]", "attribute-out-of-range"), (f"c[{'9' * 4301}]", "param-out-of-range"),
])
def test_numbers_past_the_int_digit_limit_are_diagnostics(operand: str, code: str) -> None:
    (d,) = vpasm.check(f"!!VP1.0 MOV o[HPOS], {operand}; END")
    assert d.code == code and d.column == 22
    assert len(d.message) < 160 and "digits" in d.message  # no 5000-digit message


def test_leading_zeros_keep_their_value() -> None:
    p = vpasm.parse(f"!!VP1.0 MOV o[HPOS], c[{'0' * 5000}5]; END")
    assert p.instructions[0].srcs[0].index == 5


def test_lone_surrogate_is_a_diagnostic() -> None:
    source = "!!VP1.0\nMOV o[HPOS], v[0]; # é \ud800\nEND\n"
    (d,) = vpasm.check(source)
    assert d.code == "bad-character" and "U+D800" in d.message
    assert (d.line, d.column) == (2, 24)
    assert d.offset == len(to_bytes(source[:source.index("\ud800")]))
    with pytest.raises(vpasm.ProgramError):
        vpasm.parse(source)


@pytest.mark.parametrize("digit", ["\u0660", "\uff10", "\u00b2", "\u09e6"])
@pytest.mark.parametrize("form", ["R{}", "c[{}]", "v[{}]", "c[A0.x+{}]", "o[{}]"])
def test_unicode_digits_are_not_register_numbers(digit: str, form: str) -> None:
    """Only ASCII digits make a register number: '٠' is not 0."""
    diagnostics = vpasm.check(f"!!VP1.0 MOV o[HPOS], v[0]; MOV o[COL0], {form.format(digit)}; "
                              "END")
    assert diagnostics and diagnostics[0].code in ("bad-character", "syntax-error")


# ------------------------------------------------------------------------ positions

def test_bytes_offsets_count_each_byte_once() -> None:
    text = "!!VP1.0 # ééé\nMOV o[HPOS], R1.q; END"
    for data in (text.encode("latin-1"), text.encode("utf-8")):
        (d,) = vpasm.check(data)
        assert d.offset == data.index(b"q") and (d.line, d.column) == (2, 17)
        assert d.offset < len(data)
    (d,) = vpasm.check(text)  # a str: offsets of its UTF-8 bytes
    assert d.offset == text.encode().index(b"q")


def test_no_hpos_write_is_at_the_byte_length() -> None:
    data = "!!VP1.0 # ééé\nMOV o[COL0], v[0];\nEND # ü\n".encode("latin-1")
    (d,) = vpasm.check(data)
    assert d.code == "no-hpos-write" and d.offset == len(data)


_TEXT = st.lists(st.sampled_from(["a", "#", " ", "\n", "\r", "\r\n", "é", "€", "😀", "\udce9",
                                  "\t"]), max_size=40).map("".join)


@given(_TEXT, st.data())
def test_positions_agree_with_the_plain_computation(text: str, data: st.DataObject) -> None:
    """Positions (blocks of 4 here, so block edges fall everywhere) against prefix arithmetic."""

    class Small(Positions):
        BLOCK = 4

    pos = Small(text)
    assert pos.length == len(to_bytes(text))
    i = data.draw(st.integers(0, len(text)))
    lines = LINE_BREAK.split(text[:i])
    if i < len(text) and text[i] == "\n" and i and text[i - 1] == "\r":
        lines = LINE_BREAK.split(text[:i - 1])  # inside "\r\n": the line the "\r" ends
        lines[-1] += "\r"
    assert pos.byte(i) == len(to_bytes(text[:i]))
    assert pos.line_column(i) == (len(lines), len(lines[-1]) + 1)
    points = sorted(data.draw(st.lists(st.integers(0, len(text)), max_size=5)))
    assert pos.lines_of(points) == [pos.line(p) for p in points]


@given(st.text(st.sampled_from(["é", " ", "\n", "\r", "#", "x", "\ud7ff"]), max_size=30))
def test_diagnostic_offsets_are_the_bytes_of_their_line_and_column(comment: str) -> None:
    text = "!!VP1.0 #" + comment.replace("\n", "\n#").replace("\r", "\r#") + \
        "\nMOV o[HPOS], R1.q;\nMOV R0, c[96];\nEND\n"
    for d in vpasm.check(text):
        assert d.offset == byte_offset(text, d.line, d.column)


# ------------------------------------------------------------------------ linear checking

def test_a_text_over_the_limit_is_parsed_only_to_the_limit(monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    """A 10 MB program: lark sees its first 129 instructions, the count is the whole text's
    (the bench times it; this pins that the work is bounded)."""
    seen: list[int] = []
    lark = parser._lark()
    real = lark.parse
    monkeypatch.setattr(lark, "parse", lambda text, *a, **k: seen.append(len(text)) or real(
        text, *a, **k))
    body = "MOV o[HPOS], v[0];  # ; not a statement\n" * 250_000
    diagnostics = vpasm.check("!!VP1.0\n" + body + "END\n")
    (d,) = diagnostics
    assert d.code == "too-many-instructions" and d.line == 130
    assert d.message.endswith("this one has 250000")
    assert seen == [len("!!VP1.0\n") + 129 * len("MOV o[HPOS], v[0];") + 128 * len(
        "  # ; not a statement\n") + len("END")]


def test_over_the_limit_with_options_counts_instructions_only() -> None:
    text = "!!VP1.1\nOPTION NV_position_invariant;\n" + "MOV o[COL0], v[0];\n" * 300 + "END\n"
    (d,) = vpasm.check(text)
    assert d.code == "too-many-instructions" and d.line == 2 + 125
    assert "at most 124 instructions; this one has 300" in d.message


@pytest.mark.parametrize("option", ["OPTIONNV_position_invariant;", "OPTION#c\nX;",
                                    "OPTIONX;"])
def test_over_the_limit_a_glued_option_is_no_instruction(option: str) -> None:
    """The count of instructions agrees with the lexer, which reads OPTION glued to a name as
    the keyword (this was an IndexError)."""
    for header in ("!!VP1.0", "!!VP1.1"):
        text = f"{header} {option}" + "MOV o[COL0], v[0]; MOV o[HPOS], v[0];" * 100 + "END"
        (d,) = [d for d in vpasm.check(text) if d.code == "too-many-instructions"]
        assert d.message.endswith("this one has 200")


def test_errors_before_the_limit_are_still_reported() -> None:
    text = "!!VP1.0\nMOV R12, c[96];\n" + "MOV o[HPOS], v[0];\n" * 1000 + "MOV R13, R0;\nEND\n"
    assert codes(text) == ["temp-out-of-range", "param-out-of-range", "too-many-instructions"]


def test_repeated_options_are_read_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """A !!VP1.1 text of many plain repeats of its option is valid, and lark reads one."""
    seen: list[str] = []
    lark = parser._lark()
    real = lark.parse
    monkeypatch.setattr(lark, "parse", lambda text, *a, **k: seen.append(text) or real(
        text, *a, **k))
    repeats = "OPTION NV_position_invariant;  # again\n" * 1000
    text = "!!VP1.1\n" + repeats + "MOV o[COL0], v[0];\nEND\n"
    assert vpasm.check(text) == []
    assert seen[-1].count("OPTION") == 1 and len(seen[-1]) == len(text)
    assert seen[-1].count("# again") == 1000  # comments stay where they were
    # What still has something to say is still said, where it stands.
    assert codes("!!VP1.1\n" + repeats + "OPTION NV_other;\nMOV o[COL0], v[0];\nEND\n") == [
        "unknown-option"]
    assert codes("!!VP1.1\n" + repeats + "MOV o[COL0], v[0];\nOPTION NV_position_invariant;"
                 "\nEND\n") == ["misplaced-option"]
    assert codes("!!VP1.0\n" + repeats + "MOV o[HPOS], v[0];\nEND\n") == [
        "option-not-allowed"] * 1000


def test_long_suffixes_stop_at_eight_letters() -> None:
    """The grammar bounds a suffix's tokens, so one statement cannot hold millions."""
    assert codes("!!VP1.0 MOV o[HPOS], v[0].x y z w x; END") == ["bad-swizzle"]
    (d,) = vpasm.check("!!VP1.0 MOV o[HPOS], v[0]" + ".x" + " y" * 100_000 + "; END")
    assert d.code == "syntax-error" and d.column == 27 + 2 * 8  # the ninth letter


def test_long_words_are_clipped_in_messages() -> None:
    for source in ["!!VP1.0 " + "X" * 100_000 + " o[HPOS], v[0]; END",
                   "!!VP1.0 MOV o[" + "Q" * 100_000 + "], v[0]; END",
                   "!!VP1.0 MOV o[HPOS], v[0]." + "q" * 100_000 + "; END",
                   "!!VP1.0 MOV o[HPOS], v[0]." + "x" * 100_000 + "; END"]:
        diagnostics = vpasm.check(source)
        assert diagnostics and all(len(d.message) < 200 for d in diagnostics), diagnostics


# ------------------------------------------------------------------------ the echo

def test_echo_of_a_long_line_is_a_window() -> None:
    text = "!!VP1.0 MOV o[HPOS], v[0];" + " " * 5_000_000 + "MOV R0, R1.q; END"
    (d,) = vpasm.check(text)
    _, line, caret = d.render(text, "long.vp").splitlines()
    assert len(line) <= 110 and line.startswith("    …")
    assert line[len(caret) - 1] == "q"


def test_echo_escapes_control_characters() -> None:
    text = "!!VP1.0\nMOV o[HPOS], v[0]; MOV R0, \x1b[31m\x07R1.q; # \x1b\x9b\u202e\nEND\n"
    rendered = "\n".join(d.render(text, "ctl\x1b.vp") for d in vpasm.check(text))
    assert not re.search(r"[\x00-\x09\x0b-\x1f\x7f-\x9f\u202e]", rendered), rendered
    assert "\\x1b" in rendered and "ctl\\x1b.vp" in rendered


def test_echo_caret_after_escapes_and_wide_characters() -> None:
    text = "!!VP1.0\nMOV o[HPOS], v[0]; MOV R0, R1.q; END # \x1b 漢字\n"
    line, caret = vpasm.check(text)[0].render(text).splitlines()[1:]
    assert line[len(caret) - 1] == "q"
    text = "!!VP1.0\nMOV o[HPOS], v[0]; # 漢字\n MOV R0, R1.q; END\n"
    line, caret = vpasm.check(text)[0].render(text).splitlines()[1:]
    assert line[len(caret) - 1] == "q"


@pytest.mark.parametrize(("suffix", "letter"), [(".yzkw", 2), (".y z k w", 4), (".kyzw", 0),
                                                (".yqzk", 1)])
def test_bad_swizzle_caret_points_at_the_letter(suffix: str, letter: int) -> None:
    """The caret is under the first letter that is no component (the lecture slide's
    R1.yzkw), not at the start of the suffix."""
    text = f"!!VP1.0 MUL R2, R0, R1{suffix}; MOV o[HPOS], v[0]; END"
    (d,) = vpasm.check(text)
    column = text.index(suffix) + 2 + letter
    assert d.code == "bad-component" and d.column == column
    assert repr(text[column - 1]) in d.message


# ------------------------------------------------------------------------ the printer

def test_shipped_programs_are_canonical(capsys: pytest.CaptureFixture[str]) -> None:
    for path in PROGRAMS:
        assert main(["fmt", "--check", str(path)]) == 0, capsys.readouterr().err


def test_comments_around_options_stay_in_place() -> None:
    text = ("!!VP1.1 # header\n# before the option\nOPTION NV_position_invariant; # opt\n"
            "# after it\nMOV o[COL0], v[0]; # mov\nEND\n")
    assert vpasm.format(text) == ("!!VP1.1  # header\n# before the option\n"
                                  "OPTION NV_position_invariant;  # opt\n# after it\n"
                                  "MOV o[COL0], v[OPOS];  # mov\nEND\n")


def test_a_comment_on_an_instruction_line_stays_with_the_instruction() -> None:
    text = "!!VP1.0\nMOV o[HPOS], # inside\n v[0]; # end\r\nEND"
    out = vpasm.format(text)
    assert out == "!!VP1.0\n# inside\nMOV o[HPOS], v[OPOS];  # end\nEND\n"
    assert vpasm.format(out) == out
    # On the header's line: the header is the statement that ends there.
    assert vpasm.format("!!VP1.0 MOV o[HPOS], # c\nv[0]; END") == (
        "!!VP1.0  # c\nMOV o[HPOS], v[OPOS];\nEND\n")


# ------------------------------------------------------------------------ write_atomic and fmt -i

MESSY = "!!VP1.0 # hi\nMOV   o[HPOS],v[0] ;\nEND\n"
CANONICAL = "!!VP1.0  # hi\nMOV o[HPOS], v[OPOS];\nEND\n"


def test_fmt_in_place_keeps_the_mode(tmp_path: Path) -> None:
    f = tmp_path / "p.vp"
    f.write_text(MESSY)
    f.chmod(0o600)
    assert main(["fmt", "-i", str(f)]) == 0
    assert f.read_text() == CANONICAL and stat.S_IMODE(f.stat().st_mode) == 0o600
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.vp"]


def test_fmt_in_place_writes_through_a_symlink(tmp_path: Path) -> None:
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "p.vp"
    target.write_text(MESSY)
    link = tmp_path / "link.vp"
    link.symlink_to(target)
    assert main(["fmt", "-i", str(link)]) == 0
    assert link.is_symlink() and target.read_text() == CANONICAL


def test_fmt_in_place_keeps_hard_links(tmp_path: Path) -> None:
    a, b = tmp_path / "a.vp", tmp_path / "b.vp"
    a.write_text(MESSY)
    os.link(a, b)
    assert main(["fmt", "-i", str(a)]) == 0
    assert b.read_text() == CANONICAL and a.stat().st_ino == b.stat().st_ino
    assert a.stat().st_nlink == 2


def test_write_atomic_new_file_mode_and_atomic_rename(tmp_path: Path) -> None:
    f = tmp_path / "new.bin"
    write_atomic(f, b"one")
    umask = os.umask(0)
    os.umask(umask)
    assert f.read_bytes() == b"one" and stat.S_IMODE(f.stat().st_mode) == 0o666 & ~umask
    inode = f.stat().st_ino
    write_atomic(f, b"two")  # a single link: replaced by a rename, a new inode
    assert f.read_bytes() == b"two" and f.stat().st_ino != inode


@pytest.mark.parametrize(("make", "message"), [
    (lambda d: (d / "target").mkdir() or d / "target", "it is a folder"),
    (lambda d: d / "missing" / "x.npz", "does not exist"),
    (lambda d: (d / "file").write_text("") or d / "file" / "x.npz", "is not a folder"),
])
def test_write_atomic_refuses_with_one_error_naming_the_path(tmp_path: Path, make, message
                                                              ) -> None:  # type: ignore[no-untyped-def]
    target = make(tmp_path)
    before = sorted(tmp_path.rglob("*"))
    with pytest.raises(vpasm.InputError) as info:
        write_atomic(target, b"data")
    assert str(target) in str(info.value) and message in str(info.value)
    assert sorted(tmp_path.rglob("*")) == before


@pytest.fixture
def unwritable_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A folder with one program in it where no new file can be made: by its mode (an ordinary
    user), else by the immutable attribute (root, where chattr works), else (root without
    CAP_LINUX_IMMUTABLE) by making mkstemp fail as the kernel would."""
    d = tmp_path / "ro"
    d.mkdir()
    (d / "p.vp").write_text(MESSY)

    def writable() -> bool:
        try:
            fd, probe = tempfile.mkstemp(dir=d)
        except OSError:
            return False
        os.close(fd)
        os.unlink(probe)
        return True

    d.chmod(0o555)
    immutable = False
    if writable() and _has_chattr():
        immutable = subprocess.run(["chattr", "+i", str(d)], capture_output=True,
                                   check=False).returncode == 0
    if writable():
        def refuse(*args: object, **kwargs: object) -> tuple[int, str]:
            raise PermissionError(errno.EACCES, "Permission denied")
        monkeypatch.setattr(tempfile, "mkstemp", refuse)
    yield d
    if immutable:
        subprocess.run(["chattr", "-i", str(d)], check=False)
    d.chmod(0o755)


def _has_chattr() -> bool:
    return any((Path(p) / "chattr").exists() for p in os.environ.get("PATH", "").split(":"))


def test_fmt_in_place_in_a_read_only_folder_is_one_line(unwritable_folder: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    target = unwritable_folder / "p.vp"
    assert main(["fmt", "-i", str(target)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"vpasm: error: cannot write {target}") and "\n" not in err
    assert target.read_text() == MESSY
    assert sorted(p.name for p in unwritable_folder.iterdir()) == ["p.vp"]


def test_write_atomic_in_a_read_only_folder(unwritable_folder: Path) -> None:
    with pytest.raises(vpasm.InputError, match=r"cannot write .*new\.npz"):
        write_atomic(unwritable_folder / "new.npz", b"x")
    assert sorted(p.name for p in unwritable_folder.iterdir()) == ["p.vp"]


def test_write_atomic_refuses_a_read_only_file(tmp_path: Path) -> None:
    f = tmp_path / "ro.vp"
    f.write_text(MESSY)
    f.chmod(0o444)
    if os.access(f, os.W_OK):  # root may write any file: then it is rewritten, mode kept
        write_atomic(f, b"x")
        assert f.read_bytes() == b"x" and stat.S_IMODE(f.stat().st_mode) == 0o444
    else:
        with pytest.raises(vpasm.InputError, match="read-only"):
            write_atomic(f, b"x")
        assert f.read_text() == MESSY


def test_fmt_writes_a_programs_own_bytes(tmp_path: Path,
                                         capsysbinary: pytest.CaptureFixture[bytes]) -> None:
    f = tmp_path / "latin1.vp"
    f.write_bytes(b"!!VP1.0 # caf\xe9\nMOV o[HPOS], v[0];\nEND\n")
    assert main(["fmt", str(f)]) == 0
    assert capsysbinary.readouterr().out == b"!!VP1.0  # caf\xe9\nMOV o[HPOS], v[OPOS];\nEND\n"
    assert main(["fmt", "-i", str(f)]) == 0
    assert f.read_bytes() == b"!!VP1.0  # caf\xe9\nMOV o[HPOS], v[OPOS];\nEND\n"


# ------------------------------------------------------------------------ the commands

def test_check_goes_on_after_a_missing_file(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    a, b = tmp_path / "a.vp", tmp_path / "b.vp"
    a.write_text(VALID)
    b.write_text("!!VP1.0 MOV R0, R1; END")
    missing = tmp_path / "missing.vp"
    assert main(["check", str(a), str(missing), str(b)]) == 2
    out = capsys.readouterr()
    assert f"{a}: ok" in out.out and "no-hpos-write" in out.out
    assert out.err.strip() == f"vpasm: error: {missing}: cannot read: No such file or directory"
    assert main(["check", "--json", str(a), str(missing), str(b)]) == 2
    reports = json.loads(capsys.readouterr().out)
    assert [r["file"] for r in reports] == [str(a), str(missing), str(b)]
    assert [r["valid"] for r in reports] == [True, False, False]
    assert "cannot read" in reports[1]["error"] and reports[1]["diagnostics"] == []
    assert reports[2]["diagnostics"][0]["code"] == "no-hpos-write"


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert re.fullmatch(r"vpasm \d+\.\d+\S*\n", capsys.readouterr().out)


def _stdin(monkeypatch: pytest.MonkeyPatch, data: bytes) -> None:
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))


def test_stdin_dash_for_check_fmt_and_info(monkeypatch: pytest.MonkeyPatch,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    _stdin(monkeypatch, VALID.encode())
    assert main(["check", "-"]) == 0
    assert capsys.readouterr().out == "<stdin>: ok\n"
    _stdin(monkeypatch, b"!!VP1.0 MOV R0, R1; END")
    assert main(["check", "--json", "-"]) == 1
    assert json.loads(capsys.readouterr().out)[0]["file"] == "<stdin>"
    _stdin(monkeypatch, MESSY.encode())
    assert main(["fmt", "-"]) == 0
    assert capsys.readouterr().out == CANONICAL
    _stdin(monkeypatch, VALID.encode())
    assert main(["info", "--json", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["instructions"] == 1


def test_stdin_dash_in_a_real_process() -> None:
    exe = Path(sys.executable).parent / "vpasm"
    out = subprocess.run([str(exe), "fmt", "-"], input=MESSY.encode(), capture_output=True,
                         check=False)
    assert out.returncode == 0 and out.stdout == CANONICAL.encode() and out.stderr == b""
