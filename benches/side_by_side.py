#!/usr/bin/env python3
"""Two `cspm` binaries timed side by side on the same scenes: `cspm bench` of each
in turn, alternating for several rounds so that the shared host's slow phases fall
on both, and the ratio new / old of the medians of each round's median solve time
(and whole run), and of the fastest solve of all. A restructuring that should not change the speed is held to
this: the issue says within 3 %.

Usage: benches/side_by_side.py OLD NEW [--rounds 21] [--repeat 3]

The scenes: Table 1 (the paper's pulse, dx 0.04, CFL 0.1) and the 2D pulse at
the time-to-error pick of BENCHMARKS.md ("2D against Devito": pulse2d on [-15,
15]^2 to t 0.02 s, dx 0.12, CFL 1.889, h/dx 1.0), each one thread and two.
Plain Python, no packages.
"""
import argparse
import json
import statistics
import subprocess

SCENES = [
    ("table1", ["--case", "pulse"]),
    ("pulse2d-pick", ["--case", "pulse2d", "--set", "domain.x_min=-15", "--set", "domain.x_max=15",
                      "--set", "domain.y_min=-15", "--set", "domain.y_max=15", "--t-end", "0.02",
                      "--dx", "0.12", "--cfl", "1.889", "--h-ratio", "1.0"]),
]


def bench(binary, args, repeat, threads):
    env = {"RAYON_NUM_THREADS": str(threads), "PATH": "/usr/bin:/bin"}
    out = subprocess.run([binary, "bench", *args, "--repeat", str(repeat)], check=True,
                         capture_output=True, text=True, env=env)
    c = json.loads(out.stdout)["configs"][0]
    return c["solve_median_s"], c["median_s"], c["l_error"], c["solve_min_s"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("old")
    ap.add_argument("new")
    # Many short rounds: the shared host has slow phases of seconds, which a
    # round of many runs of one binary would take whole.
    ap.add_argument("--rounds", type=int, default=21)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    print("| scene | threads | old solve / whole (s) | new solve / whole (s) | new / old solve | new / old whole | new / old fastest solve | same l_error |")
    print("|---|---|---|---|---|---|---|---|")
    for name, args in SCENES:
        for threads in (1, 2):
            rows = {"old": [], "new": []}
            errors = {}
            mins = {}
            for r in range(a.rounds):
                order = [("old", a.old), ("new", a.new)] if r % 2 == 0 else [("new", a.new), ("old", a.old)]
                for label, binary in order:
                    solve, whole, err, least = bench(binary, args, a.repeat, threads)
                    rows[label].append((solve, whole))
                    mins[label] = min(mins.get(label, least), least)
                    errors[label] = err
            med = {k: (statistics.median(s for s, _ in v), statistics.median(w for _, w in v))
                   for k, v in rows.items()}
            print(f"| {name} | {threads} | {med['old'][0]:.4f} / {med['old'][1]:.4f} | "
                  f"{med['new'][0]:.4f} / {med['new'][1]:.4f} | {med['new'][0] / med['old'][0]:.3f} | "
                  f"{med['new'][1] / med['old'][1]:.3f} | {mins['new'] / mins['old']:.3f} | "
                  f"{'yes' if errors['old'] == errors['new'] else 'NO'} |",
                  flush=True)


if __name__ == "__main__":
    main()
