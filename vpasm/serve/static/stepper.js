// The stepper: one traced vertex, the machine at step k (0: before the first instruction, k:
// after the k-th executed). It draws what the server sent (vpasm.sim.tracing.Trace.as_json):
// nothing is computed here but which state to show. Used by the page (a classic script) and
// by the notebook widget (vpasm._display appends an ES module export to this same text), so
// it needs nothing from the page's other scripts.
"use strict";

function stepperNode(tag, attrs, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === "class") node.className = v;
    else if (k === "text") node.textContent = v;
    else node.setAttribute(k, v);
  }
  for (const c of children) node.append(c);
  return node;
}

// A number as the page writes it: strict JSON's strings for NaN and the infinities as they
// are, otherwise 7 significant digits (9 for float64 values would hide nothing either, but
// the bits beside it are the exact value).
function stepperNum(x) {
  if (typeof x === "string") return x;
  if (Number.isInteger(x) && Math.abs(x) < 1e7) return String(x);
  return String(parseFloat(x.toPrecision(7)));
}

// `root` gets the stepper for `doc`; options: step (where to start), onStep(k) (told of every
// move), title. Returns {go(k), runToLine(line), step(), doc}.
function makeStepper(root, doc, options) {
  const opts = options || {};
  const n = doc.steps.length;
  let step = Math.max(0, Math.min(n, opts.step || 0));
  root.replaceChildren();
  root.classList.add("stepper");
  root.setAttribute("data-stepper", "");
  root.setAttribute("tabindex", "0");
  root.setAttribute("aria-label", "stepper: ArrowLeft and ArrowRight step back and forward");
  const button = (cls, text, title, action) => {
    const b = stepperNode("button", {type: "button", class: cls, text, title});
    b.addEventListener("click", () => { action(); root.focus(); });
    return b;
  };
  const counter = stepperNode("span", {class: "stepper-count"});
  const nonfinite = doc.first_nonfinite;
  const bar = stepperNode("div", {class: "stepper-bar"},
    button("first", "|◀", "before the first instruction", () => go(0)),
    button("back", "◀", "one instruction back (ArrowLeft)", () => go(step - 1)),
    button("forward", "▶", "one instruction forward (ArrowRight)", () => go(step + 1)),
    button("last", "▶|", "after the last instruction", () => go(n)),
    button("nonfinite", "run to the first non-finite",
      nonfinite ? `step ${nonfinite}: the first Inf or NaN written` : "no step writes Inf or NaN",
      () => { if (nonfinite) go(nonfinite); }),
    counter);
  if (!nonfinite) bar.querySelector(".nonfinite").disabled = true;
  const current = stepperNode("p", {class: "stepper-current"});
  const listing = stepperNode("ol", {class: "stepper-listing", start: "1"});
  doc.steps.forEach((s, k) => {
    const item = stepperNode("li", {"data-index": String(k), "data-line": String(s.line),
      title: "run to this line"}, stepperNode("code", {text: s.instruction}));
    item.addEventListener("click", () => go(k + 1));
    listing.append(item);
  });
  const table = stepperNode("table", {class: "registers"});
  const head = stepperNode("tr", {},
    ...["register", "x", "y", "z", "w", `float${doc.bits_width} bits (hex)`].map(
      (t) => stepperNode("th", {text: t})));
  table.append(stepperNode("thead", {}, head));
  const body = stepperNode("tbody");
  table.append(body);
  root.append(...(opts.title ? [stepperNode("h3", {text: opts.title})] : []), bar, current,
    stepperNode("div", {class: "stepper-panes"}, listing,
      stepperNode("div", {class: "stepper-regs"}, table)));

  function draw() {
    root.setAttribute("data-step", String(step));
    counter.textContent = `step ${step} of ${n}`;
    const s = step > 0 ? doc.steps[step - 1] : null;
    const reads = {}, writes = {};
    if (s) {
      for (const r of s.reads) reads[r.register] = r.components;
      writes[s.writes.register] = s.writes.components;
    }
    current.textContent = s ? `line ${s.line}: ${s.instruction} (reads ${
      s.reads.map((r) => `${r.register}.${r.components}`).join(", ") || "nothing"}; writes ${
      s.writes.register}.${s.writes.components})` : "before the first instruction";
    [...listing.children].forEach((li, k) => {
      li.classList.toggle("current", k === step - 1);
      li.classList.toggle("done", k < step);
      const anc = s && s.ancestors[k];
      li.classList.toggle("ancestor", Boolean(anc) && k !== step - 1);
      li.title = anc ? `feeds this step through .${anc}` : "run to this line";
    });
    body.replaceChildren();
    for (const cell of doc.states[step]) {
      const row = stepperNode("tr", {"data-register": cell.register, "data-bits": cell.bits,
        class: cell.register in writes ? "written" : (cell.register in reads ? "read" : "")});
      row.append(stepperNode("th", {text: cell.register}));
      const values = Array.isArray(cell.value) ? cell.value : [cell.value];
      const bits = cell.bits.split(",");
      "xyzw".split("").forEach((c, i) => {
        const td = stepperNode("td", {class: "value"});
        if (i < values.length) {
          td.textContent = stepperNum(values[i]);
          td.title = bits[i];
          if ((reads[cell.register] || "").includes(c)) td.classList.add("read");
          if ((writes[cell.register] || "").includes(c)) td.classList.add("write");
        }
        row.append(td);
      });
      row.append(stepperNode("td", {class: "bits", text: bits.join(" ")}));
      body.append(row);
    }
  }

  function go(k) {
    const next = Math.max(0, Math.min(n, k));
    if (next === step && root.hasAttribute("data-step")) return;
    step = next;
    draw();
    if (opts.onStep) opts.onStep(step);
  }

  root.addEventListener("keydown", (ev) => {
    if (ev.key === "ArrowRight") { go(step + 1); ev.preventDefault(); }
    else if (ev.key === "ArrowLeft") { go(step - 1); ev.preventDefault(); }
  });
  draw();
  return {
    go,
    // Run to `line`: the state just after the first instruction on it has run.
    runToLine(line) {
      const k = doc.steps.findIndex((s) => s.line === line);
      if (k >= 0) go(k + 1);
      return k >= 0;
    },
    step: () => step,
    doc,
  };
}
