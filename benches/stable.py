#!/usr/bin/env python3
"""cspm-stable's cost against the lattice's (BENCHMARKS.md "2D: cspm-stable on
disordered particles"): pulse2d on [-15, 15]^2, 1,000 steps at CFL 0.3,
`output.exact = false` (the run, not the exact solution), the lattice's cspm-full
and cspm-stable on the cloud jittered by 0.2, alternating, `REPEAT` rounds; the
median of each run's set-up (`wall_s - solve_s`: cloud, weights, the operator's
solve and its Lanczos limit) and solve, and the ratios.

    cargo build --release -p cspm && python3 benches/stable.py target/release/cspm

Plain Python, no packages.
"""

import json
import os
import statistics
import subprocess
import sys

CSPM = sys.argv[1] if len(sys.argv) > 1 else "target/release/cspm"
REPEAT = int(os.environ.get("REPEAT", "3"))
DXS = [float(d) for d in os.environ.get("DXS", "0.2,0.1").split(",")]


def run(dx, method, jitter):
    t_end = 1000 * 0.3 * dx / 340.0
    args = [CSPM, "run", "--case", "pulse2d", "--dx", str(dx), "--method", method,
            "--t-end", f"{t_end:.9f}", "--set", "output.exact=false",
            "--set", f"numerics.jitter={jitter}"]
    for k, v in [("x_min", -15), ("x_max", 15), ("y_min", -15), ("y_max", 15)]:
        args += ["--set", f"domain.{k}={v}"]
    r = json.loads(subprocess.run(args, check=True, capture_output=True, text=True).stdout)
    return r


def main():
    print("| dx | particles | method, cloud | set-up, s | solve, s | ns a particle-step "
          "| set-up over the 1,000 steps | particle-step over the lattice's |")
    print("|---|---|---|---|---|---|---|---|")
    for dx in DXS:
        runs = {"lattice": [], "stable": []}
        for _ in range(REPEAT):
            runs["lattice"].append(run(dx, "cspm-full", 0))
            runs["stable"].append(run(dx, "cspm-stable", 0.2))
        med = {}
        for k, rs in runs.items():
            setup = statistics.median(r["wall_s"] - r["solve_s"] for r in rs)
            solve = statistics.median(r["solve_s"] for r in rs)
            n = rs[0]["particles"]
            med[k] = (setup, solve, solve / (n * rs[0]["steps_done"]) * 1e9, n)
        for k, label in [("lattice", "cspm-full, lattice"), ("stable", "cspm-stable, jitter 0.2")]:
            setup, solve, ns, n = med[k]
            print(f"| {dx} | {n} | {label} | {setup:.2f} | {solve:.2f} | {ns:.1f} | "
                  f"{setup / solve:.2f} | {ns / med['lattice'][2]:.2f} |")


if __name__ == "__main__":
    main()
