"""`vpasm serve` for a class on one server (issue 26): work by cost (cheap requests never wait
behind renders; the render queue is bounded per client and in all, taken round-robin, with a
time limit and cancellation), only the page may ask (Content-Type, Origin, Host, token), one
split of the source per check, and uvicorn's connection handling (JSON for malformed HTTP, a
header timeout, a connection limit, one log line per client that goes away).

The pool is tested on its own with blocking jobs (no timing: each test waits on events); the
app through Starlette's TestClient; the connections through uvicorn in this process on
127.0.0.1 with its timeouts shortened; `--host` and `--token` through the command."""

from __future__ import annotations

import asyncio
import http.client
import json
import logging
import re
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import Future
from typing import Any

import pytest
from conftest import PROGRAMS
from starlette.testclient import TestClient

import vpasm
from vpasm.serve import app as serve_app
from vpasm.serve import core
from vpasm.serve.work import CHEAP, HEAVY, Busy, Pool

LECTURE = (PROGRAMS / "lecture_lighting.vp").read_text()
JSON = {"content-type": "application/json"}
WAIT = 60.0  # seconds any event here may take on a loaded machine (never reached when right)


# ------------------------------------------------------------------------------- the pool

def blocker(gate: threading.Event, started: threading.Event | None = None) -> Any:
    def fn(*_: Any, work: core.Work | None = None) -> str:
        if started is not None:
            started.set()
        while not gate.wait(0.01):
            if work is not None:
                work.check()
        return "done"
    return fn


def test_clients_take_turns_whatever_one_of_them_queued() -> None:
    pool = Pool("t", 1, max_waiting=100, per_client=100, limit=None)
    gate, started, order = threading.Event(), threading.Event(), []
    first = pool.submit("a", blocker(gate, started))
    assert started.wait(WAIT)  # the worker is busy: everything below queues
    jobs = [pool.submit("a", order.append, f"a{k}") for k in range(4)]
    jobs += [pool.submit("b", order.append, "b0"), pool.submit("c", order.append, "c0")]
    gate.set()
    for job in [first, *jobs]:
        job.future.result(WAIT)
    # a queued four before b and c asked: each of them still waits for one of a's only.
    assert order == ["a0", "b0", "c0", "a1", "a2", "a3"]
    pool.close()


def test_a_full_queue_is_busy_per_client_and_in_all() -> None:
    pool = Pool("t", 1, max_waiting=3, per_client=2, limit=None)
    gate, started = threading.Event(), threading.Event()
    pool.submit("a", blocker(gate, started))
    assert started.wait(WAIT)
    pool.submit("a", blocker(gate))
    with pytest.raises(Busy, match="you have 2 waiting or running") as mine:
        pool.submit("a", blocker(gate))
    assert mine.value.retry_after >= 1
    pool.submit("b", blocker(gate))
    pool.submit("c", blocker(gate))  # waiting: a, b and c
    with pytest.raises(Busy, match="3 are waiting"):
        pool.submit("d", blocker(gate))
    assert pool.status()["refused"] == 2 and pool.status()["waiting"] == 3
    gate.set()
    pool.close()


def test_an_abandoned_job_never_starts_and_a_running_one_stops_at_its_checkpoint() -> None:
    pool = Pool("t", 1, max_waiting=10, per_client=10, limit=None)
    gate, started, ran = threading.Event(), threading.Event(), threading.Event()
    running = pool.submit("a", blocker(gate, started), takes_work=True)
    assert started.wait(WAIT)
    waiting = pool.submit("b", lambda: ran.set())
    pool.abandon(waiting)
    with pytest.raises(core.Abandoned):
        waiting.future.result(WAIT)
    pool.abandon(running)  # it never returns by itself (the gate stays shut)
    with pytest.raises(core.Abandoned):
        running.future.result(WAIT)
    after = pool.submit("b", lambda: "next")
    assert after.future.result(WAIT) == "next" and not ran.is_set()
    status = pool.status()
    assert (status["dropped"], status["stopped"], status["done"]) == (1, 1, 1)
    pool.close()


def test_a_job_past_its_time_limit_stops_with_a_clear_error() -> None:
    pool = Pool("t", 1, max_waiting=10, per_client=10, limit=0.05)
    job = pool.submit("a", blocker(threading.Event()), takes_work=True)
    with pytest.raises(core.TimeLimit, match=r"limit of 0\.05 s"):
        job.future.result(WAIT)
    pool.close()


def test_held_workers_start_nothing_and_no_clock_runs_until_released() -> None:
    pool = Pool("t", 1, max_waiting=10, per_client=10, limit=0.05)
    ready = pool.hold()
    started = threading.Event()

    def go(work: core.Work) -> str:
        started.set()
        work.check()  # its clock started when it did
        return "done"

    job = pool.submit("a", go, takes_work=True)
    assert not started.wait(0.2) and not job.future.done()  # 0.2 s: four time limits
    ready.set()
    assert job.future.result(WAIT) == "done"
    pool.close()


# --------------------------------------------------------------------------------- the app

@pytest.fixture()
def client() -> Iterator[TestClient]:
    with TestClient(serve_app.create_app(workers=1), base_url="http://127.0.0.1") as c:
        yield c


def test_every_api_route_has_a_cost_class() -> None:
    app = serve_app.create_app()
    paths = {r.path for r in app.routes if r.path.startswith("/api/")}
    assert paths == set(serve_app.COST)
    assert serve_app.COST["/api/render"] == serve_app.COST["/api/pick"] == HEAVY
    assert serve_app.COST["/api/check"] == serve_app.COST["/api/format"] == CHEAP
    with pytest.raises(KeyError, match="cost class"):
        serve_app.api_route("/api/new", core.programs, core.Workspace())


def test_a_check_is_answered_while_every_render_worker_is_busy(client: TestClient) -> None:
    heavy: Pool = client.app.state.pools[HEAVY]
    gate, started = threading.Event(), threading.Event()
    heavy.submit("someone", blocker(gate, started))
    assert started.wait(WAIT)
    heavy.submit("someone else", blocker(gate))
    try:
        r = client.post("/api/check", json={"source": LECTURE})
        assert r.status_code == 200 and r.json()["ok"]
        assert heavy.status()["running"] == 1 and heavy.status()["waiting"] == 1
    finally:
        gate.set()


def test_a_client_with_a_full_queue_gets_429_with_retry_after(client: TestClient) -> None:
    heavy: Pool = client.app.state.pools[HEAVY]
    gate = threading.Event()
    for _ in range(heavy.per_client):
        heavy.submit("testclient", blocker(gate))
    try:
        r = client.post("/api/render", json={"source": LECTURE})
        assert r.status_code == 429, r.text
        assert int(r.headers["retry-after"]) >= 1 and r.json()["retry_after"] >= 1
        assert "waiting or running" in r.json()["error"]
        assert client.post("/api/check", json={"source": LECTURE}).status_code == 200
    finally:
        gate.set()


def test_a_render_past_the_time_limit_is_a_json_503() -> None:
    with TestClient(serve_app.create_app(time_limit=1e-6), base_url="http://127.0.0.1") as c:
        r = c.post("/api/render", json={"source": LECTURE, "depth": 7})
        assert r.status_code == 503, r.text
        assert r.json()["kind"] == "TimeLimit" and "limit of 1e-06 s" in r.json()["error"]
        assert c.post("/api/check", json={"source": LECTURE}).status_code == 200
        assert c.get("/api/status").json()["pools"][HEAVY]["stopped"] == 1


@pytest.mark.parametrize(("headers", "status", "says"), [
    ({"content-type": "text/plain"}, 415, "not 'text/plain'"),
    ({"content-type": "application/x-www-form-urlencoded"}, 415, "application/json"),
    ({"content-type": "multipart/form-data; boundary=x"}, 415, "application/json"),
    ({}, 415, "no Content-Type"),
    ({"content-type": "application/json", "origin": "http://evil.example"}, 403,
     "'http://evil.example'"),
    ({"content-type": "application/json", "origin": "http://127.0.0.1:9999"}, 403,
     "only this server's own page"),
    ({"content-type": "application/json", "origin": "null"}, 403, "'null'"),
    ({"content-type": "text/plain", "origin": "https://127.0.0.1"}, 403, "own page"),
])
def test_only_the_page_may_post(client: TestClient, headers: dict[str, str], status: int,
                                says: str) -> None:
    body = json.dumps({"source": LECTURE})
    r = client.post("/api/render", content=body, headers=headers)
    assert r.status_code == status and r.headers["content-type"] == "application/json"
    assert says in r.json()["error"]
    refused = client.get("/api/status").json()["refused"]
    assert refused == {"origin" if status == 403 else "content_type": 1}
    assert client.app.state.pools[HEAVY].status()["done"] == 0  # nothing ran


def test_the_pages_own_origin_and_json_with_a_charset_are_served(client: TestClient) -> None:
    for host in ("127.0.0.1", "localhost:8000", "[::1]:8000"):
        origin = f"http://{host}"
        r = client.post("/api/check", content=json.dumps({"source": LECTURE}),
                        headers={"content-type": "Application/JSON; charset=utf-8",
                                 "origin": origin, "host": host})
        assert r.status_code == 200, r.text
    assert client.get("/api/defaults", headers={"origin": "http://127.0.0.1"}).status_code == 200
    assert client.get("/", headers={"origin": "http://evil.example"}).status_code == 403


def test_a_token_guards_every_api_call_and_the_page_keeps_it() -> None:
    token = "class-token-1234"
    app = serve_app.create_app(allowed_hosts=["lab.example"], token=token)
    with TestClient(app, base_url="http://lab.example") as c:
        for path in ("/api/defaults", "/api/status"):
            r = c.get(path)
            assert r.status_code == 401 and "?token=" in r.json()["error"]
        assert c.post("/api/check", json={"source": LECTURE}).status_code == 401
        bearer = {"authorization": f"Bearer {token}"}
        assert c.get("/api/defaults", headers=bearer).status_code == 200
        assert c.get("/api/defaults", headers={"authorization": "Bearer nope"}).status_code == 401
        wrong = c.get("/?token=nope")
        assert wrong.status_code == 200 and "set-cookie" not in wrong.headers
        assert c.get("/api/defaults").status_code == 401
        page = c.get(f"/?token={token}")  # the printed address
        cookie = page.headers["set-cookie"]
        assert "HttpOnly" in cookie and "SameSite=strict" in cookie
        assert c.post("/api/check", json={"source": LECTURE}).status_code == 200  # its cookie
        assert c.get("/static/app.js").status_code == 200  # the page's files are not secret
        assert c.get("/", headers={"host": "other.example"}).status_code == 400


def test_the_hosts_a_server_answers_to() -> None:
    loop2 = serve_app.allowed_hosts("127.0.0.2")
    assert "127.0.0.2" in loop2 and set(serve_app.LOOPBACK_HOSTS) <= set(loop2)
    assert serve_app.allowed_hosts("192.0.2.7", ["Lab.Example"]) == ["192.0.2.7", "lab.example"]
    assert serve_app.allowed_hosts("[2001:db8::7]") == ["2001:db8::7"]
    anywhere = serve_app.allowed_hosts("0.0.0.0")
    assert socket.gethostname().lower() in anywhere and "localhost" in anywhere


def test_diagnostics_split_the_source_once(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []

    class Counting:
        def split(self, text: str) -> list[str]:
            calls.append(len(text))
            return re.split(r"\r\n|\r|\n", text)

    monkeypatch.setattr(core, "_LINES", Counting())
    broken = "!!VP1.0\n" + "MOV R0, R13;\n" * 129 + "MOV o[HPOS], v[0];\n" + "#\n" * 2000 + "END"
    out = core.check({"source": broken})
    assert len(out["diagnostics"]) >= 129 and len(calls) == 1
    assert all(d["length"] == 3 for d in out["diagnostics"] if d["code"] == "bad-register")


# -------------------------------------------------------------------------- the connections

class Live:
    """The app under uvicorn with `vpasm serve`'s protocol, in a thread of this process (no
    render draws here: GL's context belongs to the thread that makes it, and the GL tests of
    this process make it on theirs)."""

    def __init__(self, log_level: str = "warning") -> None:
        import uvicorn

        self.sock = serve_app.listen("127.0.0.1", 0)
        self.port = self.sock.getsockname()[1]
        self.app = serve_app.create_app(workers=1)
        self.server = uvicorn.Server(uvicorn.Config(
            self.app, log_level=log_level, lifespan="on", http=serve_app._http_protocol(),
            timeout_keep_alive=serve_app.KEEP_ALIVE, log_config=None))
        self.thread = threading.Thread(target=lambda: asyncio.run(
            self.server.serve(sockets=[self.sock])), daemon=True)
        self.thread.start()
        deadline = time.monotonic() + WAIT
        while not self.server.started:
            assert time.monotonic() < deadline, "uvicorn did not start"
            time.sleep(0.01)

    def raw(self, data: bytes, read: bool = True, source: str = "") -> bytes:
        with socket.create_connection(("127.0.0.1", self.port), timeout=WAIT,
                                      source_address=(source, 0) if source else None) as s:
            s.sendall(data)
            if not read:
                return b""
            out = b""
            while chunk := s.recv(65536):
                out += chunk
            return out

    def status(self) -> dict[str, Any]:
        conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=WAIT)
        conn.request("GET", "/api/status")
        doc = json.loads(conn.getresponse().read())
        conn.close()
        return dict(doc)

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(WAIT)
        self.sock.close()


@pytest.fixture()
def live(monkeypatch: pytest.MonkeyPatch) -> Iterator[Live]:
    monkeypatch.setattr(serve_app, "HEADER_TIMEOUT", 0.5)
    s = Live()
    yield s
    s.stop()


@pytest.mark.parametrize("garbage", [b"GARBAGE\r\n\r\n", b"GET / HTTP/1.1\r\nHost\r\n\r\n",
                                     b"POST /api/check HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                                     b"Content-Length: -4\r\n\r\n"])
def test_malformed_http_gets_a_json_400(live: Live, garbage: bytes) -> None:
    head, _, body = live.raw(garbage).partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 400 ")
    assert b"content-type: application/json" in head.lower()
    assert json.loads(body)["status"] == 400


def test_a_connection_that_never_finishes_its_headers_is_closed(live: Live) -> None:
    with socket.create_connection(("127.0.0.1", live.port), timeout=WAIT) as s:
        s.sendall(b"GET /api/defaults HTTP/1.1\r\nHost: 127.0.0.1\r\n")  # and nothing more
        assert s.recv(100) == b""  # closed by the server (the recv does not time out)


def test_connections_past_the_limit_get_a_json_503(live: Live,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(serve_app, "MAX_CONNECTIONS", 8)
    held = [socket.create_connection(("127.0.0.1", live.port), timeout=WAIT) for _ in range(8)]
    try:
        head, _, body = live.raw(b"GET /api/defaults HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n") \
            .partition(b"\r\n\r\n")
        assert head.startswith(b"HTTP/1.1 503 ") and "8 connections" in json.loads(body)["error"]
    finally:
        for s in held:
            s.close()


def heavy_render() -> bytes:
    body = json.dumps({"source": LECTURE, "depth": 7})
    return (f"POST /api/render HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json"
            f"\r\nContent-Length: {len(body)}\r\n\r\n{body}").encode()


def endless_render(ws: core.Workspace, doc: Any, work: core.Work = core.INLINE) -> Any:
    """A render that never ends by itself: its checkpoints are where it can be stopped."""
    while True:
        work.check()
        time.sleep(0.005)


def test_abandoned_renders_are_dropped_and_logged_once_each(
        monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture) -> None:
    """20 students ask for a render that would never end and hang up: the one running stops
    at its next checkpoint, the rest never start, and a check is answered after them."""
    monkeypatch.setattr(core, "render", endless_render)
    live = Live()
    try:
        caplog.set_level(logging.WARNING, "vpasm.serve")
        for k in range(20):  # 20 students (one client may have only 4 in the queue)
            live.raw(heavy_render(), read=False, source=f"127.0.3.{k + 1}")  # and hang up
        deadline = time.monotonic() + WAIT
        while (heavy := live.status()["pools"][HEAVY])["waiting"] or heavy["running"] \
                or heavy["dropped"] + heavy["stopped"] < 20:
            assert time.monotonic() < deadline, heavy
            time.sleep(0.05)
        assert heavy["done"] == 0 and heavy["stopped"] >= 1 and heavy["dropped"] >= 1
        gone = [r for r in caplog.records if "went away" in r.getMessage()]
        assert len(gone) == 20 and not any(r.exc_info for r in caplog.records)
        conn = http.client.HTTPConnection("127.0.0.1", live.port, timeout=WAIT)
        conn.request("POST", "/api/check", json.dumps({"source": LECTURE}), JSON)
        assert conn.getresponse().status == 200
        conn.close()
    finally:
        live.stop()


def test_a_client_that_goes_mid_body_is_one_log_line(
        live: Live, caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.WARNING)
    for _ in range(5):
        live.raw(b"POST /api/check HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: "
                 b"application/json\r\nContent-Length: 1000\r\n\r\n{\"source\": ", read=False)
    deadline = time.monotonic() + WAIT
    while len([r for r in caplog.records if "before its request was read" in r.getMessage()]) < 5:
        assert time.monotonic() < deadline, [r.getMessage() for r in caplog.records]
        time.sleep(0.05)
    assert not any(r.exc_info for r in caplog.records)
    assert not any("internal error" in r.getMessage() for r in caplog.records)


# ---------------------------------------------------------------------------- the command

def start(*args: str) -> tuple[subprocess.Popen[str], str]:
    proc = subprocess.Popen([sys.executable, "-m", "vpasm.cli", "serve", "--port", "0", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            stdin=subprocess.DEVNULL)
    assert proc.stdout is not None
    lines: Future[str] = Future()

    def read() -> None:
        assert proc.stdout is not None
        out = ""
        for line in proc.stdout:
            out += line
            if "http://" in line and not lines.done():
                lines.set_result(line)
        if not lines.done():
            lines.set_result(out)

    threading.Thread(target=read, daemon=True).start()
    return proc, lines.result(WAIT)


def ask(url: str, path: str, host: str | None = None,
        headers: dict[str, str] | None = None) -> int:
    m = re.match(r"http://\[?([^\]/]+?)\]?:(\d+)/", url)
    assert m, url
    conn = http.client.HTTPConnection(m.group(1), int(m.group(2)), timeout=WAIT)
    conn.request("GET", path, headers={**({"Host": host} if host else {}), **(headers or {})})
    status = conn.getresponse().status
    conn.close()
    return status


def test_every_loopback_host_works_and_a_token_is_in_the_printed_address() -> None:
    proc, line = start("--host", "127.0.0.2", "--token")
    try:
        m = re.search(r"(http://127\.0\.0\.2:\d+/)\?token=([\w-]+) ", line)
        assert m, line
        url, token = m.groups()
        assert len(token) >= 16
        assert ask(url, "/") == 200  # the page, as the browser asks for it: Host 127.0.0.2
        assert ask(url, "/api/defaults") == 401
        assert ask(url, "/api/defaults", headers={"Authorization": f"Bearer {token}"}) == 200
        assert ask(url, "/", host="evil.example") == 400
    finally:
        proc.terminate()
        proc.wait(WAIT)


def test_a_bad_token_or_worker_count_is_an_error_naming_the_option() -> None:
    with pytest.raises(vpasm.InputError, match="--token: at least 8"):
        serve_app.serve(token="short", announce=lambda _: None)
    with pytest.raises(vpasm.InputError, match="--workers 0"):
        serve_app.serve(workers=0, announce=lambda _: None)


def test_the_commands_class_server_options() -> None:
    from vpasm.cli.main import build_parser

    args = build_parser().parse_args(["serve", "--host", "0.0.0.0", "--allow-host", "lab-pc",
                                      "--allow-host", "lab-pc.example.edu", "--token",
                                      "--workers", "2", "--time-limit", "30"])
    assert (args.allow_host, args.token, args.workers, args.time_limit) == \
        (["lab-pc", "lab-pc.example.edu"], "", 2, 30.0)
    plain = build_parser().parse_args(["serve"])
    assert (plain.allow_host, plain.token, plain.workers, plain.time_limit) == \
        ([], None, None, None)


def test_the_server_keeps_even_the_system_temporary_folder_inside_its_own(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Any) -> None:
    """A library that writes into the system's temporary folder (lark's cached parser tables)
    writes into the server's folder, which goes when the server stops."""
    import os
    import tempfile

    for name in ("TMPDIR", "XDG_CACHE_HOME", "VPASM_CACHE_DIR", "NUMBA_CACHE_DIR",
                 "MESA_SHADER_CACHE_DIR"):
        monkeypatch.setenv(name, os.environ.get(name, ""))
    monkeypatch.setattr(tempfile, "tempdir", None)
    ws = core.Workspace(tmp_path / "ws")
    (tmp_path / "ws").mkdir()
    serve_app._private_caches(ws)
    assert tempfile.gettempdir() == str(tmp_path / "ws" / "tmp") == os.environ["TMPDIR"]
    with tempfile.NamedTemporaryFile() as f:
        assert f.name.startswith(str(tmp_path / "ws"))
