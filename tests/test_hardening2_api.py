"""Issue 27, item 4: the public API raises only the project's errors (`vpasm.VPError`), whatever
it is given: the cases the fuzzing campaign found, then every public function with each
argument in turn replaced by a hostile value."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import vpasm
from vpasm.asm import nv2a

PASS = "!!VP1.0\nMOV o[HPOS], v[0];\nEND\n"
STATE = "!!VSP1.0\nMOV c[0], v[0];\nEND\n"


@pytest.mark.parametrize("call", [
    lambda: nv2a.decode([[0, 0, 0, 1]], version=3),
    lambda: nv2a.decode([[0, 0, 0, 1]], attributes=7),
    lambda: nv2a.read("\ud800", "c"),
    lambda: nv2a.read("0x0, \ud800", "hex"),
    lambda: nv2a.read(None, "bin"),
    lambda: nv2a.read(["0x0"], "bin"),
    lambda: nv2a.write(None, "c"),
    lambda: nv2a.format_for(None),
    lambda: vpasm.perspective(None, 1, 1, 10),
    lambda: vpasm.perspective(45, "1", 1, 10),
    lambda: vpasm.look_at("abc", (0, 0, 0), (0, 1, 0)),
    lambda: vpasm.look_at((0, 0, 3), None, (0, 1, 0)),
    lambda: vpasm.ortho(-1, 1, -1, 1, True, 10),
    lambda: vpasm.track_matrix([["a"] * 4] * 96, 0, np.eye(4)),
    lambda: nv2a.lower(None),
    lambda: nv2a.to_vsh(None),
], ids=["decode-version", "decode-attributes", "read-surrogate", "read-hex-surrogate",
        "read-bin-None", "read-bin-list", "write-None", "format_for-None",
        "perspective-None", "perspective-str", "look_at-str", "look_at-None", "ortho-bool",
        "track_matrix-strings", "lower-None", "to_vsh-None"])
def test_hardening2_item04_reported_calls_raise_vperror(call: Callable[[], Any]) -> None:
    with pytest.raises(vpasm.VPError) as info:
        call()
    assert str(info.value).strip(), "the error says what is wrong"


def test_hardening2_item04_surrogate_is_the_parsers_bad_character() -> None:
    with pytest.raises(vpasm.ProgramError) as info:
        nv2a.read("0x0,\n\ud800", "c")
    d = info.value.diagnostics[0]
    assert (d.code, d.line, d.column) == ("bad-character", 2, 1)


def test_hardening2_item04_matrix_errors_stay_value_errors_for_old_callers() -> None:
    # Callers that caught ValueError / TypeError before keep working: the new error is both.
    with pytest.raises(ValueError, match="coincide"):
        vpasm.look_at((0, 0, 0), (0, 0, 0), (0, 1, 0))
    with pytest.raises(TypeError):
        vpasm.track_matrix(None, "0", np.eye(4))
    with pytest.raises(vpasm.InputError):
        vpasm.perspective(45, 1, -1, 10)


HOSTILE: list[Any] = [None, "abc", "\ud800", "\x00", "a" * 300, ["0x0"], [None], 3, -1, 1.5,
                      True, 2 ** 70, float("nan"), b"\x00", [[0, 0, 0, 1]], {}, object(),
                      np.ones((2, 2))]


def _public_calls(tmp_path: Path) -> dict[str, tuple[Callable[..., Any], list[Any]]]:
    prog = vpasm.parse(PASS)
    mc = nv2a.encode(prog)
    return {
        "parse": (vpasm.parse, [PASS]), "check": (vpasm.check, [PASS]),
        "format": (vpasm.format, [PASS]),
        "run": (vpasm.run, [PASS, {"OPOS": np.ones((2, 4))}, None, None, "spec", "simd", None]),
        "run_to": (vpasm.run_to, [tmp_path / "o", PASS, {"OPOS": np.ones((2, 4))}, None, None,
                                  "spec", "simd", None]),
        "run_state_program": (vpasm.run_state_program, [STATE, None, (0, 0, 0, 1), "spec"]),
        "trace": (vpasm.trace, [PASS, {"OPOS": (1, 2, 3, 4)}, None, "spec"]),
        "check_finite": (vpasm.check_finite, [PASS, {"OPOS": np.ones((2, 4))}]),
        "look_at": (vpasm.look_at, [(0, 0, 3), (0, 0, 0), (0, 1, 0)]),
        "perspective": (vpasm.perspective, [45, 1, 1, 10]),
        "ortho": (vpasm.ortho, [-1, 1, -1, 1, 1, 10]),
        "track_matrix": (vpasm.track_matrix, [None, 0, np.eye(4), "identity"]),
        "nv2a.decode": (nv2a.decode, [mc.words]),
        "nv2a.encode": (nv2a.encode, [prog]),
        "nv2a.read": (nv2a.read, [nv2a.write(mc, "c"), "c", "<m>"]),
        "nv2a.write": (nv2a.write, [mc, "c"]),
        "nv2a.listing": (nv2a.listing, [mc.words]),
        "nv2a.format_for": (nv2a.format_for, ["x.c", None]),
    }


def test_hardening2_item04_every_argument_hostile_raises_only_vperror(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # run_to("abc", ...) is a folder here, not in the checkout
    escaped = []
    for name, (fn, args) in _public_calls(tmp_path).items():
        for i in range(len(args)):
            for value in HOSTILE:
                given = list(args)
                given[i] = value
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        fn(*given)
                except vpasm.VPError:
                    pass
                except Exception as exc:
                    escaped.append(f"{name} argument {i} = {value!r:.30}: "
                                   f"{type(exc).__name__}: {exc}"[:200])
    assert not escaped, "\n".join(escaped)
