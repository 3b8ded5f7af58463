"""vpasm in Jupyter (issue 24): every notebook in examples/ runs under nbclient on a real
IPython kernel without an error, and shows what it says it shows; a `Program`, a run's outputs,
a trace and a rendered scene display themselves through IPython's formatters; `vpasm.trace`
is still the list of steps it was, and its stepper widget holds the trace.

The executed notebook goes to $VPASM_OUT_DIR or out/ (lecture.ipynb), where
test_notebook_browser renders it."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import PROGRAMS, ROOT

import vpasm
from vpasm.scene.files import SCENES, load_scene
from vpasm.scene.render import render_scene
from vpasm.sim.numerics import NAMES

EXAMPLES = ROOT / "examples"
NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb"))
LECTURE = (PROGRAMS / "lecture_lighting.vp").read_text()
WIDGET = "application/vnd.jupyter.widget-view+json"


def out_dir() -> Path:
    out = Path(os.environ.get("VPASM_OUT_DIR", ROOT / "out"))
    out.mkdir(parents=True, exist_ok=True)
    return out


def execute(path: Path) -> Any:
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    # The kernel is this Python's own (ipykernel's), with vpasm from this checkout.
    NotebookClient(nb, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    return nb


def test_the_examples_have_a_notebook() -> None:
    assert [p.name for p in NOTEBOOKS] == ["lecture.ipynb"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_every_notebook_runs_on_a_real_kernel_without_an_error(path: Path) -> None:
    import nbformat

    nb = execute(path)
    code = [c for c in nb.cells if c.cell_type == "code"]
    errors = [o for c in code for o in c.outputs if o.output_type == "error"]
    assert errors == []
    assert all(c.execution_count for c in code)  # every cell ran
    nbformat.write(nb, out_dir() / path.name)
    if path.name != "lecture.ipynb":
        return
    shown = [{k: v for o in c.outputs for k, v in o.get("data", {}).items()} for c in code]
    listing, outputs, sphere, steps, _printed, table, applet = shown
    assert "lecture_lighting.vp" in listing["text/html"]
    assert "13 instructions, 0 errors" in listing["text/html"]
    assert "12288 vertices" in outputs["text/html"] and "o[COL0]" in outputs["text/html"]
    assert png_size(sphere["image/png"]) == (512, 512)
    assert WIDGET in steps and "text/html" in steps  # the stepper, and a static table too
    assert "3f5cf28c" in steps["text/html"] or "DP3 R1.x" in steps["text/html"]
    assert code[4].outputs[0]["text"].startswith("13 steps; step 8 is DP3 R1.x, c[32], R0;")
    assert table["text/html"].count("<tr>") == 1 + len(NAMES)
    assert png_size(applet["image/png"]) == (400, 400)
    state = nb.metadata["widgets"]["application/vnd.jupyter.widget-state+json"]["state"]
    model = state[steps[WIDGET]["model_id"]]["state"]
    assert len(model["doc"]["states"]) == 14 and model["step"] == 0


def png_size(b64: str) -> tuple[int, int]:
    import base64
    import io

    from PIL import Image

    with Image.open(io.BytesIO(base64.b64decode(b64))) as im:
        return im.size


def formatted(obj: Any) -> dict[str, Any]:
    """What IPython would display for ``obj`` (its display formatter, as a notebook asks)."""
    from IPython.core.interactiveshell import InteractiveShell

    data, _ = InteractiveShell.instance().display_formatter.format(obj)
    return data


def lecture_vertex(k: int) -> tuple[Any, dict[int | str, Any], Any]:
    scene = load_scene(SCENES / "lecture.toml")
    obj = scene.objects[0]
    attrs = {i: (np.asarray(v)[k] if np.ndim(v) == 2 else v)
             for i, v in scene.vertex_attributes(obj).items()}
    return scene, attrs, scene.constants(obj)


def test_a_program_displays_as_its_listing_with_its_diagnostics() -> None:
    shown = formatted(vpasm.parse(LECTURE, "lecture_lighting.vp"))
    html = shown["text/html"]
    assert "13 instructions" in html
    assert html.count("<tr>") == LECTURE.count("\n")  # one row per line
    assert "MAD o[COL0].xyz, c[36], R2.z, R3;" in html
    # A program's text changed under it (its source is what it shows) gets the checker's
    # diagnostics under their lines.
    bad = dataclasses.replace(vpasm.parse(LECTURE, "l.vp"), source=LECTURE.replace(
        "MOV R1.w, c[38].x;", "MOV R1.w, c[96].x;"))
    html = formatted(bad)["text/html"]
    (d,) = vpasm.check(bad.source, "l.vp")
    assert f"column {d.column}: error: " in html and "[" + d.code + "]" in html
    assert "1 error, 0 notes" in html


def test_a_trace_displays_as_html_with_bits_and_stays_a_list() -> None:
    scene, attrs, consts = lecture_vertex(9098)
    steps = vpasm.trace(scene.program, attrs, consts)
    assert isinstance(steps, list) and len(steps) == 13
    assert steps[7].text == "DP3 R1.x, c[32], R0;"
    assert list(steps) == [s for s in steps] and steps[:2] == list(steps)[:2]
    html = formatted(steps)["text/html"]
    after = steps[7].changed["R1"][1]
    bits = f"{int(np.float32(after[0]).view(np.uint32)):08x}"
    assert bits in html and "DP3 R1.x, c[32], R0;" in html
    # The state at a step is what the steps' own `changed` say, bit for bit.
    state = steps.state(8)
    assert state["R1"] == after
    assert steps.bits(state["R1"]).split(",")[0] == bits
    assert set(steps.state(0)) == {k for k in state if k[0] in "vc"}
    with pytest.raises(IndexError):
        steps.state(14)


def test_the_trace_json_is_the_commands(tmp_path: Path) -> None:
    """What the stepper shows per step (``as_json``'s steps) carries ``vpasm trace --json``'s
    fields unchanged."""
    scene, attrs, consts = lecture_vertex(17)
    np.save(tmp_path / "c.npy", consts)
    args = [sys.executable, "-m", "vpasm.cli", "trace", str(PROGRAMS / "lecture_lighting.vp"),
            "--constants", str(tmp_path / "c.npy"), "--json"]
    for i, name in ((0, "OPOS"), (2, "NRML")):
        args += ["--attr", f"{name}={','.join(repr(float(x)) for x in attrs[i])}"]
    command = json.loads(subprocess.run(args, check=True, capture_output=True,
                                        text=True).stdout)
    mine = vpasm.trace(scene.program, attrs, consts).as_json()["steps"]
    for c, m in zip(command, mine, strict=True):
        assert {k: m[k] for k in c if k != "contributes"} == {k: v for k, v in c.items()
                                                             if k != "contributes"}


def test_a_run_and_a_render_display_themselves() -> None:
    out = vpasm.run(LECTURE, {"OPOS": [[0, 0, 0, 1], [1, 0, 0, 1]], "NRML": (0, 0, 1)},
                    outputs=["HPOS", "COL0"])
    assert isinstance(out, dict) and set(out) == {"HPOS", "COL0"}
    html = formatted(out)["text/html"]
    assert "2 vertices" in html and "o[HPOS]" in html and html.count("<tr>") == 3
    shown = formatted(render_scene(load_scene(SCENES / "sphere_shading.toml")))
    assert shown["image/png"][:4] == b"\x89PNG"


def test_the_stepper_widget_holds_the_trace() -> None:
    scene, attrs, consts = lecture_vertex(9098)
    steps = vpasm.trace(scene.program, attrs, consts)
    w = steps.widget()
    assert w.step == 0 and len(w.doc["states"]) == 14
    assert w.doc["states"][8] == json.loads(json.dumps(steps.as_json()["states"][8]))
    assert "export default" in w._esm and "makeStepper" in w._esm
    w.step = 5
    assert w.step == 5
