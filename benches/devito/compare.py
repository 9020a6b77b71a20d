"""Side by side in one session: cspm-sweep (`cspm bench`, release build) against
Devito (peer.py) on the Table 1 pulse, as issue 20 asks.

1. Table 1 (dx 0.04, CFL 0.1, t 0.25 s): median solve times and their ratio.
2. Time to an l_error target: ours as `cspm bench --target` finds it by itself,
   and the fastest of a grid over dx, CFL and h/dx beside it; Devito's fastest
   over a grid of dx, CFL and space order 2 and 4. Then each code's pick for each
   target timed again, side by side in fresh processes (`side_by_side`).

    python compare.py CSPM_BIN DEVITO_PYTHON [--repeat N] [--quick] [--table1]

Prints Markdown tables for BENCHMARKS.md; the raw configurations go to
artifacts/devito-compare.json. Solve time only on both sides: our `median_s`
(the solver's run, no I/O) and Devito's `op.apply` (its JIT compile excluded).
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
TARGETS = [0.1, 1e-2, 3e-3, 1e-3, 3e-4]


def ours(cspm, repeat, grid):
    args = [cspm, "bench", "--case", "pulse", "--repeat", str(repeat)]
    for key, values in grid.items():
        args += ["--grid", f"{key}={','.join(str(v) for v in values)}"]
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    return json.loads(out)["configs"]


def devito(python, repeat, dx, cfl, orders):
    args = [python, os.path.join(HERE, "peer.py"), "--dx", ",".join(map(str, dx)),
            "--cfl", ",".join(map(str, cfl)), "--space-order", ",".join(map(str, orders)),
            "--repeat", str(repeat)]
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    return [json.loads(line) for line in out.splitlines() if line.strip()]


def found(cspm, repeat, target):
    """`cspm bench --target`: the configuration the tool finds, timed."""
    out = subprocess.run([cspm, "bench", "--case", "pulse", "--target", str(target),
                          "--repeat", str(repeat)], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def pick_timed(cspm, repeat, pick):
    """The found configuration alone, in a fresh process (the search's own
    timing of it shares the process with ~90 other runs)."""
    args = [cspm, "bench", "--case", "pulse", "--repeat", str(repeat),
            "--dx", repr(pick["dx_requested"]), "--cfl", repr(pick["cfl_requested"]),
            "--h-ratio", repr(pick["h_ratio"])]
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    c = json.loads(out)["configs"][0]
    assert c["l_error"] == pick["l_error"], (c["l_error"], pick["l_error"])
    return c


def side_by_side(a, pick, dev):
    """Each code's own pick for a target, timed again alternating the codes:
    the median over the rounds of each round's median, both in fresh processes,
    so that neither side keeps the luck of its search (the grid's best of ~90
    noisy medians is biased low, and so is a search's)."""
    t_o, t_w, t_d = [], [], []
    for _ in range(a.rounds):
        c = pick_timed(a.cspm, a.repeat, pick)
        t_o.append(c["solve_median_s"])
        t_w.append(c["median_s"])
        d = devito(a.python, a.repeat, [dev["dx"]], [dev["cfl"]], [dev["space_order"]])[0]
        assert abs(d["l_error"] - dev["l_error"]) <= 1e-9 * dev["l_error"], (d, dev)
        t_d.append(d["median_s"])
    med = lambda xs: sorted(xs)[len(xs) // 2]
    return med(t_o), med(t_w), med(t_d)


def best(configs, target):
    ok = [c for c in configs if c.get("l_error") is not None and c["l_error"] <= target
          and c.get("status", "ok") == "ok"]
    return min(ok, key=lambda c: c["median_s"]) if ok else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cspm")
    ap.add_argument("python")
    ap.add_argument("--repeat", type=int, default=11)
    ap.add_argument("--quick", action="store_true", help="a small front, for a smoke run")
    ap.add_argument("--table1", action="store_true", help="Table 1 only, no front")
    ap.add_argument("--rounds", type=int, default=7,
                    help="alternating rounds of each side-by-side timing: the host has slow "
                         "phases of seconds that slow a whole process, and a median over few "
                         "rounds lands on either side of them")
    a = ap.parse_args()

    # 1. Table 1, alternating the two codes so that drift of the machine hits both.
    rounds = a.rounds
    t_ours, t_dev2, t_dev4 = [], [], []
    for _ in range(rounds):
        t_ours.append(ours(a.cspm, a.repeat, {})[0])
        d = devito(a.python, a.repeat, [0.04], [0.1], [2, 4])
        t_dev2.append(d[0])
        t_dev4.append(d[1])
    med = lambda cs, key="median_s": sorted(c[key] for c in cs)[len(cs) // 2]
    o, d2, d4 = med(t_ours), med(t_dev2), med(t_dev4)
    os_ = med(t_ours, "solve_median_s")
    print("### Table 1 (dx 0.04, CFL 0.1, t 0.25 s)\n")
    print("| code | median s | l_error | ratio to cspm |")
    print("|---|---|---|---|")
    print(f"| cspm-sweep `cspm run --case pulse`, whole run (`wall_s`) | {o:.4f} | {t_ours[0]['l_error']:.3e} | 1 |")
    print(f"| cspm-sweep, its steps (`solve_s`) | {os_:.4f} | | {os_ / o:.2f} |")
    print(f"| Devito space order 2 (`op.apply`) | {d2:.4f} | {t_dev2[0]['l_error']:.3e} | {d2 / o:.2f} |")
    print(f"| Devito space order 4 (`op.apply`) | {d4:.4f} | {t_dev4[0]['l_error']:.3e} | {d4 / o:.2f} |")
    print(f"\nmedian of {rounds} rounds of {a.repeat} runs each, alternating the codes; "
          f"ours / Devito so2 = {o / d2:.2f} (whole run), {os_ / d2:.2f} (solve)\n")

    if a.table1:
        return 0

    # 2. The time-to-error front.
    if a.quick:
        g_ours = {"dx": [0.04, 0.08], "cfl": [0.5, 1.0], "numerics.h_ratio": [1.0, 1.45]}
        dev_dx, dev_cfl = [0.04, 0.08], [0.5, 0.9]
    else:
        g_ours = {"dx": [0.01, 0.02, 0.04, 0.08, 0.16],
                  "cfl": [0.5, 0.8, 1.0, 1.2, 1.5, 2.0, 2.5],
                  "numerics.h_ratio": [1.0, 1.2, 1.45]}
        dev_dx, dev_cfl = [0.005, 0.01, 0.02, 0.04, 0.08, 0.16, 0.32, 0.64, 1.28], [0.3, 0.5, 0.7, 0.9, 0.99]
    c_ours = ours(a.cspm, max(3, a.repeat // 3), g_ours)
    c_dev = devito(a.python, max(3, a.repeat // 3), dev_dx, dev_cfl, [2, 4])
    c_found = {t: found(a.cspm, a.repeat, t) for t in TARGETS}
    print("### Time to reach an l_error target (each code's fastest configuration)\n")
    print("| l_error <= | ours, found (`--target`) | its h/dx, CFL, dx, l_error, margin, runs | ours, grid best | Devito, grid best | its dx, CFL, order, l_error | found / Devito |")
    print("|---|---|---|---|---|---|---|")
    for t in TARGETS:
        f, b_o, b_d = c_found[t], best(c_ours, t), best(c_dev, t)
        p = f["pick"]
        ff = (f"{p['median_s'] * 1e3:.2f} ms | {p['h_ratio']:g}, {p['cfl']:.4g}, {p['dx']:.4g}, "
              f"{p['l_error']:.2e}, {f['margin']:.4f}, {f['runs']}") if p else "- | -"
        fo = f"{b_o['median_s'] * 1e3:.2f} ms" if b_o else "-"
        fd = (f"{b_d['median_s'] * 1e3:.2f} ms | {b_d['dx']:g}, {b_d['cfl']:.3g}, "
              f"so{b_d['space_order']}, {b_d['l_error']:.2e}") if b_d else "- | -"
        ratio = f"{p['median_s'] / b_d['median_s']:.2f}" if p and b_d else "-"
        print(f"| {t:g} | {ff} | {fo} | {fd} | {ratio} |")
    print("\nThe searches' own times of their picks (ours: the whole run, setup and error "
          f"included). Side by side, each pick timed again in fresh processes, {a.rounds} rounds of "
          f"{a.repeat} runs alternating the codes (the median over the rounds of each round's "
          "median); ours as the solve (`solve_s`: the steps, as Devito's `op.apply`) and as "
          "the whole run (`wall_s`: the lattice, the initial field and the error too):\n")
    print("| l_error <= | ours, found: solve | whole run | Devito, grid best | ours / Devito: solve | whole run |")
    print("|---|---|---|---|---|---|")
    sbs = {}
    for t in TARGETS:
        p, b_d = c_found[t]["pick"], best(c_dev, t)
        if not (p and b_d):
            print(f"| {t:g} | - | - | - |")
            continue
        o, w, d = side_by_side(a, p, b_d)
        sbs[str(t)] = {"cspm_solve_s": o, "cspm_wall_s": w, "devito_s": d}
        print(f"| {t:g} | {o * 1e3:.2f} ms | {w * 1e3:.2f} ms | {d * 1e3:.2f} ms | {o / d:.2f} | {w / d:.2f} |")
    os.makedirs(os.path.join(ROOT, "artifacts"), exist_ok=True)
    with open(os.path.join(ROOT, "artifacts", "devito-compare.json"), "w") as f:
        json.dump({"table1": {"cspm": t_ours, "devito_so2": t_dev2, "devito_so4": t_dev4},
                   "front": {"cspm": c_ours, "devito": c_dev},
                   "found": {str(t): v for t, v in c_found.items()},
                   "side_by_side": sbs}, f)


if __name__ == "__main__":
    sys.exit(main())
