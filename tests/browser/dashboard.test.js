// Browser test of the dashboard: headless Debian Chromium driven by playwright-core
// against a running `cspm serve`.
//
//   node dashboard.test.js http://127.0.0.1:PORT [ARTIFACTS_DIR]
//
// Submits a small sweep through the form, waits for it to finish, checks the
// convergence plot (one line per group, the API's rates in the legend), and saves
// desktop and phone screenshots. With SCREENSHOT_PAPER=1 it also submits the paper's
// sweep and saves its convergence view as paper-convergence.png (for docs/).
// Exits non-zero on any failure; the last line is `browser: N passed, M failed`.
"use strict";
const fs = require("fs");
const os = require("os");
const path = require("path");
const { chromium } = require("playwright-core");

const base = process.argv[2];
const artifacts = path.resolve(process.argv[3] || path.join(__dirname, "..", "..", "artifacts"));
if (!base) {
  console.error("usage: node dashboard.test.js BASE_URL [ARTIFACTS_DIR]");
  process.exit(2);
}
fs.mkdirSync(artifacts, { recursive: true });

const results = [];
async function check(name, fn) {
  const t0 = Date.now();
  try {
    await fn();
    results.push(true);
    console.log(`ok   ${name} (${Date.now() - t0} ms)`);
  } catch (e) {
    results.push(false);
    console.log(`FAIL ${name}: ${e && e.stack ? e.stack : e}`);
  }
}
function assert(cond, msg) {
  if (!cond) throw new Error(msg);
}
async function getJson(p) {
  const r = await fetch(base + p);
  if (!r.ok) throw new Error(`GET ${p}: ${r.status}`);
  return r.json();
}
const fmtRate = (r) => r.toFixed(2);

async function submitThroughForm(page, spec) {
  await page.goto(base + "/#/");
  await page.waitForSelector("#submit-form");
  await page.fill("#f-name", spec.name);
  await page.selectOption("#f-case", spec.case);
  await page.fill("#f-dx", spec.dx);
  await page.fill("#f-cfl", spec.cfl);
  await page.fill("#f-method", spec.method);
  await page.click("#f-submit");
  await page.waitForFunction(() => /^#\/sweep\/\d+/.test(location.hash), null, { timeout: 10000 });
  return Number(page.url().match(/#\/sweep\/(\d+)/)[1]);
}
async function waitFinished(page, timeoutMs) {
  const id = Number(page.url().match(/#\/sweep\/(\d+)/)[1]);
  const t0 = Date.now();
  while (!(await getJson(`/v1/sweeps/${id}`)).finished) {
    if (Date.now() - t0 > timeoutMs) throw new Error(`sweep ${id} not finished after ${timeoutMs} ms`);
    await new Promise((r) => setTimeout(r, 250));
  }
  // The page shows it finished on its next poll, with this sweep's title.
  await page.waitForSelector('#sweep-status[data-finished="true"]', { timeout: 10000 });
  await page.waitForFunction((id) => document.getElementById("sweep-title").textContent.startsWith(`#${id} `), id, { timeout: 10000 });
}

(async () => {
  // Each context gets a fresh profile (Playwright passes it as --user-data-dir).
  const profiles = [];
  async function launch(contextOptions) {
    const dir = fs.mkdtempSync(path.join(os.tmpdir(), "cspm-chromium-"));
    profiles.push(dir);
    return chromium.launchPersistentContext(dir, Object.assign({
      executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
      headless: true,
      args: [
        "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
      ],
    }, contextOptions));
  }
  const desktop = await launch({ viewport: { width: 1280, height: 900 } });
  const page = desktop.pages()[0] || (await desktop.newPage());
  const pageErrors = [];
  page.on("pageerror", (e) => pageErrors.push(String(e)));
  page.on("console", (m) => { if (m.type() === "error") pageErrors.push(m.text()); });
  // The page must need nothing but the server: any request elsewhere fails the test.
  const foreign = [];
  await page.route("**/*", (route) => {
    const url = route.request().url();
    if (url.startsWith(base)) return route.continue();
    foreign.push(url);
    return route.abort();
  });

  let sweepId = null;
  await check("dashboard loads with its assets and submits a sweep through the form", async () => {
    await page.goto(base + "/");
    await page.waitForSelector("#sweep-list");
    sweepId = await submitThroughForm(page, { name: "browser test", case: "pulse", dx: "0.05,0.1,0.2", cfl: "0.5", method: "cspm,sph" });
    const st = await getJson(`/v1/sweeps/${sweepId}`);
    assert(st.total === 6, `expected 6 jobs, got ${st.total}`);
    const g = st.spec.grid;
    assert(JSON.stringify([g.dx, g.cfl, g.method]) === JSON.stringify([[0.05, 0.1, 0.2], [0.5], ["cspm", "sph"]]), `grid ${JSON.stringify(g)}`);
    await waitFinished(page, 120000);
    const rows = await page.locator("#results-table tbody tr").count();
    assert(rows === 6, `results table has ${rows} rows`);
    await page.goto(base + "/#/");
    const row = page.locator(`tr.sweep-row[data-sweep-id="${sweepId}"]`);
    await row.waitFor();
    await page.waitForFunction((id) => {
      const bar = document.querySelector(`tr.sweep-row[data-sweep-id="${id}"] .progress`);
      return bar && bar.getAttribute("aria-valuenow") === "100";
    }, sweepId, { timeout: 10000 });
    await page.screenshot({ path: path.join(artifacts, "sweeps-desktop.png"), fullPage: true });
  });

  await check("convergence plot: one line per group, legend rates as the API computes them", async () => {
    assert(sweepId !== null, "no sweep");
    await page.goto(`${base}/#/sweep/${sweepId}`);
    await waitFinished(page, 30000);
    const conv = (await getJson(`/v1/sweeps/${sweepId}/convergence`)).convergence;
    assert(conv.length === 2, `API has ${conv.length} groups`);
    for (const [suffix, rateKey] of [["l", "rate_l"], ["m", "rate_m"]]) {
      await page.waitForFunction((s) => document.querySelectorAll(`#plot-convergence-${s} path.series-line[data-group]`).length === 2, suffix, { timeout: 10000 });
      const groups = await page.$$eval(`#plot-convergence-${suffix} path.series-line[data-group]`, (ps) => ps.map((p) => p.getAttribute("data-group")));
      assert(new Set(groups).size === 2, `lines ${groups}`);
      assert((await page.locator(`#plot-convergence-${suffix} [data-ref="slope-2"]`).count()) > 0, "no slope-2 reference line");
      const legend = await page.$$eval(`#legend-convergence-${suffix} li[data-group]`, (lis) => lis.map((li) => [li.getAttribute("data-group"), li.textContent]));
      for (const g of conv) {
        const label = `method=${g.group.method}`;
        const cfl = `cfl=${g.group.cfl}`;
        const entry = legend.find(([grp]) => grp.includes(label) && grp.includes(cfl));
        assert(entry, `no legend entry for ${label} in ${JSON.stringify(legend)}`);
        const want = `fit ${fmtRate(g[rateKey].fit)}, eq.42 ${fmtRate(g[rateKey].endpoints)}`;
        assert(entry[1].includes(want), `legend "${entry[1]}" lacks "${want}"`);
        const points = await page.locator(`#plot-convergence-${suffix} g[data-group="${entry[0]}"] circle`).count();
        assert(points === g.points.length, `${points} markers for ${g.points.length} points`);
      }
    }
    const csv = await page.getAttribute("#csv-link", "href");
    assert(csv === `/v1/sweeps/${sweepId}/results?format=csv`, `csv link ${csv}`);
    await page.screenshot({ path: path.join(artifacts, "convergence-desktop.png"), fullPage: true });
  });

  await check("results table sorts and filters; the page works on a phone", async () => {
    await page.click('#results-table th[data-key="l_error"]');
    await page.click('#results-table th[data-key="l_error"]');
    const errs = await page.$$eval("#results-table tbody tr", (trs) => trs.map((tr) => Number(tr.cells[[...tr.closest("table").tHead.rows[0].cells].findIndex((th) => th.dataset.key === "l_error")].textContent)));
    assert(errs.every((v, i) => i === 0 || errs[i - 1] >= v), `not sorted descending: ${errs}`);
    await page.fill("#results-filter", "sph");
    const n = await page.locator("#results-table tbody tr").count();
    assert(n === 3, `filter 'sph' left ${n} rows`);
    assert((await page.locator("#plot-pareto circle.pareto").count()) >= 1, "no Pareto front");

    const phone = await launch({ viewport: { width: 390, height: 844 }, deviceScaleFactor: 2, isMobile: true, hasTouch: true });
    const p2 = await phone.newPage();
    await p2.goto(`${base}/#/sweep/${sweepId}`);
    await waitFinished(p2, 30000);
    await p2.waitForSelector("#plot-convergence-l path.series-line[data-group]");
    const overflow = await p2.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    assert(overflow <= 1, `page is ${overflow}px wider than the phone`);
    const plotWidth = await p2.$eval("#plot-convergence-l svg", (s) => s.getBoundingClientRect().width);
    assert(plotWidth > 250 && plotWidth <= 390, `plot is ${plotWidth}px wide on the phone`);
    await p2.screenshot({ path: path.join(artifacts, "convergence-phone.png"), fullPage: true });
    await p2.goto(`${base}/#/`);
    await p2.waitForSelector("tr.sweep-row");
    const listOverflow = await p2.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    assert(listOverflow <= 1, `sweeps list is ${listOverflow}px wider than the phone`);
    await p2.screenshot({ path: path.join(artifacts, "sweeps-phone.png"), fullPage: true });
    await phone.close();
    assert(pageErrors.length === 0, `page errors: ${pageErrors.join("; ")}`);
    assert(foreign.length === 0, `requests outside the server: ${foreign.join(", ")}`);
  });

  await check("pressure against the exact solution for a sweep that stores fields", async () => {
    await page.goto(base + "/#/");
    await page.check("#f-fields");
    const id = await submitThroughForm(page, { name: "fields", case: "soft", dx: "0.2", cfl: "0.5", method: "cspm" });
    const st = await getJson(`/v1/sweeps/${id}`);
    assert(st.spec.scene && st.spec.scene.output && st.spec.scene.output.fields === true, `spec ${JSON.stringify(st.spec)}`);
    await waitFinished(page, 60000);
    await page.waitForSelector('#plot-fields path[data-kind="p"]', { timeout: 10000 });
    const job = (await getJson(`/v1/sweeps/${id}/results`)).results[0];
    const snaps = (await getJson(`/v1/jobs/${job.job_id}`)).result.report.snapshots;
    const p = await page.locator('#plot-fields path[data-kind="p"]').count();
    const exact = await page.locator('#plot-fields path[data-kind="exact"]').count();
    assert(p === snaps.length && exact === snaps.length, `${p} p and ${exact} exact lines for ${snaps.length} snapshots`);
    await page.locator("#plot-fields").screenshot({ path: path.join(artifacts, "fields-desktop.png") });
  });

  await check("stability map and rerun of the diverged points", async () => {
    await page.goto(base + "/#/");
    await page.uncheck("#f-fields");
    const id = await submitThroughForm(page, { name: "stability", case: "pulse", dx: "0.1,0.2", cfl: "0.5,3.5", method: "cspm" });
    await waitFinished(page, 60000);
    const st = await getJson(`/v1/sweeps/${id}`);
    assert(st.counts.diverged === 2 && st.counts.succeeded === 2, `counts ${JSON.stringify(st.counts)}`);
    await page.waitForSelector("#stability-figure:not([hidden]) #plot-stability path.series-line", { state: "attached", timeout: 10000 });
    await page.waitForSelector("#rerun-diverged:not([disabled])", { timeout: 10000 });
    await page.click("#rerun-diverged");
    await page.waitForFunction(() => /^2 diverged jobs queued again/.test(document.getElementById("action-status").textContent), null, { timeout: 10000 });
    await waitFinished(page, 60000);
    const rows = (await getJson(`/v1/sweeps/${id}/results`)).results;
    assert(rows.filter((r) => r.status === "diverged" && r.attempt === 2).length === 2, `after rerun ${JSON.stringify(rows.map((r) => [r.status, r.attempt]))}`);
  });

  if (process.env.SCREENSHOT_PAPER === "1") {
    await check("paper sweep convergence view (screenshot for docs/)", async () => {
      const id = await submitThroughForm(page, { name: "table1 convergence", case: "pulse", dx: "0.02,0.04,0.06,0.08,0.1", cfl: "0.1", method: "cspm,sph" });
      await waitFinished(page, 600000);
      await page.waitForSelector("#plot-convergence-l path.series-line[data-group]");
      await page.locator("#convergence-card").screenshot({ path: path.join(artifacts, "paper-convergence.png") });
    });
  }

  await desktop.close();
  for (const dir of profiles) fs.rmSync(dir, { recursive: true, force: true });
  const passed = results.filter(Boolean).length;
  const failed = results.length - passed;
  console.log(`browser: ${passed} passed, ${failed} failed`);
  process.exit(failed ? 1 : 0);
})().catch((e) => {
  console.log(`FAIL harness: ${e && e.stack ? e.stack : e}`);
  console.log("browser: 0 passed, 1 failed");
  process.exit(1);
});
