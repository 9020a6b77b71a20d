"""Devito's staggered first-order acoustic system on the 2D CAA pulse (issue 20
goal 3): the same lattice as cspm-sweep's `pulse2d` on [-15, 15]^2 (nx = 30/dx + 1
nodes a side, walls on the extents), the same Gaussian pulse (1 Pa, b = 2 m, at
the origin, at rest), c0 340, rho0 1, t_end 0.02 s, and its l_error (eq. 40) over
all grid nodes against the pulse's exact solution; the time is `op.apply` alone
(the JIT compile is done before the clock starts, the first apply is untimed).

    python peer2d.py --dx 0.1 --cfl 0.5 --space-order 2,4 --repeat 5

p on the nodes, v_x and v_y on half cells (Devito's `staggered=x`, `staggered=y`),
float64. No boundary condition is written: Devito's halo stays zero, so the
fields are zero outside the grid, and nothing reaches the sides by 0.02 s (the
front travels 6.8 m; the exact field at the sides is ~1e-5 of the amplitude).
Threads: whatever DEVITO_LANGUAGE / OMP_NUM_THREADS say (compare2d.py sets
openmp and 2). Prints one JSON object per configuration.

The exact solution (the CAA workshop's pulse)
    p(r, t) = A / (2 alpha) int_0^inf exp(-xi^2 / (4 alpha)) cos(c0 xi t) J0(xi r) xi dxi,
alpha = ln 2 / b^2, by Gauss-Legendre in xi on [0, sqrt(4 alpha 39.2)] and
J0(x) = (1/pi) int_0^pi cos(x sin th) dth by the trapezoid rule (spectrally
accurate; no scipy in the venv), tabulated in r and interpolated by 4-point
Lagrange. `--check REPORT.json` compares it with a `cspm run ... --set
output.fields=true` report's p_exact.
"""
import argparse
import itertools
import json
import math
import os
import statistics
import sys
import time

os.environ.setdefault("DEVITO_LOGGING", "ERROR")
import numpy as np  # noqa: E402

C0, RHO0, AMP, B, L = 340.0, 1.0, 1.0, 2.0, 15.0
ALPHA = math.log(2.0) / B ** 2


def j0(x, nodes=160):
    """J0 by the trapezoid rule on (1/pi) int_0^pi cos(x sin th) dth: the integrand
    has period pi, so the rule's error is about J_{2 nodes}(x); exact to rounding
    for x well below 2 * nodes (x <= 120 here)."""
    th = (np.arange(nodes) + 0.5) * (math.pi / nodes)
    out = np.empty_like(x)
    flat, res = x.ravel(), out.ravel()
    for s in range(0, flat.size, 20000):
        chunk = flat[s:s + 20000]
        res[s:s + 20000] = np.cos(np.outer(chunk, np.sin(th))).mean(axis=1)
    return out


def exact_radial(r, t, n_xi=240):
    xi_max = math.sqrt(4.0 * ALPHA * 39.2)
    g, w = np.polynomial.legendre.leggauss(n_xi)
    xi = 0.5 * xi_max * (g + 1.0)
    w = 0.5 * xi_max * w * np.exp(-xi ** 2 / (4.0 * ALPHA)) * np.cos(C0 * xi * t) * xi
    return AMP / (2.0 * ALPHA) * (j0(np.outer(r, xi)) @ w)


class Exact:
    """p_exact(r, t) tabulated on [0, r_max] at dr and read by 4-point Lagrange."""

    def __init__(self, t, r_max=L * math.sqrt(2.0) + 0.1, dr=0.01):
        self.dr = dr
        self.r = np.arange(-2, int(r_max / dr) + 3) * dr
        self.p = exact_radial(np.abs(self.r), t)

    def __call__(self, r):
        s = r / self.dr + 2.0
        i = np.clip(np.floor(s).astype(int), 1, self.r.size - 3)
        u = s - i
        f = self.p
        return (-u * (u - 1) * (u - 2) / 6 * f[i - 1] + (u + 1) * (u - 1) * (u - 2) / 2 * f[i]
                - (u + 1) * u * (u - 2) / 2 * f[i + 1] + (u + 1) * u * (u - 1) / 6 * f[i + 2])


_EXACT = {}


def exact_at(t):
    if t not in _EXACT:
        _EXACT[t] = Exact(t)
    return _EXACT[t]


_OPS = {}


def operator(n, space_order):
    """One grid and compiled operator per (size, order): dt is a run-time argument."""
    if (n, space_order) in _OPS:
        return _OPS[(n, space_order)]
    from devito import Eq, Grid, Operator, TimeFunction
    grid = Grid(shape=(n, n), extent=(2 * L, 2 * L), origin=(-L, -L), dtype=np.float64)
    x, y = grid.dimensions
    s = grid.stepping_dim.spacing  # dt, a run-time argument: one compile per order
    p = TimeFunction(name="p", grid=grid, space_order=space_order, time_order=1)
    vx = TimeFunction(name="vx", grid=grid, space_order=space_order, time_order=1, staggered=x)
    vy = TimeFunction(name="vy", grid=grid, space_order=space_order, time_order=1, staggered=y)
    eqs = [Eq(vx.forward, vx - s / RHO0 * p.dx),
           Eq(vy.forward, vy - s / RHO0 * p.dy),
           Eq(p.forward, p - s * RHO0 * C0 * C0 * (vx.forward.dx + vy.forward.dy))]
    op = Operator(eqs)
    op.cfunction  # JIT-compile now, outside the clock
    _OPS[(n, space_order)] = (op, p, vx, vy)
    return _OPS[(n, space_order)]


def solve(dx, cfl, t_end, space_order, repeat):
    from devito import configuration
    n = int(round(2 * L / dx)) + 1
    dx = 2 * L / (n - 1)
    steps = max(1, math.ceil(C0 * t_end / (cfl * dx) - 1e-6))
    dt = t_end / steps
    op, p, vx, vy = operator(n, space_order)
    xs = -L + dx * np.arange(n)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    p0 = AMP * np.exp(-ALPHA * (X ** 2 + Y ** 2))
    # At rest at t = 0, v is odd in t: v(-dt/2) = (dt/2) grad p0 / rho0 to O(dt^3),
    # on the staggered points (v_x at x + dx/2, v_y at y + dx/2).
    Xh, Yh = X + 0.5 * dx, Y + 0.5 * dx
    vx0 = 0.5 * dt / RHO0 * (-2 * ALPHA * Xh) * AMP * np.exp(-ALPHA * (Xh ** 2 + Y ** 2))
    vy0 = 0.5 * dt / RHO0 * (-2 * ALPHA * Yh) * AMP * np.exp(-ALPHA * (X ** 2 + Yh ** 2))

    def start():
        for f in (p, vx, vy):
            f.data[:] = 0.0
        p.data[0] = p0
        vx.data[0] = vx0
        vy.data[0] = vy0

    times = []
    for _ in range(repeat + 1):
        start()
        t0 = time.perf_counter()
        op.apply(time_M=steps - 1, dt=dt)
        times.append(time.perf_counter() - t0)
    times = times[1:]  # the first apply also loads the compiled library
    p_end = np.array(p.data[steps % 2])
    e = exact_at(t_end)(np.sqrt(X ** 2 + Y ** 2))
    with np.errstate(all="ignore"):
        l_error = float(np.sqrt(np.sum((p_end - e) ** 2) / np.sum(e ** 2)))
        m_error = float(np.max(np.abs(p_end - e)))
    ok = math.isfinite(l_error) and l_error < 1.0
    return {
        "code": "devito", "version": __import__("devito").__version__,
        "space_order": space_order, "dx": dx, "cfl": C0 * dt / dx, "cfl_requested": cfl,
        "dt": dt, "steps": steps, "points": n * n, "t_end": t_end,
        "l_error": l_error if math.isfinite(l_error) else None,
        "m_error": m_error if math.isfinite(m_error) else None,
        "status": "ok" if ok else "diverged",
        "median_s": statistics.median(times), "min_s": min(times), "runs": len(times),
        "language": str(configuration["language"]),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
    }


def check(report_path, t):
    """Our exact solution against a cspm report's p_exact (the same lattice)."""
    with open(report_path) as f:
        rep = json.load(f)
    snap = rep["snapshots"][-1] if "snapshots" in rep else rep
    xs, ys, pe = (np.array(snap[k]) for k in ("x", "y", "p_exact"))
    mine = exact_at(t)(np.sqrt(xs ** 2 + ys ** 2))
    idx = np.argsort(-np.abs(pe))[:3].tolist() + [0, len(pe) // 3, len(pe) - 1]
    for i in idx:
        print(f"x {xs[i]:+.3f} y {ys[i]:+.3f}: cspm p_exact {pe[i]:+.12e}, "
              f"peer2d {mine[i]:+.12e}, diff {mine[i] - pe[i]:+.1e}")
    print(f"max |diff| over {len(pe)} points: {np.max(np.abs(mine - pe)):.2e} "
          f"(max |p_exact| {np.max(np.abs(pe)):.3e})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dx", default="0.1", help="comma-separated spacings, m")
    ap.add_argument("--cfl", default="0.5", help="comma-separated Courant numbers")
    ap.add_argument("--space-order", default="2", help="comma-separated space orders")
    ap.add_argument("--t-end", type=float, default=0.02)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--check", metavar="REPORT", help="compare the exact solution with a cspm report")
    a = ap.parse_args()
    if a.check:
        check(a.check, a.t_end)
        return 0
    floats = lambda s: [float(v) for v in s.split(",")]
    for so, dx, cfl in itertools.product([int(v) for v in a.space_order.split(",")],
                                         floats(a.dx), floats(a.cfl)):
        print(json.dumps(solve(dx, cfl, a.t_end, so, a.repeat)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
