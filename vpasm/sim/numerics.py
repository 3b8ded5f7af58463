"""The numerics policies as the executors use them: on arrays, by name.

Each policy is stated once, as scalar functions in its own module under `vpasm.sim.policies`
(the registry: traits as data, ``names()``, ``get()``); `vpasm.sim.policies.arrays` derives
the array form every executor computes with. This module is that form's front door: ``get``
gives a policy's `Numerics` (its operations on arrays), and the policies' constants are
re-exported for the code that reads them.
"""

from __future__ import annotations

from .policies import arrays, describe, names
from .policies import get as _policy
from .policies.arrays import Numerics, quiet
from .policies.constants import (
    ARL_MAX,
    ARL_MIN,
    CANONICAL_NAN,
    CANONICAL_NAN_BITS,
    FLT_MAX,
    FLT_MIN,
    INT_POWER_MAX,
    LIT_POWER_MAX,
    RCC_MAX,
    RCC_MIN,
    int_power_steps,
    is_small_integer,
)

__all__ = ["ARL_MAX", "ARL_MIN", "CANONICAL_NAN", "CANONICAL_NAN_BITS",
           "FLT_MAX", "FLT_MIN", "INT_POWER_MAX", "LIT_POWER_MAX",
           "RCC_MAX", "RCC_MIN", "Numerics", "get", "int_power_steps", "is_small_integer",
           "quiet"]


def get(name: str) -> Numerics:
    """The policy called ``name`` on arrays; ValueError naming the choices otherwise."""
    return arrays.of(_policy(name))


def __getattr__(attr: str) -> object:
    """``NAMES``, ``DESCRIPTIONS``, ``MACHINE`` (the registry's, read when asked, so a policy
    registered later shows) and ``SPEC``/``FAST``/``EXACT``-style upper-case names of the
    registered policies."""
    from . import policies

    if attr == "NAMES":
        return names()
    if attr == "DESCRIPTIONS":
        return describe()
    if attr == "MACHINE":
        return policies.machine()
    if attr.lower() in names():
        return get(attr.lower())
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")
