// HTTP: the /v1 API the page reads and writes, and its one error shape
// ({"error": {"code", "field", "message"}}) turned into an Error with `status`.

export async function api(path, opts) {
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

export const post = (path, body) =>
  api(path, { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(body || {}) });
