"""A class on one server: ``vpasm serve`` under N clients on the loopback interface (issue 26).

Starts ``vpasm serve --port 0`` in a process of its own (or asks ``--url``), then runs three
phases, each bounded in time:

``crowd``     ``--renderers`` clients render continuously (the lecture program at depth 6 and 7,
              both views, and one request in five a pick; one render in ``--heavy-every`` runs
              a 128-instruction program instead) while ``--students`` clients ask the cheap
              routes (check, format, defaults, programs, exercises, an exercise) with a pause
              between requests, as students typing at the page do. Every route is asked.
``abandoned`` ``--abandoned`` clients each send the heaviest render (128 instructions, depth 7,
              1024 px, difference view) and hang up at once; then one check, timed.
``after``     one check and one render once more, timed.

Each client has its own loopback source address (127.0.1.k), as each student has an address
of their own. Printed: per route the count, p50/p95/p99 in ms and the errors (by status);
throughput; the server's peak RSS (it and its children, sampled every 0.2 s). ``--json FILE``
writes the same. ``--python`` and ``--pythonpath`` run the server from another checkout, to
measure two side by side (``--workers`` is passed through when given).

    python tests/bench/load.py                      # make load
    python tests/bench/load.py --renderers 30 --seconds 30
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import queue
import random
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import psutil

ROOT = Path(__file__).resolve().parents[2]
LECTURE = (ROOT / "programs" / "lecture_lighting.vp").read_text()
_BODY = [line.split("#")[0].strip() for line in LECTURE.splitlines()]
_BODY = [line for line in _BODY if line and not line.startswith("!!") and line != "END"]
#: 128 instructions: the lecture program with the normal renormalized 38 times before it is lit.
HEAVY = "\n".join(["!!VP1.0", *_BODY[:7],
                   *["DP3 R4.x, R0, R0;", "RSQ R4.x, R4.x;", "MUL R0.xyz, R0, R4.x;"] * 38,
                   *_BODY[7:], "END"])
BROKEN = "!!VP1.0\nMOV R0, R1;\nMUL o[HPOS], v[0];\nEND"  # two diagnostics
MAX_CLIENTS = 200
MAX_SECONDS = 120


def percentile(values: list[float], q: float) -> float:
    """The ``q``-quantile (nearest rank) of ``values``."""
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q * len(ordered) + 0.5) - 1))]


class Server:
    """``vpasm serve --port 0`` in a process of its own, its temporary folder in a fresh
    TMPDIR; stopped with SIGTERM."""

    def __init__(self, python: str, pythonpath: str | None, workers: int | None) -> None:
        self.tmp = tempfile.TemporaryDirectory(prefix="vpasm-load-")
        env = dict(os.environ, TMPDIR=self.tmp.name, PYTHONDONTWRITEBYTECODE="1")
        if pythonpath:
            env["PYTHONPATH"] = pythonpath
        cmd = [python, "-m", "vpasm.cli", "serve", "--port", "0"]
        if workers is not None:
            cmd += ["--workers", str(workers)]
        self.proc = subprocess.Popen(cmd, env=env, cwd=self.tmp.name, stdin=subprocess.DEVNULL,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True, start_new_session=True)
        self.log: list[str] = []
        lines: queue.Queue[str] = queue.Queue()

        def read() -> None:
            assert self.proc.stdout is not None
            for line in self.proc.stdout:
                self.log.append(line)
                lines.put(line)

        threading.Thread(target=read, daemon=True).start()
        try:
            first = lines.get(timeout=60)
        except queue.Empty:
            self.stop()
            raise SystemExit("vpasm serve printed nothing in 60 s") from None
        m = re.search(r"http://([\d.]+):(\d+)/", first)
        if not m:
            self.stop()
            raise SystemExit(f"vpasm serve said: {first}{''.join(self.log)}")
        self.host, self.port = m.group(1), int(m.group(2))

    def rss_mib(self) -> float:
        try:
            p = psutil.Process(self.proc.pid)
            return sum(q.memory_info().rss for q in [p, *p.children(recursive=True)]) / 2**20
        except psutil.Error:
            return 0.0

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.tmp.cleanup()


SLOWEST = 10  # cheap answers kept for the slowest-answers line


class Stats:
    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.ms: dict[str, list[float]] = defaultdict(list)
        self.errors: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
        self.started = time.perf_counter()
        # (ms, route, seconds into the phase, whether the request opened a connection): the
        # slowest few say whether a tail is one event (every route at the same moment) or many
        self.slow: list[tuple[float, str, float, bool]] = []

    def add(self, route: str, ms: float, status: int | str, at: float = 0.0,
            fresh: bool = False) -> None:
        with self.lock:
            if status == 200:
                self.ms[route].append(ms)
                if not route.startswith(("render", "pick")):
                    self.slow = sorted([*self.slow, (ms, route, at - self.started, fresh)],
                                       reverse=True)[:SLOWEST]
            else:
                self.errors[route][str(status)] += 1

    def table(self, seconds: float) -> dict[str, Any]:
        rows = {}
        for route in sorted(set(self.ms) | set(self.errors)):
            ms = self.ms.get(route, [])
            rows[route] = {"ok": len(ms), "errors": dict(self.errors.get(route, {})),
                           **({f"p{q}": percentile(ms, q / 100) for q in (50, 95, 99)}
                              if ms else {})}
        done = sum(len(v) for v in self.ms.values())
        slowest = [{"route": r, "ms": ms, "at_s": at, "new_connection": fresh}
                   for ms, r, at, fresh in self.slow]
        return {"routes": rows, "seconds": seconds, "answered_per_s": done / seconds,
                "slowest_cheap": slowest}


class Client:
    """One keep-alive connection from its own loopback address."""

    def __init__(self, host: str, port: int, index: int) -> None:
        self.host, self.port = host, port
        self.source = f"127.0.1.{index % 250 + 1}" if host.startswith("127.") else ""
        self.conn: http.client.HTTPConnection | None = None
        self.connected = False  # whether the last `ask` opened a connection

    def ask(self, method: str, path: str, body: Any = None,
            timeout: float = 120.0) -> tuple[int | str, bytes]:
        self.connected = False
        for attempt in (0, 1):
            if self.conn is None:
                self.connected = True
                self.conn = http.client.HTTPConnection(
                    self.host, self.port, timeout=timeout,
                    source_address=(self.source, 0) if self.source else None)
                self.conn.connect()
                self.conn.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            try:
                data = None if body is None else json.dumps(body).encode()
                self.conn.request(method, path, data,
                                  {"Content-Type": "application/json"} if data else {})
                r = self.conn.getresponse()
                payload = r.read()
                if r.getheader("connection", "").lower() == "close":
                    self.close()
                return r.status, payload
            except (ConnectionError, http.client.HTTPException, OSError) as exc:
                self.close()
                if attempt or not isinstance(exc, http.client.RemoteDisconnected):
                    return type(exc).__name__, b""
        return "unreachable", b""

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()
            self.conn = None


def timed(stats: Stats, client: Client, route: str, method: str, path: str,
          body: Any = None) -> None:
    t = time.perf_counter()
    status, _ = client.ask(method, path, body)
    stats.add(route, 1000 * (time.perf_counter() - t), status, t, client.connected)


def renderer(host: str, port: int, index: int, stop: float, stats: Stats,
             heavy_every: int, depths: tuple[int, ...], think: float) -> None:
    client, rng = Client(host, port, index), random.Random(index)
    while time.monotonic() < stop:
        if think:
            time.sleep(rng.uniform(0, 2 * think))
        depth = rng.choice(depths)
        if rng.random() < 0.2:
            timed(stats, client, f"pick d{depth}", "POST", "/api/pick",
                  {"source": LECTURE, "depth": depth, "x": rng.uniform(150, 350),
                   "y": rng.uniform(150, 350)})
            continue
        heavy = heavy_every > 0 and rng.randrange(heavy_every) == 0
        body = {"source": HEAVY if heavy else LECTURE, "depth": depth,
                "view": rng.choice(("color", "difference")),
                "terms": {"n_s": float(rng.randint(5, 40))}}
        timed(stats, client, f"render d{depth}", "POST", "/api/render", body)
    client.close()


def student(host: str, port: int, index: int, stop: float, stats: Stats) -> None:
    client, rng = Client(host, port, index), random.Random(1000 + index)
    cross = ("!!VP1.0\nMOV o[HPOS], v[OPOS];\nMOV R0, v[TEX0];\nMOV R1, v[TEX1];\n"
             "MUL R2, R0.zxyw, R1.yzxw;\nMAD o[TEX2].xyz, R0.yzxw, R1.zxyw, -R2;\nEND")
    while time.monotonic() < stop:
        r = rng.random()
        if r < 0.5:
            timed(stats, client, "check", "POST", "/api/check",
                  {"source": rng.choice((LECTURE, BROKEN))})
        elif r < 0.6:
            timed(stats, client, "format", "POST", "/api/format", {"source": LECTURE})
        elif r < 0.7:
            timed(stats, client, "defaults", "GET", "/api/defaults")
        elif r < 0.8:
            timed(stats, client, "programs", "GET", "/api/programs")
        elif r < 0.9:
            timed(stats, client, "exercises", "GET", "/api/exercises")
        else:
            timed(stats, client, "exercise", "POST", "/api/exercises/cross", {"source": cross})
        time.sleep(rng.uniform(0.05, 0.3))
    client.close()


def abandon(host: str, port: int, index: int) -> None:
    """Send the heaviest render and hang up without reading the answer."""
    body = json.dumps({"source": HEAVY, "depth": 7, "size": 1024, "view": "difference"})
    request = (f"POST /api/render HTTP/1.1\r\nHost: {host}:{port}\r\nContent-Type: "
               f"application/json\r\nContent-Length: {len(body)}\r\n\r\n{body}").encode()
    with socket.create_connection((host, port), source_address=(f"127.0.2.{index + 1}", 0)) as s:
        s.sendall(request)


def crowd(server: Server, renderers: int, students: int, seconds: float,
          heavy_every: int, depths: tuple[int, ...], think: float) -> dict[str, Any]:
    stats, stop = Stats(), time.monotonic() + seconds
    threads = [threading.Thread(target=renderer, args=(server.host, server.port, k, stop, stats,
                                                       heavy_every, depths, think))
               for k in range(renderers)]
    threads += [threading.Thread(target=student, args=(server.host, server.port,
                                                       renderers + k, stop, stats))
                for k in range(students)]
    peak = server.rss_mib()
    started = time.monotonic()
    for t in threads:
        t.start()
    while any(t.is_alive() for t in threads):
        peak = max(peak, server.rss_mib())
        time.sleep(0.2)
        if time.monotonic() > stop + 180:  # a request stuck past its own timeout
            break
    out = stats.table(time.monotonic() - started)
    out["peak_rss_mib"] = peak
    return out


def after_abandoned(server: Server, count: int) -> dict[str, Any]:
    for k in range(count):
        abandon(server.host, server.port, k)
    time.sleep(0.2)  # the requests have reached the server and their clients are gone
    client = Client(server.host, server.port, 249)
    t = time.perf_counter()
    status, _ = client.ask("POST", "/api/check", {"source": "!!VP1.0\nMOV o[HPOS], v[0];\nEND"})
    check_ms = 1000 * (time.perf_counter() - t)
    t = time.perf_counter()
    render_status, _ = client.ask("POST", "/api/render", {"source": LECTURE})
    render_ms = 1000 * (time.perf_counter() - t)
    client.close()
    return {"abandoned": count, "check_ms": check_ms, "check_status": status,
            "render_ms": render_ms, "render_status": render_status}


def show(name: str, result: dict[str, Any]) -> None:
    print(f"\n{name}: {result['seconds']:.1f} s, {result['answered_per_s']:.1f} answers/s, "
          f"server peak RSS {result['peak_rss_mib']:.0f} MiB")
    print(f"  {'route':<12}{'ok':>6}{'p50 ms':>10}{'p95 ms':>10}{'p99 ms':>10}  errors")
    for route, row in result["routes"].items():
        ps = "".join(f"{row[k]:>10.0f}" if k in row else f"{'-':>10}"
                     for k in ("p50", "p95", "p99"))
        errors = ", ".join(f"{n}x {s}" for s, n in row["errors"].items()) or "0"
        print(f"  {route:<12}{row['ok']:>6}{ps}  {errors}")
    if result["slowest_cheap"]:
        print("  slowest cheap answers: " + ", ".join(
            f"{s['route']} {s['ms']:.0f} ms at {s['at_s']:.1f} s"
            f"{' (new connection)' if s['new_connection'] else ''}"
            for s in result["slowest_cheap"][:5]))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--renderers", type=int, default=30)
    ap.add_argument("--students", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--abandoned", type=int, default=20)
    ap.add_argument("--heavy-every", type=int, default=0, metavar="K",
                    help="one render in K runs the 128-instruction program (0: none)")
    ap.add_argument("--depths", default="6,7", help="sphere depths the renderers ask for")
    ap.add_argument("--think", type=float, default=0.0, metavar="S",
                    help="a renderer's mean pause between renders (0: none, continuous)")
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--pythonpath", default=str(ROOT))
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    if not (0 <= args.renderers + args.students <= MAX_CLIENTS and
            0 <= args.abandoned <= MAX_CLIENTS and 0 < args.seconds <= MAX_SECONDS):
        ap.error(f"at most {MAX_CLIENTS} clients and {MAX_SECONDS} s")
    try:
        depths = tuple(int(d) for d in args.depths.split(","))
    except ValueError:
        ap.error(f"--depths {args.depths}: whole numbers, comma-separated")
    server = Server(args.python, args.pythonpath, args.workers)
    try:
        warm = Client(server.host, server.port, 0)
        warm.ask("POST", "/api/render", {"source": HEAVY, "depth": 7, "view": "difference"})
        warm.close()
        print(f"vpasm serve from {args.pythonpath} on {server.host}:{server.port}, "
              f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
        result: dict[str, Any] = {"cpus": os.cpu_count(), "pythonpath": args.pythonpath}
        result["crowd"] = crowd(server, args.renderers, args.students, args.seconds,
                                 args.heavy_every, depths, args.think)
        show(f"crowd ({args.renderers} rendering, {args.students} students)", result["crowd"])
        if args.abandoned:
            result["abandoned"] = after_abandoned(server, args.abandoned)
            a = result["abandoned"]
            print(f"\nafter {a['abandoned']} abandoned heavy renders: check {a['check_ms']:.0f} "
                  f"ms ({a['check_status']}), then a render {a['render_ms']:.0f} ms "
                  f"({a['render_status']})")
        result["peak_rss_mib"] = max(result["crowd"]["peak_rss_mib"], server.rss_mib())
        tracebacks = sum("Traceback" in line for line in server.log)
        result["log_lines"], result["log_tracebacks"] = len(server.log), tracebacks
        print(f"server log: {len(server.log)} lines, {tracebacks} tracebacks")
    finally:
        server.stop()
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
