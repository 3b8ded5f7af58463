"""Executors and their one contract.

Every backend takes a `RunInputs` (already normalised by `vpasm.run`) and returns one array per
requested output register: ``{output index: (n, 4) array}``, float32 under the ``spec`` and
``fast`` policies and float64 under ``exact``. The registry maps a backend name to its
``execute`` function, imported lazily so that, for example, the GL backend's moderngl import
costs nothing unless it is used.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..ir import Program


@dataclass(frozen=True)
class RunInputs:
    """Normalised inputs of one run.

    ``attributes`` holds every attribute register the program reads, each as an (n, 4) array
    or a (1, 4) array (a current value shared by all vertices), float32 (float64 for ``exact``),
    already conditioned by the numerics policy's ``condition``. ``constants`` is (96, 4) of the
    same dtype. ``outputs`` are the output register indices to return, in order.
    """

    program: Program
    n: int
    attributes: dict[int, np.ndarray]
    constants: np.ndarray
    outputs: tuple[int, ...]
    numerics: str
    options: dict[str, object] = field(default_factory=dict)


Executor = Callable[[RunInputs], dict[int, np.ndarray]]

_BACKENDS = {
    "reference": "vpasm.backends.reference",
    "simd": "vpasm.backends.simd",
    "gl": "vpasm.backends.glsl",
}

BACKEND_NAMES = tuple(_BACKENDS)


def get_executor(name: str) -> Executor:
    """The ``execute`` function of backend ``name``."""
    if name not in _BACKENDS:
        raise ValueError(f"unknown backend {name!r}; choose one of {', '.join(_BACKENDS)}")
    module = importlib.import_module(_BACKENDS[name])
    return module.execute  # type: ignore[no-any-return]
