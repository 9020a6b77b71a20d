// The home page: the sweeps list (counts and progress per sweep) and the submit form.
import { api, post } from "./api.js";
import { $, el } from "./dom.js";
import { countsNode, progressNode } from "./status.js";

let idle = false;

// Whether every listed sweep has finished (the router polls slower then).
export const listIdle = () => idle;

export async function refreshList() {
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
  idle = body.sweeps.every((s) => s.finished);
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
    // Points are the grid's; a search adds follow-up jobs up to max_jobs.
    const more = created.max_jobs > created.jobs ? `, up to ${created.max_jobs} with the search's follow-ups` : "";
    status.textContent = `sweep ${created.id}: ${created.points} points, ${created.jobs} jobs queued${more} (${created.reused} reused)`;
    status.dataset.sweepId = String(created.id);
    location.hash = "#/sweep/" + created.id;
  } catch (e) {
    status.className = "status-line error";
    status.textContent = e.message;
  } finally {
    $("f-submit").disabled = false;
  }
}

// The form's spacings per dimension: the paper's five in 1D; coarser in 2D and 3D,
// where the 1D ones make more particles than the limits allow.
const DX_BY_DIMS = { 1: "0.02,0.04,0.06,0.08,0.1", 2: "0.1,0.2,0.4", 3: "0.5,1.0" };

// A case of another dimension puts its spacings in the dx field, unless the user
// has written their own there.
function caseChanged() {
  const option = $("f-case").selectedOptions[0];
  const dims = (option && option.dataset.dims) || "1";
  const dx = $("f-dx");
  if (Object.values(DX_BY_DIMS).includes(dx.value.trim())) dx.value = DX_BY_DIMS[dims];
}

export function initList() {
  $("submit-form").addEventListener("submit", submit);
  $("f-case").addEventListener("change", caseChanged);
}
