"""Options of a run that the executors share: caller-given output buffers (``out=``), the
default thread count, and spec kernels on the CPU's rounding mode."""

from __future__ import annotations

import os
import platform
from pathlib import Path

import numpy as np
import pytest
from test_executors import assert_same_bits

import vpasm
from vpasm.asm.errors import InputError
from vpasm.scene.layouts import LectureLighting
from vpasm.scene.meshes import tetra_sphere
from vpasm.sim.backends import fused, scalar, simd
from vpasm.sim.runtime import prepare

ROOT = Path(__file__).resolve().parent.parent
LECTURE = (ROOT / "programs" / "lecture_lighting.vp").read_text()
N = 3000


def sphere(n: int = N) -> dict[str, np.ndarray]:
    s = tetra_sphere(6)
    return {"OPOS": np.resize(s.positions, (n, 3)), "NRML": np.resize(s.normals, (n, 3))}


@pytest.mark.parametrize("policy", ["spec", "fast", "exact"])
@pytest.mark.parametrize(("backend", "jit"), [("simd", "always"), ("simd", "never"),
                                              ("reference", None)])
def test_out_buffers_are_filled_in_place(policy: str, backend: str, jit: str | None) -> None:
    attrs, consts = sphere(), LectureLighting().constants()
    ref = vpasm.run(LECTURE, attrs, consts, numerics=policy, backend="reference")
    dtype = np.float64 if policy == "exact" else np.float32
    buf = np.full((N, 4), 7.0, dtype=dtype)
    options = {"jit": jit} if jit else {}
    for frame in range(2):  # frame after frame into the same array
        got = vpasm.run(LECTURE, attrs, consts, numerics=policy, backend=backend,
                        out={"COL0": buf}, **options)
        assert got["COL0"] is buf, f"frame {frame}: a new array came back"
        assert set(got) == {"HPOS", "COL0"}  # outputs without a buffer come back too
        assert_same_bits(ref, got)


def test_bad_out_buffers_are_clear_errors() -> None:
    attrs, consts = sphere(), LectureLighting().constants()
    good = np.zeros((N, 4), np.float32)
    cases = {
        "expected a mapping": [np.zeros((N, 4), np.float32)],
        r"expected a \(3000, 4\) float32 array": {"COL0": np.zeros((N, 3), np.float32)},
        r"the spec policy's\), got \(3000, 4\) float64": {"COL0": np.zeros((N, 4))},
        "C-contiguous": {"COL0": np.zeros((4, N), np.float32).T},
        "writable": {"COL0": np.frombuffer(bytes(N * 16), np.float32).reshape(N, 4)},
        "not an output of this run": {"TEX0": good},
        "overlaps another output": {"COL0": good, "HPOS": good},
        "expected a NumPy array": {"COL0": [[0.0] * 4] * N},
        "unknown output register": {"COL9": good},
    }
    for message, out in cases.items():
        with pytest.raises(InputError, match=message):
            vpasm.run(LECTURE, attrs, consts, numerics="spec", out=out)


def test_default_threads_are_the_cpus_this_process_may_use() -> None:
    expected = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") \
        else os.cpu_count()
    assert simd.default_threads() == expected


def test_spec_kernels_run_on_the_cpu_mode_where_there_is_one_and_restore_it() -> None:
    """On x86-64 a spec kernel's adds and multiplies run in loops on MXCSR's round-toward-zero
    mode; the caller's thread rounds to nearest again afterwards. Elsewhere (or asked), the
    kernel emulates the rounding: the same bits either way."""
    if platform.machine().lower() in ("x86_64", "amd64"):
        assert scalar.hardware_mode()
    attrs, consts = sphere(), LectureLighting().constants()
    for hardware in (True, False):
        inputs = prepare(LECTURE, attrs, consts, None, "spec",
                         options={"hardware_rounding": hardware})
        low = fused.lower(simd.compiled(inputs), inputs)
        assert low is not None
        assert ("set_mxcsr" in low.source) == (hardware and scalar.hardware_mode())
    ref = vpasm.run(LECTURE, attrs, consts, numerics="spec", backend="reference")
    got = vpasm.run(LECTURE, attrs, consts, numerics="spec", jit="always", threads=1)
    assert_same_bits(ref, got)
    after = np.float32(-2.33) + np.float32(-100.0)
    assert int(np.asarray(after).view(np.uint32)) == 0xC2CCA8F6, "the caller's mode changed"


def test_the_numpy_plan_runs_spec_on_the_cpu_mode_too_with_the_same_bits() -> None:
    """The NumPy plan's spec adds and multiplies are loops on MXCSR's round-toward-zero mode
    where the CPU has it (the software rounding was 5x slower: a 0.67 ratio in
    compare_revisions), emulated when asked: the reference's bits either way, and the caller's
    thread rounds to nearest afterwards."""
    from vpasm.sim import policies
    from vpasm.sim.policies.arrays import of

    spec = of(policies.get("spec"))
    assert spec.hardware("add") == spec.hardware("mul") == scalar.hardware_mode()
    assert not spec.hardware("rcp") and not of(policies.get("fast")).hardware("add")
    attrs, consts = sphere(), LectureLighting().constants()
    ref = vpasm.run(LECTURE, attrs, consts, numerics="spec", backend="reference")
    for hardware in (True, False):
        got = vpasm.run(LECTURE, attrs, consts, numerics="spec", jit="never", threads=1,
                        hardware_rounding=hardware)
        assert_same_bits(ref, got)
    after = np.float32(-2.33) + np.float32(-100.0)
    assert int(np.asarray(after).view(np.uint32)) == 0xC2CCA8F6, "the caller's mode changed"


_SMALL_STACK = """
import threading
import numpy as np
import vpasm
from vpasm.scene.layouts import LectureLighting
src = open("programs/lecture_lighting.vp").read()
pos = np.zeros((4_000_000, 3), np.float32)
pos[:, 2] = 1
consts = LectureLighting().constants()
vpasm.run(src, {"OPOS": pos[:10], "NRML": pos[:10]}, consts, numerics="spec", jit="always")
threading.stack_size(1 << 18)  # 256 KiB; a kernel's stack must not grow with the blocks
done = []
t = threading.Thread(target=lambda: done.append(vpasm.run(
    src, {"OPOS": pos, "NRML": pos}, consts, numerics="spec",
    jit="always", threads=1)["COL0"][-1]))
t.start()
t.join()
print(done[0])
"""


def test_a_spec_kernel_needs_no_stack_per_block() -> None:
    """The MXCSR switches of a spec kernel take their stack slot once per call, not once per
    block of 256 vertices (a kernel that did crashed at 40M vertices on an 8 MiB stack)."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", _SMALL_STACK], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "1." in done.stdout


@pytest.mark.parametrize(("backend", "options", "message"), [
    ("simd", {"jti": "always"}, r"no option 'jti'; its options: chunk, hardware_rounding, jit"),
    ("simd", {"thread": 2}, "no option 'thread'"),
    ("simd", {"threads": 0}, r"threads=0: threads must be a whole number >= 1"),
    ("simd", {"threads": True}, "threads=True: threads must be"),
    ("simd", {"chunk": -5}, r"chunk=-5: chunk must be a whole number >= 1"),
    ("simd", {"jit": "sometimes"}, "jit='sometimes': jit must be 'auto', 'always' or 'never'"),
    ("simd", {"hardware_rounding": "yes"},
     "hardware_rounding='yes': hardware_rounding must be True or False"),
    ("reference", {"threads": 2}, "the reference backend has no option 'threads'; its "
                                  r"options: none \(and out=\)"),
    ("gl", {"batch": 0}, "batch=0: batch must be"),
    ("gl", {"jit": "always"}, "the gl backend has no option 'jit'"),
])
def test_options_are_checked(backend: str, options: dict[str, object], message: str) -> None:
    """An unknown or unusable option is one clear error naming it, never silently ignored."""
    with pytest.raises(InputError, match=message):
        vpasm.run(LECTURE, sphere(8), LectureLighting().constants(), backend=backend,
                  **options)
