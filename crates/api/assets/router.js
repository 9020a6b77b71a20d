// The cspm-sweep dashboard's entry point: routes (#/ the sweeps list and submit
// form, #/sweep/ID one sweep) and polling. Plain ES modules over the /v1 API, no
// bundler; each module is served as it is from /assets/.
import { $ } from "./dom.js";
import { initList, listIdle, refreshList } from "./sweeps.js";
import { initSweep, refreshSweep, showSweep, sweepIdle } from "./sweep.js";

// While something runs; a finished sweep (or a list of finished ones) is polled
// more slowly, so a rerun started elsewhere still shows up.
const POLL_MS = 1500;
const IDLE_POLL_MS = 6000;

let sweepId = null;

function route() {
  const m = location.hash.match(/^#\/sweep\/(\d+)/);
  sweepId = m ? Number(m[1]) : null;
  showSweep(sweepId);
  $("home").hidden = sweepId !== null;
  $("sweep-view").hidden = sweepId === null;
  schedule(0);
}

async function refresh() {
  try {
    if (sweepId === null) await refreshList(); else await refreshSweep();
    $("conn").textContent = "updated " + new Date().toLocaleTimeString();
  } catch (e) {
    $("conn").textContent = "error: " + e.message;
  }
}

// One refresh at a time, in order (polls, actions and route changes queue up).
let queue = Promise.resolve();
function tick() { queue = queue.then(refresh); return queue; }
const idle = () => (sweepId === null ? listIdle() : sweepIdle());

let timer = null, generation = 0;
function schedule(ms) {
  clearTimeout(timer);
  // A later schedule (a route change) supersedes a poll already under way.
  const mine = ++generation;
  timer = setTimeout(async () => { await tick(); if (mine === generation) schedule(idle() ? IDLE_POLL_MS : POLL_MS); }, ms);
}

initList();
initSweep(tick);
window.addEventListener("hashchange", route);
route();
