"""Generated code compiled by numba and kept on disk, under a key that cannot go stale.

The kernels (`vpasm.sim.backends.fused`) and the policies' array loops
(`vpasm.sim.policies.arrays`) are Python source that vpasm writes, then numba compiles. Their
machine code holds inlined copies of every function they call: the policies' arithmetic, the
float math, the shared pieces. numba's own disk cache checks only the file a function is defined
in, so the name of each generated file carries `source_key`: a hash of every source file of
the simulator layer (where all inlined code comes from) together with numba's and vpasm's
versions. Any change there, an upgrade included, gives every generated file a new name, and so
a fresh compile.

Files live in ``$VPASM_CACHE_DIR``, else ``$XDG_CACHE_HOME/vpasm`` or ``~/.cache/vpasm``;
``VPASM_CACHE_DIR=`` with no value turns the disk cache off (code is compiled in memory).
"""

from __future__ import annotations

import hashlib
import os
import sys
import threading
import types
from functools import cache
from pathlib import Path
from typing import Any

from .._io import cache_folder

SIM = Path(__file__).resolve().parent


@cache
def source_key() -> str:
    """The hash of everything generated code can inline: every ``.py`` file under the simulator
    layer (`vpasm.sim`, its policies and backends), numba's version and vpasm's."""
    import numba

    h = hashlib.sha256()
    for path in sorted(SIM.rglob("*.py")):
        h.update(path.relative_to(SIM).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
    h.update(f"numba {numba.__version__}".encode())
    try:
        from importlib.metadata import version

        h.update(f"vpasm {version('vpasm')}".encode())
    except Exception:  # not installed as a distribution (a source tree): the sources decide
        pass
    return h.hexdigest()[:16]


def cache_dir() -> Path | None:
    """Where compiled code is kept between processes, or None (disk cache off)."""
    return cache_folder("kernels")


def module(name: str, text: str) -> tuple[types.ModuleType, bool]:
    """The module of generated source ``text`` (``name`` must identify the text: callers put a
    hash of it, and `source_key`, in the name), and whether it lives in a file of the cache
    folder, which lets numba keep its machine code beside it (``cache=True``); without one, it
    is made from the source in memory."""
    folder = cache_dir()
    if folder is not None:
        path = folder / f"{name}.py"
        try:
            if not path.exists() or path.read_text(encoding="utf-8") != text:
                # Written once and atomically: numba's disk cache goes stale when its source
                # file changes under it.
                tmp = path.with_name(f".{name}.{os.getpid()}.{threading.get_ident()}.tmp")
                tmp.write_text(text, encoding="utf-8")
                os.replace(tmp, path)
            # The code run is always our own text; the file is there for numba's cache, which
            # finds a function's module in sys.modules (else it calls the module "<dynamic>"
            # and cannot load what it saved) and its source file on disk.
            mod = types.ModuleType(name)
            mod.__file__ = str(path)
            exec(compile(text, str(path), "exec"), mod.__dict__)
            sys.modules.setdefault(name, mod)
            return sys.modules[name], True
        except OSError:
            pass  # a cache folder we cannot use: compile in memory instead
    mod = types.ModuleType(name)
    exec(compile(text, f"<{name}>", "exec"), mod.__dict__)  # our own generated source
    return mod, False


def njit(fn: Any, cached: bool, signature: Any = None) -> Any:
    """numba's nopython compile of a generated function: no fast-math (no FMA contraction, no
    reassociation, NaN and signed zeros kept), 1/0 = Inf as in NumPy, no GIL held; with a
    ``signature``, compiled for it alone, now (else for each new argument type on first
    call)."""
    import numba

    jit = numba.njit(nogil=True, error_model="numpy", fastmath=False, cache=cached)
    return (numba.njit(signature, nogil=True, error_model="numpy", fastmath=False,
                       cache=cached) if signature else jit)(fn)
