"""`vpasm serve`'s endpoints through Starlette's TestClient, in this process: good input and
each kind of bad input, every answer JSON (issue 14). The render endpoint's good input needs
the GL context on the server's own thread, so it is tested on a real server in
test_serve_http.py; its bad input is refused before anything is drawn, and is tested here."""

from __future__ import annotations

import json
import re
import socket
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import PROGRAMS, ROOT
from starlette.testclient import TestClient

import vpasm
from vpasm.asm.printer import format_instruction
from vpasm.scene.files import load_scene
from vpasm.scene.terms import LectureTerms
from vpasm.serve import app as serve_app
from vpasm.serve import core
from vpasm.serve.exercises import EXERCISES
from vpasm.sim.numerics import NAMES

LECTURE = (PROGRAMS / "lecture_lighting.vp").read_text()
STATIC = ROOT / "vpasm" / "serve" / "static"
#: What the page says its bodies are (anything else is refused, 415).
JSON = {"content-type": "application/json"}


@pytest.fixture(scope="module")
def client() -> TestClient:
    return TestClient(serve_app.create_app(), base_url="http://127.0.0.1")


def bad(response: Any, status: int = 400) -> str:
    """The JSON error of a refused request (never a traceback)."""
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/json")
    doc = response.json()
    assert "Traceback" not in response.text
    assert isinstance(doc["error"], str) and doc["error"]
    return str(doc["error"])


# ------------------------------------------------------------------------- pages and files

def test_the_pages_are_served_with_a_policy_that_fetches_nothing_elsewhere(
        client: TestClient) -> None:
    for path in ("/", "/exercises", "/exercises/reflect"):
        r = client.get(path)
        assert r.status_code == 200 and "<html" in r.text
        policy = r.headers["content-security-policy"]
        assert "default-src 'self'" in policy and "connect-src 'self'" in policy
        for src in re.findall(r'(?:src|href)="([^"]+)"', r.text):
            assert src.startswith("/") or src == "data:,", src  # this server's own files
            if src.startswith("/static/"):
                assert client.get(src).status_code == 200, src


def test_the_static_files_name_no_other_host() -> None:
    files = sorted(STATIC.iterdir())
    assert {f.suffix for f in files} == {".html", ".js", ".css"}
    for f in files:
        text = f.read_text(encoding="utf-8")
        assert not re.search(r"https?://|//[a-z0-9.-]+\.[a-z]{2,}/", text), f.name
        assert "@import" not in text and "fonts.g" not in text


def test_the_wheel_ships_every_file_of_the_page() -> None:
    import fnmatch
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert {"vpasm.serve", "vpasm.serve.static"} <= set(config["packages"])
    patterns = config["package-data"]["vpasm.serve.static"]
    for f in STATIC.iterdir():
        assert any(fnmatch.fnmatch(f.name, pat) for pat in patterns), f.name


def test_the_page_starts_from_the_lecture_scene(client: TestClient) -> None:
    d = client.get("/api/defaults").json()
    lecture = LectureTerms()
    assert d["terms"] == {k: getattr(lecture, k) for k in ("k_a", "k_d", "k_s", "I_a", "I_l",
                                                             "n_s")}
    scene = load_scene("lecture")
    assert tuple(d["light"]) == tuple(scene.lights[0].position[:3]) == (1.0, 1.0, 1.0)
    assert 12 * 4 ** d["max_depth"] <= d["max_vertices"] < 12 * 4 ** (d["max_depth"] + 1)
    assert d["numerics"] == list(NAMES)  # every policy, a fourth too


def test_programs_are_the_shipped_ones_lecture_first(client: TestClient) -> None:
    doc = client.get("/api/programs").json()
    names = [p["name"] for p in doc["programs"]]
    assert names[0] == doc["default"] == "lecture_lighting.vp"
    assert sorted(names) == sorted(p.name for p in PROGRAMS.glob("*.vp"))
    for p in doc["programs"]:
        assert p["text"] == (PROGRAMS / p["name"]).read_text()


# ------------------------------------------------------------------------- check and fmt

def test_check_of_the_lecture_program_and_what_feeds_its_colour(client: TestClient) -> None:
    doc = client.post("/api/check", json={"source": LECTURE}).json()
    assert doc["ok"] and doc["diagnostics"] == []
    program = vpasm.parse(LECTURE)
    assert [i["text"] for i in doc["instructions"]] == [format_instruction(i)
                                                        for i in program.instructions]
    assert [i["line"] for i in doc["instructions"]] == [i.span.line
                                                        for i in program.instructions]
    col = doc["feeds"]["COL0"]
    # The four DP4s make o[HPOS] only; everything from the normal transform on feeds the
    # colour, LIT through .yz (its x and w are the constant 1).
    assert col[:4] == [""] * 4 and all(col[4:])
    assert col[10] == "yz" and col[-1] == "xyz"
    assert doc["feeds"]["HPOS"] == ["x", "y", "z", "w"] + [""] * 9


def test_check_names_line_column_code_and_the_token(client: TestClient) -> None:
    source = LECTURE.replace("END", "MOV R12, v[0];\nEND")
    line = source.splitlines().index("MOV R12, v[0];") + 1
    doc = client.post("/api/check", json={"source": source}).json()
    assert not doc["ok"] and "instructions" not in doc
    (d,) = doc["diagnostics"]
    assert (d["line"], d["column"], d["code"], d["length"]) == (line, 5, "temp-out-of-range", 3)
    assert d == {**vpasm.check(source)[0].as_dict(), "length": 3}


def test_format_is_vpasm_fmt(client: TestClient) -> None:
    messy = "!!VP1.0\n  MOV   o[HPOS] ,v[0] ;  # keep\nEND"
    r = client.post("/api/format", json={"source": messy})
    assert r.status_code == 200
    assert r.json()["text"] == vpasm.format(messy)
    assert "MOV o[HPOS], v[OPOS];  # keep" in r.json()["text"]
    err = client.post("/api/format", json={"source": "!!VP1.0\nMOV R0, R1\nEND"})
    assert "error" in bad(err) and err.json()["diagnostics"][0]["line"] == 3


@pytest.mark.parametrize(("body", "status", "says"), [
    (b"", 400, "no body"),
    (b"{nope", 400, "not JSON"),
    (b"\xff\xfe", 400, "not UTF-8"),
    (b'{"source": NaN}', 400, "NaN"),
    (b"[1, 2]", 400, "must be a JSON object"),
    (b"{}", 400, "source: missing"),
    (b'{"source": 7}', 400, "expected the program text as a string"),
    (b'{"source": "", "extra": 1}', 400, "unknown key 'extra'"),
    (json.dumps({"source": "#" * (core.MAX_SOURCE + 1)}).encode(), 413, "at most"),
    (b"[" * 140_000 + b"]" * 140_000, 413, "bytes"),
    (b"[" * 50_000 + b"]" * 50_000, 400, "nests too deeply"),
])
def test_bad_bodies_get_one_json_error(client: TestClient, body: bytes, status: int,
                                       says: str) -> None:
    r = client.post("/api/check", content=body, headers=JSON)
    assert says in bad(r, status)


def test_a_body_over_the_limit_is_refused_by_its_length(client: TestClient) -> None:
    r = client.post("/api/check", content=b" " * (core.MAX_BODY + 1), headers=JSON)
    assert str(core.MAX_BODY) in bad(r, 413)


def test_wrong_addresses_and_methods_and_hosts_get_json(client: TestClient) -> None:
    assert "/api/nothing" in bad(client.get("/api/nothing"), 404)
    assert "GET" in bad(client.get("/api/render"), 405)
    assert "POST" in bad(client.post("/api/programs", json={}), 405)
    assert "evil.example" in bad(client.get("/", headers={"host": "evil.example"}))
    assert client.get("/api/defaults", headers={"host": "localhost:8000"}).status_code == 200


def test_an_internal_error_is_json_without_a_traceback(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken() -> None:
        raise RuntimeError("secret detail")

    monkeypatch.setattr(core, "programs", broken)
    c = TestClient(serve_app.create_app(), base_url="http://127.0.0.1",
                   raise_server_exceptions=False)
    r = c.get("/api/programs")
    msg = bad(r, 500)
    assert "RuntimeError" in msg and "secret detail" not in r.text


# ------------------------------------------------------------------------- the scene request

def request(**changes: Any) -> dict[str, Any]:
    return {"source": LECTURE, **changes}


@pytest.mark.parametrize(("changes", "says"), [
    ({"terms": {"n_s": 700}}, "page: [lecture].n_s: expected a number 0 to 128, got 700"),
    ({"terms": {"k_d": "lots"}}, "[lecture].k_d: expected a number, got a string"),
    ({"terms": {"k_d": True}}, "[lecture].k_d: expected a number, got a boolean"),
    ({"terms": {"k_a": -1}}, "[lecture].k_a: expected a number >= 0"),
    ({"terms": {"shininess": 3}}, "shininess"),
    ({"terms": [1]}, "terms must be a JSON object"),
    ({"light": [0, 0, 0]}, "[light].direction: expected a direction, got the zero vector"),
    ({"light": [1, 1]}, "[light].direction"),
    ({"depth": core.MAX_DEPTH + 1}, f"depth: expected a whole number 0 to {core.MAX_DEPTH}"),
    ({"depth": 2.5}, "depth: expected a whole number"),
    ({"size": 5000}, f"size: expected a whole number {core.MIN_SIDE} to {core.MAX_SIDE}"),
    ({"shading": "phong"}, "shading: expected one of smooth, flat, wire"),
    ({"numerics": "gl"}, "numerics: expected one of spec, fast, exact"),
    ({"view": "normals"}, "view: expected one of color, difference"),
    ({"highlight": "yes"}, "highlight: expected true or false"),
    ({"camera": {}}, "unknown key 'camera'"),
    ({"source": LECTURE.replace("c[38].x", "c[40].x")},
     "program.vp reads c[40], which layout 'lecture' does not set"),
    ({"source": (PROGRAMS / "state_normalize.vp").read_text()}, "vertex state program"),
    ({"source": "!!VP1.0\nMOV o[COL0], v[COL0];\nEND"}, "o[HPOS]"),
])
@pytest.mark.parametrize("endpoint", ["/api/render", "/api/pick"])
def test_scene_requests_are_checked_like_scene_files(client: TestClient, endpoint: str,
                                                     changes: dict[str, Any], says: str) -> None:
    body = {**request(**changes), **({"x": 1, "y": 1} if endpoint == "/api/pick" else {})}
    assert says in bad(client.post(endpoint, json=body))


def test_a_program_that_does_not_assemble_comes_back_with_its_diagnostics(
        client: TestClient) -> None:
    r = client.post("/api/render", json=request(source=LECTURE.replace("R1.w,", "R12.w,")))
    msg = bad(r)
    assert "program.vp:24:5: error: R12 does not exist" in msg
    (d,) = r.json()["diagnostics"]
    assert (d["line"], d["column"], d["code"]) == (24, 5, "temp-out-of-range")


def test_the_scene_reader_sees_what_a_scene_file_would(tmp_path: Path) -> None:
    """The page's scene is the lecture scene with the page's program, depth and terms: the
    same Scene a file with those keys gives."""
    ws = core.Workspace()
    req = core.SceneRequest.from_json(request(depth=3, terms={"n_s": 9.5, "I_l": 1.5},
                                              light=[0.0, 1.0, 2.0]))
    got = core.build_scene(ws, req)
    text = (ROOT / "examples" / "scenes" / "lecture.toml").read_text()
    text = text.replace("depth = 5", "depth = 3").replace("n_s = 5.0", "n_s = 9.5")
    text = text.replace("I_l = 2.0", "I_l = 1.5").replace("[1.0, 1.0, 1.0]", "[0.0, 1.0, 2.0]")
    text = text.replace("../../programs/lecture_lighting.vp", str(PROGRAMS / "lecture_lighting.vp"))
    (tmp_path / "s.toml").write_text(text)
    want = load_scene(tmp_path / "s.toml")
    obj, ref = got.objects[0], want.objects[0]
    assert got.program == want.program
    assert np.array_equal(got.constants(obj), want.constants(ref))
    assert np.array_equal(obj.mesh.positions, ref.mesh.positions)
    assert got.outputs == want.outputs and got.render.size == want.render.size
    assert list(ws.root.iterdir()) == []  # the program file went with its request
    ws.close()
    assert not ws.root.exists()


@pytest.mark.parametrize("terms", [{}, {"k_a": 0.2, "I_a": 1.5, "n_s": 17},
                                   {"diffuse": False, "k_s": 0.3}, {"specular": False,
                                                                    "ambient": False}])
def test_the_second_panel_is_the_scene_at_i_l_1(terms: dict[str, Any]) -> None:
    ws = core.Workspace()
    scene = core.build_scene(ws, core.SceneRequest.from_json(request(terms=terms)))
    at_one = core.build_scene(ws, core.SceneRequest.from_json(request(terms={**terms,
                                                                             "I_l": 1.0})))
    derived = core.with_intensity(scene, 1.0)
    assert (derived.lights, derived.material, derived.light_model) == (
        at_one.lights, at_one.material, at_one.light_model)
    obj = scene.objects[0]
    assert np.array_equal(derived.constants(obj), at_one.constants(at_one.objects[0]))
    assert not np.array_equal(derived.constants(obj), scene.constants(obj))
    ws.close()


# ------------------------------------------------------------------------- the inspector

def test_pick_traces_the_vertex_drawn_nearest_the_click(client: TestClient) -> None:
    doc = client.post("/api/pick", json=request(x=300.0, y=200.0)).json()
    program = vpasm.parse(LECTURE)
    assert [s["text"] for s in doc["steps"]] == [format_instruction(i)
                                                 for i in program.instructions]
    scene = load_scene("lecture")
    obj = scene.objects[0]
    # Independently of the program: the sphere's vertices through the camera in float64.
    p = obj.mesh.positions.astype(np.float64)
    clip = np.c_[p, np.ones(len(p))] @ (scene.projection @ scene.view).T
    sx = (clip[:, 0] / clip[:, 3] + 1) / 2 * 512
    sy = (1 - clip[:, 1] / clip[:, 3]) / 2 * 512
    eye = np.asarray(scene.camera.eye)
    front = np.einsum("ij,ij->i", p, eye - p) > 0  # the unit sphere's normal is p
    d = np.hypot(sx - 300, sy - 200)
    v = doc["vertex"]
    assert front[v] and d[v] <= d[front].min() + 1e-3
    assert np.allclose(doc["at"], [sx[v], sy[v]], atol=0.01)
    assert np.allclose(doc["inputs"]["v[OPOS]"], p[v], atol=1e-7)
    # What the trace wrote last is what the scene's run gives that vertex.
    col = scene.run(obj)["COL0"][v]
    last = doc["steps"][-1]["writes"]
    assert last["register"] == "o[COL0]" and last["changed"]
    assert last["after"][:3] == col[:3].tolist()
    dp3 = doc["steps"][7]  # DP3 R1.x, c[32], R0: reads the unit light direction
    assert dp3["reads"][0]["source"] == "c[32]"
    assert np.allclose(dp3["reads"][0]["value"][:3], 1 / np.sqrt(3), atol=1e-7)
    assert doc["feeds"]["COL0"][7] == "x"


@pytest.mark.parametrize(("where", "says"), [
    ({}, "x: missing"),
    ({"x": 1}, "y: missing"),
    ({"x": "left", "y": 1}, "x: expected a number, got a string"),
    ({"x": 1, "y": 513}, "y: expected a number 0 to 512"),
    ({"x": -1, "y": 1}, "x: expected a number 0 to 512"),
])
def test_pick_needs_a_pixel_of_the_picture(client: TestClient, where: dict[str, Any],
                                           says: str) -> None:
    assert says in bad(client.post("/api/pick", json=request(**where)))


def test_pick_with_every_vertex_behind_the_eye(client: TestClient) -> None:
    behind = "!!VP1.0\nMOV o[HPOS], -c[38].x;\nMOV o[COL0], v[NRML];\nEND"
    assert "behind the eye" in bad(client.post("/api/pick", json=request(source=behind,
                                                                         x=1, y=1)))


# ------------------------------------------------------------------------- the exercises

def test_the_lectures_exercises_are_there(client: TestClient) -> None:
    doc = client.get("/api/exercises").json()
    ids = [e["id"] for e in doc["exercises"]]
    assert {"reflect", "reflect-ray", "cross", "normalize"} <= set(ids)
    by_id = {e["id"]: e for e in doc["exercises"]}
    assert by_id["reflect"]["inputs"] == {"v[TEX0]": [-1, 1, 0], "v[TEX1]": [0, 1, 0]}
    assert by_id["reflect-ray"]["inputs"] == {"v[TEX0]": [4, -2, 0], "v[TEX1]": [0, 3, 0]}
    assert by_id["cross"]["budget"] == 2 and by_id["normalize"]["budget"] == 3


# The lecture's own answers (its slides), not vpasm's.
LECTURE_ANSWERS = {"reflect": [1.0, 1.0], "reflect-ray": [4.0, 2.0]}


@pytest.mark.parametrize("exercise", sorted(EXERCISES))
@pytest.mark.parametrize("numerics", ["spec", "exact"])
def test_each_solution_is_marked_right(client: TestClient, exercise: str, numerics: str) -> None:
    e = EXERCISES[exercise]
    doc = client.post(f"/api/exercises/{exercise}",
                      json={"source": e.solution, "numerics": numerics}).json()
    assert doc["correct"], doc["message"]
    assert doc["message"].startswith("right")
    if exercise in LECTURE_ANSWERS:
        assert doc["expected"] == LECTURE_ANSWERS[exercise]
        assert np.allclose(doc["got"], LECTURE_ANSWERS[exercise], atol=1e-5)


def test_wrong_answers_are_marked_wrong(client: TestClient) -> None:
    def check(exercise: str, source: str) -> dict[str, Any]:
        r = client.post(f"/api/exercises/{exercise}", json={"source": source})
        assert r.status_code == 200, r.text
        return dict(r.json())

    # r = (l . n) n - l: the factor 2 forgotten.
    forgot = EXERCISES["reflect"].solution.replace("ADD R2.x, R2.x, R2.x;  # 2 (l . n)\n", "")
    doc = check("reflect", forgot)
    assert not doc["correct"] and doc["got"] == [1.0, 0.0] and "not the answer" in doc["message"]
    # reflect-ray without normalizing n = (0, 3): a - 2 (a . n) n = (4, -2 + 36).
    lines = EXERCISES["reflect-ray"].solution.splitlines(keepends=True)
    unnormalized = "".join(x for x in lines if not x.startswith(("DP3 R1.w", "RSQ", "MUL R1")))
    doc = check("reflect-ray", unnormalized)
    assert not doc["correct"] and doc["got"] == [4.0, 34.0]
    doc = check("cross", EXERCISES["cross"].starter)
    assert not doc["correct"] and "never writes o[TEX2].xyz" in doc["message"]
    # Right value, one instruction too many: ADD R2, R2, -R3 after a MUL and a MUL.
    three = ("!!VP1.0\nMOV o[HPOS], v[OPOS];\nMOV R0, v[TEX0];\nMOV R1, v[TEX1];\n"
             "MUL R2, R0.yzxw, R1.zxyw;\nMUL R3, R0.zxyw, R1.yzxw;\n"
             "ADD o[TEX2].xyz, R2, -R3;\nEND\n")
    doc = check("cross", three)
    assert not doc["correct"] and doc["got"] == [-10.0, 7.0, 9.0]
    assert "in 3 instructions" in doc["message"] and "does it in 2" in doc["message"]


def test_exercise_requests_are_checked(client: TestClient) -> None:
    assert "no exercise 'nope'" in bad(client.post("/api/exercises/nope", json={"source": ""}))
    assert "numerics" in bad(client.post("/api/exercises/cross",
                                         json={"source": "x", "numerics": "gl"}))
    r = client.post("/api/exercises/cross", json={"source": "!!VP1.0\nMUL R0, v[0], v[1];\nEND"})
    assert "answer.vp:2" in bad(r) and r.json()["diagnostics"]


def test_the_command_listens_on_loopback_by_default() -> None:
    from vpasm.cli.main import build_parser

    args = build_parser().parse_args(["serve"])
    assert (args.host, args.port, args.open) == ("127.0.0.1", 8000, False)
    sock = serve_app.listen(args.host, 0)
    try:
        assert sock.getsockname()[0] == "127.0.0.1"
        # What makes asyncio set TCP_NODELAY on each connection (else +40 ms per answer).
        assert sock.proto == socket.IPPROTO_TCP
        taken = sock.getsockname()[1]
        with pytest.raises(vpasm.InputError, match=f"cannot listen on 127.0.0.1 port {taken}"):
            serve_app.listen("127.0.0.1", taken)
    finally:
        sock.close()
    assert serve_app.is_loopback("127.0.0.1") and serve_app.is_loopback("::1")
    assert serve_app.is_loopback("localhost") and not serve_app.is_loopback("0.0.0.0")
    with pytest.raises(vpasm.InputError, match="a port is 0 to 65535"):
        serve_app.listen("127.0.0.1", 70000)
