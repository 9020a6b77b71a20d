// The convergence card, from GET /v1/sweeps/{id}/convergence: log-log l_error and
// m_error against dx, one line per group of points that differ only in dx, each
// with its least-squares line and that line's 95 % confidence band, its observed
// order and interval in the legend, and a slope-2 reference; a warning naming the
// groups outside the asymptotic range; a table of the orders per group (with the
// self-convergence order) and one of Celik's GCI per probe.
import { $, el } from "./dom.js";
import { fmt, fmtOrder, fmtOrderCi, fmtPct, fmtRate, groupLabel } from "./format.js";
import { COLORS, REF_COLOR, align, chart } from "./plots.js";

const METRICS = [["l_error", "rate_l", "l"], ["m_error", "rate_m", "m"]];

// The least-squares line of ln E on ln dx through a group's points and its 95 %
// confidence band, at each point's dx: [{dx, fit, lo, hi}] (lo and hi null without
// an interval). The slope is the API's order; the band is the mean response's,
// t s sqrt(1/n + (x - mean)^2 / Sxx), with t s = (half-width of the order's
// interval) sqrt(Sxx), so it needs nothing the API does not give.
export function fitLine(points, metric, order) {
  const pts = points.filter((p) => p.dx > 0 && p[metric] > 0);
  if (!order || pts.length < 2) return [];
  const xs = pts.map((p) => Math.log(p.dx)), ys = pts.map((p) => Math.log(p[metric]));
  const n = xs.length;
  const mx = xs.reduce((a, v) => a + v, 0) / n, my = ys.reduce((a, v) => a + v, 0) / n;
  const sxx = xs.reduce((a, v) => a + (v - mx) * (v - mx), 0);
  const b = order.fit, a = my - b * mx;
  const half = order.ci95 ? (order.ci95[1] - order.ci95[0]) / 2 : null;
  return pts.map((p, i) => {
    const y = a + b * xs[i];
    const w = half === null ? null : half * Math.sqrt(sxx / n + (xs[i] - mx) * (xs[i] - mx));
    return { dx: p.dx, fit: Math.exp(y), lo: w === null ? null : Math.exp(y - w), hi: w === null ? null : Math.exp(y + w) };
  });
}

// What the plots say when there is nothing to draw: no finished run yet, or runs
// that cannot make a convergence (one dx).
export const NOTHING_YET = "no finished points yet";
// Finished runs without errors: a scene run with output.exact = false (or one
// whose errors are all null, each job's snapshot notes saying why).
export const NO_ERRORS = "the finished runs have no l_error or m_error to plot against dx " +
  "(a scene with output.exact = false has no exact solution; each job's snapshot notes say why): " +
  "the GCI and self-convergence below read the probes alone";
function emptyText(results) {
  // The runs that ran (a result, diverged or not), at the spacing they ran at.
  const ran = (results || []).filter((r) => r.dx_run !== null && r.dx_run !== undefined);
  if (!ran.some((r) => r.l_error !== null && r.l_error !== undefined)) {
    return ran.some((r) => r.status === "succeeded") ? NO_ERRORS : NOTHING_YET;
  }
  const dxs = [...new Set(ran.map((r) => r.dx_run))];
  if (dxs.length > 1) return "each group has finished at one dx so far: a convergence needs several";
  return `a convergence needs several dx: the ${ran.length} run${ran.length === 1 ? " that has" : "s that have"} finished ${ran.length === 1 ? "is" : "are all"} at dx = ${fmt(dxs[0], 6)} m; put several values of dx in the grid`;
}

function drawLogLog(groups, colorOf, empty) {
  for (const [metric, rateKey, suffix] of METRICS) {
    const lines = groups.map((g) => g.points.map((p) => [p.dx, p[metric]]));
    const fits = groups.map((g) => fitLine(g.points, metric, g["order_" + suffix]));
    // The lines' points and the fits' (the same dx) on one x array.
    const [xs, values] = align(lines.concat(fits.flatMap((f) => [f.map((q) => [q.dx, q.fit]), f.map((q) => [q.dx, q.hi]), f.map((q) => [q.dx, q.lo])])));
    const series = [], bands = [];
    groups.forEach((g, i) => {
      const label = groupLabel(g.group);
      const r = g[rateKey];
      // The observed order against dx with its 95 % interval (null below three
      // points), then eq. 42's rates against particles; a group whose finest points
      // are not in the asymptotic range says so.
      const o = g["order_" + suffix];
      const ci = o && o.ci95 ? ` [${fmtRate(o.ci95[0])}, ${fmtRate(o.ci95[1])}]` : "";
      const order = o ? `order ${fmtRate(o.fit)}${ci}; ` : "";
      const off = g.asymptotic && g.asymptotic.in_range === false ? " (not in the asymptotic range)" : "";
      series.push({
        label: `${label}: ${order}rate fit ${fmtRate(r && r.fit)}, eq.42 ${fmtRate(r && r.endpoints)}${off}`,
        stroke: colorOf(g), values: values[i],
        attrs: { kind: "group", group: label, metric, points: String(g.points.length), "rate-fit": r ? String(r.fit) : "", "rate-eq42": r ? String(r.endpoints) : "",
          order: o ? String(o.fit) : "", "order-lo": o && o.ci95 ? String(o.ci95[0]) : "", "order-hi": o && o.ci95 ? String(o.ci95[1]) : "",
          asymptotic: g.asymptotic ? String(g.asymptotic.in_range) : "" },
      });
    });
    groups.forEach((g, i) => {
      if (!fits[i].length) return;
      const label = groupLabel(g.group), color = colorOf(g), base = groups.length + 3 * i;
      const lead = i, at = series.length;
      series.push({ label: `${label}: least-squares line`, stroke: color, width: 1, dash: [3, 3], points: false, legend: false, follows: lead,
        values: values[base], attrs: { kind: "fit", group: label, metric } });
      if (fits[i][0].lo === null) return;
      series.push({ label: `${label}: 95 % band, upper`, stroke: color + "66", width: 0.5, points: false, legend: false, follows: lead,
        values: values[base + 1], attrs: { kind: "ci-hi", group: label, metric } });
      series.push({ label: `${label}: 95 % band, lower`, stroke: color + "66", width: 0.5, points: false, legend: false, follows: lead,
        values: values[base + 2], attrs: { kind: "ci-lo", group: label, metric } });
      // Fainter when many overlap.
      bands.push({ hi: at + 1, lo: at + 2, fill: color + (groups.length > 3 ? "14" : "2e"), follows: lead });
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
    chart("plot-convergence-" + suffix, { xlog: true, ylog: true, xlabel: "dx (m)", ylabel: metric, xs, series, bands, empty });
  }
}

// Groups outside the asymptotic range, named with the verdict's reason.
function renderWarning(groups) {
  const off = groups.filter((g) => g.asymptotic && g.asymptotic.in_range === false);
  const box = $("asymptotic-warning");
  box.textContent = "";
  box.hidden = !off.length;
  if (!off.length) return;
  box.append(el("strong", { text: `\u26a0 ${off.length === 1 ? "1 group is" : off.length + " groups are"} not in the asymptotic range: ` }),
    document.createTextNode("their observed orders and GCIs assume a single power of dx that their finest points do not follow."));
  const ul = el("ul");
  for (const g of off) ul.append(el("li", { "data-group": groupLabel(g.group), text: `${groupLabel(g.group)}: ${g.asymptotic.reason}` }));
  box.append(ul);
}

// A cell with the raw value the API gave, for anyone (a test) to compare.
function td(key, text, raw, cls) {
  const attrs = { "data-key": key, text, class: cls || "num" };
  if (raw !== undefined) attrs["data-value"] = raw === null ? "null" : Array.isArray(raw) ? JSON.stringify(raw) : String(raw);
  return el("td", attrs);
}

function renderOrderTable(groups) {
  const table = $("orders-table");
  table.tHead.textContent = "";
  table.tHead.append(el("tr", {}, ["group", "points", "order of l_error (95 %)", "order of m_error (95 %)", "eq. 42 fit, l / m", "asymptotic", "self-convergence (95 %)", "excluded"]
    .map((h) => el("th", { text: h }))));
  const tbody = table.tBodies[0];
  tbody.textContent = "";
  for (const g of groups) {
    const label = groupLabel(g.group);
    const cells = [el("td", { "data-key": "group", text: label })];
    cells.push(td("points", String(g.points.length), g.points.length));
    for (const s of ["l", "m"]) {
      const o = g["order_" + s];
      const cell = td("order_" + s, o ? fmtOrderCi(o.fit, o.ci95) + (o.ci95 ? "" : ` (${o.reason || "no interval"})`) : "n/a", o ? o.fit : null);
      if (o) cell.dataset.ci95 = JSON.stringify(o.ci95);
      cells.push(cell);
    }
    cells.push(td("rate", `${fmtRate(g.rate_l && g.rate_l.fit)} / ${fmtRate(g.rate_m && g.rate_m.fit)}`));
    const a = g.asymptotic || {};
    const verdict = a.in_range === true ? "yes" : a.in_range === false ? "no" : "n/a";
    cells.push(td("asymptotic", `${verdict}: ${a.reason || ""}`, a.in_range === undefined ? null : a.in_range, "wrap" + (a.in_range === false ? " warn" : "")));
    const self = g.self;
    const selfText = self
      ? `${fmtOrderCi(self.order, self.ci95)} over ${self.points} grids, ${self.probes} common point${self.probes === 1 ? "" : "s"}` + (self.ci95 ? "" : ` (${self.reason || "no interval"})`)
      : "n/a (needs probes on three grids)";
    const selfCell = td("self", selfText, self ? self.order : null, "wrap");
    if (self) selfCell.dataset.ci95 = JSON.stringify(self.ci95);
    cells.push(selfCell);
    const ex = g.excluded || [];
    cells.push(td("excluded", ex.length ? ex.map((e) => `dx ${fmt(e.dx, 6)}: ${e.reason}`).join("; ") : "none", ex.length, "wrap"));
    tbody.append(el("tr", { "data-group": label }, cells));
  }
}

const GCI_COLS = [
  ["x", "probe x (m)", (p) => fmt(p.x, 6)],
  ["t", "t (s)", (p) => fmt(p.t, 6)],
  ["finest", "finest (Pa)", (p) => fmt(p.finest, 6)],
  ["extrapolated", "extrapolated (Pa)", (p) => fmt(p.extrapolated, 6)],
  ["p_exact", "exact (Pa)", (p) => (p.p_exact === null || p.p_exact === undefined ? "" : fmt(p.p_exact, 6))],
  ["p", "p", (p) => fmtOrder(p.p)],
  ["e_a", "e_a", (p) => fmtPct(p.e_a)],
  ["e_ext", "e_ext", (p) => fmtPct(p.e_ext)],
  ["gci_fine", "GCI_fine", (p) => fmtPct(p.gci_fine)],
  ["r21", "r21", (p) => fmt(p.r21)],
  ["r32", "r32", (p) => fmt(p.r32)],
  ["flags", "flags", (p) => (p.flags && p.flags.length ? p.flags.join(", ") : "none")],
  ["least_squares", "least squares: p, extrapolated, GCI", (p) => {
    const ls = p.least_squares;
    return ls ? `${fmtOrder(ls.p)}, ${fmt(ls.extrapolated, 6)}, ${fmtPct(ls.gci_fine)} (${ls.grids} grids)` : "n/a (below four grids)";
  }],
];

function renderGci(groups) {
  const rows = groups.flatMap((g) => (g.gci || []).map((p) => [g, p]));
  const exact = rows.some(([, p]) => p.p_exact !== null && p.p_exact !== undefined);
  const cols = GCI_COLS.filter(([k]) => k !== "p_exact" || exact);
  const table = $("gci-table");
  table.hidden = !rows.length;
  table.tHead.textContent = "";
  table.tHead.append(el("tr", {}, [el("th", { text: "group" }), el("th", { text: "probe" })].concat(cols.map(([k, h]) => el("th", { "data-key": k, text: h })))));
  const tbody = table.tBodies[0];
  tbody.textContent = "";
  for (const [g, p] of rows) {
    const label = groupLabel(g.group);
    const doubtful = p.flags && p.flags.length;
    const tr = el("tr", { "data-group": label, "data-probe": String(p.probe), class: doubtful ? "doubtful" : "" },
      [el("td", { "data-key": "group", text: label }), td("probe", String(p.probe), p.probe)]);
    for (const [k, , show] of cols) {
      const raw = k === "least_squares" ? (p.least_squares ? JSON.stringify(p.least_squares) : null) : p[k];
      tr.append(td(k, show(p), raw, k === "flags" ? "flags" : "num"));
    }
    tbody.append(tr);
  }
  const note = $("gci-empty");
  note.hidden = rows.length > 0;
  note.textContent = groups.some((g) => g.points.length >= 3)
    ? "no probes: add output.probes = [{x, t}, ...] to the scene to get a GCI per probe"
    : "a GCI needs three grids (dx values) with the probe";
}

// Which groups the log-log plots draw: the first DEFAULT_PICK until the user picks.
export const DEFAULT_PICK = 8;
const picker = { sweep: null, touched: false, chosen: new Set() };
// What the card shows now (the picker redraws from it).
const shown = { groups: [], color: new Map(), why: "" };

function picked() {
  return shown.groups.filter((g) => picker.chosen.has(groupLabel(g.group)));
}

function drawPicked() {
  const groups = picked();
  const why = shown.groups.length && !groups.length ? "no group picked: choose some under \u201cgroups drawn\u201d above" : shown.why;
  drawLogLog(groups, (g) => shown.color.get(g), why);
  $("group-picker-summary").textContent = `groups drawn: ${groups.length} of ${shown.groups.length}` +
    (groups.length < shown.groups.length ? " (pick which)" : "");
  for (const box of $("group-picker-list").querySelectorAll("input")) box.checked = picker.chosen.has(box.dataset.group);
}

function renderPicker() {
  const list = $("group-picker-list");
  list.textContent = "";
  $("group-picker").hidden = shown.groups.length < 2;
  for (const g of shown.groups) {
    const label = groupLabel(g.group);
    const box = el("input", { type: "checkbox", "data-group": label });
    box.addEventListener("change", () => {
      picker.touched = true;
      if (box.checked) picker.chosen.add(label); else picker.chosen.delete(label);
      drawPicked();
    });
    const swatch = el("span", { class: "swatch" });
    swatch.style.background = shown.color.get(g);
    list.append(el("label", { "data-group": label }, [box, swatch, document.createTextNode(`${label} (${g.points.length} dx)`)]));
  }
}

function pick(labels) {
  picker.touched = true;
  picker.chosen = new Set(labels);
  drawPicked();
}

export function initConvergence() {
  $("pick-first").textContent = `first ${DEFAULT_PICK}`;
  $("pick-first").addEventListener("click", () => pick(shown.groups.slice(0, DEFAULT_PICK).map((g) => groupLabel(g.group))));
  $("pick-all").addEventListener("click", () => pick(shown.groups.map((g) => groupLabel(g.group))));
  $("pick-none").addEventListener("click", () => pick([]));
}

// A sweep over dx and CFL together: the separate orders in space and in time
// (`orders: {space, time}` beside the groups, each in the shape of order_l), or
// with other keys varying too, one line per entry of `orders_by_group`.
function renderSpaceTime(orders) {
  const p = $("space-time");
  const entries = (Array.isArray(orders) ? orders : [orders])
    .filter((o) => o && typeof o === "object" && (o.space || o.time));
  p.hidden = entries.length === 0;
  p.textContent = "";
  if (!entries.length) return;
  for (const entry of entries) {
    const line = el("span", { class: "space-time-entry" });
    const keys = entry.group ? Object.keys(entry.group).sort() : [];
    line.dataset.group = keys.map((k) => `${k}=${entry.group[k]}`).join(", ");
    const where = keys.length ? ` (${line.dataset.group})` : " (the whole dx \u00d7 CFL grid)";
    line.append(el("strong", { text: `Space and time apart${where}: ` }));
    for (const [k, name] of [["space", "order in space"], ["time", "order in time"]]) {
      const o = entry[k];
      const text = o ? fmtOrderCi(o.fit, o.ci95) + (o.ci95 ? "" : ` (${o.reason || "no interval"})`) + `, ${o.points} points` : "n/a";
      const span = el("span", { "data-key": k, "data-value": o ? String(o.fit) : "null", text: `${name} ${text}` });
      if (o) span.dataset.ci95 = JSON.stringify(o.ci95);
      if (k === "time") line.append(document.createTextNode("; "));
      line.append(span);
    }
    const a = entry.asymptotic;
    if (a && a.in_range === false) line.append(el("span", { class: "warn", "data-asymptotic": "false", text: ` (not in the asymptotic range: ${a.reason})` }));
    p.append(line, el("br"));
  }
}

// Draws the card for `convergence` (the API's groups) and `results` (its rows, for
// saying why there is nothing to draw) of sweep `sweepId`; `orders` is the
// body's space and time orders, if it has them.
export function renderConvergence(convergence, results, sweepId, orders) {
  const all = convergence || [];
  const groups = all.filter((g) => g.points.length);
  // Groups without errors (output.exact = false) whose probes still give a GCI
  // or a self-convergence: the tables show them.
  const probed = all.filter((g) => g.points.length || (g.gci || []).length || g.self);
  // One dx per group (a search over one dx, a grid without dx): what is drawn is
  // single points, and the card says what a convergence needs.
  const several = groups.some((g) => g.points.length > 1);
  const why = emptyText(results);
  const note = $("convergence-note");
  note.hidden = several || why === NOTHING_YET;
  note.textContent = note.hidden ? "" : why;
  $("verification").hidden = !several && probed.length === groups.length;
  if (picker.sweep !== sweepId) Object.assign(picker, { sweep: sweepId, touched: false, chosen: new Set() });
  if (!picker.touched) picker.chosen = new Set(groups.slice(0, DEFAULT_PICK).map((g) => groupLabel(g.group)));
  Object.assign(shown, { groups, color: new Map(all.map((g, i) => [g, COLORS[i % COLORS.length]])), why });
  renderPicker();
  drawPicked();
  renderWarning(groups);
  renderSpaceTime(orders);
  renderOrderTable(probed);
  renderGci(probed);
}
