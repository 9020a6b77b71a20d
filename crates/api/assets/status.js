// A sweep's job counts and progress bar, as GET /v1/sweeps and /v1/sweeps/{id} give them.
import { el } from "./dom.js";

export function countsNode(counts) {
  const span = el("span", { class: "counts" });
  for (const k of ["succeeded", "diverged", "failed", "running", "queued", "cancelled"]) {
    if (counts[k]) span.append(el("span", { class: "st-" + k, "data-status": k, "data-count": String(counts[k]), text: counts[k] + " " + k }));
  }
  return span;
}

export function progressNode(s) {
  const pct = Math.round(100 * Math.max(0, Math.min(1, s.progress)));
  const bar = el("div", { class: "bar" });
  bar.style.width = pct + "%";
  return el("div", { class: "progress" + (s.finished ? " done" : ""), role: "progressbar", "aria-valuemin": "0", "aria-valuemax": "100", "aria-valuenow": String(pct), "data-finished": String(s.finished) },
    [bar, el("span", { class: "label", text: pct + "%" + (s.finished ? " done" : "") })]);
}
