"""Devito's staggered first-order acoustic system on the Table 1 pulse (1D), the grid
code a user would pick instead of cspm-sweep: the same domain, pulse, dx, Courant
number and end time, its l_error (eq. 40) against the same exact solution, and the
solve time of `op.apply` alone (the JIT compile is done before the clock starts).

    python peer.py --dx 0.04 --cfl 0.1 --space-order 2 --repeat 11

prints one JSON object per configuration (one line each). Run by
benches/devito/run.sh, which makes its virtual environment.
"""
import argparse
import itertools
import json
import math
import os
import statistics
import time

os.environ.setdefault("DEVITO_LOGGING", "ERROR")
import numpy as np  # noqa: E402
from devito import Eq, Grid, Operator, TimeFunction, configuration  # noqa: E402

C0, RHO0, OMEGA, X0, X_MIN, X_MAX = 340.0, 1.0, 340.0, 0.0, -50.0, 150.0


def exact_p(x, t):
    """eq. 39 travelling right: the pulse cspm-sweep's `pulse` case starts from."""
    k = OMEGA / C0
    s = k * (x - X0 - C0 * t)
    return 2.0 * k * k * (3.0 + 2.0 * np.cos(s)) * np.exp(-math.log(2.0) / 200.0 * s * s)


def solve(dx, cfl, t_end, space_order, repeat):
    n = int(round((X_MAX - X_MIN) / dx)) + 1
    dx = (X_MAX - X_MIN) / (n - 1)
    steps = max(1, math.ceil(C0 * t_end / (cfl * dx) - 1e-6))
    dt = t_end / steps
    grid = Grid(shape=(n,), extent=(X_MAX - X_MIN,), origin=(X_MIN,), dtype=np.float64)
    (x,) = grid.dimensions
    p = TimeFunction(name="p", grid=grid, space_order=space_order, time_order=1)
    v = TimeFunction(name="v", grid=grid, space_order=space_order, time_order=1, staggered=x)
    # Staggered leap-frog: v at half steps and half cells, p at whole ones; Devito
    # evaluates each derivative at the position of its left-hand side.
    eq_v = Eq(v.forward, v - dt / RHO0 * p.dx)
    eq_p = Eq(p.forward, p - dt * RHO0 * C0 * C0 * v.forward.dx)
    op = Operator([eq_v, eq_p])
    op.cfunction  # JIT-compile now, outside the clock
    xs = X_MIN + dx * np.arange(n)
    xv = xs + 0.5 * dx

    def start():
        p.data[:] = 0.0
        v.data[:] = 0.0
        p.data[0, :] = exact_p(xs, 0.0)
        # v's first level is t = -dt/2: v.forward (t = dt/2) is made from it and
        # p at t = 0, as the staggered leap-frog has it.
        v.data[0, :] = exact_p(xv, -0.5 * dt) / (RHO0 * C0)

    times = []
    for _ in range(repeat + 1):
        start()
        t0 = time.perf_counter()
        op.apply(time_M=steps - 1, dt=dt)
        times.append(time.perf_counter() - t0)
    times = times[1:]  # the first apply also loads the compiled library
    p_end = np.array(p.data[steps % 2, :])
    e = exact_p(xs, t_end)
    l_error = float(np.sqrt(np.mean((p_end - e) ** 2)) / np.sqrt(np.mean(e ** 2)))
    m_error = float(np.max(np.abs(p_end - e)))
    return {
        "code": "devito", "version": __import__("devito").__version__,
        "space_order": space_order, "dx": dx, "cfl": C0 * dt / dx, "dt": dt,
        "steps": steps, "points": n, "t_end": t_end,
        "l_error": l_error if math.isfinite(l_error) else None,
        "m_error": m_error if math.isfinite(m_error) else None,
        "median_s": statistics.median(times), "min_s": min(times), "runs": len(times),
        "language": configuration["language"],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dx", default="0.04", help="comma-separated spacings, m")
    ap.add_argument("--cfl", default="0.1", help="comma-separated Courant numbers")
    ap.add_argument("--space-order", default="2", help="comma-separated space orders")
    ap.add_argument("--t-end", type=float, default=0.25)
    ap.add_argument("--repeat", type=int, default=11)
    a = ap.parse_args()
    floats = lambda s: [float(v) for v in s.split(",")]
    for so, dx, cfl in itertools.product([int(v) for v in a.space_order.split(",")],
                                         floats(a.dx), floats(a.cfl)):
        print(json.dumps(solve(dx, cfl, a.t_end, so, a.repeat)), flush=True)


if __name__ == "__main__":
    main()
