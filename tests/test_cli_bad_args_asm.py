"""Issue 11, the assembler's commands (check, fmt, info): a table of bad arguments, each one
line on stderr, a non-zero exit, no traceback and no file left behind (the run-side commands
have their own table in test_cli_bad_args_run.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from vpasm.cli.main import main

VALID = "!!VP1.0\nMOV o[HPOS], v[OPOS];\nEND\n"
MESSY = "!!VP1.0 MOV   o[HPOS],v[0]; END\n"


@pytest.fixture
def work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A working folder with the files the table names (relative paths)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ok.vp").write_text(VALID)
    (tmp_path / "messy.vp").write_text(MESSY)
    (tmp_path / "dir.vp").mkdir()
    (tmp_path / "afile").write_text("")
    return tmp_path


def _files(folder: Path) -> dict[Path, bytes]:
    return {p: p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# (argv, exit status, what the one line says). A file that cannot be read exits 2, like a
# usage error; a value the command cannot use 1 or 2 as the command decides.
BAD = [
    (["check", "missing.vp"], 2, "missing.vp: cannot read: No such file or directory"),
    (["check", "dir.vp"], 2, "dir.vp: cannot read: it is a folder"),
    (["check", "afile/x.vp"], 2, "afile/x.vp: cannot read: Not a directory"),
    (["check", "x" * 300 + ".vp"], 2, "cannot read: File name too long"),
    (["check", "a\x00b.vp"], 2, "a\\x00b.vp: cannot read: embedded null byte"),
    (["check", "-", "-"], 2, "- (standard input) can be given only once"),
    (["check", "--json", "missing.vp"], 2, "missing.vp: cannot read"),
    (["fmt", "missing.vp"], 2, "missing.vp: cannot read: No such file or directory"),
    (["fmt", "dir.vp"], 2, "dir.vp: cannot read: it is a folder"),
    (["fmt", "-i", "-"], 2, "fmt -i rewrites a file; standard input (-) has none to rewrite"),
    (["fmt", "-i", "missing.vp"], 2, "missing.vp: cannot read"),
    (["fmt", "--check", "missing.vp"], 2, "missing.vp: cannot read"),
    (["fmt", "--strip-comments", "dir.vp"], 2, "dir.vp: cannot read"),
    (["info", "missing.vp"], 2, "missing.vp: cannot read: No such file or directory"),
    (["info", "dir.vp"], 2, "dir.vp: cannot read: it is a folder"),
    (["info", "--outputs", "BOGUS", "ok.vp"], 2, "unknown output 'BOGUS'; outputs are HPOS"),
    (["info", "--outputs", "HPOS,", "ok.vp"], 2, "unknown output ''"),
    (["info", "--outputs", "o[TEX8]", "ok.vp"], 2, "unknown output 'o[TEX8]'"),
    (["info", "--outputs", "BOGUS", "missing.vp"], 2, "unknown output 'BOGUS'"),
]

# Rejected by argparse itself (exit 2, through SystemExit), in the same one line.
ARGPARSE = [
    ([], "the following arguments are required: command"),
    (["bogus"], "invalid choice: 'bogus'"),
    (["--bogus"], "the following arguments are required: command"),
    (["check"], "the following arguments are required: FILE"),
    (["check", "--bogus", "ok.vp"], "unrecognized arguments: --bogus"),
    (["fmt"], "the following arguments are required: FILE"),
    # fmt takes several files since issue 27 item 15 (test_hardening2_builtins.py).
    (["fmt", "--check", "-i", "messy.vp"], "not allowed with argument"),
    (["info"], "the following arguments are required: FILE"),
    (["info", "--outputs"], "expected one argument"),
    (["info", "--json=yes", "ok.vp"], "ignored explicit argument 'yes'"),
]


@pytest.mark.parametrize(("argv", "status", "message"), BAD, ids=lambda v: str(v)[:40])
def test_cli_bad_args_asm_table(work: Path, capsys: pytest.CaptureFixture[str],
                                argv: list[str], status: int, message: str) -> None:
    before = _files(work)
    assert main(argv) == status
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("vpasm: error: ") and message in lines[0], lines[0]
    assert "Traceback" not in captured.err
    assert _files(work) == before  # nothing written, nothing left behind


@pytest.mark.parametrize(("argv", "message"), ARGPARSE, ids=lambda v: str(v)[:40])
def test_cli_bad_args_asm_argparse(work: Path, capsys: pytest.CaptureFixture[str],
                                   argv: list[str], message: str) -> None:
    before = _files(work)
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("vpasm: error: ") and message in lines[0], \
        captured.err
    assert "--help" in lines[0] and captured.out == ""
    assert _files(work) == before


def test_cli_bad_args_asm_in_a_real_process(work: Path) -> None:
    """The console script too: one line, exit 2, for a usage error and an unreadable file."""
    exe = Path(sys.executable).parent / "vpasm"
    for argv in (["check"], ["fmt", "-i", "-"], ["info", "dir.vp"]):
        out = subprocess.run([str(exe), *argv], capture_output=True, text=True, check=False,
                             stdin=subprocess.DEVNULL)
        assert out.returncode == 2 and len(out.stderr.splitlines()) == 1, (argv, out.stderr)
        assert out.stderr.startswith("vpasm: error: ") and out.stdout == ""


def test_check_of_a_missing_file_still_checks_the_rest(work: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    assert main(["check", "missing.vp", "ok.vp"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "ok.vp: ok\n" and len(captured.err.splitlines()) == 1
