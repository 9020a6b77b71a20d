// A sweep's job counts and progress bar, as GET /v1/sweeps and /v1/sweeps/{id}
// give them: the counts per status and `progress` are the API's, shown as they
// are (never recomputed here); the page only words them. A finished sweep with
// cancelled jobs is "stopped", not "done", whatever its progress.
import { el } from "./dom.js";

const STATUSES = ["succeeded", "diverged", "failed", "running", "queued", "cancelled"];

export function countsNode(counts) {
  const span = el("span", { class: "counts" });
  for (const k of STATUSES) {
    if (counts[k]) span.append(el("span", { class: "st-" + k, "data-status": k, "data-count": String(counts[k]), text: counts[k] + " " + k }));
  }
  // Any other count the API gives, as it names it.
  for (const [k, v] of Object.entries(counts)) {
    if (!STATUSES.includes(k) && typeof v === "number" && v) span.append(el("span", { class: "muted", "data-status": k, "data-count": String(v), text: v + " " + k.replace(/_/g, " ") }));
  }
  return span;
}

// What the bar says: the API's progress while jobs are queued or running; once
// none is, "done", or "stopped" with what was cancelled.
export function progressWords(s) {
  const pct = Math.round(100 * Math.max(0, Math.min(1, s.progress)));
  const cancelled = (s.counts && s.counts.cancelled) || 0;
  if (!s.finished) return { pct, state: "running", text: pct + "%" };
  if (cancelled) return { pct, state: "stopped", text: `stopped: ${cancelled} of ${s.total} cancelled` };
  return { pct, state: "done", text: pct + "% done" };
}

export function progressNode(s) {
  const w = progressWords(s);
  const bar = el("div", { class: "bar" });
  bar.style.width = w.pct + "%";
  return el("div", { class: "progress " + w.state, role: "progressbar", "aria-valuemin": "0", "aria-valuemax": "100", "aria-valuenow": String(w.pct),
    "data-finished": String(s.finished), "data-state": w.state, "data-progress": String(s.progress), title: `progress ${s.progress} (as the API reports it)` },
  [bar, el("span", { class: "label", text: w.text })]);
}
