// Number formatting, one convention for tables, legends and axes.

// A whole number (a count, an id, a step number, an exact 0) exactly as it is:
// 10001 particles are 10001, not 10000. Any other number to `sig` significant
// figures (4 unless told), in exponent form below 1e-3 and from 1e5 up. Integers
// beyond 2^53 are not counts (a double cannot hold every one): those are numbers.
export function fmt(v, sig) {
  if (v === null || v === undefined) return "";
  if (typeof v !== "number") return String(v);
  if (!isFinite(v)) return String(v);
  if (Number.isSafeInteger(v)) return String(v);
  const n = sig || 4;
  if (Math.abs(v) < 1e-3 || Math.abs(v) >= 1e5) return v.toExponential(n - 1);
  return String(Number(v.toPrecision(n)));
}

// Axis ticks: short (5e-4, 0.02, 150); a whole tick below 1e5 whole (10250, not 10300).
export function fmtTick(v) {
  if (v === null || v === undefined || !isFinite(v)) return "";
  if (Number.isSafeInteger(v) && Math.abs(v) < 1e5) return String(v);
  if (v !== 0 && (Math.abs(v) < 1e-3 || Math.abs(v) >= 1e5)) return v.toExponential().replace(/\.?0+e/, "e").replace("e+", "e");
  return String(Number(v.toPrecision(3)));
}

// A rate or an order: two decimals ("n/a" when there is none).
export const fmtRate = (r) => (r === null || r === undefined || !isFinite(r) ? "n/a" : r.toFixed(2));

// A grid value as the API sent it (an object as JSON).
export const fmtValue = (v) => (typeof v === "object" && v !== null ? JSON.stringify(v) : String(v));

// A group's params, sorted by key: "cfl=0.1, method=cspm".
export function groupLabel(group) {
  const keys = Object.keys(group || {}).sort();
  if (!keys.length) return "all points";
  return keys.map((k) => k + "=" + fmtValue(group[k])).join(", ");
}

// An order in a table: three decimals.
export const fmtOrder = (v) => (v === null || v === undefined || !isFinite(v) ? "n/a" : v.toFixed(3));

// An order with its 95 % interval: "1.997 [1.993, 2.001]" (the interval only when
// there is one).
export function fmtOrderCi(order, ci95) {
  if (order === null || order === undefined) return "n/a";
  return fmtOrder(order) + (ci95 ? ` [${fmtOrder(ci95[0])}, ${fmtOrder(ci95[1])}]` : "");
}

// A fraction as a percentage to three figures: 0.0217 -> "2.17 %".
export const fmtPct = (v) => (v === null || v === undefined || !isFinite(v) ? "n/a" : (100 * v).toPrecision(3) + " %");
