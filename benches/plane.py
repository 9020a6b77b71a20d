#!/usr/bin/env python3
"""The 2D solver's speed (BENCHMARKS.md "2D: one and two threads"), from `cspm bench`:

    cargo build --release -p cspm && python3 benches/plane.py target/release/cspm

- the step's own time: the pulse2d lattice at several sizes, the runs' own
  solve time (`solve_min_s`: the steps without the setup and the exact solution
  at the snapshot) over about 3e7 particle-steps, on one thread and on two with
  the step split from any size (`--parallel-from 0`): where two threads start to
  pay is the threshold; at h/dx 1.45 and 1.0 (`H_RATIOS=1.45,1.0`);
- stencil terms per second per core against the 1D Table 1 run's;
- the memory of a run of 1e6 particles (lattice, and jittered: per-row weights).

The fastest of `REPEAT` runs (the least disturbed on a shared host), all in one
session. Plain Python, no packages.
"""

import json
import math
import os
import subprocess
import sys

CSPM = sys.argv[1] if len(sys.argv) > 1 else "target/release/cspm"
REPEAT = int(os.environ.get("REPEAT", "5"))
H_RATIOS = [float(h) for h in os.environ.get("H_RATIOS", "1.45,1.0").split(",")]


def bench(args, threads, parallel_from=None):
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    extra = ["--parallel-from", str(parallel_from)] if parallel_from is not None else []
    out = subprocess.run([CSPM, "bench", *args, "--repeat", str(REPEAT), *extra],
                         check=True, capture_output=True, text=True, env=env)
    return json.loads(out.stdout)["configs"][0]


def terms_2d(h_ratio=1.45):
    """Nonzero weights a particle-step takes on the lattice: the gradient's x and y
    parts and the divergence's, each over the offsets within the support 2h."""
    reach = 2.0 * h_ratio
    k = int(math.ceil(reach))
    offsets = [(i, j) for i in range(-k, k + 1) for j in range(-k, k + 1)
               if 0 < math.hypot(i, j) < reach]
    x = sum(1 for i, _ in offsets if i != 0)
    y = sum(1 for _, j in offsets if j != 0)
    return 2 * (x + y)


def step_time(half, threads, h_ratio, parallel_from=None):
    """Seconds per step of pulse2d on [-half, half]^2 at dx 0.1, CFL 0.3: the
    fastest run's solve time over its steps (200 to 4,000 steps, about 3e7
    particle-steps)."""
    dt = 0.3 * 0.1 / 340.0
    n = (20 * half + 1) ** 2
    hi = min(4000, max(200, int(3e7 / n)))
    args = ["--case", "pulse2d", "--dx", "0.1", "--h-ratio", f"{h_ratio}",
            "--set", f"domain.x_min={-half}", "--set", f"domain.x_max={half}",
            "--set", f"domain.y_min={-half}", "--set", f"domain.y_max={half}",
            "--t-end", f"{hi * dt:.10g}"]
    b = bench(args, threads, parallel_from)
    return b["solve_min_s"] / b["steps"], b["particles"]


def memory(args):
    out = subprocess.run(["/usr/bin/time", "-f", "%M", CSPM, "run", *args],
                         capture_output=True, text=True, check=True)
    return int(out.stderr.strip().splitlines()[-1]) / 1024.0


def main():
    best = {}
    for h in H_RATIOS:
        print(f"#### The 2D step on one and two threads (pulse2d, dx 0.1, CFL 0.3, h/dx {h:g})\n")
        print("| fluid particles | 1 thread, ms/step | 2 threads, ms/step | 2 threads / 1 | "
              "particle-steps/s, 1 thread | stencil terms/s, 1 thread |")
        print("|---|---|---|---|---|---|")
        terms = terms_2d(h)
        rows = []
        for half in [1, 2, 3, 5, 7, 10, 14, 20, 30]:
            one, n = step_time(half, 1, h)
            two, _ = step_time(half, 2, h, parallel_from=0)
            rows.append((n, one, two))
            print(f"| {n} | {one * 1e3:.3f} | {two * 1e3:.3f} | {two / one:.2f} "
                  f"| {n / one:.3e} | {terms * n / one:.3e} |")
        pays = [n for n, one, two in rows if two < 0.9 * one]
        print(f"\nstencil terms per particle-step: {terms}; two threads at least 10 % faster "
              f"from {min(pays) if pays else 'none of these'} fluid particles\n")
        best[h] = max(terms * n / one for n, one, _ in rows)
    # 1D Table 1 in the same session: 2 fields x 4 nonzero weights (h/dx 1.45).
    t1 = bench(["--case", "pulse"], 1)
    one_d = t1["steps"] * t1["particles"] / t1["solve_min_s"]
    print(f"1D Table 1: solve {t1['solve_min_s']:.4f} s (fastest of {REPEAT}), {one_d:.3e} "
          f"particle-steps/s, {8 * one_d:.3e} stencil terms/s; 2D best per core: "
          + ", ".join(f"h/dx {h:g} {b:.3e} terms/s ({b / (8 * one_d):.2f} of 1D)"
                      for h, b in best.items()) + "\n")
    lattice = memory(["--case", "pulse2d", "--dx", "0.05", "--t-end", "0.001"])
    jittered = memory(["--case", "pulse2d", "--dx", "0.05", "--t-end", "0.001",
                       "--set", "numerics.jitter=0.1"])
    print(f"memory of a run of 1,002,001 particles (pulse2d at dx 0.05, 23 steps): "
          f"lattice {lattice:.0f} MiB, jittered (per-row weights) {jittered:.0f} MiB\n")


if __name__ == "__main__":
    main()
