"""How vpasm's objects show themselves in Jupyter (IPython's ``_repr_html_`` / ``_repr_png_``
protocol): a `Program` as its listing with its diagnostics, a run's outputs (`Outputs`, what
`vpasm.run` returns) as a table, a `Trace` as a table with every value's bits and, in a
kernel, as a stepper widget (anywidget; the teaching page's own stepper.js inside), and a
rendered scene as its picture.

It sits with the language layer (`vpasm.asm`, `vpasm._io`) because the IR's hook calls it, so
it imports no NumPy (the arrays it shows are read through their own methods); Pillow, IPython
and anywidget are imported only when a picture or a widget is asked for.
"""

from __future__ import annotations

import html
import importlib
import io
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

STATIC = Path(__file__).resolve().parent / "serve" / "static"
#: Rows of a run's outputs shown (a run has many vertices; the shape says how many).
ROWS = 8

_STYLE = ("<style>.vpasm-t{border-collapse:collapse;font:12px/1.35 monospace}"
          ".vpasm-t th,.vpasm-t td{border-bottom:1px solid #ccc;padding:1px 7px;"
          "text-align:right;vertical-align:top}.vpasm-t th:first-child,"
          ".vpasm-t td.l{text-align:left}.vpasm-t .b{color:#777}.vpasm-err{color:#b00020}"
          ".vpasm-warn{color:#a15c00}</style>")


def _esc(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _num(x: float) -> str:
    return f"{x:.7g}"


def _count(n: int, what: str) -> str:
    return f"{n} {what}" + ("" if n == 1 else "s")


def _vec(v: Any) -> str:
    return str(v) if isinstance(v, int) else "(" + ", ".join(_num(float(x)) for x in v) + ")"


# --------------------------------------------------------------------------------- programs


def program_html(program: Any) -> str:
    """A program's listing, line numbers as the assembler counts them, each diagnostic of
    `vpasm.check` under its line."""
    # The checker is the assembler's, which is built on the IR whose hook calls this: named
    # at call time (the package is loaded by then), so that no import goes in a circle.
    asm = importlib.import_module("vpasm.asm")
    text = program.source or asm.format(program)
    found = asm.check(text, program.filename)
    by_line: dict[int, list[Any]] = {}
    for d in found:
        by_line.setdefault(d.line, []).append(d)
    rows = []
    for n, line in enumerate(text.splitlines(), start=1):
        rows.append(f"<tr><td class='b'>{n}</td><td class='l'><code>{_esc(line)}</code></td>"
                    "</tr>")
        for d in by_line.get(n, []):
            cls = "vpasm-err" if d.severity == "error" else "vpasm-warn"
            rows.append(f"<tr><td></td><td class='l {cls}'>column {d.column}: {d.severity}: "
                        f"{_esc(d.message)} [{_esc(d.code)}]</td></tr>")
    head = (f"<p><b>{_esc(program.filename)}</b>: {_esc(program.version.value)}, "
            f"{len(program.instructions)} instructions, "
            f"{_count(sum(d.severity == 'error' for d in found), 'error')}, "
            f"{_count(sum(d.severity != 'error' for d in found), 'note')}</p>")
    return _STYLE + head + f"<table class='vpasm-t'>{''.join(rows)}</table>"


# --------------------------------------------------------------------------------- outputs


class Outputs(dict):  # type: ignore[type-arg]
    """A run's outputs: the plain ``{"HPOS": (n, 4) array, ...}`` dict `vpasm.run` has always
    returned, which also shows itself in a notebook as a table of its first rows."""

    def _repr_html_(self) -> str:
        return outputs_html(self)


def outputs_html(outputs: Mapping[str, Any], rows: int = ROWS) -> str:
    """The first ``rows`` vertices of each output, one column per output."""
    arrays = dict(outputs)
    if not arrays:
        return "<p>no outputs</p>"
    n = min(a.shape[0] for a in arrays.values())
    head = "".join(f"<th>o[{_esc(k)}]</th>" for k in arrays)
    body = []
    for i in range(min(n, rows)):
        cells = "".join(f"<td>{_vec(a[i])}</td>" for a in arrays.values())
        body.append(f"<tr><td class='b'>{i}</td>{cells}</tr>")
    shapes = ", ".join(f"o[{k}] {a.shape} {a.dtype}" for k, a in arrays.items())
    more = f"; the first {rows} shown" if n > rows else ""
    return (_STYLE + f"<p>{n} vertices: {_esc(shapes)}{more}</p><table class='vpasm-t'>"
            f"<tr><th>vertex</th>{head}</tr>{''.join(body)}</table>")


# --------------------------------------------------------------------------------- traces


def trace_html(trace: Any) -> str:
    """Each step: its line, instruction, operands, result and what it changed, each value
    with its bits (float32, or float64 under a float64 policy)."""
    rows = []
    for s in trace:
        ops = "<br>".join(f"{_vec(o)} <span class='b'>{trace.bits(tuple(o))}</span>"
                          for o in s.operands)
        changed = "<br>".join(
            f"{_esc(k)}: {_vec(a)} → {_vec(b)} <span class='b'>{trace.bits(b)}</span>"
            for k, (a, b) in s.changed.items()) or "unchanged"
        rows.append(f"<tr><td>{s.line}</td><td class='l'><code>{_esc(s.text)}</code></td>"
                    f"<td class='l'>{ops}</td><td class='l'>{changed}</td></tr>")
    return (_STYLE + f"<p>trace of one vertex, numerics {_esc(trace.numerics)} "
            f"({len(trace)} steps; bits: float{trace.bits_width} in hex)</p>"
            "<table class='vpasm-t'><tr><th>line</th><th>instruction</th><th>operands</th>"
            f"<th>changed</th></tr>{''.join(rows)}</table>")


def _in_kernel() -> bool:
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    shell = get_ipython()
    return shell is not None and getattr(shell, "kernel", None) is not None


def trace_bundle(trace: Any) -> dict[str, Any]:
    """What a notebook shows for a trace: the stepper widget in a kernel with anywidget
    (its view), always the HTML table too (for a static copy: nbconvert, GitHub)."""
    out: dict[str, Any] = {"text/plain": f"<vpasm Trace: {len(trace)} steps, numerics "
                                         f"{trace.numerics}>",
                           "text/html": trace_html(trace)}
    if _in_kernel():
        try:
            widget = stepper_widget(trace)
        except ImportError:
            return out
        bundle = widget._repr_mimebundle_()
        data = bundle[0] if isinstance(bundle, tuple) else bundle
        out.update({k: v for k, v in data.items() if k != "text/plain"})
    return out


@cache
def _stepper_class() -> type:
    import anywidget
    import traitlets

    css = (STATIC / "style.css").read_text(encoding="utf-8")
    css = css[css.index("/* The stepper"):]
    # The page's stepper, unchanged, and the module export anywidget calls: the widget's
    # model holds the trace (`doc`) and the step shown, kept in step both ways.
    esm = (STATIC / "stepper.js").read_text(encoding="utf-8") + """
export default {
  render({ model, el }) {
    const s = makeStepper(el, model.get("doc"), {
      step: model.get("step"),
      onStep: (k) => { model.set("step", k); model.save_changes(); },
    });
    model.on("change:step", () => s.go(model.get("step")));
  },
};
"""

    class Stepper(anywidget.AnyWidget):  # type: ignore[misc]
        """A traced vertex, stepped: ``step`` is the state shown (0: before the first
        instruction), ``doc`` the trace (`vpasm.sim.tracing.Trace.as_json`)."""

        _esm = esm
        _css = css
        doc = traitlets.Dict().tag(sync=True)
        step = traitlets.Int(0).tag(sync=True)

    return Stepper


def stepper_widget(trace: Any, step: int = 0) -> Any:
    """The trace as a stepper widget (needs anywidget: ``pip install vpasm[notebook]``)."""
    import json

    from ._io import json_text

    doc = json.loads(json_text(trace.as_json()))  # NaN and the infinities as strings
    return _stepper_class()(doc=doc, step=step)


# --------------------------------------------------------------------------------- pictures


def png_bytes(image: Any) -> bytes:
    """An (h, w, 3) uint8 picture as PNG bytes."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(image).save(buf, format="PNG")
    return buf.getvalue()


__all__ = ["Outputs", "outputs_html", "png_bytes", "program_html", "stepper_widget",
           "trace_bundle", "trace_html"]
