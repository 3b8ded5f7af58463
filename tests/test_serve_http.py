"""`vpasm serve` as a user runs it: the command in a process of its own, asked over HTTP on
the loopback interface (issue 14). Its renders are `vpasm.scene.render`'s pixels for the same
scene; it listens on 127.0.0.1 only; and it writes nothing outside its temporary folder (its
home, its working folder and the system's temporary folder are fresh ones, checked after it
stops). `Server` is also what the browser tests and the bench start."""

from __future__ import annotations

import base64
import http.client
import io
import json
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import psutil
import pytest
from conftest import PROGRAMS
from PIL import Image

import vpasm
from vpasm.scene.files import SCENES, load_scene, scene_from_dict
from vpasm.scene.render import render_scene
from vpasm.serve.exercises import EXERCISES

LECTURE = (PROGRAMS / "lecture_lighting.vp").read_text()
#: Caches the server must move into its own temporary folder: not inherited from the tests.
CACHE_VARIABLES = ("XDG_CACHE_HOME", "VPASM_CACHE_DIR", "NUMBA_CACHE_DIR",
                   "MESA_SHADER_CACHE_DIR")


class Server:
    """``vpasm serve --port 0`` in a process of its own, with a fresh home, working folder and
    TMPDIR under ``root``; `post` and `get` ask it over HTTP."""

    def __init__(self, root: Path, timeout: float = 60.0) -> None:
        self.home, self.cwd, self.tmp = root / "home", root / "cwd", root / "tmp"
        self.package_before: dict[str, float] = {}
        for d in (self.home, self.cwd, self.tmp):
            d.mkdir(parents=True)
        env = {k: v for k, v in os.environ.items() if k not in CACHE_VARIABLES}
        env.update(HOME=str(self.home), TMPDIR=str(self.tmp), PYTHONDONTWRITEBYTECODE="1")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "vpasm.cli", "serve", "--port", "0"], cwd=self.cwd,
            env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True)
        self.lines: queue.Queue[str] = queue.Queue()
        self.output: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()
        try:
            first = self.lines.get(timeout=timeout)
        except queue.Empty:
            self.stop()
            raise AssertionError("vpasm serve printed nothing: " + "".join(self.output)) from None
        m = re.match(r"vpasm serve: http://([\d.]+):(\d+)/ ", first)
        assert m, first + "".join(self.output)
        self.host, self.port = m.group(1), int(m.group(2))
        self.url = f"http://{self.host}:{self.port}"

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.output.append(line)
            self.lines.put(line)

    def ask(self, method: str, path: str, body: Any = None,
            timeout: float = 120.0) -> tuple[int, dict[str, str], bytes]:
        conn = http.client.HTTPConnection(self.host, self.port, timeout=timeout)
        try:
            data = None if body is None else json.dumps(body).encode()
            conn.request(method, path, data, {"Content-Type": "application/json"} if data
                         else {})
            r = conn.getresponse()
            return r.status, {k.lower(): v for k, v in r.getheaders()}, r.read()
        finally:
            conn.close()

    def post(self, path: str, body: Any, status: int = 200) -> dict[str, Any]:
        code, headers, data = self.ask("POST", path, body)
        assert headers["content-type"].startswith("application/json")
        assert code == status, data.decode()
        return dict(json.loads(data))

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return int(self.proc.returncode)


def png_pixels(data_url: str) -> np.ndarray:
    head, _, b64 = data_url.partition(",")
    assert head == "data:image/png;base64"
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(b64))).convert("RGB"))


def files_under(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def package_files() -> dict[str, float]:
    """The vpasm package's files and their modification times, Python's and numba's
    __pycache__ aside (this test process writes those itself)."""
    root = Path(vpasm.__file__).parent
    return {str(p.relative_to(root)): p.stat().st_mtime for p in root.rglob("*")
            if "__pycache__" not in p.parts}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    before = package_files()
    s = Server(tmp_path_factory.mktemp("serve"))
    s.package_before = before
    yield s
    s.stop()


def lecture_with(**lecture: Any) -> Any:
    data = tomllib.loads((SCENES / "lecture.toml").read_text())
    data["lecture"].update(lecture)
    return scene_from_dict(data, "lecture.toml", SCENES)


def test_it_listens_on_the_loopback_interface_only(server: Server) -> None:
    proc = psutil.Process(server.proc.pid)
    conns = (getattr(proc, "net_connections", None) or proc.connections)(kind="inet")
    listening = [c.laddr for c in conns if c.status == psutil.CONN_LISTEN]
    assert listening and all(a.ip == "127.0.0.1" for a in listening)
    assert {a.port for a in listening} == {server.port}


@pytest.mark.gl
def test_the_render_is_vpasm_renders_picture_of_the_lecture_scene(server: Server) -> None:
    doc = server.post("/api/render", {"source": LECTURE})
    first, second = doc["panels"]
    assert doc["vertices"] == 12288 and doc["size"] == [512, 512]
    assert (first["title"], second["title"]) == ("I_l = 2", "I_l = 1")
    # The same scene drawn here: examples/scenes/lecture.toml, and the same at I_l = 1.
    scene = load_scene("lecture")
    here = render_scene(scene)
    assert np.array_equal(png_pixels(first["image"]), here.image)
    at_one = render_scene(lecture_with(I_l=1.0))
    assert np.array_equal(png_pixels(second["image"]), at_one.image)
    # Why the first panel clips: k_d I_l = 1.4 alone passes 1, and vertices above 1 counted.
    clip = first["clip"]
    assert "0.25 + 1.4 = 1.65 > 1" in clip["text"]
    col = here.outputs[0]["COL0"][:, :3]
    assert clip["above_one"] == int((col > 1).any(axis=1).sum()) > 0
    assert second["clip"]["above_one"] < clip["above_one"]
    assert "never saturates" in second["clip"]["text"]


@pytest.mark.gl
def test_a_slider_move_changes_the_picture_and_the_same_request_the_same(
        server: Server) -> None:
    def panels(**terms: Any) -> list[np.ndarray]:
        doc = server.post("/api/render", {"source": LECTURE, "terms": terms})
        return [png_pixels(p["image"]) for p in doc["panels"]]

    five, again, thirty = panels(n_s=5), panels(n_s=5), panels(n_s=30)
    assert all(np.array_equal(a, b) for a, b in zip(five, again, strict=True))
    assert not np.array_equal(five[1], thirty[1])  # the highlight narrows
    assert np.array_equal(thirty[1], render_scene(lecture_with(I_l=1.0, n_s=30)).image)


@pytest.mark.gl
def test_shading_depth_and_numerics(server: Server) -> None:
    def one(**req: Any) -> tuple[dict[str, Any], np.ndarray]:
        doc = server.post("/api/render", {"source": LECTURE, "highlight": False, **req})
        assert len(doc["panels"]) == 1
        return doc, png_pixels(doc["panels"][0]["image"])

    _, smooth = one()
    _, wire = one(shading="wire")
    doc, small = one(depth=2, size=128)
    assert doc["vertices"] == 192 and small.shape == (128, 128, 3)
    assert not np.array_equal(smooth, wire)
    _, fast = one(numerics="fast")
    scene = load_scene("lecture")
    assert np.array_equal(fast, render_scene(scene, numerics="fast").image)
    assert np.array_equal(wire, render_scene(scene, shading="wire").image)


@pytest.mark.gl
def test_the_difference_view_against_exact(server: Server) -> None:
    def diff(numerics: str) -> dict[str, Any]:
        doc = server.post("/api/render", {"source": LECTURE, "view": "difference",
                                          "numerics": numerics})
        (panel,) = doc["panels"]
        assert png_pixels(panel["image"]).shape == (512, 512, 3)
        return dict(doc["difference"])

    exact = diff("exact")
    assert exact["max_abs"] == 0 and exact["max_share"] == 0 and exact["differing"] == 0
    spec = diff("spec")
    # spec rounds toward zero: it differs from exact, within the spec's own envelope.
    assert 0 < spec["max_abs"] < 1e-5 and 0 < spec["max_share"] <= 1
    assert spec["differing"] > 0 and spec["vertices"] == 12288
    no_colour = "!!VP1.0\nDP4 o[HPOS].x, c[0], v[OPOS];\nDP4 o[HPOS].y, c[1], v[OPOS];\n" \
                "DP4 o[HPOS].w, c[3], v[OPOS];\nEND"
    doc = server.post("/api/render", {"source": no_colour, "view": "difference"}, status=400)
    assert "never writes" in doc["error"]


def test_nothing_is_written_outside_the_temporary_folder(server: Server) -> None:
    """Every endpoint asked (renders of both views included), then the server stopped: its
    home and working folder are as empty as they were, and its temporary folder is gone."""
    assert server.ask("GET", "/")[0] == 200
    assert server.ask("GET", "/static/app.js")[0] == 200
    for path in ("/api/defaults", "/api/programs", "/api/exercises"):
        assert server.ask("GET", path)[0] == 200
    server.post("/api/check", {"source": LECTURE})
    server.post("/api/format", {"source": LECTURE})
    server.post("/api/render", {"source": LECTURE, "numerics": "fast", "depth": 3})
    server.post("/api/render", {"source": LECTURE, "view": "difference", "depth": 3})
    server.post("/api/pick", {"source": LECTURE, "x": 256, "y": 256})
    server.post("/api/exercises/cross", {"source": EXERCISES["cross"].solution})
    server.post("/api/render", {"source": "!!VP1.0\nEND"}, status=400)
    (workspace,) = server.tmp.iterdir()  # the one folder it writes in, in TMPDIR
    assert workspace.name.startswith("vpasm-serve-")
    # numba's machine code for vpasm's own math went there too, not into the package.
    assert any((workspace / "numba").rglob("*.nbi"))
    assert server.stop() in (0, 128 + signal.SIGTERM)
    assert files_under(server.home) == [] and files_under(server.cwd) == []
    assert files_under(server.tmp) == []
    assert package_files() == server.package_before
    assert "Traceback" not in "".join(server.output)
