// The class exercises: each card sends the student's program to the server, which runs it
// with vpasm and marks the answer against float64; this file only shows the verdict.
"use strict";

// The policies the server offers (/api/defaults), filled in by main().
let POLICIES = [];

function card(e) {
  const source = el("textarea", {class: "answer", spellcheck: "false", wrap: "off",
    rows: "12", "aria-label": `your program for ${e.title}`});
  source.value = e.starter;
  const numerics = el("select", {class: "numerics"},
    ...POLICIES.map((n) => el("option", {value: n, text: n})));
  const result = el("div", {class: "result", "aria-live": "polite"});
  const check = el("button", {type: "button", class: "check", text: "Check"});
  const solution = el("button", {type: "button", class: "solution", text: "Show a solution"});
  const stepThrough = el("button", {type: "button", class: "step-through",
    text: "Step through my program", title: "the stepper on this exercise's inputs"});
  const host = el("div", {class: "stepper-host"});
  stepThrough.addEventListener("click", async () => {
    try {
      const doc = await api("/api/step", {exercise: e.id, source: source.value, numerics: numerics.value});
      makeStepper(host, doc, {title: `your program on ${e.answer}'s inputs (numerics ${doc.numerics})`});
      host.focus();
    } catch (err) {
      host.replaceChildren(el("pre", {class: "error", text: err.message}));
    }
  });
  check.addEventListener("click", async () => {
    result.className = "result pending";
    result.textContent = "running…";
    try {
      const doc = await api(`/api/exercises/${e.id}`, {source: source.value, numerics: numerics.value});
      result.className = "result " + (doc.correct ? "right" : "wrong");
      result.dataset.verdict = doc.correct ? "right" : "wrong";
      result.replaceChildren(
        el("strong", {text: doc.correct ? "✓ right" : "✗ wrong"}), ` — ${doc.message}`,
        el("div", {class: "note", text: `float64 answer ${doc.answer} = ${vec(doc.expected)}` +
          (doc.got ? `; your program gave ${vec(doc.got)} under ${doc.numerics}` : "")}));
    } catch (err) {
      result.className = "result wrong";
      result.dataset.verdict = "wrong";
      result.replaceChildren(el("strong", {text: "✗ wrong"}), " — it does not run:",
        el("pre", {text: err.message}));
    }
  });
  solution.addEventListener("click", () => { source.value = e.solution; });
  const inputs = Object.entries(e.inputs).map(([k, v]) => `${k} = ${vec(v)}`).join(", ");
  return el("section", {class: "exercise", id: `exercise-${e.id}`, "data-id": e.id},
    el("h2", {}, el("a", {href: `/exercises/${e.id}`, text: e.title})),
    el("p", {text: e.question}),
    el("p", {class: "note", text: `inputs: ${inputs}; answer: ${e.answer}` +
      (e.budget ? `; at most ${e.budget} instructions besides MOVs` : "")}),
    source,
    el("div", {class: "toolbar"}, check, el("label", {}, "numerics ", numerics), solution, stepThrough),
    result, host);
}

// A question about pictures: one choice per picture, marked by the server.
function choiceCard(e) {
  const result = el("div", {class: "result", "aria-live": "polite"});
  const selects = {};
  const images = {};
  const pictures = el("div", {class: "pictures"}, ...e.labels.map((label) => {
    const sel = el("select", {class: "pick", "data-label": label},
      el("option", {value: "", text: "—"}), ...e.options.map((o) => el("option", {value: o, text: o})));
    selects[label] = sel;
    images[label] = el("img", {alt: `picture ${label}`});
    return el("figure", {"data-label": label}, images[label], el("figcaption", {}, `${label}: `, sel));
  }));
  // The pictures are drawn by the server (vpasm's renderer) when the card is shown.
  api(`/api/exercises/${e.id}/pictures`).then((doc) => {
    for (const p of doc.pictures) images[p.label].src = p.image;
  }).catch((err) => result.replaceChildren(el("pre", {class: "error", text: err.message})));
  const check = el("button", {type: "button", class: "check", text: "Check"});
  check.addEventListener("click", async () => {
    const choice = {};
    for (const [label, sel] of Object.entries(selects)) if (sel.value) choice[label] = sel.value;
    try {
      const doc = await api(`/api/exercises/${e.id}`, {choice});
      result.className = "result " + (doc.correct ? "right" : "wrong");
      result.dataset.verdict = doc.correct ? "right" : "wrong";
      result.replaceChildren(el("strong", {text: doc.correct ? "✓ right" : "✗ wrong"}), ` — ${doc.message}`);
    } catch (err) {
      result.className = "result wrong";
      delete result.dataset.verdict;
      result.replaceChildren(el("strong", {text: "not marked"}), ` — ${err.message}`);
    }
  });
  return el("section", {class: "exercise choice", id: `exercise-${e.id}`, "data-id": e.id},
    el("h2", {}, el("a", {href: `/exercises/${e.id}`, text: e.title})),
    el("p", {text: e.question}), pictures, el("div", {class: "toolbar"}, check), result);
}

async function main() {
  try {
    const [doc, defaults] = await Promise.all([api("/api/exercises"), api("/api/defaults")]);
    POLICIES = defaults.numerics;
    const only = decodeURIComponent(location.pathname.replace(/^\/exercises\/?/, ""));
    const list = only ? doc.exercises.filter((e) => e.id === only) : doc.exercises;
    if (only && !list.length) showStatus(`no exercise ${only}`, true);
    $("exercises").replaceChildren(...list.map((e) => (e.kind === "choice" ? choiceCard(e) : card(e))));
    if (only) $("exercises").append(el("p", {}, el("a", {href: "/exercises", text: "all exercises"})));
  } catch (err) {
    showStatus(err.message, true);
  }
}

document.addEventListener("DOMContentLoaded", main);
