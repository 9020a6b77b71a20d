// The stability map, from GET /v1/sweeps/{id}/stability: per group the largest
// stable and smallest unstable value of the key (CFL), the limit in the band
// between them, drawn against the grid key that varies (dx, h/dx or another
// numeric key), one line per combination of the rest (method, integrator, ...).
import { $ } from "./dom.js";
import { fmt, groupLabel } from "./format.js";
import { COLORS, align, chart } from "./plots.js";

// Keys every group names in its own fields (not only in `group`).
const OWN = new Set(["dx", "cfl", "method", "integrator", "kinematics", "h_ratio"].flatMap((k) => [k, "numerics." + k]));
const short = (k) => k.replace(/^numerics\./, "");

// The axes a map can be drawn against: dx and h/dx, and any other numeric grid key.
function axesOf(groups, key) {
  const axes = [];
  if (short(key) !== "dx") axes.push({ key: "dx", label: "dx (m)", name: "dx", log: true, of: (g) => g.dx });
  if (short(key) !== "h_ratio") axes.push({ key: "h_ratio", label: "h/dx", name: "h/dx", log: false, of: (g) => g.h_ratio });
  const extra = new Set(groups.flatMap((g) => Object.keys(g.group || {}).filter((k) => !OWN.has(k) && typeof g.group[k] === "number")));
  for (const k of extra) axes.push({ key: k, label: k, name: k, log: false, of: (g) => (g.group || {})[k] });
  return axes;
}

function stabilityFromEndpoint(body) {
  const groups = body.groups || [];
  if (!groups.some((g) => g.smallest_unstable !== null && g.smallest_unstable !== undefined) && !(body.search && groups.some((g) => g.largest_stable !== null))) return null;
  // The axis: the key with the most distinct values (dx first on a tie).
  const axes = axesOf(groups, body.key || "cfl");
  const distinct = (a) => new Set(groups.map(a.of).filter((v) => typeof v === "number")).size;
  const axis = axes.reduce((best, a) => (distinct(a) > distinct(best) ? a : best), axes[0]);
  const lines = new Map();
  for (const g of groups) {
    // One line per everything else: method, integrator, kinematics when not the
    // default, the other of dx and h/dx, and any other grid key.
    const moving = g.kinematics && g.kinematics !== "fixed" ? " " + g.kinematics : "";
    const others = axes.filter((a) => a !== axis && (a.key === "dx" || a.key === "h_ratio")).map((a) => `${a.name} ${fmt(a.of(g), 6)}`);
    const extra = Object.fromEntries(Object.entries(g.group || {}).filter(([k]) => !OWN.has(k) && k !== axis.key));
    const label = [`${g.method} ${g.integrator}${moving}`].concat(others).join(" ") + (Object.keys(extra).length ? ", " + groupLabel(extra) : "");
    if (!lines.has(label)) lines.set(label, []);
    lines.get(label).push({ x: axis.of(g), stable: g.largest_stable, unstable: g.smallest_unstable });
  }
  const runs = groups.reduce((a, g) => a + (g.runs || 0), 0), pending = groups.reduce((a, g) => a + (g.pending || 0), 0);
  const s = body.search;
  const note = (s ? `bisection on ${body.key} in [${s.lo}, ${s.hi}] to ${s.tol}; ` : "") +
    `${groups.filter((g) => g.resolved).length} of ${groups.length} resolved, ${runs} runs` + (pending ? `, ${pending} pending` : "") +
    `; against ${axis.name}, the grid key that varies most`;
  return { source: "endpoint", lines, note, axis, key: short(body.key || "cfl") };
}

export function renderStability(body) {
  const map = body && stabilityFromEndpoint(body);
  const fig = $("stability-figure");
  fig.hidden = !map;
  if (!map) { chart("plot-stability", { xs: [], series: [] }); delete fig.dataset.source; delete fig.dataset.axis; return; }
  fig.dataset.source = map.source;
  fig.dataset.axis = map.axis.key;
  const value = map.key === "cfl" ? "CFL" : map.key;
  $("stability-caption").textContent = `stability map: largest stable and smallest unstable ${value} against ${map.axis.name}, one line per group (the limit lies in the shaded band)`;
  $("stability-note").textContent = map.note;
  const labels = [...map.lines.keys()];
  const lists = labels.flatMap((l) => [map.lines.get(l).map((p) => [p.x, p.stable]), map.lines.get(l).map((p) => [p.x, p.unstable])]);
  const [xs, values] = align(lists);
  const series = [], bands = [];
  labels.forEach((label, i) => {
    const color = COLORS[i % COLORS.length];
    // One legend entry per line; its smallest unstable (dashed) goes with it.
    series.push({ label: `${label}: largest stable (dashed: smallest unstable)`, stroke: color, values: values[2 * i], attrs: { kind: "stable", line: label } });
    series.push({ label: `${label}: smallest unstable`, stroke: color, width: 1, dash: [4, 3], pointSize: 5, pointFill: "#fff", values: values[2 * i + 1],
      legend: false, follows: 2 * i, attrs: { kind: "unstable", line: label } });
    // The stability limit lies in the band between the two: at least 6 px tall, so
    // a bracket narrowed to 0.004 still shows.
    bands.push({ hi: 2 * i + 1, lo: 2 * i, fill: color + "44", minPx: 6, follows: 2 * i });
  });
  chart("plot-stability", { xlog: map.axis.log, ylog: false, xlabel: map.axis.label, ylabel: value, xs, series, bands });
}
