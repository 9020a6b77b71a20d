# The errors next to a media interface (docs/validation/scenes-1d.md, "Second order
# at an interface"): the
# `interface` case with its interface on a particle (x = 50 m) and between
# particles at a fixed fraction theta of a spacing (x = 50 + theta dx, the same
# place in its cell at every dx), from `cspm run --case interface --dx DX --fields`:
# RMS and largest |p - p_exact| within two wavelengths (4 m) of the interface at
# each snapshot (the packet crossing, and once it has passed), and l_error at t_end.
import json, math, subprocess, sys
cspm = sys.argv[1]
dxs = [0.05, 0.025, 0.0125, 0.00625]
def run(dx, theta):
    xs = 50.0 + theta * dx
    args = [cspm, "run", "--case", "interface", "--dx", str(dx), "--fields"]
    if theta:
        args += ["--set", 'medium.layers=[{"x_start": %r, "c0": 680.0, "rho0": 2.0}]' % xs]
    r = json.loads(subprocess.run(args, capture_output=True, text=True, check=True).stdout)
    out = []
    for s in r["snapshots"]:
        d = [p - e for x, p, e in zip(s["x"], s["p"], s["p_exact"]) if abs(x - xs) <= 4.0]
        out.append((math.sqrt(sum(v * v for v in d) / len(d)), max(abs(v) for v in d)))
    return out, r["l_error"]
cases = [0.0, 0.3, 0.5]
rows = {theta: [run(dx, theta) for dx in dxs] for theta in cases}
head = []
for theta in cases:
    where = "on a particle" if theta == 0 else "theta %g" % theta
    head += ["%s, crossing" % where, "%s, passed" % where, "%s, l_error" % where]
print("| dx (m) | " + " | ".join(head) + " |")
print("|---" * (len(head) + 1) + "|")
fmt = lambda v: "%.4g" % v
for i, dx in enumerate(dxs):
    cells = []
    for theta in cases:
        snaps, l = rows[theta][i]
        cells += ["%s / %s" % (fmt(snaps[0][0]), fmt(snaps[0][1])), "%s / %s" % (fmt(snaps[1][0]), fmt(snaps[1][1])), fmt(l)]
    print("| %g | %s |" % (dx, " | ".join(cells)))
cells = []
for theta in cases:
    (sa, la), (sb, lb) = rows[theta][-2], rows[theta][-1]
    o = lambda a, b: "%.3f" % math.log2(a / b)
    cells += ["%s / %s" % (o(sa[0][0], sb[0][0]), o(sa[0][1], sb[0][1])), "%s / %s" % (o(sa[1][0], sb[1][0]), o(sa[1][1], sb[1][1])), o(la, lb)]
print("| order, finest pair | %s |" % " | ".join(cells))
