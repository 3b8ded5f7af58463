"""The front end of every run: turns what a user gives (names or numbers for attributes, a dict
or an array of constants, output names, source text or a Program) into `RunInputs`, picks the
executor, and hands back ``{output name: (n, 4) array}``."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ..asm.analysis import usage
from ..asm.errors import InputError
from ..asm.ir import Program, RegFile
from ..asm.isa import ATTRIB_NAMES, NUM_ATTRIBS, NUM_PARAMS, OUTPUT_INDEX, OUTPUT_NAMES
from . import numerics as nm
from .backends import BACKEND_NAMES, RunInputs, check_options, get_executor

ProgramLike = Program | str | bytes
DEFAULT_ATTRIBUTE = (0.0, 0.0, 0.0, 1.0)


def as_program(program: ProgramLike) -> Program:
    if isinstance(program, Program):
        return program
    from ..asm import parse

    return parse(program)


def attribute_index(key: int | str) -> int:
    """``2``, ``"2"``, ``"NRML"``, ``"v[NRML]"`` and ``"v[2]"`` all name attribute 2."""
    if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
        index = int(key)
    elif isinstance(key, str):
        name = key.strip()
        if name.startswith("v[") and name.endswith("]"):
            name = name[2:-1].strip()
        if name.isdigit():
            index = int(name)
        elif name.upper() in ATTRIB_NAMES:
            index = ATTRIB_NAMES[name.upper()]
        else:
            raise InputError(f"unknown vertex attribute {key!r}; use 0-15 or "
                             + ", ".join(ATTRIB_NAMES))
    else:
        raise InputError(f"attribute key {key!r} must be a number or a name like 'NRML'")
    if not 0 <= index < NUM_ATTRIBS:
        raise InputError(f"vertex attribute {key!r} does not exist; attributes are 0-15")
    return index


def output_index(key: int | str) -> int:
    if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
        if 0 <= int(key) < len(OUTPUT_NAMES):
            return int(key)
    elif isinstance(key, str):
        name = key.strip()
        if name.startswith("o[") and name.endswith("]"):
            name = name[2:-1].strip()
        if name.upper() in OUTPUT_INDEX:
            return OUTPUT_INDEX[name.upper()]
    raise InputError(f"unknown output register {key!r}; outputs are " + ", ".join(OUTPUT_NAMES))


def fill_attribute(values: Any, key: object) -> np.ndarray:
    """Check (n, k) per-vertex data or a 1-D current value of k <= 4 components; returned as
    (rows, k) without copying float arrays. Missing components are filled later, the way
    VertexAttrib{k}NV fills a register (§2.14.1.1: y, z are 0 and w is 1)."""
    a = np.asarray(values)
    if a.dtype.kind not in "fiu" or a.dtype == np.float16:
        a = np.asarray(values, dtype=np.float64)
    elif a.dtype.kind in "iu":
        a = a.astype(np.float64)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or not 1 <= a.shape[1] <= 4:
        raise InputError(f"attribute {key}: expected an (n, k) array with k = 1..4 or a single "
                         f"vector of 1..4 values, got shape {np.shape(values)}")
    return a


def constants_array(constants: Any) -> np.ndarray:
    """A (96, 4) float64 table from None, a (96, 4) array, or {index: (x, y, z, w)}."""
    table = np.zeros((NUM_PARAMS, 4))  # §2.14.1.2: program parameters start at (0,0,0,0)
    if constants is None:
        return table
    if isinstance(constants, Mapping):
        for key, value in constants.items():
            index = _param_index(key)
            v = np.asarray(value, dtype=np.float64).reshape(-1)
            if not 1 <= v.size <= 4:
                raise InputError(f"c[{index}]: expected 1 to 4 values, got {v.size}")
            table[index, : v.size] = v
        return table
    a = np.asarray(constants, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 4 or not 1 <= a.shape[0] <= NUM_PARAMS:
        raise InputError(f"constants: expected a (96, 4) array (or fewer rows), got shape "
                         f"{a.shape}")
    table[: a.shape[0]] = a
    return table


def _param_index(key: object) -> int:
    text = str(key).strip()
    if text.startswith("c[") and text.endswith("]"):
        text = text[2:-1]
    if not text.isdigit() or not 0 <= int(text) < NUM_PARAMS:
        raise InputError(f"constant {key!r}: program parameters are c[0] to c[95]")
    return int(text)


def prepare(program: ProgramLike, attributes: Mapping[int | str, Any] | None = None,
            constants: Any = None, outputs: Iterable[int | str] | None = None,
            numerics: str = "spec", n: int | None = None,
            options: dict[str, object] | None = None) -> RunInputs:
    """Check and normalise the inputs of a run (see `run`)."""
    prog = as_program(program)
    if prog.is_state_program:
        raise InputError("this is a vertex state program (!!VSP1.0): run it with "
                         "run_state_program()")
    policy = nm.get(numerics)
    given: dict[int, np.ndarray] = {}
    per_vertex: dict[int, int] = {}  # attribute -> vertex count, for (n, k) arrays
    for key, value in (attributes or {}).items():
        index = attribute_index(key)
        if index in given:
            raise InputError(f"attribute {key!r} given twice (v[{index}])")
        given[index] = fill_attribute(value, f"v[{index}]")
        if np.ndim(value) == 2:
            per_vertex[index] = given[index].shape[0]
    if n is None:
        if len(set(per_vertex.values())) > 1:
            detail = ", ".join(f"v[{k}]: {s}" for k, s in sorted(per_vertex.items()))
            raise InputError(f"attributes have different vertex counts ({detail})")
        n = next(iter(per_vertex.values()), 1)
    for k, count in per_vertex.items():
        if count != n:
            raise InputError(f"attribute v[{k}] has {count} vertices, expected {n}")
    if n < 0:
        raise InputError(f"vertex count {n} is negative")
    used = set(usage(prog).attributes)
    if prog.position_invariant:
        used.add(0)  # GL computes o[HPOS] from v[OPOS] itself (NV_vertex_program1_1 §2.14.B)
    attrs = {k: given.get(k, np.asarray([DEFAULT_ATTRIBUTE])) for k in sorted(used)}
    wanted = tuple(dict.fromkeys(output_index(o) for o in outputs)) if outputs is not None \
        else tuple(sorted({i.dst.index for i in prog.instructions
                           if i.dst.file is RegFile.OUTPUT}))
    table = policy.condition(constants_array(constants))
    return RunInputs(prog, int(n), attrs, np.ascontiguousarray(table), wanted, policy.name,
                     dict(options or {}))


def run(program: ProgramLike, attributes: Mapping[int | str, Any] | None = None,
        constants: Any = None, outputs: Iterable[int | str] | None = None,
        numerics: str = "spec", backend: str = "simd", n: int | None = None,
        **options: object) -> dict[str, np.ndarray]:
    """Run a vertex program over every vertex.

    ``attributes`` maps a register (2, "NRML", "v[2]") to (n, k) per-vertex data or a single
    current value; registers the program reads but nobody gives hold (0, 0, 0, 1).
    ``constants`` is {index: (x, y, z, w)} or a (96, 4) array. ``outputs`` names the output
    registers wanted (default: every one the program writes); only the instructions and
    components they depend on are computed. ``out={"COL0": array, ...}`` fills the given
    (n, 4) arrays of the policy dtype in place (see `output_buffers`). Returns {"HPOS": (n, 4)
    array, ...}. Other keyword options go to the backend (simd: threads, chunk, jit,
    hardware_rounding).
    """
    if backend not in BACKEND_NAMES:
        raise InputError(f"unknown backend {backend!r}; choose one of "
                         + ", ".join(BACKEND_NAMES))
    out = options.pop("out", None)  # outputs without an array come back in new ones
    check_options(backend, options)
    inputs = prepare(program, attributes, constants, outputs, numerics, n, options)
    if out is not None:
        buffers = output_buffers(out, inputs)
        if backend == "simd":
            inputs.options["out"] = buffers  # written in place by every simd tier
        result = get_executor(backend)(inputs)
        for k, buf in buffers.items():
            if result[k] is not buf:
                buf[...] = result[k]
                result[k] = buf
    else:
        result = get_executor(backend)(inputs)
    return {OUTPUT_NAMES[k]: v for k, v in result.items()}


def output_buffers(out: Any, inputs: RunInputs) -> dict[int, np.ndarray]:
    """Check ``run(..., out={"COL0": array})``: for each named output, a writable C-contiguous
    (n, 4) array of the policy's dtype, which the run fills in place (a caller running frame
    after frame pays the first-touch page faults of its outputs once)."""
    if not isinstance(out, Mapping):
        raise InputError(f"out: expected a mapping of output names to arrays, not "
                         f"{type(out).__name__}")
    dtype = nm.get(inputs.numerics).dtype
    buffers: dict[int, np.ndarray] = {}
    for key, buf in out.items():
        index = output_index(key)
        name = f"out[{OUTPUT_NAMES[index]}]"
        if index not in inputs.outputs:
            raise InputError(f"{name}: o[{OUTPUT_NAMES[index]}] is not an output of this run")
        if not isinstance(buf, np.ndarray):
            raise InputError(f"{name}: expected a NumPy array, not {type(buf).__name__}")
        if buf.shape != (inputs.n, 4) or buf.dtype != dtype:
            raise InputError(f"{name}: expected a ({inputs.n}, 4) {dtype} array (the "
                             f"{inputs.numerics} policy's), got {buf.shape} {buf.dtype}")
        if not (buf.flags.c_contiguous and buf.flags.writeable and buf.dtype.isnative):
            raise InputError(f"{name}: the array must be writable, C-contiguous and in the "
                             "machine's byte order")
        if any(np.may_share_memory(buf, other) for other in buffers.values()) or any(
                np.may_share_memory(buf, a) for a in inputs.attributes.values()):
            raise InputError(f"{name}: the array overlaps another output or an attribute")
        buffers[index] = buf
    return buffers


def run_state_program(program: ProgramLike, constants: Any = None,
                      v0: Sequence[float] = DEFAULT_ATTRIBUTE, numerics: str = "spec"
                      ) -> np.ndarray:
    """§2.14.4 ExecuteProgramNV: run a vertex state program once, v[0] = ``v0``; returns the
    new (96, 4) program parameters (the input is not modified)."""
    from .backends.reference import execute_state_program

    prog = as_program(program)
    if not prog.is_state_program:
        raise InputError("run_state_program() runs vertex state programs (!!VSP1.0); this is "
                         f"a {prog.version.value} program")
    policy = nm.get(numerics)
    v = fill_attribute(v0, "v[0]")
    if v.shape[0] != 1 or np.ndim(v0) != 1:
        raise InputError("v0 is one vector of 1 to 4 values")
    return execute_state_program(prog, policy.condition(constants_array(constants)), v,
                                 numerics)
