#!/usr/bin/env python3
"""Fingerprints of `cspm run`'s reports: one SHA-256 per scene of a fixed set, over
the whole JSON report with its fields (x, y, z, p, p_exact per snapshot), the
receivers and probes, less the clocks (`wall_s`, `solve_s`). A restructuring that
keeps every result to the bit keeps every line of this output; compare two
binaries with `diff <(fingerprints.py OLD) <(fingerprints.py NEW)`.

Usage: benches/fingerprints.py [path/to/cspm]   (default target/quick/cspm)
"""
import hashlib
import json
import subprocess
import sys

CSPM = sys.argv[1] if len(sys.argv) > 1 else "target/quick/cspm"

# (label, arguments): every built-in case at a coarse spacing, and the methods,
# integrators, kinematics, boundaries and clouds a sweep may choose.
SCENES = [
    ("pulse", ["--case", "pulse", "--dx", "0.2"]),
    ("pulse-sph", ["--case", "pulse", "--dx", "0.2", "--method", "sph"]),
    ("pulse-printed", ["--case", "pulse", "--dx", "0.2", "--method", "sph-printed"]),
    ("pulse-liu", ["--case", "pulse", "--dx", "0.2", "--set", "numerics.integrator=liu-leapfrog"]),
    ("pulse-lagrangian", ["--case", "pulse", "--dx", "0.2", "--set", "numerics.kinematics=lagrangian"]),
    ("pulse-cfl-blowup", ["--case", "pulse", "--dx", "0.2", "--cfl", "3.5"]),
    ("soft", ["--case", "soft", "--dx", "0.2"]),
    ("rigid", ["--case", "rigid", "--dx", "0.2", "--method", "sph"]),
    ("absorbing", ["--case", "absorbing", "--dx", "0.2"]),
    ("bounce", ["--case", "bounce", "--dx", "0.5"]),
    ("packet", ["--case", "packet", "--dx", "0.1"]),
    ("interface", ["--case", "interface", "--dx", "0.1"]),
    ("source", ["--case", "source", "--dx", "0.1"]),
    ("probes", ["--case", "pulse", "--dx", "0.2", "--set", 'output.probes=[{"x":10.0,"t":0.1}]',
                "--set", 'output.receivers=[{"x":20.0,"every":10}]', "--set", "output.samples=64"]),
    ("pulse2d", ["--case", "pulse2d", "--dx", "0.4"]),
    ("pulse2d-full", ["--case", "pulse2d", "--dx", "0.4", "--method", "cspm-full"]),
    ("pulse2d-sph", ["--case", "pulse2d", "--dx", "0.4", "--method", "sph"]),
    ("pulse2d-jitter", ["--case", "pulse2d", "--dx", "0.4", "--set", "numerics.jitter=0.1",
                        "--set", "numerics.t_end=0.01"]),
    ("pulse2d-relaxed", ["--case", "pulse2d", "--dx", "0.4", "--set", "numerics.cloud=relaxed",
                         "--set", "numerics.jitter=0.1", "--set", "numerics.t_end=0.01"]),
    ("pulse2d-h1", ["--case", "pulse2d", "--dx", "0.4", "--h-ratio", "1.0", "--cfl", "0.9"]),
    ("duct2d", ["--case", "duct2d", "--dx", "0.4"]),
    ("duct2d-soft", ["--case", "duct2d", "--dx", "0.4", "--set", "boundary.top.kind=soft"]),
    ("plane2d", ["--case", "plane2d", "--dx", "0.4"]),
    ("plane2d-exact", ["--case", "plane2d", "--dx", "0.4", "--set", "boundary.left.variant=exact",
                       "--set", "boundary.bottom.variant=exact"]),
]

CLOCKS = {"wall_s", "solve_s"}


def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in CLOCKS}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v


for label, args in SCENES:
    out = subprocess.run([CSPM, "run", *args, "--fields"], capture_output=True, text=True)
    if out.returncode != 0:
        print(f"{label:20s} exit {out.returncode}: {out.stderr.strip()[:120]}")
        continue
    report = strip(json.loads(out.stdout))
    text = json.dumps(report, sort_keys=True)
    print(f"{label:20s} {hashlib.sha256(text.encode()).hexdigest()[:16]} {report.get('status')} "
          f"l_error={report.get('l_error')}")
