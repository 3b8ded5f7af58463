"""The stepper and the scene menu in a real headless Chromium (issue 24), against ``vpasm serve``
in a process of its own: the URL state opens the lecture program on vertex 9098 at step 5;
ArrowRight steps to the end and ArrowLeft back to the start, and at every step each register
cell's ``data-bits`` equal the bits of ``vpasm trace --json`` for that vertex (run here as a
command, on the vertex's attributes and the scene's constants); a click on an editor line runs
to it. Every shipped scene renders; a click on the lighting applet moves its light (the
crosshair follows) and changes the picture, and so does the attenuation switch; a program a
scene cannot use gets a sentence. The stepper's screenshot (docs/images/stepper.png) is taken
here, into $VPASM_OUT_DIR or out/.

Fixtures and helpers are the page's browser tests' (`test_serve_browser`): skips on a user's
machine without Chromium, failures under CI=true."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import PROGRAMS, ROOT
from test_serve_browser import (
    driver,
    full_page_screenshot,
    rendered,
    server,
    severe_console_messages,
    wait,
)
from test_serve_http import Server, png_pixels

from vpasm.scene.files import SCENES, load_scene
from vpasm.sim.numerics import NAMES, get

pytestmark = pytest.mark.browser
__all__ = ["driver", "server"]  # the fixtures, used by their names

LECTURE = (PROGRAMS / "lecture_lighting.vp").read_text()
VERTEX = 9098
URL = f"/?program=lecture_lighting.vp&scene=lecture&vertex={VERTEX}&step=5&numerics=spec"


def _bits(values: Any) -> str:
    """float32 bit patterns of JSON numbers (strict JSON's "NaN" and infinities as strings)."""
    floats = [float(v) for v in values]
    return ",".join(f"{int(np.float32(x).view(np.uint32)):08x}" for x in floats)


def expected_states(tmp: Path) -> tuple[list[dict[str, str]], list[dict[str, Any]]]:
    """The register file at every step as ``vpasm trace --json`` tells it: the v[] and c[]
    the instructions name (the values given to the command), then each destination once
    written, at the value its last ``changed`` says (a write that changed nothing keeps the
    register's start: temporaries 0, outputs (0, 0, 0, 1), §2.14.1.3-5)."""
    scene = load_scene(SCENES / "lecture.toml")
    obj = scene.objects[0]
    attrs = scene.vertex_attributes(obj)
    constants = scene.constants(obj)
    np.save(tmp / "c.npy", constants)
    args = [sys.executable, "-m", "vpasm.cli", "trace", str(PROGRAMS / "lecture_lighting.vp"),
            "--constants", str(tmp / "c.npy"), "--numerics", "spec", "--json"]
    given: dict[str, list[float]] = {}
    for index, name in ((0, "OPOS"), (2, "NRML")):
        row = [float(x) for x in np.asarray(attrs[index])[VERTEX]]
        args += ["--attr", f"{name}={','.join(repr(x) for x in row)}"]
        given[f"v[{name}]"] = row + [0.0, 0.0, 0.0, 1.0][len(row):]
    steps = json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)
    start: dict[str, str] = {}
    for s in steps:
        for reg in re.findall(r"[vc]\[[^\]]+\]", s["instruction"].split(" ", 1)[1]):
            if reg.startswith("v["):
                start[reg] = _bits(given[reg])
            else:
                start[reg] = _bits(constants[int(reg[2:-1])])
    states = [dict(start)]
    values: dict[str, str] = {}
    for s in steps:
        dst = s["instruction"].split(" ", 1)[1].split(",")[0].split(".")[0]
        for reg, (_, after) in s["changed"].items():
            values[reg] = _bits(after)
        if dst not in values:
            values[dst] = _bits([0, 0, 0, 1] if dst.startswith("o[") else [0, 0, 0, 0])
        states.append({**start, **values})
    return states, steps


def page_state(d: Any) -> dict[str, Any]:
    return d.execute_script(
        "const s = document.querySelector('[data-stepper]');"
        "if (!s) return null;"
        "return {step: +s.dataset.step, url: location.search, cells: Object.fromEntries("
        "[...s.querySelectorAll('[data-register]')].map(c => [c.dataset.register,"
        " c.dataset.bits]))};")


def test_the_url_state_opens_the_stepper_and_steps_match_vpasm_trace_json(
        driver: Any, server: Server, tmp_path: Path) -> None:
    from selenium.webdriver.common.keys import Keys

    states, steps = expected_states(tmp_path)
    assert len(steps) == 13
    driver.get(server.url + URL)
    rendered(driver)
    shown = wait(driver, "the stepper at step 5",
                 lambda d: (p := page_state(d)) and p["step"] == 5 and p)
    assert shown["cells"] == states[5]
    assert "vertex=9098" in shown["url"] and "step=5" in shown["url"]
    stepper = driver.find_element("css selector", "[data-stepper]")
    stepper.click()
    seen = [5]
    for k in range(6, 14):
        stepper.send_keys(Keys.ARROW_RIGHT)
        now = wait(driver, f"step {k}", lambda d, k=k: (p := page_state(d))["step"] == k and p)
        assert now["cells"] == states[k], k
        seen.append(k)
    stepper.send_keys(Keys.ARROW_RIGHT)  # past the end: stays
    assert page_state(driver)["step"] == 13
    for k in range(12, -1, -1):
        stepper.send_keys(Keys.ARROW_LEFT)
        now = wait(driver, f"step {k}", lambda d, k=k: (p := page_state(d))["step"] == k and p)
        assert now["cells"] == states[k], k  # stepping back restores the state exactly
    assert "step=0" in page_state(driver)["url"]
    # Step 0 showed only the inputs, the last also every register the program writes.
    assert set(states[13]) - set(states[0]) == {"R0", "R1", "R2", "R3", "o[HPOS]", "o[COL0]"}
    assert severe_console_messages(driver) == []


def test_a_click_on_an_editor_line_runs_to_it_and_the_highlights_follow(
        driver: Any, server: Server) -> None:
    driver.get(server.url + URL)
    wait(driver, "the stepper", lambda d: (p := page_state(d)) and p["step"] == 5)
    line = 1 + LECTURE.split("DP3 R1.x, c[32], R0;")[0].count("\n")
    source = driver.find_element("id", "source")
    driver.execute_script(
        "const t = arguments[0], at = t.value.split('\\n').slice(0, arguments[1] - 1)"
        ".join('\\n').length + 3; t.focus(); t.setSelectionRange(at, at);"
        "t.dispatchEvent(new MouseEvent('click', {bubbles: true}));", source, line)
    now = wait(driver, "the run to the line", lambda d: (p := page_state(d))["step"] == 8 and p)
    assert now["step"] == 8
    current = driver.find_element("css selector", ".stepper-listing li.current")
    assert current.text == "DP3 R1.x, c[32], R0;"
    assert current.get_attribute("data-line") == str(line)
    # Its ancestors: the three DP3s that turn the normal into eye space (R0.x, .y, .z).
    ancestors = [e.text for e in driver.find_elements("css selector",
                                                      ".stepper-listing li.ancestor")]
    assert ancestors == ["DP3 R0.x, c[4], v[NRML];", "DP3 R0.y, c[5], v[NRML];",
                         "DP3 R0.z, c[6], v[NRML];"]
    row = driver.find_element("css selector", "[data-register='R1']")
    assert "written" in row.get_attribute("class")
    written = row.find_elements("css selector", "td.write")
    assert len(written) == 1  # R1.x only
    mark = driver.find_element("css selector", "#backdrop .current-line")
    assert "DP3 R1.x" in driver.execute_script("return arguments[0].textContent", mark)
    out = Path(os.environ.get("VPASM_OUT_DIR", ROOT / "out"))
    out.mkdir(parents=True, exist_ok=True)
    pane = driver.find_element("id", "stepper-pane")
    driver.execute_script("arguments[0].scrollIntoView()", pane)
    (out / "stepper.png").write_bytes(pane.screenshot_as_png)
    (out / "serve-stepper.png").write_bytes(full_page_screenshot(driver))
    assert (out / "stepper.png").stat().st_size > 20_000


def choose_scene(driver: Any, scene: str) -> dict[str, Any]:
    from selenium.webdriver.support.ui import Select

    before = int(driver.find_element("id", "panels").get_attribute("data-serial") or 0)
    Select(driver.find_element("id", "scene-menu")).select_by_value(scene)

    def shown(d: Any) -> Any:
        r = rendered(d, before)
        return r if r["request"].get("scene", "lecture") == scene or scene == "lecture" else None

    return dict(wait(driver, f"the scene {scene}", shown))


@pytest.mark.parametrize("scene", ["lighting_applet", "sphere_shading", "spotlight", "lecture"])
def test_every_shipped_scene_renders_in_the_page(driver: Any, server: Server, scene: str) -> None:
    driver.get(server.url + ("/?scene=spotlight" if scene == "lecture" else "/"))
    rendered(driver)
    shown = choose_scene(driver, scene)
    pixels = png_pixels(shown["images"][0])
    assert pixels.std() > 10  # a picture, not a flat background
    assert driver.find_element("id", "panels").get_attribute("data-cannot") is None
    assert f"scene={scene}" in driver.execute_script("return location.search")
    if scene == "sphere_shading":  # three spheres side by side: the picture is 960 x 384
        assert shown["widths"] == [960]
    assert severe_console_messages(driver) == []


def test_a_click_moves_the_applets_light_and_the_attenuation_switch_changes_it(
        driver: Any, server: Server) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    driver.get(server.url + "/?scene=lighting_applet")
    first = rendered(driver)
    img = driver.find_element("id", "view-0")
    cross = driver.find_element("css selector", ".crosshair")
    light0 = json.loads(cross.get_attribute("data-light"))
    ActionChains(driver).move_to_element_with_offset(img, -100, 60).click().perform()
    moved = rendered(driver, first["serial"])
    light1 = json.loads(driver.find_element("css selector", ".crosshair")
                        .get_attribute("data-light"))
    assert light1 != light0 and light1[2] == pytest.approx(light0[2])  # same depth
    assert light1[0] < light0[0] and light1[1] < light0[1]  # left of and below the old one
    assert not np.array_equal(png_pixels(moved["images"][0]), png_pixels(first["images"][0]))
    cross = driver.find_element("css selector", ".crosshair")
    box = driver.find_element("id", "view-0").rect
    at = cross.rect
    # The crosshair is drawn where the click was (the picture is 320 px wide on the page).
    assert abs(at["x"] + at["width"] / 2 - (box["x"] + box["width"] / 2 - 100)) < 3
    assert abs(at["y"] + at["height"] / 2 - (box["y"] + box["height"] / 2 + 60)) < 3
    driver.find_element("id", "switch-attenuation").click()
    attenuated = rendered(driver, moved["serial"])
    assert attenuated["request"]["terms"]["attenuation"] is True
    assert attenuated["request"]["light_position"] == pytest.approx(light1)
    a, b = png_pixels(attenuated["images"][0]), png_pixels(moved["images"][0])
    assert a.astype(int).sum() < b.astype(int).sum()  # 1/d^2 with d > 1 dims the spheres


def test_a_program_the_scene_cannot_use_gets_a_sentence(driver: Any, server: Server) -> None:
    from selenium.webdriver.support.ui import Select

    driver.get(server.url + "/?scene=lighting_applet")
    first = rendered(driver)
    Select(driver.find_element("id", "program-menu")).select_by_value("lecture_lighting.vp")
    box = wait(driver, "the sentence", lambda d: (p := d.find_element("id", "panels"))
               .get_attribute("data-cannot") and int(p.get_attribute("data-serial"))
               > first["serial"] and p)
    assert box.text.startswith("The page cannot show the lighting applet with this program:")
    assert "c[32]" in box.text and "gl_light" in box.text
    assert box.find_elements("css selector", "img") == []


def test_an_exercise_steps_through_the_students_own_program(driver: Any,
                                                            server: Server) -> None:
    driver.get(server.url + "/exercises/normalize")
    card = wait(driver, "the exercise", lambda d: d.find_elements("id", "exercise-normalize"))[0]
    card.find_element("css selector", "button.solution").click()
    card.find_element("css selector", "button.step-through").click()
    stepper = wait(driver, "the stepper", lambda d: card.find_elements(
        "css selector", "[data-stepper]"))[0]
    assert stepper.get_attribute("data-step") == "0"
    assert stepper.find_element("css selector", "[data-register='v[TEX0]']") \
        .get_attribute("data-bits") == _bits([3, 4, 12, 1])
    stepper.send_keys(*["\ue014"] * 3)  # ArrowRight: MOV o[HPOS], MOV R0, DP3 R0.w
    wait(driver, "step 3", lambda d: stepper.get_attribute("data-step") == "3")
    r0 = stepper.find_element("css selector", "[data-register='R0']")
    assert r0.get_attribute("data-bits").split(",")[3] == _bits([169])  # 9 + 16 + 144


def test_the_choice_exercises_are_marked(driver: Any, server: Server) -> None:
    from selenium.webdriver.support.ui import Select

    driver.get(server.url + "/exercises/light-kinds")
    card = wait(driver, "the exercise", lambda d: d.find_elements("id", "exercise-light-kinds"))[0]
    pictures = card.find_elements("css selector", "figure img")
    assert len(pictures) == 3
    wait(driver, "the pictures", lambda d: all(d.execute_script(
        "return arguments[0].complete && arguments[0].naturalWidth", p) == 256
        for p in pictures))

    def mark(picks: dict[str, str]) -> Any:
        for label, value in picks.items():
            Select(card.find_element("css selector", f"select[data-label='{label}']")) \
                .select_by_value(value)
        driver.execute_script("arguments[0].removeAttribute('data-verdict')",
                              card.find_element("css selector", ".result"))
        card.find_element("css selector", "button.check").click()
        return wait(driver, "the verdict", lambda d: (r := card.find_element(
            "css selector", ".result")).get_attribute("data-verdict") and r)

    wrong = mark({"A": "point", "B": "directional", "C": "spot"})
    assert wrong.get_attribute("data-verdict") == "wrong"
    assert "A is spot, not point" in wrong.text
    right = mark({"A": "spot", "B": "directional", "C": "point"})
    assert right.get_attribute("data-verdict") == "right"


def test_a_source_in_the_url_and_the_run_to_the_first_non_finite_value(
        driver: Any, server: Server) -> None:
    from urllib.parse import quote

    # The lecture program with one more instruction before END: c[38].y is 0 in the lecture
    # layout (only c[38].x, the specular power, is set), so RCP writes +Inf at step 14.
    source = LECTURE.replace("END", "RCP o[TEX0].x, c[38].y;\nEND")
    driver.get(server.url + f"/?source={quote(source)}&scene=lecture&vertex=3&numerics=fast")
    rendered(driver)
    assert driver.find_element("id", "source").get_attribute("value") == source
    wait(driver, "the stepper", lambda d: (p := page_state(d)) and p["step"] == 0)
    assert driver.find_element("id", "numerics").get_attribute("value") == "fast"
    driver.find_element("css selector", "[data-stepper] button.nonfinite").click()
    now = wait(driver, "the run", lambda d: (p := page_state(d))["step"] == 14 and p)
    assert now["cells"]["o[TEX0]"].split(",")[0] == "7f800000"
    assert "source=" in now["url"] and "step=14" in now["url"]


def test_another_policy_retraces_the_vertex_at_the_same_step(driver: Any, server: Server) -> None:
    from selenium.webdriver.support.ui import Select

    driver.get(server.url + URL)
    wait(driver, "the stepper", lambda d: (p := page_state(d)) and p["step"] == 5)
    wide = next(n for n in NAMES if get(n).dtype.itemsize == 8)  # the float64 policy
    Select(driver.find_element("id", "numerics")).select_by_value(wide)
    now = wait(driver, "the trace under the float64 policy", lambda d: (
        p := page_state(d)) and len(p["cells"]["v[OPOS]"].split(",")[0]) == 16 and p)
    assert now["step"] == 5 and f"numerics={wide}" in now["url"]
    assert all(len(b) == 16 for b in now["cells"]["o[HPOS]"].split(","))
