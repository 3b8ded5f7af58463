"""Shared fixtures and hypothesis profiles."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

sys.path.insert(0, str(Path(__file__).parent))

# CI explores a fixed, larger sample (derandomized: a landing is judged on reproducible
# examples); a developer's runs draw new examples every time and keep exploring.
settings.register_profile("ci", max_examples=150, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", max_examples=60, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") == "true" else "dev")

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = ROOT / "programs"


@pytest.fixture(autouse=True)
def _require_gl(request: pytest.FixtureRequest) -> None:
    """Tests marked ``gl`` need an OpenGL context: they skip without one on a user's machine,
    but under CI=true a missing context fails them (a skipped GL test in CI is a failure)."""
    if request.node.get_closest_marker("gl") is None:
        return
    from vpasm.sim.backends.gl import gl_available

    ok, why = gl_available()
    if not ok:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true but the GL backend cannot run: {why}")
        pytest.skip(f"no OpenGL context: {why}")
