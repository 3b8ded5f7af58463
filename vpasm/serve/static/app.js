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
  shown: null,            // the /api/render (or /api/scene) answer on screen
  serial: 0,
  scenes: null,           // the /api/scenes menu
  programs: null,         // the /api/programs menu
  lightPosition: null,    // a positional light moved by a click (the applet's crosshair)
  stepper: null,          // the stepper on screen (stepper.js)
  stepDoc: null,          // its /api/step answer
  target: null,           // the traced vertex: {object, vertex}
  url: null,              // the URL's state on load, applied once the first render is in
};

const sceneOf = (id) => state.scenes.scenes.find((s) => s.id === id);
const currentScene = () => sceneOf($("scene-menu").value);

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
  const current = new Set(), ancestry = new Set();
  const st = state.stepper;
  if (st && st.step() > 0) {
    const steps = st.doc.steps;
    current.add(steps[st.step() - 1].line);
    steps[st.step() - 1].ancestors.forEach((m, k) => { if (m) ancestry.add(steps[k].line); });
  }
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
    if (current.has(n)) return `<span class="current-line">${body || " "}</span>`;
    if (ancestry.has(n)) return `<span class="ancestor-line">${body || " "}</span>`;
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

function sceneRequest() {
  const sc = currentScene();
  const doc = {scene: sc.id, source: $("source").value, numerics: $("numerics").value};
  if ($("shading").value !== "") doc.shading = $("shading").value;
  if (sc.depth !== null) doc.depth = parseInt($("depth").value, 10);
  if (Object.keys(sc.terms).length) {
    const terms = {};
    for (const [key] of TERMS) terms[key] = parseFloat($(`term-${key}`).value);
    for (const key of SWITCHES) terms[key] = $(`switch-${key}`).checked;
    if ("attenuation" in sc.terms) terms.attenuation = $("switch-attenuation").checked;
    doc.terms = terms;
  }
  if (state.lightPosition) doc.light_position = state.lightPosition;
  return doc;
}

function request() {
  if (currentScene().id !== "lecture") return sceneRequest();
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
    const lecture = currentScene().id === "lecture";
    const doc = await api(lecture ? "/api/render" : "/api/scene", request());
    if (!lecture && doc.cannot) { showCannot(doc); showStatus(""); return; }
    await showPanels(doc);
    refreshStepper();
    if (!lecture) {
      $("render-info").textContent = `${doc.vertices.join(" + ")} vertices, ${doc.size[0]}×${doc.size[1]}`;
      fillObjects(doc.objects);
      showStatus("");
      return;
    }
    const ms = performance.now() - started;
    const diff = doc.difference;
    $("render-info").textContent =
      `${doc.vertices} vertices, ${doc.size[0]}×${doc.size[1]}; round trip ${ms.toFixed(0)} ms ` +
      `(the server's part ${doc.compute_ms.toFixed(0)} ms)` +
      (diff ? `; |${diff.numerics} − exact| up to ${num(diff.max_abs)} at ${diff.differing} vertices, ` +
        `at most ${num(diff.max_share)} of the spec's envelope (vertex ${diff.worst_vertex}); ` +
        "blue: none, yellow: the whole envelope, red: beyond it" : "");
    $("panels").dataset.roundTripMs = ms.toFixed(1);
    fillObjects(["sphere"]);
    showStatus("");
  } catch (err) {
    showStatus(err.message, true);
  } finally {
    state.rendering = false;
    if (state.again) { state.again = false; doRender(); }
  }
}

// A scene the page cannot draw with this program: the sentence, not a blank picture.
function showCannot(doc) {
  const box = $("panels");
  box.replaceChildren(el("p", {class: "cannot", text: doc.cannot}));
  state.shown = null;
  box.dataset.request = JSON.stringify(doc.request);
  box.dataset.cannot = doc.cannot;
  box.dataset.serial = String(++state.serial);
  box.dataset.loaded = box.dataset.serial;
  $("render-info").textContent = "";
}

function showPanels(doc) {
  const box = $("panels");
  box.replaceChildren();
  delete box.dataset.cannot;
  const loads = [];
  const wide = doc.size[0] !== doc.size[1];
  doc.panels.forEach((p, k) => {
    const img = el("img", {id: `view-${k}`, class: "render", alt: `render: ${p.title}`,
      width: doc.size[0], height: doc.size[1], title: "click to pick a vertex"});
    loads.push(new Promise((resolve) => { img.onload = resolve; img.onerror = resolve; }));
    img.src = p.image;
    img.addEventListener("click", (ev) => clickAt(ev, img));
    const wrap = el("div", {class: "imgwrap"}, img, el("div", {class: "marker", hidden: ""}));
    if (doc.crosshair) {
      const cross = el("div", {class: "crosshair", "data-light": JSON.stringify(doc.light_position)});
      cross.style.left = `${100 * doc.crosshair[0] / doc.size[0]}%`;
      cross.style.top = `${100 * doc.crosshair[1] / doc.size[1]}%`;
      wrap.append(cross);
    }
    if (wide) {
      const w = Math.min(doc.size[0], 640);
      wrap.style.width = `${w}px`;
      wrap.style.height = `${w * doc.size[1] / doc.size[0]}px`;
    }
    const fig = el("figure", {class: wide ? "panel wide" : "panel"}, wrap, el("figcaption", {text: p.title}));
    if (p.clip) fig.append(el("p", {class: "clip", text: p.clip.text}));
    box.append(fig);
  });
  state.shown = doc;
  box.dataset.request = JSON.stringify(doc.request);
  box.dataset.serial = String(++state.serial);
  return Promise.all(loads).then(() => { box.dataset.loaded = box.dataset.serial; placeMarkers(); });
}

// ------------------------------------------------------------------------------ the inspector

// A click on the picture: in a scene with a positional light and "moves the light" chosen, the
// light goes where the click is (the server finds the point at the light's depth); otherwise
// the nearest vertex is picked and traced.
async function clickAt(ev, img) {
  if (!state.shown) return;
  const rect = img.getBoundingClientRect();
  const x = (ev.clientX - rect.left) / rect.width * state.shown.size[0];
  const y = (ev.clientY - rect.top) / rect.height * state.shown.size[1];
  const sc = currentScene();
  try {
    if (sc.id === "lecture") return await pickAt(x, y);
    if (sc.light !== "directional" && clickMode() === "light") {
      const doc = await api("/api/scene", {...sceneRequest(), click: [x, y]});
      state.lightPosition = doc.light_position;
      if (doc.cannot) showCannot(doc); else await showPanels(doc);
      refreshStepper();
      writeURL();
      return;
    }
    const picked = await api("/api/scene/pick", {...sceneRequest(), click: [x, y]});
    await traceVertex(picked.object, picked.vertex, 0);
  } catch (err) {
    showStatus(err.message, true);
  }
}

function clickMode() {
  const on = document.querySelector("input[name=click-mode]:checked");
  return on ? on.value : "light";
}

async function pickAt(x, y) {
  const doc = await api("/api/pick", {...state.shown.request, x, y});
  state.pick = doc;
  showTrace(doc);
  placeMarkers();
  await traceVertex(0, doc.vertex, 0);
}

// ------------------------------------------------------------------------------ the stepper

function stepRequest(object, vertex) {
  const base = currentScene().id === "lecture" ? {...request(), scene: "lecture"} : sceneRequest();
  delete base.view; delete base.highlight; delete base.size;
  return {...base, object, vertex};
}

async function traceVertex(object, vertex, step) {
  const body = stepRequest(object, vertex);
  const doc = await api("/api/step", body);
  const focused = document.activeElement === $("stepper");
  state.target = {object, vertex};
  state.stepDoc = doc;
  state.stepKey = JSON.stringify(body);
  $("vertex").value = String(vertex);
  if ($("object").options.length > object) $("object").value = String(object);
  state.stepper = makeStepper($("stepper"), doc, {
    step,
    title: `vertex ${vertex} of ${currentScene().objects.length > 1 ? `object ${object}, ` : ""}` +
      `${currentScene().title} (numerics ${doc.numerics})`,
    onStep: () => { drawBackdrop(); writeURL(); },
  });
  if (focused) $("stepper").focus();
  drawBackdrop();
  writeURL();
}

// After the program, the scene's terms, its light or the numerics changed: the stepped vertex
// traced again at the same step (nothing is asked when nothing it depends on changed).
function refreshStepper() {
  if (!state.target || !state.stepper) return;
  const {object, vertex} = state.target;
  if (JSON.stringify(stepRequest(object, vertex)) === state.stepKey) return;
  traceVertex(object, vertex, state.stepper.step()).catch((err) => {
    state.stepper = null;
    state.target = null;
    $("stepper").replaceChildren(el("p", {class: "note", text: `The vertex cannot be stepped: ${err.message}`}));
    drawBackdrop();
  });
}

function fillObjects(names) {
  const menu = $("object");
  const keep = menu.value;
  if ([...menu.options].map((o) => o.textContent).join("|") === names.join("|")) return;
  menu.replaceChildren(...names.map((n, k) => el("option", {value: k, text: `${k}: ${n}`})));
  if (keep && +keep < names.length) menu.value = keep;
}

// Run to the line the caret is on (a click in the editor), when a vertex is being stepped.
function runToCaret() {
  if (!state.stepper) return;
  const t = $("source");
  const line = t.value.slice(0, t.selectionStart).split("\n").length;
  state.stepper.runToLine(line);
}

// ------------------------------------------------------------------------------ the URL
// The page's state lives in the URL: program= (a shipped name) or source= (the text), scene=,
// numerics=, and once a vertex is stepped object=, vertex= and step=.

function writeURL() {
  const q = new URLSearchParams();
  const menu = $("program-menu").value;
  const shipped = state.programs && state.programs.programs.find((p) => p.name === menu);
  const sc = currentScene();
  const sceneText = sc.program;
  if (shipped && shipped.text === $("source").value) q.set("program", menu);
  else if ($("source").value !== sceneText) q.set("source", $("source").value);
  q.set("scene", sc.id);
  q.set("numerics", $("numerics").value);
  if (state.lightPosition) q.set("light", state.lightPosition.map((x) => x.toPrecision(6)).join(","));
  if (state.target && state.stepper) {
    if (state.target.object) q.set("object", String(state.target.object));
    q.set("vertex", String(state.target.vertex));
    q.set("step", String(state.stepper.step()));
  }
  history.replaceState(null, "", `${location.pathname}?${q.toString()}`);
}

function readURL() {
  const q = new URLSearchParams(location.search);
  const int = (k) => (q.has(k) && /^\d+$/.test(q.get(k)) ? parseInt(q.get(k), 10) : null);
  return {program: q.get("program"), source: q.get("source"), scene: q.get("scene"),
    numerics: q.get("numerics"), light: q.get("light"), object: int("object") || 0,
    vertex: int("vertex"), step: int("step") || 0};
}

// The scene menu's choice: its controls shown, its program in the editor (unless kept).
function chooseScene(id, keepSource) {
  const sc = sceneOf(id);
  $("scene-menu").value = sc.id;
  const lecture = sc.id === "lecture";
  state.lightPosition = null;
  $("click-mode").hidden = sc.light === "directional";
  $("attenuation-box").hidden = !("attenuation" in sc.terms);
  if ("attenuation" in sc.terms) $("switch-attenuation").checked = sc.terms.attenuation;
  $("highlight-box").hidden = !lecture;
  $("view").disabled = !lecture;
  $("depth").disabled = sc.depth === null;
  if (sc.depth !== null) $("depth").value = String(sc.depth);
  for (const [axis] of LIGHT) $(`light-${axis}`).closest("label").hidden = !lecture;
  const hasTerms = Object.keys(sc.terms).length > 0;
  for (const [key] of TERMS) {
    $(`term-${key}`).closest("label").hidden = !hasTerms;
    if (hasTerms && key in sc.terms) {
      $(`term-${key}`).value = sc.terms[key];
      $(`term-${key}`).dispatchEvent(new Event("show"));
    }
  }
  for (const key of SWITCHES) {
    $(`switch-${key}`).closest("label").hidden = !hasTerms;
    if (hasTerms && key in sc.terms) $(`switch-${key}`).checked = sc.terms[key];
  }
  const shading = $("shading");
  shading.querySelector("option[value='']").hidden = lecture;
  shading.value = lecture ? (shading.value || "smooth") : "";
  $("scene-note").textContent = lecture ? $("scene-note").dataset.lecture :
    `${sc.title} (examples/scenes/${sc.id}.toml, “${sc.name}”): its own objects (${sc.objects.join(", ")}), ` +
    `camera and ${sc.light} light, drawn with the program in the editor (the scene's own is ` +
    `${sc.program_name}).` + (sc.light !== "directional" ? " The crosshair marks the light." : "");
  if (!keepSource) {
    $("source").value = sc.program;
    const shipped = state.programs.programs.find((p) => p.name === sc.program_name);
    $("program-menu").value = shipped ? shipped.name : "";
  }
  state.stepper = null;
  state.target = null;
  $("stepper").replaceChildren(el("p", {class: "note", text: "No vertex traced yet."}));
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
  input.addEventListener("show", () => { shown.textContent = num(parseFloat(input.value)); });
  return el("label", {class: "slider"}, el("span", {class: "name", text: label}), input, shown);
}

async function main() {
  try {
    const [defaults, programs, scenes] = await Promise.all([api("/api/defaults"),
      api("/api/programs"), api("/api/scenes")]);
    state.defaults = defaults;
    state.programs = programs;
    state.scenes = scenes;
    const url = readURL();
    $("scene-note").dataset.lecture = $("scene-note").textContent;
    for (const sc of scenes.scenes) $("scene-menu").append(el("option", {value: sc.id, text: sc.title}));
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
    $("shading").append(el("option", {value: "", text: "as the scene says", hidden: ""}));
    for (const s of defaults.shadings) $("shading").append(el("option", {value: s, text: s}));
    $("shading").value = "smooth";
    for (const s of defaults.numerics) $("numerics").append(el("option", {value: s, text: s}));
    $("highlight-il").textContent = num(defaults.highlight_I_l);
    const menu = $("program-menu");
    for (const p of programs.programs) menu.append(el("option", {value: p.name, text: p.name}));
    menu.append(el("option", {value: "", text: "(the scene's own, or edited)"}));
    menu.value = programs.default;
    menu.addEventListener("change", () => {
      const p = programs.programs.find((q) => q.name === menu.value);
      if (!p) return;
      $("source").value = p.text;
      onEdit();
      writeURL();
    });
    $("source").value = programs.programs.find((p) => p.name === programs.default).text;
    const sceneId = url.scene && sceneOf(url.scene) ? url.scene : scenes.default;
    if (url.scene && !sceneOf(url.scene)) showStatus(`scene=${url.scene}: no such scene; the scenes are ${scenes.scenes.map((s) => s.id).join(", ")}`, true);
    chooseScene(sceneId, sceneId === "lecture");
    if (url.program) {
      const p = programs.programs.find((q) => q.name === url.program);
      if (p) { $("source").value = p.text; menu.value = p.name; }
      else showStatus(`program=${url.program}: no such program in programs/`, true);
    }
    if (url.source !== null) { $("source").value = url.source; menu.value = ""; }
    if (url.numerics && defaults.numerics.includes(url.numerics)) $("numerics").value = url.numerics;
    if (url.light && currentScene().light !== "directional") {
      const xyz = url.light.split(",").map(Number);
      if (xyz.length === 3 && xyz.every(Number.isFinite)) state.lightPosition = xyz;
    }
    state.url = url;
    $("scene-menu").addEventListener("change", () => {
      chooseScene($("scene-menu").value, false);
      onEdit();
      writeURL();
    });
    $("source").addEventListener("click", runToCaret);
    $("trace-vertex").addEventListener("click", async () => {
      const v = parseInt($("vertex").value, 10);
      try { await traceVertex(parseInt($("object").value || "0", 10), Number.isFinite(v) ? v : 0, 0); }
      catch (err) { showStatus(err.message, true); }
    });
    $("numerics").addEventListener("change", writeURL);
    $("source").addEventListener("input", onEdit);
    $("source").addEventListener("scroll", syncScroll);
    $("fmt").addEventListener("click", runFormat);
    for (const id of ["depth", "shading", "numerics", "view", "highlight",
      ...SWITCHES.map((k) => `switch-${k}`), "switch-attenuation"]) {
      $(id).addEventListener("change", scheduleRender);
    }
    $("feeds-output").addEventListener("change", () => {
      drawBackdrop(); drawContributing(); if (state.pick) showTrace(state.pick);
    });
    drawBackdrop();
    await runCheck();
    if (url.vertex !== null) {
      await traceVertex(url.object, url.vertex, url.step);
    } else {
      writeURL();
    }
  } catch (err) {
    showStatus(err.message, true);
  }
}

document.addEventListener("DOMContentLoaded", main);
