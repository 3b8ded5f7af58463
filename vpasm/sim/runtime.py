"""The front end of every run: turns what a user gives (names or numbers for attributes, a dict
or an array of constants, output names, source text or a Program) into `RunInputs`, picks the
executor, and hands back ``{output name: (n, 4) array}``.

Every input is checked here, once, and a mistake is one `InputError` naming the input. The
rules (spec/ISA.md §11): values are numbers (ints or floats: no bools, strings, complex numbers
or objects such as None); NaN and ±Inf are taken as they are, in attributes and program
parameters alike, since the machine holds them and §2.14.1.11 says what every instruction does
with them; a finite value beyond float32's range is refused (the machine would hold ±Inf, not
the number given); a run that would not fit in the memory available is refused before anything
is allocated.
"""

from __future__ import annotations

import operator
import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ..asm.analysis import usage
from ..asm.errors import InputError
from ..asm.ir import Program, RegFile
from ..asm.isa import ATTRIB_NAMES, NUM_ATTRIBS, NUM_PARAMS, OUTPUT_INDEX, OUTPUT_NAMES
from . import numerics as nm
from . import policies
from .backends import BACKEND_NAMES, RunInputs, check_options, exact_cast, get_executor

ProgramLike = Program | str | bytes
DEFAULT_ATTRIBUTE = (0.0, 0.0, 0.0, 1.0)
#: The smallest float64 magnitude that float32 rounds to Inf: 2^128 - 2^103, halfway between
#: FLT_MAX and 2^128 (a tie rounds to the even neighbour, 2^128, i.e. Inf).
_F32_OVERFLOW = float.fromhex("0x1.ffffffp+127")
_DIGITS = re.compile(r"[0-9]+")  # register numbers are ASCII digits (not "²" or "٠")


def as_program(program: ProgramLike) -> Program:
    """A `Program` as it is, or program text (str or bytes) parsed; anything else is an
    `InputError`."""
    if isinstance(program, Program):
        return program
    if isinstance(program, bytearray | memoryview):
        program = bytes(program)
    if not isinstance(program, str | bytes):
        raise InputError(f"program: expected program text (str or bytes) or a vpasm.Program, "
                         f"not {type(program).__name__}")
    from ..asm import parse

    return parse(program)


def refuse_gl(numerics: object) -> None:
    """An `InputError` if the gl backend cannot run policy ``numerics``: GLSL computes in
    float32 with IEEE or the spec's rules, so what came back under another policy (float64,
    the NV2A's own adder) would be float32 values labelled as that policy's."""
    if isinstance(numerics, str) and numerics in policies.names() and \
            not policies.get(numerics).gl:
        p = policies.get(numerics)
        why = "float64" if p.dtype == np.float64 else p.description.split(":")[0]
        raise InputError(f"the gl backend computes in float32, so it cannot run numerics "
                         f"{numerics!r} ({why}); use {' or '.join(policies.gl_names())} on "
                         f"gl, or {numerics} on simd or reference")


def policy_of(numerics: object) -> nm.Numerics:
    """The numerics policy named ``numerics`` (None: the default one); an `InputError` naming
    the choices."""
    if numerics is None:
        numerics = policies.default()
    if not isinstance(numerics, str) or numerics not in policies.names():
        raise InputError(f"unknown numerics policy {numerics!r}; choose one of "
                         + ", ".join(policies.names()))
    return nm.get(numerics)


def vertex_count(n: object) -> int:
    """``n`` as a vertex count: a whole number >= 0 (an int or NumPy integer; not 2.5, "3" or
    True)."""
    if isinstance(n, bool | np.bool_):
        raise InputError(f"vertex count n={n!r}: expected a whole number, not a bool")
    try:
        count = operator.index(n)  # type: ignore[arg-type]
    except TypeError:
        raise InputError(f"vertex count n={n!r}: expected a whole number, not "
                         f"{type(n).__name__}") from None
    if count < 0:
        raise InputError(f"vertex count {count} is negative")
    return count


def attribute_index(key: int | str) -> int:
    """``2``, ``"2"``, ``"NRML"``, ``"v[NRML]"``, ``"v[2]"`` and ``"v2"`` all name attribute
    2."""
    if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
        index = int(key)
    elif isinstance(key, str):
        name = key.strip()
        if name.startswith("v[") and name.endswith("]"):
            name = name[2:-1].strip()
        elif name[:1] == "v" and _DIGITS.fullmatch(name[1:]):
            name = name[1:]  # Direct3D's spelling, v2
        if _DIGITS.fullmatch(name):
            index = int(name)
        elif name.upper() in ATTRIB_NAMES:
            index = ATTRIB_NAMES[name.upper()]
        else:
            raise InputError(f"unknown vertex attribute {key!r}; use 0-15, v0-v15 or "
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


def numbers(values: Any, what: str, row: str = "vertex {}") -> np.ndarray:
    """``values`` as an array of numbers: float arrays as they are (no copy), integers as
    float64. Refused, naming ``what``: ragged lists, bools, complex numbers, strings, objects
    (None included), and finite values beyond float32's range."""
    if isinstance(values, str | bytes):
        raise InputError(f"{what}: expected numbers, not a {type(values).__name__} "
                         f"({values!r:.40})")
    try:
        a = np.asarray(values)
    except (TypeError, ValueError) as exc:  # ragged nesting, or an object NumPy cannot take
        raise InputError(f"{what}: not an array of numbers ({_first_line(exc)})") from None
    kind = a.dtype.kind
    if kind == "b":
        raise InputError(f"{what}: expected numbers, got bools (write 1.0 / 0.0 if meant)")
    if kind == "c":
        raise InputError(f"{what}: expected real numbers, got complex values")
    if kind not in "fiu":
        detail = {"U": "strings", "S": "bytes", "M": "dates", "m": "time spans",
                  "V": "records"}.get(kind, f"{a.dtype} values")
        if kind == "O":  # a list holding None, a string, a Fraction...: name the first one
            odd = [x for x in a.reshape(-1)[:10_000] if isinstance(x, bool) or not isinstance(
                x, int | float | np.integer | np.floating)]
            detail = f"{odd[0]!r:.40} among them" if odd else "Python objects"
        raise InputError(f"{what}: expected numbers, got {detail}")
    if kind in "iu" or a.dtype == np.float16 or a.dtype.itemsize > 8:
        a = a.astype(np.float64)
    if a.dtype == np.float64 and a.size:
        _refuse_overflow(a, what, row)
    return a


def _first_line(exc: BaseException) -> str:
    return str(exc).split("\n")[0].split(". The detected")[0]


def _refuse_overflow(a: np.ndarray, what: str, row: str) -> None:
    """A finite float64 that float32 would round to ±Inf is not the number it claims to be
    on this machine: refuse it, naming where it is (``row``: how a row is called, e.g.
    ``"vertex {}"``). Two reductions decide the common case (everything in range) without a
    temporary array."""
    lo, hi = a.min(), a.max()
    if -_F32_OVERFLOW < lo and hi < _F32_OVERFLOW:
        return
    with np.errstate(invalid="ignore"):
        bad = np.isfinite(a) & (np.abs(a) >= _F32_OVERFLOW)
    if not bad.any():  # only ±Inf or NaN: taken as they are
        return
    place = tuple(int(i) for i in np.argwhere(bad)[0])
    comp = "xyzw"[place[-1]] if a.ndim and place[-1] < 4 else str(place[-1:])
    if a.ndim == 2 and row.startswith("c["):
        where = f"{row.format(place[0])}.{comp} ="
    elif a.ndim == 2 and a.shape[0] > 1:
        where = f"{row.format(place[0])} component {comp}:"
    else:
        where = f"component {comp}:"
    raise InputError(f"{what}: {where} {float(a[place]):g} is beyond float32's range "
                     f"(largest {np.finfo(np.float32).max:.8g}); write inf for infinity")


def fill_attribute(values: Any, key: object) -> np.ndarray:
    """Check (n, k) per-vertex data or a 1-D current value of k <= 4 components; returned as
    (rows, k) without copying float arrays. Missing components are filled later, the way
    VertexAttrib{k}NV fills a register (§2.14.1.1: y, z are 0 and w is 1)."""
    a = numbers(values, f"attribute {key}")
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or not 1 <= a.shape[1] <= 4:
        raise InputError(f"attribute {key}: expected an (n, k) array with k = 1..4 or a single "
                         f"vector of 1..4 values, got shape {np.shape(values)}")
    return a


def constants_array(constants: Any, what: str = "constants") -> np.ndarray:
    """A (96, 4) float64 table from None (all zeros, §2.14.1.2), a (96, 4) array, or
    {index: (x, y, z, w)} (1 to 4 values each; the rest of the table zeros). An array must
    have all 96 rows: one with fewer or more is a mistake, not a start of the table. Every
    value is held exactly, a float32 NaN's payload too (`exact_cast`)."""
    table = np.zeros((NUM_PARAMS, 4))  # §2.14.1.2: program parameters start at (0,0,0,0)
    if constants is None:
        return table
    if isinstance(constants, Mapping):
        for key, value in constants.items():
            index = _param_index(key)
            v = numbers(value, f"c[{index}]").reshape(-1)
            if not 1 <= v.size <= 4:
                raise InputError(f"c[{index}]: expected 1 to 4 values, got {v.size}")
            table[index, : v.size] = exact_cast(v, np.float64)
        return table
    a = numbers(constants, what, "c[{}]")
    if a.shape != (NUM_PARAMS, 4):
        raise InputError(f"{what}: expected a (96, 4) array, one row per program parameter "
                         f"c[0]..c[95], got shape {a.shape}; give a few as {{index: values}}")
    table[:] = exact_cast(a, np.float64)
    return table


def with_defines(program: Program, table: np.ndarray) -> np.ndarray:
    """``table`` with the rows the program text sets itself (Direct3D's ``def``, a macro's
    constants: `Program.defines`) written over it, as Direct3D 9 loads them: a ``def`` wins
    over what the application set."""
    for index, values in program.defines:
        table[index] = values
    return table


def _param_index(key: object) -> int:
    if isinstance(key, bool) or not isinstance(key, int | np.integer | str):
        raise InputError(f"constant {key!r}: name a program parameter by its number or 'c[N]'")
    text = str(key).strip()
    if text.startswith("c[") and text.endswith("]"):
        text = text[2:-1].strip()
    if not _DIGITS.fullmatch(text) or not 0 <= int(text) < NUM_PARAMS:
        raise InputError(f"constant {key!r}: program parameters are c[0] to c[95]")
    return int(text)


def prepare(program: ProgramLike, attributes: Mapping[int | str, Any] | None = None,
            constants: Any = None, outputs: Iterable[int | str] | int | str | None = None,
            numerics: str | None = None, n: int | None = None,
            options: dict[str, object] | None = None) -> RunInputs:
    """Check and normalise the inputs of a run (see `run`)."""
    prog = as_program(program)
    if prog.is_state_program:
        raise InputError("this is a vertex state program (!!VSP1.0): run it with "
                         "run_state_program()")
    policy = policy_of(numerics)
    if attributes is not None and not isinstance(attributes, Mapping):
        raise InputError(f"attributes: expected a mapping {{register: values}}, not "
                         f"{type(attributes).__name__}")
    given: dict[int, np.ndarray] = {}
    per_vertex: dict[int, int] = {}  # attribute -> vertex count, for (n, k) arrays
    for key, value in (attributes or {}).items():
        index = attribute_index(key)
        if index in given:
            raise InputError(f"attribute {key!r} given twice (v[{index}])")
        given[index] = fill_attribute(value, f"v[{index}]")
        if np.ndim(given[index]) == 2 and np.ndim(value) == 2:
            per_vertex[index] = given[index].shape[0]
    if n is None:
        if len(set(per_vertex.values())) > 1:
            detail = ", ".join(f"v[{k}]: {s}" for k, s in sorted(per_vertex.items()))
            raise InputError(f"attributes have different vertex counts ({detail})")
        n = next(iter(per_vertex.values()), 1)
    n = vertex_count(n)
    for k, count in per_vertex.items():
        if count != n:
            raise InputError(f"attribute v[{k}] has {count} vertices, expected {n}")
    used = set(usage(prog).attributes)
    if prog.position_invariant:
        used.add(0)  # GL computes o[HPOS] from v[OPOS] itself (NV_vertex_program1_1 §2.14.B)
    # As given, not converted: each tier converts what it reads with every NaN's bits kept
    # (`exact_cast`; the fused kernels in their own loads), so no run reads its attributes twice.
    attrs = {k: given[k] if k in given else np.asarray([DEFAULT_ATTRIBUTE])
             for k in sorted(used)}
    if outputs is None:
        wanted = tuple(sorted({i.dst.index for i in prog.instructions
                               if i.dst.file is RegFile.OUTPUT}))
    else:
        if isinstance(outputs, str | int | np.integer):  # one name ("HPOS"), not its letters
            outputs = [outputs]
        elif not isinstance(outputs, Iterable) or isinstance(outputs, bytes | Mapping):
            raise InputError(f"outputs: expected output names like ['HPOS', 'COL0'], not "
                             f"{type(outputs).__name__}")
        wanted = tuple(dict.fromkeys(output_index(o) for o in outputs))
    with np.errstate(over="ignore"):  # out-of-range values were refused: none overflows here
        table = policy.condition(exact_cast(with_defines(prog, constants_array(constants)),
                                            policy.dtype))
    return RunInputs(prog, n, attrs, np.ascontiguousarray(table), wanted, policy.name,
                     dict(options or {}))


def memory_needed(inputs: RunInputs, backend: str, given: Iterable[int] = ()) -> int:
    """Bytes a run allocates beyond its inputs, roughly and on the high side: each output not
    in ``given`` (caller's buffers) is an (n, 4) array of the policy dtype; the reference
    executor also keeps every register component it computes as an n-vertex array (temporaries,
    attributes, outputs and the operands of one instruction); gl reads its results back as
    float32 first. The simd executor works in cache-sized chunks: its outputs are all."""
    itemsize = nm.get(inputs.numerics).dtype.itemsize
    row = 4 * itemsize * inputs.n  # one (n, 4) array
    outputs = [o for o in inputs.outputs if o not in set(given)]
    needed = row * len(outputs)
    if backend == "reference":
        temps = {i.dst.index for i in inputs.program.instructions if i.dst.file is RegFile.TEMP}
        needed += row * (len(temps) + len(inputs.attributes) + len(inputs.outputs) + 3)
    elif backend == "gl":
        needed += 16 * inputs.n * len(outputs) if itemsize != 4 else 0
    return needed


def available_memory() -> int:
    """Bytes of memory the system can give without swapping (psutil's estimate)."""
    import psutil

    return int(psutil.virtual_memory().available)


def check_memory(needed: int, what: str) -> None:
    """Refuse, before allocating, what does not fit: an `InputError` with both numbers."""
    if needed <= 64 << 20:  # small runs: not worth asking the system
        return
    free = available_memory()
    if needed > free:
        raise InputError(f"{what} would need about {_size(needed)} of memory, but "
                         f"{_size(free)} is available; run fewer vertices at a time")


def _size(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.1f} {unit}" if unit != "bytes" else f"{int(n)} bytes"
        n /= 1024
    raise AssertionError  # pragma: no cover


def run(program: ProgramLike, attributes: Mapping[int | str, Any] | None = None,
        constants: Any = None, outputs: Iterable[int | str] | int | str | None = None,
        numerics: str | None = None, backend: str = "simd", n: int | None = None,
        **options: object) -> dict[str, np.ndarray]:
    """Run a vertex program over every vertex.

    ``attributes`` maps a register (2, "NRML", "v[2]") to (n, k) per-vertex data or a single
    current value; registers the program reads but nobody gives hold (0, 0, 0, 1).
    ``constants`` is {index: (x, y, z, w)} or a (96, 4) array (all 96 rows). ``outputs``
    names the output registers wanted, a list or one name (default: every one the program
    writes); only the instructions and components they depend on are computed. ``n`` is the
    vertex count when no attribute is per-vertex data (0 gives empty outputs). What the inputs
    may hold is in this module's docstring; a run that would not fit in memory is refused.
    ``out={"COL0": array, ...}`` fills the given (n, 4) arrays of the policy dtype in place
    (see `output_buffers`). Returns {"HPOS": (n, 4) array, ...}. Other keyword options go to
    the backend (simd: threads, chunk, jit, hardware_rounding).
    """
    if not isinstance(backend, str) or backend not in BACKEND_NAMES:
        raise InputError(f"unknown backend {backend!r}; choose one of "
                         + ", ".join(BACKEND_NAMES))
    if backend == "gl":
        refuse_gl(numerics)
    out = options.pop("out", None)  # outputs without an array come back in new ones
    check_options(backend, options)
    inputs = prepare(program, attributes, constants, outputs, numerics, n, options)
    buffers = output_buffers(out, inputs) if out is not None else {}
    check_memory(memory_needed(inputs, backend, buffers),
                 f"{inputs.n} vertices on {backend} ({len(inputs.outputs)} outputs, numerics "
                 f"{inputs.numerics})")
    if out is not None:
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


def prepare_state(program: ProgramLike, constants: Any, v0: Sequence[float],
                  numerics: str | None, caller: str
                  ) -> tuple[Program, nm.Numerics, np.ndarray, np.ndarray]:
    """Check and normalise the inputs of a vertex state program's run (§2.14.4): the
    program, its policy, v[0] as a (1, 4) row and the conditioned (96, 4) constants.
    ``caller`` names the function in the message for a program that is no state program."""
    prog = as_program(program)
    if not prog.is_state_program:
        raise InputError(f"{caller}() takes vertex state programs (!!VSP1.0); this is "
                         f"a {prog.version.value} program")
    policy = policy_of(numerics)
    v = fill_attribute(v0, "v[0]")
    if v.shape[0] != 1 or np.ndim(v0) != 1:
        raise InputError("v0 is one vector of 1 to 4 values")
    with np.errstate(over="ignore"):  # out-of-range values were refused: none overflows here
        table = policy.condition(exact_cast(with_defines(prog, constants_array(constants)),
                                            policy.dtype))
    return prog, policy, v, np.ascontiguousarray(table)


def run_state_program(program: ProgramLike, constants: Any = None,
                      v0: Sequence[float] = DEFAULT_ATTRIBUTE, numerics: str | None = None
                      ) -> np.ndarray:
    """§2.14.4 ExecuteProgramNV: run a vertex state program once, v[0] = ``v0``; returns the
    new (96, 4) program parameters (the input is not modified)."""
    from .backends.reference import execute_state_program

    prog, policy, v, table = prepare_state(program, constants, v0, numerics,
                                           "run_state_program")
    return execute_state_program(prog, table, v, policy.name)
