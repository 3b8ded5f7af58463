"""The simulator: programs run over every vertex of a mesh.

`numerics` holds the three policies (spec, fast, exact) that define every instruction's
arithmetic, `fmath` vpasm's own exp2/log2/pow, `fpenv` the CPU's rounding mode; `backends` the
executors (reference, simd with its NumPy plan and compiled tier, gl); `runtime` the front end
that checks a run's inputs (`vpasm.run`) and `tracing` the per-instruction view of one.
"""
