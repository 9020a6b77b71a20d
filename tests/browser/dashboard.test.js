// Browser test of the dashboard: headless Debian Chromium driven by playwright-core
// against a running `cspm serve`.
//
//   node dashboard.test.js http://127.0.0.1:PORT [ARTIFACTS_DIR]
//
// Submits a small sweep through the form, waits for it to finish, and checks what
// uPlot drew: the convergence plot has one line per group (read from the uPlot
// instance, its legend rows and the lines' colours on the canvas) with the API's
// rates and orders in the legend and a slope-2 reference; each group's
// least-squares line and 95 % band, the orders table with self-convergence, the
// GCI table per probe and the asymptotic-range warning against the API's
// convergence (real and stand-in); the group picker and the order against CFL of a
// sweep of many groups, and the time a 2,000-point stand-in takes to draw; the
// CFL, Pareto, stability (of a grid over CFL, of a search sweep, of a search over
// one dx against h/dx, from the stability route or a stand-in answer of its shape)
// and pressure plots; a 2D job's pressure and error maps (canvas pixels against
// the sign of p, colour bars against the JSON's min and max, the cross-section
// against the JSON's row), a 2D job's particles drawn under its pressure map
// (one dot per particle where its x and y put it, a lattice and a relaxed
// cloud), a 3D job's layer through its centre and a 601 x 601 stand-in drawn (its time logged); progress and counts as the API gives them ("stopped", never
// "done", beside cancelled jobs); that a finished sweep's page still picks up a
// rerun started elsewhere; cancel and rerun from the page; a phone viewport and a
// resize. Saves desktop and phone screenshots. With SCREENSHOT_PAPER=1 it also
// submits the paper's sweep and saves its convergence view as
// paper-convergence.png (for docs/). BROWSER_ONLY=REGEX runs only the checks whose
// names match.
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
// BROWSER_ONLY=REGEX runs only the checks whose names match (while working on one).
const only = process.env.BROWSER_ONLY ? new RegExp(process.env.BROWSER_ONLY) : null;
async function check(name, fn) {
  if (only && !only.test(name)) return;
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
async function postJson(p, body) {
  const r = await fetch(base + p, { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(body) });
  if (!r.ok) throw new Error(`POST ${p}: ${r.status} ${await r.text()}`);
  return r.json();
}
const fmtRate = (r) => r.toFixed(2);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// The series of the uPlot plot in the container `id` (null while there is none):
// label, colour, values (aligned with xs), its legend row's text and data-* attributes.
function seriesOf(page, id) {
  return page.evaluate((id) => {
    const u = window.cspmDashboard && window.cspmDashboard.plots.get(id);
    if (!u) return null;
    const rows = [...u.root.querySelectorAll(".u-legend tr.u-series")];
    const first = rows.length - (u.series.length - 1);
    return u.series.slice(1).map((s, i) => {
      const row = rows[first + i];
      return {
        label: s.label, show: s.show, xs: u.data[0], values: u.data[i + 1],
        stroke: typeof s.stroke === "function" ? s.stroke(u, i + 1) : s.stroke,
        legend: row ? row.textContent : null, attrs: row ? Object.assign({}, row.dataset) : {},
      };
    });
  }, id);
}
// Polls the plot `id` until `pred(series)` holds (10 s), else fails saying `what`.
async function waitSeries(page, id, pred, what) {
  let last = null;
  for (let i = 0; i < 100; i++) {
    last = await seriesOf(page, id);
    if (last && pred(last)) return last;
    await sleep(100);
  }
  throw new Error(`${id}: ${what}; series ${JSON.stringify(last && last.map((s) => [s.label, s.attrs]))}`);
}
const ofKind = (series, kind) => series.filter((s) => s.attrs.kind === kind);
const nonNull = (values) => values.filter((v) => v !== null && v !== undefined);
// Opaque canvas pixels within 24 per channel of each colour, in the plot `id`.
function pixelsOf(page, id, colors) {
  return page.evaluate(({ id, colors }) => {
    const u = window.cspmDashboard.plots.get(id);
    const c = u.ctx.canvas;
    const img = u.ctx.getImageData(0, 0, c.width, c.height).data;
    return colors.map((hex) => {
      const [r, g, b] = [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16));
      let n = 0;
      for (let p = 0; p < img.length; p += 4) {
        if (img[p + 3] > 200 && Math.abs(img[p] - r) < 24 && Math.abs(img[p + 1] - g) < 24 && Math.abs(img[p + 2] - b) < 24) n++;
      }
      return n;
    });
  }, { id, colors });
}
// Waits until the sweep's status line shows `count` jobs with `status`.
async function waitCount(page, status, count, timeoutMs) {
  await page.waitForSelector(`#sweep-status [data-status="${status}"][data-count="${count}"]`, { timeout: timeoutMs || 30000 })
    .catch(async () => { throw new Error(`no "${count} ${status}"; the page shows "${await page.textContent("#sweep-status")}"`); });
}

// The progress bar and counts inside `scope` show the API's sweep `st` as it is:
// the bar at its progress, each status count as given, and a finished sweep with
// cancelled jobs "stopped" (never "done"), one without "done".
async function assertProgressAsApi(page, scope, st) {
  const shown = await page.$eval(scope, (root) => {
    const bar = root.querySelector(".progress");
    return { now: bar.getAttribute("aria-valuenow"), progress: bar.dataset.progress, state: bar.dataset.state, label: bar.textContent,
      width: bar.querySelector(".bar").style.width,
      counts: Object.fromEntries([...root.querySelectorAll(".counts [data-status]")].map((s) => [s.dataset.status, Number(s.dataset.count)])) };
  });
  const pct = Math.round(100 * st.progress);
  assert(shown.now === String(pct) && shown.width === pct + "%" && shown.progress === String(st.progress), `${scope}: bar at ${shown.now} (${shown.width}, ${shown.progress}), API progress ${st.progress}`);
  const want = Object.fromEntries(Object.entries(st.counts).filter(([, v]) => v));
  assert(JSON.stringify(Object.entries(shown.counts).sort()) === JSON.stringify(Object.entries(want).sort()), `${scope}: counts ${JSON.stringify(shown.counts)}, API ${JSON.stringify(st.counts)}`);
  if (st.finished && st.counts.cancelled) {
    assert(shown.state === "stopped" && !/done/.test(shown.label) && shown.label.includes(`${st.counts.cancelled} of ${st.total} cancelled`), `${scope}: "${shown.label}" (${shown.state}) beside ${JSON.stringify(st.counts)}`);
  } else if (st.finished) {
    assert(shown.state === "done" && shown.label === `${pct}% done`, `${scope}: "${shown.label}"`);
  } else {
    assert(shown.state === "running" && shown.label === `${pct}%`, `${scope}: "${shown.label}"`);
  }
}

async function submitThroughForm(page, spec) {
  await page.goto(base + "/#/");
  await page.waitForSelector("#submit-form");
  await page.fill("#f-name", spec.name);
  await page.selectOption("#f-case", spec.case);
  await page.fill("#f-dx", spec.dx);
  await page.fill("#f-cfl", spec.cfl);
  await page.fill("#f-method", spec.method);
  await page.fill("#f-t-end", spec.t_end || "");
  await page.click("#f-submit");
  await page.waitForFunction(() => /^#\/sweep\/\d+/.test(location.hash), null, { timeout: 10000 });
  return Number(page.url().match(/#\/sweep\/(\d+)/)[1]);
}
async function waitFinished(page, timeoutMs) {
  const id = Number(page.url().match(/#\/sweep\/(\d+)/)[1]);
  const t0 = Date.now();
  while (!(await getJson(`/v1/sweeps/${id}`)).finished) {
    if (Date.now() - t0 > timeoutMs) throw new Error(`sweep ${id} not finished after ${timeoutMs} ms`);
    await sleep(250);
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
  // Nothing may be logged as an error.
  page.on("console", (m) => {
    if (m.type() !== "error") return;
    pageErrors.push(m.text());
  });
  // The page must need nothing but the server: any request elsewhere fails the test.
  const foreign = [];
  // The page's own files as the server sent them: path -> content type.
  const assets = new Map();
  page.on("response", (r) => {
    const url = new URL(r.url());
    if (url.pathname.startsWith("/assets/")) assets.set(url.pathname, r.headers()["content-type"] || "");
  });
  await page.route("**/*", (route) => {
    const url = route.request().url();
    if (url.startsWith(base)) return route.continue();
    foreign.push(url);
    return route.abort();
  });

  let sweepId = null;
  await check("dashboard loads uPlot from the server (the npm package's file) and submits a sweep through the form", async () => {
    const served = Buffer.from(await (await fetch(`${base}/assets/vendor/uPlot.iife.min.js`)).arrayBuffer());
    const npm = fs.readFileSync(require.resolve("uplot/dist/uPlot.iife.min.js"));
    assert(Buffer.compare(served, npm) === 0, `served uPlot (${served.length} B) is not node_modules/uplot's (${npm.length} B)`);
    await page.goto(base + "/");
    await page.waitForSelector("#sweep-list");
    assert(await page.evaluate(() => typeof window.uPlot === "function"), "no uPlot in the page");
    // The script is ES modules served as they are: the entry module and what it
    // imports, each as JavaScript (a module served otherwise does not run).
    const entry = await page.$$eval("script[src]", (ss) => ss.map((s) => [s.getAttribute("src"), s.type]));
    assert(JSON.stringify(entry) === JSON.stringify([["/assets/vendor/uPlot.iife.min.js", ""], ["/assets/router.js", "module"]]), `scripts ${JSON.stringify(entry)}`);
    await page.waitForSelector("tr.sweep-row, #sweep-list-empty:not([hidden])");
    const modules = [...assets.keys()].filter((p) => p.endsWith(".js") && !p.includes("/vendor/"));
    for (const m of ["router", "api", "format", "dom", "status", "plots", "sweeps", "sweep", "convergence", "orders", "stability", "cheapest", "signals", "map"]) {
      assert(modules.includes(`/assets/${m}.js`), `/assets/${m}.js not loaded (loaded: ${modules})`);
    }
    for (const m of modules) assert(assets.get(m).startsWith("text/javascript"), `${m} served as ${assets.get(m)}`);
    // Issue 39 item 24: every built-in case is on the menu; a 2D or 3D one brings
    // spacings its limits allow, unless the user wrote their own.
    const cases = await page.$$eval("#f-case option", (os) => os.map((o) => o.value));
    for (const c of ["pulse", "soft", "rigid", "absorbing", "bounce", "packet", "interface", "source", "pulse2d", "duct2d", "plane2d", "pulse3d"]) {
      assert(cases.includes(c), `the case menu lacks ${c}: ${cases}`);
    }
    await page.selectOption("#f-case", "pulse2d");
    assert(await page.inputValue("#f-dx") === "0.1,0.2,0.4", `dx for pulse2d: ${await page.inputValue("#f-dx")}`);
    await page.selectOption("#f-case", "pulse");
    assert(await page.inputValue("#f-dx") === "0.02,0.04,0.06,0.08,0.1", `dx back for pulse: ${await page.inputValue("#f-dx")}`);
    await page.fill("#f-dx", "0.3");
    await page.selectOption("#f-case", "pulse3d");
    assert(await page.inputValue("#f-dx") === "0.3", "the user's own dx was replaced");
    await page.selectOption("#f-case", "pulse");
    sweepId = await submitThroughForm(page, { name: "browser test", case: "pulse", dx: "0.05,0.1,0.2", cfl: "0.5", method: "cspm,sph" });
    const st = await getJson(`/v1/sweeps/${sweepId}`);
    assert(st.total === 6, `expected 6 jobs, got ${st.total}`);
    const g = st.spec.grid;
    assert(JSON.stringify([g.dx, g.cfl, g.method]) === JSON.stringify([[0.05, 0.1, 0.2], [0.5], ["cspm", "sph"]]), `grid ${JSON.stringify(g)}`);
    assert(st.spec.scene === undefined || st.spec.scene === null, `blank t_end and no fields sent a scene: ${JSON.stringify(st.spec.scene)}`);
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

  await check("convergence plot (uPlot): one line per group, legend rates as the API computes them, slope-2 reference", async () => {
    assert(sweepId !== null, "no sweep");
    await page.goto(`${base}/#/sweep/${sweepId}`);
    await waitFinished(page, 30000);
    const conv = (await getJson(`/v1/sweeps/${sweepId}/convergence`)).convergence;
    assert(conv.length === 2, `API has ${conv.length} groups`);
    for (const [suffix, rateKey, metric] of [["l", "rate_l", "l_error"], ["m", "rate_m", "m_error"]]) {
      const id = `plot-convergence-${suffix}`;
      const series = await waitSeries(page, id, (s) => ofKind(s, "group").length > 0, "no group lines");
      const lines = ofKind(series, "group");
      assert(lines.length === conv.length, `${lines.length} lines for ${conv.length} groups`);
      assert(new Set(lines.map((s) => s.attrs.group)).size === conv.length, `lines ${lines.map((s) => s.attrs.group)}`);
      assert(ofKind(series, "ref").length === 1 && ofKind(series, "ref")[0].attrs.ref === "slope-2", "no slope-2 reference line");
      // What uPlot shows in its legend, row by row.
      const legend = await page.$$eval(`#${id} .u-legend tr.u-series[data-kind="group"]`, (trs) => trs.map((tr) => [tr.dataset.group, tr.textContent]));
      assert(legend.length === conv.length, `${legend.length} legend rows`);
      for (const g of conv) {
        const label = `method=${g.group.method}`;
        const cfl = `cfl=${g.group.cfl}`;
        const line = lines.find((s) => s.attrs.group.includes(label) && s.attrs.group.includes(cfl));
        assert(line, `no line for ${label}, ${cfl} in ${JSON.stringify(lines.map((s) => s.attrs.group))}`);
        const want = `fit ${fmtRate(g[rateKey].fit)}, eq.42 ${fmtRate(g[rateKey].endpoints)}`;
        const row = legend.find(([grp]) => grp === line.attrs.group);
        assert(row && row[1].includes(want), `legend "${row && row[1]}" lacks "${want}"`);
        // The observed order against dx with its 95 % interval, as the API gives it
        // (three spacings: an interval), and the asymptotic verdict.
        const o = g["order_" + suffix];
        const wantOrder = `order ${fmtRate(o.fit)} [${fmtRate(o.ci95[0])}, ${fmtRate(o.ci95[1])}]`;
        assert(row[1].includes(wantOrder), `legend "${row[1]}" lacks "${wantOrder}"`);
        assert(line.attrs.order === String(o.fit) && line.attrs.orderLo === String(o.ci95[0]) && line.attrs.orderHi === String(o.ci95[1]),
          `legend order ${line.attrs.order} [${line.attrs.orderLo}, ${line.attrs.orderHi}], API ${JSON.stringify(o)}`);
        assert(line.attrs.asymptotic === String(g.asymptotic.in_range), `asymptotic ${line.attrs.asymptotic}, API ${g.asymptotic.in_range}`);
        assert(row[1].includes("not in the asymptotic range") === (g.asymptotic.in_range === false), `legend "${row[1]}" and asymptotic ${g.asymptotic.in_range}`);
        // At full precision too (two decimals cannot tell fit from eq. 42 here).
        assert(line.attrs.rateFit === String(g[rateKey].fit) && line.attrs.rateEq42 === String(g[rateKey].endpoints),
          `legend rates ${line.attrs.rateFit} / ${line.attrs.rateEq42}, API ${g[rateKey].fit} / ${g[rateKey].endpoints}`);
        // The line goes through the API's points.
        const pts = line.xs.map((x, i) => [x, line.values[i]]).filter(([, v]) => v !== null);
        assert(pts.length === g.points.length, `${pts.length} points for ${g.points.length}`);
        for (const p of g.points) {
          const at = pts.find(([x]) => x === p.dx);
          assert(at && at[1] === p[metric], `dx ${p.dx}: plotted ${at && at[1]}, API ${p[metric]}`);
        }
      }
      // Each line is on the canvas in its own colour.
      const px = await pixelsOf(page, id, lines.map((s) => s.stroke));
      assert(px.every((n) => n > 30), `pixels per line colour ${px} (${lines.map((s) => s.stroke)})`);
    }
    const csv = await page.getAttribute("#csv-link", "href");
    assert(csv === `/v1/sweeps/${sweepId}/results?format=csv`, `csv link ${csv}`);
    // One CFL per dx and nothing diverged: no CFL lines, no stability map.
    assert((await page.locator("#plot-cfl-l .empty").count()) === 1, "CFL plot drawn from one CFL value");
    assert(await page.locator("#stability-figure").isHidden(), "stability map shown for a sweep without one");
    const pareto = await waitSeries(page, "plot-pareto", (s) => ofKind(s, "front").length === 1, "no Pareto front");
    const front = ofKind(pareto, "front")[0], dominated = ofKind(pareto, "dominated")[0];
    assert(nonNull(front.values).length >= 1 && nonNull(front.values).length + nonNull(dominated.values).length === 6,
      `front ${nonNull(front.values).length}, dominated ${nonNull(dominated.values).length} of 6`);
    await page.screenshot({ path: path.join(artifacts, "convergence-desktop.png"), fullPage: true });
  });

  // The page's number formats, restated: what the tables must show for the API's values.
  const fmt6 = (v) => (Number.isSafeInteger(v) ? String(v) : Math.abs(v) < 1e-3 || Math.abs(v) >= 1e5 ? v.toExponential(5) : String(Number(v.toPrecision(6))));
  const fmt4 = (v) => (Number.isSafeInteger(v) ? String(v) : Math.abs(v) < 1e-3 || Math.abs(v) >= 1e5 ? v.toExponential(3) : String(Number(v.toPrecision(4))));
  const order3 = (v) => (v === null || v === undefined ? "n/a" : v.toFixed(3));
  const orderCi = (v, ci) => order3(v) + (ci ? ` [${order3(ci[0])}, ${order3(ci[1])}]` : "");
  const pct = (v) => (v === null || v === undefined ? "n/a" : (100 * v).toPrecision(3) + " %");
  // The convergence card's tables as shown: rows of {key: [text, data-value, data-ci95]} with the row's data-*.
  const tableOf = (page, id) => page.$$eval(`#${id} tbody tr`, (trs) => trs.map((tr) => ({
    attrs: Object.assign({}, tr.dataset),
    cells: Object.fromEntries([...tr.cells].map((td) => [td.dataset.key, { text: td.textContent, value: td.dataset.value, ci95: td.dataset.ci95 }])),
  })));

  let verifyId = null;
  await check("convergence with uncertainty: least-squares line and 95 % band per group, orders, self-convergence and a GCI table per probe as the API gives them", async () => {
    // Two probes of the Table 1 pulse on four spacings (r21 = 1.2: a flagged ratio),
    // submitted as another client would (the form has no probes).
    const created = await postJson("/v1/sweeps", { name: "verification", case: "pulse",
      scene: { output: { probes: [{ x: 83.0, t: 0.25 }, { x: 88.5, t: 0.25 }] } },
      grid: { dx: [0.05, 0.06, 0.08, 0.12], cfl: [0.5], method: ["cspm", "sph"] } });
    verifyId = created.id;
    await page.goto(`${base}/#/sweep/${created.id}`);
    await waitFinished(page, 120000);
    const conv = (await getJson(`/v1/sweeps/${created.id}/convergence`)).convergence;
    assert(conv.length === 2 && conv.every((g) => g.points.length === 4 && g.gci.length === 2 && g.self && g.order_l.ci95), `API groups ${JSON.stringify(conv.map((g) => [g.group, g.points.length, g.gci.length]))}`);
    for (const [suffix, metric] of [["l", "l_error"], ["m", "m_error"]]) {
      const id = `plot-convergence-${suffix}`;
      const series = await waitSeries(page, id, (s) => ofKind(s, "group").length === 2 && ofKind(s, "ci-hi").length === 2, "no group lines with bands");
      const bands = await page.evaluate((id) => window.cspmDashboard.plots.get(id).cspmBands, id);
      for (const g of conv) {
        const label = Object.keys(g.group).sort().map((k) => `${k}=${g.group[k]}`).join(", ");
        const o = g["order_" + suffix];
        const byKind = (kind) => series.find((s) => s.attrs.kind === kind && s.attrs.group === label);
        const [line, fit, hi, lo] = ["group", "fit", "ci-hi", "ci-lo"].map(byKind);
        assert(line && fit && hi && lo, `${label}: series ${JSON.stringify(series.map((s) => [s.attrs.kind, s.attrs.group]))}`);
        // Companions of the line: no legend entry of their own.
        for (const c of [fit, hi, lo]) assert(c.attrs.legend === "hidden", `${c.label} has a legend entry`);
        const at = (s) => g.points.map((p) => s.values[s.xs.indexOf(p.dx)]);
        const f = at(fit), u = at(hi), l = at(lo);
        assert(f.every((v) => v > 0) && u.every((v) => v > 0) && l.every((v) => v > 0), `${label} ${metric}: fit ${f}, band ${l} .. ${u}`);
        // The line has the API's order as its slope and is the least-squares line
        // through the API's points (its residuals in ln E sum to zero).
        const n = g.points.length, lx = g.points.map((p) => Math.log(p.dx));
        const slope = Math.log(f[n - 1] / f[0]) / (lx[n - 1] - lx[0]);
        assert(Math.abs(slope - o.fit) < 1e-9, `${label} ${metric}: line slope ${slope}, API order ${o.fit}`);
        const resid = g.points.reduce((a, p, i) => a + Math.log(p[metric] / f[i]), 0);
        assert(Math.abs(resid) < 1e-9, `${label} ${metric}: residuals sum to ${resid}`);
        // The band: the mean response's 95 % interval, whose half-width in ln E is
        // (half the order's interval) sqrt(Sxx / n + (ln dx - mean)^2).
        const mx = lx.reduce((a, v) => a + v, 0) / n, sxx = lx.reduce((a, v) => a + (v - mx) ** 2, 0), half = (o.ci95[1] - o.ci95[0]) / 2;
        g.points.forEach((p, i) => {
          const w = half * Math.sqrt(sxx / n + (lx[i] - mx) ** 2);
          assert(Math.abs(Math.log(u[i] / f[i]) - w) < 1e-9 && Math.abs(Math.log(f[i] / l[i]) - w) < 1e-9,
            `${label} ${metric} dx ${p.dx}: band ${l[i]} .. ${u[i]} around ${f[i]}, want half-width ${w} in ln E`);
        });
        const si = series.indexOf(hi), sl = series.indexOf(lo), sg = series.indexOf(line);
        assert(bands.some((b) => b.hi === si && b.lo === sl && b.follows === sg), `no band between ${si} and ${sl}: ${JSON.stringify(bands)}`);
      }
      // The bands are filled: pixels of each group's fill (its colour at alpha 0x2e over white).
      const fills = ofKind(series, "group").map((s) => {
        const [r, gg, b] = [1, 3, 5].map((i) => parseInt(s.stroke.slice(i, i + 2), 16));
        return "#" + [r, gg, b].map((c) => Math.round(255 + (c - 255) * 0x2e / 255).toString(16).padStart(2, "0")).join("");
      });
      const px = await pixelsOf(page, id, fills);
      assert(px.some((n) => n > 100), `band fill pixels ${px} (${fills})`);
      // Hiding a line hides its fit and band with it.
      await page.click(`#${id} .u-legend tr.u-series[data-kind="group"] >> nth=1`);
      const after = await seriesOf(page, id);
      const hidden = after.filter((s) => s.attrs.group === ofKind(series, "group")[1].attrs.group);
      assert(hidden.length === 4 && hidden.every((s) => s.show === false), `after hiding: ${JSON.stringify(hidden.map((s) => [s.attrs.kind, s.show]))}`);
      await page.click(`#${id} .u-legend tr.u-series[data-kind="group"] >> nth=1`);
    }
    // Orders per group, with self-convergence.
    const orders = await tableOf(page, "orders-table");
    assert(orders.length === conv.length, `${orders.length} order rows for ${conv.length} groups`);
    for (const g of conv) {
      const label = Object.keys(g.group).sort().map((k) => `${k}=${g.group[k]}`).join(", ");
      const row = orders.find((r) => r.attrs.group === label);
      assert(row, `no orders row for ${label}`);
      for (const s of ["l", "m"]) {
        const o = g["order_" + s], c = row.cells["order_" + s];
        assert(c.value === String(o.fit) && c.ci95 === JSON.stringify(o.ci95) && c.text === orderCi(o.fit, o.ci95), `${label} order_${s}: "${c.text}" (${c.value}, ${c.ci95}), API ${JSON.stringify(o)}`);
      }
      const self = row.cells.self;
      assert(self.value === String(g.self.order) && self.ci95 === JSON.stringify(g.self.ci95) &&
        self.text.startsWith(`${orderCi(g.self.order, g.self.ci95)} over ${g.self.points} grids, ${g.self.probes} common points`), `${label} self: "${self.text}", API ${JSON.stringify(g.self)}`);
      assert(row.cells.asymptotic.value === String(g.asymptotic.in_range) && row.cells.asymptotic.text.includes(g.asymptotic.reason), `${label} asymptotic "${row.cells.asymptotic.text}"`);
    }
    // The GCI per probe: every field the API gives, shown and kept at full precision.
    const gci = await tableOf(page, "gci-table");
    assert(gci.length === 4, `${gci.length} GCI rows`);
    const heads = await page.$$eval("#gci-table thead th", (ths) => ths.map((th) => th.dataset.key).filter(Boolean));
    assert(JSON.stringify(heads) === JSON.stringify(["x", "t", "finest", "extrapolated", "p_exact", "p", "e_a", "e_ext", "gci_fine", "r21", "r32", "flags", "least_squares"]), `GCI columns ${heads}`);
    let flagged = 0;
    for (const g of conv) {
      const label = Object.keys(g.group).sort().map((k) => `${k}=${g.group[k]}`).join(", ");
      for (const p of g.gci) {
        const row = gci.find((r) => r.attrs.group === label && r.attrs.probe === String(p.probe));
        assert(row, `no GCI row for ${label} probe ${p.probe}`);
        const want = { x: fmt6(p.x), t: fmt6(p.t), finest: fmt6(p.finest), extrapolated: fmt6(p.extrapolated), p_exact: fmt6(p.p_exact), p: order3(p.p),
          e_a: pct(p.e_a), e_ext: pct(p.e_ext), gci_fine: pct(p.gci_fine), r21: fmt4(p.r21), r32: fmt4(p.r32), flags: p.flags.length ? p.flags.join(", ") : "none" };
        for (const [k, text] of Object.entries(want)) {
          const c = row.cells[k];
          const raw = k === "flags" ? JSON.stringify(p.flags) : String(p[k]);
          assert(c && c.text === text && c.value === raw, `${label} probe ${p.probe} ${k}: "${c && c.text}" (${c && c.value}), want "${text}" (${raw})`);
        }
        const ls = p.least_squares;
        assert(ls && row.cells.least_squares.text === `${order3(ls.p)}, ${fmt6(ls.extrapolated)}, ${pct(ls.gci_fine)} (${ls.grids} grids)`, `least squares "${row.cells.least_squares.text}", API ${JSON.stringify(ls)}`);
        if (p.flags.includes("ratio-below-1.3")) flagged++;
      }
    }
    assert(flagged === 4, `${flagged} GCI rows flagged for r21 = 1.2`);
    assert(await page.locator("#gci-table tbody tr.doubtful").count() === 4, "flagged rows not marked doubtful");
    // Both groups are in the asymptotic range here: no warning.
    assert(conv.every((g) => g.asymptotic.in_range === true), `verdicts ${conv.map((g) => g.asymptotic.in_range)}`);
    assert(await page.locator("#asymptotic-warning").isHidden(), "asymptotic warning shown for groups in range");
    assert((await getJson(`/v1/sweeps/${created.id}/convergence`)).orders !== undefined || await page.locator("#space-time").isHidden(), "space and time orders shown without any");
    await page.locator("#convergence-card").screenshot({ path: path.join(artifacts, "verification-desktop.png") });
  });

  await check("a group outside the asymptotic range is warned about; no exact value, no exact column; space and time orders when the body has them (a stand-in answer of the API's shape)", async () => {
    assert(verifyId !== null, "no verification sweep");
    const answer = await getJson(`/v1/sweeps/${verifyId}/convergence`);
    const g = answer.convergence[1];
    g.asymptotic = { in_range: false, local_orders: [1.2, 1.9], reason: "stand-in: local orders 1.2 and 1.9 disagree" };
    for (const grp of answer.convergence) for (const p of grp.gci) p.p_exact = null;
    g.self = null;
    g.order_l.ci95 = null;
    g.order_l.reason = "stand-in: no interval";
    // DESIGN.md's orders in space and in time, beside the groups.
    answer.orders_by_group = [];
    answer.orders = { space: { fit: 2.0012, ci95: [1.9911, 2.0113], endpoints: 2.001, points: 12, reason: null },
      time: { fit: 1.9876, ci95: null, endpoints: 1.98, points: 2, reason: "stand-in: two points" } };
    const pattern = new RegExp(`/v1/sweeps/${verifyId}/convergence$`);
    await page.route(pattern, (route) => route.fulfill({ status: 200, contentType: "application/json", body: JSON.stringify(answer) }));
    try {
      await page.goto(`${base}/#/sweep/${verifyId}`);
      await page.reload();
      await page.waitForSelector("#asymptotic-warning:not([hidden])", { timeout: 10000 });
      const label = Object.keys(g.group).sort().map((k) => `${k}=${g.group[k]}`).join(", ");
      const items = await page.$$eval("#asymptotic-warning li", (lis) => lis.map((li) => [li.dataset.group, li.textContent]));
      assert(items.length === 1 && items[0][0] === label && items[0][1].includes(g.asymptotic.reason), `warning ${JSON.stringify(items)}`);
      const series = await waitSeries(page, "plot-convergence-l", (s) => ofKind(s, "group").length === 2, "no lines");
      const line = ofKind(series, "group").find((s) => s.attrs.group === label);
      assert(line.legend.includes("not in the asymptotic range") && line.attrs.asymptotic === "false", `legend "${line.legend}"`);
      // No interval: a line but no band for that group's l_error.
      assert(series.some((s) => s.attrs.kind === "fit" && s.attrs.group === label) && !series.some((s) => s.attrs.kind === "ci-hi" && s.attrs.group === label), "band drawn without an interval");
      const heads = await page.$$eval("#gci-table thead th", (ths) => ths.map((th) => th.dataset.key).filter(Boolean));
      assert(!heads.includes("p_exact"), `exact column without exact values: ${heads}`);
      const orders = await tableOf(page, "orders-table");
      const row = orders.find((r) => r.attrs.group === label);
      assert(row.cells.self.value === "null" && row.cells.self.text.startsWith("n/a"), `self "${row.cells.self.text}"`);
      assert(row.cells.order_l.ci95 === "null" && row.cells.order_l.text.includes("stand-in: no interval"), `order_l "${row.cells.order_l.text}"`);
      assert(row.cells.asymptotic.text.startsWith("no: "), `asymptotic "${row.cells.asymptotic.text}"`);
      const st = await page.$$eval("#space-time [data-key]", (ss) => ss.map((x) => [x.dataset.key, x.dataset.value, x.dataset.ci95, x.textContent]));
      assert(await page.isVisible("#space-time") && JSON.stringify(st) === JSON.stringify([
        ["space", "2.0012", "[1.9911,2.0113]", "order in space 2.001 [1.991, 2.011], 12 points"],
        ["time", "1.9876", "null", "order in time 1.988 (stand-in: two points), 2 points"]]), `space and time ${JSON.stringify(st)}`);
    } finally {
      await page.unroute(pattern);
    }
  });

  await check("a sweep of many groups: a picker chooses the groups the log-log plot draws (first 8 by default); the observed order with its interval against CFL, one line per method", async () => {
    const id = await submitThroughForm(page, { name: "many groups", case: "pulse", dx: "0.1,0.14,0.2", cfl: "0.2,0.3,0.4,0.5,0.6", method: "cspm,sph" });
    await waitFinished(page, 120000);
    const conv = (await getJson(`/v1/sweeps/${id}/convergence`)).convergence;
    assert(conv.length === 10 && conv.every((g) => g.points.length === 3 && g.order_l.ci95), `API groups ${conv.length}`);
    const labels = conv.map((g) => Object.keys(g.group).sort().map((k) => `${k}=${g.group[k]}`).join(", "));
    const lines = async () => ofKind((await seriesOf(page, "plot-convergence-l")) || [], "group").map((s) => s.attrs.group);
    const picker = () => page.$$eval("#group-picker-list input", (bs) => bs.map((b) => [b.dataset.group, b.checked]));
    const boxes = await picker();
    assert(JSON.stringify(boxes) === JSON.stringify(labels.map((l, i) => [l, i < 8])), `picker ${JSON.stringify(boxes)}`);
    assert((await page.textContent("#group-picker-summary")).startsWith("groups drawn: 8 of 10"), "summary");
    await waitSeries(page, "plot-convergence-l", (s) => ofKind(s, "group").length === 8, "not 8 lines by default");
    assert(JSON.stringify(await lines()) === JSON.stringify(labels.slice(0, 8)), `lines ${await lines()}`);
    await page.click("#group-picker summary");
    await page.click("#pick-all");
    assert(JSON.stringify(await lines()) === JSON.stringify(labels), `after "all": ${await lines()}`);
    await page.uncheck(`#group-picker-list input[data-group="${labels[2]}"]`);
    assert(JSON.stringify(await lines()) === JSON.stringify(labels.filter((_, i) => i !== 2)), `after unchecking ${labels[2]}: ${await lines()}`);
    for (const suffix of ["l", "m"]) {
      const s = await seriesOf(page, `plot-convergence-${suffix}`);
      assert(!s.some((x) => x.attrs.group === labels[2]), `plot-convergence-${suffix} still draws ${labels[2]}`);
    }
    await page.click("#pick-none");
    assert(await page.evaluate(() => !window.cspmDashboard.plots.get("plot-convergence-l")), "a plot with nothing picked");
    assert((await page.textContent("#plot-convergence-l")).includes("no group picked"), "no word on an empty pick");
    await page.click("#pick-first");
    assert(JSON.stringify(await lines()) === JSON.stringify(labels.slice(0, 8)), `after "first 8": ${await lines()}`);
    // Space and time orders apart, one line per method, as the API fits them.
    const body = await getJson(`/v1/sweeps/${id}/convergence`);
    assert(body.orders === null && body.orders_by_group.length === 2, `orders ${JSON.stringify(body.orders_by_group)}`);
    await page.waitForSelector("#space-time:not([hidden])", { timeout: 10000 });
    const shown = await page.$$eval("#space-time .space-time-entry", (es) => es.map((e) =>
      [e.dataset.group, ...[...e.querySelectorAll("[data-key]")].map((s) => [s.dataset.key, Number(s.dataset.value), s.dataset.ci95 || "null"])]));
    const want = body.orders_by_group.map((o) => [Object.keys(o.group).sort().map((k) => `${k}=${o.group[k]}`).join(", "),
      ["space", o.space.fit, JSON.stringify(o.space.ci95)], ["time", o.time.fit, JSON.stringify(o.time.ci95)]]);
    assert(JSON.stringify(shown) === JSON.stringify(want), `space and time shown ${JSON.stringify(shown)}, API ${JSON.stringify(want)}`);
    // The order against CFL: one line per method through each group's order, with its interval.
    await page.waitForSelector("#orders-card:not([hidden])", { timeout: 10000 });
    const keys = await page.$$eval("#order-plots figure", (fs) => fs.map((f) => f.dataset.key));
    assert(JSON.stringify(keys) === '["cfl"]', `order plots against ${keys}`);
    for (const suffix of ["l", "m"]) {
      await page.selectOption("#order-metric", suffix);
      const series = await waitSeries(page, "plot-order-cfl", (s) => ofKind(s, "order").length === 2 && s[0].attrs.metric === `${suffix}_error`, `no ${suffix}_error order lines`);
      const bands = await page.evaluate(() => window.cspmDashboard.plots.get("plot-order-cfl").cspmBands);
      for (const method of ["cspm", "sph"]) {
        const want = conv.filter((g) => g.group.method === method).sort((a, b) => a.group.cfl - b.group.cfl).map((g) => g["order_" + suffix]);
        const cfls = conv.filter((g) => g.group.method === method).map((g) => g.group.cfl).sort((a, b) => a - b);
        const pick = (kind) => series.find((x) => x.attrs.kind === kind && x.attrs.line === `method=${method}`);
        const [line, hi, lo] = ["order", "ci-hi", "ci-lo"].map(pick);
        assert(line && hi && lo, `method=${method}: ${JSON.stringify(series.map((x) => [x.attrs.kind, x.attrs.line]))}`);
        const at = (x) => cfls.map((c) => x.values[x.xs.indexOf(c)]);
        assert(JSON.stringify(at(line)) === JSON.stringify(want.map((o) => o.fit)), `${method} ${suffix}: order ${at(line)}, API ${want.map((o) => o.fit)}`);
        assert(JSON.stringify(at(hi)) === JSON.stringify(want.map((o) => o.ci95[1])) && JSON.stringify(at(lo)) === JSON.stringify(want.map((o) => o.ci95[0])), `${method} ${suffix}: interval ${at(lo)} .. ${at(hi)}`);
        assert(bands.some((b) => b.hi === series.indexOf(hi) && b.lo === series.indexOf(lo) && b.whiskers), `no error bars for ${method}`);
      }
    }
    await page.selectOption("#order-metric", "l");
    await page.locator("#orders-card").screenshot({ path: path.join(artifacts, "orders-desktop.png") });
  });

  await check("a 2,000-point sweep of 40 groups (stand-in answers of the API's shapes) is drawn (its time logged): 8 groups on the log-log plot, the order against CFL per method, every row in the table", async () => {
    const id = 424242;
    const dxs = Array.from({ length: 50 }, (_, i) => Number((0.02 * Math.pow(10, i / 49)).toPrecision(6)));
    const cfls = Array.from({ length: 20 }, (_, i) => Number((0.05 * (i + 1)).toFixed(2)));
    const methods = ["cspm", "sph"];
    const err = (dx, cfl, m) => (m === "cspm" ? 5 : 6) * dx * dx * (1 + 0.1 * cfl);
    const rows = [];
    for (const dx of dxs) for (const cfl of cfls) for (const method of methods) {
      const n = rows.length;
      rows.push({ job_id: 1000000 + n, ordinal: n, params: { cfl, dx, method }, status: "succeeded", l_error: err(dx, cfl, method), m_error: 10 * err(dx, cfl, method),
        wall_s: 0.001 / dx, steps: 1000, particles: Math.round(200 / dx) + 1, dx_run: dx, cfl_run: cfl, attempt: 1, reused: false });
    }
    const order = (p) => ({ fit: p, ci95: [p - 0.01, p + 0.01], endpoints: p, points: 50, reason: null });
    const groups = [];
    for (const cfl of cfls) for (const method of methods) {
      const p = method === "cspm" ? 2 - cfl / 10 : 1.8 + cfl / 10;
      groups.push({ group: { cfl, method }, points: dxs.slice().reverse().map((dx) => ({ dx, particles: Math.round(200 / dx) + 1, l_error: err(dx, cfl, method), m_error: 10 * err(dx, cfl, method) })),
        rate_l: { fit: p, endpoints: p }, rate_m: { fit: p, endpoints: p }, order_l: order(p), order_m: order(p + 0.001),
        asymptotic: { in_range: true, local_orders: [], reason: "stand-in" }, gci: [], self: null, excluded: [] });
    }
    const bodies = {
      "": { id, name: "2000 points", spec: { case: "pulse", grid: { dx: dxs, cfl: cfls, method: methods } }, priority: 0, created_at: Date.now(), total: 2000,
        counts: { queued: 0, running: 0, succeeded: 2000, diverged: 0, failed: 0, cancelled: 0 }, progress: 1, finished: true },
      "/results": { sweep_id: id, results: rows },
      "/convergence": { sweep_id: id, convergence: groups },
      "/stability": { sweep_id: id, key: "numerics.cfl", search: null, groups: [] },
    };
    const sweepPattern = new RegExp(`/v1/sweeps/${id}(/[a-z]+)?(\\?.*)?$`), jobPattern = /\/v1\/jobs\/1\d{6}(\?.*)?$/;
    await page.route(sweepPattern, (route) => {
      const m = new URL(route.request().url()).pathname.match(/\/v1\/sweeps\/\d+(\/[a-z]+)?$/);
      return route.fulfill({ status: 200, contentType: "application/json", body: JSON.stringify(bodies[m[1] || ""]) });
    });
    await page.route(jobPattern, (route) => route.fulfill({ status: 200, contentType: "application/json", body: JSON.stringify({ id: 1000000, status: "succeeded", result: { report: { snapshots: [] } } }) }));
    try {
      await page.goto(base + "/#/");
      await page.waitForSelector("#sweep-list");
      const t0 = Date.now();
      await page.goto(`${base}/#/sweep/${id}`);
      await waitSeries(page, "plot-convergence-l", (s) => ofKind(s, "group").length === 8, "not 8 lines");
      await waitSeries(page, "plot-order-cfl", (s) => ofKind(s, "order").length === 2 && ofKind(s, "order").every((l) => nonNull(l.values).length === 20), "not two order lines of 20 points");
      await page.waitForFunction(() => document.querySelectorAll("#results-table tbody tr").length === 2000, null, { timeout: 10000 });
      const ms = Date.now() - t0;
      console.log(`     2,000-point page drawn in ${ms} ms`);
      console.log(`     2,000 points: page drawn in ${ms} ms (logged, not asserted)`);
      assert(await page.locator("#group-picker-list input").count() === 40 && await page.locator("#group-picker-list input:checked").count() === 8, "picker not 40 groups, 8 picked");
      const filterStart = Date.now();
      await page.fill("#results-filter", "sph");
      await page.waitForFunction(() => document.querySelectorAll("#results-table tbody tr").length === 1000, null, { timeout: 10000 });
      const filterMs = Date.now() - filterStart;
      console.log(`     filtered 2,000 rows in ${filterMs} ms`);
      console.log(`     filtering took ${filterMs} ms (logged, not asserted)`);
      await page.fill("#results-filter", "");
    } finally {
      await page.unroute(sweepPattern);
      await page.unroute(jobPattern);
    }
  });

  await check("results table and plot legends show integers whole (particles, steps above 10,000), other numbers to 4 figures", async () => {
    // One short run at dx 0.01 (200 m of fluid: 20,001 particles) and CFL 0.1 to
    // 0.0301 s (10,234 steps), submitted as another client would; 4 significant
    // figures would show 20000 and 10230.
    const created = await postJson("/v1/sweeps", { name: "integers", case: "pulse", grid: { dx: [0.01], cfl: [0.1] },
      scene: { numerics: { t_end: 0.0301 }, output: { times: [0.0301] } } });
    await page.goto(`${base}/#/sweep/${created.id}`);
    await waitFinished(page, 60000);
    const rows = (await getJson(`/v1/sweeps/${created.id}/results`)).results;
    assert(rows.length === 1 && rows[0].status === "succeeded", `rows ${JSON.stringify(rows)}`);
    const r = rows[0];
    assert(r.particles > 10000 && r.particles % 10 !== 0 && r.steps > 10000 && r.steps % 10 !== 0,
      `this run has ${r.particles} particles and ${r.steps} steps: not integers 4 figures would round`);
    const table = await page.$$eval("#results-table tr", (trs) => {
      const keys = [...trs[0].cells].map((th) => th.dataset.key);
      return trs.slice(1).map((tr) => Object.fromEntries([...tr.cells].map((td, i) => [keys[i], td.textContent])));
    });
    assert(table.length === 1, `${table.length} table rows`);
    const shown = table[0];
    const bad = [];
    for (const [key, v] of [["job_id", r.job_id], ["params.dx", r.params.dx], ["params.cfl", r.params.cfl], ["steps", r.steps],
      ["particles", r.particles], ["attempt", r.attempt], ["l_error", r.l_error], ["m_error", r.m_error], ["wall_s", r.wall_s]]) {
      const text = shown[key];
      assert(typeof v === "number" && text !== undefined, `${key}: API ${v}, table "${text}"`);
      // An integer whole; any other number to at least 4 significant figures, compactly.
      const fine = Number.isInteger(v) ? text === String(v) : Math.abs(Number(text) - v) <= 5e-4 * Math.abs(v) && text.length <= 10;
      if (!fine) bad.push(`table ${key} "${text}" for ${v}`);
    }
    // uPlot's legend (the cursor's values) and axis ticks, through the functions the page gave it.
    const legend = await page.evaluate(() => {
      const u = window.cspmDashboard.plots.get("plot-convergence-l");
      const y = u.series[1].value, x = u.series[0].value, ticks = u.axes[0].values;
      return { y: [y(u, 10001), y(u, 21250), y(u, 0.0249213), y(u, 1.234e-5)], x: [x(u, 10001), x(u, 149.96)],
        ticks: typeof ticks === "function" ? ticks(u, [10250, 0.02, 150]) : null };
    });
    if (JSON.stringify(legend.y) !== JSON.stringify(["10001", "21250", "0.02492", "1.234e-5"])) bad.push(`legend values ${JSON.stringify(legend.y)} for 10001, 21250, 0.0249213, 1.234e-5`);
    if (JSON.stringify(legend.x) !== JSON.stringify(["10001", "149.96"])) bad.push(`legend x ${JSON.stringify(legend.x)} for 10001, 149.96`);
    if (legend.ticks !== null && JSON.stringify(legend.ticks) !== JSON.stringify(["10250", "0.02", "150"])) bad.push(`ticks ${JSON.stringify(legend.ticks)} for 10250, 0.02, 150`);
    assert(bad.length === 0, bad.join("; "));
  });

  await check("a finished sweep's page keeps polling: a rerun started elsewhere shows up", async () => {
    await page.goto(`${base}/#/sweep/${sweepId}`);
    await waitFinished(page, 30000);
    const before = await page.$$eval("#results-table tbody tr", (trs) => trs.map((tr) => tr.dataset.attempt));
    assert(before.length === 6 && before.every((a) => a === "1"), `attempts before ${before}`);
    // Not through the page: as another client would.
    const r = await postJson(`/v1/sweeps/${sweepId}/rerun`, { select: "all" });
    assert(r.queued === 6, `queued ${r.queued}`);
    await page.waitForFunction(() => {
      const trs = [...document.querySelectorAll("#results-table tbody tr")];
      return trs.length === 6 && trs.every((tr) => tr.dataset.attempt === "2");
    }, null, { timeout: 60000 });
    await page.waitForSelector('#sweep-status[data-finished="true"]', { timeout: 30000 });
  });

  await check("results table sorts and filters; plots follow the window's width; the page works on a phone", async () => {
    await page.click('#results-table th[data-key="l_error"]');
    await page.click('#results-table th[data-key="l_error"]');
    const errs = await page.$$eval("#results-table tbody tr", (trs) => trs.map((tr) => Number(tr.cells[[...tr.closest("table").tHead.rows[0].cells].findIndex((th) => th.dataset.key === "l_error")].textContent)));
    assert(errs.every((v, i) => i === 0 || errs[i - 1] >= v), `not sorted descending: ${errs}`);
    await page.fill("#results-filter", "sph");
    const n = await page.locator("#results-table tbody tr").count();
    assert(n === 3, `filter 'sph' left ${n} rows`);
    await page.fill("#results-filter", "");

    const widthOf = () => page.evaluate(() => {
      const u = window.cspmDashboard.plots.get("plot-convergence-l");
      return [u.width, document.getElementById("plot-convergence-l").clientWidth];
    });
    const [wide, wideBox] = await widthOf();
    assert(wide === wideBox, `plot ${wide}px in a ${wideBox}px box`);
    await page.setViewportSize({ width: 700, height: 900 });
    await page.waitForFunction((w) => {
      const u = window.cspmDashboard.plots.get("plot-convergence-l");
      return u.width !== w && u.width === document.getElementById("plot-convergence-l").clientWidth;
    }, wide, { timeout: 10000 }).catch(async () => { throw new Error(`after resize: ${await widthOf()} (was ${wide})`); });
    await page.setViewportSize({ width: 1280, height: 900 });

    const phone = await launch({ viewport: { width: 390, height: 844 }, deviceScaleFactor: 2, isMobile: true, hasTouch: true });
    const p2 = await phone.newPage();
    await p2.goto(`${base}/#/sweep/${sweepId}`);
    await waitFinished(p2, 30000);
    await waitSeries(p2, "plot-convergence-l", (s) => ofKind(s, "group").length === 2, "no lines on the phone");
    const overflow = await p2.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    assert(overflow <= 1, `page is ${overflow}px wider than the phone`);
    const plotWidth = await p2.$eval("#plot-convergence-l .uplot", (s) => s.getBoundingClientRect().width);
    assert(plotWidth > 250 && plotWidth <= 390, `plot is ${plotWidth}px wide on the phone`);
    await p2.screenshot({ path: path.join(artifacts, "convergence-phone.png"), fullPage: true });
    await p2.goto(`${base}/#/`);
    await p2.waitForSelector("tr.sweep-row");
    const listOverflow = await p2.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    assert(listOverflow <= 1, `sweeps list is ${listOverflow}px wider than the phone`);
    await p2.screenshot({ path: path.join(artifacts, "sweeps-phone.png"), fullPage: true });
    await phone.close();
  });

  let fieldsSweep = null;
  await check("pressure against the exact solution for a sweep that stores fields", async () => {
    await page.goto(base + "/#/");
    await page.check("#f-fields");
    const id = await submitThroughForm(page, { name: "fields", case: "soft", dx: "0.2", cfl: "0.5", method: "cspm" });
    fieldsSweep = id;
    const st = await getJson(`/v1/sweeps/${id}`);
    assert(st.spec.scene && st.spec.scene.output && st.spec.scene.output.fields === true, `spec ${JSON.stringify(st.spec)}`);
    await waitFinished(page, 60000);
    const job = (await getJson(`/v1/sweeps/${id}/results`)).results[0];
    const snaps = (await getJson(`/v1/jobs/${job.job_id}`)).result.report.snapshots;
    assert(snaps.length > 1, `${snaps.length} snapshots`);
    const series = await waitSeries(page, "plot-fields", (s) => ofKind(s, "p").length > 0, "no pressure lines");
    const p = ofKind(series, "p"), exact = ofKind(series, "exact");
    assert(p.length === snaps.length && exact.length === snaps.length, `${p.length} p and ${exact.length} exact lines for ${snaps.length} snapshots`);
    for (const [i, s] of snaps.entries()) {
      // Every particle's pressure, or every k-th above 2000 particles.
      const want = Math.ceil(s.p.length / Math.ceil(s.p.length / 2000));
      const got = nonNull(p[i].values);
      assert(p[i].attrs.snapshot === String(s.t) && got.length === want && got[0] === s.p[0] && nonNull(exact[i].values)[0] === s.p_exact[0],
        `snapshot ${s.t}: ${got.length} points for ${want}, first ${got[0]} for ${s.p[0]}`);
    }
    // A 1D report: the line plot, no 2D maps.
    assert(await page.locator("#map-block").isHidden(), "the 2D maps are shown for a 1D job");
    await page.locator("#plot-fields").screenshot({ path: path.join(artifacts, "fields-desktop.png") });
  });

  let mapSweep = null;
  await check("2D maps of a pulse2d job with fields: canvases of nx by ny, colours by the sign of p and of p - p_exact, colour bars with the JSON's min and max, a cross-section equal to the JSON's row", async () => {
    // The job reports the page reads (a 2D report carries its fields).
    const jobsRead = new Set();
    const onRequest = (r) => { const m = new URL(r.url()).pathname.match(/^\/v1\/jobs\/(\d+)$/); if (m) jobsRead.add(Number(m[1])); };
    page.on("request", onRequest);
    const created = await postJson("/v1/sweeps", { name: "map", case: "pulse2d",
      scene: { domain: { x_min: -10, x_max: 10, y_min: -10, y_max: 10 }, numerics: { t_end: 0.01 }, output: { fields: true, times: [0.005, 0.01] } },
      grid: { "numerics.dx": [0.5, 0.25] } });
    mapSweep = created.id;
    await page.goto(`${base}/#/sweep/${created.id}`);
    await waitFinished(page, 120000);
    const rows = (await getJson(`/v1/sweeps/${created.id}/results`)).results;
    assert(rows.length === 2 && rows.every((r) => r.status === "succeeded"), `rows ${JSON.stringify(rows.map((r) => [r.job_id, r.status]))}`);
    const row = rows.find((r) => r.params["numerics.dx"] === 0.5);
    assert(row, `no dx 0.5 job in ${JSON.stringify(rows.map((r) => r.params))}`);
    await page.selectOption("#job-select", String(row.job_id));
    const job = await getJson(`/v1/jobs/${row.job_id}`);
    const rep = job.result.report, g = rep.grid;
    // What the page reads (issue 39 item 25): positions once, p and p_exact in each.
    const compact = (await getJson(`/v1/jobs/${row.job_id}?fields=compact`)).result.report;
    assert(compact.fields_form === "compact" && compact.snapshots[0].x.length === g.nx * g.ny && compact.snapshots[1].x === undefined
      && compact.snapshots[1].p.length === g.nx * g.ny, "?fields=compact sends the positions once");
    assert(g && g.nx === 41 && g.ny === 41 && g.x_min === -10 && g.y_min === -10 && g.dx === 0.5, `grid ${JSON.stringify(g)}`);
    assert(rep.snapshots.length === 2 && rep.snapshots.every((s) => s.p.length === g.nx * g.ny && s.y.length === s.p.length && s.p_exact.length === s.p.length), "snapshots without fields of nx * ny");
    await page.waitForSelector(`#map-block:not([hidden])[data-snapshot="${rep.snapshots[1].t}"]`, { timeout: 10000 });
    await page.waitForFunction((n) => document.getElementById("map-title").textContent.includes(`job ${n}:`), row.job_id, { timeout: 10000 });
    // The 1D line plot says what the 2D job has instead of drawing a line.
    const fieldsText = await page.textContent("#plot-fields");
    assert(fieldsText.includes("2D run") && fieldsText.includes("41 × 41") && !(await seriesOf(page, "plot-fields")), `plot-fields says "${fieldsText}"`);
    const fmtPage = (vs) => page.evaluate(async (vs) => { const { fmt } = await import("/assets/format.js"); return vs.map((v) => fmt(v)); }, vs);
    const pixels = (id) => page.evaluate((id) => {
      const c = document.getElementById(id);
      return { w: c.width, h: c.height, data: Array.from(c.getContext("2d").getImageData(0, 0, c.width, c.height).data) };
    }, id);
    for (const [i, s] of rep.snapshots.entries()) {
      await page.selectOption("#map-time", String(i));
      await page.waitForSelector(`#map-block[data-snapshot="${s.t}"]`, { timeout: 5000 });
      for (const [id, v] of [["map-p", s.p], ["map-e", s.p.map((p, k) => p - s.p_exact[k])]]) {
        const img = await pixels(id);
        assert(img.w === g.nx && img.h === g.ny, `${id}: canvas ${img.w} x ${img.h} for a grid of ${g.nx} x ${g.ny}`);
        const min = Math.min(...v), max = Math.max(...v), scale = Math.max(-min, max);
        assert(scale > 0, `${id} at t=${s.t}: all zero`);
        // The bar: its ends the symmetric scale, beneath it the field's min and max.
        const bar = await page.$eval(`#${id}-bar`, (b) => Object.fromEntries([...b.querySelectorAll("[data-role]")].map((e) => [e.dataset.role, e.textContent])));
        const want = await fmtPage([min, max, -scale, scale]);
        assert(JSON.stringify([bar.min, bar.max, bar.lo, bar.hi]) === JSON.stringify(want), `${id} at t=${s.t}: bar ${JSON.stringify(bar)}, JSON ${want}`);
        // Particle k = iy * nx + ix is the pixel (ix, ny - 1 - iy): red above 0,
        // blue below, near white at 0, the scale's end at the largest |value|.
        const at = (k) => { const ix = k % g.nx, iy = Math.floor(k / g.nx), o = ((g.ny - 1 - iy) * g.nx + ix) * 4; return img.data.slice(o, o + 4); };
        let signed = 0, wrong = [];
        for (let k = 0; k < v.length; k++) {
          const [r, , b, a] = at(k);
          if (a !== 255) wrong.push([k, "alpha", a]);
          if (Math.abs(v[k]) < 0.05 * scale) continue;
          signed++;
          if (Math.sign(r - b) !== Math.sign(v[k])) wrong.push([k, v[k], r, b]);
        }
        assert(signed > 20 && wrong.length === 0, `${id} at t=${s.t}: ${wrong.length} pixels of ${signed} off their value's sign: ${JSON.stringify(wrong.slice(0, 5))}`);
        const kMax = v.findIndex((x) => Math.abs(x) === scale);
        const end = v[kMax] > 0 ? [0x67, 0x00, 0x1f] : [0x05, 0x30, 0x61];
        assert(JSON.stringify(Array.from(at(kMax)).slice(0, 3)) === JSON.stringify(end), `${id} at t=${s.t}: particle ${kMax} (${v[kMax]}) is ${at(kMax)}, not the scale's end ${end}`);
        const kZero = v.reduce((best, x, k) => (Math.abs(x) < Math.abs(v[best]) ? k : best), 0);
        if (Math.abs(v[kZero]) < 0.002 * scale) assert(Array.from(at(kZero)).slice(0, 3).every((c) => c > 235), `${id}: particle ${kZero} (${v[kZero]}) is ${at(kZero)}, not white`);
      }
      // The layout the pixels were read with: the pulse centre (x = y = 0) is
      // particle 20 * nx + 20 (row by row from y_min, x rising in a row).
      const kc = 20 * g.nx + 20;
      assert(s.x[kc] === 0 && s.y[kc] === 0, `particle ${kc} at ${s.x[kc]}, ${s.y[kc]}`);
    }
    // The cross-section: by default the row through the pulse (wave.y0 = 0: row 20).
    const crossAsJson = async (iy) => {
      await page.waitForSelector(`#map-block[data-row="${iy}"]`, { timeout: 5000 });
      const s = rep.snapshots[Number(await page.inputValue("#map-time"))];
      const series = await waitSeries(page, "plot-map-row", (ss) => ofKind(ss, "p").length === 1 && ofKind(ss, "p")[0].attrs.row === String(iy), `no cross-section of row ${iy}`);
      const p = ofKind(series, "p")[0], e = ofKind(series, "exact")[0];
      const from = iy * g.nx, to = from + g.nx;
      assert(JSON.stringify(p.xs) === JSON.stringify(s.x.slice(from, to)), `row ${iy}: xs ${p.xs.slice(0, 3)}..., JSON ${s.x.slice(from, from + 3)}...`);
      assert(JSON.stringify(p.values) === JSON.stringify(s.p.slice(from, to)), `row ${iy}: p ${p.values.slice(0, 3)}... against the JSON's ${s.p.slice(from, from + 3)}...`);
      assert(e && JSON.stringify(e.values) === JSON.stringify(s.p_exact.slice(from, to)), `row ${iy}: exact ${e && e.values.slice(0, 3)}...`);
      const caption = await page.textContent("#map-row-caption");
      const [y, t] = await fmtPage([g.y_min + iy * g.dx, s.t]);
      assert(caption.includes(`row ${iy} (y = ${y} m)`) && caption.includes(`t = ${t} s`), `caption "${caption}"`);
      return s;
    };
    const last = await crossAsJson(20);
    assert(last.t === rep.snapshots[1].t, `the cross-section is of t=${last.t}`);
    // The slider chooses another row...
    await page.$eval("#map-row", (r) => { r.value = "27"; r.dispatchEvent(new Event("input", { bubbles: true })); });
    await crossAsJson(27);
    // ...a click on a map too (the particle row under the pointer)...
    const box = await page.locator("#map-p").boundingBox();
    await page.locator("#map-p").click({ position: { x: box.width / 2, y: box.height * (g.ny - 1 - 8 + 0.5) / g.ny } });
    await crossAsJson(8);
    assert(await page.inputValue("#map-row") === "8", "the slider does not follow the click");
    // The pointer over the pulse centre reads its values (and moves nothing).
    const before = await page.locator("#map-p").boundingBox();
    await page.locator("#map-p").hover({ position: { x: box.width * 20.5 / 41, y: box.height * 20.5 / 41 } });
    const kc = 20 * g.nx + 20, sl = rep.snapshots[1];
    const [pc, ec] = await fmtPage([sl.p[kc], sl.p[kc] - sl.p_exact[kc]]);
    const hover = await page.textContent("#map-hover");
    assert(hover === `x = 0 m, y = 0 m: p = ${pc} Pa, p - exact = ${ec} Pa`, `hover "${hover}"`);
    const after = await page.locator("#map-p").boundingBox();
    assert(JSON.stringify(after) === JSON.stringify(before), `the map moved under the pointer: ${JSON.stringify(before)} to ${JSON.stringify(after)}`);
    // ...and the row stays through another snapshot and a poll.
    await page.selectOption("#map-time", "0");
    assert((await crossAsJson(8)).t === rep.snapshots[0].t, "not the first snapshot");
    await page.$eval("#map-row", (r) => { r.value = "20"; r.dispatchEvent(new Event("input", { bubbles: true })); });
    await crossAsJson(20);
    await page.locator("#map-block").screenshot({ path: path.join(artifacts, "map-desktop.png") });
    // The sweep's other job (dx 0.25: 81 x 81) draws at its own size; until it is
    // picked its report is not read (the dispersion plot reads no 2D report).
    const other = rows.find((r) => r !== row);
    page.off("request", onRequest);
    assert(!jobsRead.has(other.job_id) || rows[0] === other, `the page read job ${other.job_id}'s report, not shown (read: ${[...jobsRead]})`);
    assert(await page.locator("#dispersion-figure").isHidden(), "a dispersion plot for a 2D sweep");
    await page.selectOption("#job-select", String(other.job_id));
    await page.waitForFunction((n) => document.getElementById("map-title").textContent.includes(`job ${n}:`), other.job_id, { timeout: 10000 });
    const size = await page.$eval("#map-p", (c) => [c.width, c.height]);
    assert(JSON.stringify(size) === "[81,81]", `dx 0.25: canvas ${size}`);
    // On a phone: the maps fit the screen's width, one pixel block per particle still.
    const phone = await launch({ viewport: { width: 390, height: 844 }, deviceScaleFactor: 2, isMobile: true, hasTouch: true });
    try {
      const p2 = await phone.newPage();
      await p2.goto(`${base}/#/sweep/${created.id}`);
      await p2.waitForSelector("#map-block:not([hidden])[data-snapshot]", { timeout: 20000 });
      const fit = await p2.evaluate(() => ({ overflow: document.documentElement.scrollWidth - window.innerWidth,
        maps: ["map-p", "map-e"].map((id) => { const c = document.getElementById(id); return [c.width, c.height, c.getBoundingClientRect().width]; }) }));
      assert(fit.overflow <= 1 && fit.maps.every(([w, h, css]) => css > 200 && css <= 390 && w === h), `phone: ${JSON.stringify(fit)}`);
      await p2.locator("#map-block").screenshot({ path: path.join(artifacts, "map-phone.png") });
    } finally {
      await phone.close();
    }
    // Another sweep's page (1D) leaves none of these maps on screen.
    if (fieldsSweep !== null) {
      await page.goto(`${base}/#/sweep/${fieldsSweep}`);
      assert(await page.locator("#map-block").isHidden(), "the 2D maps stay on another sweep's page");
      await waitFinished(page, 30000);
      await waitSeries(page, "plot-fields", (s) => ofKind(s, "p").length > 0, "no 1D pressure lines");
      assert(await page.locator("#map-block").isHidden(), "the 2D maps on a 1D sweep's page");
    }
    assert(pageErrors.length === 0, `page errors: ${pageErrors.join("; ")}`);
  });

  await check("a 2D job's particles under its pressure map: one dot per particle where the JSON's x and y put it (lattice and relaxed clouds of a grid over numerics.cloud)", async () => {
    const created = await postJson("/v1/sweeps", { name: "cloud", case: "pulse2d",
      scene: { domain: { x_min: -10, x_max: 10, y_min: -10, y_max: 10 }, numerics: { dx: 1.0, t_end: 0.005, seed: 3 }, output: { fields: true, times: [0.005] } },
      grid: { "numerics.cloud": ["lattice", "relaxed"] } });
    await page.goto(`${base}/#/sweep/${created.id}`);
    await waitFinished(page, 120000);
    const rows = (await getJson(`/v1/sweeps/${created.id}/results`)).results;
    assert(rows.length === 2 && rows.every((r) => r.status === "succeeded"), `rows ${JSON.stringify(rows.map((r) => [r.job_id, r.status]))}`);
    for (const cloud of ["relaxed", "lattice"]) {
      const row = rows.find((r) => r.params["numerics.cloud"] === cloud);
      assert(row, `no ${cloud} job in ${JSON.stringify(rows.map((r) => r.params))}`);
      await page.selectOption("#job-select", String(row.job_id));
      await page.waitForFunction((n) => document.getElementById("map-title").textContent.includes(`job ${n}:`), row.job_id, { timeout: 10000 });
      const job = await getJson(`/v1/jobs/${row.job_id}`);
      const g = job.result.report.grid, s = job.result.report.snapshots[job.result.report.snapshots.length - 1];
      const n = g.nx * g.ny;
      assert(g.nx === 21 && g.ny === 21 && s.x.length === n && s.y.length === n && job.result.report.particles === n, `grid ${JSON.stringify(g)}, ${s.x.length} positions`);
      const caption = await page.textContent("#map-cloud-caption");
      assert(caption.includes(`all 21 × 21`) && caption.includes(`${cloud} cloud`) && (cloud === "lattice" || caption.includes("seed 3")), `caption "${caption}"`);
      // The canvas: dark pixels in connected blobs, one per particle, each blob's
      // centre where that particle is (canvas x right, y down from the top row).
      const img = await page.evaluate(() => {
        const c = document.getElementById("map-cloud");
        return { w: c.width, h: c.height, count: Number(c.dataset.count), d: window.cspmDashboard.maps.cloud, data: Array.from(c.getContext("2d").getImageData(0, 0, c.width, c.height).data) };
      });
      const { d } = img;
      assert(img.count === n && d.count === n && d.wx === 21 && d.wy === 21 && img.w === 21 * d.cell && img.h === 21 * d.cell, `drew ${img.count} of ${n} on ${img.w} x ${img.h} (${JSON.stringify(d)})`);
      const dark = (o) => img.data[o] < 100 && img.data[o + 1] < 100 && img.data[o + 2] < 100 && img.data[o + 3] > 200;
      const seen = new Uint8Array(img.w * img.h), blobs = [];
      for (let start = 0; start < img.w * img.h; start++) {
        if (seen[start] || !dark(start * 4)) continue;
        let sx = 0, sy = 0, m = 0;
        const stack = [start];
        seen[start] = 1;
        while (stack.length) {
          const q = stack.pop(), qx = q % img.w, qy = Math.floor(q / img.w);
          sx += qx + 0.5; sy += qy + 0.5; m++;
          for (const [ax, ay] of [[1, 0], [-1, 0], [0, 1], [0, -1]]) {
            const px = qx + ax, py = qy + ay, o = py * img.w + px;
            if (px < 0 || py < 0 || px >= img.w || py >= img.h || seen[o] || !dark(o * 4)) continue;
            seen[o] = 1;
            stack.push(o);
          }
        }
        blobs.push([sx / m, sy / m]);
      }
      assert(blobs.length === n, `${cloud}: ${blobs.length} dots on the canvas for ${n} particles`);
      // Each particle's blob: the one whose centre is nearest where the JSON puts it.
      const at = (k) => [(s.x[k] - (g.x_min - 0.5 * g.dx)) / g.dx * d.cell, ((g.y_min + (g.ny - 0.5) * g.dx) - s.y[k]) / g.dx * d.cell];
      const used = new Set();
      let moved = 0;
      for (let k = 0; k < n; k++) {
        const [px, py] = at(k);
        let best = -1, bd = Infinity;
        blobs.forEach(([bx, by], b) => { const e = Math.hypot(bx - px, by - py); if (e < bd) { bd = e; best = b; } });
        assert(bd < 1 && !used.has(best), `${cloud}: particle ${k} at (${s.x[k]}, ${s.y[k]}): nearest dot ${bd.toFixed(2)} px away${used.has(best) ? ", another particle's" : ""}`);
        used.add(best);
        const ix = k % g.nx, iy = Math.floor(k / g.nx);
        const site = [(ix + 0.5) * d.cell, (g.ny - 0.5 - iy) * d.cell];
        if (Math.hypot(site[0] - px, site[1] - py) > 0.05 * d.cell) moved++;
      }
      // The relaxed cloud is off the lattice (all but the wall rows), the lattice on it.
      const interior = (g.nx - 2) * (g.ny - 2);
      assert(cloud === "relaxed" ? moved > 0.9 * interior : moved === 0, `${cloud}: ${moved} of ${interior} interior particles off their sites`);
      await page.locator("#map-p-figure").screenshot({ path: path.join(artifacts, `cloud-${cloud}-desktop.png`) });
    }
    assert(pageErrors.length === 0, `page errors: ${pageErrors.join("; ")}`);
  });

  await check("a 3D job's fields: the maps draw the layer through wave.z0, nx by ny pixels, coloured by the sign of that layer's p", async () => {
    const created = await postJson("/v1/sweeps", { name: "map3d", case: "pulse3d",
      scene: { numerics: { t_end: 0.004 }, output: { fields: true, times: [0.004] } },
      grid: { "numerics.dx": [1.5] } });
    await page.goto(`${base}/#/sweep/${created.id}`);
    await waitFinished(page, 120000);
    const row = (await getJson(`/v1/sweeps/${created.id}/results`)).results[0];
    assert(row && row.status === "succeeded", `row ${JSON.stringify(row)}`);
    await page.selectOption("#job-select", String(row.job_id));
    const job = await getJson(`/v1/jobs/${row.job_id}`);
    const rep = job.result.report, g = rep.grid, s = rep.snapshots[rep.snapshots.length - 1];
    assert(g && g.nx === 21 && g.ny === 21 && g.nz === 21 && g.z_min === -15, `grid ${JSON.stringify(g)}`);
    assert(s.z.length === 21 * 21 * 21, "3D fields with z");
    await page.waitForFunction((n) => document.getElementById("map-title").textContent.includes(`job ${n}:`), row.job_id, { timeout: 10000 });
    const title = await page.textContent("#map-title");
    assert(title.includes("3D fields") && title.includes("21 × 21 × 21") && title.includes("z = 0"), `title "${title}"`);
    const fieldsText = await page.textContent("#plot-fields");
    assert(fieldsText.includes("3D run"), `plot-fields says "${fieldsText}"`);
    const img = await page.evaluate(() => {
      const c = document.getElementById("map-p");
      return { w: c.width, h: c.height, data: Array.from(c.getContext("2d").getImageData(0, 0, c.width, c.height).data) };
    });
    assert(img.w === 21 && img.h === 21, `canvas ${img.w} x ${img.h}`);
    // The layer z = 0 is the 11th: particles 10 * 441 .. 11 * 441, x fastest.
    const layer = s.p.slice(10 * 441, 11 * 441);
    assert(s.z[10 * 441] === 0, `layer at z ${s.z[10 * 441]}`);
    const scale = Math.max(...layer.map(Math.abs));
    let signed = 0;
    for (let k = 0; k < layer.length; k++) {
      if (Math.abs(layer[k]) < 0.2 * scale) continue;
      const ix = k % 21, iy = Math.floor(k / 21), o = ((20 - iy) * 21 + ix) * 4;
      const [r, , b] = img.data.slice(o, o + 3);
      assert(layer[k] > 0 ? r > b : b > r, `particle ${k}: p ${layer[k]}, rgb ${r}, ${b}`);
      signed++;
    }
    assert(signed > 10, `only ${signed} particles away from 0`);
  });

  await check("a 601 x 601 map (a stand-in job answer of the report's shape, 361k particles) draws, its time logged, and the cross-section follows the slider", async () => {
    assert(mapSweep !== null, "no 2D sweep");
    const rows = (await getJson(`/v1/sweeps/${mapSweep}/results`)).results;
    const real = await getJson(`/v1/jobs/${rows[0].job_id}`);
    const nx = 601, ny = 601, dx = 0.1, x0 = -30, n = nx * ny;
    const x = new Array(n), y = new Array(n), p = new Array(n), pe = new Array(n);
    for (let iy = 0; iy < ny; iy++) for (let ix = 0; ix < nx; ix++) {
      const k = iy * nx + ix, xx = Number((x0 + ix * dx).toFixed(6)), yy = Number((x0 + iy * dx).toFixed(6)), r = Math.hypot(xx - 5, yy + 3);
      x[k] = xx; y[k] = yy;
      p[k] = Number((Math.exp(-r * r / 50) * Math.cos(r)).toFixed(6));
      pe[k] = Number((Math.exp(-r * r / 50) * Math.cos(1.02 * r)).toFixed(6));
    }
    const report = Object.assign({}, real.result.report, { grid: { nx, ny, x_min: x0, y_min: x0, dx },
      snapshots: [Object.assign({}, real.result.report.snapshots[0], { t: 0.02, x, y, p, p_exact: pe })] });
    const answer = Object.assign({}, real, { result: Object.assign({}, real.result, { report }) });
    const body = JSON.stringify(answer);
    const pattern = new RegExp(`/v1/jobs/${real.id}(\\?.*)?$`);
    await page.route(pattern, (route) => route.fulfill({ status: 200, contentType: "application/json", body }));
    try {
      await page.goto(`${base}/#/sweep/${mapSweep}`);
      await page.reload();
      await page.selectOption("#job-select", String(real.id)).catch(() => {});
      await page.waitForSelector('#map-block:not([hidden])[data-snapshot="0.02"]', { timeout: 20000 });
      const drawMs = Number(await page.getAttribute("#map-block", "data-draw-ms"));
      // Times are logged, not asserted: speed is a benchmark's, and this machine is shared.
      assert(Number.isFinite(drawMs), "the page records how long the maps took");
      const size = await page.$eval("#map-p", (c) => [c.width, c.height]);
      assert(JSON.stringify(size) === "[601,601]", `canvas ${size}`);
      const [maxText] = await page.evaluate(async (m) => { const { fmt } = await import("/assets/format.js"); return [fmt(m)]; }, p.reduce((a, b) => Math.max(a, b), -Infinity));
      assert(await page.textContent('#map-p-bar [data-role="max"]') === maxText, "colour bar max");
      // The pixel at the source (x = 5, y = -3) is the scale's red end.
      const px = await page.$eval("#map-p", (c, o) => Array.from(c.getContext("2d").getImageData(o.ix, o.row, 1, 1).data), { ix: 350, row: ny - 1 - 270 });
      assert(JSON.stringify(px) === JSON.stringify([0x67, 0x00, 0x1f, 255]), `source pixel ${px}`);
      // The slider moves the cross-section at once.
      const t1 = Date.now();
      await page.$eval("#map-row", (r) => { r.value = "300"; r.dispatchEvent(new Event("input", { bubbles: true })); });
      await page.waitForSelector('#map-block[data-row="300"]', { timeout: 2000 });
      const cross = await seriesOf(page, "plot-map-row");
      assert(JSON.stringify(ofKind(cross, "p")[0].values) === JSON.stringify(p.slice(300 * nx, 301 * nx)), "row 300 of the stand-in");
      console.log(`     601 x 601: maps drawn in ${drawMs} ms, row changed in ${Date.now() - t1} ms`);
      await page.locator("#map-block").screenshot({ path: path.join(artifacts, "map-601.png") });
    } finally {
      await page.unroute(pattern);
    }
  });

  await check("receivers: p(t) against the exact p(t); packet runs: c_num / c0 against points per wavelength beside von Neumann", async () => {
    const created = await postJson("/v1/sweeps", { name: "signals", case: "packet",
      scene: { output: { receivers: [{ x: 20.0, every: 40 }, { x: 30.0, every: 40 }] } },
      grid: { dx: [0.1, 0.2], method: ["cspm", "sph"] } });
    await page.goto(`${base}/#/sweep/${created.id}`);
    await waitFinished(page, 60000);
    const rows = (await getJson(`/v1/sweeps/${created.id}/results`)).results;
    // The receivers of the job the pressure plot shows (the first finished one).
    const job = (await getJson(`/v1/jobs/${rows[0].job_id}`)).result.report;
    await page.waitForSelector("#receivers-figure:not([hidden])", { timeout: 10000 });
    const rec = await waitSeries(page, "plot-receivers", (s) => ofKind(s, "p").length === 2, "no receiver lines");
    for (const [i, r] of job.receivers.entries()) {
      const p = ofKind(rec, "p")[i], e = ofKind(rec, "exact")[i];
      assert(p.attrs.x === String(r.x) && JSON.stringify(nonNull(p.values)) === JSON.stringify(r.p) && JSON.stringify(nonNull(e.values)) === JSON.stringify(r.p_exact),
        `receiver ${r.x}: ${nonNull(p.values).length} values for ${r.p.length}`);
    }
    // Dispersion: each run's measured ratio at its points per wavelength, one
    // series per method, and the prediction beside it.
    await page.waitForSelector("#dispersion-figure:not([hidden])", { timeout: 10000 });
    const disp = await waitSeries(page, "plot-dispersion", (s) => ofKind(s, "measured").length === 2, "no dispersion series");
    for (const method of ["cspm", "sph"]) {
      const want = [];
      for (const r of rows.filter((r) => r.params.method === method)) {
        const d = (await getJson(`/v1/jobs/${r.job_id}`)).result.report.dispersion;
        want.push([d.points_per_wavelength, d.c_ratio, d.c_ratio_predicted]);
      }
      want.sort((a, b) => a[0] - b[0]);
      const m = ofKind(disp, "measured").find((s) => s.attrs.group === `method=${method}`);
      const pr = ofKind(disp, "predicted").find((s) => s.attrs.group === `method=${method}`);
      const got = m.xs.map((x, j) => [x, m.values[j], pr.values[j]]).filter((v) => v[1] !== null && v[1] !== undefined);
      assert(JSON.stringify(got) === JSON.stringify(want), `${method}: plotted ${JSON.stringify(got)}, API ${JSON.stringify(want)}`);
      // At 10 and 20 points per wavelength CSPM and SPH lag (c_num < c0), as predicted.
      assert(want.every((w) => w[1] < 1 && Math.abs(w[1] - w[2]) < 1e-3), `${method}: ${JSON.stringify(want)}`);
    }
    await page.locator("#dispersion-figure").screenshot({ path: path.join(artifacts, "dispersion-desktop.png") });
  });

  await check("stability map and rerun of the diverged points", async () => {
    await page.goto(base + "/#/");
    await page.uncheck("#f-fields");
    const id = await submitThroughForm(page, { name: "stability", case: "pulse", dx: "0.1,0.2", cfl: "0.25,0.5,3.5", method: "cspm" });
    await waitFinished(page, 60000);
    const st = await getJson(`/v1/sweeps/${id}`);
    assert(st.counts.diverged === 2 && st.counts.succeeded === 4, `counts ${JSON.stringify(st.counts)}`);
    await page.waitForSelector("#stability-figure:not([hidden])", { timeout: 10000 });
    const source = await page.getAttribute("#stability-figure", "data-source");
    assert(source === "endpoint", `stability from ${source}`);
    const series = await waitSeries(page, "plot-stability", (s) => ofKind(s, "stable").length === 1, "not one stable line");
    const stable = ofKind(series, "stable")[0], unstable = ofKind(series, "unstable")[0];
    assert(JSON.stringify(stable.xs) === "[0.1,0.2]", `dx ${stable.xs}`);
    // The map is in the CFL each run used (`cfl_run`: dt shrinks to end on t_end),
    // the largest stable and smallest unstable of the grid's 0.5 and 3.5 per dx.
    const runRows = (await getJson(`/v1/sweeps/${id}/results`)).results;
    const runCfl = (status, pick) => [0.1, 0.2].map((dx) => pick(...runRows.filter((r) => r.params.dx === dx && r.status === status).map((r) => r.cfl_run)));
    const wantStable = runCfl("succeeded", Math.max), wantUnstable = runCfl("diverged", Math.min);
    assert(wantStable.every((c) => Math.abs(c - 0.5) < 0.01) && wantUnstable.every((c) => Math.abs(c - 3.5) < 0.05), `run CFLs ${wantStable} ${wantUnstable}`);
    assert(JSON.stringify(stable.values) === JSON.stringify(wantStable) && JSON.stringify(unstable.values) === JSON.stringify(wantUnstable), `stable ${stable.values}, unstable ${unstable.values}, want ${wantStable} / ${wantUnstable}`);
    // Error against CFL at each dx: one line (cspm) through the two stable points.
    const rows0 = (await getJson(`/v1/sweeps/${id}/results`)).results;
    for (const dx of [0.1, 0.2]) {
      await page.selectOption("#cfl-dx", String(dx));
      for (const metric of ["l_error", "m_error"]) {
        const want = rows0.filter((r) => r.params.dx === dx && r.status === "succeeded").sort((a, b) => a.params.cfl - b.params.cfl).map((r) => [r.params.cfl, r[metric]]);
        const plotId = `plot-cfl-${metric[0]}`;
        const cfl = await waitSeries(page, plotId, (s) => ofKind(s, "group").length === 1 && JSON.stringify(s[0].xs) === JSON.stringify(want.map((w) => w[0])) &&
          JSON.stringify(s[0].values) === JSON.stringify(want.map((w) => w[1])), `not the ${metric} of the stable points at dx ${dx} (${JSON.stringify(want)})`);
        assert(ofKind(cfl, "group")[0].attrs.group === "method=cspm", `CFL line ${ofKind(cfl, "group")[0].attrs.group}`);
      }
    }
    await page.locator("#plot-stability").screenshot({ path: path.join(artifacts, "stability-desktop.png") });
    await page.waitForSelector("#rerun-diverged:not([disabled])", { timeout: 10000 });
    await page.click("#rerun-diverged");
    await page.waitForFunction(() => /^2 diverged jobs queued again/.test(document.getElementById("action-status").textContent), null, { timeout: 10000 });
    await waitFinished(page, 60000);
    const rows = (await getJson(`/v1/sweeps/${id}/results`)).results;
    assert(rows.filter((r) => r.status === "diverged" && r.attempt === 2).length === 2, `after rerun ${JSON.stringify(rows.map((r) => [r.status, r.attempt]))}`);
  });

  await check("stability map from GET /v1/sweeps/{id}/stability (a stand-in answer of its documented shape)", async () => {
    const id = sweepId;
    const group = (method, dx, stable, unstable) => ({
      group: { dx, method }, dx, h_ratio: 1.45, method, integrator: "leapfrog", kinematics: "fixed",
      largest_stable: stable, smallest_unstable: unstable, resolved: unstable !== null, runs: 9, pending: unstable === null ? 1 : 0,
    });
    const answer = { sweep_id: id, key: "numerics.cfl", search: { lo: 0.1, hi: 3.0, tol: 0.01 },
      groups: [group("cspm", 0.05, 2.79, 2.81), group("cspm", 0.1, 2.78, 2.8), group("sph", 0.05, 2.7, 2.72), group("sph", 0.1, 2.69, null)] };
    const pattern = new RegExp(`/v1/sweeps/${id}/stability$`);
    let asked = 0;
    await page.route(pattern, (route) => { asked++; return route.fulfill({ status: 200, contentType: "application/json", body: JSON.stringify(answer) }); });
    try {
      await page.goto(`${base}/#/sweep/${id}`);
      await page.reload();
      await page.waitForSelector('#stability-figure:not([hidden])[data-source="endpoint"]', { timeout: 10000 });
      assert(asked > 0, "the page did not ask for the stability map");
      const series = await waitSeries(page, "plot-stability", (s) => ofKind(s, "stable").length === 2, "not two stable lines");
      for (const s of ofKind(series, "stable")) {
        const method = s.attrs.line.split(" ")[0];
        const want = answer.groups.filter((g) => g.method === method).map((g) => g.largest_stable);
        assert(s.attrs.line === `${method} leapfrog h/dx 1.45` && JSON.stringify(s.values) === JSON.stringify(want), `${s.attrs.line}: ${s.values}, want ${want}`);
      }
      const sphUnstable = ofKind(series, "unstable").find((s) => s.attrs.line.startsWith("sph"));
      assert(JSON.stringify(sphUnstable.values) === "[2.72,null]", `sph smallest unstable ${sphUnstable.values}`);
      const note = await page.textContent("#stability-note");
      assert(note.includes("bisection on numerics.cfl in [0.1, 3] to 0.01") && note.includes("3 of 4 resolved") && note.includes("1 pending"), `note "${note}"`);
      await page.locator("#plot-stability").screenshot({ path: path.join(artifacts, "stability-endpoint.png") });
      // Nothing to show (one CFL, nothing unstable, no search): the map stays hidden.
      answer.search = null;
      answer.groups = [group("cspm", 0.05, 0.5, null), group("cspm", 0.1, 0.5, null)];
      await page.reload();
      await page.waitForSelector('#sweep-status[data-finished="true"]', { timeout: 10000 });
      await waitSeries(page, "plot-convergence-l", (s) => ofKind(s, "group").length === 2, "page not drawn");
      assert(await page.locator("#stability-figure").isHidden(), "stability map shown with nothing to show");
    } finally {
      await page.unroute(pattern);
    }
  });

  await check("cheapest configuration from GET /v1/sweeps/{id}/cheapest (a stand-in answer of its documented shape)", async () => {
    const id = sweepId;
    // The sweep shown as a target sweep: its status with a `target` option, and the
    // route's answer, both stand-ins (tests/api.rs runs the route for real).
    const status = await getJson(`/v1/sweeps/${id}`);
    assert(!status.spec.target, "the browser test's sweep has no target");
    const target = { l_error: 0.001, h_ratios: [1, 1.45], cfl: [0.5, 3], coarse_dx: 0.08, cfl_tol: 0.01 };
    const trial = { h_ratio: 1, cfl_requested: 1.995, dx_requested: 0.09425, cfl: 1.995, dx: 0.09425, l_error: 9.91e-4, work: 2.1e6,
      wall_s: 0.0011, job_id: 7, stage: "dx", refused: null, meets_target: true, pareto: true };
    const group = (method, over) => Object.assign({ group: { method }, method, integrator: "leapfrog", kinematics: "fixed", pick: null, margin: null,
      limits: [], front: [], runs: 3, refused: 0, pending: 1, resolved: false }, over);
    const answer = { sweep_id: id, target, groups: [
      group("cspm", { pick: trial, margin: 0.0006, front: [trial], runs: 88, refused: 2, pending: 0, resolved: true,
        limits: [{ h_ratio: 1, largest_stable: 1.996, smallest_unstable: 1.998, best_cfl: 1.995 }, { h_ratio: 1.45, largest_stable: 2.8, smallest_unstable: 2.81, best_cfl: null }] }),
      group("sph", {}),
    ] };
    const statusPattern = new RegExp(`/v1/sweeps/${id}$`), cheapestPattern = new RegExp(`/v1/sweeps/${id}/cheapest$`);
    let asked = 0;
    await page.route(statusPattern, (route) => route.fulfill({ status: 200, contentType: "application/json", body: JSON.stringify(Object.assign({}, status, { spec: Object.assign({}, status.spec, { target }) })) }));
    await page.route(cheapestPattern, (route) => { asked++; return route.fulfill({ status: 200, contentType: "application/json", body: JSON.stringify(answer) }); });
    try {
      await page.goto(`${base}/#/sweep/${id}`);
      await page.reload();
      await page.waitForSelector("#cheapest-figure:not([hidden]) tr.cheapest-row", { timeout: 10000 });
      assert(asked > 0, "the page did not ask for the cheapest configuration");
      const rows = await page.$$eval("#cheapest-table tbody tr", (trs) => trs.map((tr) => [...tr.cells].map((c) => c.textContent)));
      const want = [["method=cspm", "found", "1", "1.995", "0.09425", "9.910e-4", "2100000", "0.0011", "6.000e-4",
        "h/dx 1: stable to 1.996 (best CFL 1.995); h/dx 1.45: stable to 2.8", "88 (2 refused)"],
        ["method=sph", "searching (1 pending)", "", "", "", "", "", "", "", "", "3"]];
      assert(JSON.stringify(rows) === JSON.stringify(want), `rows ${JSON.stringify(rows)}`);
      const note = await page.textContent("#cheapest-note");
      assert(note.includes("l_error <= 0.001") && note.includes("h/dx 1, 1.45") && note.includes("1 of 2 resolved"), `note "${note}"`);
      await page.locator("#cheapest-figure").screenshot({ path: path.join(artifacts, "cheapest.png") });
    } finally {
      await page.unroute(statusPattern);
      await page.unroute(cheapestPattern);
    }
    // Without a target the page does not ask (the route would answer 409) and shows none.
    asked = 0;
    await page.route(cheapestPattern, (route) => { asked++; return route.continue(); });
    try {
      await page.reload();
      await page.waitForSelector('#sweep-status[data-finished="true"]', { timeout: 10000 });
      await waitSeries(page, "plot-convergence-l", (s) => ofKind(s, "group").length === 2, "page not drawn");
      assert(await page.locator("#cheapest-figure").isHidden(), "cheapest configuration shown for a sweep without a target");
      assert(asked === 0, "the page asked a sweep without a target for its cheapest configuration");
    } finally {
      await page.unroute(cheapestPattern);
    }
  });

  await check("stability map of a search sweep, as GET /v1/sweeps/{id}/stability answers", async () => {
    // Bisection on cfl per point, submitted as another client would (the form lists values).
    const created = await postJson("/v1/sweeps", { name: "cfl limits", case: "pulse", grid: { dx: [0.1, 0.2], method: ["cspm", "sph"] }, search: { key: "cfl", lo: 0.1, hi: 4.5, tol: 0.05 } });
    await page.goto(`${base}/#/sweep/${created.id}`);
    await waitFinished(page, 120000);
    const map = await getJson(`/v1/sweeps/${created.id}/stability`);
    assert(map.groups.length === 4 && map.groups.every((g) => g.resolved && g.largest_stable !== null), `map ${JSON.stringify(map.groups)}`);
    await page.waitForSelector('#stability-figure:not([hidden])[data-source="endpoint"]', { timeout: 10000 });
    const series = await waitSeries(page, "plot-stability", (s) => ofKind(s, "stable").length === 2 && ofKind(s, "stable").every((l) => nonNull(l.values).length === 2), "not two stable lines of two points");
    for (const line of ofKind(series, "stable")) {
      const method = line.attrs.line.split(" ")[0];
      const want = map.groups.filter((g) => g.method === method).sort((a, b) => a.dx - b.dx);
      assert(JSON.stringify(line.xs) === JSON.stringify(want.map((g) => g.dx)) && JSON.stringify(line.values) === JSON.stringify(want.map((g) => g.largest_stable)),
        `${line.attrs.line}: ${line.values} at ${line.xs}, API ${JSON.stringify(want.map((g) => [g.dx, g.largest_stable]))}`);
      const upper = ofKind(series, "unstable").find((u) => u.attrs.line === line.attrs.line);
      assert(JSON.stringify(upper.values) === JSON.stringify(want.map((g) => g.smallest_unstable)), `${line.attrs.line} unstable ${upper.values}`);
    }
    const note = await page.textContent("#stability-note");
    assert(note.startsWith("bisection on numerics.cfl in [0.1, 4.5] to 0.05") && note.includes("4 of 4 resolved"), `note "${note}"`);
    await page.locator("#plot-stability").screenshot({ path: path.join(artifacts, "stability-search.png") });
  });

  await check("a search sweep over one dx (README's limits.json, smaller): convergence says it needs several dx; the stability map is against h/dx, one line per group, with a visible band", async () => {
    const created = await postJson("/v1/sweeps", { name: "limits at one dx", case: "pulse", scene: { numerics: { dx: 0.1 } },
      grid: { h_ratio: [1.0, 1.45, 2.0], method: ["cspm", "sph"], integrator: ["leapfrog", "liu-leapfrog"] }, search: { key: "cfl", lo: 0.1, hi: 4.5, tol: 0.05 } });
    await page.goto(`${base}/#/sweep/${created.id}`);
    await waitFinished(page, 120000);
    const rows = (await getJson(`/v1/sweeps/${created.id}/results`)).results;
    const ran = rows.filter((r) => r.dx_run !== null);
    assert(ran.length > 12 && new Set(ran.map((r) => r.dx_run)).size === 1, `runs ${ran.length} at dx ${[...new Set(ran.map((r) => r.dx_run))]}`);
    // The convergence card: not "no finished points yet", but what a convergence needs.
    const note = await page.textContent("#convergence-note");
    assert(await page.isVisible("#convergence-note") && note.includes("a convergence needs several dx") && note.includes(`${ran.length} runs`) && note.includes(`dx = ${ran[0].dx_run} m`), `note "${note}"`);
    for (const id of ["plot-convergence-l", "plot-convergence-m"]) {
      const empty = await page.textContent(`#${id}`);
      assert(!empty.includes("no finished points yet") && empty.includes("a convergence needs several dx"), `${id} says "${empty}"`);
    }
    // The stability map: against h/dx (the key that varies), one line per method and integrator.
    const map = await getJson(`/v1/sweeps/${created.id}/stability`);
    assert(map.groups.length === 12 && map.groups.every((g) => g.resolved), `map ${JSON.stringify(map.groups.map((g) => [g.h_ratio, g.method, g.integrator, g.resolved]))}`);
    await page.waitForSelector('#stability-figure:not([hidden])[data-axis="h_ratio"]', { timeout: 10000 });
    const caption = await page.textContent("#stability-caption");
    assert(caption.includes("against h/dx"), `caption "${caption}"`);
    const series = await waitSeries(page, "plot-stability", (s) => ofKind(s, "stable").length === 4, "not four stable lines");
    const dx = map.groups[0].dx;
    for (const line of ofKind(series, "stable")) {
      const want = map.groups.filter((g) => line.attrs.line === `${g.method} ${g.integrator} dx ${dx}`).sort((a, b) => a.h_ratio - b.h_ratio);
      assert(want.length === 3, `line "${line.attrs.line}" matches ${want.length} groups`);
      const pts = line.xs.map((x, i) => [x, line.values[i]]).filter(([, v]) => v !== null);
      assert(JSON.stringify(pts) === JSON.stringify(want.map((g) => [g.h_ratio, g.largest_stable])), `${line.attrs.line}: ${JSON.stringify(pts)}, API ${JSON.stringify(want.map((g) => [g.h_ratio, g.largest_stable]))}`);
      const upper = ofKind(series, "unstable").find((u) => u.attrs.line === line.attrs.line);
      assert(JSON.stringify(nonNull(upper.values)) === JSON.stringify(want.map((g) => g.smallest_unstable)), `${line.attrs.line} unstable ${upper.values}`);
      assert(upper.attrs.legend === "hidden" && !line.attrs.legend, "not one legend entry per line");
    }
    const legendRows = await page.$$eval('#plot-stability .u-legend tr.u-series[data-kind]', (trs) => trs.filter((tr) => getComputedStyle(tr).display !== "none").length);
    assert(legendRows === 4, `${legendRows} legend entries for 4 lines`);
    // The bracket (0.05 wide in CFL here, 0.004 and under a pixel for README's
    // search) is drawn at least 6 px tall at each of its line's points, and filled.
    const { bands, drawn, gaps } = await page.evaluate(() => {
      const u = window.cspmDashboard.plots.get("plot-stability");
      const gaps = u.cspmBands.map((b) => u.data[0].map((x, i) => (u.data[b.hi + 1][i] === null ? null : Math.abs(u.valToPos(u.data[b.hi + 1][i], "y") - u.valToPos(u.data[b.lo + 1][i], "y")))).filter((v) => v !== null));
      return { bands: u.cspmBands, drawn: u.cspmBandsDrawn, gaps };
    });
    assert(bands.length === 4 && bands.every((b) => b.minPx >= 6), `bands ${JSON.stringify(bands)}`);
    assert(gaps.flat().some((g) => g < 6), `every bracket is over 6 px already (${JSON.stringify(gaps)}): this sweep does not test the minimum`);
    assert(drawn.length === 4 && drawn.every((pts) => pts.length === 3 && pts.every(([, y1, y2]) => y2 - y1 >= 6 - 1e-9)), `drawn ${JSON.stringify(drawn)}`);
    // Pixels of the fill: where the lines' bands overlap, the last one drawn shows.
    const fills = ofKind(series, "stable").map((s) => {
      const [r, g, b] = [1, 3, 5].map((i) => parseInt(s.stroke.slice(i, i + 2), 16));
      return "#" + [r, g, b].map((c) => Math.round(255 + (c - 255) * 0x44 / 255).toString(16).padStart(2, "0")).join("");
    });
    const px = await pixelsOf(page, "plot-stability", fills);
    assert(px.filter((n) => n > 100).length >= 2, `band pixels per line ${px} (${fills})`);
    await page.locator("#plot-stability").screenshot({ path: path.join(artifacts, "stability-one-dx.png") });
  });

  await check("a finished sweep with cancelled jobs is \"stopped\", never \"100% done\"; counts and progress are the API's (stand-in answers: today's progress 1.0 and a progress of 0.2)", async () => {
    assert(sweepId !== null, "no sweep");
    const real = await getJson(`/v1/sweeps/${sweepId}`);
    // README's issue: "Rerun all" then "Cancel" left 2 succeeded and 8 cancelled.
    const counts = { queued: 0, running: 0, succeeded: 2, diverged: 0, failed: 0, cancelled: 8 };
    for (const progress of [1.0, 0.2]) {
      const status = Object.assign({}, real, { total: 10, counts, progress, finished: true });
      const list = { sweeps: [Object.assign({}, status, { spec: undefined })], limit: 50, offset: 0 };
      const one = new RegExp(`/v1/sweeps/${sweepId}$`), many = /\/v1\/sweeps\?limit=50$/;
      await page.route(one, (route) => route.fulfill({ status: 200, contentType: "application/json", body: JSON.stringify(status) }));
      await page.route(many, (route) => route.fulfill({ status: 200, contentType: "application/json", body: JSON.stringify(list) }));
      try {
        await page.goto(`${base}/#/sweep/${sweepId}`);
        await page.reload();
        await page.waitForSelector('#sweep-status[data-finished="true"]', { timeout: 10000 });
        await assertProgressAsApi(page, "#sweep-status", status);
        await page.goto(`${base}/#/`);
        await page.waitForSelector(`tr.sweep-row[data-sweep-id="${sweepId}"] .progress`);
        await assertProgressAsApi(page, `tr.sweep-row[data-sweep-id="${sweepId}"]`, status);
      } finally {
        await page.unroute(one);
        await page.unroute(many);
      }
    }
  });

  await check("cancel from the page, then rerun all and cancel again", async () => {
    await page.goto(base + "/#/");
    // Four jobs of 15k to 20k particles and 0.5 M to 0.7 M steps (most of a minute
    // each on a laptop core): two run, two wait.
    const id = await submitThroughForm(page, { name: "cancel", case: "pulse", dx: "0.01,0.011,0.012,0.013", cfl: "0.5", method: "cspm", t_end: "10" });
    const spec = (await getJson(`/v1/sweeps/${id}`)).spec;
    assert(spec.scene && spec.scene.numerics && spec.scene.numerics.t_end === 10, `t_end not sent: ${JSON.stringify(spec.scene)}`);
    await waitCount(page, "running", 2);
    await page.click("#cancel-sweep");
    // The two queued ones cancelled now, the two running ones asked to stop.
    await page.waitForFunction(() => /^2 jobs cancelled, 2 running asked to stop/.test(document.getElementById("action-status").textContent), null, { timeout: 10000 });
    // Queued jobs at once, running ones at their next heartbeat.
    await waitCount(page, "cancelled", 4);
    await page.waitForSelector('#sweep-status[data-finished="true"]', { timeout: 10000 });
    assert(await page.isDisabled("#cancel-sweep"), "cancel still enabled");
    const st = await getJson(`/v1/sweeps/${id}`);
    assert(st.counts.cancelled === 4 && st.finished, `counts ${JSON.stringify(st.counts)}`);
    const statuses = await page.$$eval("#results-table tbody tr td.st-cancelled", (tds) => tds.length);
    assert(statuses === 4, `${statuses} cancelled rows in the table`);
    // Not "done": stopped, with the API's counts and progress as they are.
    await assertProgressAsApi(page, "#sweep-status", st);
    await page.screenshot({ path: path.join(artifacts, "cancelled-desktop.png"), fullPage: true });

    await page.click("#rerun-all");
    await page.waitForFunction(() => /^4 jobs queued again/.test(document.getElementById("action-status").textContent), null, { timeout: 10000 });
    await waitCount(page, "running", 2);
    await page.click("#cancel-sweep");
    await waitCount(page, "cancelled", 4);
    const again = await getJson(`/v1/sweeps/${id}`);
    assert(again.counts.cancelled === 4 && again.finished, `counts after the second cancel ${JSON.stringify(again.counts)}`);
    await page.waitForSelector('#sweep-status[data-finished="true"]', { timeout: 10000 });
    await assertProgressAsApi(page, "#sweep-status", await getJson(`/v1/sweeps/${id}`));
    await page.goto(base + "/#/");
    await page.waitForSelector(`tr.sweep-row[data-sweep-id="${id}"]`);
    await assertProgressAsApi(page, `tr.sweep-row[data-sweep-id="${id}"]`, (await getJson("/v1/sweeps?limit=50")).sweeps.find((x) => x.id === id));
    assert(pageErrors.length === 0, `page errors: ${pageErrors.join("; ")}`);
    assert(foreign.length === 0, `requests outside the server: ${foreign.join(", ")}`);
  });

  if (process.env.SCREENSHOT_PAPER === "1") {
    await check("paper sweep convergence view (screenshot for docs/)", async () => {
      const id = await submitThroughForm(page, { name: "paper", case: "pulse", dx: "0.02,0.04,0.06,0.08,0.1", cfl: "0.1", method: "cspm,sph" });
      await waitFinished(page, 600000);
      await waitSeries(page, "plot-convergence-l", (s) => ofKind(s, "group").length === 2, "no lines");
      await page.locator("#convergence-card").screenshot({ path: path.join(artifacts, "paper-convergence.png") });
      console.log(`paper sweep ${id}`);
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
