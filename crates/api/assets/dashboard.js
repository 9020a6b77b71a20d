// The cspm-sweep convergence dashboard: plain JS over the /v1 API, plots as SVG.
// Routes: #/ (sweeps list and submit form), #/sweep/ID (one sweep).
"use strict";
(function () {
  const POLL_MS = 1500;
  const COLORS = ["#2f6fd6", "#d64545", "#2e9d5b", "#d69a2f", "#7b4fc9", "#1c9aa8", "#c4479a", "#6b7280"];
  const SVGNS = "http://www.w3.org/2000/svg"; // the SVG namespace name; nothing is fetched
  const $ = (id) => document.getElementById(id);
  const state = { sweepId: null, sweep: null, results: null, convergence: null, sort: { key: "job_id", dir: 1 }, filter: "", lastKey: "", jobId: null };

  // ---------- HTTP ----------
  async function api(path, opts) {
    const r = await fetch(path, opts);
    const text = await r.text();
    let body = null;
    try { body = text ? JSON.parse(text) : null; } catch (_) { body = null; }
    if (!r.ok) {
      const e = body && body.error;
      throw new Error(e ? (e.field ? e.field + ": " : "") + e.message : "HTTP " + r.status);
    }
    return body;
  }
  const post = (path, body) => api(path, { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(body || {}) });

  // ---------- formatting ----------
  function fmt(v, digits) {
    if (v === null || v === undefined) return "";
    if (typeof v !== "number") return String(v);
    if (!isFinite(v)) return String(v);
    if (digits !== undefined) return v.toFixed(digits);
    if (v !== 0 && (Math.abs(v) < 1e-3 || Math.abs(v) >= 1e5)) return v.toExponential(3);
    return String(Number(v.toPrecision(4)));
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
      if (counts[k]) span.append(el("span", { class: "st-" + k, "data-status": k, text: counts[k] + " " + k }));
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

  // ---------- SVG plots ----------
  function svg(tag, attrs) {
    const e = document.createElementNS(SVGNS, tag);
    for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
    return e;
  }
  function niceTicks(lo, hi, n) {
    const span = hi - lo || 1;
    const step0 = span / n;
    const mag = Math.pow(10, Math.floor(Math.log10(step0)));
    const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => span / s <= n) || 10 * mag;
    const out = [];
    for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Number(v.toPrecision(12)));
    return out;
  }
  function logTicks(lo, hi) {
    const out = [];
    const decades = Math.log10(hi) - Math.log10(lo);
    const mult = decades < 1.2 ? [1, 2, 3, 5, 7] : decades < 3 ? [1, 2, 5] : [1];
    for (let e = Math.floor(Math.log10(lo)); e <= Math.ceil(Math.log10(hi)); e++) {
      for (const m of mult) { const v = m * Math.pow(10, e); if (v >= lo * 0.999 && v <= hi * 1.001) out.push(v); }
    }
    return out;
  }
  function extent(vals, log) {
    let v = vals.filter((x) => isFinite(x) && (!log || x > 0));
    if (!v.length) return null;
    let lo = Math.min(...v), hi = Math.max(...v);
    if (log) {
      if (lo === hi) { lo /= 2; hi *= 2; }
      const pad = Math.pow(hi / lo, 0.06);
      return [lo / pad, hi * pad];
    }
    if (lo === hi) { lo -= Math.abs(lo) * 0.5 || 1; hi += Math.abs(hi) * 0.5 || 1; }
    const pad = (hi - lo) * 0.05;
    return [lo - pad, hi + pad];
  }
  // opts: {xlog, ylog, xlabel, ylabel, series: [{label, color, points: [[x,y]], cls, dash, markers, line, attrs, legend}], refs: [...same], legendEl}
  function plot(container, opts) {
    container.textContent = "";
    const all = opts.series.concat(opts.refs || []).filter((s) => !s.noExtent);
    const xs = extent(all.flatMap((s) => s.points.map((p) => p[0])), opts.xlog);
    const ys = extent(all.flatMap((s) => s.points.map((p) => p[1])), opts.ylog);
    if (!xs || !ys) { container.append(el("div", { class: "empty", text: opts.empty || "no data" })); if (opts.legendEl) opts.legendEl.textContent = ""; return; }
    const W = 480, H = 300, L = 58, R = 12, T = 10, B = 40;
    const tx = opts.xlog ? Math.log10 : (v) => v, ty = opts.ylog ? Math.log10 : (v) => v;
    const X = (v) => L + (tx(v) - tx(xs[0])) / (tx(xs[1]) - tx(xs[0])) * (W - L - R);
    const Y = (v) => H - B - (ty(v) - ty(ys[0])) / (ty(ys[1]) - ty(ys[0])) * (H - T - B);
    const root = svg("svg", { viewBox: `0 0 ${W} ${H}`, role: "img", "aria-label": opts.aria || "" });
    const grid = svg("g", { class: "grid" }), axis = svg("g", { class: "axis" });
    const xt = opts.xlog ? logTicks(xs[0], xs[1]) : niceTicks(xs[0], xs[1], 6);
    const yt = opts.ylog ? logTicks(ys[0], ys[1]) : niceTicks(ys[0], ys[1], 6);
    for (const v of xt) {
      grid.append(svg("line", { x1: X(v), x2: X(v), y1: T, y2: H - B }));
      const t = svg("text", { x: X(v), y: H - B + 14, "text-anchor": "middle" }); t.textContent = fmt(v); axis.append(t);
    }
    for (const v of yt) {
      grid.append(svg("line", { x1: L, x2: W - R, y1: Y(v), y2: Y(v) }));
      const t = svg("text", { x: L - 5, y: Y(v) + 4, "text-anchor": "end" }); t.textContent = fmt(v); axis.append(t);
    }
    axis.append(svg("path", { d: `M${L},${T}V${H - B}H${W - R}`, fill: "none" }));
    const xl = svg("text", { x: (L + W - R) / 2, y: H - 6, "text-anchor": "middle" }); xl.textContent = opts.xlabel; axis.append(xl);
    const yl = svg("text", { x: 12, y: (T + H - B) / 2, "text-anchor": "middle", transform: `rotate(-90 12 ${(T + H - B) / 2})` }); yl.textContent = opts.ylabel; axis.append(yl);
    root.append(grid, axis);
    const clip = svg("clipPath", { id: container.id + "-clip" });
    clip.append(svg("rect", { x: L, y: T, width: W - L - R, height: H - T - B }));
    root.append(clip);
    const body = svg("g", { "clip-path": `url(#${container.id}-clip)` });
    for (const s of (opts.refs || []).concat(opts.series)) {
      const pts = s.points.filter((p) => isFinite(p[0]) && isFinite(p[1]) && (!opts.xlog || p[0] > 0) && (!opts.ylog || p[1] > 0));
      const g = svg("g", Object.assign({ class: "series" }, s.attrs || {}));
      if (s.line !== false && pts.length > 1) {
        const d = pts.map((p, i) => (i ? "L" : "M") + X(p[0]).toFixed(1) + "," + Y(p[1]).toFixed(1)).join("");
        const path = svg("path", Object.assign({ d, class: s.cls || "series-line" }, s.attrs || {}));
        if (s.color) path.setAttribute("stroke", s.color);
        if (s.dash) path.setAttribute("stroke-dasharray", s.dash);
        g.append(path);
      }
      if (s.markers !== false && pts.length <= 200) {
        for (const p of pts) {
          const c = svg("circle", { cx: X(p[0]).toFixed(1), cy: Y(p[1]).toFixed(1), r: s.r || 3.5, fill: s.fill || s.color || "#333", class: s.markerCls || "marker" });
          if (s.markerCls && s.color) c.setAttribute("stroke", "none");
          if (p[2]) { const title = svg("title"); title.textContent = p[2]; c.append(title); }
          g.append(c);
        }
      }
      body.append(g);
    }
    root.append(body);
    container.append(root);
    if (opts.legendEl) {
      opts.legendEl.textContent = "";
      for (const s of opts.series.concat(opts.refs || [])) {
        if (s.legend === false) continue;
        const sw = el("span", { class: "swatch" }); sw.style.background = s.color || "#98a2b3";
        const li = el("li", s.legendAttrs || {}, [sw, el("span", { class: "legend-text", text: s.legend || s.label })]);
        opts.legendEl.append(li);
      }
    }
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
      if ($("f-fields").checked) body.scene = { output: { fields: true } };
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
    // Status first: once it says finished, the results read after it are complete
    // (polling stops then).
    const sweep = await api(`/v1/sweeps/${id}`);
    const [results, conv] = await Promise.all([api(`/v1/sweeps/${id}/results`), api(`/v1/sweeps/${id}/convergence`)]);
    if (id !== state.sweepId) return;
    state.sweep = sweep;
    $("sweep-title").textContent = `#${sweep.id} ${sweep.name}`;
    const st = $("sweep-status");
    st.textContent = "";
    st.append(progressNode(sweep), countsNode(sweep.counts), el("span", { class: "muted", text: `${sweep.total} jobs, created ${new Date(sweep.created_at).toLocaleString()}` }));
    st.dataset.finished = String(sweep.finished);
    $("cancel-sweep").disabled = sweep.finished;
    $("rerun-failed").disabled = !sweep.counts.failed;
    $("rerun-diverged").disabled = !sweep.counts.diverged;
    const key = JSON.stringify([results, conv]);
    if (key === state.lastKey) return;
    state.lastKey = key;
    state.results = results.results;
    state.convergence = conv.convergence;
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
      const tr = el("tr", { "data-job-id": String(r.job_id) });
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
      const series = groups.map((g, i) => {
        const label = groupLabel(g.group);
        const r = g[rateKey];
        return {
          label, color: COLORS[i % COLORS.length],
          points: g.points.map((p) => [p.dx, p[metric], `${label}: dx ${p.dx}, ${metric} ${fmt(p[metric])}`]),
          attrs: { "data-group": label, "data-metric": metric },
          legend: `${label}: fit ${fmtRate(r && r.fit)}, eq.42 ${fmtRate(r && r.endpoints)}`,
          legendAttrs: { "data-group": label, "data-rate-fit": r ? String(r.fit) : "", "data-rate-eq42": r ? String(r.endpoints) : "" },
        };
      });
      const refs = [];
      const anchor = groups.find((g) => g.points.length > 1 && g.points.every((p) => p[metric] > 0));
      if (anchor) {
        // slope 2 below the geometric middle of the first group's points (a factor 0.6,
        // so it does not hide a line of slope 2)
        const dxs = anchor.points.map((p) => p.dx), es = anchor.points.map((p) => p[metric]);
        const gx = Math.exp(dxs.reduce((a, v) => a + Math.log(v), 0) / dxs.length);
        const gy = 0.6 * Math.exp(es.reduce((a, v) => a + Math.log(v), 0) / es.length);
        const lo = Math.min(...dxs), hi = Math.max(...dxs);
        refs.push({ label: "slope 2", cls: "ref-line", markers: false, noExtent: true, legend: "reference slope 2",
          points: [[lo, gy * Math.pow(lo / gx, 2)], [hi, gy * Math.pow(hi / gx, 2)]], attrs: { "data-ref": "slope-2" } });
      }
      plot($("plot-convergence-" + suffix), {
        xlog: true, ylog: true, xlabel: "dx (m)", ylabel: metric, series, refs, legendEl: $("legend-convergence-" + suffix),
        empty: "no finished points yet", aria: "convergence of " + metric,
      });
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
    const dx = Number(select.value);
    const groups = new Map();
    for (const r of rows) {
      if (!dxs.length || r.params.dx !== dx) continue;
      const rest = Object.assign({}, r.params); delete rest.dx; delete rest.cfl;
      const label = groupLabel(rest);
      if (!groups.has(label)) groups.set(label, []);
      groups.get(label).push([r.params.cfl, r.l_error, `${label}: cfl ${r.params.cfl}, l_error ${fmt(r.l_error)}`]);
    }
    const series = [...groups.entries()].map(([label, pts], i) => ({
      label, color: COLORS[i % COLORS.length], points: pts.sort((a, b) => a[0] - b[0]), attrs: { "data-group": label },
    }));
    plot($("plot-cfl"), { xlog: false, ylog: true, xlabel: "CFL", ylabel: "l_error", series, legendEl: $("legend-cfl"),
      empty: "needs several CFL values at one dx (the paper's Figure 5)" });
  }

  function renderPareto() {
    const rows = (state.results || []).filter((r) => done(r) && r.wall_s > 0 && r.l_error > 0);
    const pts = rows.map((r) => [r.l_error, r.wall_s, `job ${r.job_id} ${groupLabel(r.params)}: l_error ${fmt(r.l_error)}, ${fmt(r.wall_s)} s`, r.job_id]);
    // Pareto front: no other point is both at least as accurate and at least as fast.
    const sorted = pts.slice().sort((a, b) => a[0] - b[0] || a[1] - b[1]);
    const front = [];
    let best = Infinity;
    for (const p of sorted) if (p[1] < best) { front.push(p); best = p[1]; }
    const frontIds = new Set(front.map((p) => p[3]));
    plot($("plot-pareto"), {
      xlog: true, ylog: true, xlabel: "l_error", ylabel: "wall time (s)", legendEl: $("legend-pareto"), empty: "no finished points yet",
      series: [
        { label: "points", color: "#98a2b3", line: false, points: pts.filter((p) => !frontIds.has(p[3])), legend: "dominated points" },
        { label: "Pareto front", color: "#d64545", cls: "pareto-line", markerCls: "pareto", points: front, attrs: { "data-front": String(front.length) }, legend: `Pareto front (${front.length} points)` },
      ],
    });
  }

  function renderStability() {
    const rows = (state.results || []).filter((r) => (r.status === "succeeded" || r.status === "diverged") && r.params && r.params.cfl !== undefined && r.params.dx !== undefined);
    const fig = $("stability-figure");
    const hasMap = rows.some((r) => r.status === "diverged") && new Set(rows.map((r) => r.params.cfl)).size > 1;
    fig.hidden = !hasMap;
    if (!hasMap) return;
    const groups = new Map();
    for (const r of rows) {
      const rest = Object.assign({}, r.params); delete rest.dx; delete rest.cfl;
      const label = groupLabel(rest);
      if (!groups.has(label)) groups.set(label, new Map());
      const m = groups.get(label);
      const cur = m.get(r.params.dx) || { stable: -Infinity };
      if (r.status === "succeeded") cur.stable = Math.max(cur.stable, r.params.cfl);
      m.set(r.params.dx, cur);
    }
    const series = [...groups.entries()].map(([label, m], i) => ({
      label, color: COLORS[i % COLORS.length], attrs: { "data-group": label },
      points: [...m.entries()].filter(([, v]) => isFinite(v.stable)).sort((a, b) => a[0] - b[0]).map(([dx, v]) => [dx, v.stable, `${label}: dx ${dx}, largest stable CFL ${v.stable}`]),
    }));
    plot($("plot-stability"), { xlog: true, ylog: false, xlabel: "dx (m)", ylabel: "largest stable CFL", series, legendEl: $("legend-stability") });
  }

  function renderJobSelect() {
    const select = $("job-select");
    const rows = (state.results || []).filter(done);
    const prev = state.jobId;
    select.textContent = "";
    for (const r of rows) select.append(el("option", { value: String(r.job_id), text: `${r.job_id}: ${groupLabel(r.params)}` }));
    if (!rows.length) { state.jobId = null; plot($("plot-fields"), { series: [], empty: "no finished job yet", legendEl: $("legend-fields") }); return; }
    state.jobId = rows.some((r) => r.job_id === prev) ? prev : rows[0].job_id;
    select.value = String(state.jobId);
    renderFields();
  }
  async function renderFields() {
    const id = state.jobId;
    if (id === null) return;
    const job = await api(`/v1/jobs/${id}`);
    if (id !== state.jobId) return;
    const report = job.result && job.result.report;
    const snaps = ((report && report.snapshots) || []).filter((s) => s.x && s.p);
    if (!snaps.length) {
      plot($("plot-fields"), { series: [], legendEl: $("legend-fields"), empty: "this job's report has no fields: submit the sweep with output.fields (the checkbox) to store x, p and the exact p per snapshot" });
      return;
    }
    const series = [];
    snaps.forEach((s, i) => {
      const color = COLORS[i % COLORS.length];
      const step = Math.max(1, Math.ceil(s.x.length / 2000));
      const pick = (arr) => s.x.filter((_, j) => j % step === 0).map((x, j) => [x, arr[j * step]]);
      series.push({ label: `p at t=${s.t}`, color, markers: false, points: pick(s.p), attrs: { "data-snapshot": String(s.t), "data-kind": "p" } });
      if (s.p_exact) series.push({ label: `exact at t=${s.t}`, color: "#111", dash: "4 3", markers: false, points: pick(s.p_exact), attrs: { "data-snapshot": String(s.t), "data-kind": "exact" }, legend: i === 0 ? "exact solution (dashed)" : false });
    });
    plot($("plot-fields"), { xlog: false, ylog: false, xlabel: "x (m)", ylabel: "p (Pa)", series, legendEl: $("legend-fields") });
  }

  async function action(path, body, what) {
    const status = $("action-status");
    status.className = "status-line";
    try {
      const r = await post(path, body);
      status.textContent = what(r);
      state.lastKey = "";
      await refreshSweep();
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
    tick();
  }
  let busy = false;
  async function tick() {
    if (busy) return;
    busy = true;
    try {
      if (state.sweepId === null) await refreshList(); else await refreshSweep();
      $("conn").textContent = "updated " + new Date().toLocaleTimeString();
    } catch (e) {
      $("conn").textContent = "error: " + e.message;
    } finally {
      busy = false;
    }
  }

  $("submit-form").addEventListener("submit", submit);
  $("results-filter").addEventListener("input", (e) => { state.filter = e.target.value; renderResults(); });
  $("cfl-dx").addEventListener("change", renderCfl);
  $("job-select").addEventListener("change", (e) => { state.jobId = Number(e.target.value); renderFields(); });
  $("rerun-failed").addEventListener("click", () => action(`/v1/sweeps/${state.sweepId}/rerun`, { select: "failed" }, (r) => `${r.queued} failed jobs queued again`));
  $("rerun-diverged").addEventListener("click", () => action(`/v1/sweeps/${state.sweepId}/rerun`, { select: "diverged" }, (r) => `${r.queued} diverged jobs queued again`));
  $("cancel-sweep").addEventListener("click", () => action(`/v1/sweeps/${state.sweepId}/cancel`, {}, (r) => `${r.cancelled} jobs cancelled`));
  window.addEventListener("hashchange", route);
  setInterval(() => { if (state.sweepId === null || !state.sweep || !state.sweep.finished || state.sweep.id !== state.sweepId) tick(); }, POLL_MS);
  route();
})();
