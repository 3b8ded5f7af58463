"""Each script in examples/ runs (as ``__main__``, with a temporary output folder as its
argument) and writes PNGs of the expected structure: the number and placement of spheres,
what each lighting panel must show, the exercises' printed and drawn answers."""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def run_example(name: str, out: Path, monkeypatch: pytest.MonkeyPatch,
                capsys: pytest.CaptureFixture[str]) -> str:
    monkeypatch.setattr(sys, "argv", [str(EXAMPLES / name), str(out)])
    with pytest.raises(SystemExit) as info:
        runpy.run_path(str(EXAMPLES / name), run_name="__main__")
    assert info.value.code == 0
    return capsys.readouterr().out


def load(path: Path) -> np.ndarray:
    assert path.is_file(), f"{path} was not written"
    with Image.open(path) as im:
        assert im.format == "PNG"
        return np.asarray(im.convert("RGB")).astype(int)


def test_every_example_has_a_test() -> None:
    tested = {"sphere_shading.py", "lighting_applet.py", "flat_vs_gouraud.py", "exercises.py",
              "streaming.py", "nv2a_inl.py"}
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


@pytest.mark.gl
def test_sphere_shading(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "new" / "out"  # created by the script
    text = run_example("sphere_shading.py", out, monkeypatch, capsys)
    assert "3 spheres" in text
    img = load(out / "sphere_shading.png")
    h, w = img.shape[:2]
    assert (w, h) == (960, 384)
    white = np.all(img == 255, axis=2)
    assert white[:4, :4].all() and white[-4:, -4:].all()  # glClearColor(1, 1, 1, 1)
    # Three unit spheres at x = -2, 0, 2 under glOrtho with top = 1.3: 384 / 2.6 px per unit.
    unit = h / 2.6
    ys, xs = np.mgrid[0:h, 0:w]
    discs = []
    for k in (-1, 0, 1):
        cx = w / 2 + 2 * k * unit
        d = np.hypot(xs + 0.5 - cx, ys + 0.5 - h / 2)
        discs.append((d < 0.97 * unit, (d > 1.03 * unit) & (np.abs(xs + 0.5 - cx) < unit)))
    # Nothing drawn between or around the spheres.
    for _, ring in discs:
        assert white[ring].mean() > 0.999
    constant, wire, smooth = discs[0][0], discs[1][0], discs[2][0]
    lower = ys > h / 2 + 0.3 * unit  # the half turned from the light: grey, never white
    assert white[constant & lower].mean() < 0.02 and white[smooth & lower].mean() < 0.02
    assert white[wire].mean() > 0.4  # a wire frame: mostly background between the lines
    assert img[wire & ~white].min() < 120  # ... and the lines are drawn
    # Constant shading: flat patches, so neighbouring pixels are often exactly equal, far more
    # often than across the Gouraud sphere's gradient.
    same = np.all(img[:, 1:] == img[:, :-1], axis=2)
    flat_equal = same[(constant & lower)[:, 1:]].mean()
    smooth_equal = same[(smooth & lower)[:, 1:]].mean()
    assert flat_equal > 0.8 and flat_equal > smooth_equal + 0.1, (flat_equal, smooth_equal)


@pytest.mark.gl
def test_lighting_applet(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                         capsys: pytest.CaptureFixture[str]) -> None:
    text = run_example("lighting_applet.py", tmp_path, monkeypatch, capsys)
    assert text.count(": pass") == 4
    img = load(tmp_path / "lighting_applet.png")
    assert img.shape == (804, 804, 3)
    panels = [img[:400, :400], img[:400, 404:], img[404:, :400], img[404:, 404:]]
    body = [p[30:] for p in panels]  # below the labels
    lit = [np.any(b > 8, axis=2) for b in body]
    # Ambient only: every sphere pixel is k_a I_a = 0.25 (64/255), edges blend into black.
    values = body[0][lit[0]][:, 0]
    assert np.bincount(values).argmax() in (63, 64) and values.max() <= 65
    assert (np.bincount(values)[63:65].sum() / len(values)) > 0.9
    # The same spheres in every panel.
    for m in lit[1:]:
        assert abs(m.mean() - lit[0].mean()) < 0.01
    mean = [float(b[m].mean()) for b, m in zip(body, lit, strict=True)]
    assert mean[1] > mean[0] + 40  # + diffuse
    assert mean[2] >= mean[1]  # + specular (clamped where it saturates)
    assert mean[3] < mean[2] - 40  # 1/d^2 dims it


@pytest.mark.gl
def test_flat_vs_gouraud(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                         capsys: pytest.CaptureFixture[str]) -> None:
    run_example("flat_vs_gouraud.py", tmp_path, monkeypatch, capsys)
    img = load(tmp_path / "flat_vs_gouraud.png")
    assert img.shape == (644, 644, 3)
    panels = {(d, s): img[r * 324 + 30:r * 324 + 320, c * 324:c * 324 + 320]
              for r, d in enumerate((2, 4)) for c, s in enumerate(("flat", "smooth"))}
    bg = np.array([31, 31, 36])

    def colours(p: np.ndarray) -> int:
        inner = p[np.all(np.abs(p - bg) > 3, axis=2)]
        _, counts = np.unique(inner, axis=0, return_counts=True)
        return int((counts > 40).sum())  # colours of whole patches, not edge blends

    # Flat: about one colour per visible triangle; Gouraud: a smooth gradient of many.
    assert colours(panels[(2, "flat")]) < 40 < colours(panels[(2, "smooth")])
    assert colours(panels[(4, "flat")]) < colours(panels[(4, "smooth")])
    # The same silhouette for both shadings.
    for d in (2, 4):
        a = np.any(np.abs(panels[(d, "flat")] - bg) > 3, axis=2)
        b = np.any(np.abs(panels[(d, "smooth")] - bg) > 3, axis=2)
        assert (a != b).mean() < 0.01


def test_exercises(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                   capsys: pytest.CaptureFixture[str]) -> None:
    text = run_example("exercises.py", tmp_path, monkeypatch, capsys)
    assert "l = (-1, 1), n = (0, 1): r = (1, 1)" in text
    assert "a = (4, -2), n = (0, 3): r = (4, 2)" in text
    assert "n = (0.5773503, 0.5773503, 0.5773503)" in text
    assert "all pointing outwards: True" in text
    img = load(tmp_path / "exercises.png")
    assert img.shape == (320, 640, 3)

    def at(v: tuple[float, float], extent: float, panel: int) -> np.ndarray:
        x = 160 + v[0] * 320 / (2 * extent) + 320 * panel
        y = 160 - v[1] * 320 / (2 * extent)
        return img[int(y), int(x)]

    green, red, blue = [0, 170, 0], [220, 0, 0], [0, 0, 230]
    assert at((1, 1), 2.5, 0).tolist() == green  # r = (1, 1)
    assert at((-1, 1), 2.5, 0).tolist() == red  # l
    assert at((0, 1), 2.5, 0).tolist() == blue  # n
    assert at((4, 2), 5.5, 1).tolist() == green  # r = (4, 2)
    assert at((4, -2), 5.5, 1).tolist() == red  # a


def test_streaming(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                   capsys: pytest.CaptureFixture[str]) -> None:
    """The out-of-core example, at 300,000 vertices: its files hold the in-memory run's bits."""
    import vpasm
    from vpasm.scene.layouts import LectureLighting

    monkeypatch.setattr(sys, "argv", [str(EXAMPLES / "streaming.py"), str(tmp_path), "300000"])
    with pytest.raises(SystemExit) as info:
        runpy.run_path(str(EXAMPLES / "streaming.py"), run_name="__main__")
    assert info.value.code == 0
    assert "300000 vertices in" in capsys.readouterr().out
    attrs = {k: np.load(tmp_path / f"{k}.npy") for k in ("OPOS", "NRML")}
    want = vpasm.run((EXAMPLES.parent / "programs" / "lecture_lighting.vp").read_text(), attrs,
                     LectureLighting().constants(), ["HPOS", "COL0"])
    for name in ("HPOS", "COL0"):
        assert np.load(tmp_path / "out" / f"{name}.npy").tobytes() == want[name].tobytes()


def test_nv2a_inl(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                  capsys: pytest.CaptureFixture[str]) -> None:
    """The nxdk-style example: the include holds nv2a-vsh's golden words for the lecture
    program, a C program compiled against it reads them (CI has a C compiler: nv2a-debug
    needs one), and it decodes back."""
    text = run_example("nv2a_inl.py", tmp_path, monkeypatch, capsys)
    assert "13 instructions, 13 slots; with --pair 12 slots" in text
    assert "a C program including it read 13 slots: the same words" in text
    assert "decoded back: the same program" in text
    golden = (EXAMPLES.parent / "tests" / "fixtures" / "nv2a" / "lecture_lighting.inl")
    want = [line for line in golden.read_text().splitlines() if line.startswith("0x")]
    got = [line.split("  //")[0] for line in (tmp_path / "lecture_lighting.inl").read_text()
           .splitlines() if line.startswith("0x")]
    assert got == want
