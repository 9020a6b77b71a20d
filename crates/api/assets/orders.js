// The observed order of each convergence group (GET /v1/sweeps/{id}/convergence,
// `order_l` / `order_m` with their 95 % intervals) against every other numeric grid
// key that varies across groups (order against CFL, ...), one line per combination
// of the remaining keys (one per method, ...): what a sweep of many groups is read
// by, where its log-log plot would be dozens of overlapping lines.
import { $, el } from "./dom.js";
import { groupLabel } from "./format.js";
import { COLORS, align, chart, dropPlot } from "./plots.js";

let groups = [];
let shownKeys = "";
const plotId = (k) => "plot-order-" + k.replace(/[^A-Za-z0-9]+/g, "-");

// The numeric grid keys with two or more values across the groups, in first-seen order.
export function orderKeys(all) {
  const keys = [];
  for (const g of all) for (const [k, v] of Object.entries(g.group || {})) if (typeof v === "number" && !keys.includes(k)) keys.push(k);
  return keys.filter((k) => new Set(all.map((g) => (g.group || {})[k]).filter((v) => typeof v === "number")).size > 1);
}

function draw() {
  const suffix = $("order-metric").value === "m" ? "m" : "l";
  const metric = suffix === "l" ? "l_error" : "m_error";
  const keys = orderKeys(groups);
  $("orders-card").hidden = !keys.length;
  const box = $("order-plots");
  if (keys.join("\u0000") !== shownKeys) {
    for (const fig of box.querySelectorAll("figure")) dropPlot(plotId(fig.dataset.key));
    box.textContent = "";
    for (const k of keys) {
      box.append(el("figure", { "data-key": k }, [el("figcaption", { text: `observed order of ${metric} against ${k}` }), el("div", { id: plotId(k), class: "plot" })]));
    }
    shownKeys = keys.join("\u0000");
  }
  for (const k of keys) {
    box.querySelector(`figure[data-key="${CSS.escape(k)}"] figcaption`).textContent = `observed order of ${metric} against ${k}`;
    // One line per combination of the other keys.
    const lines = new Map();
    for (const g of groups) {
      const o = g["order_" + suffix];
      const x = (g.group || {})[k];
      if (!o || typeof x !== "number") continue;
      const rest = Object.assign({}, g.group);
      delete rest[k];
      const label = Object.keys(rest).length ? groupLabel(rest) : "all groups";
      if (!lines.has(label)) lines.set(label, []);
      lines.get(label).push({ x, fit: o.fit, lo: o.ci95 ? o.ci95[0] : null, hi: o.ci95 ? o.ci95[1] : null });
    }
    const labels = [...lines.keys()];
    const [xs, values] = align(labels.flatMap((l) => {
      const pts = lines.get(l);
      return [pts.map((p) => [p.x, p.fit]), pts.map((p) => [p.x, p.hi]), pts.map((p) => [p.x, p.lo])];
    }));
    const series = [], bands = [];
    labels.forEach((label, i) => {
      const color = COLORS[i % COLORS.length], at = 3 * i;
      series.push({ label, stroke: color, values: values[at], attrs: { kind: "order", line: label, key: k, metric } });
      series.push({ label: `${label}: 95 % upper`, stroke: color + "55", width: 0.5, points: false, legend: false, follows: at, values: values[at + 1], attrs: { kind: "ci-hi", line: label, key: k, metric } });
      series.push({ label: `${label}: 95 % lower`, stroke: color + "55", width: 0.5, points: false, legend: false, follows: at, values: values[at + 2], attrs: { kind: "ci-lo", line: label, key: k, metric } });
      bands.push({ hi: at + 1, lo: at + 2, fill: color + "22", whiskers: color, follows: at });
    });
    chart(plotId(k), { xlog: false, ylog: false, xlabel: k, ylabel: `order of ${metric}`, xs, series, bands, empty: "no group has an observed order yet" });
  }
}

export function renderOrderPlots(convergence) {
  groups = (convergence || []).filter((g) => g.points.length > 1);
  draw();
}

export function initOrderPlots() {
  $("order-metric").addEventListener("change", draw);
}
