"""The web app: Starlette routes over `vpasm.serve.core` and `vpasm.serve.exercises`, the
static page (plain HTML, JavaScript and CSS shipped in the package; nothing is fetched from
anywhere else), and `serve`, which runs it with uvicorn.

Every answer is strict JSON (`vpasm._io.json_text`: NaN and infinities as strings). A bad
request is a JSON error the page shows: 400 with ``error`` (the one line, or a program's
diagnostics rendered as the command line renders them) and ``diagnostics`` for a program that
does not assemble, 413 for a request over the size limits, 404 and 405 for a wrong address or
method, 415 for a body that is not declared JSON, 403 for a request from another web page,
401 for a class server's API asked without its token, 429 (with Retry-After) when the queue of
its kind of work is full, 503 when it ran past the time limit, and 500 with a one-line
``error`` (the traceback goes to the server's log only).

Each API route has a cost class (`COST`): the work runs on that class's workers
(`vpasm.serve.work`), so cheap requests never wait behind renders.
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import inspect
import ipaddress
import json
import logging
import os
import secrets
import signal
import socket
import sys
import tempfile
import threading
import time
import webbrowser
from collections import Counter
from collections.abc import AsyncIterator, Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, ClassVar, Final
from urllib.parse import quote

from starlette.applications import Starlette
from starlette.exceptions import HTTPException
from starlette.middleware import Middleware
from starlette.requests import ClientDisconnect, Request
from starlette.responses import FileResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from .._io import json_text
from ..asm.errors import InputError, ProgramError, VPError
from . import core, exercises, scenes, stepper
from .core import MAX_BODY, TooLarge, Workspace
from .work import CHEAP, HEAVY, NICER, Busy, Pool

STATIC: Final = Path(__file__).resolve().parent / "static"
#: The names a browser may call a server on the loopback interface by. Any other Host header
#: is refused (400), so that a web page elsewhere cannot reach the server by DNS rebinding.
LOOPBACK_HOSTS: Final = ("127.0.0.1", "localhost", "::1")
#: The page may load only what this server sends (and the PNG data: URLs of its renders).
CSP: Final = ("default-src 'self'; img-src 'self' data:; style-src 'self'; script-src 'self'; "
              "connect-src 'self'; frame-ancestors 'none'; form-action 'none'")
#: Work answered on the event loop itself: a few counters, so that it answers when every
#: worker is busy.
INLINE: Final = "inline"
#: Each API route's cost class (`vpasm.serve.work`): ``cheap`` on the cheap workers (never
#: behind a render), ``heavy`` on the render workers (time limit, cancellation). A route
#: made with `api_route` must be here: a new route says what it costs.
COST: Final = {
    "/api/status": INLINE,
    "/api/defaults": CHEAP,
    "/api/programs": CHEAP,
    "/api/check": CHEAP,
    "/api/format": CHEAP,
    "/api/exercises": CHEAP,
    "/api/exercises/{id}": CHEAP,  # one vertex
    "/api/render": HEAVY,
    "/api/pick": HEAVY,
    "/api/scenes": CHEAP,
    "/api/scene": HEAVY,
    "/api/scene/pick": HEAVY,
    "/api/step": HEAVY,  # a scene's mesh is built to find the vertex
    "/api/exercises/{id}/pictures": HEAVY,  # two renders
}
#: Seconds a heavy request may run (it stops at its next checkpoint after), and a client may
#: take to send its body.
TIME_LIMIT: Final = 20.0
BODY_TIMEOUT: Final = 10.0
#: The token's cookie, set when the page is opened with ``?token=`` (sent back by the browser
#: to this host only; SameSite keeps other sites' pages from sending it).
TOKEN_COOKIE: Final = "vpasm_token"
#: float64's largest finite value: no number the page takes is bigger.
FLOAT_MAX: Final = sys.float_info.max
log = logging.getLogger("vpasm.serve")


def heavy_workers() -> int:
    """Render workers for this machine: one per CPU but one (the event loop, the cheap
    workers and GL's thread share that one), at most 4."""
    return max(1, min(4, (os.cpu_count() or 2) - 1))


class StrictJSON(Response):
    media_type = "application/json"

    def render(self, content: Any) -> bytes:
        return json_text(content).encode("utf-8")


def error(status: int, message: str, headers: dict[str, str] | None = None,
          **extra: Any) -> StrictJSON:
    return StrictJSON({"error": message, "status": status, **extra}, status_code=status,
                      headers=headers)


def _refuse_constant(name: str) -> Any:
    raise core.RequestError(f"the request body holds {name}, which is not JSON (write numbers)")


def _int(text: str) -> int:
    """A JSON integer, refused past float64's range (every number the page takes is one):
    also before Python's own limit on the digits it converts (4300)."""
    digits = len(text.lstrip("-"))
    if digits > 309 or abs(value := int(text)) > FLOAT_MAX:
        raise core.RequestError(f"the request body holds an integer of {digits} digits "
                                f"({text[:12]}...), past any number the page takes (float64: "
                                "at most about 1.8e308)")
    return value


def _float(text: str) -> float:
    value = float(text)
    if value in (float("inf"), float("-inf")):
        raise core.RequestError(f"the request body holds the number {text[:40]}, past "
                                "float64's range (at most about 1.8e308)")
    return value


async def _body(request: Request) -> Any:
    """The request body as JSON, read up to `MAX_BODY` bytes (more is refused unread) within
    `BODY_TIMEOUT` seconds."""
    length = request.headers.get("content-length")
    if length is not None and (not length.isdigit() or int(length) > MAX_BODY):
        raise TooLarge(f"the request body is {length[:24]} bytes; the page sends at most "
                       f"{MAX_BODY}")
    data = bytearray()
    try:
        async with asyncio.timeout(BODY_TIMEOUT):
            async for chunk in request.stream():
                data += chunk
                if len(data) > MAX_BODY:
                    raise TooLarge(f"the request body is over {MAX_BODY} bytes")
    except TimeoutError:
        raise core.RequestError(f"the request body took more than {BODY_TIMEOUT:g} s to "
                                "arrive") from None
    if not data:
        raise core.RequestError("the request has no body: send a JSON object")
    try:
        return json.loads(data.decode("utf-8"), parse_constant=_refuse_constant,
                          parse_int=_int, parse_float=_float)
    except UnicodeDecodeError:
        raise core.RequestError("the request body is not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise core.RequestError(f"the request body is not JSON: {exc}") from None
    except RecursionError:
        raise core.RequestError("the request body nests too deeply") from None


def _vp_error(exc: VPError) -> StrictJSON:
    if isinstance(exc, ProgramError):
        return error(400, exc.render(), kind="ProgramError",
                     diagnostics=core.diagnostics_json(exc.diagnostics, exc.source))
    status = 413 if isinstance(exc, TooLarge) else 503 if isinstance(exc, core.TimeLimit) \
        else 400
    return error(status, str(exc), kind=type(exc).__name__)


def _client(request: Request) -> str:
    """Whose request it is, for the per-client queue limits: its address."""
    return request.client.host if request.client else "unknown"


async def _watch(request: Request, pool: Pool, job: Any) -> None:
    """Abandon ``job`` when its client disconnects (the body is read by then, so the next
    message is the disconnect, or nothing until the answer is sent)."""
    while (await request.receive())["type"] != "http.disconnect":
        pass
    pool.abandon(job)


def _api(work: Callable[..., Any], ws: Workspace, *, cost: str, post: bool = True,
         params: Sequence[str] = (), workspace: bool = False) -> Callable[[Request], Any]:
    """An endpoint: the JSON body (for POST) and path parameters go to ``work``, which runs on
    the workers of its ``cost`` class (with ``work=`` its checkpoints, when it takes them);
    vpasm's errors become JSON errors."""
    stoppable = "work" in inspect.signature(work).parameters

    async def endpoint(request: Request) -> Response:
        try:
            args: list[Any] = [request.path_params[p] for p in params]
            if post:
                args.append(await _body(request))
            if workspace:
                args.insert(0, ws)
            if cost == INLINE:
                return StrictJSON(work(*args))
            pool: Pool = request.app.state.pools[cost]
            job = pool.submit(_client(request), work, *args, takes_work=stoppable)
            watcher = asyncio.create_task(_watch(request, pool, job))
            try:
                return StrictJSON(await asyncio.wrap_future(job.future))
            finally:
                watcher.cancel()
        except VPError as exc:
            return _vp_error(exc)
        except Busy as exc:
            return error(429, str(exc), headers={"Retry-After": str(exc.retry_after)},
                         retry_after=exc.retry_after)
        except core.Abandoned:
            log.warning("%s from %s: the client went away; its work was dropped",
                        request.url.path, _client(request))
            return error(499, "the client went away")  # nobody reads it
        except ClientDisconnect:
            log.warning("%s from %s: the client went away before its request was read",
                        request.url.path, _client(request))
            return error(499, "the client went away")
        except Exception as exc:  # a bug: one traceback in the log, one line to the page
            log.exception("internal error on %s", request.url.path)
            return error(500, f"internal error ({type(exc).__name__}); the server's log has "
                         "the details")

    return endpoint


def api_route(path: str, work: Callable[..., Any], ws: Workspace, *,
              methods: Sequence[str] = ("GET",), params: Sequence[str] = (),
              workspace: bool = False) -> Route:
    """The route of an API endpoint at ``path`` (its cost class from `COST`)."""
    if path not in COST:
        raise KeyError(f"{path}: every API route has a cost class in vpasm.serve.app.COST")
    return Route(path, _api(work, ws, cost=COST[path], post="POST" in methods, params=params,
                            workspace=workspace), methods=list(methods))


def _page(name: str, token: str | None) -> Callable[[Request], Any]:
    async def endpoint(request: Request) -> Response:
        response = FileResponse(STATIC / name, media_type="text/html",
                                headers={"Content-Security-Policy": CSP,
                                         "Cache-Control": "no-store"})
        given = request.query_params.get("token")
        if token is not None and given is not None and hmac.compare_digest(
                given.encode("utf-8", "replace"), token.encode()):
            # The page's own requests then carry it (this host only; no other site's page).
            response.set_cookie(TOKEN_COOKIE, token, httponly=True, samesite="strict")
        return response

    return endpoint


def defaults() -> dict[str, Any]:
    """What the page starts from and the limits it offers: the lecture scene's terms and
    light, the sphere depths, picture sizes and choices the server takes."""
    return {**core.lecture_defaults(), "max_depth": core.MAX_DEPTH,
            "max_vertices": core.MAX_VERTICES, "sizes": [core.MIN_SIDE, core.MAX_SIDE],
            "shadings": list(core.SHADINGS), "numerics": list(core.NUMERICS),
            "views": list(core.VIEWS), "highlight_I_l": core.HIGHLIGHT_I_L,
            "max_source": core.MAX_SOURCE}


async def _http_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, HTTPException)
    what = {404: f"no such page or endpoint: {request.url.path}",
            405: f"{request.method} is not how {request.url.path} is asked"}
    return error(exc.status_code, what.get(exc.status_code, str(exc.detail)))


async def _internal_error(request: Request, exc: Exception) -> Response:
    log.error("internal error on %s", request.url.path, exc_info=exc)
    return error(500, f"internal error ({type(exc).__name__}); the server's log has the "
                 "details")


def host_name(header: str) -> str:
    """The host of a Host header, without its port (``[::1]:8000`` -> ``::1``)."""
    if header.startswith("["):
        return header[1:].split("]", 1)[0]
    return header.rsplit(":", 1)[0] if header.count(":") == 1 else header


class Guard:
    """Who may ask, checked before anything is read (each refusal one JSON error, counted in
    ``refused``): the Host header must be one of ``allowed`` (400; a page elsewhere that
    points its own name at this address, DNS rebinding, gets nothing); an ``Origin`` header,
    when there is one, must be this server's own (403: another web page's request, which a
    browser sends without asking when it looks like a form's); a POST must say its body is
    ``application/json`` (415); and with a ``token``, every API call must carry it, as the
    cookie the page gets or as ``Authorization: Bearer TOKEN`` (401)."""

    def __init__(self, app: Any, allowed: Sequence[str] | None, token: str | None,
                 refused: Counter[str]) -> None:
        self.app, self.token, self.refused = app, token, refused
        self.allowed = None if allowed is None else {h.lower() for h in allowed}

    def _refusal(self, scope: Any) -> tuple[str, int, str] | None:
        headers: dict[bytes, bytes] = {}
        for k, v in scope.get("headers") or []:
            headers.setdefault(k, v)
        host_header = headers.get(b"host", b"").decode("latin-1")
        host = host_name(host_header).lower()
        if self.allowed is not None and host not in self.allowed:
            return ("host", 400, f"this server answers to {', '.join(sorted(self.allowed))}, "
                    f"not to the host {host!r:.80}")
        origin = headers.get(b"origin")
        if origin is not None and origin.decode("latin-1").lower() != \
                f"{scope.get('scheme', 'http')}://{host_header}".lower():
            return ("origin", 403, f"a request from the page {origin.decode('latin-1')!r:.80}"
                    ": only this server's own page may ask it")
        path = scope.get("path", "")
        if self.token is not None and path.startswith("/api/"):
            if not self._has_token(headers):
                return ("token", 401, "this class server needs its token: open the address "
                        "`vpasm serve` printed (…/?token=…), or send Authorization: Bearer "
                        "TOKEN")
        if scope.get("method") == "POST":
            kind = headers.get(b"content-type", b"").decode("latin-1")
            if kind.split(";", 1)[0].strip().lower() != "application/json":
                return ("content_type", 415, "a POST body must be sent as application/json, "
                        + (f"not {kind!r:.80}" if kind else "and this one has no Content-Type"))
        return None

    def _has_token(self, headers: dict[bytes, bytes]) -> bool:
        assert self.token is not None
        want = self.token.encode()
        auth = headers.get(b"authorization", b"")
        if auth[:7].lower() == b"bearer " and hmac.compare_digest(auth[7:].strip(), want):
            return True
        for part in headers.get(b"cookie", b"").split(b";"):
            name, _, value = part.strip().partition(b"=")
            if name == TOKEN_COOKIE.encode() and hmac.compare_digest(value, want):
                return True
        return False

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] == "http" and (refusal := self._refusal(scope)) is not None:
            reason, status, message = refusal
            self.refused[reason] += 1
            await error(status, message)(scope, receive, send)
            return
        await self.app(scope, receive, send)


def create_app(workspace: Workspace | None = None,
               allowed_hosts: Sequence[str] | None = LOOPBACK_HOSTS, *,
               token: str | None = None, workers: int | None = None,
               time_limit: float = TIME_LIMIT) -> Starlette:
    """The app. ``workspace``: its temporary folder (default: a new one, removed when the app
    shuts down); ``allowed_hosts``: the Host names it answers (None: any); ``token``: what
    every API call must carry (None: nothing); ``workers``: render workers (default
    `heavy_workers`); ``time_limit``: seconds a render or pick may run."""
    ws = workspace or Workspace()
    heavy = workers or heavy_workers()
    pools = {CHEAP: Pool(CHEAP, 2, max_waiting=256, per_client=32, limit=None),
             # Room for a class of 30 with a request or two each in the queue.
             HEAVY: Pool(HEAVY, heavy, max_waiting=64, per_client=4, limit=time_limit,
                         nicer=NICER)}
    refused: Counter[str] = Counter()

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        yield
        for pool in pools.values():
            pool.close()
        if workspace is None:
            ws.close()

    def status() -> dict[str, Any]:
        """What the workers are doing and what was refused at the door."""
        return {"pools": {name: pool.status() for name, pool in pools.items()},
                "refused": dict(refused)}

    routes = [
        Route("/", _page("index.html", token)),
        Route("/exercises", _page("exercises.html", token)),
        Route("/exercises/{id}", _page("exercises.html", token)),
        api_route("/api/status", status, ws),
        api_route("/api/defaults", defaults, ws),
        api_route("/api/programs", core.programs, ws),
        api_route("/api/check", core.check, ws, methods=["POST"]),
        api_route("/api/format", core.fmt, ws, methods=["POST"]),
        api_route("/api/render", core.render, ws, methods=["POST"], workspace=True),
        api_route("/api/pick", core.pick, ws, methods=["POST"], workspace=True),
        api_route("/api/scenes", scenes.listing, ws),
        api_route("/api/scene", scenes.render, ws, methods=["POST"], workspace=True),
        api_route("/api/scene/pick", scenes.pick, ws, methods=["POST"], workspace=True),
        api_route("/api/step", stepper.step, ws, methods=["POST"], workspace=True),
        api_route("/api/exercises", exercises.listing, ws),
        api_route("/api/exercises/{id}", exercises.check_exercise, ws, methods=["POST"],
                  params=("id",)),
        api_route("/api/exercises/{id}/pictures", exercises.choice_pictures, ws,
                  params=("id",)),
        Mount("/static", StaticFiles(directory=STATIC)),
    ]
    middleware = [Middleware(Guard, allowed=allowed_hosts, token=token, refused=refused)]
    app = Starlette(routes=routes, middleware=middleware, lifespan=lifespan,
                    exception_handlers={HTTPException: _http_error, Exception: _internal_error})
    app.state.workspace = ws
    app.state.pools = pools
    return app


# --------------------------------------------------------------------------------------------
# running it
# --------------------------------------------------------------------------------------------


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def listen(host: str, port: int) -> socket.socket:
    """A listening socket on ``host``:``port`` (0: any free port); an `InputError` naming
    both when it cannot be had."""
    if not 0 <= port <= 65535:
        raise InputError(f"--port {port}: a port is 0 to 65535")
    try:
        family, kind, proto, _, address = socket.getaddrinfo(
            host.strip("[]"), port, type=socket.SOCK_STREAM, proto=socket.IPPROTO_TCP)[0]
        # proto given, not 0: asyncio sets TCP_NODELAY only on sockets that say IPPROTO_TCP,
        # and without it a small answer waits for the browser's delayed ACK (40 ms).
        sock = socket.socket(family, kind, proto)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
        sock.listen(128)
    except OSError as exc:
        raise InputError(f"cannot listen on {host} port {port}: {exc.strerror or exc}") from None
    return sock


def _private_caches(ws: Workspace) -> None:
    """Point the caches the libraries under vpasm keep (numba's machine code, vpasm's compiled
    kernels, Mesa's shaders, anything else under XDG_CACHE_HOME) into the workspace, so that
    the server writes nothing outside its temporary folder. Set before any of them loads.
    The system's temporary folder too, for the libraries that keep files there (lark's parser
    tables with ``cache=True``): Python's `tempfile` and child processes both see it."""
    for name, sub in (("XDG_CACHE_HOME", "cache"), ("VPASM_CACHE_DIR", "vpasm"),
                      ("NUMBA_CACHE_DIR", "numba"), ("MESA_SHADER_CACHE_DIR", "mesa")):
        os.environ[name] = str(ws.root / sub)
    tmp = ws.root / "tmp"
    tmp.mkdir(exist_ok=True)
    os.environ["TMPDIR"] = tempfile.tempdir = str(tmp)


def _warm_up(ws: Workspace, ready: threading.Event) -> None:
    """The first render compiles and loads what every later one reuses (and makes the GL
    context): done before anyone waits for it, the render workers held until
    it is (``ready``), so that no request's time limit runs while it compiles. The other
    policies and the difference view follow, the workers already at work."""
    source = core.programs()["programs"][0]["text"]
    try:
        core.render(ws, {"source": source})
        ready.set()
        for numerics in core.NUMERICS:
            core.render(ws, {"source": source, "depth": 0, "size": core.MIN_SIDE,
                             "view": "difference", "numerics": numerics})
    except Exception:  # the page will show whatever goes wrong on its own first render
        log.exception("warming up failed")
    finally:
        ready.set()


def allowed_hosts(host: str, extra: Iterable[str] = ()) -> list[str]:
    """The Host names a server on ``host`` answers to: the loopback names for a loopback
    address (and the address itself: 127.0.0.2 too); the address itself for another one, and
    for the unspecified address (0.0.0.0, ::) the loopback names, this machine's name and the
    addresses that name has; and ``extra`` (``--allow-host``) in every case."""
    bare = host.strip("[]").lower()
    names = [bare]
    if is_loopback(bare):
        names += LOOPBACK_HOSTS
    else:
        with contextlib.suppress(ValueError):
            if ipaddress.ip_address(bare).is_unspecified:
                names += [*LOOPBACK_HOSTS, socket.gethostname(), socket.getfqdn()]
                with contextlib.suppress(OSError):
                    names += [a[4][0] for a in socket.getaddrinfo(socket.gethostname(), None)]
    names += [n.strip("[]").lower() for n in extra]
    return sorted({n.lower() for n in names if n})


def _http_protocol() -> type:
    """uvicorn's h11 protocol with three changes for a class: a malformed request gets a JSON
    400 like every other error (not plain text); a connection that has not sent its request
    line and headers within `HEADER_TIMEOUT` seconds is closed; and past `MAX_CONNECTIONS`
    open connections a new one gets a JSON 503 and is closed."""
    import h11
    from uvicorn.protocols.http.h11_impl import H11Protocol

    def _answer(protocol: Any, status: int, reason: bytes, message: str) -> None:
        body = json_text({"error": message, "status": status}).encode()
        protocol.transport.write(
            b"HTTP/1.1 %d %s\r\ncontent-type: application/json\r\ncontent-length: %d\r\n"
            b"connection: close\r\n\r\n%s" % (status, reason, len(body), body))
        protocol.transport.close()

    class Protocol(H11Protocol):  # type: ignore[misc]
        _timer: asyncio.TimerHandle | None = None
        _refused = False
        _logged: ClassVar[list[float]] = [0.0]  # the last refusal logged (one a second)

        def connection_made(self, transport: Any) -> None:
            super().connection_made(transport)
            # Refused once it has sent its request (answered before, the client's request
            # would meet a closed socket and the reset could lose the answer).
            self._refused = len(self.connections) > MAX_CONNECTIONS
            self._arm()

        def data_received(self, data: bytes) -> None:
            if not self._refused:
                super().data_received(data)
                return
            if time.monotonic() - self._logged[0] > 1.0:
                self._logged[0] = time.monotonic()
                log.warning("%d connections open: refusing more", len(self.connections))
            _answer(self, 503, b"Service Unavailable", f"the server has {MAX_CONNECTIONS} "
                    "connections open; try again in a moment")

        def _arm(self) -> None:
            if self._timer is not None:
                self._timer.cancel()
            self._timer = self.loop.call_later(HEADER_TIMEOUT, self._headers_late)

        def _headers_late(self) -> None:
            self._timer = None
            # IDLE: h11 has not yet read a whole request line and headers on this cycle.
            if self.conn.their_state is h11.IDLE and not self.transport.is_closing():
                self.transport.close()

        def on_response_complete(self) -> None:
            super().on_response_complete()
            if not self.transport.is_closing():
                self._arm()

        def connection_lost(self, exc: Exception | None) -> None:
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None
            super().connection_lost(exc)

        def send_400_response(self, msg: str) -> None:
            _answer(self, 400, b"Bad Request", "the request is not well-formed HTTP/1.1")

    return Protocol


#: Connections a class server keeps open at once (a browser opens up to 6 per page), seconds
#: a connection may take to send its request's headers, and seconds an idle keep-alive
#: connection stays open.
MAX_CONNECTIONS: Final = 512
HEADER_TIMEOUT: Final = 10.0
KEEP_ALIVE: Final = 5


def serve(host: str = "127.0.0.1", port: int = 8000, open_browser: bool = False,
          announce: Callable[[str], None] = print, *, allow_hosts: Sequence[str] = (),
          token: str | None = None, workers: int | None = None,
          time_limit: float = TIME_LIMIT) -> None:
    """Run the page on ``host``:``port`` until interrupted; ``announce`` gets its address.
    ``allow_hosts``: more Host names to answer to (`allowed_hosts`); ``token``: what every
    API call must carry ('' makes one up), in the announced address; ``workers``: render
    workers (default `heavy_workers`); ``time_limit``: seconds a render or pick may run."""
    import uvicorn

    if workers is not None and not 1 <= workers <= 64:
        raise InputError(f"--workers {workers}: 1 to 64 render workers")
    if not (isinstance(time_limit, int | float) and 0 < time_limit <= 3600):
        raise InputError(f"--time-limit {time_limit}: more than 0 and at most 3600 seconds")
    if token == "":
        token = secrets.token_urlsafe(16)
    if token is not None and (len(token) < 8 or not token.isascii() or not token.isprintable()
                              or " " in token or ";" in token):
        raise InputError("--token: at least 8 printable ASCII characters, no spaces or ';' "
                         "(or --token alone to have one made up)")
    names = allowed_hosts(host, allow_hosts)
    sock = listen(host, port)
    ws = Workspace()
    _private_caches(ws)
    bound = sock.getsockname()[1]
    shown = f"[{host.strip('[]')}]" if ":" in host else host
    url = f"http://{shown}:{bound}/" + (f"?token={quote(token)}" if token else "")
    if not is_loopback(host):
        announce(f"vpasm serve: warning: listening on {host}, not the loopback interface: "
                 "anyone who can reach this machine can use the page"
                 + ("" if token else " (--token makes it ask for a token)"))
    announce(f"vpasm serve: {url} (Ctrl-C stops it; temporary folder {ws.root})")
    if not is_loopback(host):
        announce(f"vpasm serve: answering to the host names {', '.join(names)} "
                 "(--allow-host adds one)")
    app = create_app(ws, names, token=token, workers=workers, time_limit=time_limit)
    server = uvicorn.Server(uvicorn.Config(
        app, log_level="warning", lifespan="on", http=_http_protocol(),
        timeout_keep_alive=KEEP_ALIVE, timeout_graceful_shutdown=5))
    ready = app.state.pools[HEAVY].hold()
    threading.Thread(target=_warm_up, args=(ws, ready), daemon=True,
                     name="vpasm-warm-up").start()
    if open_browser:
        def wait_and_open() -> None:
            while not server.started and not server.should_exit:
                threading.Event().wait(0.05)
            if server.started:
                webbrowser.open(url)

        threading.Thread(target=wait_and_open, daemon=True).start()
    # uvicorn stops on SIGTERM as on Ctrl-C, then raises the signal again: as an exception
    # here (not the default handler's immediate exit), so that the temporary folder goes.
    previous = signal.signal(signal.SIGTERM, _terminated)
    try:
        server.run(sockets=[sock])
    finally:
        signal.signal(signal.SIGTERM, previous)
        sock.close()
        ws.close()


def _terminated(signum: int, frame: Any) -> None:
    raise SystemExit(128 + signum)


__all__ = ["COST", "LOOPBACK_HOSTS", "Guard", "allowed_hosts", "api_route", "create_app", "serve"]
