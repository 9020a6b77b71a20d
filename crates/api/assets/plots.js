// Plots: uPlot (the global `uPlot`, /assets/vendor/uPlot.iife.min.js, loaded by the
// page before its modules) drawn at its container's width, log axes with ticks at
// 1-2-5, legends that carry each series' data-* attributes.
import { $, el } from "./dom.js";
import { fmt, fmtTick } from "./format.js";

export const COLORS = ["#2f6fd6", "#d64545", "#2e9d5b", "#d69a2f", "#7b4fc9", "#1c9aa8", "#c4479a", "#6b7280"];
export const REF_COLOR = "#98a2b3";

// Each plot's container id -> its uPlot instance (tests/browser reads the series
// from it as window.cspmDashboard.plots).
export const plots = new Map();
window.cspmDashboard = { plots };

// As wide as its container (a phone's screen or a grid column), 3:2 up to 320 px tall.
function plotSize(container) {
  const width = Math.max(200, Math.floor(container.clientWidth || 480));
  return { width, height: Math.round(Math.min(320, Math.max(200, width * 0.62))) };
}
// uPlot draws at a fixed size: follow the container when the window (or the grid
// around it) changes width. A hidden container measures 0 and waits to be shown.
const resizer = new ResizeObserver((entries) => {
  for (const e of entries) {
    const u = plots.get(e.target.id);
    if (!u || !e.target.clientWidth) continue;
    const size = plotSize(e.target);
    if (size.width !== u.width || size.height !== u.height) u.setSize(size);
  }
});

function padRange(log) {
  return (u, min, max) => {
    if (min === null || max === null || !isFinite(min) || !isFinite(max)) return log ? [1, 10] : [0, 1];
    if (log) {
      if (min === max) { min /= 2; max *= 2; }
      const pad = Math.pow(max / min, 0.06);
      return [min / pad, max * pad];
    }
    if (min === max) { const d = Math.abs(min) * 0.5 || 1; min -= d; max += d; }
    const pad = (max - min) * 0.05;
    return [min - pad, max + pad];
  };
}
// Log-axis ticks at 1, 2, 5 (or 1..9, or 1 per decade) times powers of ten, as
// dense as the plot's size allows. uPlot's own log splits start from the scale's
// minimum and assume it is a power of ten, which these padded ranges are not.
function logSplits(u, axisIdx, min, max) {
  const horizontal = axisIdx === 0;
  const dim = (horizontal ? u.bbox.width : u.bbox.height) / uPlot.pxRatio || (horizontal ? 400 : 240);
  const lo = Math.log10(min), hi = Math.log10(max);
  const per = dim / Math.max(hi - lo, 1e-9) * (horizontal ? 1 : 1.6); // px per decade
  const mult = per >= 600 ? [1, 2, 3, 4, 5, 6, 7, 8, 9] : per >= 300 ? [1, 2, 3, 5, 7] : per >= 150 ? [1, 2, 5] : [1];
  const every = per >= 50 ? 1 : Math.ceil(50 / per);
  const out = [];
  for (let e = Math.floor(lo); e <= Math.ceil(hi); e++) {
    if (e % every) continue;
    for (const m of mult) {
      const v = Number((m * Math.pow(10, e)).toPrecision(12));
      if (v >= min && v <= max) out.push(v);
    }
  }
  return out.length >= 2 ? out : linearSplits(min, max, 4);
}
function linearSplits(lo, hi, n) {
  const span = hi - lo || 1;
  const mag = Math.pow(10, Math.floor(Math.log10(span / n)));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => span / s <= n) || 10 * mag;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Number(v.toPrecision(12)));
  return out;
}
function axisSize(u, values, axisIdx, cycleNum) {
  if (!values || !values.length) return 40;
  const longest = Math.max(...values.map((v) => String(v === null ? "" : v).length));
  // ticks (10 px), their gap (5 px) and about 7.5 px a character of 12 px type
  return Math.ceil(18 + 7.5 * longest);
}

// Draws one plot into the element `id`, replacing what was there.
// spec: { xlog, ylog, xlabel, ylabel, xs: [ascending x], empty,
//         series: [{ label, values (aligned with xs, null where absent), stroke,
//                    width, dash, points, line, auto, attrs,
//                    legend (false: no legend row of its own),
//                    follows (index of the series it is shown and hidden with) }],
//         bands: [{ hi, lo (series indices), fill, minPx, whiskers, follows }] }
// Indices are 0-based in `series`. Each legend row carries its series' attrs as
// data-* attributes (a row with legend: false is there, hidden, with
// data-legend="hidden"). A band fills between two series where both have a value
// (spanning gaps as the lines do), at least `minPx` CSS pixels tall, so a limit
// bracketed to 0.1 % still shows; `whiskers` adds a bar at each point (error bars).
// The uPlot instance keeps the spec's bands as `u.cspmBands` and what it drew of
// them as `u.cspmBandsDrawn` (tests read them).
export function chart(id, spec) {
  const container = $(id);
  const old = plots.get(id);
  if (old) { old.destroy(); plots.delete(id); }
  container.textContent = "";
  const ok = (v, log) => v !== null && v !== undefined && isFinite(v) && (!log || v > 0);
  const xs = spec.xs.filter((x) => ok(x, spec.xlog));
  const keep = spec.xs.map((x) => ok(x, spec.xlog));
  const columns = spec.series.map((s) => s.values.filter((_, i) => keep[i]).map((v) => (ok(v, spec.ylog) ? v : null)));
  const drawable = spec.series.some((s, i) => s.auto !== false && columns[i].some((v) => v !== null));
  if (!drawable) {
    container.append(el("div", { class: "empty", text: spec.empty || "no data" }));
    resizer.unobserve(container);
    return null;
  }
  // The legend (the cursor's values): integers whole, others to 4 figures; the x
  // row to 6, so a particle at 149.96 m is not shown at 150.
  const value = (u, v) => (v === null || v === undefined ? "" : fmt(v));
  const xValue = (u, v) => (v === null || v === undefined ? "" : fmt(v, 6));
  const opts = Object.assign(plotSize(container), {
    scales: {
      x: { time: false, distr: spec.xlog ? 3 : 1, range: padRange(spec.xlog) },
      y: { distr: spec.ylog ? 3 : 1, range: padRange(spec.ylog) },
    },
    axes: [spec.xlabel, spec.ylabel].map((label, i) => Object.assign({
      label, values: (u, splits) => splits.map(fmtTick), stroke: "#475467", grid: { stroke: "#eceff3" }, ticks: { stroke: "#d0d5dd" },
    }, i === 1 ? { size: axisSize } : {}, (i === 0 ? spec.xlog : spec.ylog) ? { splits: logSplits, filter: (u, splits) => splits } : {})),
    series: [{ label: spec.xlabel, value: xValue }].concat(spec.series.map((s) => ({
      label: s.label,
      stroke: s.stroke,
      width: s.width === undefined ? 2 : s.width,
      dash: s.dash,
      spanGaps: true,
      auto: s.auto !== false,
      value,
      points: { show: s.points !== false, size: s.pointSize || 7, stroke: s.stroke, fill: s.pointFill || s.stroke },
      paths: s.line === false ? () => null : undefined,
    }))),
    legend: { live: true },
    cursor: { focus: { prox: 16 } },
    focus: { alpha: 0.35 },
    hooks: {
      // Bands under the lines, after the axes and grid.
      drawAxes: [(u) => drawBands(u, spec.bands || [])],
      // A series' companions (its fit, its interval) are shown and hidden with it.
      setSeries: [(u, sidx, o) => {
        if (!o || o.show === undefined || !sidx) return;
        spec.series.forEach((s, j) => {
          if (s.follows === sidx - 1 && u.series[j + 1].show !== o.show) u.setSeries(j + 1, { show: o.show });
        });
      }],
    },
  });
  const u = new uPlot(opts, [xs].concat(columns), container);
  u.cspmBands = spec.bands || [];
  const rows = u.root.querySelectorAll(".u-legend tr.u-series");
  const first = rows.length - spec.series.length; // the x row, when the legend is live
  spec.series.forEach((s, i) => {
    const row = rows[first + i];
    if (!row) return;
    for (const [k, v] of Object.entries(s.attrs || {})) row.setAttribute("data-" + k, v);
    if (s.legend === false) row.setAttribute("data-legend", "hidden");
  });
  plots.set(id, u);
  resizer.observe(container);
  return u;
}
// Removes the plot in `id` (its container is going away).
export function dropPlot(id) {
  const u = plots.get(id);
  if (!u) return;
  resizer.unobserve(u.root.parentElement);
  u.destroy();
  plots.delete(id);
}

// Fills each band between its two series (canvas pixels; uPlot's own bands follow
// the series' paths, and a bracket of 0.002 in CFL would be thinner than a pixel).
function drawBands(u, bands) {
  if (!bands.length) return;
  const ctx = u.ctx, r = uPlot.pxRatio;
  const { left, top, width, height } = u.bbox;
  // What was drawn, per band: [x, top, bottom] in CSS pixels of the canvas.
  u.cspmBandsDrawn = bands.map(() => []);
  ctx.save();
  ctx.beginPath();
  ctx.rect(left, top, width, height);
  ctx.clip();
  for (const [k, b] of bands.entries()) {
    const lead = b.follows === undefined ? b.hi : b.follows;
    if (!u.series[lead + 1].show) continue;
    const hi = u.data[b.hi + 1], lo = u.data[b.lo + 1], xs = u.data[0];
    const pts = [];
    for (let i = 0; i < xs.length; i++) {
      if (hi[i] === null || lo[i] === null || hi[i] === undefined || lo[i] === undefined) continue;
      const x = u.valToPos(xs[i], "x", true);
      let y1 = u.valToPos(hi[i], "y", true), y2 = u.valToPos(lo[i], "y", true);
      const min = (b.minPx || 0) * r;
      if (Math.abs(y2 - y1) < min) { const mid = (y1 + y2) / 2; y1 = mid - min / 2; y2 = mid + min / 2; }
      pts.push([x, Math.min(y1, y2), Math.max(y1, y2)]);
    }
    if (!pts.length) continue;
    u.cspmBandsDrawn[k] = pts.map(([x, y1, y2]) => [x / r, y1 / r, y2 / r]);
    ctx.fillStyle = b.fill;
    ctx.beginPath();
    if (pts.length === 1) {
      const [x, y1, y2] = pts[0];
      ctx.rect(x - 5 * r, y1, 10 * r, y2 - y1);
    } else {
      ctx.moveTo(pts[0][0], pts[0][1]);
      for (const [x, y1] of pts) ctx.lineTo(x, y1);
      for (let i = pts.length - 1; i >= 0; i--) ctx.lineTo(pts[i][0], pts[i][2]);
      ctx.closePath();
    }
    ctx.fill();
    if (b.whiskers) {
      ctx.strokeStyle = b.whiskers;
      ctx.lineWidth = 1.5 * r;
      ctx.beginPath();
      for (const [x, y1, y2] of pts) {
        ctx.moveTo(x, y1); ctx.lineTo(x, y2);
        ctx.moveTo(x - 4 * r, y1); ctx.lineTo(x + 4 * r, y1);
        ctx.moveTo(x - 4 * r, y2); ctx.lineTo(x + 4 * r, y2);
      }
      ctx.stroke();
    }
  }
  ctx.restore();
}

// One sorted x array for series whose points have their own x: [xs, valuesOf(series)].
export function align(pointLists) {
  const xs = [...new Set(pointLists.flatMap((pts) => pts.map((p) => p[0])))].sort((a, b) => a - b);
  const at = new Map(xs.map((x, i) => [x, i]));
  const values = pointLists.map((pts) => {
    const col = new Array(xs.length).fill(null);
    for (const [x, y] of pts) col[at.get(x)] = y === undefined ? null : y;
    return col;
  });
  return [xs, values];
}
