"""Issue 27 item 19: the six mutants of the core that survived `make test`, each now a test
that kills it (the mutant named in each docstring was applied by hand and this test failed)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest

import vpasm
from vpasm.asm import nv2a
from vpasm.asm.nv2a.layout import FIELDS, ILU_OPS
from vpasm.scene.files import SceneError, loads_scene
from vpasm.sim import fmath

GL_LIGHT_SCENE = """
program = "builtin:gl_light"
layout = "gl_light"
[camera]
eye = [0.0, 0.0, 4.0]
[light]
position = [0.3, 0.8, 1.0, 0.0]
{extra}
[material]
diffuse = [0.8, 0.3, 0.25]
[[objects]]
mesh = {{ kind = "uv_sphere", stacks = 6, slices = 8 }}
"""


def _scene(extra: str):  # type: ignore[no-untyped-def]
    return loads_scene(GL_LIGHT_SCENE.format(extra=extra))


def test_hardening2_item19_infinite_light_ignores_attenuation() -> None:
    """OpenGL applies no attenuation to an infinite light (w = 0): c[13] = (1, 0, 0, 0)
    whatever the scene's attenuation, and the picture is the unattenuated one. Mutant killed:
    the `if light.infinite` branch of layouts._fill_gl_light writing the attenuation."""
    plain, attenuated = _scene(""), _scene("attenuation = [2.0, 0.5, 0.25]")
    obj = attenuated.objects[0]
    c = attenuated.constants(obj)
    assert c[13].tolist() == [1.0, 0.0, 0.0, 0.0]
    a, b = plain.run(plain.objects[0])["COL0"], attenuated.run(obj)["COL0"]
    assert np.ptp(a[:, :3]) > 0.1  # lit: the comparison means something
    assert np.array_equal(a, b)


def test_hardening2_item19_spot_cutoff_90_loads() -> None:
    """90 degrees is the widest spotlight (GL accepts [0, 90] and 180). Mutant killed:
    `90.0 < cutoff` -> `90.0 <= cutoff` in files._cutoff."""
    s = _scene("spot_cutoff = 90.0\nspot_direction = [0.0, 0.0, -1.0]")
    assert s.lights[0].spot_cutoff == 90.0
    assert abs(s.constants(s.objects[0])[14, 3]) < 1e-15  # cos 90 degrees
    with pytest.raises(SceneError, match="spot_cutoff"):
        _scene("spot_cutoff = 90.5")


def _multiplied_out(y: np.ndarray, k: int) -> np.ndarray:
    """y^16 as four float32 squarings (round to nearest), 1 / y^16 for k = -16: written out
    here, independent of numerics.int_power_steps."""
    with np.errstate(all="ignore"):
        p = y.astype(np.float32)
        for _ in range(4):
            p = p * p
        return np.float32(1.0) / p if k < 0 else p


TIERS = [("reference", {}), ("simd", {"jit": "never"}), ("simd", {"jit": "always"})]


@pytest.mark.parametrize("k", [16, -16])
@pytest.mark.parametrize("per_vertex", [True, False], ids=["per-vertex", "constant"])
@pytest.mark.parametrize(("backend", "options"), TIERS, ids=["reference", "plan", "compiled"])
def test_hardening2_item19_lit_power_16_multiplied_out_under_fast(
        k: int, per_vertex: bool, backend: str, options: dict) -> None:
    """Under fast, LIT's power of exactly +-16 is multiplied out (the limit is inclusive), on
    every tier, as a per-vertex w and as a constant: bit for bit the four squarings. Mutants
    killed: `<=` -> `<` in numerics.is_small_integer (constant w), in numerics._powers'
    per-vertex test, and in backends.scalar._small_integer (compiled tier)."""
    rng = np.random.default_rng(16)
    n = 700
    y = rng.uniform(0.6, 1.6, n).astype(np.float32)
    v1 = np.stack([np.ones(n), y, np.zeros(n), np.full(n, k)], axis=1).astype(np.float32)
    if per_vertex:
        src = "!!VP1.0\nLIT o[TEX0], v[1];\nMOV o[HPOS], v[0];\nEND"
        consts = None
    else:
        src = "!!VP1.0\nMOV R0, v[1];\nMOV R0.w, c[5].w;\nLIT o[TEX0], R0;\nMOV o[HPOS], v[0];\nEND"
        consts = {5: [0.0, 0.0, 0.0, float(k)]}
    expected = _multiplied_out(y, k)
    for rows in (n, 1):  # one vertex: the reference's w is a single value there
        out = vpasm.run(src, {1: v1[:rows]}, consts, ["TEX0"], "fast", backend, rows,
                        **options)["TEX0"]
        assert np.array_equal(out[:, 2].view(np.uint32), expected[:rows].view(np.uint32))
    # fast's general power (the path the mutants take) differs from the squarings for some y
    general = fmath.ufunc("pow_32")(y, np.full(n, k, dtype=np.float32))
    assert not np.array_equal(general, expected)


def test_hardening2_item19_check_finite_skips_dead_inf() -> None:
    """check_finite names the live instruction that makes the first non-finite output, not a
    dead one that makes Inf before it (R5 is never read; R2.y is not). Mutant killed: the
    `if not live: continue` in tracing.check_finite (and reading every component instead of
    the live ones)."""
    src = ("!!VP1.0\n"
           "RCP R5.x, c[0].x;\n"          # line 2: 1/0 = Inf, dead
           "MUL R2, v[1], c[1];\n"         # line 3: R2.y = Inf, but only R2.x is read
           "RCP R1.x, v[1].z;\n"           # line 4: 1/0 = Inf, live: the culprit
           "ADD o[HPOS], R1.xxxx, R2.x;\n"
           "END\n")
    attrs = {1: np.array([[1.0, 2.0, 0.0, 1.0]] * 3, dtype=np.float32)}
    consts = {0: [0.0, 0.0, 0.0, 0.0], 1: [1.0, np.inf, 1.0, 1.0]}
    report = vpasm.check_finite(src, attrs, consts)
    assert report.counts["HPOS"] == 3 and report.first_vertex == 0
    assert report.first_step is not None
    assert report.first_step.line == 4 and report.first_step.index == 2


def test_hardening2_item19_decode_replicates_scalar_swizzle() -> None:
    """A scalar operation reads the x of its swizzled operand: decoding replicates that
    component, as the parser does for `RCP R0.x, R1.y`, whatever the microcode's other
    swizzle fields hold. Mutant killed: dropping the replication in nv2a.decode._source."""
    parsed = vpasm.parse("!!VP1.0\nRCP R0.x, R1.y;\nMOV o[HPOS], R0;\nEND")
    words = [list(w) for w in nv2a.encode(parsed).words]
    slot = next(w for w in words if FIELDS["ILU"].get(w) == ILU_OPS["RCP"])
    for comp, sel in zip("YZW", (3, 0, 2), strict=True):  # junk in the unread fields
        FIELDS[f"C_SWZ_{comp}"].put(slot, sel)
    decoded = nv2a.decode(words)
    rcp = next(i for i in decoded.instructions if i.opcode == "RCP")
    assert rcp.srcs[0].swizzle == parsed.instructions[0].srcs[0].swizzle == (1, 1, 1, 1)


# -- survivors of `make mutate` (tests/mutate.py) over vpasm/scene/layouts.py ----------------

def test_hardening2_mutate_gl_light_products_and_normal_matrix() -> None:
    """gl_light's ambient product sits in c[17] (a light with ambient makes it non-zero) and
    the inverse transpose of the modelview is tracked at c[8..11]. Mutants killed: c[17] ->
    c[18] in _fill_gl_light, the track address 8 -> 9."""
    s = _scene("ambient = [0.1, 0.2, 0.3]")
    obj = s.objects[0]
    c = s.constants(obj)
    np.testing.assert_allclose(c[17, :3], np.array(s.material.ambient[:3]) * [0.1, 0.2, 0.3])
    modelview = s.view @ obj.model
    np.testing.assert_allclose(c[8:12], np.linalg.inv(modelview).T, atol=1e-12)


MVP_PROGRAM = ("!!VP1.0\nDP4 o[HPOS].x, c[0], v[OPOS];\nDP4 o[HPOS].y, c[1], v[OPOS];\n"
               "DP4 o[HPOS].z, c[2], v[OPOS];\nDP4 o[HPOS].w, c[3], v[OPOS];\n"
               "MOV o[COL0], c[4];\nEND\n")


def _mvp_scene(folder: str, layout: str, extra: str = ""):  # type: ignore[no-untyped-def]
    (Path(folder) / "mvp.vp").write_text(MVP_PROGRAM)
    text = GL_LIGHT_SCENE.format(extra="").replace('layout = "gl_light"', f'layout = "{layout}"')
    text = text.replace('"builtin:gl_light"', '"mvp.vp"').replace("[camera]", extra + "[camera]")
    return loads_scene(text, "mvp.toml", folder)


def test_hardening2_mutate_tracked_identity() -> None:
    """A [[track]] of the identity loads the 4x4 identity (and the program sees it: o[HPOS]
    is the position). Mutant killed: np.identity(4) -> np.identity(3) in layouts.tracked."""
    extra = ('[[track]]\naddress = 0\nmatrix = "identity"\ntransform = "identity"\n'
             '[constants]\n"c[4]" = [1.0, 0.5, 0.25, 1.0]\n')
    with tempfile.TemporaryDirectory() as folder:
        s = _mvp_scene(folder, "none", extra)
        obj = s.objects[0]
        assert np.array_equal(s.constants(obj)[0:4], np.identity(4))
        hpos = s.run(obj)["HPOS"]
        positions = s.vertex_attributes(obj)[0]
        np.testing.assert_array_equal(hpos[:, :3], np.asarray(positions, np.float32)[:, :3])


def test_hardening2_mutate_mvp_layout_is_not_lighting() -> None:
    """validate-lighting refuses a scene whose layout describes no lighting with one clear
    error. Mutant killed: lit=False -> True on the mvp layout."""
    from vpasm.asm.errors import InputError
    from vpasm.verify.lighting import validate_lighting

    with tempfile.TemporaryDirectory() as folder:
        s = _mvp_scene(folder, "mvp", '[constants]\n"c[4]" = [1.0, 0.5, 0.25, 1.0]\n')
        assert s.layout.name == "mvp"
        with pytest.raises(InputError, match="describes no lighting"):
            validate_lighting(s)
