#!/usr/bin/env python3
"""Regenerates the solver tables of docs/ (what used to be README.md's "What the
solver reproduces") from `cspm run` and `cspm sweep run`, so every number there is
the code's.

    cargo build --release && python3 docs/tables.py target/release/cspm > tables.md
    python3 docs/tables.py target/release/cspm plane_pulse plane_duct   # some of them

Each table is printed under the heading it belongs to; copy it over the old one in
the file that holds it:

    docs/validation/paper.md            section4, kinematics, boundaries,
                                        walls_convergence, cfl_table, jitter, stability
    docs/validation/two-dimensions.md   plane_pulse, plane_duct, plane_angles, plane_jitter,
                                        plane_stable, plane_stable_box, plane_absorbing,
                                        plane_stability, plane_sweep
    docs/verification.md                verification, self_convergence, space_time
    docs/validation/three-dimensions.md space_pulse
    docs/validation/pml.md              pml

(docs/interface_window.py and docs/dispersion.py print the two tables of
docs/validation/scenes-1d.md that are not sweeps.) `stability` runs the
`limits.json` that docs/verification.md prints, read from that file. Runs two `cspm
run` at a time (the machine's two cores). Plain Python, no packages.
"""

import json
import os
import resource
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
    print("## Section 4: Table 1 and the convergence study (h/dx 1.45, CFL 0.1)\n")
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
    print("## Kinematics\n")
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
    print("## Boundaries (section 5, dx 0.04, CFL 0.1)\n")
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


def docs_sweep(name, page="verification.md"):
    """The sweep file a page of docs/ writes with `cat > NAME <<'JSON'`, so the table
    printed from it is the example's own."""
    text = open(os.path.join(os.path.dirname(os.path.abspath(__file__)), page)).read()
    start = text.index(f"cat > {name} <<'JSON'\n") + len(f"cat > {name} <<'JSON'\n")
    return json.loads(text[start:text.index("\nJSON\n", start)])


def stability():
    """docs/verification.md's `limits.json`, as that page prints it, run in-process on
    a throwaway database; the numbers docs/validation/paper.md quotes about it are
    printed below the table."""
    import time
    limits = docs_sweep("limits.json")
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
    probes (docs/verification.md, "Convergence with uncertainty")."""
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
    its order from the exact solution (docs/verification.md, "Convergence with uncertainty")."""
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
    method and integrator (docs/verification.md, "Convergence with uncertainty")."""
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


# Two dimensions (issue 19; docs/validation/two-dimensions.md). Every scene is a built-in 2D
# case with overrides; the sweeps go through `cspm sweep run` on throwaway
# databases, so their orders and intervals are the service's convergence groups.

PULSE2D = {"domain": {"x_min": -15.0, "x_max": 15.0, "y_min": -15.0, "y_max": 15.0},
           "numerics": {"t_end": 0.02}, "output": {"times": [0.02]}}
PULSE2D_ARGS = ["--case", "pulse2d", "--set", "domain.x_min=-15", "--set", "domain.x_max=15",
                "--set", "domain.y_min=-15", "--set", "domain.y_max=15", "--t-end", "0.02"]
DX2D = [0.2, 0.1, 0.05]


def ci(o):
    return f"[{o['ci95'][0]:.3f}, {o['ci95'][1]:.3f}]" if o and o["ci95"] else "(no interval)"


def sph_first_moment(h_ratio=1.45):
    """`sum_j V_j (x_j - x_i) dW/dx_i` over the square lattice with the plane's
    cubic spline (10 / (7 pi h^2)): the factor by which SPH's gradient of a linear
    field is off on the lattice (CSPM divides by it)."""
    h = h_ratio
    alpha = 10.0 / (7.0 * math.pi * h * h)
    def dw_dr(r):
        q = r / h
        if q < 1.0:
            return alpha / h * (-3.0 * q + 2.25 * q * q)
        if q < 2.0:
            return alpha / h * (-0.75 * (2.0 - q) ** 2)
        return 0.0
    n = int(2 * h) + 1
    total = 0.0
    for i in range(-n, n + 1):
        for j in range(-n, n + 1):
            r = math.hypot(i, j)
            if r > 0:
                # grad_i W_ij = dW/dr (x_i - x_j) / r; x_j - x_i = i (dx = 1).
                total += -i * i * dw_dr(r) / r
    return total


def plane_pulse():
    print("## The CAA pulse in free field (pulse2d on [-15, 15]^2, b = 2 m, CFL 0.3, t 0.02 s)\n")
    body = {"name": "pulse2d convergence", "case": "pulse2d", "scene": PULSE2D,
            "grid": {"dx": DX2D, "method": ["cspm", "cspm-full", "sph"]}}
    d = sweep_json(body, "pulse2d")
    groups = {g["group"]["method"]: g for g in d["convergence"]}
    methods = ["cspm", "cspm-full", "sph"]
    print("| dx (m) | particles | " + " | ".join(f"{m} l_error / m_error (Pa)" for m in methods) + " |")
    print("|---|---|" + "---|" * len(methods))
    for k, dx in enumerate(DX2D):
        pts = [next(p for p in groups[m]["points"] if abs(p["dx"] - dx) < 1e-12) for m in methods]
        print(f"| {dx} | {pts[0]['particles']} | "
              + " | ".join(f"{g4(p['l_error'])} / {g4(p['m_error'])}" for p in pts) + " |")
    for e in ["l", "m"]:
        print(f"| order of {e}_error in dx (fit, 95 %) | | "
              + " | ".join(f"{groups[m][f'order_{e}']['fit']:.3f} {ci(groups[m][f'order_{e}'])}"
                           for m in methods) + " |")
    print("| rate of l_error in particles (eq. 42 / fit) | | "
          + " | ".join(f"{groups[m]['rate_l']['endpoints']:.3f} / {groups[m]['rate_l']['fit']:.3f}"
                       for m in methods) + " |")
    print("| local orders of l_error, dx 0.1 to 0.05 and 0.2 to 0.1 | | " + " | ".join(
        " and ".join(f"{o:.3f}" for o in groups[m]["asymptotic"]["local_orders"]) for m in methods) + " |")
    o = groups["cspm"]["order_l"]["fit"]
    print(f"\ncspm's order of l_error {o:.3f}: within 0.1 of 2: {'yes' if abs(o - 2) <= 0.1 else 'no'}. "
          f"SPH's lattice first moment `sum_j V_j (x_j - x_i) dW/dx_i` at h = 1.45 dx: "
          f"{sph_first_moment():.4f} (computed here from the kernel; CSPM divides by it)\n")


PULSE3D = {"domain": {"x_min": -6.0, "x_max": 6.0, "y_min": -6.0, "y_max": 6.0,
                      "z_min": -6.0, "z_max": 6.0},
           "numerics": {"t_end": 0.005}, "output": {"times": [0.005]}}
DX3D = [0.5, 0.4, 0.3, 0.25, 0.2]


def space_pulse():
    print("## The Gaussian pulse in space (pulse3d in the rigid cube [-6, 6]^3, b = 2 m, "
          "CFL 0.3, t 5 ms)\n")
    body = {"name": "pulse3d convergence", "case": "pulse3d", "scene": PULSE3D,
            "grid": {"dx": DX3D, "method": ["cspm", "cspm-full"]}}
    d = sweep_json(body, "pulse3d")
    groups = {g["group"]["method"]: g for g in d["convergence"]}
    methods = ["cspm", "cspm-full"]
    print("| dx (m) | particles | " + " | ".join(f"{m} l_error / m_error (Pa)" for m in methods) + " |")
    print("|---|---|" + "---|" * len(methods))
    for dx in DX3D:
        pts = [next(p for p in groups[m]["points"] if abs(p["dx"] - dx) < 1e-12) for m in methods]
        print(f"| {dx} | {pts[0]['particles']} | "
              + " | ".join(f"{g4(p['l_error'])} / {g4(p['m_error'])}" for p in pts) + " |")
    for e in ["l", "m"]:
        print(f"| order of {e}_error in dx (fit, 95 %) | | "
              + " | ".join(f"{groups[m][f'order_{e}']['fit']:.3f} {ci(groups[m][f'order_{e}'])}"
                           for m in methods) + " |")
    print("| rate of l_error in particles (eq. 42 / fit) | | "
          + " | ".join(f"{groups[m]['rate_l']['endpoints']:.3f} / {groups[m]['rate_l']['fit']:.3f}"
                       for m in methods) + " |")
    print()


def plane_duct():
    print("## The pulse off-centre in a duct (duct2d, x in [-15, 15], t 0.02 s, cspm)\n")
    body = {"name": "duct2d convergence", "case": "duct2d",
            "scene": {"domain": {"x_min": -15.0, "x_max": 15.0},
                      "numerics": {"t_end": 0.02}, "output": {"times": [0.02]}},
            "grid": {"dx": DX2D}}
    g = sweep_json(body, "duct2d")["convergence"][0]
    print("| dx (m) | particles | l_error | m_error (Pa) |")
    print("|---|---|---|---|")
    for p in g["points"]:
        print(f"| {p['dx']:g} | {p['particles']} | {g4(p['l_error'])} | {g4(p['m_error'])} |")
    for e in ["l", "m"]:
        o = g[f"order_{e}"]
        print(f"| order of {e}_error in dx (fit, 95 %) | | {o['fit']:.3f} {ci(o)} | |" if e == "l" else
              f"| order of {e}_error in dx (fit, 95 %) | | | {o['fit']:.3f} {ci(o)} |")
    print(f"| rate in particles (eq. 42 / fit) | | {g['rate_l']['endpoints']:.3f} / {g['rate_l']['fit']:.3f} "
          f"| {g['rate_m']['endpoints']:.3f} / {g['rate_m']['fit']:.3f} |\n")


def plane_angles():
    print("## A plane wave at three angles (plane2d, eq. 39, [-20, 20]^2, t 0.05 s, cspm)\n")
    angles, dxs = ["0", "30", "45"], ["0.2", "0.1"]
    res = runs([("--case", "plane2d", "--dx", dx, "--set", f"wave.direction_deg={a}")
                for a in angles for dx in dxs])
    by = {(a, dx): r for (a, dx), r in zip([(a, dx) for a in angles for dx in dxs], res)}
    print("| direction (deg) | " + " | ".join(f"l_error, dx {dx} | ratio to 0 deg" for dx in dxs)
          + " | order (dx 0.2 to 0.1) |")
    print("|---|" + "---|---|" * len(dxs) + "---|")
    for a in angles:
        cells = []
        for dx in dxs:
            r = by[(a, dx)]["l_error"]
            cells.append(f"{g4(r)} | {r / by[('0', dx)]['l_error']:.3f}")
        o = order([(by[(a, dx)]["dx"], by[(a, dx)]["l_error"]) for dx in dxs])
        print(f"| {a} | " + " | ".join(cells) + f" | {o:.3f} |")
    print()


def plane_jitter():
    print("## Disordered particles (pulse2d as above, numerics.jitter, seed 0)\n")
    js, methods = ["0", "0.05", "0.1", "0.2"], ["cspm", "cspm-full", "sph"]
    # dx 0.05 where the run is worth its minute or two (a jittered run builds
    # per-row weights): every method at jitter 0 and 0.05, cspm-full at 0.1 (cspm
    # and sph have lost their order there at dx 0.1); jitter 0.2 grows already at
    # dx 0.1.
    three, two = ["0.2", "0.1", "0.05"], ["0.2", "0.1"]
    dxs = {(j, m): three if j in ("0", "0.05") or (j, m) == ("0.1", "cspm-full") else two
           for j in js for m in methods}
    keys = [(j, m, dx) for j in js for m in methods for dx in dxs[(j, m)]]
    res = runs([(*PULSE2D_ARGS, "--dx", dx, "--method", m, "--set", f"numerics.jitter={j}")
                for j, m, dx in keys])
    by = dict(zip(keys, res))
    # The same scenes run to 0.15 s at dx 0.2 (855 steps: the blow-up watch's growth
    # test needs three windows of 256 steps, which a 0.02 s run does not have).
    long_keys = [(j, m) for j in js[1:] for m in methods]
    long = dict(zip(long_keys, runs([(*PULSE2D_ARGS[:-2], "--t-end", "0.15", "--dx", "0.2",
                                      "--method", m, "--set", f"numerics.jitter={j}")
                                     for j, m in long_keys])))
    def status(r):
        if r["status"] == "ok":
            return "ok"
        kind = "growth" if r["reason"].startswith("grid-scale") else (
            "energy" if r["reason"].startswith("acoustic energy") else "bound")
        return f"diverged at {r['diverged_at_t']:.4f} s ({kind})"
    def cell(r):
        return g4(r["l_error"]) if r["status"] == "ok" else status(r)
    all_dx = ["0.2", "0.1", "0.05"]
    print("| jitter (dx) | method | " + " | ".join(f"l_error, dx {dx}" for dx in all_dx)
          + " | order (fit) | finest pair | energy at 0.02 s over initial, finest dx "
          "| status to 0.15 s, dx 0.2 |")
    print("|---|---|" + "---|" * len(all_dx) + "---|---|---|---|")
    for j in js:
        for m in methods:
            rs = [by[(j, m, dx)] for dx in dxs[(j, m)]]
            pts = [(r["dx"], r["l_error"]) for r in rs if r["status"] == "ok"]
            o = f"{order(pts):.3f}" if len(pts) > 1 else "-"
            pair = f"{order(pts[-2:]):.3f}" if len(pts) > 2 else "-"
            e = rs[-1]["snapshots"][-1]["energy"] / rs[-1]["energy0"] if rs[-1]["status"] == "ok" else None
            lg = status(long[(j, m)]) if (j, m) in long else ""
            cells = [cell(by[(j, m, dx)]) if dx in dxs[(j, m)] else "not run" for dx in all_dx]
            print(f"| {j} | {m} | " + " | ".join(cells) + f" | {o} | {pair} | "
                  + (f"{e:.4f}" if e is not None else "-") + f" | {lg} |")
    print(f"\nwall time of one dx 0.05 run (cspm-full): ordered {by[('0', 'cspm-full', '0.05')]['wall_s']:.1f} s, "
          f"jitter 0.1 {by[('0.1', 'cspm-full', '0.05')]['wall_s']:.1f} s\n")


def plane_stable():
    """cspm-stable on disordered particles against the lattice: pulse2d as above
    (h/dx 1.45, CFL 0.3, t 0.02 s), seed 1, every run on its own (set-up and step
    times are the run's), and the limit each cloud reports."""
    print("## cspm-stable on disordered particles (pulse2d as above)\n")
    cases = [("cspm-full", "0"), ("cspm-stable", "0.2"), ("cspm-stable", "0.3"),
             ("cspm-full", "0.2")]
    dxs = ["0.2", "0.1", "0.05"]
    keys = [(m, j, dx) for m, j in cases for dx in dxs]
    res = [run(*PULSE2D_ARGS, "--dx", dx, "--method", m, "--set", f"numerics.jitter={j}")
           for m, j, dx in keys]
    by = dict(zip(keys, res))
    print("| method | jitter (dx) | " + " | ".join(f"l_error, dx {dx}" for dx in dxs)
          + " | order (fit) | finest pair | over the lattice, dx 0.05 | cfl_limit, dx 0.05 "
          "| set-up + solve, dx 0.05, s |")
    print("|---|---|" + "---|" * len(dxs) + "---|---|---|---|---|")
    lattice = by[("cspm-full", "0", "0.05")]["l_error"]
    for m, j in cases:
        rs = [by[(m, j, dx)] for dx in dxs]
        ok = [r for r in rs if r["status"] == "ok"]
        pts = [(r["dx"], r["l_error"]) for r in ok]
        cells = [g4(r["l_error"]) if r["status"] == "ok" else f"diverged at {r['diverged_at_t']:.4f} s"
                 for r in rs]
        o = f"{order(pts):.3f}" if len(pts) > 1 else "-"
        pair = f"{order(pts[-2:]):.3f}" if len(pts) > 2 else "-"
        f = rs[-1]
        ratio = f"{f['l_error'] / lattice:.3f}" if f["status"] == "ok" else "-"
        lim = f"{f['cfl_limit']:.4f}" if f.get("cfl_limit") else "-"
        t = f"{f['wall_s'] - f['solve_s']:.1f} + {f['solve_s']:.1f}"
        print(f"| {m} | {j} | " + " | ".join(cells) + f" | {o} | {pair} | {ratio} | {lim} | {t} |")
    print()


def plane_stable_box():
    """Long runs of cspm-stable in a closed rigid box ([-8, 8]^2, dx 0.2, the CAA
    pulse at the centre, output.exact = false): each cloud's limit from a short
    run, then 20,000 steps at 0.9 of it; the lattice (cspm-full) and cspm-full on
    the jittered cloud beside them."""
    print("## cspm-stable in a closed rigid box, 20,000 steps at 0.9 of each cloud's limit\n")
    box = ["--case", "pulse2d", "--dx", "0.2", "--set", "output.exact=false"]
    for k, v in [("x_min", -8), ("x_max", 8), ("y_min", -8), ("y_max", 8)]:
        box += ["--set", f"domain.{k}={v}"]
    for side in ["left", "right", "bottom", "top"]:
        box += ["--set", f"boundary.{side}.kind=rigid"]
    configs = [("cspm-full", "lattice", "0", 1, 1.45), ("cspm-stable", "lattice", "0.3", 1, 1.45),
               ("cspm-stable", "lattice", "0.3", 2, 1.45), ("cspm-stable", "lattice", "0.35", 3, 1.45),
               ("cspm-stable", "lattice", "0.35", 1, 1.2), ("cspm-stable", "lattice", "0.2", 2, 1.2),
               ("cspm-stable", "relaxed", "0", 1, 1.45), ("cspm-stable", "relaxed", "0.2", 1, 1.45),
               ("cspm-full", "lattice", "0.3", 1, 1.45)]
    def args(m, cloud, j, seed, h):
        return [*box, "--method", m, "--set", f"numerics.cloud={cloud}", "--set",
                f"numerics.jitter={j}", "--set", f"numerics.seed={seed}", "--set",
                f"numerics.h_ratio={h}"]
    print("| method | cloud | jitter (dx) | seed | h/dx | cfl_limit | CFL run | steps | status "
          "| energy_drift | set-up, s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for m, cloud, j, seed, h in configs:
        probe = run(*args(m, cloud, j, seed, h), "--t-end", "0.001")
        # cspm-full on a disordered cloud reports no limit (its operator is not
        # skew): it runs at the lattice's 0.9.
        limit = probe.get("cfl_limit") or 2.7318
        cfl = 0.9 * limit
        t_end = 20000 * cfl * 0.2 / 340.0
        r = run(*args(m, cloud, j, seed, h), "--cfl", f"{cfl:.6f}", "--t-end", f"{t_end:.6f}")
        st = r["status"] if r["status"] == "ok" else f"diverged at step {r.get('diverged_at_step', '?')}"
        drift = f"{r['energy_drift']:.2e}" if r.get("energy_drift") is not None else "-"
        lim = f"{probe['cfl_limit']:.4f}" if probe.get("cfl_limit") else "-"
        print(f"| {m} | {cloud} | {j} | {seed} | {h} | {lim} | {r['cfl']:.4f} | {r['steps_done']} "
              f"| {st} | {drift} | {r['wall_s'] - r['solve_s']:.1f} |")
    print()


def plane_absorbing():
    """The absorbing side against the angle of incidence: a Ricker plane wave
    (peak wavenumber 2 rad/m, 1 Pa) crosses the right side of A = [-16, 0] x
    [-16, 16] (absorbing; left, bottom and top incident) and of B = [-16, 12] x
    [-16, 16] (the same lattice, 12 m more fluid): p_A - p_B over A is the wave
    A's side reflects, nothing else (dispersion and the incident sides are the
    same in both). The wave starts clear of x = 0 over the domain and is measured
    when its centre is 6 m past the side at y = 0, over 0 <= y <= 10 m, apart at
    x <= -4 m (the reflected wave by then) and x > -4 m (next to the side)."""
    print("## The absorbing side against the angle of incidence (Ricker plane wave, CFL 0.3, cspm)\n")
    angles, dxs = [0, 15, 30, 45, 60], ["0.2", "0.1"]
    def args(theta, dx, x_max):
        a = math.radians(theta)
        s0 = -16.0 * math.sin(a) - 5.0          # the support (4.5 m) clear of x = 0
        t = (6.0 - s0) / 340.0
        return ("--case", "plane2d", "--dx", dx, "--t-end", f"{t:.6f}", "--fields",
                "--set", "wave.kind=ricker", "--set", "wave.peak_wavenumber=2",
                "--set", f"wave.direction_deg={theta}",
                "--set", f"wave.x0={s0 * math.cos(a):.9f}", "--set", f"wave.y0={s0 * math.sin(a):.9f}",
                "--set", "domain.x_min=-16", "--set", f"domain.x_max={x_max}",
                "--set", "domain.y_min=-16", "--set", "domain.y_max=16",
                "--set", "boundary.right.kind=absorbing")
    keys = [(th, dx, xm) for th in angles for dx in dxs for xm in [0, 12]]
    res = dict(zip(keys, runs([args(*k) for k in keys])))
    def reflected(th, dx):
        """The largest |p_A - p_B| with its sign and place, away from the side
        (x <= -4 m: the reflected wave) and next to it (x > -4 m)."""
        a, b = res[(th, dx, 0)]["snapshots"][-1], res[(th, dx, 12)]["snapshots"][-1]
        d = float(dx)
        pb = {(round(x / d), round(y / d)): p for x, y, p in zip(b["x"], b["y"], b["p"])}
        diff = [(pa - pb[(round(x / d), round(y / d))], x, y)
                for x, y, pa in zip(a["x"], a["y"], a["p"]) if 0.0 <= y <= 10.0]
        largest = lambda vs: max(vs, key=lambda v: abs(v[0]))
        return (largest([v for v in diff if v[1] <= -4.0]),
                largest([v for v in diff if v[1] > -4.0]))
    show = lambda v: f"{v[0]:+.4f} at ({v[1]:.1f}, {v[2]:.1f})"
    print("| angle of incidence (deg) | Mur's R = (cos - 1) / (cos + 1) | R^2 | "
          + " | ".join(f"dx {dx}: reflected wave, x <= -4 m (Pa; at x, y) | dx {dx}: next to the side, x > -4 m"
                       for dx in dxs) + " | reflected wave over Mur's, dx 0.1 |")
    print("|---|---|---|" + "---|---|" * len(dxs) + "---|")
    for th in angles:
        c = math.cos(math.radians(th))
        mur = (c - 1.0) / (c + 1.0)
        cells = []
        for dx in dxs:
            away, near = reflected(th, dx)
            cells.append(f"{show(away)} | {show(near)}")
        v = reflected(th, "0.1")[0][0]
        ratio = f"{abs(v) / abs(mur):.3f}" if mur != 0 else "-"
        print(f"| {th} | {mur:+.4f} | {mur * mur:.4f} | " + " | ".join(cells) + f" | {ratio} |")
    print()


def plane_stability():
    """Where 2D runs stop being stable, against the report's `cfl_limit` (the
    interior stencil's von Neumann limit), and what running near it buys. The
    interior: plane2d with every side carrying the exact wave (variant exact,
    nothing of Mur), dx 0.4, 300 steps at 0.98 and 1.02 of the limit. Mur's
    absorbing sides: pulse2d on [-8, 8]^2 at dx 0.4 for 3000 steps (the pulse
    leaves by step 100) at CFL 1 to 1.8 (those under the limit); stable means its energy at the
    end is under 1e-3 of the start and still falling. The error: pulse2d on
    [-15, 15]^2 at dx 0.1 to t 0.02 s (the free field; nothing reaches the sides)."""
    print("## The stability limit in 2D and the error near it\n")
    cases = [("cspm", 1.0), ("cspm", 1.2), ("cspm", 1.45), ("cspm-full", 1.0), ("sph", 1.45)]
    ladder_cfl = [1.0, 1.2, 1.3, 1.4, 1.5, 1.6, 1.8]
    def limit_of(m, h):
        return run("--case", "plane2d", "--dx", "0.4", "--t-end", "0.001", "--method", m,
                   "--set", f"numerics.h_ratio={h}")["cfl_limit"]
    limits = {c: limit_of(*c) for c in cases}
    exact = [a for side in ("left", "right", "bottom", "top")
             for a in ("--set", f"boundary.{side}.variant=exact")]
    def interior(m, h, cfl):
        return ("--case", "plane2d", "--dx", "0.4", "--cfl", f"{cfl}", "--method", m,
                "--set", f"numerics.h_ratio={h}", "--t-end", f"{300 * cfl * 0.4 / 340}",
                "--set", "output.times=[0.0]", *exact)
    def mur(m, h, cfl):
        return ("--case", "pulse2d", "--dx", "0.4", "--cfl", f"{cfl}", "--method", m,
                "--set", f"numerics.h_ratio={h}", "--t-end", f"{3000 * cfl * 0.4 / 340}",
                "--set", "domain.x_min=-8", "--set", "domain.x_max=8",
                "--set", "domain.y_min=-8", "--set", "domain.y_max=8",
                "--set", "output.times=[0.0]")
    def pulse(m, h, cfl):
        return ("--case", "pulse2d", "--dx", "0.1", "--cfl", f"{cfl}", "--method", m,
                "--set", f"numerics.h_ratio={h}", "--t-end", "0.02",
                "--set", "domain.x_min=-15", "--set", "domain.x_max=15",
                "--set", "domain.y_min=-15", "--set", "domain.y_max=15")
    jobs = []
    for c in cases:
        L = limits[c]
        jobs += [interior(*c, 0.98 * L), interior(*c, 1.02 * L)]
        jobs += [mur(*c, cfl) for cfl in ladder_cfl if cfl < L]
        jobs += [pulse(*c, 0.3), pulse(*c, 0.5 * L), pulse(*c, 0.99 * L)]
    res = iter(runs(jobs))
    print("| method, h/dx | cfl_limit (von Neumann) | interior at 0.98 / 1.02 of it | "
          "Mur sides, 3000 steps: stable up to / grows from (CFL) | "
          "pulse2d dx 0.1 l_error at CFL 0.3 / half the limit / 0.99 of it |")
    print("|---|---|---|---|---|")
    for m, h in cases:
        L = limits[(m, h)]
        lo, hi = next(res), next(res)
        ladder = [next(res) for cfl in ladder_cfl if cfl < L]
        ok = lambda r: (r["status"] == "ok"
                        and r["snapshots"][-1]["energy"] < 1e-3 * r["energy0"])
        stable = [r["cfl"] for r in ladder if ok(r)]
        grows = [r["cfl"] for r in ladder if not ok(r)]
        p = [next(res) for _ in range(3)]
        mur_col = (f"{max(stable):.3f} / {min(grows):.3f}" if stable and grows
                   else f"{max(stable):.3f} / none up to {ladder[-1]['cfl']:.3f}" if stable
                   else f"none from {ladder[0]['cfl']:.3f}")
        print(f"| {m}, {h:g} | {L:.4f} | {lo['status']} ({lo['cfl']:.3f}) / {hi['status']} "
              f"({hi['cfl']:.3f}) | {mur_col} | "
              + " / ".join(f"{g4(r['l_error'])} ({r['cfl']:.3f})" for r in p) + " |")
    print()


def plane_sweep():
    """`cspm sweep run` of a 2D sweep as the CLI prints it (3 dx x 2 methods)."""
    body = {"name": "plane2d convergence", "case": "plane2d",
            "grid": {"dx": [0.4, 0.2, 0.1], "method": ["cspm", "sph"]}}
    with tempfile.TemporaryDirectory() as tmp:
        spec = os.path.join(tmp, "plane2d.json")
        with open(spec, "w") as f:
            json.dump(body, f)
        out = subprocess.run([CSPM, "sweep", "run", spec, "--database",
                              os.path.join(tmp, "plane2d.db")],
                             check=True, capture_output=True, text=True)
    print("```text")
    print(json.dumps(body))
    print(out.stdout.rstrip())
    print("```\n")


SIDES = ("left", "right", "bottom", "top")


def pml():
    """Perfectly matched layers (`boundary.<side>.kind = "pml"`), each measured
    by the domain-size comparison: a run A against the same lattice on a larger
    domain B where nothing has come back yet, |p_A - p_B| over A's fluid being
    what A's sides sent back. The pulse: b = 1 m, 1 Pa at the centre of
    [-6, 6]^2, every side a layer (or Mur), against B = [-24, 24]^2, at c0 t =
    10 and 14 m, over the incident peak at the side (the largest |p| on A's
    sides at c0 t = 6 m); near a corner is |x| and |y| both over 3 m. Plane
    waves: the Ricker wave of plane_absorbing (peak wavenumber 2 rad/m, 1 Pa)
    through the right side of A = [-16, 0] x [-32, 32] (left, bottom, top
    incident) against B = [-16, 12] x [-32, 32], when its centre is 6 m past the
    side at y = 0; the side is 0 <= y <= 10 m (the corner waves have not reached
    it), the corners the rest of A. Then stability near the interior's limit and
    the cost on pulse2d."""
    print("## Perfectly matched layers (split field, cspm, h/dx 1.45, CFL 0.3)\n")
    c0 = 340.0

    def pulse_args(half, dx, side, times, more=()):
        a = ["--case", "pulse2d", "--dx", dx, "--fields", "--set", "wave.half_width=1",
             "--set", "output.exact=false", "--t-end", f"{max(times):.9f}",
             "--set", "output.times=[" + ",".join(f"{t:.9f}" for t in times) + "]"]
        for k in ("x_min", "y_min"):
            a += ["--set", f"domain.{k}={-half}"]
        for k in ("x_max", "y_max"):
            a += ["--set", f"domain.{k}={half}"]
        for s in SIDES:
            for kv in side:
                a += ["--set", f"boundary.{s}.{kv}"]
        return a + list(more)

    def by_site(snap, d):
        return {(round(x / d), round(y / d)): p for x, y, p in zip(snap["x"], snap["y"], snap["p"])}

    times = [10.0 / c0, 14.0 / c0]
    dxs = ["0.2", "0.1", "0.05"]
    # B: [-24, 24]^2, and [-15, 15]^2 at dx 0.05 (the limit on field values);
    # either holds nothing that came back from its sides by c0 t = 14 m (the
    # front meets x = 15 at c0 t = 12 m). The incident peak: [-8, 8]^2 at
    # c0 t = 6 m, before anything returns from its sides.
    big_half = {"0.2": 24, "0.1": 24, "0.05": 15}
    thick = [4, 8, 16, 32]
    sides = [("Mur (absorbing)", ["kind=absorbing"])] + [
        (f"pml, {t} layers", ["kind=pml", f"thickness={t}"]) for t in thick] + [
        ("pml, 8 layers, m 3, R0 1e-6 (the thick layers' defaults)",
         ["kind=pml", "thickness=8", "profile_order=3", "reflection=1e-6"])]
    keys = [(dx, name) for dx in dxs for name, _ in sides]
    side_of = dict(sides)
    results = runs([pulse_args(big_half[dx], dx, ["kind=absorbing"], times) for dx in dxs]
                   + [pulse_args(8, dx, ["kind=absorbing"], [6.0 / c0]) for dx in dxs]
                   + [pulse_args(6, dx, side_of[name], times) for dx, name in keys])
    big = dict(zip(dxs, results[:len(dxs)]))
    at6 = dict(zip(dxs, results[len(dxs):2 * len(dxs)]))
    small = dict(zip(keys, results[2 * len(dxs):]))

    def back(dx, name):
        d = float(dx)
        b = [by_site(s, d) for s in big[dx]["snapshots"]]
        a = [by_site(s, d) for s in small[(dx, name)]["snapshots"]]
        edge = round(6.0 / d)
        peak = max(abs(p) for (i, j), p in by_site(at6[dx]["snapshots"][-1], d).items()
                   if max(abs(i), abs(j)) == edge and min(abs(i), abs(j)) <= edge)
        out = []
        for k in (0, 1):
            corner = lambda i, j: abs(i) * d > 3.0 and abs(j) * d > 3.0
            diff = [(abs(p - b[k][s]), corner(*s)) for s, p in a[k].items()]
            out.append((max(v for v, c in diff if not c) / peak, max(v for v, c in diff if c) / peak))
        return out

    print("The pulse (b = 1 m at the centre of [-6, 6]^2, every side alike) against [-24, 24]^2: "
          "largest |p_A - p_B| over the incident peak at the side, on the sides / near the "
          "corners, at c0 t = 10 and 14 m:\n")
    print("| sides | " + " | ".join(f"dx {dx}: c0 t = 10 m | dx {dx}: c0 t = 14 m" for dx in dxs)
          + " | particles the layers add (dx 0.1) |")
    print("|---|" + "---|---|" * len(dxs) + "---|")
    for name, _ in sides:
        cells = []
        for dx in dxs:
            for side, corner in back(dx, name):
                cells.append(f"{side:.2e} / {corner:.2e}")
        added = small[("0.1", name)].get("layer_particles") or 0
        print(f"| {name} | " + " | ".join(cells) + f" | {added} |")
    print()

    def wave_args(theta, dx, x_max, side):
        a = math.radians(theta)
        s0 = -32.0 * math.sin(a) - 5.0          # the support (4.5 m) clear of x = 0
        t = (6.0 - s0) / c0
        # One snapshot (the last): at dx 0.05 B's fields fit the limit once.
        return ["--case", "plane2d", "--dx", dx, "--t-end", f"{t:.6f}", "--fields",
                "--set", "wave.kind=ricker", "--set", "wave.peak_wavenumber=2",
                "--set", "output.exact=false", "--set", f"output.times=[{t:.6f}]",
                "--set", f"wave.direction_deg={theta}",
                "--set", f"wave.x0={s0 * math.cos(a):.9f}", "--set", f"wave.y0={s0 * math.sin(a):.9f}",
                "--set", "domain.x_min=-16", "--set", f"domain.x_max={x_max}",
                "--set", "domain.y_min=-32", "--set", "domain.y_max=32",
                *[f for kv in side for f in ("--set", f"boundary.right.{kv}")]]
    angles, wdx = [0, 15, 30, 45, 60], ["0.2", "0.1", "0.05"]
    wsides = [("Mur", ["kind=absorbing"]), ("pml 8", ["kind=pml", "thickness=8"]),
              ("pml 8, m 3, R0 1e-6",
               ["kind=pml", "thickness=8", "profile_order=3", "reflection=1e-6"]),
              ("pml 16", ["kind=pml", "thickness=16"])]
    wkeys = [(th, dx, name) for th in angles for dx in wdx for name, _ in wsides]
    bkeys = [(th, dx) for th in angles for dx in wdx]
    wres = runs([wave_args(th, dx, 12, ["kind=absorbing"]) for th, dx in bkeys]
                + [wave_args(th, dx, 0, dict(wsides)[name]) for th, dx, name in wkeys])
    wbig = dict(zip(bkeys, wres[:len(bkeys)]))
    wsmall = dict(zip(wkeys, wres[len(bkeys):]))

    def reflected(th, dx, name):
        d = float(dx)
        b = by_site(wbig[(th, dx)]["snapshots"][-1], d)
        a = by_site(wsmall[(th, dx, name)]["snapshots"][-1], d)
        diff = [(abs(p - b[s]), s[1] * d) for s, p in a.items()]
        return (max(v for v, y in diff if 0.0 <= y <= 10.0),
                max(v for v, y in diff if not 0.0 <= y <= 10.0))

    print("A Ricker plane wave (1 Pa) through the right side of [-16, 0] x [-32, 32] against "
          "[-16, 12] x [-32, 32]: largest |p_A - p_B| (Pa, so over the incident peak) on the side "
          "(0 <= y <= 10 m) / elsewhere (the corners with the incident sides):\n")
    print("| angle (deg) | " + " | ".join(f"dx {dx}: {name}" for dx in wdx for name, _ in wsides) + " |")
    print("|---|" + "---|" * (len(wdx) * len(wsides)))
    for th in angles:
        cells = [reflected(th, dx, name) for dx in wdx for name, _ in wsides]
        print(f"| {th} | " + " | ".join(f"{s:.2e} / {c:.2e}" for s, c in cells) + " |")
    print()

    def end_args(right, x_max=150):
        return ["--case", "absorbing", "--fields", "--set", f"domain.x_max={x_max}",
                "--set", "output.times=[0.6]",
                *[f for kv in right for f in ("--set", f"boundary.right.{kv}")]]
    ends = [("Mur (absorbing)", ["kind=absorbing"])] + [
        (f"pml, {t} rows", ["kind=pml", f"thickness={t}"]) for t in (16, 32, 64)]
    eres = runs([end_args(["kind=absorbing"], 400)] + [end_args(e) for _, e in ends])
    far = eres[0]["snapshots"][-1]["p"]
    print("1D: the `absorbing` case (dx 0.04, CFL 0.1, the pulse gone through the end at 150 m by "
          "0.6 s) with its right end Mur or a layer: m_error against the exact free field at 0.6 s "
          "(the lattice's dispersion left behind is most of it), and the largest |p_A - p_B| "
          "against the same lattice on [-10, 400] m (what the end sent back):\n")
    print("| right end | m_error at 0.6 s (Pa) | what came back (Pa) | wall_s |")
    print("|---|---|---|---|")
    for (name, _), r in zip(ends, eres[1:]):
        snap = r["snapshots"][-1]
        back = max(abs(a - b) for a, b in zip(snap["p"], far))
        print(f"| {name} | {snap['m_error']:.3e} | {back:.2e} | {r['wall_s']:.3f} |")
    print()

    def limit_of(h):
        return run("--case", "plane2d", "--dx", "0.4", "--t-end", "0.001",
                   "--set", f"numerics.h_ratio={h}")["cfl_limit"]
    hs = [1.0, 1.45]
    stab = []
    for h in hs:
        cfl = 0.98 * limit_of(h)
        t = 20000 * cfl * 0.1 / c0
        stab.append((h, cfl, t))
    sres = runs([pulse_args(6, "0.1", side, [t], ("--cfl", f"{cfl}", "--set", f"numerics.h_ratio={h}"))
                 for h, cfl, t in stab for side in (["kind=pml"], ["kind=absorbing"])])
    print("Stability: the pulse on [-6, 6]^2 at dx 0.1, every side alike, 20,000 steps at 0.98 of "
          "the interior's cfl_limit; the energy left in the fluid over the initial:\n")
    print("| h/dx | CFL | pml (16 layers): status, energy left | Mur: status, energy left |")
    print("|---|---|---|---|")
    for k, (h, cfl, _) in enumerate(stab):
        cells = []
        for r in sres[2 * k:2 * k + 2]:
            left = (1.0 + r["energy_drift"]) if r.get("energy_drift") is not None else None
            where = f" at step {r['diverged_at_step']}" if r["status"] == "diverged" else ""
            cells.append(f"{r['status']}{where}, {left:.2e}" if left is not None else f"{r['status']}{where}")
        print(f"| {h} | {cfl:.4f} | " + " | ".join(cells) + " |")
    print()

    def cost(side, threads):
        """The run's CPU time (user, s) and its solve_s, on `threads` threads."""
        env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
        args = [CSPM, "run", "--case", "pulse2d", "--set", "output.exact=false",
                *[f for s in SIDES for f in ("--set", f"boundary.{s}.{side}")]]
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
        out = subprocess.run(args, check=True, capture_output=True, text=True, env=env)
        cpu = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime - before
        return cpu, json.loads(out.stdout)["solve_s"]
    print("Cost: pulse2d (dx 0.1, [-25, 25]^2, 251,001 particles, 340 steps, no exact "
          "solution) with Mur sides and with pml sides at the default 16 layers (33,088 "
          "particles more), the least of five alternating runs each:\n")
    print("| threads | measure | Mur (s) | pml (s) | pml over Mur |")
    print("|---|---|---|---|---|")
    for threads in (1, 2):
        got = {"kind=absorbing": [], "kind=pml": []}
        for _ in range(5):
            for side in got:
                got[side].append(cost(side, threads))
        for k, what in ((0, "CPU time of the whole run (user)"), (1, "solve_s (the steps' wall time)")):
            fluid = min(v[k] for v in got["kind=absorbing"])
            layers = min(v[k] for v in got["kind=pml"])
            print(f"| {threads} | {what} | {fluid:.3f} | {layers:.3f} | "
                  f"{100.0 * (layers / fluid - 1.0):+.1f} % |")
    print()

if __name__ == "__main__":
    for table in sys.argv[2:] or ["section4", "kinematics", "boundaries", "walls_convergence",
                                   "cfl_table", "jitter", "stability"]:
        globals()[table]()
