"""Benchmark (pytest-benchmark): what a slider move on vpasm serve's page costs, end to end
over HTTP: ``vpasm serve`` in a process of its own, one keep-alive connection without Nagle's
delay (as a browser keeps one), each round a render request with a new n_s (so nothing is
reused), the JSON answer read and parsed. At the default sphere depth (5: 12 288 vertices) the
median is meant to stay under 100 ms; the page itself shows each round trip it makes. Run with
``make bench``; never part of the unit test run."""

from __future__ import annotations

import http.client
import itertools
import json
import os
import socket
import statistics
from collections.abc import Iterator
from typing import Any

import pytest
from conftest import PROGRAMS
from test_serve_http import Server

LECTURE = (PROGRAMS / "lecture_lighting.vp").read_text()
TARGET_MS = 100.0


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    s = Server(tmp_path_factory.mktemp("serve"))
    s.post("/api/render", {"source": LECTURE})  # the first render compiles and loads
    yield s
    s.stop()


@pytest.mark.parametrize(("case", "request_"), [
    ("default: two panels (I_l = 2 and 1), depth 5", {}),
    ("one panel, depth 5", {"highlight": False}),
    ("two panels, depth 6 (49 152 vertices)", {"depth": 6}),
])
def test_render_round_trip(benchmark: Any, server: Server, case: str,
                           request_: dict[str, Any]) -> None:
    conn = http.client.HTTPConnection(server.host, server.port, timeout=60)
    conn.connect()
    # As browsers do: http.client writes the headers and the body apart, and with Nagle's
    # algorithm on, the body would wait for the server's delayed ACK (40 ms on Linux).
    conn.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    exponents = itertools.cycle(range(5, 45))

    server_ms: list[float] = []

    def slider_move() -> None:
        body = json.dumps({"source": LECTURE, **request_,
                           "terms": {"n_s": float(next(exponents))}})
        conn.request("POST", "/api/render", body, {"Content-Type": "application/json"})
        r = conn.getresponse()
        doc = json.loads(r.read())
        assert r.status == 200, doc
        server_ms.append(doc["compute_ms"])

    for _ in range(3):
        slider_move()
    server_ms.clear()
    benchmark.pedantic(slider_move, rounds=40, iterations=1)
    conn.close()
    median = benchmark.stats.stats.median * 1000
    computing = statistics.median(server_ms)
    benchmark.extra_info.update(case=case, median_ms=median, server_median_ms=computing,
                                target_ms=TARGET_MS)
    verdict = "under" if median < TARGET_MS else "OVER"
    print(f"\nvpasm serve /api/render round trip, {case}: median {median:.1f} ms, of which "
          f"the server computes {computing:.1f} ms ({verdict} the {TARGET_MS:g} ms target; "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")
