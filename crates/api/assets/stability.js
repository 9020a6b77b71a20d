// The stability map, from GET /v1/sweeps/{id}/stability: per group the largest
// stable and smallest unstable value of the key (CFL), the limit in the band
// between them.
import { $ } from "./dom.js";
import { groupLabel } from "./format.js";
import { COLORS, align, chart } from "./plots.js";

// The stability map as lines of [dx, largest stable CFL, smallest unstable CFL].
const NOT_A_LINE = new Set(["dx", "cfl", "method", "integrator", "kinematics", "h_ratio"].flatMap((k) => [k, "numerics." + k]));
function stabilityFromEndpoint(body) {
  const groups = body.groups || [];
  if (!groups.some((g) => g.smallest_unstable !== null && g.smallest_unstable !== undefined) && !(body.search && groups.some((g) => g.largest_stable !== null))) return null;
  const lines = new Map();
  for (const g of groups) {
    const extra = Object.fromEntries(Object.entries(g.group || {}).filter(([k]) => !NOT_A_LINE.has(k)));
    // One line per (method, integrator, h/dx), and kinematics when not the default.
    const moving = g.kinematics && g.kinematics !== "fixed" ? " " + g.kinematics : "";
    const label = `${g.method} ${g.integrator}${moving} h/dx ${g.h_ratio}` + (Object.keys(extra).length ? ", " + groupLabel(extra) : "");
    if (!lines.has(label)) lines.set(label, []);
    lines.get(label).push({ dx: g.dx, stable: g.largest_stable, unstable: g.smallest_unstable });
  }
  const runs = groups.reduce((a, g) => a + (g.runs || 0), 0), pending = groups.reduce((a, g) => a + (g.pending || 0), 0);
  const s = body.search;
  const note = (s ? `bisection on ${body.key} in [${s.lo}, ${s.hi}] to ${s.tol}; ` : "") +
    `${groups.filter((g) => g.resolved).length} of ${groups.length} resolved, ${runs} runs` + (pending ? `, ${pending} pending` : "");
  return { source: "endpoint", lines, note };
}

export function renderStability(body) {
  const map = body && stabilityFromEndpoint(body);
  const fig = $("stability-figure");
  fig.hidden = !map;
  if (!map) { chart("plot-stability", { xs: [], series: [] }); delete fig.dataset.source; return; }
  fig.dataset.source = map.source;
  $("stability-note").textContent = map.note;
  const labels = [...map.lines.keys()];
  const lists = labels.flatMap((l) => [map.lines.get(l).map((p) => [p.dx, p.stable]), map.lines.get(l).map((p) => [p.dx, p.unstable])]);
  const [xs, values] = align(lists);
  const series = [], bands = [];
  labels.forEach((label, i) => {
    const color = COLORS[i % COLORS.length];
    series.push({ label: `${label}: largest stable`, stroke: color, values: values[2 * i], attrs: { kind: "stable", line: label } });
    series.push({ label: `${label}: smallest unstable`, stroke: color, width: 1, dash: [4, 3], pointSize: 5, pointFill: "#fff", values: values[2 * i + 1], attrs: { kind: "unstable", line: label } });
    // The stability limit lies in the band between the two.
    bands.push({ hi: 2 * i + 1, lo: 2 * i, fill: color + "22", follows: 2 * i });
  });
  chart("plot-stability", { xlog: true, ylog: false, xlabel: "dx (m)", ylabel: "CFL", xs, series, bands });
}
