// The page: program editor, scene view and vertex inspector. Every check, format, render and
// trace is the server's (vpasm); this file only sends requests and draws the answers.
"use strict";

const TERMS = [
  // key, label, min, max, step
  ["k_a", "k_a (ambient coefficient)", 0, 1, 0.05],
  ["k_d", "k_d (diffuse coefficient)", 0, 1, 0.05],
  ["k_s", "k_s (specular coefficient)", 0, 1, 0.05],
  ["I_a", "I_a (ambient light)", 0, 2, 0.05],
  ["I_l", "I_l (light intensity)", 0, 4, 0.1],
  ["n_s", "n_s (specular exponent)", 0, 128, 1],
];
const LIGHT = [["x", -2, 2, 0.1], ["y", -2, 2, 0.1], ["z", -2, 2, 0.1]];
const SWITCHES = ["ambient", "diffuse", "specular"];  // the applet's "enable ..." boxes

const state = {
  defaults: null,
  checkTimer: null,
  checked: null,          // the last /api/check answer for the current text
  rendering: false,
  again: false,           // a render was asked for while one was running
  shown: null,            // the /api/render answer on screen
  serial: 0,
};

// ------------------------------------------------------------------------------ the editor

function escapeHTML(s) {
  return s.replace(/[&<>]/g, (c) => ({"&": "&amp;", "<": "&lt;", ">": "&gt;"}[c]));
}

// The backdrop under the textarea: the same text, invisible, with the diagnostics' tokens
// marked and the lines that feed the chosen output tinted.
function drawBackdrop() {
  const text = $("source").value;
  const lines = text.split("\n");
  const marks = {};
  for (const d of (state.checked && state.checked.diagnostics) || []) {
    (marks[d.line] = marks[d.line] || []).push(d);
  }
  const feeding = new Set();
  const c = state.checked;
  const out = $("feeds-output").value;
  if (c && c.ok && c.feeds && c.feeds[out]) {
    c.instructions.forEach((ins, k) => { if (c.feeds[out][k]) feeding.add(ins.line); });
  }
  const html = lines.map((line, i) => {
    const n = i + 1;
    let body = "";
    let at = 0;
    for (const d of (marks[n] || []).sort((a, b) => a.column - b.column)) {
      const start = Math.max(d.column - 1, at);
      const len = Math.max(d.length, 1);
      body += escapeHTML(line.slice(at, start));
      const token = line.slice(start, start + len) || " ";
      body += `<mark class="diag" data-line="${n}" data-column="${d.column}">${escapeHTML(token)}</mark>`;
      at = start + len;
    }
    body += escapeHTML(line.slice(at));
    return feeding.has(n) ? `<span class="feeds">${body || " "}</span>` : body;
  }).join("\n");
  $("backdrop").innerHTML = html + "\n";
  syncScroll();
}

function syncScroll() {
  $("backdrop").scrollTop = $("source").scrollTop;
  $("backdrop").scrollLeft = $("source").scrollLeft;
}

function showDiagnostics(doc) {
  const list = $("diagnostics");
  list.replaceChildren();
  for (const d of doc.diagnostics) {
    list.append(el("li", {class: "diag", "data-line": d.line, "data-column": d.column},
      el("span", {class: "where", text: `line ${d.line}, column ${d.column}`}),
      ` ${d.severity}: ${d.message} `,
      el("code", {text: `[${d.code}]`})));
  }
  const st = $("check-state");
  st.textContent = doc.ok ? "✓ assembles" : `✗ ${doc.diagnostics.length} error${doc.diagnostics.length === 1 ? "" : "s"}`;
  st.className = "state " + (doc.ok ? "ok" : "bad");
}

async function runCheck() {
  const source = $("source").value;
  try {
    const doc = await api("/api/check", {source});
    if (source !== $("source").value) return;  // typed on since: a newer check follows
    state.checked = doc;
    showDiagnostics(doc);
    fillFeedsMenu(doc);
    drawBackdrop();
    drawContributing();
    if (doc.ok) scheduleRender();
  } catch (err) {
    showStatus(err.message, true);
  }
}

function onEdit() {
  drawBackdrop();
  clearTimeout(state.checkTimer);
  state.checkTimer = setTimeout(runCheck, 250);
}

async function runFormat() {
  try {
    const doc = await api("/api/format", {source: $("source").value});
    $("source").value = doc.text;
    showStatus("formatted (vpasm fmt)");
    onEdit();
  } catch (err) {
    showStatus(err.message, true);
  }
}

// ------------------------------------------------------------------------------ the scene

function request() {
  const terms = {};
  for (const [key] of TERMS) terms[key] = parseFloat($(`term-${key}`).value);
  for (const key of SWITCHES) terms[key] = $(`switch-${key}`).checked;
  return {
    source: $("source").value,
    depth: parseInt($("depth").value, 10),
    shading: $("shading").value,
    numerics: $("numerics").value,
    view: $("view").value,
    highlight: $("highlight").checked,
    terms,
    light: LIGHT.map(([axis]) => parseFloat($(`light-${axis}`).value)),
  };
}

// Latest wins: while a render runs, further moves only ask for one more when it is done.
function scheduleRender() {
  if (state.checked && !state.checked.ok) return;
  if (state.rendering) { state.again = true; return; }
  doRender();
}

async function doRender() {
  state.rendering = true;
  const started = performance.now();
  try {
    const doc = await api("/api/render", request());
    await showPanels(doc);
    const ms = performance.now() - started;
    const diff = doc.difference;
    $("render-info").textContent =
      `${doc.vertices} vertices, ${doc.size[0]}×${doc.size[1]}; round trip ${ms.toFixed(0)} ms ` +
      `(the server's part ${doc.compute_ms.toFixed(0)} ms)` +
      (diff ? `; |${diff.numerics} − exact| up to ${num(diff.max_abs)} at ${diff.differing} vertices, ` +
        `at most ${num(diff.max_share)} of the spec's envelope (vertex ${diff.worst_vertex}); ` +
        "blue: none, yellow: the whole envelope, red: beyond it" : "");
    $("panels").dataset.roundTripMs = ms.toFixed(1);
    showStatus("");
  } catch (err) {
    showStatus(err.message, true);
  } finally {
    state.rendering = false;
    if (state.again) { state.again = false; doRender(); }
  }
}

function showPanels(doc) {
  const box = $("panels");
  box.replaceChildren();
  const loads = [];
  doc.panels.forEach((p, k) => {
    const img = el("img", {id: `view-${k}`, class: "render", alt: `render: ${p.title}`,
      width: doc.size[0], height: doc.size[1], title: "click to pick a vertex"});
    loads.push(new Promise((resolve) => { img.onload = resolve; img.onerror = resolve; }));
    img.src = p.image;
    img.addEventListener("click", (ev) => pickAt(ev, img));
    const wrap = el("div", {class: "imgwrap"}, img, el("div", {class: "marker", hidden: ""}));
    const fig = el("figure", {class: "panel"}, wrap, el("figcaption", {text: p.title}));
    if (p.clip) fig.append(el("p", {class: "clip", text: p.clip.text}));
    box.append(fig);
  });
  state.shown = doc;
  box.dataset.request = JSON.stringify(doc.request);
  box.dataset.serial = String(++state.serial);
  return Promise.all(loads).then(() => { box.dataset.loaded = box.dataset.serial; placeMarkers(); });
}

// ------------------------------------------------------------------------------ the inspector

async function pickAt(ev, img) {
  if (!state.shown) return;
  const rect = img.getBoundingClientRect();
  const x = (ev.clientX - rect.left) / rect.width * state.shown.size[0];
  const y = (ev.clientY - rect.top) / rect.height * state.shown.size[1];
  try {
    const doc = await api("/api/pick", {...state.shown.request, x, y});
    state.pick = doc;
    showTrace(doc);
    placeMarkers();
  } catch (err) {
    showStatus(err.message, true);
  }
}

function placeMarkers() {
  const p = state.pick;
  for (const marker of document.querySelectorAll(".marker")) {
    if (!p || !state.shown) { marker.hidden = true; continue; }
    marker.hidden = false;
    marker.style.left = `${100 * p.at[0] / state.shown.size[0]}%`;
    marker.style.top = `${100 * p.at[1] / state.shown.size[1]}%`;
  }
}

function showTrace(doc) {
  const out = $("feeds-output").value || "COL0";
  const feeds = doc.feeds[out] || [];
  const inputs = Object.entries(doc.inputs).map(([k, v]) => `${k} = ${vec(v)}`).join(", ");
  $("pick-info").textContent = `vertex ${doc.vertex} (numerics ${doc.numerics}): ${inputs}`;
  const body = $("trace").querySelector("tbody");
  body.replaceChildren();
  doc.steps.forEach((s, k) => {
    const reads = el("td", {class: "reads"});
    for (const r of s.reads) reads.append(el("div", {text: `${r.source} = ${vec(r.value)}`}));
    const w = s.writes;
    const mask = s.mask === "xyzw" ? "" : `.${s.mask}`;
    const writes = el("td", {class: "writes",
      text: w.changed ? `${w.register}${mask}: ${vec(w.before)} → ${vec(w.after)}`
        : `${w.register}${mask}: unchanged`});
    const live = feeds[k] || "";
    const row = el("tr", {class: live ? "feeds" : ""},
      el("td", {class: "line", text: String(s.line)}), el("td", {class: "ins"}, el("code", {text: s.text})),
      reads, writes, el("td", {class: "live", text: live ? `.${live}` : "–"}));
    body.append(row);
  });
  for (const n of document.querySelectorAll(".feeds-name")) n.textContent = `o[${out}]`;
}

function fillFeedsMenu(doc) {
  const menu = $("feeds-output");
  const keep = menu.value || "COL0";
  if (!doc.ok) return;
  const names = Object.keys(doc.feeds);
  menu.replaceChildren(...names.map((n) => el("option", {value: n, text: `o[${n}]`})));
  menu.value = names.includes(keep) ? keep : (names.includes("COL0") ? "COL0" : names[0] || "");
}

function drawContributing() {
  const list = $("contributing");
  list.replaceChildren();
  const c = state.checked;
  const out = $("feeds-output").value;
  if (!c || !c.ok || !c.feeds[out]) return;
  c.instructions.forEach((ins, k) => {
    const live = c.feeds[out][k];
    if (live) list.append(el("li", {value: ins.line},
      el("code", {text: ins.text}), ` feeds o[${out}] through .${live}`));
  });
  if (!list.children.length) list.append(el("li", {text: `nothing feeds o[${out}]`}));
}

// ------------------------------------------------------------------------------ set-up

function slider(id, label, min, max, step, value) {
  const input = el("input", {type: "range", id, min, max, step, value});
  const shown = el("output", {for: id, text: num(value)});
  input.addEventListener("input", () => { shown.textContent = num(parseFloat(input.value)); scheduleRender(); });
  return el("label", {class: "slider"}, el("span", {class: "name", text: label}), input, shown);
}

async function main() {
  try {
    const [defaults, programs] = await Promise.all([api("/api/defaults"), api("/api/programs")]);
    state.defaults = defaults;
    const sliders = $("sliders");
    for (const [key, label, min, max, step] of TERMS) {
      sliders.append(slider(`term-${key}`, label, min, max, step, defaults.terms[key]));
    }
    LIGHT.forEach(([axis, min, max, step], k) => {
      sliders.append(slider(`light-${axis}`, `light direction ${axis}`, min, max, step, defaults.light[k]));
    });
    for (let d = 0; d <= defaults.max_depth; d++) {
      const n = 12 * 4 ** d;
      $("depth").append(el("option", {value: d, text: `${d} (${n} vertices)`}));
    }
    $("depth").value = defaults.depth;
    for (const s of defaults.shadings) $("shading").append(el("option", {value: s, text: s}));
    for (const s of defaults.numerics) $("numerics").append(el("option", {value: s, text: s}));
    $("highlight-il").textContent = num(defaults.highlight_I_l);
    const menu = $("program-menu");
    for (const p of programs.programs) menu.append(el("option", {value: p.name, text: p.name}));
    menu.value = programs.default;
    menu.addEventListener("change", () => {
      const p = programs.programs.find((q) => q.name === menu.value);
      $("source").value = p.text;
      onEdit();
    });
    $("source").value = programs.programs.find((p) => p.name === programs.default).text;
    $("source").addEventListener("input", onEdit);
    $("source").addEventListener("scroll", syncScroll);
    $("fmt").addEventListener("click", runFormat);
    for (const id of ["depth", "shading", "numerics", "view", "highlight",
      ...SWITCHES.map((k) => `switch-${k}`)]) {
      $(id).addEventListener("change", scheduleRender);
    }
    $("feeds-output").addEventListener("change", () => {
      drawBackdrop(); drawContributing(); if (state.pick) showTrace(state.pick);
    });
    drawBackdrop();
    await runCheck();
  } catch (err) {
    showStatus(err.message, true);
  }
}

document.addEventListener("DOMContentLoaded", main);
