#!/usr/bin/env python3
"""The 1D step on one and two threads (BENCHMARKS.md "1D: one and two threads"),
from `cspm bench`, to place the 1D split's threshold (`PARALLEL_MIN_ROWS` in
`crates/solver/src/run/leapfrog.rs`):

    cargo build --release -p cspm && python3 benches/line.py target/release/cspm

The Table 1 pulse (dx 0.04, CFL 0.1, h/dx 1.45) on longer domains, every row
stepped (`numerics.skip.active_region=false`, so the rows stepped are the
particles), about 1e8 particle-steps a run: one thread (the SIMD lanes) against
two with the step split from any size (`--parallel-from 0`: the two-pass
parallel step). The runs' own solve time (`solve_min_s`), the fastest of
`REPEAT`, all in one session. Plain Python, no packages.
"""

import json
import os
import subprocess
import sys

CSPM = sys.argv[1] if len(sys.argv) > 1 else "target/release/cspm"
REPEAT = int(os.environ.get("REPEAT", "5"))
DX, CFL, C0 = 0.04, 0.1, 340.0


def step_time(half, threads, parallel_from=None):
    """Seconds per step of the pulse on [-half, half] and the particles."""
    n = int(round(2 * half / DX)) + 1
    steps = min(20000, max(50, int(1e8 / n)))
    dt = CFL * DX / C0
    args = [CSPM, "bench", "--case", "pulse", "--dx", str(DX), "--cfl", str(CFL),
            "--set", f"domain.x_min={-half}", "--set", f"domain.x_max={half}",
            "--set", "numerics.skip.active_region=false",
            "--t-end", f"{steps * dt:.10g}", "--repeat", str(REPEAT)]
    if parallel_from is not None:
        args += ["--parallel-from", str(parallel_from)]
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    out = subprocess.run(args, check=True, capture_output=True, text=True, env=env)
    c = json.loads(out.stdout)["configs"][0]
    return c["solve_min_s"] / c["steps"], c["particles"]


def main():
    print("| particles | 1 thread, us/step | 2 threads split, us/step | 2 threads / 1 "
          "| particle-steps/s, 1 thread |")
    print("|---|---|---|---|---|")
    rows = []
    for half in [100, 400, 1000, 2000, 3000, 4000, 6000, 10000, 20000]:
        one, n = step_time(half, 1)
        two, _ = step_time(half, 2, parallel_from=0)
        rows.append((n, one, two))
        print(f"| {n} | {one * 1e6:.1f} | {two * 1e6:.1f} | {two / one:.2f} | {n / one:.3e} |",
              flush=True)
    pays = [n for n, one, two in rows if two < 0.9 * one]
    print(f"\ntwo threads at least 10 % faster from "
          f"{min(pays) if pays else 'none of these'} particles")


if __name__ == "__main__":
    main()
