"""The simulator's front door, `vpasm.run`: a run in memory (`runtime.run`) or, when the
attributes are Dask arrays, a lazy one over chunks of vertices (`stream.dask_run`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .._display import Outputs
from .runtime import ProgramLike
from .runtime import run as run_in_memory
from .stream import dask_run, is_dask, run_to

__all__ = ["run", "run_to"]


def run(program: ProgramLike, attributes: Mapping[int | str, Any] | None = None,
        constants: Any = None, outputs: Any = None, numerics: str | None = None,
        backend: str = "simd", n: int | None = None, **options: object) -> dict[str, Any]:
    if isinstance(attributes, Mapping) and any(is_dask(v) for v in attributes.values()):
        return dask_run(program, attributes, constants, outputs, numerics, backend, n,
                        **options)
    # Outputs: the same dict, which a notebook shows as a table.
    return Outputs(run_in_memory(program, attributes, constants, outputs, numerics, backend, n,
                                 **options))


run.__doc__ = (run_in_memory.__doc__ or "") + """
    Dask arrays among ``attributes`` (per-vertex (n, k) data) make the run lazy: it returns
    {"HPOS": (n, 4) Dask array, ...}, one task per chunk of the first such array's rows (see
    `vpasm.sim.stream.dask_run`). To write outputs past memory, see `vpasm.run_to`.
    """
