// What both pages share: asking the server, showing its errors, writing numbers. Nothing here
// computes anything about a program: every answer comes from vpasm on the server.
"use strict";

const $ = (id) => document.getElementById(id);

// POST `body` as JSON (GET without one); the JSON answer, or an Error carrying the server's
// JSON error (`.doc`: error, diagnostics) and the HTTP status.
async function api(path, body) {
  const options = body === undefined ? {} : {
    method: "POST", headers: {"Content-Type": "application/json"}, body: JSON.stringify(body),
  };
  let response;
  try {
    response = await fetch(path, options);
  } catch (e) {
    const err = new Error(`the server did not answer (${e.message}): is vpasm serve running?`);
    err.doc = {error: err.message};
    throw err;
  }
  let doc;
  try {
    doc = await response.json();
  } catch (e) {
    doc = {error: `${response.status} ${response.statusText} (not JSON)`};
  }
  if (!response.ok) {
    const err = new Error(doc.error || `${response.status} ${response.statusText}`);
    err.doc = doc;
    err.status = response.status;
    throw err;
  }
  return doc;
}

// The status line: a message, or an error (class "error"), or nothing.
function showStatus(message, isError) {
  const el = $("status");
  el.textContent = message || "";
  el.className = isError ? "error" : "";
}

// Strict JSON brings NaN and the infinities as strings.
function num(x) {
  if (x === null || x === undefined) return "–";
  if (typeof x === "string") return x;
  if (Number.isInteger(x) && Math.abs(x) < 1e7) return String(x);
  if (Math.abs(x) < 1e-4 || Math.abs(x) >= 1e7) return x.toExponential(5).replace(/\.?0+e/, "e");
  const s = x.toPrecision(6);
  return s.includes("e") ? s : String(parseFloat(s));
}

function vec(v) {
  if (v === null || v === undefined) return "–";
  if (!Array.isArray(v)) return num(v);
  return "(" + v.map(num).join(", ") + ")";
}

function el(tag, attrs, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === "class") node.className = v;
    else if (k === "text") node.textContent = v;
    else node.setAttribute(k, v);
  }
  for (const c of children) node.append(c);
  return node;
}
