"""The teaching page in a real headless Chromium (Debian's ``chromium`` and ``chromium-driver``,
driven by selenium) against ``vpasm serve`` in a process of its own (issue 14): the sphere
appears; a slider move changes it to exactly the server's render for the page's parameters;
a typed error is named by line and column; a click traces the picked vertex through the
lecture program's 13 instructions; an exercise is marked right and wrong. The page's
screenshot (docs/images/serve.png in the README) is taken here, into $VPASM_OUT_DIR or out/.

Without Chromium these tests skip on a user's machine and fail under CI=true (`make test`
installs the two packages, .ci/system-deps.sh)."""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import PROGRAMS, ROOT
from test_serve_http import Server, png_pixels

import vpasm
from vpasm.asm.printer import format_instruction
from vpasm.serve.exercises import EXERCISES

pytestmark = pytest.mark.browser

LECTURE = (PROGRAMS / "lecture_lighting.vp").read_text()
CHROMIUM = ("chromium", "chromium-browser", "google-chrome")
WAIT = 30.0  # seconds for anything the page waits on (a render is ~0.1 s once warm)


def _missing(why: str) -> None:
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI=true but the browser tests cannot run: {why}")
    pytest.skip(why)


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    s = Server(tmp_path_factory.mktemp("serve"))
    yield s
    s.stop()


@pytest.fixture(scope="module")
def driver(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError as exc:
        _missing(f"selenium is not installed ({exc})")
    binary = next((shutil.which(n) for n in CHROMIUM if shutil.which(n)), None)
    chromedriver = shutil.which("chromedriver")
    if binary is None or chromedriver is None:
        _missing("no chromium or chromedriver on PATH (Debian: apt-get install chromium "
                 "chromium-driver)")
    options = webdriver.ChromeOptions()
    options.binary_location = binary
    profile = tmp_path_factory.mktemp("chromium")
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--window-size=1400,1640", "--hide-scrollbars", "--no-first-run",
                f"--user-data-dir={profile}", "--disable-extensions"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    # The driver named explicitly: selenium then never tries to fetch one.
    d = webdriver.Chrome(service=Service(executable_path=chromedriver), options=options)
    d.set_page_load_timeout(WAIT)
    yield d
    d.quit()


def wait(driver: Any, what: str, condition: Callable[[Any], Any]) -> Any:
    from selenium.common.exceptions import TimeoutException
    from selenium.webdriver.support.ui import WebDriverWait

    try:
        return WebDriverWait(driver, WAIT, poll_frequency=0.05).until(condition)
    except TimeoutException:
        status = driver.execute_script("return document.getElementById('status')?.textContent")
        raise AssertionError(f"waited {WAIT:g} s for {what}; the page says: {status!r}") \
            from None


def rendered(driver: Any, after: int = 0) -> dict[str, Any]:
    """Wait for a render newer than serial ``after`` to be on screen; its request and
    panels."""
    def done(d: Any) -> Any:
        return d.execute_script(
            "const p = document.getElementById('panels');"
            "const s = +p.dataset.serial;"
            "if (!(s > arguments[0]) || p.dataset.loaded !== p.dataset.serial) return null;"
            "return {serial: s, request: JSON.parse(p.dataset.request),"
            " images: [...p.querySelectorAll('img.render')].map(i => i.src),"
            " widths: [...p.querySelectorAll('img.render')].map(i => i.naturalWidth)};", after)

    return dict(wait(driver, "the sphere's picture", done))


def open_page(driver: Any, server: Server) -> dict[str, Any]:
    driver.get(server.url + "/")
    return rendered(driver)


def severe_console_messages(driver: Any) -> list[str]:
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def full_page_screenshot(driver: Any) -> bytes:
    """The whole page as PNG (Chrome DevTools: the viewport stretched to the page's height)."""
    import base64

    size = driver.execute_cdp_cmd("Page.getLayoutMetrics", {})["cssContentSize"]
    driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {
        "width": int(size["width"]), "height": int(size["height"]), "deviceScaleFactor": 1,
        "mobile": False})
    try:
        shot = driver.execute_cdp_cmd("Page.captureScreenshot", {"format": "png"})
    finally:
        driver.execute_cdp_cmd("Emulation.clearDeviceMetricsOverride", {})
    return base64.b64decode(shot["data"])


def test_the_page_loads_and_the_sphere_appears(driver: Any, server: Server) -> None:
    shown = open_page(driver, server)
    assert shown["widths"] == [512, 512]
    assert all(src.startswith("data:image/png;base64,") for src in shown["images"])
    first = png_pixels(shown["images"][0])
    # A lit sphere on the scene's dark background: bright pixels in the middle, not the edge.
    assert first[256, 256].mean() > 100 and first[5, 5].mean() < 40
    assert shown["request"]["source"] == LECTURE  # the lecture program preloaded
    text = driver.find_element("id", "panels").text
    assert "1.65 > 1" in text and "§2.14.1.5" in text  # why I_l = 2 clips, said on the page
    assert severe_console_messages(driver) == []


def test_the_n_s_slider_rerenders_to_the_servers_pixels(driver: Any, server: Server) -> None:
    from selenium.webdriver.common.keys import Keys

    before = open_page(driver, server)
    slider = driver.find_element("id", "term-n_s")
    slider.send_keys(*[Keys.ARROW_RIGHT] * 5)  # n_s 5 -> 10, one step (1) a key
    def moved(d: Any) -> Any:
        shown = rendered(d, before["serial"])
        return shown if shown["request"]["terms"]["n_s"] == 10 else None

    after = wait(driver, "the render at n_s = 10", moved)
    assert driver.find_element("css selector", "output[for=term-n_s]").text == "10"
    assert after["images"] != before["images"]
    # The picture the page shows is the server's render for the parameters the page sent.
    doc = server.post("/api/render", after["request"])
    for shown, panel in zip(after["images"], doc["panels"], strict=True):
        assert np.array_equal(png_pixels(shown), png_pixels(panel["image"]))
    assert not np.array_equal(png_pixels(after["images"][1]),
                              png_pixels(before["images"][1]))
    ms = float(driver.find_element("id", "panels").get_attribute("data-round-trip-ms"))
    assert ms > 0


def test_a_typed_error_is_named_by_line_and_column(driver: Any, server: Server) -> None:
    open_page(driver, server)
    source = driver.find_element("id", "source")
    driver.execute_script("const t = arguments[0], i = t.value.lastIndexOf('END');"
                          "t.focus(); t.setSelectionRange(i, i);", source)
    source.send_keys("MOV R12, v[0];\n")
    line = LECTURE[:LECTURE.rindex("END")].count("\n") + 1
    item = wait(driver, "the diagnostic",
                lambda d: d.find_elements("css selector", "#diagnostics li"))[0]
    assert item.text.startswith(f"line {line}, column 5 error: R12 does not exist")
    assert "[temp-out-of-range]" in item.text
    mark = driver.find_element("css selector", "#backdrop mark.diag")
    assert (mark.get_attribute("data-line"), mark.get_attribute("data-column")) == (str(line),
                                                                                    "5")
    assert driver.execute_script("return arguments[0].textContent", mark) == "R12"
    assert driver.find_element("id", "check-state").text == "✗ 1 error"


def test_a_click_on_the_sphere_traces_the_lecture_programs_13_instructions(
        driver: Any, server: Server) -> None:
    from selenium.webdriver.common.action_chains import ActionChains

    open_page(driver, server)
    img = driver.find_element("id", "view-0")
    ActionChains(driver).move_to_element_with_offset(img, 20, -30).click().perform()
    rows = wait(driver, "the trace", lambda d: d.find_elements("css selector", "#trace tbody tr"))
    program = vpasm.parse(LECTURE)
    assert len(rows) == len(program.instructions) == 13
    cells = [r.find_elements("tag name", "td") for r in rows]
    assert [c[1].text for c in cells] == [format_instruction(i) for i in program.instructions]
    assert [int(c[0].text) for c in cells] == [i.span.line for i in program.instructions]
    feeding = [r for r in rows if "feeds" in (r.get_attribute("class") or "").split()]
    assert len(feeding) == 9  # all but the four DP4s of o[HPOS] feed o[COL0]
    assert "c[32] = (0.57735, 0.57735, 0.57735, 0)" in cells[7][2].text
    assert cells[12][3].text.startswith("o[COL0].xyz: (0, 0, 0, 1) → (")
    assert driver.find_element("id", "pick-info").text.startswith("vertex ")
    contributing = driver.find_elements("css selector", "#contributing li")
    assert len(contributing) == 9
    marker = driver.find_element("css selector", "#panels .marker")
    assert marker.is_displayed()
    out = Path(os.environ.get("VPASM_OUT_DIR", ROOT / "out"))
    out.mkdir(parents=True, exist_ok=True)
    (out / "serve.png").write_bytes(full_page_screenshot(driver))
    assert (out / "serve.png").stat().st_size > 50_000


def test_an_exercise_is_marked_right_and_wrong(driver: Any, server: Server) -> None:
    driver.get(server.url + "/exercises/reflect")
    card = wait(driver, "the exercise", lambda d: d.find_elements("id", "exercise-reflect"))[0]
    assert "l = (−1, 1)" in card.text and "n = (0, 1)" in card.text
    answer = card.find_element("css selector", "textarea")

    def mark(program: str) -> Any:
        answer.clear()
        answer.send_keys(program)
        assert answer.get_attribute("value") == program
        card.find_element("css selector", "button.check").click()
        return wait(driver, "the verdict", lambda d: (r := card.find_element(
            "css selector", ".result")).get_attribute("data-verdict") and r)

    right = mark(EXERCISES["reflect"].solution)
    assert right.get_attribute("data-verdict") == "right" and right.text.startswith("✓ right")
    assert "(1, 1)" in right.text
    forgot = EXERCISES["reflect"].solution.replace("ADD R2.x, R2.x, R2.x;  # 2 (l . n)\n", "")
    driver.execute_script("arguments[0].removeAttribute('data-verdict')",
                          card.find_element("css selector", ".result"))
    wrong = mark(forgot)
    assert wrong.get_attribute("data-verdict") == "wrong" and wrong.text.startswith("✗ wrong")
    assert "(1, 0)" in wrong.text
    assert severe_console_messages(driver) == []
    assert json.loads(driver.execute_script("return JSON.stringify(location.pathname)")) == \
        "/exercises/reflect"
