"""The numerics policies: one registry, each policy's traits as data, its arithmetic in one module.

A policy is a `Policy`: its traits (storage dtype, how outside values are conditioned, the zero
rule, how NaNs come out, its rounding, whether OpenGL can run it, whether it models a machine)
and the module that states its arithmetic once, as scalar functions (one vertex, one value at
a time) in an explicit table ``OPS = {step: function}``. Every tier is derived from that table:
the compiled kernels call the functions (`vpasm.sim.backends.fused`), the NumPy plan and the
reference executor run them over arrays (`vpasm.sim.policies.arrays`, reached as
`vpasm.sim.numerics.get`), so no tier restates any of it.

This module is the only one that names a policy. Everything else asks it: `names`, `get`,
`machine`, and the traits. It imports no numba: listing the policies (the command line's
choices, the page's menu) costs nothing; a policy's module is imported when its arithmetic is
first needed, and its table is checked then (`Policy.ops`).

Adding a policy is one module (its scalar functions and ``OPS``) and one `register` call
(spec/ISA.md, "Adding a policy").
"""

from __future__ import annotations

import importlib
import threading
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

import numpy as np

#: The operations every policy states (a plan step each, `vpasm.sim.backends.plan.Step`):
#: ``condition`` brings an outside value (attribute, program parameter) into the machine;
#: ``exp``, ``log`` return three values, ``lit`` two (destination.y and .z); ``arl`` an int32.
REQUIRED = ("condition", "neg", "add", "sub", "mul", "min", "max", "slt", "sge", "abs",
            "rcp", "rsq", "rcc", "exp", "log", "lit", "arl")
#: Operations a policy may state as primitives of its own; without them `Arithmetic` composes
#: ``mad`` and the dot products from ``mul`` and ``add`` (each product and each sum rounded, left
#: to right). The NV2A adds a dot product's terms in one step, so it states them.
#: ``lit_y``/``lit_base``/``lit_general``/``lit_round`` let a kernel multiply out a constant
#: integer LIT power inline (`fused`): a policy whose power is not ``int_power`` leaves them out.
#: ``lit_wide_base`` and ``lit_wide`` let it multiply out any other constant integer power
#: where the product decides the answer of the policy's own power (`fused`): ``lit_wide_base(y)``
#: is the float64 base, ``lit_wide(x, base, g)`` (g the product) destination.y and .z and
#: whether g decided .z (spec's `lit_decided`, nv2a's `_lit_decided`).
OPTIONAL = ("mad", "dp3", "dp4", "dph", "lit_y", "lit_base", "lit_general", "lit_round",
            "lit_wide_base", "lit_wide")
#: How many values each operation returns (all others one).
OUTPUTS = {"exp": 3, "log": 3, "lit": 2, "lit_wide": 3}
#: How many operands each operation takes.
ARITY = {"condition": 1, "neg": 1, "add": 2, "sub": 2, "mul": 2, "min": 2, "max": 2, "slt": 2,
         "sge": 2, "abs": 1, "rcp": 1, "rsq": 1, "rcc": 1, "exp": 1, "log": 1, "lit": 3,
         "arl": 1, "mad": 3, "dp3": 6, "dp4": 8, "dph": 7, "lit_y": 1, "lit_base": 1,
         "lit_general": 2, "lit_round": 1, "lit_wide_base": 1, "lit_wide": 3}


@dataclass(frozen=True)
class Policy:
    """A numerics policy: its traits, and the module whose ``OPS`` table is its arithmetic."""

    name: str
    module: str  # the module stating the arithmetic (imported on first use)
    description: str  # one line, for the documentation and the reports
    dtype: np.dtype[Any]
    #: "ftz": denormals flushed to zero (sign kept) as values are loaded; "raw": bits kept
    #: (the machine decides per operation); "cast": converted to ``dtype`` and kept.
    conditioning: str
    zero_rule: bool  # 0 * x = +0 for every x (Inf and NaN too)
    #: The bits of a NaN an operation makes: one pattern (0x7FC00000 for the spec's +NaN), or
    #: None where they are the host's (a run's outputs are then made canonical at the end, so
    #: that they do not depend on how the vertices were chunked).
    nan_bits: int | None
    rounding: str  # "toward-zero", "nearest", "nv2a" (the machine's adder)
    gl: bool  # the GL backend can run it (GLSL's float32, with or without the spec's rules)
    machine: bool = False  # models a real machine's bits (the Xbox's NV2A)
    #: spec's add/sub/mul may run on the CPU's own round-toward-zero mode in a kernel (x86-64
    #: MXCSR): the module's ``HARDWARE_OPS`` table.
    hardware_mode: bool = False
    _loaded: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def arithmetic(self) -> ModuleType:
        """The policy's module, imported and its table checked (once)."""
        mod = self._loaded.get("module")
        if mod is None:
            with _LOCK:
                mod = self._loaded.get("module")
                if mod is None:
                    mod = importlib.import_module(self.module)
                    check_table(self.name, mod)
                    self._loaded["module"] = mod
        return mod

    @property
    def ops(self) -> dict[str, Any]:
        """``{operation: scalar function}``: the explicit table of the policy's module."""
        return self.arithmetic.OPS  # type: ignore[no-any-return]

    def has(self, op: str) -> bool:
        return op in self.ops

    @property
    def canonical_outputs(self) -> bool:
        """Whether a run's outputs get their NaNs made canonical at the end (see nan_bits)."""
        return self.nan_bits is None


_LOCK = threading.RLock()
_REGISTRY: dict[str, Policy] = {}


def check_table(name: str, module: ModuleType) -> None:
    """A policy module's ``OPS`` must state every required operation with a callable, and
    nothing the registry does not know; checked when the module is loaded, so a missing
    function fails at once, not when some kernel is lowered."""
    ops = getattr(module, "OPS", None)
    if not isinstance(ops, dict):
        raise TypeError(f"policy {name!r}: {module.__name__} has no OPS table")
    missing = [op for op in REQUIRED if op not in ops]
    unknown = [op for op in ops if op not in REQUIRED and op not in OPTIONAL]
    if missing or unknown:
        raise TypeError(f"policy {name!r}: OPS lacks {missing} / has unknown {unknown}")
    for op, fn in ops.items():
        if not callable(fn):
            raise TypeError(f"policy {name!r}: OPS[{op!r}] is not a function")


def register(policy: Policy) -> Policy:
    """Add ``policy`` to the registry (a name may be registered once; `unregister` for
    tests)."""
    with _LOCK:
        if policy.name in _REGISTRY:
            raise ValueError(f"a numerics policy {policy.name!r} is already registered")
        _REGISTRY[policy.name] = policy
    return policy


def unregister(name: str) -> None:
    """Remove a policy (tests that register one of their own)."""
    with _LOCK:
        _REGISTRY.pop(name, None)


def names() -> tuple[str, ...]:
    """The registered policies' names, in registration order (the first is the default)."""
    return tuple(_REGISTRY)


def get(name: str) -> Policy:
    """The policy called ``name``; ValueError naming the choices otherwise."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown numerics policy {name!r}: choose one of "
                         f"{', '.join(names())}") from None


def default() -> str:
    """The default policy: the first registered (the spec's own)."""
    return names()[0]


def machine() -> str | None:
    """The policy that models the real machine (for "how far is this from the Xbox?"), if any."""
    return next((p.name for p in _REGISTRY.values() if p.machine), None)


def reference() -> str:
    """The ground truth the others are measured against: the float64 policy."""
    return next(p.name for p in _REGISTRY.values() if p.dtype == np.float64)


def gl_names() -> tuple[str, ...]:
    """The policies the GL cross-check can run."""
    return tuple(p.name for p in _REGISTRY.values() if p.gl)


def describe() -> dict[str, str]:
    """``{name: one-line description}`` for every policy."""
    return {p.name: p.description for p in _REGISTRY.values()}


_F32, _F64 = np.dtype(np.float32), np.dtype(np.float64)

# The built-in policies, each one entry (their arithmetic: the module named).
register(Policy(
    "spec", "vpasm.sim.policies.spec",
    "float32 as §2.14.1.11 demands: round toward zero, denormals flushed, 0*x=+0, "
    "canonical +NaN, SLT/SGE total order; bit-reproducible",
    _F32, conditioning="ftz", zero_rule=True, nan_bits=0x7FC00000, rounding="toward-zero",
    gl=True, hardware_mode=True))
register(Policy(
    "fast", "vpasm.sim.policies.fast",
    "plain IEEE float32: round to nearest, denormals kept, IEEE 0*Inf=NaN; fastest",
    _F32, conditioning="cast", zero_rule=False, nan_bits=None, rounding="nearest", gl=True))
register(Policy(
    "exact", "vpasm.sim.policies.exact",
    "float64 with exact transcendentals, round to nearest, denormals kept, spec's semantic "
    "rules (0*x=+0, +NaN, total order, LIT clamp); the ground truth",
    _F64, conditioning="cast", zero_rule=True, nan_bits=0x7FF8000000000000,
    rounding="nearest", gl=False))
register(Policy(
    "nv2a", "vpasm.sim.policies.nv2a",
    "the Xbox's NV2A as measured on the machine: the 29-bit-window adder, MAD not fused, "
    "raw bits in moves and compares, NaN 0x7FFFFFFF, the ILU's own results",
    _F32, conditioning="raw", zero_rule=True, nan_bits=0x7FFFFFFF, rounding="nv2a",
    gl=False, machine=True))
