"""Measures the accuracy of `vpasm.sim.fmath` (``make accuracy``; ``--quick`` for a short run).

Not a test module (pytest collects only ``test_*.py``): a measurement that takes minutes.

* float32: ``exp2_32`` over every float32 in [-150, 128] and ``log2_32`` over every positive
  finite float32, against NumPy's float64 ``exp2``/``log2`` of the same input. Those are within
  about 1 float64 ulp, so the error in float32 ulps is known to about 2^-28.
* float64: ``exp2_64`` and ``log2_64`` on a large sample (the whole range, and the edges: near
  0, 1, integers, powers of two, subnormals), against ``np.longdouble`` (x87 80-bit, 64-bit
  mantissa, within about 2^-10 float64 ulp) where the platform has it, else mpmath.
* ``pow_64`` over LIT's range (y in (0, FLT_MAX], |w| <= 128), relative to the same reference;
  ``pow_32`` (fast's LIT power) over the same range in float32 ulps.
* Throughput of the ufuncs against NumPy's.

The reference functions (NumPy's, long double's, mpmath's) are used here only as yardsticks;
`vpasm.sim.fmath` never calls them.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

from vpasm.sim import fmath

try:
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    _CONSOLE: Console | None = Console(stderr=True)
except ImportError:  # plain progress lines without rich
    _CONSOLE = None

CHUNK = 1 << 24
FLT_MAX = float(np.finfo(np.float32).max)


@dataclass
class Row:
    function: str
    inputs: str
    reference: str
    points: int
    max_ulp: float
    correctly_rounded: float | None  # fraction, None where not meaningful
    worst_input: float
    note: str = ""


@contextmanager
def progress(label: str, total: int) -> Iterator[Callable[[int], None]]:
    """A progress bar (rich, on a terminal) or a few plain lines; yields advance(n)."""
    if _CONSOLE is not None and _CONSOLE.is_terminal:
        columns = (TextColumn("{task.description}"), BarColumn(),
                   TextColumn("{task.percentage:>5.1f}%"), TimeElapsedColumn())
        with Progress(*columns, console=_CONSOLE, transient=True) as bar:
            task = bar.add_task(label, total=total)
            yield lambda n: bar.advance(task, n)
        return
    done = [0, 0]

    def advance(n: int) -> None:
        done[0] += n
        tenth = 10 * done[0] // max(total, 1)
        if tenth > done[1]:
            done[1] = tenth
            print(f"  {label}: {10 * tenth}%", file=sys.stderr, flush=True)

    yield advance


# ---------------------------------------------------------------------------------------------
# float32, exhaustive
# ---------------------------------------------------------------------------------------------


def ulp32(ref: np.ndarray) -> np.ndarray:
    """The float32 ulp of the binade of each (float64) reference value, subnormals included."""
    _, e = np.frexp(np.abs(ref))
    return np.ldexp(1.0, np.maximum(e - 24, -149))


def float32_range(lo_bits: int, hi_bits: int) -> Iterator[np.ndarray]:
    """Every float32 whose bit pattern is in [lo_bits, hi_bits], in chunks."""
    for start in range(lo_bits, hi_bits + 1, CHUNK):
        stop = min(start + CHUNK, hi_bits + 1)
        yield np.arange(start, stop, dtype=np.uint32).view(np.float32)


def bits32(x: float) -> int:
    return int(np.float32(x).view(np.uint32))


class Tally:
    """Max error, correctly rounded count, special-value mismatches over chunks."""

    def __init__(self) -> None:
        self.n = 0
        self.cr = 0
        self.max_err = 0.0
        self.worst = math.nan
        self.mismatches = 0

    def note(self) -> str:
        return (f"{self.n - self.cr} not correctly rounded; {self.mismatches} special-value "
                "mismatches")

    def add(self, x: np.ndarray, y: np.ndarray, ref: np.ndarray, ulp: np.ndarray,
            rounded: np.ndarray) -> None:
        finite = np.isfinite(rounded)
        # Inf/NaN results must be the same as the reference's, bit for bit up to NaN payload.
        same_special = (np.isnan(y) & np.isnan(rounded)) | (y == rounded)
        self.mismatches += int(np.count_nonzero(~finite & ~same_special))
        x, y, ref, ulp, rounded = x[finite], y[finite], ref[finite], ulp[finite], rounded[finite]
        err = np.abs(y.astype(ref.dtype) - ref) / ulp
        err = np.where(np.isfinite(y), err, np.inf)
        self.n += err.size
        self.cr += int(np.count_nonzero(y == rounded))
        if err.size:
            i = int(np.argmax(err))
            if err[i] > self.max_err:
                self.max_err, self.worst = float(err[i]), float(x[i])


def float32_exhaustive(name: str, ranges: list[tuple[int, int]], reference: Callable[..., Any],
                       inputs: str) -> Row:
    """``name``'s ufunc over every float32 bit pattern in ``ranges``, against ``reference``
    (a NumPy float64 function) of the float64 input."""
    u = fmath.ufunc(name)
    tally = Tally()
    total = sum(hi - lo + 1 for lo, hi in ranges)
    with np.errstate(all="ignore"), progress(f"{name}, every float32", total) as advance:
        for lo, hi in ranges:
            for x in float32_range(lo, hi):
                ref = reference(x.astype(np.float64))
                tally.add(x, u(x), ref, ulp32(ref), ref.astype(np.float32))
                advance(x.size)
    return Row(name, inputs, f"NumPy float64 {reference.__name__}", tally.n, tally.max_err,
               tally.cr / max(tally.n, 1), tally.worst, tally.note())


def float32_exp2(quick: bool) -> Row:
    if quick:  # a slice of each sign
        return float32_exhaustive("exp2_32", [(bits32(0.5), bits32(0.5) + 8 * CHUNK),
                                              (bits32(-100.0), bits32(-100.0) + 4 * CHUNK)],
                                  np.exp2, "2^27 float32 (quick)")
    return float32_exhaustive("exp2_32", [(0, bits32(128.0)), (bits32(-0.0), bits32(-150.0))],
                              np.exp2, "every float32 in [-150, 128]")


def float32_log2(quick: bool) -> Row:
    if quick:
        return float32_exhaustive("log2_32", [(1, 2 * CHUNK),
                                              (bits32(0.75), bits32(0.75) + 6 * CHUNK)],
                                  np.log2, "2^27 float32 (quick)")
    return float32_exhaustive("log2_32", [(1, bits32(FLT_MAX))], np.log2,
                              "every positive finite float32")


# ---------------------------------------------------------------------------------------------
# float64, sampled, against a wider reference
# ---------------------------------------------------------------------------------------------


def long_double_ok() -> bool:
    return np.finfo(np.longdouble).nmant >= 63


class Reference:
    """exp2/log2 (and their composition for pow) in more than float64 precision."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        if kind == "mpmath":
            import mpmath

            mpmath.mp.prec = 128
            self.mp = mpmath

    @property
    def name(self) -> str:
        return "np.longdouble (64-bit mantissa)" if self.kind == "longdouble" else "mpmath, 128 bit"

    def _mp_map(self, f: Callable[..., object], *xs: np.ndarray) -> np.ndarray:
        """f over mpf values; the result as long double (-> float64 error <= 2^-11 ulp) where
        that has 64 bits, else as a float64 pair hi + lo in an (n, 2) array."""
        mp = self.mp
        out = np.empty((xs[0].size, 2))
        for i, args in enumerate(zip(*(x.tolist() for x in xs), strict=True)):
            v = f(*(mp.mpf(a) for a in args))
            hi = float(v)
            lo = float(v - mp.mpf(hi)) if math.isfinite(hi) else 0.0
            out[i] = hi, lo
        return out

    def exp2(self, x: np.ndarray) -> np.ndarray:
        if self.kind == "longdouble":
            return np.exp2(x.astype(np.longdouble))
        return self._mp_map(lambda a: self.mp.power(2, a), x)

    def log2(self, x: np.ndarray) -> np.ndarray:
        if self.kind == "longdouble":
            return np.log2(x.astype(np.longdouble))
        return self._mp_map(lambda a: self.mp.log(a, 2), x)

    def pow(self, y: np.ndarray, w: np.ndarray) -> np.ndarray:
        if self.kind == "longdouble":
            return np.exp2(w.astype(np.longdouble) * np.log2(y.astype(np.longdouble)))
        return self._mp_map(lambda a, b: self.mp.power(a, b), y, w)


def ulp64_error(y: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(error in float64 ulps of the exact value's binade, the reference rounded to float64,
    a mask of the points whose reference is finite and normal or subnormal). ``ref`` is long
    double or an (n, 2) hi + lo pair."""
    if ref.ndim == 2:
        hi, lo = ref[:, 0], ref[:, 1]
        _, e = np.frexp(np.abs(hi))
        ulp = np.ldexp(1.0, np.maximum(e - 53, -1074))
        with np.errstate(all="ignore"):
            err = np.abs((y - hi) - lo) / ulp  # y - hi is exact (Sterbenz) near the answer
        return err, hi, np.isfinite(hi) & (np.abs(hi) <= np.finfo(np.float64).max)
    rounded = ref.astype(np.float64)
    _, e = np.frexp(np.abs(ref))
    ulp = np.ldexp(np.longdouble(1.0), np.maximum(e - 53, -1074))
    with np.errstate(all="ignore"):
        err = (np.abs(y.astype(np.longdouble) - ref) / ulp).astype(np.float64)
    ok = np.isfinite(ref) & (np.abs(ref) <= np.finfo(np.float64).max)
    return err, rounded, ok


def exp2_sample(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    k = rng.integers(-1074, 1024, n).astype(np.float64)
    return {
        "whole range": rng.uniform(-1075.0, 1024.0, n),
        "[-1, 1]": rng.uniform(-1.0, 1.0, n),
        "near 0": np.copysign(np.exp2(rng.uniform(-70.0, -1.0, n)), rng.uniform(-1, 1, n)),
        "near integers": k + np.copysign(np.exp2(rng.uniform(-44.0, -1.0, n)),
                                         rng.uniform(-1, 1, n)),
        "near k/32": np.round(rng.uniform(-1000, 1000, n) * 32) / 32
        + rng.uniform(-1e-9, 1e-9, n),
        "near overflow": rng.uniform(1023.0, 1024.0, n),
    }


def log2_sample(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    bits = rng.integers(1, 0x7FF0000000000000, n, dtype=np.int64)
    one_ulps = rng.integers(-(1 << 40), 1 << 40, n)
    return {
        "every binade (random bits)": bits.view(np.float64),
        "[0.5, 2]": rng.uniform(0.5, 2.0, n),
        "near 1": 1.0 + np.copysign(np.exp2(rng.uniform(-53.0, -4.0, n)), rng.uniform(-1, 1, n)),
        "1 +- 2^40 ulps": 1.0 + one_ulps * 2.0**-53,
        "near sqrt(2) 2^k": np.sqrt(2.0) * np.exp2(rng.integers(-1000, 1000, n).astype(float))
        * (1 + rng.uniform(-1e-6, 1e-6, n)),
        "subnormal x": rng.integers(1, 1 << 52, n, dtype=np.int64).view(np.float64),
    }


def float64_function(name: str, sample: dict[str, np.ndarray], ref: Reference,
                     reference: Callable[[np.ndarray], np.ndarray]) -> list[Row]:
    u = fmath.ufunc(name)
    rows = []
    total = sum(x.size for x in sample.values())
    with np.errstate(all="ignore"), progress(f"{name}, {total:,} points", total) as advance:
        for label, x in sample.items():
            n_all = x.size
            errs, crs, worst = 0.0, 0, math.nan
            count = 0
            for start in range(0, n_all, 1 << 20):
                xs = x[start:start + (1 << 20)]
                y = u(xs)
                r = reference(xs)
                err, rounded, ok = ulp64_error(y, r)
                err, y, rounded, xs_ok = err[ok], y[ok], rounded[ok], xs[ok]
                if name == "exp2_64":  # the subnormal results are allowed one more rounding
                    normal = np.abs(rounded) >= 2.0**-1022
                    err, y, rounded, xs_ok = err[normal], y[normal], rounded[normal], xs_ok[normal]
                count += err.size
                crs += int(np.count_nonzero(y == rounded))
                if err.size and err.max() > errs:
                    i = int(np.argmax(err))
                    errs, worst = float(err[i]), float(xs_ok[i])
                advance(xs.size)
            rows.append(Row(name, label, ref.name, count, errs, crs / max(count, 1), worst))
    return rows


def exp2_subnormal(ref: Reference, rng: np.random.Generator, n: int) -> Row:
    """exp2_64 where 2^x is subnormal: error in units of the subnormal grid (2^-1074)."""
    x = rng.uniform(-1075.0, -1022.0, n)
    with np.errstate(under="ignore"):
        y = fmath.ufunc("exp2_64")(x)
    if ref.kind == "mpmath":  # 2^(x + 1074): the result in units of 2^-1074, as hi + lo
        r = ref.exp2(x + 1074.0)  # x + 1074 is exact here
        err = np.abs((np.ldexp(y, 1074) - r[:, 0]) - r[:, 1])
        rounded = np.ldexp(r[:, 0], -1074)  # (only to tell the subnormal results)
    else:
        r = ref.exp2(x)
        err = (np.abs(y.astype(np.longdouble) - r) / np.longdouble(2.0) ** -1074).astype(float)
        rounded = r.astype(np.float64)
    sub = np.abs(rounded) < 2.0**-1022
    i = int(np.argmax(np.where(sub, err, 0)))
    return Row("exp2_64", "subnormal results (error in 2^-1074)", ref.name,
               int(sub.sum()), float(err[i]), float(np.mean(err[sub] < 0.5)),
               float(x[i]), "double rounding allowed: <= 1")


def pow_rows(ref: Reference, rng: np.random.Generator, n: int) -> list[Row]:
    """pow_64 over LIT's range: y in (0, FLT_MAX] (log-uniform over the float32 binades, and
    near 1), |w| <= 128; error in float64 ulps and relative to |w log2 y|."""
    u = fmath.ufunc("pow_64")
    y = np.concatenate([np.exp2(rng.uniform(-149.0, 128.0, n)),
                        1.0 + rng.uniform(-0.01, 0.01, n // 4), rng.uniform(0.0, 1.0, n // 4)])
    y = np.minimum(y, FLT_MAX)
    w = np.concatenate([rng.uniform(-128.0, 128.0, n), rng.uniform(-128.0, 128.0, n // 4),
                        rng.uniform(-2.0, 2.0, n // 4)])
    y, w = y[y > 0], w[y > 0]
    errs, worst, crs, count, per_p = 0.0, math.nan, 0, 0, 0.0
    with np.errstate(all="ignore"), progress(f"pow_64, {y.size:,} points", y.size) as advance:
        for start in range(0, y.size, 1 << 18):
            ys, ws = y[start:start + (1 << 18)], w[start:start + (1 << 18)]
            out = u(ys, ws)
            err, rounded, ok = ulp64_error(out, ref.pow(ys, ws))
            ok &= np.abs(rounded) >= 2.0**-1022
            err, out, rounded, ys, ws = err[ok], out[ok], rounded[ok], ys[ok], ws[ok]
            p = np.abs(ws * np.log2(ys))
            count += err.size
            crs += int(np.count_nonzero(out == rounded))
            if err.size:
                i = int(np.argmax(err))
                if err[i] > errs:
                    errs, worst = float(err[i]), float(ys[i])
                per_p = max(per_p, float(np.max(err / np.maximum(p, 1.0))))
            advance(ys.size)
    note = f"max err / max(1, |w log2 y|) = {per_p:.3f} ulp"
    if ref.kind == "longdouble":
        note += "; reference itself good to ~|w log2 y| 2^-11 ulp"
    return [Row("pow_64", "y in (0, FLT_MAX], abs(w) <= 128, normal results", ref.name, count,
                errs, crs / max(count, 1), worst, note)]


def pow32_row(ref: Reference, rng: np.random.Generator, n: int) -> Row:
    """pow_32 (fast's LIT power) over LIT's range with float32 inputs: error in float32 ulps
    of the exact power, for results that are normal float32 values."""
    u = fmath.ufunc("pow_32")
    y = np.concatenate([np.exp2(rng.uniform(-149.0, 128.0, n)),
                        1.0 + rng.uniform(-0.01, 0.01, n // 4), rng.uniform(0.0, 1.0, n // 4)])
    y = np.minimum(y, FLT_MAX).astype(np.float32)
    w = np.concatenate([rng.uniform(-128.0, 128.0, n), rng.uniform(-128.0, 128.0, n // 4),
                        rng.uniform(-2.0, 2.0, n // 4)]).astype(np.float32)
    y, w = y[y > 0], w[y > 0]
    tally = Tally()
    with np.errstate(all="ignore"), progress(f"pow_32, {y.size:,} points", y.size) as advance:
        for start in range(0, y.size, 1 << 18):
            ys, ws = y[start:start + (1 << 18)], w[start:start + (1 << 18)]
            exact = ref.pow(ys.astype(np.float64), ws.astype(np.float64))
            rounded = np.asarray(exact, dtype=np.float32)
            normal = np.abs(rounded) >= np.float32(2.0**-126)
            out = u(ys, ws)
            tally.add(ys[normal], out[normal], exact[normal], ulp32(exact[normal]),
                      rounded[normal])
            advance(ys.size)
    return Row("pow_32", "float32 y in (0, FLT_MAX], abs(w) <= 128, normal results", ref.name,
               tally.n, tally.max_err, tally.cr / max(tally.n, 1), tally.worst, tally.note())


# ---------------------------------------------------------------------------------------------
# Throughput
# ---------------------------------------------------------------------------------------------


def throughput() -> list[tuple[str, float, float]]:
    rng = np.random.default_rng(7)
    x64 = rng.uniform(-100.0, 100.0, 10**6)
    p64 = np.exp2(rng.uniform(-100.0, 100.0, 10**6))
    x32, p32 = x64.astype(np.float32), p64.astype(np.float32)

    def rate(f: Callable[..., np.ndarray], *args: np.ndarray) -> float:
        f(*args)
        best = math.inf
        for _ in range(15):
            t = time.perf_counter()
            f(*args)
            best = min(best, time.perf_counter() - t)
        return args[0].size / best

    w = rng.uniform(-128.0, 128.0, 10**6)
    with np.errstate(all="ignore"):
        return [
            ("exp2_64 / np.exp2 (float64)", rate(fmath.ufunc("exp2_64"), x64), rate(np.exp2, x64)),
            ("log2_64 / np.log2 (float64)", rate(fmath.ufunc("log2_64"), p64), rate(np.log2, p64)),
            ("exp2_32 / np.exp2 (float32)", rate(fmath.ufunc("exp2_32"), x32), rate(np.exp2, x32)),
            ("log2_32 / np.log2 (float32)", rate(fmath.ufunc("log2_32"), p32), rate(np.log2, p32)),
            ("pow_64 / np.power (float64)", rate(fmath.ufunc("pow_64"), p64, w),
             rate(np.power, p64, w)),
        ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a small run (seconds)")
    parser.add_argument("--reference", choices=("auto", "longdouble", "mpmath"), default="auto",
                        help="the float64 reference (auto: long double where it has 64 bits)")
    parser.add_argument("--no-bench", action="store_true", help="skip the throughput numbers")
    args = parser.parse_args(argv)

    kind = args.reference
    if kind == "auto":
        kind = "longdouble" if long_double_ok() else "mpmath"
    if kind == "longdouble" and not long_double_ok():
        parser.error("np.longdouble has no 64-bit mantissa here; use --reference mpmath")
    try:
        ref = Reference(kind)
    except ImportError:
        print("mpmath is needed for the float64 reference here (pip install mpmath)",
              file=sys.stderr)
        return 2
    # mpmath is slow: fewer points.
    n64 = (20_000 if args.quick else 1_500_000) if kind == "longdouble" else (
        2_000 if args.quick else 100_000)

    t0 = time.perf_counter()
    rng = np.random.default_rng(20240601)
    print(f"vpasm.sim.fmath accuracy ({'quick' if args.quick else 'full'} run); float32 "
          "reference: NumPy's float64 exp2/log2 of the float64 input (within ~1 float64 ulp, "
          f"so float32 errors are known to ~2^-28 ulp); float64 reference: {ref.name}.",
          flush=True)
    rows = [float32_exp2(args.quick), float32_log2(args.quick)]
    rows += float64_function("exp2_64", exp2_sample(rng, n64), ref, ref.exp2)
    rows.append(exp2_subnormal(ref, rng, n64))
    rows += float64_function("log2_64", log2_sample(rng, n64), ref, ref.log2)
    rows += pow_rows(ref, rng, n64)
    rows.append(pow32_row(ref, rng, n64))

    print()
    print("| function | inputs | reference | points | max error (ulp) | correctly rounded "
          "| worst input | note |")
    print("| --- | --- | --- | ---: | ---: | ---: | --- | --- |")
    for r in rows:
        cr = "" if r.correctly_rounded is None else f"{100 * r.correctly_rounded:.4f}%"
        print(f"| {r.function} | {r.inputs} | {r.reference} | {r.points:,} | {r.max_ulp:.4f} "
              f"| {cr} | {r.worst_input!r} | {r.note} |")
    print("\nulp: of the exact value's binade, in the result's format. 'Correctly rounded': "
          "equal to the reference rounded to that format (the reference's own error makes this "
          "uncertain within ~2^-10 ulp of a midpoint).")
    if not args.no_bench:
        print("\n| ufunc, 1e6 elements | vpasm.sim.fmath (M elements/s) | NumPy (M elements/s) |")
        print("| --- | ---: | ---: |")
        for label, ours, numpy_rate in throughput():
            print(f"| {label} | {ours / 1e6:.0f} | {numpy_rate / 1e6:.0f} |")
        print("\nNumPy's own functions are CPU-dependent (SVML on AVX-512): the reason vpasm "
              "does not use them.")
    print(f"\n({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
