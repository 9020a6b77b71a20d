// A 2D run's fields (report.grid, and x, y, p, p_exact per snapshot stored row by
// row: index iy * nx + ix, rows from y_min up): the pressure map and the error map
// p - p_exact, each a <canvas> of nx by ny pixels (one per particle, y up, drawn
// once with ImageData and scaled up by CSS without smoothing) on a diverging
// scale symmetric about 0 with its colour bar, and a cross-section of p and the
// exact p along one row against x (uPlot, plots.js). Under the pressure map, the
// particles themselves (the cloud run: lattice, jittered or relaxed), one dot per
// particle where the snapshot's x and y put it over the lattice's lines, all of
// them or, on a grid wider than CLOUD_SIDE, the CLOUD_SIDE x CLOUD_SIDE around the
// cross-section's row. A snapshot picker chooses the time, a slider (or a click
// on a map) the row. A 3D run (grid.nz; x fastest, then y, then z) is drawn as
// its layer through the pulse's centre (wave.z0).
import { $, el } from "./dom.js";
import { fmt } from "./format.js";
import { chart } from "./plots.js";

// Diverging blue - white - red (ColorBrewer RdBu, 11 classes, reversed): the
// negative end blue, 0 white, the positive end red.
const STOPS = ["#053061", "#2166ac", "#4393c3", "#92c5de", "#d1e5f0", "#f7f7f7", "#fddbc7", "#f4a582", "#d6604d", "#b2182b", "#67001f"];
const LUT_SIZE = 256;
// LUT[i]: [r, g, b] at i / (LUT_SIZE - 1) of the way from -max to +max.
const LUT = (() => {
  const rgb = STOPS.map((h) => [1, 3, 5].map((i) => parseInt(h.slice(i, i + 2), 16)));
  const out = [];
  for (let i = 0; i < LUT_SIZE; i++) {
    const f = (i / (LUT_SIZE - 1)) * (rgb.length - 1);
    const j = Math.min(rgb.length - 2, Math.floor(f)), w = f - j;
    out.push(rgb[j].map((c, k) => Math.round(c + (rgb[j + 1][k] - c) * w)));
  }
  return out;
})();
// A value's entry on the scale [-max, max] (clamped; 0 maps to the middle).
export function lutIndex(v, max) {
  const i = Math.round(((v / max + 1) / 2) * (LUT_SIZE - 1));
  return i < 0 ? 0 : i > LUT_SIZE - 1 ? LUT_SIZE - 1 : i;
}
// Particles whose value is not finite (a diverged run's last snapshot).
const NAN_RGB = [0, 0, 0];

// The cloud's window: at most this many particles along each side, each in a
// square of CLOUD_PX / side pixels (at least CLOUD_MIN_CELL), its dot a disc of
// CLOUD_DOT of that square's side across.
const CLOUD_SIDE = 60;
const CLOUD_PX = 480;
const CLOUD_MIN_CELL = 8;
const CLOUD_DOT = 0.4;
const CLOUD_INK = "#1d2330";
const CLOUD_LINE = "#d5d9e1";

// What is shown: the job, its report and the choices made on it.
const state = { jobId: null, report: null, snaps: [], snap: null, row: null, numerics: null };
// Tests read what was drawn here (window.cspmDashboard.maps).
const drawn = {};

// Shows the maps of a job's 2D report, or hides them (a 1D report, no fields).
// Returns whether the report is a 2D one (the 1D pressure plot then says so).
export function renderMap(job) {
  const block = $("map-block");
  const report = job && job.result && job.result.report;
  const grid = report && report.grid;
  if (!grid) { block.hidden = true; state.jobId = null; state.report = null; dropCross(); return false; }
  const n = grid.nx * grid.ny;
  const layers = grid.nz || 1;
  const layer = defaultLayer(job, grid);
  const all = (report.snapshots || []).filter((s) => s.p && s.x);
  block.hidden = false;
  $("map-title").textContent = layers > 1
    ? `3D fields of job ${job.id}: ${grid.nx} × ${grid.ny} × ${grid.nz} particles, dx = ${fmt(grid.dx)} m, the layer z = ${fmt(grid.z_min + layer * grid.dx)} m`
    : `2D fields of job ${job.id}: ${grid.nx} × ${grid.ny} particles, dx = ${fmt(grid.dx)} m`;
  const msg = $("map-message");
  const body = $("map-body");
  const bad = all.find((s) => s.p.length !== n * layers || s.x.length !== n * layers);
  const cut = (a) => (a && layers > 1 ? a.slice(layer * n, (layer + 1) * n) : a);
  const snaps = bad ? all : all.map((s) => (layers > 1 ? { ...s, x: cut(s.x), y: cut(s.y), p: cut(s.p), p_exact: cut(s.p_exact) } : s));
  if (!snaps.length || bad) {
    msg.hidden = false;
    msg.textContent = !snaps.length
      ? "this job's report has no fields: submit the sweep with output.fields (the checkbox) to store x, y, p and the exact p per snapshot"
      : `a snapshot (t = ${fmt(bad.t)} s) has ${bad.p.length} values for a grid of ${n * layers} particles: not drawn`;
    body.hidden = true;
    state.jobId = null;
    state.report = null;
    dropCross();
    return true;
  }
  msg.hidden = true;
  body.hidden = false;
  // The same job again (a poll): keep the time and row chosen.
  const same = state.jobId === job.id && state.report && state.report.grid.nx === grid.nx && state.report.grid.ny === grid.ny && state.snap < snaps.length;
  state.report = report;
  state.snaps = snaps;
  state.numerics = (job.scene && job.scene.numerics) || {};
  if (!same) {
    state.jobId = job.id;
    state.snap = snaps.length - 1;
    state.row = defaultRow(job, grid);
  }
  const select = $("map-time");
  select.textContent = "";
  snaps.forEach((s, i) => select.append(el("option", { value: String(i), text: `t = ${fmt(s.t)} s` + (s.l_error === null || s.l_error === undefined ? "" : `, l_error ${fmt(s.l_error)}`) })));
  select.value = String(state.snap);
  const slider = $("map-row");
  slider.max = String(grid.ny - 1);
  slider.value = String(state.row);
  drawMaps();
  drawCross();
  return true;
}

// A 3D grid's layer through the pulse's centre (wave.z0), else the middle one.
function defaultLayer(job, grid) {
  if (!grid.nz) return 0;
  const z0 = job.scene && job.scene.wave && job.scene.wave.z0;
  const mid = Math.floor(grid.nz / 2);
  if (typeof z0 !== "number" || !isFinite(z0)) return mid;
  const iz = Math.round((z0 - grid.z_min) / grid.dx);
  return iz >= 0 && iz < grid.nz ? iz : mid;
}

// The row through the source (the scene's wave.y0), else the middle row.
function defaultRow(job, grid) {
  const y0 = job.scene && job.scene.wave && job.scene.wave.y0;
  const mid = Math.floor(grid.ny / 2);
  if (typeof y0 !== "number" || !isFinite(y0)) return mid;
  const iy = Math.round((y0 - grid.y_min) / grid.dx);
  return iy >= 0 && iy < grid.ny ? iy : mid;
}

function drawMaps() {
  const s = state.snaps[state.snap];
  const { nx, ny } = state.report.grid;
  const t0 = performance.now();
  // A value read under the pointer was another snapshot's (or job's).
  $("map-hover").textContent = "";
  drawn.p = drawField("map-p", s.p, null, nx, ny);
  const errFig = $("map-e-figure");
  if (s.p_exact && s.p_exact.length === s.p.length) {
    errFig.hidden = false;
    drawn.e = drawField("map-e", s.p, s.p_exact, nx, ny);
  } else {
    errFig.hidden = true;
    drawn.e = null;
  }
  // At most 480 px on its longer side (a tall grid as a tall, narrow map).
  for (const w of document.querySelectorAll("#map-block .map-wrap")) w.style.maxWidth = `${Math.round(480 * Math.min(1, nx / ny))}px`;
  drawn.ms = performance.now() - t0;
  drawn.t = s.t;
  drawn.nx = nx;
  drawn.ny = ny;
  $("map-block").dataset.drawMs = String(Math.round(drawn.ms));
  $("map-block").dataset.snapshot = String(s.t);
  markRow();
  drawCloud();
}

// Draws `a` (or a - b) into the canvas `id`, nx by ny pixels, row iy at the
// canvas row ny - 1 - iy, and its colour bar `${id}-bar`.
function drawField(id, a, b, nx, ny) {
  const n = nx * ny;
  let min = Infinity, max = -Infinity, bad = 0;
  const v = b ? new Float64Array(n) : a;
  for (let k = 0; k < n; k++) {
    const x = b ? (a[k] === null || b[k] === null ? NaN : a[k] - b[k]) : a[k];
    if (b) v[k] = x;
    if (x === null || !isFinite(x)) { bad++; continue; }
    if (x < min) min = x;
    if (x > max) max = x;
  }
  if (min > max) { min = 0; max = 0; }
  const scale = Math.max(Math.abs(min), Math.abs(max));
  const canvas = $(id);
  canvas.width = nx;
  canvas.height = ny;
  const ctx = canvas.getContext("2d");
  const img = ctx.createImageData(nx, ny);
  const px = img.data;
  const div = scale > 0 ? scale : 1;
  for (let iy = 0; iy < ny; iy++) {
    const row = (ny - 1 - iy) * nx;
    for (let ix = 0; ix < nx; ix++) {
      const x = v[iy * nx + ix];
      const c = x === null || !isFinite(x) ? NAN_RGB : LUT[lutIndex(x, div)];
      const o = (row + ix) * 4;
      px[o] = c[0]; px[o + 1] = c[1]; px[o + 2] = c[2]; px[o + 3] = 255;
    }
  }
  ctx.putImageData(img, 0, 0);
  canvas.dataset.nx = String(nx);
  canvas.dataset.ny = String(ny);
  colorBar(`${id}-bar`, min, max, scale, bad);
  return { min, max, scale, bad };
}

// The particles of the snapshot shown (its x and y, stored as p is) in a window
// of at most CLOUD_SIDE x CLOUD_SIDE lattice sites around the cross-section's
// row and the middle column: each site a square cell, the lattice's lines
// through the sites, each particle a dot where it is.
function drawCloud() {
  const s = state.snaps[state.snap];
  const { nx, ny, x_min, y_min, dx } = state.report.grid;
  const n = state.numerics || {};
  const wx = Math.min(nx, CLOUD_SIDE), wy = Math.min(ny, CLOUD_SIDE);
  const clamp = (v, hi) => Math.max(0, Math.min(hi, v));
  const ix0 = clamp(Math.floor(nx / 2) - Math.floor(wx / 2), nx - wx);
  const iy0 = clamp(state.row - Math.floor(wy / 2), ny - wy);
  const cell = Math.max(CLOUD_MIN_CELL, Math.floor(CLOUD_PX / Math.max(wx, wy)));
  const canvas = $("map-cloud");
  canvas.width = wx * cell;
  canvas.height = wy * cell;
  canvas.parentElement.style.maxWidth = `${Math.round(CLOUD_PX * Math.min(1, wx / wy))}px`;
  const ctx = canvas.getContext("2d");
  ctx.fillStyle = "#ffffff";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  // Site (ix0 + a, iy0 + b) is the centre of cell (a, wy - 1 - b); a point
  // (x, y) is at these canvas coordinates.
  const left = x_min + (ix0 - 0.5) * dx, top = y_min + (iy0 + wy - 0.5) * dx;
  const cx = (x) => ((x - left) / dx) * cell, cy = (y) => ((top - y) / dx) * cell;
  ctx.strokeStyle = CLOUD_LINE;
  ctx.lineWidth = 1;
  ctx.beginPath();
  for (let a = 0; a < wx; a++) { const x = Math.round(cx(x_min + (ix0 + a) * dx)) + 0.5; ctx.moveTo(x, 0); ctx.lineTo(x, canvas.height); }
  for (let b = 0; b < wy; b++) { const y = Math.round(cy(y_min + (iy0 + b) * dx)) + 0.5; ctx.moveTo(0, y); ctx.lineTo(canvas.width, y); }
  ctx.stroke();
  ctx.fillStyle = CLOUD_INK;
  const r = (CLOUD_DOT * cell) / 2;
  let count = 0, offset = 0;
  for (let b = 0; b < wy; b++) {
    for (let a = 0; a < wx; a++) {
      const k = (iy0 + b) * nx + ix0 + a;
      const x = s.x[k], y = s.y ? s.y[k] : y_min + (iy0 + b) * dx;
      if (x === null || y === null || !isFinite(x) || !isFinite(y)) continue;
      ctx.beginPath();
      ctx.arc(cx(x), cy(y), r, 0, 2 * Math.PI);
      ctx.fill();
      count++;
      offset = Math.max(offset, Math.abs(x - (x_min + (ix0 + a) * dx)), Math.abs(y - (y_min + (iy0 + b) * dx)));
    }
  }
  const cloud = n.cloud || "lattice", jitter = typeof n.jitter === "number" ? n.jitter : 0;
  const which = wx === nx && wy === ny
    ? `all ${nx} × ${ny}`
    : `columns ${ix0}-${ix0 + wx - 1}, rows ${iy0}-${iy0 + wy - 1} of ${nx} × ${ny}`;
  $("map-cloud-caption").textContent = `particles at t = ${fmt(s.t)} s (${which}): ${cloud} cloud, jitter ${fmt(jitter)}` +
    (cloud !== "lattice" || jitter > 0 ? `, seed ${n.seed === undefined ? 1 : n.seed}` : "") +
    `; the farthest ${fmt(offset / dx)} dx from its site`;
  canvas.dataset.count = String(count);
  drawn.cloud = { count, ix0, iy0, wx, wy, cell, left, top, dx, radius: r, offset: offset / dx };
}

// The bar: the scale from -scale to +scale with its ends labelled, and the
// field's own minimum and maximum beneath.
function colorBar(id, min, max, scale, bad) {
  const bar = $(id);
  bar.textContent = "";
  const ramp = el("canvas", { class: "cb-ramp", width: String(LUT_SIZE), height: "1" });
  const ctx = ramp.getContext("2d");
  const img = ctx.createImageData(LUT_SIZE, 1);
  LUT.forEach((c, i) => { img.data.set([c[0], c[1], c[2], 255], i * 4); });
  ctx.putImageData(img, 0, 0);
  bar.append(
    el("div", { class: "cb-row" }, [
      el("span", { class: "cb-end", "data-role": "lo", text: fmt(-scale) }),
      ramp,
      el("span", { class: "cb-end", "data-role": "hi", text: fmt(scale) }),
    ]),
    el("div", { class: "cb-range muted" }, [
      document.createTextNode("min "), el("span", { "data-role": "min", text: fmt(min) }),
      document.createTextNode(" Pa, max "), el("span", { "data-role": "max", text: fmt(max) }),
      document.createTextNode(" Pa" + (bad ? `, ${bad} not finite (black)` : "")),
    ]),
  );
  bar.dataset.min = String(min);
  bar.dataset.max = String(max);
  bar.dataset.scale = String(scale);
}

// The row chosen, marked on both maps.
function markRow() {
  const { ny } = state.report.grid;
  for (const line of document.querySelectorAll("#map-block .map-row-line")) {
    line.style.top = `${((ny - 1 - state.row) / ny) * 100}%`;
    line.style.height = `${100 / ny}%`;
  }
}

function drawCross() {
  const s = state.snaps[state.snap];
  const { nx, y_min, dx } = state.report.grid;
  const iy = state.row;
  const from = iy * nx, to = from + nx;
  const xs = Array.from(s.x.slice(from, to));
  const y = y_min + iy * dx;
  $("map-row-label").textContent = `row ${iy}, y = ${fmt(y)} m`;
  $("map-row-caption").textContent = `p and the exact p along row ${iy} (y = ${fmt(y)} m) at t = ${fmt(s.t)} s`;
  // x rises along a row (jittered particles move by less than dx / 2).
  const series = [{ label: "p", stroke: "#d64545", width: 1.5, points: nx <= 200, values: Array.from(s.p.slice(from, to)), attrs: { kind: "p", row: String(iy) } }];
  if (s.p_exact) series.push({ label: "exact", stroke: "#1d2330", width: 1, dash: [4, 3], points: false, values: Array.from(s.p_exact.slice(from, to)), attrs: { kind: "exact", row: String(iy) } });
  chart("plot-map-row", { xlog: false, ylog: false, xlabel: "x (m)", ylabel: "p (Pa)", xs, series, empty: "no values on this row" });
  $("map-block").dataset.row = String(iy);
}
function dropCross() { chart("plot-map-row", { xs: [], series: [] }); }

function setRow(iy) {
  if (!state.report) return;
  const ny = state.report.grid.ny;
  state.row = Math.max(0, Math.min(ny - 1, iy));
  $("map-row").value = String(state.row);
  markRow();
  drawCross();
  drawCloud();
}

// The particle under the pointer on a map: [ix, iy].
function cellAt(canvas, e) {
  const r = canvas.getBoundingClientRect();
  const { nx, ny } = state.report.grid;
  const ix = Math.min(nx - 1, Math.max(0, Math.floor(((e.clientX - r.left) / r.width) * nx)));
  const iy = ny - 1 - Math.min(ny - 1, Math.max(0, Math.floor(((e.clientY - r.top) / r.height) * ny)));
  return [ix, iy];
}

export function initMap() {
  window.cspmDashboard.maps = drawn;
  $("map-time").addEventListener("change", (e) => {
    state.snap = Number(e.target.value);
    drawMaps();
    drawCross();
  });
  $("map-row").addEventListener("input", (e) => setRow(Number(e.target.value)));
  for (const id of ["map-p", "map-e"]) {
    const canvas = $(id);
    canvas.addEventListener("click", (e) => { if (state.report) setRow(cellAt(canvas, e)[1]); });
    canvas.addEventListener("mousemove", (e) => {
      if (!state.report) return;
      const [ix, iy] = cellAt(canvas, e);
      const s = state.snaps[state.snap], k = iy * state.report.grid.nx + ix;
      const err = s.p_exact ? `, p - exact = ${fmt(s.p[k] - s.p_exact[k])} Pa` : "";
      $("map-hover").textContent = `x = ${fmt(s.x[k])} m, y = ${fmt(s.y ? s.y[k] : NaN)} m: p = ${fmt(s.p[k])} Pa${err}`;
    });
    canvas.addEventListener("mouseleave", () => { $("map-hover").textContent = ""; });
  }
}
