"""Files in and out of vpasm: where the programs and example scenes that ship with it are, and
the atomic write every layer that writes (the CLI, rendering, the main job) shares, so that
none of them imports the command line for it."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
#: The source checkout vpasm runs from, or None when it is installed (a wheel): the folder
#: above the package with the project's programs/ and examples/scenes/ in it.
SOURCE_TREE: Path | None = _PACKAGE.parent if (
    (_PACKAGE.parent / "programs").is_dir() and (_PACKAGE.parent / "examples").is_dir()
    and (_PACKAGE.parent / "pyproject.toml").is_file()) else None


def shipped(*parts: str) -> Path:
    """A file or folder that ships with vpasm (``shipped("programs")``,
    ``shipped("examples", "scenes")``): in a source checkout the project's own, in an installed
    package the copy the build put in ``vpasm/_data`` (same relative layout, so a scene's
    ``program = "../../programs/..."`` still resolves)."""
    base = SOURCE_TREE if SOURCE_TREE is not None else _PACKAGE / "_data"
    return base.joinpath(*parts)


def write_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename, so a
    reader never sees half a file and a failure leaves the old file as it was."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        # mkstemp makes the file private; give it the mode a plain open() would have.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
