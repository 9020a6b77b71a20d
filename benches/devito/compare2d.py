"""Issue 20 goal 3, side by side: cspm-sweep's `pulse2d` (release binary, `cspm
bench`) against Devito (peer2d.py, space order 2 and 4) on the 2D CAA pulse on
[-15, 15]^2 to t_end 0.02 s, for l_error <= 1e-2 and <= 1e-3 at each code's best.

    python compare2d.py CSPM_BIN DEVITO_PYTHON [--rounds 3] [--repeat 5] [--scan-repeat 1]
                 [--reuse ARTIFACTS.json] [--stat median|min]

1. Scan: each code over dx in {0.3, 0.2, 0.15, 0.12, 0.1, 0.075, 0.06, 0.05} and
   a CFL range up to just below each scheme's interior stability limit (ours:
   0.6-2.7 at h/dx 1.45, limit 2.73, and 0.6-1.9 at h/dx 1.0, limit 1.917, from
   `plane::dispersion`; Devito so2 0.3-0.7, limit 0.707, so4 0.3-0.6, limit
   0.606). Nothing reaches the sides by t_end, so the sides' own limits (Mur's,
   CFL 1.5 over thousands of steps) do not enter.
2. For each target the fastest configuration of each code that reaches it.
3. Those picks timed again side by side: `--rounds` rounds alternating the codes,
   each `--repeat` runs; the median over the rounds of each round's median.

Both cores for both: RAYON_NUM_THREADS=2 for ours (the solver splits the rows
over the threads from its default size up), DEVITO_LANGUAGE=openmp and
OMP_NUM_THREADS=2 for Devito. Devito's time is `op.apply` alone (JIT excluded).
Ours is the run's solve time, `cspm bench`'s `solve_*_s` (the report's
`solve_s`: from the first step to the last, without the setup before them, the
weights, and without the snapshot: its exact solution is tabulated in r by
quadrature, about 0.12 s at t 0.02 s on one core whatever dx); the whole run's
wall time is printed beside it. The picks are each code's least work (points x
steps) reaching the target: on a shared machine the scan's single timings are
too noisy to rank configurations of one code, whose cost per point-step is
about constant; the picks' times are then measured side by side.
Raw numbers go to artifacts/devito-compare2d.json.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
T_END = 0.02
TARGETS = [1e-2, 1e-3]
DX = [0.3, 0.2, 0.15, 0.12, 0.1, 0.075, 0.06, 0.05]
OURS_CFL = {1.45: [0.6, 1.2, 1.8, 2.2, 2.5, 2.7], 1.0: [0.6, 1.2, 1.5, 1.7, 1.8, 1.85, 1.9]}
DEV_CFL = {2: [0.3, 0.4, 0.5, 0.6, 0.7], 4: [0.3, 0.4, 0.5, 0.6]}
DOMAIN = ["--set", "domain.x_min=-15", "--set", "domain.x_max=15",
          "--set", "domain.y_min=-15", "--set", "domain.y_max=15"]


def run(args, env):
    e = dict(os.environ, **env)
    return subprocess.run(args, check=True, capture_output=True, text=True, env=e).stdout


def ours(cspm, repeat, grid=None, t_end=T_END, one=None):
    args = [cspm, "bench", "--case", "pulse2d", *DOMAIN, "--t-end", str(t_end),
            "--repeat", str(repeat)]
    for key, values in (grid or {}).items():
        args += ["--grid", f"{key}={','.join(str(v) for v in values)}"]
    if one:
        args += ["--dx", str(one["dx"]), "--cfl", str(one["cfl"]), "--h-ratio", str(one["h"])]
    return json.loads(run(args, {"RAYON_NUM_THREADS": "2"}))["configs"]


def devito(python, repeat, dx, cfl, orders):
    args = [python, os.path.join(HERE, "peer2d.py"), "--dx", ",".join(map(str, dx)),
            "--cfl", ",".join(map(str, cfl)), "--space-order", ",".join(map(str, orders)),
            "--t-end", str(T_END), "--repeat", str(repeat)]
    out = run(args, {"DEVITO_LANGUAGE": "openmp", "OMP_NUM_THREADS": "2"})
    return [json.loads(line) for line in out.splitlines() if line.strip()]


def h_of(c):
    return round(c["h"] / c["dx"], 3)


def best(configs, target, key="work"):
    ok = [c for c in configs if c.get("l_error") is not None and c["l_error"] <= target
          and c.get("status", "ok") == "ok"]
    return min(ok, key=lambda c: c[key]) if ok else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cspm")
    ap.add_argument("python")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scan-repeat", type=int, default=1)
    ap.add_argument("--reuse", metavar="JSON", help="take the scan from an earlier run's artifacts file")
    ap.add_argument("--stat", choices=["median", "min"], default="median",
                    help="each series of runs' figure side by side (min: the least disturbed run)")
    a = ap.parse_args()
    stamp = lambda: time.strftime("%H:%M:%S", time.gmtime())
    load = lambda: open("/proc/loadavg").read().split()[0]
    print(f"start {stamp()} UTC, load {load()}", file=sys.stderr)

    if a.reuse:
        with open(a.reuse) as f:
            scan = json.load(f)["scan"]
        c_ours, c_dev = scan["cspm"], scan["devito"]
        print(f"scan reused from {a.reuse}", file=sys.stderr)
    else:
        # 1. The scans.
        c_ours = []
        for hr, cfls in OURS_CFL.items():
            for c in ours(a.cspm, a.scan_repeat, {"dx": DX, "cfl": cfls, "numerics.h_ratio": [hr]}):
                c["h_ratio"] = hr
                c["work"] = c["particles"] * c["steps"]
                c_ours.append(c)
        print(f"ours scanned {stamp()}, load {load()}", file=sys.stderr)
        c_dev = []
        for so, cfls in DEV_CFL.items():
            for c in devito(a.python, a.scan_repeat, DX, cfls, [so]):
                c["work"] = c["points"] * c["steps"]
                c_dev.append(c)
        print(f"devito scanned {stamp()}, load {load()}", file=sys.stderr)

    print(f"### Scan (CFL, l_error, ms; {a.scan_repeat} timed run(s) each after a warm-up)\n")
    print("| dx | ours h/dx 1.0: CFL l_error ms (fastest run: ours the whole run, Devito op.apply) | ours h/dx 1.45 | Devito so2 | Devito so4 |")
    print("|---|---|---|---|---|")
    fmt = lambda cs: "<br>".join(
        f"{c['cfl']:.3f} {c['l_error']:.2e} {c['min_s'] * 1e3:.1f}" if c.get("l_error") is not None
        and c.get("status", "ok") == "ok" else f"{c['cfl']:.3f} {c.get('status')}" for c in cs)
    for dx in DX:
        row = [fmt([c for c in c_ours if abs(c["dx"] - dx) < 1e-9 and c["h_ratio"] == hr])
               for hr in (1.0, 1.45)]
        row += [fmt([c for c in c_dev if abs(c["dx"] - dx) < 1e-9 and c["space_order"] == so])
                for so in (2, 4)]
        print(f"| {dx:g} | " + " | ".join(row) + " |")
    print()

    # 2. The picks.
    picks = {}
    for t in TARGETS:
        picks[t] = {"ours": best(c_ours, t),
                    "so2": best([c for c in c_dev if c["space_order"] == 2], t),
                    "so4": best([c for c in c_dev if c["space_order"] == 4], t)}

    # 3. The picks side by side, alternating.
    timed = {t: {k: [] for k in ("ours", "ours_wall", "so2", "so4")} for t in TARGETS}
    l_err = {t: {} for t in TARGETS}
    for r in range(a.rounds):
        for t in TARGETS:
            p = picks[t]
            if p["ours"]:
                one = {"dx": p["ours"]["dx"], "cfl": p["ours"]["cfl_requested"], "h": p["ours"]["h_ratio"]}
                w = ours(a.cspm, a.repeat, one=one)[0]
                # The solve time is the run's own (`solve_*_s`: the steps, without
                # the setup before them and the exact solution after).
                timed[t]["ours_wall"].append(w[f"{a.stat}_s"])
                timed[t]["ours"].append(w[f"solve_{a.stat}_s"])
                l_err[t]["ours"] = w["l_error"]
            for so in (2, 4):
                p_ = p[f"so{so}"]
                if p_:
                    d = devito(a.python, a.repeat, [p_["dx"]], [p_["cfl_requested"]], [so])[0]
                    timed[t][f"so{so}"].append(d[f"{a.stat}_s"])
                    l_err[t][f"so{so}"] = d["l_error"]
        print(f"round {r + 1} done {stamp()}, load {load()}", file=sys.stderr)
    med = {t: {k: (statistics.median(v) if v else None) for k, v in d.items()} for t, d in timed.items()}

    print(f"### Time to l_error target, side by side ({a.rounds} alternating rounds of "
          f"{a.repeat} runs; the median over the rounds of each series' {a.stat})\n")
    print("| l_error <= | ours: dx, CFL, h/dx, particles, l_error | ours solve s (wall s) | "
          "Devito so2: dx, CFL, l_error | so2 s | Devito so4: dx, CFL, l_error | so4 s | "
          "ours / so2 | ours / so4 |")
    print("|---|---|---|---|---|---|---|---|---|")
    for t in TARGETS:
        p, m, le = picks[t], med[t], l_err[t]
        o = p["ours"]
        co = (f"{o['dx']:g}, {o['cfl']:.3f}, {o['h_ratio']:g}, {o['particles']}, {le['ours']:.2e} | "
              f"{m['ours']:.4f} ({m['ours_wall']:.4f})") if o else "not reached | -"
        cols = [co]
        for so in (2, 4):
            d = p[f"so{so}"]
            cols.append(f"{d['dx']:g}, {d['cfl']:.3f}, {le[f'so{so}']:.2e} | {m[f'so{so}']:.4f}"
                        if d else "not reached | -")
        ratios = [f"{m['ours'] / m[k]:.2f}" if o and m[k] else "-" for k in ("so2", "so4")]
        print(f"| {t:g} | " + " | ".join(cols) + " | " + " | ".join(ratios) + " |")
    print(f"\nend {stamp()} UTC, load {load()}")
    os.makedirs(os.path.join(ROOT, "artifacts"), exist_ok=True)
    with open(os.path.join(ROOT, "artifacts", "devito-compare2d.json"), "w") as f:
        json.dump({"scan": {"cspm": c_ours, "devito": c_dev, },
                   "picks": {str(t): v for t, v in picks.items()},
                   "timed": {str(t): v for t, v in timed.items()}}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
