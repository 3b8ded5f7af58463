"""The stepper's endpoint, the scene menu's and the choice exercises' (issue 24), through
Starlette's TestClient: the stepper's register file at every step is the one the trace's own
``changed`` entries build, bit for bit, also for relative addressing and the float64 policy;
run to the first non-finite value finds the instruction that wrote one; a scene is drawn with
its own objects, a click moves its light to where the click was, bad requests are clear
errors; the choice exercises' pictures show what their key says.

Expected values are worked out from the instructions' definitions (small whole numbers) or
from the picture's geometry, not taken from the code under test."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from conftest import PROGRAMS
from starlette.testclient import TestClient
from test_serve_api import bad
from test_serve_http import Server, png_pixels

import vpasm
from vpasm.scene.files import SCENES
from vpasm.scene.layouts import GL_LIGHT_PROGRAM
from vpasm.serve import app as serve_app
from vpasm.sim.numerics import NAMES, get

LECTURE = (PROGRAMS / "lecture_lighting.vp").read_text()

# v[TEX0] = (2, 0.5, -3, 7): A0.x = floor(2) = 2, so c[A0.x+1] is c[3].
RELATIVE = """!!VP1.0
ARL A0.x, v[TEX0].x;
MOV R0, c[A0.x+1];
RCP R1.x, v[TEX0].w;
RCP R1.y, R0.w;
ADD o[TEX0], R0, R1;
MOV o[HPOS], v[OPOS];
END
"""


@pytest.fixture(scope="module")
def client() -> TestClient:
    return TestClient(serve_app.create_app(), base_url="http://127.0.0.1")


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """A real server for what draws: its GL context lives on its own compute thread (in this
    process the gl marker's probe has made one on the main thread)."""
    s = Server(tmp_path_factory.mktemp("serve"))
    yield s
    s.stop()


def bits32(*values: float) -> str:
    return ",".join(f"{int(np.float32(v).view(np.uint32)):08x}" for v in values)


def cells(state: list[dict[str, Any]]) -> dict[str, str]:
    return {c["register"]: c["bits"] for c in state}


def test_the_stepper_rebuilds_the_machine_from_the_traces_changes(client: TestClient) -> None:
    r = client.post("/api/step", json={"scene": "lecture", "source": LECTURE, "vertex": 9098})
    doc = r.json()
    assert r.status_code == 200, doc
    assert doc["vertex"] == 9098 and len(doc["steps"]) == 13 and len(doc["states"]) == 14
    values: dict[str, str] = {c["register"]: c["bits"] for c in doc["states"][0]}
    assert sorted(values) == sorted(["v[OPOS]", "v[NRML]", *(f"c[{i}]" for i in
                                                            (0, 1, 2, 3, 4, 5, 6, 32, 33,
                                                             35, 36, 38))])
    for k, s in enumerate(doc["steps"], start=1):
        for reg, (_, after) in s["changed"].items():
            values[reg] = bits32(*after)
        assert cells(doc["states"][k]) == values, k
    # Line 22, DP3 R1.x, c[32], R0: reads c[32].xyz and R0.xyz, writes R1.x; its ancestors are
    # the three DP3s that wrote R0's x, y and z.
    s = doc["steps"][7]
    assert s["instruction"] == "DP3 R1.x, c[32], R0;"
    assert s["reads"] == [{"register": "c[32]", "components": "xyz"},
                          {"register": "R0", "components": "xyz"}]
    assert s["writes"] == {"register": "R1", "components": "x"}
    assert s["ancestors"][4:8] == ["x", "y", "z", "x"] and not any(s["ancestors"][:4])
    assert doc["first_nonfinite"] is None and doc["bits_width"] == 32


@pytest.mark.parametrize("numerics", NAMES)
def test_relative_reads_a0_and_the_first_non_finite_value(numerics: str) -> None:
    """What /api/step answers is `Trace.as_json`: here on inputs of our own."""
    c = np.zeros((96, 4))
    c[3] = (1, 2, 4, 0)
    steps = vpasm.trace(RELATIVE, {"TEX0": (2, 0.5, -3, 7), "OPOS": (0, 0, 0, 1)}, c, numerics)
    j = steps.as_json()
    arl, mov, rcp_x, rcp_y = j["steps"][:4]
    assert arl["writes"] == {"register": "A0.x", "components": "x"}
    assert mov["reads"] == [{"register": "A0.x", "components": "x"},
                            {"register": "c[3]", "components": "xyzw"}]
    assert rcp_x["reads"] == [{"register": "v[TEX0]", "components": "w"}]
    assert "c[3]" in cells(j["states"][0])  # a relative read's c[] shown from step 0
    # c[3].w = 0: RCP R1.y, R0.w writes +Inf at step 4, the first non-finite value.
    assert j["first_nonfinite"] == 4 and rcp_y["instruction"] == "RCP R1.y, R0.w;"
    state = {c["register"]: c for c in j["states"][2]}
    assert state["A0.x"]["bits"] == "2" and state["A0.x"]["value"] == 2
    width = get(numerics).dtype.itemsize * 8
    assert j["bits_width"] == width
    r1 = {c["register"]: c for c in j["states"][4]}["R1"]["bits"].split(",")
    assert r1[1] == ("7ff0000000000000" if width == 64 else "7f800000")
    seventh = 1 / np.float64(7) if width == 64 else 1 / np.float32(7)
    assert len(r1[0]) == width // 4
    # 1/7: the nearest float (or, rounding toward zero, the one below it).
    exact = int(np.asarray(seventh).view(np.uint64 if width == 64 else np.uint32))
    assert int(r1[0], 16) in (exact, exact - 1)


def test_the_stepper_on_an_exercise_steps_the_students_program(client: TestClient) -> None:
    source = "!!VP1.0\nMOV R0, v[TEX0];\nDP3 R0.w, R0, R0;\nMOV o[HPOS], R0;\nEND\n"
    doc = client.post("/api/step", json={"exercise": "normalize", "source": source}).json()
    assert doc["exercise"] == "normalize"
    first = cells(doc["states"][0])
    assert first == {"v[TEX0]": bits32(3, 4, 12, 1)}
    assert cells(doc["states"][2])["R0"] == bits32(3, 4, 12, 169)


@pytest.mark.parametrize(("body", "says"), [
    ({"source": LECTURE}, "vertex: missing"),
    ({"source": LECTURE, "vertex": 12288}, "vertex: 12288 is not one of"),
    ({"source": LECTURE, "vertex": -1}, "vertex: -1"),
    ({"source": LECTURE, "vertex": 1.5}, "vertex: expected a whole number"),
    ({"source": LECTURE, "vertex": 0, "object": 1}, "object: 1 is not one of"),
    ({"source": LECTURE, "vertex": 0, "scene": "moon"}, "scene: expected one of lecture"),
    ({"source": LECTURE, "vertex": 0, "numerics": "fastest"}, "numerics: expected one of"),
    ({"exercise": "nope", "source": LECTURE}, "no program exercise 'nope'"),
    ({"exercise": "guess-shading", "source": LECTURE}, "no program exercise"),
    ({"source": "!!VP1.0\nMOV R12, v[0];\nEND\n", "vertex": 0}, "R12 does not exist"),
])
def test_a_bad_stepper_request_is_a_clear_error(client: TestClient, body: dict[str, Any],
                                                says: str) -> None:
    assert says in bad(client.post("/api/step", json=body))


def test_a_choice_exercise_refuses_what_it_does_not_ask(client: TestClient) -> None:
    assert "no choice exercise 'reflect'" in bad(client.get("/api/exercises/reflect/pictures"))
    assert "choice.A: expected one of FLAT, SMOOTH" in bad(client.post(
        "/api/exercises/guess-shading", json={"choice": {"A": "flat", "B": "SMOOTH"}}))
    assert "choice: no picture 'C'" in bad(client.post(
        "/api/exercises/guess-shading", json={"choice": {"C": "FLAT"}}))
    assert "unknown key 'source'" in bad(client.post(
        "/api/exercises/guess-shading", json={"source": "!!VP1.0\nEND\n"}))
    listing = client.get("/api/exercises").json()["exercises"]
    assert {e["id"] for e in listing if e.get("kind") == "choice"} == {"guess-shading",
                                                                      "light-kinds"}


def test_the_scene_menu_lists_the_four_shipped_scenes(client: TestClient) -> None:
    doc = client.get("/api/scenes").json()
    ids = [s["id"] for s in doc["scenes"]]
    assert sorted(ids) == sorted(p.stem for p in SCENES.glob("*.toml"))
    applet = next(s for s in doc["scenes"] if s["id"] == "lighting_applet")
    assert applet["program"] == GL_LIGHT_PROGRAM and applet["light"] == "point"
    assert applet["terms"]["attenuation"] is False and len(applet["objects"]) == 4
    shading = next(s for s in doc["scenes"] if s["id"] == "sphere_shading")
    assert shading["objects"] == ["constant shading", "wire frame", "interpolative shading"]


@pytest.mark.gl
def test_a_click_moves_the_light_to_the_clicked_point_at_its_depth(server: Server) -> None:
    doc = server.post("/api/scene", {"scene": "lighting_applet",
                                          "source": GL_LIGHT_PROGRAM,
                                          "click": [100.0, 300.0]})
    assert doc["cannot"] is None, doc
    x, y, z = doc["light_position"]
    assert z == pytest.approx(2.2)  # the file's light depth kept
    # The camera at (0, 0, 6) looks down -z with fovy 40 on a 400-pixel square: the point at
    # z = 2.2 seen at pixel (100, 300) is (-t, -t, 2.2) with t = (6 - 2.2) tan 20° / 2.
    t = (6 - 2.2) * math.tan(math.radians(20)) / 2
    assert (x, y) == (pytest.approx(-t, abs=1e-9), pytest.approx(-t, abs=1e-9))
    assert doc["crosshair"] == [pytest.approx(100.0), pytest.approx(300.0)]
    before = server.post("/api/scene", {"scene": "lighting_applet", "source": GL_LIGHT_PROGRAM})
    assert before["light_position"] == [1.2, 1.4, 2.2]  # the scene file's
    assert not np.array_equal(png_pixels(before["panels"][0]["image"]),
                              png_pixels(doc["panels"][0]["image"]))


@pytest.mark.gl
def test_a_program_a_scene_cannot_use_gets_a_sentence(server: Server) -> None:
    doc = server.post("/api/scene", {"scene": "spotlight", "source": LECTURE})
    assert doc["panels"] == []
    assert doc["cannot"].startswith("The page cannot show the spotlight with this program: ")
    assert "never writes o[BFC0]" in doc["cannot"]  # the scene lights both sides


@pytest.mark.parametrize(("body", "says"), [
    ({"scene": "lecture", "source": LECTURE, "click": [1, 1]},
     "click: the scene lecture's light is directional"),
    ({"scene": "lighting_applet", "source": GL_LIGHT_PROGRAM, "click": [500, 1]},
     "click: (500, 1) is off the 400x400 picture"),
    ({"scene": "lighting_applet", "source": GL_LIGHT_PROGRAM, "light_position": [1, 2]},
     "light_position: expected a list of 3 finite numbers"),
    ({"scene": "spotlight", "source": GL_LIGHT_PROGRAM, "terms": {"k_a": 1}},
     "terms: the scene spotlight has no [lecture] terms"),
    ({"scene": "spotlight", "source": GL_LIGHT_PROGRAM, "depth": 2},
     "depth: the scene spotlight draws no tetrahedron sphere"),
    ({"scene": "lighting_applet", "source": GL_LIGHT_PROGRAM, "terms": {"attenuation": 2}},
     "page: [lecture].attenuation"),
    ({"scene": "lighting_applet", "source": GL_LIGHT_PROGRAM, "shading": "toon"},
     "shading: expected one of smooth, flat, wire"),
    ({"scene": "lighting_applet", "source": GL_LIGHT_PROGRAM, "zoom": 2}, "unknown key 'zoom'"),
])
def test_a_bad_scene_request_is_a_clear_error(client: TestClient, body: dict[str, Any],
                                              says: str) -> None:
    got = client.post("/api/scene", json=body)
    if got.status_code == 200:  # a scene-rule refusal reads as the sentence
        assert says in got.json()["cannot"]
    else:
        assert says in bad(got)


@pytest.mark.gl
def test_the_choice_exercises_pictures_show_what_the_key_says(server: Server) -> None:
    def pictures(exercise: str) -> dict[str, np.ndarray]:
        code, _, data = server.ask("GET", f"/api/exercises/{exercise}/pictures")
        assert code == 200
        return {p["label"]: png_pixels(p["image"]) for p in json.loads(data)["pictures"]}

    shading = pictures("guess-shading")
    # A flat-shaded sphere is facets of one colour each: far more neighbouring pixels are
    # equal than where smooth shading changes the colour a little at every pixel.
    def equal_neighbours(img: np.ndarray) -> int:
        g = img.astype(int).sum(axis=2)
        return int((np.diff(g, axis=1) == 0).sum())

    kinds = pictures("light-kinds")
    flat = max(shading, key=lambda k: equal_neighbours(shading[k]))
    answer = server.post("/api/exercises/guess-shading", {"choice": {
        flat: "FLAT", **{k: "SMOOTH" for k in shading if k != flat}}})
    assert answer["correct"], answer
    # The spot lights a disc: of the three, its picture has the most dark floor; the
    # directional light lights the floor evenly: its darkest floor quarter is the brightest.
    def dark(img: np.ndarray) -> float:
        return float((img[img.shape[0] // 2:].astype(int).sum(axis=2) < 60).mean())
    spot = max(kinds, key=lambda k: dark(kinds[k]))
    directional = min(kinds, key=lambda k: dark(kinds[k]))
    point = next(k for k in kinds if k not in (spot, directional))
    answer = server.post("/api/exercises/light-kinds", {"choice": {
        spot: "spot", directional: "directional", point: "point"}})
    assert answer["correct"], answer
    wrong = server.post("/api/exercises/light-kinds", {"choice": {
        spot: "point", directional: "directional", point: "spot"}})
    assert not wrong["correct"] and f"{spot} is spot, not point" in wrong["message"]
    assert "pick an answer for picture" in server.post(
        "/api/exercises/light-kinds", {"choice": {spot: "spot"}}, status=400)["error"]
