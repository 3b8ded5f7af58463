// The class exercises: each card sends the student's program to the server, which runs it
// with vpasm and marks the answer against float64; this file only shows the verdict.
"use strict";

function card(e) {
  const source = el("textarea", {class: "answer", spellcheck: "false", wrap: "off",
    rows: "12", "aria-label": `your program for ${e.title}`});
  source.value = e.starter;
  const numerics = el("select", {class: "numerics"},
    ...["spec", "fast", "exact"].map((n) => el("option", {value: n, text: n})));
  const result = el("div", {class: "result", "aria-live": "polite"});
  const check = el("button", {type: "button", class: "check", text: "Check"});
  const solution = el("button", {type: "button", class: "solution", text: "Show a solution"});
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
    el("div", {class: "toolbar"}, check, el("label", {}, "numerics ", numerics), solution),
    result);
}

async function main() {
  try {
    const doc = await api("/api/exercises");
    const only = decodeURIComponent(location.pathname.replace(/^\/exercises\/?/, ""));
    const list = only ? doc.exercises.filter((e) => e.id === only) : doc.exercises;
    if (only && !list.length) showStatus(`no exercise ${only}`, true);
    $("exercises").replaceChildren(...list.map(card));
    if (only) $("exercises").append(el("p", {}, el("a", {href: "/exercises", text: "all exercises"})));
  } catch (err) {
    showStatus(err.message, true);
  }
}

document.addEventListener("DOMContentLoaded", main);
