// What a run recorded beyond its errors, the way acousticians look at it: a
// receiver's pressure history against the exact one (the job picked for the
// pressure plot), and the carrier's phase speed c_num / c0 of packet runs
// against points per wavelength, measured beside the von Neumann prediction.
import { api } from "./api.js";
import { $ } from "./dom.js";
import { fmt, groupLabel } from "./format.js";
import { COLORS, align, chart } from "./plots.js";

// Job reports read for the dispersion plot, by job, attempt and status (a
// rerun's new result is read again).
const reports = new Map();
// At most this many jobs' reports are read for the dispersion plot.
const MAX_REPORTS = 200;

// The receivers of one job's report: p(t) and the exact p(t) per receiver.
export function renderReceivers(report, jobId) {
  const fig = $("receivers-figure");
  const recs = (report && report.receivers) || [];
  fig.hidden = recs.length === 0;
  if (!recs.length) { chart("plot-receivers", { xs: [], series: [] }); return; }
  const exact = (r) => (r.p_exact || []).some((v) => v !== null && v !== undefined);
  $("receivers-caption").textContent = `receivers of job ${jobId}: p(t)` + (recs.some(exact) ? " against the exact p(t)" : "");
  const lists = [], series = [];
  recs.forEach((r, i) => {
    const color = COLORS[i % COLORS.length];
    // The receiver's position: x, and y (2D) and z (3D) where the report has them.
    const axes = ["x", "y", "z"].filter((k) => r[k] !== null && r[k] !== undefined);
    const where = axes.map((k) => `${k}=${fmt(r[k])}`).join(", ");
    const at = {};
    axes.forEach((k) => { at[k] = String(r[k]); });
    lists.push(r.t.map((t, j) => [t, r.p[j]]));
    series.push({ label: `p at ${where} m`, stroke: color, width: 1.5, points: false, attrs: Object.assign({ kind: "p" }, at) });
    // A run without an exact solution (output.exact = false) has none to draw.
    if (!exact(r)) return;
    lists.push(r.t.map((t, j) => [t, r.p_exact[j]]));
    series.push({ label: `exact at ${where} m`, stroke: "#1d2330", width: 1, dash: [4, 3], points: false, attrs: Object.assign({ kind: "exact" }, at) });
  });
  const [xs, values] = align(lists);
  series.forEach((s, i) => { s.values = values[i]; });
  chart("plot-receivers", { xlog: false, ylog: false, xlabel: "t (s)", ylabel: "p (Pa)", xs, series });
}

// The dispersion of a sweep's packet runs: one measured series and one predicted
// per group of the params other than dx, against points per wavelength.
// A 2D run has no dispersion measurement, and its report can carry megabytes of
// fields: the reports of a sweep of 2D cases or scenes (domain.dims = 2) are not
// read for it.
const is2d = (spec) => !!spec && (/2d$/.test(spec.case || "") || !!(spec.scene && spec.scene.domain && spec.scene.domain.dims === 2));
export async function renderDispersion(rows, sweepId, stillShown, spec) {
  const fig = $("dispersion-figure");
  if (is2d(spec)) { fig.hidden = true; chart("plot-dispersion", { xs: [], series: [] }); return; }
  const done = rows.filter((r) => r.l_error !== null && r.l_error !== undefined).slice(0, MAX_REPORTS);
  const read = await Promise.all(done.map(async (r) => {
    const key = `${r.job_id}:${r.attempt}:${r.status}`;
    if (!reports.has(key)) {
      try { reports.set(key, await api(`/v1/jobs/${r.job_id}`)); } catch (e) { return null; }
    }
    const job = reports.get(key);
    const d = job && job.result && job.result.report && job.result.report.dispersion;
    return d ? { row: r, d } : null;
  }));
  if (!stillShown(sweepId)) return;
  const points = read.filter((x) => x);
  fig.hidden = points.length === 0;
  if (!points.length) { chart("plot-dispersion", { xs: [], series: [] }); return; }
  const groups = new Map();
  for (const p of points) {
    const rest = Object.assign({}, p.row.params);
    delete rest.dx; delete rest["numerics.dx"];
    const label = groupLabel(rest) || "all runs";
    if (!groups.has(label)) groups.set(label, []);
    groups.get(label).push(p);
  }
  const lists = [], series = [];
  let i = 0;
  for (const [label, ps] of groups) {
    const color = COLORS[i++ % COLORS.length];
    ps.sort((a, b) => a.d.points_per_wavelength - b.d.points_per_wavelength);
    lists.push(ps.map((p) => [p.d.points_per_wavelength, p.d.c_ratio]));
    series.push({ label: `measured, ${label}`, stroke: color, line: false, pointSize: 8, attrs: { kind: "measured", group: label } });
    lists.push(ps.map((p) => [p.d.points_per_wavelength, p.d.c_ratio_predicted]));
    series.push({ label: `von Neumann, ${label}`, stroke: color, width: 1.5, dash: [5, 3], points: false, attrs: { kind: "predicted", group: label } });
  }
  const [xs, values] = align(lists);
  series.forEach((s, j) => { s.values = values[j]; });
  chart("plot-dispersion", { xlog: true, ylog: false, xlabel: "points per wavelength", ylabel: "c_num / c0", xs, series });
}
