#!/usr/bin/env python3
"""Regenerates the solver tables of README.md ("What the solver reproduces") from
`cspm run`, so every number there is the code's.

    cargo build --release && python3 docs/tables.py target/release/cspm > tables.md

Each table is printed under the README heading it belongs to; copy them over the
old ones. Runs two `cspm run` at a time (the machine's two cores). Plain Python,
no packages.
"""

import json
import os
import math
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

CSPM = sys.argv[1] if len(sys.argv) > 1 else "target/release/cspm"


def run(*args):
    out = subprocess.run([CSPM, "run", *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def runs(arglists):
    with ThreadPoolExecutor(max_workers=2) as pool:
        return list(pool.map(lambda a: run(*a), arglists))


def g4(v):
    """Four significant figures, as the tables print them (1.200, 5.198e-3)."""
    if v is None:
        return "null"
    text = f"{v:#.4g}"
    if "e" in text:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}e{int(exponent)}"
    elif abs(v) < 1e-2 and v != 0:
        text = f"{v:.3e}".replace("e-0", "e-")
    return text


def rate(points):
    """eq. 42 (end points) and the least-squares slope, both against particle count."""
    pts = [(n, e) for n, e in points if e]
    (n0, e0), (n1, e1) = min(pts), max(pts)
    endpoints = abs((math.log(e1) - math.log(e0)) / (math.log(n1) - math.log(n0)))
    xs = [math.log(n) for n, _ in pts]
    ys = [math.log(e) for _, e in pts]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    sxx = sum((x - mx) ** 2 for x in xs)
    return endpoints, -sxy / sxx


def order(points):
    """Least-squares slope of ln E against ln dx (the observed order)."""
    xs = [math.log(d) for d, _ in points]
    ys = [math.log(e) for _, e in points]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)


def section4():
    print("### Section 4: Table 1 and the convergence study (h/dx 1.45, CFL 0.1)\n")
    dxs = ["0.02", "0.04", "0.06", "0.08", "0.1"]
    methods = ["cspm", "sph", "sph-printed"]
    res = runs([("--case", "pulse", "--dx", dx, "--method", m) for m in methods for dx in dxs])
    by = {(r["method"], r["dx_requested"]): r for r in res}
    print("| dx asked (m) | dx run (m) | particles | CSPM l_error | CSPM m_error "
          "| SPH l_error | SPH m_error | SPH as printed l / m | paper (CSPM) |")
    print("|---|---|---|---|---|---|---|---|---|")
    paper = {"0.02": "1.5e-3 / 0.047", "0.04": "0.02 / 0.19", "0.1": "0.126 / 1.17"}
    for dx in dxs:
        c, s, p = (by[(m, float(dx))] for m in methods)
        print(f"| {dx} | {c['dx']:.6g} | {c['particles']} | {g4(c['l_error'])} | {g4(c['m_error'])} "
              f"| {g4(s['l_error'])} | {g4(s['m_error'])} | {g4(p['l_error'])} / {g4(p['m_error'])} "
              f"| {paper.get(dx, '')} |")
    cells = []
    for m in methods:
        for key in ["l_error", "m_error"]:
            e, f = rate([(by[(m, float(dx))]["particles"], by[(m, float(dx))][key]) for dx in dxs])
            cells.append(f"{e:.3f} / {f:.3f}")
    print(f"| rate (eq. 42 / fit) | | | {cells[0]} | {cells[1]} | {cells[2]} | {cells[3]} "
          f"| {cells[4]} ; {cells[5]} | 1.997 / 1.998 |\n")


def kinematics():
    print("### Kinematics\n")
    dxs = ["0.02", "0.04", "0.1"]
    cols = [("cspm", "fixed"), ("cspm", "lagrangian"), ("sph", "lagrangian")]
    res = runs([("--case", "pulse", "--dx", dx, "--method", m, "--set", f"kinematics={k}")
                for (m, k) in cols for dx in dxs])
    by = {(r["method"], r["kinematics"], r["dx_requested"]): r for r in res}
    print("| dx (m) | CSPM fixed | CSPM lagrangian | SPH lagrangian |")
    print("|---|---|---|---|")
    for dx in dxs:
        row = [by[(m, k, float(dx))] for (m, k) in cols]
        print(f"| {dx} | " + " | ".join(f"{g4(r['l_error'])} / {g4(r['m_error'])}" for r in row) + " |")
    cells = []
    for (m, k) in cols:
        rl = rate([(by[(m, k, float(d))]["particles"], by[(m, k, float(d))]["l_error"]) for d in dxs])
        rm = rate([(by[(m, k, float(d))]["particles"], by[(m, k, float(d))]["m_error"]) for d in dxs])
        cells.append(f"{rl[0]:.3f} / {rm[0]:.3f}")
    print("| rates l / m (eq. 42) | " + " | ".join(cells) + " |\n")


def boundaries():
    print("### Boundaries (section 5, dx 0.04, CFL 0.1)\n")
    cols = [("soft", "image"), ("soft", "literal"), ("rigid", "image"), ("rigid", "literal"),
            ("absorbing", None)]
    res = runs([("--case", c) + (("--set", f"boundary.right.variant={v}") if v else ())
                for c, v in cols])
    times = sorted({round(s["t"], 4) for r in res for s in r["snapshots"] if s["t"] > 0})
    print("| t (s) | soft image | soft literal | rigid image | rigid literal | absorbing (Mur) |")
    print("|---|---|---|---|---|---|")
    for t in times:
        cells = []
        for r in res:
            s = next((s for s in r["snapshots"] if abs(s["t"] - t) < 1e-3), None)
            if s is None:
                cells.append("")
            else:
                l = g4(s["l_error"])
                if s["l_error"] is not None and s["l_error"] > 1:
                    l = f"({s['l_error']:.1f})"
                cells.append(f"{l} / {g4(s['m_error'])}")
        print(f"| {t:.2f} | " + " | ".join(cells) + " |")
    print()


def walls_convergence():
    print("### Walls at every spacing (section 5 cases, h/dx 1.45, CFL 0.1)\n")
    dxs = ["0.04", "0.05", "0.06", "0.07", "0.08"]
    cases = [("soft", []), ("rigid", []), ("absorbing", ["--times", "0.45"])]
    res = runs([("--case", c, "--dx", dx, *extra) for c, extra in cases for dx in dxs])
    by = {(r["scene"], r["dx_requested"]): r for r in res}
    print("| dx asked (m) | dx run (m) | particles | soft l / m at 0.8 s | rigid l / m at 0.8 s "
          "| absorbing l / m at 0.45 s |")
    print("|---|---|---|---|---|---|")
    for dx in dxs:
        row = [by[(c, float(dx))] for c, _ in cases]
        absorbing = next(s for s in row[2]["snapshots"] if abs(s["t"] - 0.45) < 1e-3)
        print(f"| {dx} | {row[0]['dx']:.6g} | {row[0]['particles']} | "
              f"{g4(row[0]['l_error'])} / {g4(row[0]['m_error'])} | "
              f"{g4(row[1]['l_error'])} / {g4(row[1]['m_error'])} | "
              f"{g4(absorbing['l_error'])} / {g4(absorbing['m_error'])} |")
    orders = []
    for c, _ in cases:
        pts = []
        for dx in dxs:
            r = by[(c, float(dx))]
            e = r["l_error"] if c != "absorbing" else next(
                s for s in r["snapshots"] if abs(s["t"] - 0.45) < 1e-3)["l_error"]
            pts.append((r["dx"], e))
        orders.append(order(pts))
    print("| order of l_error in dx (least squares) | | | "
          + " | ".join(f"{o:.3f}" for o in orders) + " |\n")


def cfl_table():
    print("### Errors against CFL (dx 0.04)\n")
    cfls = ["0.05", "0.1", "0.2", "0.28", "0.32"]
    res = runs([("--case", "pulse", "--cfl", c, "--set", f"integrator={i}")
                for i in ["leapfrog", "liu-leapfrog"] for c in cfls])
    by = {(r["integrator"], r["cfl_requested"]): r for r in res}
    print("| CFL asked | CFL run | leapfrog | liu-leapfrog |")
    print("|---|---|---|---|")
    for c in cfls:
        a, b = by[("leapfrog", float(c))], by[("liu-leapfrog", float(c))]
        print(f"| {c} | {a['cfl']:.6g} | {g4(a['l_error'])} / {g4(a['m_error'])} "
              f"| {g4(b['l_error'])} / {g4(b['m_error'])} |")
    print()


def jitter():
    print("### Disorder (CSPM, dx 0.04, CFL 0.1, t 0.25 s)\n")
    hs = ["1.0", "1.2", "1.45", "1.7", "2.0"]
    js = ["0.05", "0.1", "0.2"]
    res = runs([("--case", "pulse", "--h-ratio", h, "--set", f"numerics.jitter={j}")
                for h in hs for j in js])
    print("| h/dx | " + " | ".join(f"jitter {j}" for j in js) + " |")
    print("|---|" + "---|" * len(js))
    for i, h in enumerate(hs):
        cells = []
        for r in res[i * len(js):(i + 1) * len(js)]:
            if r["status"] == "ok":
                cells.append(f"ok, {g4(r['l_error'])}")
            else:
                kind = "growth" if r["reason"].startswith("grid-scale") else (
                    "energy" if r["reason"].startswith("acoustic energy") else "bound")
                cells.append(f"diverged at {r['diverged_at_t']:.3f} s ({kind})")
        print(f"| {h} | " + " | ".join(cells) + " |")
    print()


def readme_sweep(name):
    """The sweep file README.md writes with `cat > NAME <<'JSON'`, so the table
    printed from it is the example's own."""
    readme = open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "README.md")).read()
    start = readme.index(f"cat > {name} <<'JSON'\n") + len(f"cat > {name} <<'JSON'\n")
    return json.loads(readme[start:readme.index("\nJSON\n", start)])


def stability():
    """README's `limits.json`, as README prints it, run in-process on a throwaway
    database; the numbers the text quotes about it are printed below the table."""
    import time
    limits = readme_sweep("limits.json")
    with tempfile.TemporaryDirectory() as tmp:
        spec = os.path.join(tmp, "limits.json")
        with open(spec, "w") as f:
            json.dump(limits, f)
        start = time.monotonic()
        out = subprocess.run([CSPM, "sweep", "run", spec, "--database",
                              os.path.join(tmp, "cspm.db"), "--json"],
                             check=True, capture_output=True, text=True)
        elapsed = time.monotonic() - start
    d = json.loads(out.stdout)
    groups = {(g["h_ratio"], g["integrator"], g["method"]): g for g in d["stability"]["groups"]}
    print(f"### Stability limits ({d['points']} points, {len(d['results'])} jobs, "
          f"{elapsed:.1f} s on {os.cpu_count()} cores)\n")
    cols = [("leapfrog", "cspm"), ("leapfrog", "sph"), ("liu-leapfrog", "cspm"),
            ("liu-leapfrog", "sph")]
    print("| h/dx | " + " | ".join(f"{i}, {m}" for i, m in cols) + " |")
    print("|---|" + "---|" * len(cols))
    for h in limits["grid"]["h_ratio"]:
        cells = []
        for i, m in cols:
            g = groups[(h, i, m)]
            cells.append(f"{g['largest_stable']:.3f} / {g['smallest_unstable']:.3f}")
        print(f"| {h} | " + " | ".join(cells) + " |")
    liu = [g for g in groups.values() if g["integrator"] == "liu-leapfrog"]
    staggered = [g for g in groups.values() if g["integrator"] == "leapfrog"]
    at_stable = lambda gs: (min(g["l_error_at_stable"] for g in gs),
                            max(g["l_error_at_stable"] for g in gs))
    # How far the CFL run sits below the CFL the bisection asked for (dt shrinks to
    # end on t_end), absolute and relative, over every bracket end.
    below = [(g[f"{end}_requested"] - g[end], (g[f"{end}_requested"] - g[end]) / g[f"{end}_requested"])
             for g in groups.values() for end in ["largest_stable", "smallest_unstable"]]
    print(f"\nl_error_at_stable: liu-leapfrog {at_stable(liu)[0]:.2g} to {at_stable(liu)[1]:.2g}; "
          + "; ".join(f"leapfrog {m} {at_stable(gs)[0]:.1g} to {at_stable(gs)[1]:.1g}"
                      for m in ["cspm", "sph"]
                      for gs in [[g for g in staggered if g["method"] == m]]))
    print(f"CFL run below the CFL asked: up to {max(b[0] for b in below):.3f} "
          f"({100 * max(b[1] for b in below):.2f} %)\n")


def sweep_json(body, name="sweep"):
    """`cspm sweep run --json` of a sweep body on a throwaway database."""
    with tempfile.TemporaryDirectory() as tmp:
        spec = os.path.join(tmp, name + ".json")
        with open(spec, "w") as f:
            json.dump(body, f)
        out = subprocess.run([CSPM, "sweep", "run", spec, "--database",
                              os.path.join(tmp, name + ".db"), "--json"],
                             check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


GCI_SWEEP = {"name": "table1 verification", "case": "pulse",
             "scene": {"numerics": {"h_ratio": 1.45},
                       "output": {"probes": [{"x": 83.0, "t": 0.25}, {"x": 88.5, "t": 0.25}]}},
             "grid": {"dx": [0.02, 0.04, 0.06, 0.08, 0.1], "cfl": [0.1], "method": ["cspm", "sph"]}}


def verification():
    """The paper's sweep with its orders and intervals, and Celik's GCI of two
    probes (README "Convergence with uncertainty")."""
    d = sweep_json(GCI_SWEEP, "gci")
    print("### Observed orders against dx, 95 % intervals\n")
    print("| method | error | order (fit) | ci95 | end points | eq. 42 fit | asymptotic |")
    print("|---|---|---|---|---|---|---|")
    for g in d["convergence"]:
        for e in ["l", "m"]:
            o = g[f"order_{e}"]
            lo, hi = o["ci95"]
            verdict = {True: "yes", False: "no", None: "-"}[g["asymptotic"]["in_range"]]
            print(f"| {g['group']['method']} | {e}_error | {o['fit']:.4f} | "
                  f"[{lo:.4f}, {hi:.4f}] | {o['endpoints']:.4f} | {g[f'rate_{e}']['fit']:.4f} | "
                  f"{verdict} |")
    print("\n### GCI of two probes (Celik et al. 2008, three finest grids)\n")
    print("| method | probe (x, t) | finest | extrapolated | exact | p | GCI_fine | "
          "error of finest | error of extrapolated | least squares p, extrapolated |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for g in d["convergence"]:
        for p in g["gci"]:
            ls = p["least_squares"] or {}
            exact = p["p_exact"]
            rel = lambda v: abs(v - exact) / abs(exact)
            flags = f" ({', '.join(p['flags'])})" if p["flags"] else ""
            print(f"| {g['group']['method']} | ({p['x']}, {p['t']}) | {p['finest']:.5f} | "
                  f"{p['extrapolated']:.5f} | {exact:.5f} | {p['p']:.3f}{flags} | "
                  f"{100 * p['gci_fine']:.2f} % | {100 * rel(p['finest']):.2f} % | "
                  f"{100 * rel(p['extrapolated']):.3f} % | "
                  f"{ls.get('p', float('nan')):.3f}, {ls.get('extrapolated', float('nan')):.5f} |")
    print()


def self_convergence():
    """Self-convergence of the Table 1 pulse on 31 common points at t_end, against
    its order from the exact solution (README "Convergence with uncertainty")."""
    probes = [{"x": 70.0 + i, "t": 0.25} for i in range(31)]
    body = {"name": "self", "case": "pulse",
            "scene": {"numerics": {"h_ratio": 1.45}, "output": {"probes": probes}},
            "grid": {"dx": [0.02, 0.04, 0.06, 0.08, 0.1], "cfl": [0.1]}}
    g = sweep_json(body, "self")["convergence"][0]
    s, o = g["self"], g["order_l"]
    print(f"self-convergence order {s['order']:.4f} [{s['ci95'][0]:.4f}, {s['ci95'][1]:.4f}] "
          f"over {s['points']} grids and {s['probes']} common points; against the exact "
          f"solution {o['fit']:.4f} [{o['ci95'][0]:.4f}, {o['ci95'][1]:.4f}]\n")

    # The same sweep with field samples instead of probes: 101 points over the
    # whole domain at t_end.
    body = {"name": "self samples", "case": "pulse",
            "scene": {"numerics": {"h_ratio": 1.45}, "output": {"samples": 101}},
            "grid": {"dx": [0.02, 0.04, 0.06, 0.08, 0.1], "cfl": [0.1]}}
    s = sweep_json(body, "samples")["convergence"][0]["self"]
    print(f"on field samples (output.samples = 101): {s['order']:.4f} "
          f"[{s['ci95'][0]:.4f}, {s['ci95'][1]:.4f}] over {s['points']} grids and "
          f"{s['probes']} common points\n")


def space_time():
    """Space and time orders apart from a dx x CFL sweep of the Table 1 pulse, per
    method and integrator (README "Convergence with uncertainty")."""
    body = {"name": "space and time", "case": "pulse",
            "scene": {"numerics": {"h_ratio": 1.45}},
            "grid": {"dx": [0.02, 0.04, 0.06, 0.08, 0.1], "cfl": [0.1, 0.3, 0.5, 0.7, 0.9],
                     "method": ["cspm", "sph"], "integrator": ["leapfrog", "liu-leapfrog"]}}
    r = sweep_json(body, "space_time")
    print("| method | integrator | points | space order | ci95 | time order | ci95 | A (m per m^p) | B | relative residual | asymptotic |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for o in r["orders_by_group"]:
        g, sp, ti = o["group"], o["space"], o["time"]
        ci = lambda x: f"[{x['ci95'][0]:.3f}, {x['ci95'][1]:.3f}]" if x["ci95"] else "-"
        print(f"| {g['method']} | {g['integrator']} | {sp['points']} | {sp['fit']:.3f} | {ci(sp)} "
              f"| {ti['fit']:.3f} | {ci(ti)} | {o['space_coefficient']:.4g} "
              f"| {o['time_coefficient']:.4g} | {o['residual']:.2e} "
              f"| {dict([(True, 'yes'), (False, 'no'), (None, 'unknown')])[o['asymptotic']['in_range']]} |")
    for o in r["orders_by_group"]:
        print(f"\n- {o['group']['method']}, {o['group']['integrator']}: {o['asymptotic']['reason']}")
    bad = [x for x in r["results"] if x["status"] != "succeeded"]
    print(f"\n{len(r['results'])} runs, {len(bad)} not succeeded\n")
    # Coarse grids, where the two free powers trade terms (the verdict's case).
    coarse = {"name": "coarse", "case": "pulse",
              "grid": {"dx": [0.08, 0.1, 0.12, 0.16], "cfl": [0.3, 0.6, 0.9]}}
    o = sweep_json(coarse, "coarse")["orders"]
    ci = lambda x: f"[{x['ci95'][0]:.2f}, {x['ci95'][1]:.2f}]" if x["ci95"] else "(no interval)"
    print(f"coarse grids (dx 0.08..0.16 x CFL 0.3..0.9): space {o['space']['fit']:.2f} {ci(o['space'])}, "
          f"time {o['time']['fit']:.2f} {ci(o['time'])}, in range: {o['asymptotic']['in_range']}\n")


if __name__ == "__main__":
    for table in sys.argv[2:] or ["section4", "kinematics", "boundaries", "walls_convergence",
                                   "cfl_table", "jitter", "stability"]:
        globals()[table]()
