// The convergence card: log-log l_error and m_error against dx, one line per group
// of points that differ only in dx (GET /v1/sweeps/{id}/convergence), each with
// its observed order and 95 % interval in the legend, and a slope-2 reference.
import { fmtRate, groupLabel } from "./format.js";
import { COLORS, REF_COLOR, align, chart } from "./plots.js";

export function renderConvergence(convergence) {
  const groups = (convergence || []).filter((g) => g.points.length);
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
