"""The web app: Starlette routes over `vpasm.serve.core` and `vpasm.serve.exercises`, the
static page (plain HTML, JavaScript and CSS shipped in the package; nothing is fetched from
anywhere else), and `serve`, which runs it with uvicorn.

Every answer is strict JSON (`vpasm._io.json_text`: NaN and infinities as strings). A bad
request is a JSON error the page shows: 400 with ``error`` (the one line, or a program's
diagnostics rendered as the command line renders them) and ``diagnostics`` for a program that
does not assemble, 413 for a request over the size limits, 404 and 405 for a wrong address or
method, and 500 with a one-line ``error`` (the traceback goes to the server's log only).
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import ipaddress
import json
import logging
import os
import signal
import socket
import threading
import webbrowser
from collections.abc import AsyncIterator, Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Final

from starlette.applications import Starlette
from starlette.exceptions import HTTPException
from starlette.middleware import Middleware
from starlette.requests import Request
from starlette.responses import FileResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from .._io import json_text
from ..asm.errors import InputError, ProgramError, VPError
from . import core, exercises, scenes, stepper
from .core import MAX_BODY, TooLarge, Workspace

STATIC: Final = Path(__file__).resolve().parent / "static"
#: The names a browser may call a server on the loopback interface by. Any other Host header
#: is refused (400), so that a web page elsewhere cannot reach the server by DNS rebinding.
LOOPBACK_HOSTS: Final = ("127.0.0.1", "localhost", "::1")
#: The page may load only what this server sends (and the PNG data: URLs of its renders).
CSP: Final = ("default-src 'self'; img-src 'self' data:; style-src 'self'; script-src 'self'; "
              "connect-src 'self'; frame-ancestors 'none'; form-action 'none'")
log = logging.getLogger("vpasm.serve")


class StrictJSON(Response):
    media_type = "application/json"

    def render(self, content: Any) -> bytes:
        return json_text(content).encode("utf-8")


def error(status: int, message: str, **extra: Any) -> StrictJSON:
    return StrictJSON({"error": message, "status": status, **extra}, status_code=status)


def _refuse_constant(name: str) -> Any:
    raise core.RequestError(f"the request body holds {name}, which is not JSON (write numbers)")


async def _body(request: Request) -> Any:
    """The request body as JSON, read up to `MAX_BODY` bytes (more is refused unread)."""
    length = request.headers.get("content-length")
    if length is not None and (not length.isdigit() or int(length) > MAX_BODY):
        raise TooLarge(f"the request body is {length} bytes; the page sends at most {MAX_BODY}")
    data = bytearray()
    async for chunk in request.stream():
        data += chunk
        if len(data) > MAX_BODY:
            raise TooLarge(f"the request body is over {MAX_BODY} bytes")
    if not data:
        raise core.RequestError("the request has no body: send a JSON object")
    try:
        return json.loads(data.decode("utf-8"), parse_constant=_refuse_constant)
    except UnicodeDecodeError:
        raise core.RequestError("the request body is not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise core.RequestError(f"the request body is not JSON: {exc}") from None
    except RecursionError:
        raise core.RequestError("the request body nests too deeply") from None


def _vp_error(exc: VPError) -> StrictJSON:
    if isinstance(exc, ProgramError):
        return error(400, exc.render(), kind="ProgramError",
                     diagnostics=[core.diagnostic_json(d, exc.source) for d in exc.diagnostics])
    return error(413 if isinstance(exc, TooLarge) else 400, str(exc), kind=type(exc).__name__)


@functools.cache
def compute() -> ThreadPoolExecutor:
    """The one thread every computation of every app in this process runs on, in turn. One,
    because vpasm's headless GL context (`vpasm.sim.backends.glsl.shared_context`) works only
    on the thread that created it; in turn, because a local page for one student never needs
    two renders at once (and the machine may have two cores)."""
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix="vpasm-serve")


def _api(work: Callable[..., Any], ws: Workspace, *, post: bool = True, params: Sequence[str] = (),
         workspace: bool = False) -> Callable[[Request], Any]:
    """An endpoint: the JSON body (for POST) and path parameters go to ``work``, which runs on
    the `compute` thread; vpasm's errors become JSON errors."""

    async def endpoint(request: Request) -> Response:
        try:
            args: list[Any] = [request.path_params[p] for p in params]
            if post:
                args.append(await _body(request))
            if workspace:
                args.insert(0, ws)

            return StrictJSON(await asyncio.wrap_future(compute().submit(work, *args)))
        except VPError as exc:
            return _vp_error(exc)

    return endpoint


def _page(name: str) -> Callable[[Request], Any]:
    async def endpoint(request: Request) -> Response:
        return FileResponse(STATIC / name, media_type="text/html",
                            headers={"Content-Security-Policy": CSP, "Cache-Control": "no-store"})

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


class HostCheck:
    """Refuse (400, JSON) a request whose Host header is none of ``allowed``: a page served
    from elsewhere that points its own name at 127.0.0.1 (DNS rebinding) gets nothing."""

    def __init__(self, app: Any, allowed: Sequence[str]) -> None:
        self.app, self.allowed = app, {h.lower() for h in allowed}

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] == "http":
            headers = dict(scope.get("headers") or [])
            host = host_name(headers.get(b"host", b"").decode("latin-1")).lower()
            if host not in self.allowed:
                await error(400, f"this server answers to {', '.join(sorted(self.allowed))}, "
                            f"not to the host {host!r}")(scope, receive, send)
                return
        await self.app(scope, receive, send)


def create_app(workspace: Workspace | None = None,
               allowed_hosts: Sequence[str] | None = LOOPBACK_HOSTS) -> Starlette:
    """The app. ``workspace``: its temporary folder (default: a new one, removed when the app
    shuts down); ``allowed_hosts``: the Host names it answers (None: any)."""
    ws = workspace or Workspace()

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        yield
        if workspace is None:
            ws.close()

    routes = [
        Route("/", _page("index.html")),
        Route("/exercises", _page("exercises.html")),
        Route("/exercises/{id}", _page("exercises.html")),
        Route("/api/defaults", _api(defaults, ws, post=False)),
        Route("/api/programs", _api(core.programs, ws, post=False)),
        Route("/api/check", _api(core.check, ws), methods=["POST"]),
        Route("/api/format", _api(core.fmt, ws), methods=["POST"]),
        Route("/api/render", _api(core.render, ws, workspace=True), methods=["POST"]),
        Route("/api/pick", _api(core.pick, ws, workspace=True), methods=["POST"]),
        Route("/api/scenes", _api(scenes.listing, ws, post=False)),
        Route("/api/scene", _api(scenes.render, ws, workspace=True), methods=["POST"]),
        Route("/api/scene/pick", _api(scenes.pick, ws, workspace=True), methods=["POST"]),
        Route("/api/step", _api(stepper.step, ws, workspace=True), methods=["POST"]),
        Route("/api/exercises", _api(exercises.listing, ws, post=False)),
        Route("/api/exercises/{id}", _api(exercises.check_exercise, ws, params=("id",)),
              methods=["POST"]),
        Route("/api/exercises/{id}/pictures", _api(exercises.choice_pictures, ws, post=False,
                                                    params=("id",))),
        Mount("/static", StaticFiles(directory=STATIC)),
    ]
    middleware = [Middleware(HostCheck, allowed=allowed_hosts)] \
        if allowed_hosts is not None else []
    app = Starlette(routes=routes, middleware=middleware, lifespan=lifespan,
                    exception_handlers={HTTPException: _http_error, Exception: _internal_error})
    app.state.workspace = ws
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
    the server writes nothing outside its temporary folder. Set before any of them loads."""
    for name, sub in (("XDG_CACHE_HOME", "cache"), ("VPASM_CACHE_DIR", "vpasm"),
                      ("NUMBA_CACHE_DIR", "numba"), ("MESA_SHADER_CACHE_DIR", "mesa")):
        os.environ[name] = str(ws.root / sub)


def _warm_up(ws: Workspace) -> None:
    """The first render compiles and loads what every later one reuses (and makes the GL
    context on the `compute` thread): done before anyone waits for it, on that thread (a
    request that comes first waits its turn)."""
    try:
        core.render(ws, {"source": core.programs()["programs"][0]["text"]})
    except Exception:  # the page will show whatever goes wrong on its own first render
        log.exception("warming up failed")


def serve(host: str = "127.0.0.1", port: int = 8000, open_browser: bool = False,
          announce: Callable[[str], None] = print) -> None:
    """Run the page on ``host``:``port`` until interrupted; ``announce`` gets its address."""
    import uvicorn

    sock = listen(host, port)
    ws = Workspace()
    _private_caches(ws)
    bound = sock.getsockname()[1]
    shown = f"[{host.strip('[]')}]" if ":" in host else host
    url = f"http://{shown}:{bound}/"
    if not is_loopback(host):
        announce(f"vpasm serve: warning: listening on {host}, not the loopback interface: "
                 "anyone who can reach this machine can use the page")
    announce(f"vpasm serve: {url} (Ctrl-C stops it; temporary folder {ws.root})")
    app = create_app(ws, LOOPBACK_HOSTS if is_loopback(host) else None)
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
    compute().submit(_warm_up, ws)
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


__all__ = ["LOOPBACK_HOSTS", "create_app", "serve"]
