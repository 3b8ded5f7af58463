"""Runs past one process's memory: .npy files mapped a chunk at a time, and Dask arrays.

`run_to` runs a program over attributes held in .npy files (or any arrays) and writes each
output to its own .npy file, chunk by chunk: a chunk's rows of every input file are mapped,
run (into the output files' mapped rows, through ``out=``), and unmapped again, so the
process holds one chunk of data at a time whatever the vertex count. The outputs appear at
their final paths only when the run has finished; an interrupted run leaves nothing behind.

`dask_run` is `vpasm.run` for Dask arrays (`vpasm.run` hands them here): a lazy Dask array per
output, one task per chunk of vertices, each task an ordinary run of the validated program
(compiled once per worker process, its kernel loaded from numba's disk cache where one is
there). `npy_array` reads a .npy file as a Dask array whose tasks map their own rows, so a
cluster on one machine or a shared file system never ships the data through the client.
"""

from __future__ import annotations

import contextlib
import mmap
import os
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._io import check_path
from ..asm.errors import InputError
from ..asm.isa import OUTPUT_NAMES
from . import numerics as nm
from .runtime import ProgramLike, as_program, prepare, run, vertex_count

#: Bytes of input and output a chunk holds at once (rows per chunk follow from the widths):
#: large enough that per-run costs vanish, small enough to sit beside anything.
CHUNK_BYTES = 64 << 20


@dataclass(frozen=True)
class NpyFile:
    """A 2-D .npy array on disk, read or written a range of rows at a time through its own
    memory map (C order, little- or big-endian numbers)."""

    path: Path
    dtype: np.dtype[Any]
    shape: tuple[int, int]
    offset: int  # bytes of header before the data
    #: A 1-D file: one vector, a current value (shape is then (1, k)), as a 1-D array is for
    #: `vpasm.run`; a 2-D file is per-vertex data whatever its row count (1 or 0 included).
    vector: bool = False

    @classmethod
    def open(cls, path: str | Path, what: str = "") -> NpyFile:
        p = Path(path)
        label = what or str(path)
        try:
            with p.open("rb") as f:
                version = np.lib.format.read_magic(f)
                if version == (1, 0):
                    shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
                else:
                    shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
                offset = f.tell()
        except OSError as exc:
            raise InputError(f"{label}: cannot read {str(path)!r}: {exc.strerror or exc}"
                             ) from None
        except ValueError as exc:
            raise InputError(f"{label}: {str(path)!r} is not a .npy file ({exc})") from None
        if dtype.hasobject or dtype.kind not in "fiu":
            raise InputError(f"{label}: {str(path)!r} holds {dtype} values, not numbers")
        if fortran and len(shape) > 1:
            raise InputError(f"{label}: {str(path)!r} is in Fortran order; save it in C order "
                             "(np.save(path, np.ascontiguousarray(a)))")
        vector = len(shape) == 1
        if vector:
            shape = (1, shape[0])  # one vector: a current value
        if len(shape) != 2 or not 1 <= shape[1] <= 4:
            raise InputError(f"{label}: {str(path)!r} has shape {shape}; give (n, k) with "
                             "1 <= k <= 4")
        return cls(p, dtype, (int(shape[0]), int(shape[1])), offset, vector)

    @contextlib.contextmanager
    def rows(self, start: int, stop: int, write: bool = False) -> Iterator[np.ndarray]:
        """Rows ``start:stop`` as an array on the file's own pages, unmapped on exit."""
        row = self.dtype.itemsize * self.shape[1]
        begin = self.offset + start * row
        aligned = begin - begin % mmap.ALLOCATIONGRANULARITY
        length = self.offset + stop * row - aligned
        if stop <= start:
            yield np.empty((0, self.shape[1]), self.dtype)
            return
        with self.path.open("r+b" if write else "rb") as f:
            mm = mmap.mmap(f.fileno(), length, offset=aligned,
                           access=mmap.ACCESS_WRITE if write else mmap.ACCESS_READ)
        try:
            a = np.ndarray((stop - start, self.shape[1]), self.dtype, buffer=mm,
                           offset=begin - aligned)
            yield a
            del a
            if write:
                mm.flush()
        finally:
            try:
                mm.close()
            except BufferError:  # a view is still held somewhere: unmapped once it goes
                pass


def _per_vertex(attributes: Mapping[Any, Any]) -> tuple[dict[Any, Any], dict[Any, Any]]:
    """Split ``attributes`` into per-vertex sources (NpyFile or (n, k) arrays) and current
    values, by `vpasm.run`'s rule: 2-D data is per vertex whatever its row count (one vertex,
    or none), a 1-D vector a current value."""
    sources: dict[Any, Any] = {}
    fixed: dict[Any, Any] = {}
    if not isinstance(attributes, Mapping):
        raise InputError(f"attributes: expected a mapping {{register: values}}, not "
                         f"{type(attributes).__name__}")
    for key, value in attributes.items():
        if isinstance(value, str | os.PathLike):
            value = NpyFile.open(value, f"v[{key}]")
        if isinstance(value, NpyFile):
            if not value.vector:
                sources[key] = value
            else:
                with value.rows(0, 1) as a:
                    fixed[key] = np.array(a[0])
            continue
        a = np.asarray(value) if not hasattr(value, "shape") else value
        if getattr(a, "ndim", 0) == 2:
            sources[key] = a
        else:
            fixed[key] = value
    return sources, fixed


def _check(program: Any, sources: Mapping[Any, Any], fixed: Mapping[Any, Any],
           constants: Any, outputs: Any, numerics: str, n: int | None,
           options: Mapping[str, object]) -> tuple[Any, int]:
    """Everything but the per-vertex data, checked before anything runs (the data itself is
    checked chunk by chunk): the `RunInputs` of a one-vertex probe, and the vertex count."""
    if n is not None:
        n = vertex_count(n)
    counts = {v.shape[0] for v in sources.values()}
    if len(counts) > 1:
        raise InputError("per-vertex attributes disagree on the vertex count: " + ", ".join(
            f"v[{k}] has {v.shape[0]}" for k, v in sources.items()))
    rows = counts.pop() if counts else (1 if n is None else n)  # run's default: one vertex
    if sources and n is not None and n != rows:
        raise InputError(f"n={n}, but the per-vertex attributes have {rows} vertices")
    probe = {k: v[:1] if isinstance(v, np.ndarray) and len(v) else
             np.zeros((1, v.shape[1]), v.dtype) for k, v in sources.items()}
    return prepare(program, {**probe, **fixed}, constants, outputs, numerics, 1,
                   dict(options)), rows


def _chunk_task(program: Any, sources: Mapping[Any, Any], fixed: Mapping[Any, Any],
                constants: Any, names: list[str], numerics: str, backend: str,
                options: Mapping[str, object], files: Mapping[str, NpyFile], start: int,
                stop: int) -> int:
    """One chunk of a streamed run: its rows of every input mapped, run into its rows of every
    output file, unmapped. ``sources`` holds NpyFiles (read here) or the chunk's own rows."""
    with contextlib.ExitStack() as stack:
        part = {k: stack.enter_context(v.rows(start, stop)) if isinstance(v, NpyFile) else v
                for k, v in sources.items()}
        out = {name: stack.enter_context(f.rows(start, stop, write=True))
               for name, f in files.items()}
        run(program, {**part, **fixed}, constants, names, numerics, backend, stop - start,
            out=out, **options)
    return stop - start


def run_to(folder: str | Path, program: ProgramLike,
           attributes: Mapping[int | str, Any] | None = None, constants: Any = None,
           outputs: Any = None, numerics: str | None = None, backend: str = "simd",
           n: int | None = None, *, chunk: int | None = None, overwrite: bool = False,
           progress: Callable[[int, int], None] | None = None, client: Any = None,
           **options: object) -> dict[str, Path]:
    """Run ``program`` and write each output to ``folder/NAME.npy`` ((n, 4), the policy
    dtype), a chunk of vertices at a time. ``attributes`` may name .npy files (a path) beside
    arrays and current values; everything else is as for `vpasm.run`. ``chunk``: vertices per
    chunk (default: `CHUNK_BYTES` of data). Existing output files are refused unless
    ``overwrite``. ``progress(done, total)`` is called after each chunk. With ``client`` (a
    dask.distributed Client) the chunks run as tasks on its cluster, each reading its rows of
    the input files and writing its rows of the outputs (so the files must be on a file
    system the workers share). Returns {name: path}."""
    check_path(folder, "run_to folder")
    prog = as_program(program)
    sources, fixed = _per_vertex({} if attributes is None else attributes)
    head, total = _check(prog, sources, fixed, constants, outputs, numerics, n, options)
    names = [OUTPUT_NAMES[o] for o in head.outputs]
    dtype = nm.get(head.numerics).dtype
    target = Path(folder)
    if target.exists() and not target.is_dir():
        raise InputError(f"{folder}: not a folder (the outputs are written as NAME.npy in one)")
    finals = {name: target / f"{name}.npy" for name in names}
    taken = [str(p) for p in finals.values() if p.exists() or p.is_symlink()]
    if taken and not overwrite:
        raise InputError(f"{folder}: would overwrite {', '.join(taken)} (overwrite=True, or "
                         "--overwrite, replaces them)")
    if chunk is None:  # bytes per vertex: the per-vertex inputs' and the outputs'
        width = sum(v.shape[1] * v.dtype.itemsize for v in sources.values())
        chunk = max(1024, CHUNK_BYTES // (width + 4 * dtype.itemsize * len(names)))
    if not isinstance(chunk, int) or isinstance(chunk, bool) or chunk < 1:
        raise InputError(f"chunk must be a positive number of vertices, not {chunk!r}")
    if backend == "simd" and "jit" not in options:
        options["jit"] = "always"  # a streamed run is a large one: compile at once
    if client is not None:
        options = {"threads": 1, **options}  # each worker brings its own threads
    made = not target.exists()
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{folder}: cannot make the folder: {exc.strerror or exc}") from None
    temps = {name: target / f".{name}.npy.{os.getpid()}.tmp" for name in names}
    try:
        files = {}
        for name, tmp in temps.items():
            if total:
                np.lib.format.open_memmap(tmp, mode="w+", dtype=dtype, shape=(total, 4)).flush()
            else:  # no vertices: nothing to map (a memory map cannot be empty)
                with open(tmp, "wb") as f:  # (a file object: np.save adds no .npy suffix)
                    np.save(f, np.empty((0, 4), dtype))
            files[name] = NpyFile.open(tmp)
        bounds = [(s, min(total, s + chunk)) for s in range(0, total, chunk)]

        def args(s: int, e: int) -> tuple[Any, ...]:
            part = {k: v if isinstance(v, NpyFile) else v[s:e] for k, v in sources.items()}
            return (prog, part, fixed, constants, names, head.numerics, backend, options,
                    files, s, e)

        done = 0
        if client is None:
            for s, e in bounds:
                done += _chunk_task(*args(s, e))
                if progress is not None:
                    progress(done, total)
        else:
            from distributed import as_completed

            futures = [client.submit(_chunk_task, *args(s, e), pure=False) for s, e in bounds]
            try:
                for future in as_completed(futures):
                    done += future.result()
                    if progress is not None:
                        progress(done, total)
            except BaseException:
                client.cancel(futures)
                raise
        for name, tmp in temps.items():
            os.replace(tmp, finals[name])
    except BaseException:
        for tmp in temps.values():
            with contextlib.suppress(OSError):
                tmp.unlink()
        if made:
            with contextlib.suppress(OSError):
                target.rmdir()  # only if empty
        raise
    return finals


# ---------------------------------------------------------------------------------------- Dask

@contextlib.contextmanager
def dask_cluster(address: str, workers: int | None = None, timeout: float = 10.0
                 ) -> Iterator[Any]:
    """A dask.distributed Client, closed (with its cluster) on exit: for ``local`` a new
    LocalCluster of ``workers`` processes (default one per core), one thread each (a task is
    a chunk or a scene, and the executors bring their own threads); else the scheduler at
    ``address``, reached within ``timeout`` seconds. Every failure is one `InputError`."""
    try:
        from distributed import Client, LocalCluster
        from distributed.comm.addressing import get_address_host_port, normalize_address
    except ImportError:
        raise InputError("--dask needs Dask: pip install 'vpasm[dask]'") from None
    if address == "local":
        # The scheduler's HTTP server on a free local port (None still takes :8787, with a
        # warning where another cluster has it).
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as c:
            yield c
        return
    if workers is not None:
        raise InputError(f"a worker count sizes --dask local; the cluster at {address} has its "
                         "own workers")
    try:
        # Checked first: a Client that fails on a malformed address prints a traceback later,
        # when it is collected.
        get_address_host_port(normalize_address(address))
    except ValueError as exc:
        raise InputError(f"--dask {address!r}: not a scheduler address ({exc}); e.g. "
                         "tcp://host:8786, or local") from None
    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise InputError(f"--dask {address}: cannot reach the scheduler: {exc}") from None
    with client:
        yield client


def is_dask(value: Any) -> bool:
    """Whether ``value`` is a Dask array (without importing Dask when it is not)."""
    return type(value).__module__.startswith("dask.") and hasattr(value, "to_delayed")


def _load_rows(path: str, start: int, stop: int) -> np.ndarray:
    with NpyFile.open(path).rows(start, stop) as a:
        return np.array(a)


def npy_array(path: str | Path, chunk: int | None = None) -> Any:
    """A .npy file as a Dask array of row chunks, each task mapping its own rows."""
    import dask
    import dask.array as da

    f = NpyFile.open(path)
    step = chunk or max(1024, CHUNK_BYTES // 2 // (f.shape[1] * f.dtype.itemsize))
    blocks = [da.from_delayed(dask.delayed(_load_rows)(str(f.path), s, min(s + step,
                                                                             f.shape[0])),
                              (min(s + step, f.shape[0]) - s, f.shape[1]), f.dtype)
              for s in range(0, f.shape[0], step)]
    return da.concatenate(blocks) if blocks else da.zeros((0, f.shape[1]), f.dtype)


def _block(keys: tuple[Any, ...], program: Any, fixed: Mapping[Any, Any], constants: Any,
           names: tuple[str, ...], numerics: str, backend: str,
           options: Mapping[str, object], *blocks: np.ndarray) -> np.ndarray:
    """One Dask task: the outputs of one chunk of vertices, as an (m, outputs, 4) array."""
    attrs = {**fixed, **dict(zip(keys, blocks, strict=True))}
    m = blocks[0].shape[0] if blocks else 0
    result = run(program, attrs, constants, list(names), numerics, backend, m, **options)
    return np.stack([result[name] for name in names], axis=1)


def dask_run(program: ProgramLike, attributes: Mapping[int | str, Any], constants: Any,
             outputs: Any, numerics: str, backend: str, n: int | None,
             **options: object) -> dict[str, Any]:
    """`vpasm.run` over Dask arrays: {name: lazy (n, 4) Dask array}. The program, the
    constants and the outputs are checked now; the vertex data when the arrays compute."""
    import dask
    import dask.array as da

    prog = as_program(program)
    lazy = {k: v for k, v in attributes.items() if is_dask(v)}
    fixed = {k: v for k, v in attributes.items() if not is_dask(v)}
    for k, v in lazy.items():
        if v.ndim != 2 or not 1 <= v.shape[1] <= 4:
            raise InputError(f"v[{k}]: a Dask array of shape {v.shape}; give (n, k) with "
                             "1 <= k <= 4")
    head, _ = _check(prog, lazy, fixed, constants, outputs, numerics, n, options)
    names = tuple(OUTPUT_NAMES[o] for o in head.outputs)
    dtype = nm.get(head.numerics).dtype
    options = {"jit": "always", "threads": 1, **options}  # workers bring their own threads
    keys = tuple(lazy)
    first = next(iter(lazy.values()))
    aligned = [v.rechunk({0: first.chunks[0], 1: -1}) for v in lazy.values()]
    parts = [a.to_delayed()[:, 0] for a in aligned]
    pieces = []
    for j, m in enumerate(first.chunks[0]):
        task = dask.delayed(_block, pure=True)(keys, prog, fixed, constants, names,
                                               head.numerics, backend, options,
                                               *(p[j] for p in parts))
        pieces.append(da.from_delayed(task, (m, len(names), 4), dtype))
    stacked = (da.concatenate(pieces) if pieces
               else da.zeros((0, len(names), 4), dtype))
    return {name: stacked[:, j, :] for j, name in enumerate(names)}
