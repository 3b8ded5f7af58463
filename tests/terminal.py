"""Run a ``vpasm`` command the way a user's terminal would: under a pseudo-terminal (stdin,
stdout and stderr all a tty) of a fixed size, 80 columns by default.

Piped output hides what only a terminal draws (rich's progress bars and live tables switch
themselves off when stdout is not a tty), so a crash there never shows in a test that captures
output. Use `vpasm_in_terminal` for every command that draws, and `assert_drawn_cleanly` on
its result::

    from terminal import assert_drawn_cleanly, vpasm_in_terminal

    result = vpasm_in_terminal("run", "programs/x.vp", "--out", str(tmp_path / "o"))
    assert_drawn_cleanly(result)          # exit 0, no traceback, nothing past column 80

Only the standard library (``pty``, ``termios``): no pexpect to install.
"""

from __future__ import annotations

import fcntl
import os
import re
import select
import signal
import struct
import subprocess
import sys
import termios
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: CSI and OSC escape sequences, and the lone two-byte ones rich writes (cursor show/hide...).
_ESCAPES = re.compile(r"\x1b\[[0-9;?]*[ -/]*[@-~]|\x1b\][^\x07\x1b]*(?:\x07|\x1b\\)|\x1b[@-Z\\-_]")


@dataclass(frozen=True)
class TerminalRun:
    """What a command did in the terminal: its exit status, the bytes it drew as text (with
    escape sequences) and the same text as a person would read it (escapes removed, every
    carriage return a line break so that each redraw of a progress line is a line)."""

    args: tuple[str, ...]
    returncode: int
    raw: str
    columns: int

    @property
    def text(self) -> str:
        return _ESCAPES.sub("", self.raw).replace("\r\n", "\n").replace("\r", "\n")

    @property
    def lines(self) -> list[str]:
        return self.text.split("\n")


def run_in_terminal(args: Sequence[str], *, columns: int = 80, rows: int = 24,
                    cwd: str | Path | None = None, env: Mapping[str, str] | None = None,
                    timeout: float = 300.0) -> TerminalRun:
    """Run ``args`` with a pseudo-terminal of ``columns`` x ``rows`` as its standard input,
    output and error, and collect everything it draws. A command still running after
    ``timeout`` seconds is killed and the test fails (AssertionError)."""
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", rows, columns, 0, 0))
    full_env = {k: v for k, v in os.environ.items()
                if k not in ("NO_COLOR", "FORCE_COLOR", "TTY_COMPATIBLE", "TTY_INTERACTIVE")}
    # A terminal as a user has one: colour, the size above (COLUMNS/LINES too, which rich
    # reads before the window size), this checkout first on the path.
    full_env.update({"TERM": "xterm-256color", "COLUMNS": str(columns), "LINES": str(rows),
                     "PYTHONPATH": os.pathsep.join(
                         [str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p])})
    if env:
        full_env.update(env)
    try:
        proc = subprocess.Popen(list(args), stdin=slave, stdout=slave, stderr=slave,
                                cwd=cwd, env=full_env, start_new_session=True,
                                close_fds=True)
    finally:
        os.close(slave)
    chunks: list[bytes] = []
    deadline = time.monotonic() + timeout
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                raise AssertionError(f"{' '.join(args)} still running after {timeout} s; it "
                                     "drew:\n" + b"".join(chunks).decode(errors="replace"))
            ready, _, _ = select.select([master], [], [], min(left, 1.0))
            if not ready:
                continue
            try:
                data = os.read(master, 65536)
            except OSError:  # EIO: every holder of the terminal's other end has closed it
                break
            if not data:
                break
            chunks.append(data)
        proc.wait(timeout=max(1.0, deadline - time.monotonic()))
    finally:
        os.close(master)
    return TerminalRun(tuple(args), proc.returncode, b"".join(chunks).decode(errors="replace"),
                       columns)


def vpasm_in_terminal(*args: str, **kwargs: object) -> TerminalRun:
    """``vpasm ARGS...`` (this checkout's, through ``python -m vpasm.cli``) in a terminal; the
    keyword arguments are `run_in_terminal`'s."""
    return run_in_terminal([sys.executable, "-m", "vpasm.cli", *args], **kwargs)  # type: ignore[arg-type]


def assert_no_traceback(result: TerminalRun) -> None:
    """No Python traceback (nor rich's framed one) anywhere in what the command drew."""
    assert "Traceback" not in result.text, _shown(result)


def assert_fits(result: TerminalRun) -> None:
    """No line drawn past the terminal's right edge."""
    wide = [line for line in result.lines if len(line) > result.columns]
    assert not wide, f"lines wider than {result.columns} columns: {wide!r}\n" + _shown(result)


def assert_drawn_cleanly(result: TerminalRun, returncode: int | None = 0,
                         fits: bool = True) -> None:
    """The usual checks: the exit status (``None``: any), no traceback, and (``fits``) every
    line within the terminal's width. Pass ``fits=False`` for a command that prints plain
    lines (not rich's tables or progress): the terminal wraps those itself, losing nothing."""
    assert_no_traceback(result)
    if returncode is not None:
        assert result.returncode == returncode, _shown(result)
    if fits:
        assert_fits(result)


def _shown(result: TerminalRun) -> str:
    return (f"$ {' '.join(result.args)}  (exit {result.returncode}, {result.columns} columns)\n"
            f"{result.text}")


__all__ = ["TerminalRun", "assert_drawn_cleanly", "assert_fits", "assert_no_traceback",
           "run_in_terminal", "vpasm_in_terminal"]
