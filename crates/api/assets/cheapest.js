// The cheapest configuration of a target sweep, from GET /v1/sweeps/{id}/cheapest:
// per group the pick (the run of least work whose l_error reached the target),
// its stability margin, the stability limit per h/dx and how far the search got.
import { $, el } from "./dom.js";
import { fmt, groupLabel } from "./format.js";

const HEAD = ["group", "status", "h/dx", "CFL", "dx (m)", "l_error", "particle-steps", "wall s", "margin", "limits per h/dx", "runs"];

// The limits of a group: "h/dx 1: stable to 1.99 (best CFL 1.97)".
function limitsText(limits) {
  return (limits || []).map((l) => {
    const stable = l.largest_stable === null || l.largest_stable === undefined ? "none stable" : `stable to ${fmt(l.largest_stable)}`;
    const best = l.best_cfl === null || l.best_cfl === undefined ? "" : ` (best CFL ${fmt(l.best_cfl)})`;
    return `h/dx ${fmt(l.h_ratio)}: ${stable}${best}`;
  }).join("; ");
}

function statusText(g) {
  if (!g.resolved) return g.pending ? `searching (${g.pending} pending)` : "searching";
  return g.pick ? "found" : "not reached";
}

// `body`: the route's answer, or null for a sweep without a target (hidden).
export function renderCheapest(body) {
  const fig = $("cheapest-figure");
  const table = $("cheapest-table");
  table.textContent = "";
  fig.hidden = !body;
  if (!body) return;
  const t = body.target, groups = body.groups || [];
  $("cheapest-note").textContent = `least work reaching l_error <= ${fmt(t.l_error)} over h/dx ${t.h_ratios.map((h) => fmt(h)).join(", ")}, ` +
    `CFL ${fmt(t.cfl[0])} to ${fmt(t.cfl[1])} (coarse dx ${fmt(t.coarse_dx)}); ${groups.filter((g) => g.resolved).length} of ${groups.length} resolved`;
  table.append(el("thead", {}, [el("tr", {}, HEAD.map((h) => el("th", { text: h })))]));
  const body_ = el("tbody");
  for (const g of groups) {
    const p = g.pick;
    const cells = [groupLabel(g.group), statusText(g), p && p.h_ratio, p && p.cfl, p && p.dx, p && p.l_error, p && p.work, p && p.wall_s, g.margin,
      limitsText(g.limits), g.refused ? `${g.runs} (${g.refused} refused)` : g.runs];
    body_.append(el("tr", { class: "cheapest-row", "data-status": statusText(g) }, cells.map((c, i) =>
      el("td", { class: i >= 2 && i <= 8 ? "num" : i === 9 ? "wrap" : "", text: typeof c === "number" ? fmt(c) : c === null || c === undefined ? "" : String(c) }))));
  }
  table.append(body_);
}
