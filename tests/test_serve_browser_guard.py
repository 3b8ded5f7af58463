"""`vpasm serve` and other web pages, in a real headless Chromium (issue 26): a page served
from another origin that fires "simple" cross-origin renders (``no-cors``, text/plain: no
preflight) makes the server compute nothing; and a class server started with ``--token``
works in the browser from the address it prints (the page keeps the token as a cookie, also
on the exercises page it links to).

Uses the browser fixtures of tests/test_serve_browser.py (Debian's chromium and
chromium-driver through selenium; a failure under CI=true when they are missing)."""

from __future__ import annotations

import html
import http.server
import json
import re
import subprocess
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from conftest import PROGRAMS
from test_serve_browser import driver, open_page, rendered, server, wait  # noqa: F401
from test_serve_http import Server

pytestmark = pytest.mark.browser

LECTURE = (PROGRAMS / "lecture_lighting.vp").read_text()
ATTACKS = 10


@pytest.fixture()
def elsewhere(tmp_path: Path, server: Server) -> Iterator[str]:  # noqa: F811
    """Another origin (another port of 127.0.0.1) serving a page that fires renders at the
    vpasm server the way any page on the web may: fetch ``no-cors`` with a text/plain body,
    and a form posted into a hidden frame."""
    body = json.dumps({"source": LECTURE, "depth": 7, "size": 1024, "view": "difference"})
    target = f"{server.url}/api/render"
    (tmp_path / "index.html").write_text(f"""<!doctype html><html><body>
<iframe name="sink" hidden></iframe>
<form id="f" method="POST" action="{target}" enctype="text/plain" target="sink">
<input name="{html.escape(body[:-1] + ', "x": "')}" value="{html.escape('"}')}"></form>
<script>
const body = {json.dumps(body)};
const sent = [];
for (let k = 0; k < {ATTACKS}; k++) {{
  sent.push(fetch({json.dumps(target)}, {{method: "POST", mode: "no-cors", body,
    headers: {{"Content-Type": "text/plain"}}}}).then(() => "answered", e => String(e)));
}}
sent.push(fetch({json.dumps(target)}, {{method: "POST", mode: "no-cors", body,
  headers: {{"Content-Type": "application/json"}}}}).then(() => "answered", e => String(e)));
document.getElementById("f").submit();
Promise.all(sent).then(r => {{ document.title = "done"; window.results = r; }});
</script></body></html>""")

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *a: Any, **k: Any) -> None:
            super().__init__(*a, directory=str(tmp_path), **k)

        def log_message(self, *a: Any) -> None:
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/"
    httpd.shutdown()
    httpd.server_close()


def status(s: Server) -> dict[str, Any]:
    code, _, data = s.ask("GET", "/api/status")
    assert code == 200
    return dict(json.loads(data))


def test_another_origins_page_makes_the_server_compute_nothing(
        driver: Any, server: Server, elsewhere: str) -> None:  # noqa: F811
    before = status(server)
    driver.get(elsewhere)
    wait(driver, "the other page's requests", lambda d: d.title == "done")
    results = driver.execute_script("return window.results")
    assert len(results) == ATTACKS + 1

    def counted(d: Any) -> Any:  # the form's post arrives on its own time
        now = status(server)
        return now if now["refused"].get("origin", 0) - \
            before["refused"].get("origin", 0) == ATTACKS + 2 else None

    after = wait(driver, "the refusals", counted)
    heavy = {k: after["pools"]["heavy"][k] - before["pools"]["heavy"][k]
             for k in ("done", "stopped", "dropped", "refused")}
    assert heavy == {"done": 0, "stopped": 0, "dropped": 0, "refused": 0}
    # The class's own page still works, and its check waited for nothing.
    open_page(driver, server)
    assert status(server)["pools"]["heavy"]["done"] > before["pools"]["heavy"]["done"]


@dataclass
class TokenServer:
    proc: subprocess.Popen[str]
    url: str  # what the teacher hands out: http://127.0.0.1:PORT/?token=...
    base: str


@pytest.fixture()
def token_server() -> Iterator[TokenServer]:
    proc = subprocess.Popen([sys.executable, "-m", "vpasm.cli", "serve", "--port", "0",
                             "--token"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    m = re.search(r"(http://127\.0\.0\.1:\d+)/\?token=[\w-]+", line)
    assert m, line
    yield TokenServer(proc, m.group(0), m.group(1))
    proc.terminate()
    proc.wait(60)


def test_a_class_server_with_a_token_works_from_the_printed_address(
        driver: Any, token_server: TokenServer) -> None:  # noqa: F811
    driver.get(token_server.base + "/")  # without the token: the page says what to do
    wait(driver, "the token message", lambda d: "token" in d.find_element("id", "status").text)
    driver.get(token_server.url)
    shown = rendered(driver)
    assert shown["widths"] == [512, 512]
    driver.get(token_server.base + "/exercises/reflect")  # the cookie, not the address
    card = wait(driver, "the exercise", lambda d: d.find_elements("id", "exercise-reflect"))[0]
    assert "n = (0, 1)" in card.text
    driver.delete_all_cookies()
