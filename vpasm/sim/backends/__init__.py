"""Executors and their one contract.

Every backend takes a `RunInputs` (already normalised by `vpasm.run`) and returns one array per
requested output register: ``{output index: (n, 4) array}``, float32 under the ``spec`` and
``fast`` policies and float64 under ``exact``. The registry maps a backend name to its
``execute`` function, imported lazily so that, for example, the GL backend's moderngl import
costs nothing unless it is used.
"""

from __future__ import annotations

import importlib
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np

from ...asm.ir import Program


@dataclass(frozen=True)
class RunInputs:
    """Normalised inputs of one run.

    ``attributes`` holds every attribute register the program reads, as the caller gave it:
    an (n, k) array or a (1, k) array (a current value shared by all vertices), 1 <= k <= 4, of
    any float dtype, neither copied nor converted (so a run costs no memory beyond its chunk
    buffers); each tier converts what it reads with every NaN's bits kept (`exact_cast`, or
    the fused kernels' own loads); `full_attribute` fills the missing components the way
    VertexAttrib{k}NV does and applies the policy's ``condition``. ``constants`` is (96, 4),
    already conditioned, of the policy dtype. ``outputs`` are the output register indices to
    return, in order.
    """

    program: Program
    n: int
    attributes: dict[int, np.ndarray]
    constants: np.ndarray
    outputs: tuple[int, ...]
    numerics: str
    options: dict[str, object] = field(default_factory=dict)


def exact_cast(a: np.ndarray, dtype: np.dtype[Any] | type) -> np.ndarray:
    """``a`` (float32 or float64) as ``dtype`` with every NaN's bits kept where ``dtype`` can
    hold them: float32 -> float64 widens a NaN's payload exactly, a signalling NaN included
    (the CPU's conversion would set its quiet bit and raise "invalid"), and a float64 NaN whose
    payload fits float32 narrows exactly; one that does not fit keeps its top payload bits and
    is made quiet, what a conversion instruction does, but computed here so that no host
    decides it. Other values convert as NumPy does (round to nearest). ``a`` itself when it
    already is ``dtype``."""
    dtype = np.dtype(dtype)
    if a.dtype == dtype:
        return a
    if not a.dtype.isnative:  # a byte swap keeps every bit
        a = a.astype(a.dtype.newbyteorder("="))
    with np.errstate(invalid="ignore", over="ignore"):  # NaNs are patched just below
        r = np.asarray(a.astype(dtype))
    nan = np.isnan(a)
    if nan.any():
        r[nan] = _nan_as(a[nan], dtype)
    return r


def _nan_as(nans: np.ndarray, dtype: np.dtype[Any]) -> np.ndarray:
    """NaNs (float32 or float64) re-encoded as ``dtype``: sign and payload moved bit for bit
    (float32's 23 payload bits are float64's top 23), by the fused kernels' own conversion
    (`vpasm.sim.policies.common.exact_as`, over the elements: one statement of the rule)."""
    if {nans.dtype, dtype} == {np.dtype(np.float32), np.dtype(np.float64)}:
        from ..policies import common

        out = np.empty(nans.shape, dtype)
        common.exact_as_into(np.ascontiguousarray(nans).reshape(-1), out.reshape(-1))
        return out
    with np.errstate(invalid="ignore"):  # float16 or wider: no payload to speak of
        return nans.astype(dtype)


def full_attribute(values: np.ndarray, policy: Any) -> np.ndarray:
    """(rows, k) raw attribute data -> (rows, 4) of the policy dtype: y, z default to 0 and w to
    1 (§2.14.1.1, VertexAttrib{1,2,3}NV), then the policy's ``condition`` (spec: flush
    denormals)."""
    rows, k = values.shape
    out = np.zeros((rows, 4), dtype=policy.dtype)
    out[:, 3] = 1.0
    out[:, :k] = exact_cast(values, out.dtype)
    return np.asarray(policy.condition(out)).reshape(rows, 4)


def default_component(comp: int) -> float:
    """The value of a component an (n, k) attribute does not give (§2.14.1.1)."""
    return 1.0 if comp == 3 else 0.0


def gather(a0: Any, offset: int, column: np.ndarray) -> Any:
    """c[A0.x + offset] component by component: ``column`` is one component of the 96 program
    parameters, ``a0`` the (per-vertex) address. §2.14.1.9: reads outside 0..95 give 0 (A0 is
    already clamped by ARL)."""
    addr = np.asarray(a0).astype(np.int64) + offset
    inside = (addr >= 0) & (addr < len(column))
    return np.where(inside, column[np.where(inside, addr, 0)], column.dtype.type(0))[()]


def canonical_nans(results: dict[int, np.ndarray]) -> dict[int, np.ndarray]:
    """Make every NaN in the outputs the canonical +NaN, in place.

    Under ``spec`` and ``exact`` every NaN already is; under ``fast`` the sign of a NaN is
    whatever NumPy's kernels produce, and that differs between their vector and scalar loops,
    i.e. with the chunking. A NaN's sign never changes a non-NaN result (comparisons, MIN/MAX,
    ARL treat every NaN alike), so canonicalising the outputs makes every run reproducible."""
    for out in results.values():
        nans = np.isnan(out)
        if nans.any():  # rare: skip the (slow, branchy) masked copy when there are none
            np.copyto(out, np.nan, where=nans)
    return results


_T = TypeVar("_T")
_POOLS: dict[int, ThreadPoolExecutor] = {}
_POOLS_LOCK = threading.Lock()


def parallel(fn: Callable[[int], _T], count: int) -> list[_T]:
    """``[fn(0), ..., fn(count - 1)]``, each call on its own worker thread of a pool kept for
    the process (starting threads for every run costs about a millisecond, a sixth of a
    million-vertex kernel). The caller's thread only waits, so ``count`` calls run at once."""
    if count <= 1:
        return [fn(0)] if count == 1 else []
    with _POOLS_LOCK:
        pool = _POOLS.get(count)
        if pool is None:
            pool = _POOLS[count] = ThreadPoolExecutor(count, thread_name_prefix="vpasm")
    return list(pool.map(fn, range(count)))


Executor = Callable[[RunInputs], dict[int, np.ndarray]]

def _positive_int(v: object) -> bool:
    return isinstance(v, int | np.integer) and not isinstance(v, bool) and int(v) >= 1


def _flag(v: object) -> bool:
    return isinstance(v, bool | np.bool_)


def _matrix(v: object) -> bool:
    try:
        return np.asarray(v, dtype=np.float64).size == 16
    except (TypeError, ValueError):
        return False


#: The keyword options each backend takes (``vpasm.run(..., threads=2)``): name -> (what it
#: must be, its check). ``out`` (caller-given output arrays) is the run's own and every
#: backend's. `check_options` holds a run to these.
OPTIONS: dict[str, dict[str, tuple[str, Callable[[object], bool]]]] = {
    "reference": {},
    "simd": {
        "threads": ("a whole number >= 1", _positive_int),
        "chunk": ("a whole number >= 1", _positive_int),
        "jit": ("'auto', 'always' or 'never' (or True / False)",
                lambda v: _flag(v) or v in ("auto", "always", "never")),
        "hardware_rounding": ("True or False", _flag),
    },
    "gl": {
        "batch": ("a whole number >= 1", _positive_int),
        "zero_times_anything": ("True or False", _flag),
        "ordered_compare": ("True or False", _flag),
        "precise": ("True or False", _flag),
        "canonical_nans": ("True or False", _flag),
        "modelview_projection": ("a 4x4 matrix", _matrix),
    },
}


def check_options(backend: str, options: dict[str, object]) -> None:
    """Raise InputError for an option ``backend`` does not take (naming the ones it does) or
    a value it cannot use (saying what it must be)."""
    from ...asm.errors import InputError

    known = OPTIONS[backend]
    for name, value in options.items():
        if name not in known:
            valid = ", ".join(sorted(known)) or "none"
            raise InputError(f"the {backend} backend has no option {name!r}; its options: "
                             f"{valid} (and out=)")
        what, ok = known[name]
        if not ok(value):
            raise InputError(f"option {name}={value!r}: {name} must be {what}")


_BACKENDS = {
    "reference": "vpasm.sim.backends.reference",
    "simd": "vpasm.sim.backends.simd",
    "gl": "vpasm.sim.backends.gl",
}

BACKEND_NAMES = tuple(_BACKENDS)


def get_executor(name: str) -> Executor:
    """The ``execute`` function of backend ``name``."""
    if name not in _BACKENDS:
        raise ValueError(f"unknown backend {name!r}; choose one of {', '.join(_BACKENDS)}")
    module = importlib.import_module(_BACKENDS[name])
    return module.execute  # type: ignore[no-any-return]
