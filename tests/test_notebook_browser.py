"""The notebook's stepper widget in a real headless Chromium (issue 24): examples/lecture.ipynb
executed under nbclient saves its widgets' state (the trace, the step, the widget's own ES
module and CSS); the notebook exported to HTML by nbconvert, with each stepper view drawn by
that saved module through anywidget's ``render({model, el})`` (a model over the saved state, as
a notebook viewer does), shows the stepper; ArrowRight steps it, tells the model, and every
register cell's bits are the trace's. The screenshot of the notebook (docs/images/notebook.png)
is taken here, into $VPASM_OUT_DIR or out/.

No network: nbconvert's page asks for scripts from elsewhere, which fail and are not needed."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_notebook import EXAMPLES, WIDGET, execute, lecture_vertex, out_dir
from test_serve_browser import driver, wait

import vpasm

pytestmark = pytest.mark.browser
__all__ = ["driver"]  # the fixture, used by its name

RENDER = """
<script type="application/json" id="vpasm-widget-state">%s</script>
<script type="module">
const saved = JSON.parse(document.getElementById("vpasm-widget-state").textContent);
window.vpasmSaves = [];
for (const el of document.querySelectorAll(".vpasm-widget")) {
  const s = saved[el.dataset.model].state;
  const listeners = {};
  const model = {
    get: (k) => s[k],
    set: (k, v) => { s[k] = v; (listeners[`change:${k}`] || []).forEach((f) => f()); },
    save_changes: () => window.vpasmSaves.push(s.step),
    on: (ev, f) => { (listeners[ev] = listeners[ev] || []).push(f); },
  };
  const style = document.createElement("style");
  style.textContent = s._css;
  document.head.append(style);
  const url = URL.createObjectURL(new Blob([s._esm], {type: "text/javascript"}));
  const mod = await import(url);
  mod.default.render({model, el});
}
document.body.dataset.widgets = "drawn";
</script>
"""


def notebook_page(nb: Any, folder: Path) -> Path:
    """The executed notebook as nbconvert's HTML, each widget view replaced by an element the
    saved module draws into."""
    from nbconvert import HTMLExporter

    body, _ = HTMLExporter(template_name="lab").from_notebook_node(nb)
    state = nb.metadata["widgets"]["application/vnd.jupyter.widget-state+json"]["state"]
    view = re.compile(r'<script type="' + re.escape(WIDGET) + r'">\s*(\{.*?\})\s*</script>',
                      re.S)
    body, count = view.subn(lambda m: '<div class="vpasm-widget" data-model="'
                            + json.loads(m.group(1))["model_id"] + '"></div>', body)
    assert count == 1
    body = body.replace("</body>", RENDER % json.dumps(state).replace("</", "<\\/")
                        + "</body>")
    page = folder / "lecture.html"
    page.write_text(body, encoding="utf-8")
    return page


def test_the_notebooks_stepper_widget_steps_in_a_browser(driver: Any, tmp_path: Path) -> None:
    from selenium.webdriver.common.keys import Keys

    nb = execute(EXAMPLES / "lecture.ipynb")
    page = notebook_page(nb, tmp_path)
    driver.get(page.as_uri())
    wait(driver, "the widget", lambda d: d.execute_script(
        "return document.body.dataset.widgets === 'drawn'"))
    stepper = driver.find_element("css selector", ".vpasm-widget[data-stepper]")
    assert stepper.get_attribute("data-step") == "0"
    scene, attrs, consts = lecture_vertex(9098)
    steps = vpasm.trace(scene.program, attrs, consts)
    stepper.click()
    for k in range(1, 9):
        stepper.send_keys(Keys.ARROW_RIGHT)
        wait(driver, f"step {k}", lambda d, k=k: stepper.get_attribute("data-step") == str(k))
    cells = {c.get_attribute("data-register"): c.get_attribute("data-bits")
             for c in stepper.find_elements("css selector", "[data-register]")}
    expected = {r: ",".join(f"{int(np.float32(x).view(np.uint32)):08x}" for x in v)
                for r, v in steps.state(8).items()}
    assert cells == expected
    assert driver.execute_script("return window.vpasmSaves") == list(range(1, 9))
    # The notebook around it: the listing, the outputs table, the pictures.
    text = driver.find_element("tag name", "body").text
    assert "lecture_lighting.vp: !!VP1.0, 13 instructions" in text
    assert "12288 vertices" in text
    driver.execute_script("arguments[0].scrollIntoView({block: 'center'})", stepper)
    shot = out_dir() / "notebook.png"
    driver.set_window_size(1100, 1500)
    cell = stepper.find_element("xpath", "ancestor::div[contains(@class, 'jp-CodeCell')]")
    driver.execute_script("arguments[0].scrollIntoView()", cell)
    shot.write_bytes(driver.get_screenshot_as_png())
    driver.set_window_size(1400, 1640)
    assert shot.stat().st_size > 50_000
