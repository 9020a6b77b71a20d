// The cspm-sweep convergence dashboard: plain JS over the /v1 API; the plots are
// drawn by uPlot (the global `uPlot`, /assets/vendor/uPlot.iife.min.js, vendored).
// Routes: #/ (sweeps list and submit form), #/sweep/ID (one sweep).
// window.cspmDashboard.plots maps each plot's container id to its uPlot instance
// (tests/browser reads the series from it).
"use strict";
(function () {
  // While something runs; a finished sweep (or a list of finished ones) is polled
  // more slowly, so a rerun started elsewhere still shows up.
  const POLL_MS = 1500;
  const IDLE_POLL_MS = 6000;
  const COLORS = ["#2f6fd6", "#d64545", "#2e9d5b", "#d69a2f", "#7b4fc9", "#1c9aa8", "#c4479a", "#6b7280"];
  const REF_COLOR = "#98a2b3";
  const $ = (id) => document.getElementById(id);
  const state = {
    sweepId: null, sweep: null, results: null, convergence: null, stability: null,
    sort: { key: "job_id", dir: 1 }, filter: "", lastKey: "", jobId: null, listIdle: false,
  };

  // ---------- HTTP ----------
  async function api(path, opts) {
    const r = await fetch(path, opts);
    const text = await r.text();
    let body = null;
    try { body = text ? JSON.parse(text) : null; } catch (_) { body = null; }
    if (!r.ok) {
      const e = body && body.error;
      const err = new Error(e ? (e.field ? e.field + ": " : "") + e.message : "HTTP " + r.status);
      err.status = r.status;
      throw err;
    }
    return body;
  }
  const post = (path, body) => api(path, { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(body || {}) });

  // ---------- formatting ----------
  // A whole number (a count, an id, a step number, an exact 0) exactly as it is:
  // 10001 particles are 10001, not 10000. Any other number to `sig` significant
  // figures (4 unless told), in exponent form below 1e-3 and from 1e5 up. Integers
  // beyond 2^53 are not counts (a double cannot hold every one): those are numbers.
  function fmt(v, sig) {
    if (v === null || v === undefined) return "";
    if (typeof v !== "number") return String(v);
    if (!isFinite(v)) return String(v);
    if (Number.isSafeInteger(v)) return String(v);
    const n = sig || 4;
    if (Math.abs(v) < 1e-3 || Math.abs(v) >= 1e5) return v.toExponential(n - 1);
    return String(Number(v.toPrecision(n)));
  }
  // Axis ticks: short (5e-4, 0.02, 150); a whole tick below 1e5 whole (10250, not 10300).
  function fmtTick(v) {
    if (v === null || v === undefined || !isFinite(v)) return "";
    if (Number.isSafeInteger(v) && Math.abs(v) < 1e5) return String(v);
    if (v !== 0 && (Math.abs(v) < 1e-3 || Math.abs(v) >= 1e5)) return v.toExponential().replace(/\.?0+e/, "e").replace("e+", "e");
    return String(Number(v.toPrecision(3)));
  }
  const fmtRate = (r) => (r === null || r === undefined || !isFinite(r) ? "n/a" : r.toFixed(2));
  function groupLabel(group) {
    const keys = Object.keys(group || {}).sort();
    if (!keys.length) return "all points";
    return keys.map((k) => k + "=" + fmtValue(group[k])).join(", ");
  }
  const fmtValue = (v) => (typeof v === "object" && v !== null ? JSON.stringify(v) : String(v));
  function el(tag, attrs, children) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === "text") e.textContent = v; else if (k === "class") e.className = v; else e.setAttribute(k, v);
    }
    for (const c of children || []) e.append(c);
    return e;
  }
  function countsNode(counts) {
    const span = el("span", { class: "counts" });
    for (const k of ["succeeded", "diverged", "failed", "running", "queued", "cancelled"]) {
      if (counts[k]) span.append(el("span", { class: "st-" + k, "data-status": k, "data-count": String(counts[k]), text: counts[k] + " " + k }));
    }
    return span;
  }
  function progressNode(s) {
    const pct = Math.round(100 * Math.max(0, Math.min(1, s.progress)));
    const bar = el("div", { class: "bar" });
    bar.style.width = pct + "%";
    return el("div", { class: "progress" + (s.finished ? " done" : ""), role: "progressbar", "aria-valuemin": "0", "aria-valuemax": "100", "aria-valuenow": String(pct), "data-finished": String(s.finished) },
      [bar, el("span", { class: "label", text: pct + "%" + (s.finished ? " done" : "") })]);
  }

  // ---------- plots (uPlot) ----------
  const plots = new Map();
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
  //                    width, dash, points, line, auto, attrs }],
  //         bands: [[upper series index, lower series index, fill]] (0-based in series) }
  // Each legend row carries its series' attrs as data-* attributes.
  function chart(id, spec) {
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
      bands: (spec.bands || []).map(([hi, lo, fill]) => ({ series: [hi + 1, lo + 1], fill })),
      legend: { live: true },
      cursor: { focus: { prox: 16 } },
      focus: { alpha: 0.35 },
    });
    const u = new uPlot(opts, [xs].concat(columns), container);
    const rows = u.root.querySelectorAll(".u-legend tr.u-series");
    const first = rows.length - spec.series.length; // the x row, when the legend is live
    spec.series.forEach((s, i) => {
      const row = rows[first + i];
      if (!row) return;
      for (const [k, v] of Object.entries(s.attrs || {})) row.setAttribute("data-" + k, v);
    });
    plots.set(id, u);
    resizer.observe(container);
    return u;
  }
  // One sorted x array for series whose points have their own x: [xs, valuesOf(series)].
  function align(pointLists) {
    const xs = [...new Set(pointLists.flatMap((pts) => pts.map((p) => p[0])))].sort((a, b) => a - b);
    const at = new Map(xs.map((x, i) => [x, i]));
    const values = pointLists.map((pts) => {
      const col = new Array(xs.length).fill(null);
      for (const [x, y] of pts) col[at.get(x)] = y === undefined ? null : y;
      return col;
    });
    return [xs, values];
  }

  // ---------- sweeps list ----------
  async function refreshList() {
    const body = await api("/v1/sweeps?limit=50");
    const tbody = $("sweep-list").tBodies[0];
    tbody.textContent = "";
    for (const s of body.sweeps) {
      const tr = el("tr", { class: "sweep-row", "data-sweep-id": String(s.id) }, [
        el("td", { text: String(s.id) }),
        el("td", {}, [el("a", { href: "#/sweep/" + s.id, class: "sweep-link", text: s.name || "(unnamed)" })]),
        el("td", { text: new Date(s.created_at).toLocaleString() }),
        el("td", {}, [countsNode(s.counts)]),
        el("td", {}, [progressNode(s)]),
      ]);
      tr.addEventListener("click", (ev) => { if (ev.target.tagName !== "A") location.hash = "#/sweep/" + s.id; });
      tbody.append(tr);
    }
    $("sweep-list-empty").hidden = body.sweeps.length > 0;
    state.listIdle = body.sweeps.every((s) => s.finished);
  }

  function parseList(text, numeric, field) {
    const items = text.split(",").map((s) => s.trim()).filter((s) => s.length);
    if (!items.length) throw new Error(field + ": give at least one value");
    if (!numeric) return items;
    return items.map((s) => { const v = Number(s); if (!isFinite(v)) throw new Error(field + ": `" + s + "` is not a number"); return v; });
  }
  async function submit(ev) {
    ev.preventDefault();
    const status = $("submit-status");
    status.className = "status-line";
    try {
      const body = {
        case: $("f-case").value,
        grid: { dx: parseList($("f-dx").value, true, "dx"), cfl: parseList($("f-cfl").value, true, "cfl"), method: parseList($("f-method").value, false, "method") },
      };
      const name = $("f-name").value.trim();
      if (name) body.name = name;
      const scene = {};
      const tEnd = $("f-t-end").value.trim();
      if (tEnd) {
        const v = Number(tEnd);
        if (!isFinite(v)) throw new Error("t_end: `" + tEnd + "` is not a number");
        scene.numerics = { t_end: v };
      }
      if ($("f-fields").checked) scene.output = { fields: true };
      if (Object.keys(scene).length) body.scene = scene;
      $("f-submit").disabled = true;
      const created = await post("/v1/sweeps", body);
      status.textContent = `sweep ${created.id}: ${created.jobs} jobs (${created.reused} reused)`;
      status.dataset.sweepId = String(created.id);
      location.hash = "#/sweep/" + created.id;
    } catch (e) {
      status.className = "status-line error";
      status.textContent = e.message;
    } finally {
      $("f-submit").disabled = false;
    }
  }

  // ---------- one sweep ----------
  async function refreshSweep() {
    const id = state.sweepId;
    // Status first: once it says finished, the results read after it are complete.
    const sweep = await api(`/v1/sweeps/${id}`);
    const [results, conv, stability] = await Promise.all([api(`/v1/sweeps/${id}/results`), api(`/v1/sweeps/${id}/convergence`), api(`/v1/sweeps/${id}/stability`)]);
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
    const key = JSON.stringify([results, conv, stability]);
    if (key === state.lastKey) return;
    state.lastKey = key;
    state.results = results.results;
    state.convergence = conv.convergence;
    state.stability = stability;
    renderResults();
    renderConvergence();
    renderCfl();
    renderPareto();
    renderStability();
    renderJobSelect();
  }

  function paramKeys(rows) {
    const keys = [];
    for (const r of rows) for (const k of Object.keys(r.params || {})) if (!keys.includes(k)) keys.push(k);
    return keys;
  }
  const COLS = ["status", "l_error", "m_error", "wall_s", "steps", "particles", "attempt"];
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

  function renderConvergence() {
    const groups = (state.convergence || []).filter((g) => g.points.length);
    for (const [metric, rateKey, suffix] of [["l_error", "rate_l", "l"], ["m_error", "rate_m", "m"]]) {
      const [xs, values] = align(groups.map((g) => g.points.map((p) => [p.dx, p[metric]])));
      const series = groups.map((g, i) => {
        const label = groupLabel(g.group);
        const r = g[rateKey];
        // The observed order against dx with its 95 % interval (null below three
        // points), then eq. 42's rates against particles; a group whose finest points
        // are not in the asymptotic range says so.
        const o = g["order_" + suffix];
        const ci = o && o.ci95 ? ` [${fmtRate(o.ci95[0])}, ${fmtRate(o.ci95[1])}]` : "";
        const order = o ? `order ${fmtRate(o.fit)}${ci}; ` : "";
        const off = g.asymptotic && g.asymptotic.in_range === false ? " (not in the asymptotic range)" : "";
        return {
          label: `${label}: ${order}rate fit ${fmtRate(r && r.fit)}, eq.42 ${fmtRate(r && r.endpoints)}${off}`,
          stroke: COLORS[i % COLORS.length], values: values[i],
          attrs: { kind: "group", group: label, metric, points: String(g.points.length), "rate-fit": r ? String(r.fit) : "", "rate-eq42": r ? String(r.endpoints) : "",
            order: o ? String(o.fit) : "", "order-lo": o && o.ci95 ? String(o.ci95[0]) : "", "order-hi": o && o.ci95 ? String(o.ci95[1]) : "",
            asymptotic: g.asymptotic ? String(g.asymptotic.in_range) : "" },
        };
      });
      const anchor = groups.find((g) => g.points.length > 1 && g.points.every((p) => p[metric] > 0));
      if (anchor) {
        // Slope 2 through 0.6 times the geometric middle of the first group's points
        // (below it, so it does not hide a line of slope 2), over that group's dx.
        const dxs = anchor.points.map((p) => p.dx), es = anchor.points.map((p) => p[metric]);
        const gx = Math.exp(dxs.reduce((a, v) => a + Math.log(v), 0) / dxs.length);
        const gy = 0.6 * Math.exp(es.reduce((a, v) => a + Math.log(v), 0) / es.length);
        const lo = Math.min(...dxs), hi = Math.max(...dxs);
        series.push({
          label: "reference slope 2", stroke: REF_COLOR, width: 1.5, dash: [6, 4], points: false, auto: false,
          values: xs.map((x) => (x >= lo && x <= hi ? gy * Math.pow(x / gx, 2) : null)), attrs: { kind: "ref", ref: "slope-2" },
        });
      }
      chart("plot-convergence-" + suffix, { xlog: true, ylog: true, xlabel: "dx (m)", ylabel: metric, xs, series, empty: "no finished points yet" });
    }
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

  // The stability map as lines of [dx, largest stable CFL, smallest unstable CFL],
  // from GET /v1/sweeps/{id}/stability.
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
  function renderStability() {
    const map = state.stability && stabilityFromEndpoint(state.stability);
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
      bands.push([2 * i + 1, 2 * i, color + "22"]);
    });
    chart("plot-stability", { xlog: true, ylog: false, xlabel: "dx (m)", ylabel: "CFL", xs, series, bands });
  }

  function renderJobSelect() {
    const select = $("job-select");
    const rows = (state.results || []).filter(done);
    const prev = state.jobId;
    select.textContent = "";
    for (const r of rows) select.append(el("option", { value: String(r.job_id), text: `${r.job_id}: ${groupLabel(r.params)}` }));
    if (!rows.length) { state.jobId = null; chart("plot-fields", { xs: [], series: [], empty: "no finished job yet" }); return; }
    state.jobId = rows.some((r) => r.job_id === prev) ? prev : rows[0].job_id;
    select.value = String(state.jobId);
    renderFields();
  }
  async function renderFields() {
    const id = state.jobId;
    if (id === null) return;
    let job;
    try { job = await api(`/v1/jobs/${id}`); } catch (e) { $("conn").textContent = "error: " + e.message; return; }
    if (id !== state.jobId) return;
    const report = job.result && job.result.report;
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
      await tick();
    } catch (e) {
      status.className = "status-line error";
      status.textContent = e.message;
    }
  }

  // ---------- routing and polling ----------
  function route() {
    const m = location.hash.match(/^#\/sweep\/(\d+)/);
    state.sweepId = m ? Number(m[1]) : null;
    state.lastKey = "";
    state.sweep = null;
    // Nothing of the previous sweep stays on screen (nor its data-finished flag).
    $("sweep-status").textContent = "";
    delete $("sweep-status").dataset.finished;
    $("sweep-title").textContent = state.sweepId === null ? "" : `#${state.sweepId}`;
    $("home").hidden = state.sweepId !== null;
    $("sweep-view").hidden = state.sweepId === null;
    if (state.sweepId !== null) {
      $("csv-link").href = `/v1/sweeps/${state.sweepId}/results?format=csv`;
      $("csv-link").setAttribute("download", `sweep-${state.sweepId}.csv`);
      $("action-status").textContent = "";
    }
    schedule(0);
  }
  async function refresh() {
    try {
      if (state.sweepId === null) await refreshList(); else await refreshSweep();
      $("conn").textContent = "updated " + new Date().toLocaleTimeString();
    } catch (e) {
      $("conn").textContent = "error: " + e.message;
    }
  }
  // One refresh at a time, in order (polls, actions and route changes queue up).
  let queue = Promise.resolve();
  function tick() { queue = queue.then(refresh); return queue; }
  function idle() {
    if (state.sweepId === null) return state.listIdle;
    return !!(state.sweep && state.sweep.id === state.sweepId && state.sweep.finished);
  }
  let timer = null, generation = 0;
  function schedule(ms) {
    clearTimeout(timer);
    // A later schedule (a route change) supersedes a poll already under way.
    const mine = ++generation;
    timer = setTimeout(async () => { await tick(); if (mine === generation) schedule(idle() ? IDLE_POLL_MS : POLL_MS); }, ms);
  }

  $("submit-form").addEventListener("submit", submit);
  $("results-filter").addEventListener("input", (e) => { state.filter = e.target.value; renderResults(); });
  $("cfl-dx").addEventListener("change", renderCfl);
  $("job-select").addEventListener("change", (e) => { state.jobId = Number(e.target.value); renderFields(); });
  $("rerun-failed").addEventListener("click", () => action(`/v1/sweeps/${state.sweepId}/rerun`, { select: "failed" }, (r) => `${r.queued} failed jobs queued again`));
  $("rerun-diverged").addEventListener("click", () => action(`/v1/sweeps/${state.sweepId}/rerun`, { select: "diverged" }, (r) => `${r.queued} diverged jobs queued again`));
  $("rerun-all").addEventListener("click", () => action(`/v1/sweeps/${state.sweepId}/rerun`, { select: "all" }, (r) => `${r.queued} jobs queued again`));
  $("cancel-sweep").addEventListener("click", () => action(`/v1/sweeps/${state.sweepId}/cancel`, {}, (r) => `${r.cancelled} jobs cancelled`));
  window.addEventListener("hashchange", route);
  route();
})();
