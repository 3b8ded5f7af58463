"""Files in and out of vpasm: where the programs and example scenes that ship with it are, the
atomic write every layer that writes (the CLI, rendering, the main job) shares, and the strict
JSON every ``--json`` and the teaching page write, so that none of them imports the command line
for it."""

from __future__ import annotations

import errno
import json
import math
import os
import stat
import tempfile
from pathlib import Path
from typing import Any

from .asm.errors import InputError, escape_text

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


#: The longest name one component of a path may have where the file system cannot say
#: (POSIX's NAME_MAX on Linux, macOS and Windows' NTFS alike).
NAME_MAX = 255


def _name_max(path: Path) -> int:
    """The longest component name the file system holding ``path`` (or its nearest folder
    that exists) takes."""
    for folder in (path, *path.parents):
        try:
            if folder.is_dir():
                return int(os.pathconf(folder, "PC_NAME_MAX"))
        except (OSError, ValueError, AttributeError):  # no pathconf (Windows), odd names
            continue
    return NAME_MAX


def shown_path(path: str | os.PathLike[str], limit: int = 80) -> str:
    """``path`` as a message prints it: control characters and stray bytes escaped, and a
    very long one shortened in the middle (the start and the name at the end are what a person
    recognises)."""
    text = escape_text(os.fsdecode(path))
    if len(text) <= limit:
        return text
    keep = (limit - 1) // 2
    return f"{text[:keep]}…{text[-keep:]}"


def check_path(path: str | os.PathLike[str], what: str = "") -> None:
    """Refuse, as an `InputError` naming ``what`` and the path, a path no file system call can
    take: a NUL in it, or a component longer than the file system allows (``File name too
    long`` from the first probe otherwise, an OSError in the middle of whatever looked)."""
    label = f"{what} " if what else ""
    if not isinstance(path, str | os.PathLike):
        raise InputError(f"{label or 'a path '}must be a str or a path, not "
                         f"{type(path).__name__}")
    name = os.fsdecode(path)
    try:
        os.fsencode(name)
    except UnicodeError:  # a lone surrogate: no bytes name it
        raise InputError(f"{label}{shown_path(name)}: the name is not text the file system "
                         "can hold (a lone surrogate)") from None
    if "\0" in name:
        raise InputError(f"{label}{shown_path(name)}: a path cannot hold a NUL character")
    p = Path(name)
    limit = _name_max(p.absolute().parent)
    for part in p.parts:
        size = len(os.fsencode(part))
        if size > limit:
            raise InputError(f"{label}{shown_path(name)}: the name {shown_path(part, 40)!r} is "
                             f"{size} bytes long; the file system takes at most {limit}")


def path_error(exc: OSError, what: str = "") -> InputError:
    """An OSError about a file (it names one) as the one-line `InputError` a user reads: the
    path and what is wrong with it, with the limit where a name is too long."""
    name = exc.filename if exc.filename is not None else "?"
    label = f"{what} " if what else ""
    if exc.errno == errno.ENAMETOOLONG:
        try:
            check_path(name, what)
        except InputError as refused:
            return refused
    return InputError(f"{label}{shown_path(name)}: {exc.strerror or exc}")


def write_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that a reader never sees half a file, keeping what the path
    already is; anything that stops the write is one `InputError` naming the path (a
    read-only or immutable folder, a folder as the path, a missing folder), and no temporary
    file is left behind.

    * A new file: written to a temporary file in the same folder, then renamed into place
      (atomic). Its mode is what a plain ``open()`` would give (0o666 less the umask).
    * An existing regular file: symbolic links are followed, so the file they point at is
      rewritten and the link stays a link. The file keeps its mode (and owner and group, where
      they can be set). It is replaced atomically the same way, unless it has other hard links
      or an owner the temporary file cannot be given: then it is rewritten in place (which
      keeps the links and the owner, but a crash mid-write leaves it partly written), because a
      rename would make it a different file. A read-only file is refused, as ``open()`` would.
    * An existing file that is not a regular file (``/dev/null``, a FIFO): written directly.
    """
    shown = str(path)
    try:
        real = Path(os.path.realpath(path))
    except ValueError as exc:  # a NUL in the name
        raise InputError(f"cannot write {shown!r}: {exc}") from None
    try:
        try:
            st: os.stat_result | None = real.stat()
        except FileNotFoundError:
            st = None
        if st is None:
            _replace(real, data, None)
        elif stat.S_ISDIR(st.st_mode):
            raise InputError(f"cannot write {shown}: it is a folder")
        elif not stat.S_ISREG(st.st_mode):
            with open(real, "wb") as f:
                f.write(data)
        elif not os.access(real, os.W_OK):
            raise InputError(f"cannot write {shown}: the file is read-only")
        elif st.st_nlink > 1 or not _replace(real, data, st):
            with open(real, "wb") as f:
                f.write(data)
    except OSError as exc:
        parent = Path(path).parent
        if isinstance(exc, FileNotFoundError) and not real.parent.is_dir():
            raise InputError(f"cannot write {shown}: folder {parent} does not exist") from None
        if isinstance(exc, NotADirectoryError):
            raise InputError(f"cannot write {shown}: {parent} is not a folder") from None
        where = (f" (folder {parent})" if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS)
                 else "")
        raise InputError(f"cannot write {shown}: {exc.strerror or exc}{where}") from None


def _replace(real: Path, data: bytes, st: os.stat_result | None) -> bool:
    """Write through a temporary file and rename it to ``real``, with the mode, owner and group
    of ``st`` (the file being replaced) or a new file's mode. False, with nothing changed, when
    the owner or group cannot be kept."""
    fd, tmp = tempfile.mkstemp(prefix=f".{real.name}.", dir=real.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        if st is None:
            # mkstemp makes the file private; give it the mode a plain open() would have.
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        else:
            tmp_st = os.stat(tmp)
            if (tmp_st.st_uid, tmp_st.st_gid) != (st.st_uid, st.st_gid):
                try:
                    os.chown(tmp, st.st_uid, st.st_gid)
                except PermissionError:
                    Path(tmp).unlink(missing_ok=True)
                    return False
            os.chmod(tmp, stat.S_IMODE(st.st_mode))
        os.replace(tmp, real)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return True


def _json_safe(value: Any) -> Any:
    """``value`` with every float JSON can hold as it is, and NaN / ±Inf as the strings
    "NaN", "Infinity", "-Infinity" (the names JavaScript's Number() reads back); NumPy arrays
    and scalars as their Python values."""
    if hasattr(value, "tolist") and not isinstance(value, list | tuple | dict | str):
        value = value.tolist()  # an ndarray or a NumPy scalar
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    return value


def json_text(doc: Any) -> str:
    """Strict JSON (see `_json_safe`; ``allow_nan=False`` holds it to that)."""
    return json.dumps(_json_safe(doc), indent=2, allow_nan=False)


def cache_folder(name: str) -> Path | None:
    """vpasm's cache folder ``name``, made if missing: under ``$VPASM_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/vpasm`` or ``~/.cache/vpasm``. None where the cache is off
    (``VPASM_CACHE_DIR=`` with no value) or the folder cannot be made or written."""
    env = os.environ.get("VPASM_CACHE_DIR")
    if env is not None and not env:
        return None
    if env:
        base = Path(env)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg) if xdg else Path.home() / ".cache") / "vpasm"
    folder = base / name
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return folder if os.access(folder, os.W_OK) else None
