"""`vpasm serve` against hostile request bodies (issue 26 item 4, issue 27 item 5): every route
is walked with a table of bodies no page sends (integers of thousands of digits, numbers past
float64's range, lone surrogates in every text field and key, wrong shapes and types) and
answers each with a JSON 4xx, never a 500; the light directions whose length overflows or
underflows in float64 render as the direction they point in. Asked of ``vpasm serve`` in a
process of its own (`test_serve_http.Server`), as a user's browser or script would."""

from __future__ import annotations

import http.client
import json
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import PROGRAMS
from test_serve_http import Server, png_pixels

LECTURE = (PROGRAMS / "lecture_lighting.vp").read_text()
JSON = {"content-type": "application/json"}
SMALL = {"depth": 1, "size": 64, "highlight": False}  # the subject is the body, not the picture
BIG_INT = "7" * 5000  # past json.loads' 4300-digit conversion limit
HUGE_INT = "1" + "0" * 400  # 10**400: an int Python has, no float can hold


@dataclass
class Answer:
    status_code: int
    headers: dict[str, str]
    text: str

    def json(self) -> Any:
        return json.loads(self.text)


class Client:
    """Raw bodies to the server, each on a connection of its own."""

    def __init__(self, server: Server) -> None:
        self.server = server

    def request(self, method: str, route: str, content: bytes | None = None,
                headers: dict[str, str] | None = None) -> Answer:
        conn = http.client.HTTPConnection(self.server.host, self.server.port, timeout=120)
        try:
            conn.request(method, route, content, headers or {})
            r = conn.getresponse()
            return Answer(r.status, {k.lower(): v for k, v in r.getheaders()},
                          r.read().decode("utf-8"))
        finally:
            conn.close()

    def post(self, route: str, content: bytes, headers: dict[str, str]) -> Answer:
        return self.request("POST", route, content, headers)


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Client]:
    server = Server(Path(tmp_path_factory.mktemp("serve")))
    yield Client(server)
    server.stop()
    assert "Traceback" not in "".join(server.output)


def raw(template: str, **values: Any) -> bytes:
    """A JSON body written by hand: ``template`` with ``{name}`` replaced by the raw text
    given (numbers json.dumps cannot write), strings and objects otherwise json.dumps'ed."""
    out = template
    for k, v in values.items():
        out = out.replace("{" + k + "}", v if isinstance(v, str) else json.dumps(v))
    return out.encode()


SOURCE = json.dumps(LECTURE)
SCENE = json.dumps(SMALL)[1:-1]  # "depth": 1, ... to splice into an object

#: Per route, the bodies: each a (name, raw JSON bytes).
BODIES: dict[str, list[tuple[str, bytes]]] = {}
for route, extra in (("/api/check", ""), ("/api/format", ""),
                     ("/api/render", f", {SCENE}"), ("/api/pick", f', {SCENE}, "x": 5, "y": 5'),
                     ("/api/exercises/cross", "")):
    BODIES[route] = [
        ("a 5000-digit integer as the body", BIG_INT.encode()),
        ("a 5000-digit integer in a key", raw('{"source": {S}, "n": {B}{E}}', S=SOURCE,
                                              B=BIG_INT, E=extra)),
        ("10**400 as the source", raw('{"source": {H}}', H=HUGE_INT)),
        ("1e400", raw('{"source": {S}, "x": 1e400{E}}', S=SOURCE, E=extra)),
        ("-1e999 as the source", b'{"source": -1e999}'),
        ("a lone surrogate as the source", b'{"source": "\\ud800"' + extra.encode() + b"}"),
        ("a lone low surrogate in a comment",
         raw('{"source": {S}{E}}', S=json.dumps(LECTURE.replace("END", "# \udc80\nEND"),
                                               ensure_ascii=True), E=extra)),
        ("a lone surrogate as a key", b'{"\\udfff": 1, "source": ' + SOURCE.encode() + b"}"),
        ("NaN", raw('{"source": NaN}')),
        ("nested lists", b"[" * 5000 + b"]" * 5000),
        ("a list", b"[]"),
        ("null", b"null"),
        ("a string", b'"\\ud800"'),
    ]
SCENE_FIELDS = [
    ("depth 10**400", {"depth": HUGE_INT}), ("depth 5000 digits", {"depth": BIG_INT}),
    ("size -1e400", {"size": "-1e400"}), ("depth 1e308", {"depth": "1e308"}),
    ("k_a 10**400", {"terms": '{"k_a": ' + HUGE_INT + "}"}),
    ("n_s 1e400", {"terms": '{"n_s": 1e400}'}),
    ("I_l 1e308", {"terms": '{"I_l": 1e308}'}),
    ("k_a a surrogate", {"terms": '{"k_a": "\\ud800"}'}),
    ("a surrogate term", {"terms": '{"\\ud800": 1}'}),
    ("light 10**400", {"light": f"[{HUGE_INT}, 0, 0]"}),
    ("light 1e400", {"light": "[1e400, 0, 0]"}),
    ("light of surrogates", {"light": '["\\ud800", 0, 0]'}),
    ("light a surrogate", {"light": '"\\ud800"'}),
    ("shading a surrogate", {"shading": '"\\ud800"'}),
    ("numerics a surrogate", {"numerics": '"\\udbff\\udfff\\ud800"'}),
    ("view a surrogate", {"view": '"\\ud800"'}),
    ("highlight a surrogate", {"highlight": '"\\ud800"'}),
]
for name, fields in SCENE_FIELDS:
    parts = {**{k: json.dumps(v) for k, v in SMALL.items()}, **fields}
    text = ", ".join(f'"{k}": {v}' for k, v in parts.items())
    BODIES["/api/render"].append((name, f'{{"source": {SOURCE}, {text}}}'.encode()))
    BODIES["/api/pick"].append((name, f'{{"source": {SOURCE}, {text}, "x": 5, "y": 5}}'.encode()))
for name, xy in (("x 10**400", f'"x": {HUGE_INT}, "y": 1'),
                 ("y -1e400", '"x": 1, "y": -1e400'),
                 ("x 5000 digits", f'"x": {BIG_INT}, "y": 1'),
                 ("x a surrogate", '"x": "\\ud800", "y": 1')):
    BODIES["/api/pick"].append((name, f'{{"source": {SOURCE}, {SCENE}, {xy}}}'.encode()))
BODIES["/api/exercises/cross"] += [
    ("numerics a surrogate", f'{{"source": {SOURCE}, "numerics": "\\ud800"}}'.encode()),
    ("numerics 10**400", f'{{"source": {SOURCE}, "numerics": {HUGE_INT}}}'.encode()),
]
CASES = [(route, name, body) for route, bodies in BODIES.items() for name, body in bodies]
CASES += [("/api/exercises/%ED%A0%80", "a surrogate's UTF-8 bytes as the exercise",
           b'{"source": ""}'),
          ("/api/exercises/" + "9" * 5000, "a 5000-digit exercise", b'{"source": ""}')]


@pytest.mark.parametrize(("route", "name", "body"), CASES,
                         ids=[f"{r} {n}" for r, n, _ in CASES])
def test_no_hostile_body_is_a_500(client: Client, route: str, name: str,
                                  body: bytes) -> None:
    r = client.post(route, content=body, headers=JSON)
    assert r.headers["content-type"].startswith("application/json"), r.text
    doc = r.json()  # strict JSON, whatever the body held
    assert r.status_code < 500, doc
    if r.status_code >= 400:
        assert doc["status"] == r.status_code and doc["error"]
        assert "internal" not in doc["error"]


@pytest.mark.parametrize("route", ["/api/defaults", "/api/programs", "/api/exercises",
                                   "/api/status"])
def test_the_get_routes_ignore_a_hostile_body_and_query(client: Client, route: str) -> None:
    r = client.request("GET", route + "?x=" + "9" * 5000 + "&%ED%A0%80=1",
                       content=BIG_INT.encode(), headers=JSON)
    assert r.status_code == 200 and r.json()


def test_numbers_past_float64_are_named(client: Client) -> None:
    def says(body: bytes) -> str:
        r = client.post("/api/render", content=body, headers=JSON)
        assert r.status_code == 400, r.text
        return str(r.json()["error"])

    assert "5000 digits" in says(BIG_INT.encode())
    assert "401 digits" in says(raw('{"source": {S}, "terms": {"k_a": {H}}}', S=SOURCE,
                                    H=HUGE_INT))
    assert "1e400" in says(raw('{"source": {S}, "light": [1e400, 0, 0]}', S=SOURCE))
    # 1e-400 is a number JSON allows and float64 rounds to 0: as a light it is the zero vector.
    assert "zero vector" in says(raw('{"source": {S}, "light": [1e-400, 0, 0]}', S=SOURCE))


def test_a_lone_surrogate_is_the_assemblers_bad_character_on_every_route(
        client: Client) -> None:
    for route, extra in (("/api/check", {}), ("/api/render", SMALL),
                         ("/api/pick", {**SMALL, "x": 5, "y": 5}), ("/api/format", {})):
        body = json.dumps({"source": "!!VP1.0\n\ud800\nEND", **extra}).encode()
        r = client.post(route, content=body, headers=JSON)
        doc = r.json()
        if route == "/api/check":
            assert r.status_code == 200 and not doc["ok"]
        else:
            assert r.status_code == 400, doc
        (d,) = doc["diagnostics"]
        assert (d["code"], d["line"], d["column"]) == ("bad-character", 2, 1), route


@pytest.mark.gl
@pytest.mark.parametrize("light", [[1e300, 0, 0], [1e-320, 0, 0], [1e308, 1e308, 1e308],
                                   [-1e-310, 1e-310, 0]])
def test_a_light_whose_length_overflows_or_underflows_is_its_direction(
        client: Client, light: list[float]) -> None:
    """The light's length in float64 overflows (1e300 squared) or underflows (1e-320): the
    picture is the one for the same direction written with ordinary numbers."""
    def picture(direction: list[float]) -> np.ndarray:
        r = client.post("/api/render", content=json.dumps(
            {"source": LECTURE, "light": direction, **SMALL, "depth": 3}).encode(), headers=JSON)
        assert r.status_code == 200, r.text
        return png_pixels(r.json()["panels"][0]["image"])

    plain = [float(np.sign(x)) for x in light]
    assert np.array_equal(picture(light), picture(plain))


def _post_routes() -> list[str]:
    """Every POST route of the app under /api/, a path parameter filled in ("x"): the routes
    added later are walked too."""
    from vpasm.serve.app import create_app

    out = []
    for route in create_app().routes:
        path = getattr(route, "path", "")
        if path.startswith("/api/") and "POST" in (getattr(route, "methods", None) or ()):
            out.append(re.sub(r"\{[^}]+\}", "x", path))
    return sorted(out)


#: Bodies any route must refuse at the door or by its own rules, whatever keys it takes.
GENERIC = [
    BIG_INT.encode(), ("-" + BIG_INT).encode(), HUGE_INT.encode(), b"1e400", b"-1e400",
    b'"\\ud800"', b"[" * 5000 + b"]" * 5000, b'{"\\ud800": "\\udfff"}',
    raw('{"source": {S}, "scene": "\\ud800", "name": "\\ud800", "x": {H}, "y": {B}, '
        '"index": {H}, "vertex": {B}, "step": 1e400, "depth": {H}}', S=SOURCE, H=HUGE_INT,
        B=BIG_INT),
    raw('{"source": "\\ud800", "scene": {H}, "name": {H}, "vertex": -1e400}', H=HUGE_INT),
    b'{"source": {"source": {"source": ["\\udbff"]}}}',
]


@pytest.mark.parametrize("route", _post_routes())
def test_every_post_route_refuses_the_generic_hostile_bodies(client: Client, route: str) -> None:
    for body in GENERIC:
        r = client.post(route, content=body, headers=JSON)
        assert r.headers["content-type"].startswith("application/json"), (route, r.text)
        assert r.status_code < 500, (route, body[:80], r.text)
