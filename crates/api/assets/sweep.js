// One sweep's page (#/sweep/ID): its status, counts and actions (rerun, cancel),
// the results table, and the plots: convergence (convergence.js), orders against
// the other grid keys (orders.js), error against CFL, run time against l_error,
// the stability map (stability.js), a job's pressure field, its receivers and the
// packet runs' dispersion (signals.js); a 2D job's pressure and error maps and a
// cross-section (map.js).
import { api, post } from "./api.js";
import { $, el } from "./dom.js";
import { fmt, fmtValue, groupLabel } from "./format.js";
import { COLORS, align, chart } from "./plots.js";
import { countsNode, progressNode } from "./status.js";
import { initConvergence, renderConvergence } from "./convergence.js";
import { initOrderPlots, renderOrderPlots } from "./orders.js";
import { renderStability } from "./stability.js";
import { renderCheapest } from "./cheapest.js";
import { renderDispersion, renderReceivers } from "./signals.js";
import { initMap, renderMap } from "./map.js";

const state = {
  sweepId: null, sweep: null, results: null, convergence: null, orders: null, stability: null,
  sort: { key: "job_id", dir: 1 }, filter: "", lastKey: "", jobId: null,
  // The job, attempt and status whose report the pressure plots show: a poll
  // does not read (a 2D job's fields: megabytes) and draw it again.
  fieldsKey: "",
};
// What the page does after an action: the router's refresh, in its queue.
let refreshNow = async () => {};

// Shows sweep `id` (null: none), with nothing of the previous one left on screen.
export function showSweep(id) {
  state.sweepId = id;
  state.lastKey = "";
  state.sweep = null;
  $("sweep-status").textContent = "";
  delete $("sweep-status").dataset.finished;
  $("sweep-title").textContent = id === null ? "" : `#${id}`;
  renderMap(null);
  state.fieldsKey = "";
  if (id !== null) {
    $("csv-link").href = `/v1/sweeps/${id}/results?format=csv`;
    $("csv-link").setAttribute("download", `sweep-${id}.csv`);
    $("action-status").textContent = "";
  }
}

// Whether the sweep shown has finished (the router polls slower then).
export const sweepIdle = () => !!(state.sweep && state.sweep.id === state.sweepId && state.sweep.finished);

export async function refreshSweep() {
  const id = state.sweepId;
  // Status first: once it says finished, the results read after it are complete.
  const sweep = await api(`/v1/sweeps/${id}`);
  // A target sweep's pick per group (the route answers 409 for any other sweep).
  const target = !!(sweep.spec && sweep.spec.target);
  const [results, conv, stability, cheapest] = await Promise.all([api(`/v1/sweeps/${id}/results`), api(`/v1/sweeps/${id}/convergence`),
    api(`/v1/sweeps/${id}/stability`), target ? api(`/v1/sweeps/${id}/cheapest`) : null]);
  if (id !== state.sweepId) return;
  state.sweep = sweep;
  $("sweep-title").textContent = `#${sweep.id} ${sweep.name}`;
  const st = $("sweep-status");
  st.textContent = "";
  st.append(progressNode(sweep), countsNode(sweep.counts), el("span", { class: "muted", text: `${sweep.total} jobs, created ${new Date(sweep.created_at).toLocaleString()}` }));
  st.dataset.finished = String(sweep.finished);
  const c = sweep.counts;
  $("cancel-sweep").disabled = sweep.finished;
  $("rerun-failed").disabled = !c.failed;
  $("rerun-diverged").disabled = !c.diverged;
  $("rerun-all").disabled = !(c.succeeded || c.diverged || c.failed || c.cancelled);
  const key = JSON.stringify([results, conv, stability, cheapest]);
  if (key === state.lastKey) return;
  state.lastKey = key;
  state.results = results.results;
  state.convergence = conv.convergence;
  // Every set of points that differ only in dx and CFL (the sweep-wide `orders`
  // is the one entry when there is one).
  state.orders = conv.orders_by_group && conv.orders_by_group.length ? conv.orders_by_group : conv.orders;
  state.stability = stability;
  renderResults();
  renderConvergence(state.convergence, state.results, state.sweepId, state.orders);
  renderOrderPlots(state.convergence);
  renderCfl();
  renderPareto();
  renderStability(state.stability);
  renderCheapest(cheapest);
  renderJobSelect();
  renderDispersion(state.results, state.sweepId, (id) => id === state.sweepId, state.sweep.spec);
}

function paramKeys(rows) {
  const keys = [];
  for (const r of rows) for (const k of Object.keys(r.params || {})) if (!keys.includes(k)) keys.push(k);
  return keys;
}
// reused_from: the job a reused row's result (and wall time) was copied from;
// reason: why a diverged or failed row has no errors.
const COLS = ["status", "l_error", "m_error", "wall_s", "steps", "steps_done", "particles", "attempt", "reused_from", "reason"];
function cell(r, key) { return key.startsWith("params.") ? (r.params || {})[key.slice(7)] : r[key]; }
function renderResults() {
  const rows = state.results || [];
  const pk = paramKeys(rows).map((k) => "params." + k);
  const cols = ["job_id"].concat(pk, COLS);
  const table = $("results-table");
  const head = el("tr");
  for (const c of cols) {
    const th = el("th", { "data-key": c, text: c.replace("params.", "") });
    if (state.sort.key === c) th.setAttribute("aria-sort", state.sort.dir > 0 ? "ascending" : "descending");
    th.addEventListener("click", () => {
      state.sort = { key: c, dir: state.sort.key === c ? -state.sort.dir : 1 };
      renderResults();
    });
    head.append(th);
  }
  table.tHead.textContent = "";
  table.tHead.append(head);
  const f = state.filter.toLowerCase();
  const shown = rows.filter((r) => !f || cols.map((c) => fmtValue(cell(r, c))).join(" ").toLowerCase().includes(f));
  const { key, dir } = state.sort;
  shown.sort((a, b) => {
    const x = cell(a, key), y = cell(b, key);
    if (x === y) return a.job_id - b.job_id;
    if (x === null || x === undefined) return 1;
    if (y === null || y === undefined) return -1;
    return (typeof x === "number" && typeof y === "number" ? x - y : String(x).localeCompare(String(y))) * dir;
  });
  const tbody = table.tBodies[0];
  tbody.textContent = "";
  for (const r of shown) {
    const tr = el("tr", { "data-job-id": String(r.job_id), "data-attempt": String(r.attempt) });
    for (const c of cols) {
      const v = cell(r, c);
      const td = el("td", { class: typeof v === "number" ? "num" : "", text: c === "status" ? v : fmt(v) });
      if (c === "status") td.className = "st-" + v;
      tr.append(td);
    }
    tr.addEventListener("click", () => { state.jobId = r.job_id; $("job-select").value = String(r.job_id); renderFields(); });
    tbody.append(tr);
  }
}

// A job as `?fields=compact` sends it, with each snapshot's positions that the
// server left out (those of the first snapshot that has them) put back.
function withPositions(job) {
  const report = job && job.result && job.result.report;
  if (!report || report.fields_form !== "compact" || !report.snapshots) return job;
  const first = report.snapshots.find((s) => s.x);
  if (!first) return job;
  for (const s of report.snapshots) {
    if (s.p && !s.x) for (const a of ["x", "y", "z"]) if (first[a]) s[a] = first[a];
  }
  return job;
}

const done = (r) => r.l_error !== null && r.l_error !== undefined;
function renderCfl() {
  const rows = (state.results || []).filter(done);
  const byDx = new Map();
  for (const r of rows) {
    const dx = (r.params || {}).dx;
    if (dx === undefined) continue;
    if (!byDx.has(dx)) byDx.set(dx, new Set());
    byDx.get(dx).add((r.params || {}).cfl);
  }
  const dxs = [...byDx.keys()].filter((dx) => byDx.get(dx).size > 1).sort((a, b) => a - b);
  const select = $("cfl-dx");
  const prev = select.value;
  select.textContent = "";
  for (const dx of dxs) select.append(el("option", { value: String(dx), text: String(dx) }));
  if (dxs.map(String).includes(prev)) select.value = prev;
  select.disabled = !dxs.length;
  const dx = Number(select.value);
  const groups = new Map();
  for (const r of rows) {
    if (!dxs.length || r.params.dx !== dx) continue;
    const rest = Object.assign({}, r.params); delete rest.dx; delete rest.cfl;
    const label = groupLabel(rest);
    if (!groups.has(label)) groups.set(label, []);
    groups.get(label).push(r);
  }
  const labels = [...groups.keys()];
  for (const [metric, suffix] of [["l_error", "l"], ["m_error", "m"]]) {
    const [xs, values] = align(labels.map((l) => groups.get(l).map((r) => [r.params.cfl, r[metric]])));
    const series = labels.map((label, i) => ({ label, stroke: COLORS[i % COLORS.length], values: values[i], attrs: { kind: "group", group: label, metric } }));
    chart("plot-cfl-" + suffix, { xlog: false, ylog: true, xlabel: "CFL", ylabel: metric, xs, series,
      empty: "needs several CFL values at one dx (the paper's Figure 5)" });
  }
}

function renderPareto() {
  const rows = (state.results || []).filter((r) => done(r) && r.wall_s > 0 && r.l_error > 0);
  // Pareto front: no other point is both at least as accurate and at least as fast.
  const sorted = rows.slice().sort((a, b) => a.l_error - b.l_error || a.wall_s - b.wall_s);
  const front = [];
  let best = Infinity;
  for (const r of sorted) if (r.wall_s < best) { front.push(r); best = r.wall_s; }
  const onFront = new Set(front.map((r) => r.job_id));
  const [xs, values] = align([rows.filter((r) => !onFront.has(r.job_id)), front].map((rs) => rs.map((r) => [r.l_error, r.wall_s])));
  chart("plot-pareto", {
    xlog: true, ylog: true, xlabel: "l_error", ylabel: "wall time (s)", xs, empty: "no finished points yet",
    series: [
      { label: "dominated points", stroke: "#98a2b3", line: false, pointSize: 6, values: values[0], attrs: { kind: "dominated" } },
      { label: `Pareto front (${front.length} points)`, stroke: "#d64545", width: 2.5, pointSize: 8, values: values[1], attrs: { kind: "front", front: String(front.length) } },
    ],
  });
}

function renderJobSelect() {
  const select = $("job-select");
  const rows = (state.results || []).filter(done);
  const prev = state.jobId;
  select.textContent = "";
  for (const r of rows) select.append(el("option", { value: String(r.job_id), text: `${r.job_id}: ${groupLabel(r.params)}` }));
  if (!rows.length) { state.jobId = null; state.fieldsKey = ""; renderMap(null); chart("plot-fields", { xs: [], series: [], empty: "no finished job yet" }); return; }
  state.jobId = rows.some((r) => r.job_id === prev) ? prev : rows[0].job_id;
  select.value = String(state.jobId);
  renderFields();
}
async function renderFields() {
  const id = state.jobId;
  if (id === null) return;
  const row = (state.results || []).find((r) => r.job_id === id);
  const key = row ? `${id}:${row.attempt}:${row.status}` : "";
  if (key && key === state.fieldsKey) return;
  let job;
  // Positions once (`?fields=compact`), given back to every snapshot here.
  try { job = withPositions(await api(`/v1/jobs/${id}?fields=compact`)); } catch (e) { $("conn").textContent = "error: " + e.message; return; }
  if (id !== state.jobId) return;
  state.fieldsKey = key;
  const report = job.result && job.result.report;
  renderReceivers(report, id);
  // A 2D report's fields are particles row by row, not a line: maps instead.
  if (renderMap(job)) {
    const g = report.grid;
    const what = (report.snapshots || []).some((s) => s.p) ? "its fields are drawn as maps below" : "its report has no fields (submit the sweep with output.fields)";
    const size = g.nz ? `3D run (${g.nx} × ${g.ny} × ${g.nz} particles)` : `2D run (${g.nx} × ${g.ny} particles)`;
    chart("plot-fields", { xs: [], series: [], empty: `job ${id} is a ${size}: ${what}` });
    return;
  }
  const snaps = ((report && report.snapshots) || []).filter((s) => s.x && s.p);
  if (!snaps.length) {
    chart("plot-fields", { xs: [], series: [], empty: "this job's report has no fields: submit the sweep with output.fields (the checkbox) to store x, p and the exact p per snapshot" });
    return;
  }
  const lists = [], meta = [];
  snaps.forEach((s, i) => {
    // At most about 2000 points a line: a canvas column holds one anyway.
    const step = Math.max(1, Math.ceil(s.x.length / 2000));
    const pick = (arr) => s.x.map((x, j) => [x, arr[j]]).filter((_, j) => j % step === 0);
    lists.push(pick(s.p)); meta.push({ t: s.t, kind: "p", color: COLORS[i % COLORS.length] });
    if (s.p_exact) { lists.push(pick(s.p_exact)); meta.push({ t: s.t, kind: "exact", color: "#111" }); }
  });
  const [xs, values] = align(lists);
  const series = meta.map((m, i) => ({
    label: `${m.kind === "p" ? "p" : "exact"} at t=${fmt(m.t)} s`, stroke: m.kind === "p" ? m.color : "#1d2330",
    width: m.kind === "p" ? 1.5 : 1, dash: m.kind === "p" ? undefined : [4, 3], points: false, values: values[i],
    attrs: { kind: m.kind, snapshot: String(m.t) },
  }));
  chart("plot-fields", { xlog: false, ylog: false, xlabel: "x (m)", ylabel: "p (Pa)", xs, series });
}

async function action(path, body, what) {
  const status = $("action-status");
  status.className = "status-line";
  try {
    const r = await post(path, body);
    status.textContent = what(r);
    state.lastKey = "";
    await refreshNow();
  } catch (e) {
    status.className = "status-line error";
    status.textContent = e.message;
  }
}

export function initSweep(refresh) {
  refreshNow = refresh;
  initConvergence();
  initOrderPlots();
  initMap();
  $("results-filter").addEventListener("input", (e) => { state.filter = e.target.value; renderResults(); });
  $("cfl-dx").addEventListener("change", renderCfl);
  $("job-select").addEventListener("change", (e) => { state.jobId = Number(e.target.value); renderFields(); });
  $("rerun-failed").addEventListener("click", () => action(`/v1/sweeps/${state.sweepId}/rerun`, { select: "failed" }, (r) => `${r.queued} failed jobs queued again`));
  $("rerun-diverged").addEventListener("click", () => action(`/v1/sweeps/${state.sweepId}/rerun`, { select: "diverged" }, (r) => `${r.queued} diverged jobs queued again`));
  $("rerun-all").addEventListener("click", () => action(`/v1/sweeps/${state.sweepId}/rerun`, { select: "all" }, (r) => `${r.queued} jobs queued again`));
  $("cancel-sweep").addEventListener("click", () => action(`/v1/sweeps/${state.sweepId}/cancel`, {}, (r) => `${r.cancelled} jobs cancelled, ${r.running || 0} running asked to stop (they may still finish)`));
}
