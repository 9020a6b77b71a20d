# Error of the `interface` case within two wavelengths (4 m) of the interface,
# from `cspm run --fields`: RMS and largest |p - p_exact| at each snapshot.
import json, math, subprocess, sys
cspm = sys.argv[1]
def run(dx, xs):
    args = [cspm, "run", "--case", "interface", "--dx", str(dx), "--fields"]
    if xs is not None:
        args += ["--set", 'medium.layers=[{"x_start": %s, "c0": 680.0, "rho0": 2.0}]' % xs]
    r = json.loads(subprocess.run(args, capture_output=True, text=True, check=True).stdout)
    out = []
    for s in r["snapshots"]:
        xi = xs if xs is not None else 50.0
        d = [p - e for x, p, e in zip(s["x"], s["p"], s["p_exact"]) if abs(x - xi) <= 4.0]
        out.append((s["t"], s["l_error"], math.sqrt(sum(v * v for v in d) / len(d)), max(abs(v) for v in d)))
    return out
for xs in [None, 50.013]:
    rows = [(dx, run(dx, xs)) for dx in [0.05, 0.025, 0.0125, 0.00625]]
    print("interface at", xs or 50.0)
    for dx, r in rows:
        print(dx, " ".join("t=%g l=%.4g rms=%.4g max=%.4g" % x for x in r))
    for k in range(len(rows) - 1):
        (d1, a), (d2, b) = rows[k], rows[k + 1]
        print("orders %g->%g:" % (d1, d2), " ".join("t=%g l %.3f rms %.3f max %.3f" % (a[i][0], math.log(a[i][1]/b[i][1])/math.log(d1/d2), math.log(a[i][2]/b[i][2])/math.log(d1/d2), math.log(a[i][3]/b[i][3])/math.log(d1/d2)) for i in range(len(a))))
    # least squares over all four
    for i in range(2):
        for j, name in [(2, "rms"), (3, "max")]:
            xs_ = [math.log(dx) for dx, _ in rows]; ys = [math.log(r[i][j]) for _, r in rows]
            mx, my = sum(xs_)/4, sum(ys)/4
            sl = sum((x-mx)*(y-my) for x, y in zip(xs_, ys)) / sum((x-mx)**2 for x in xs_)
            print("fit t=%g %s %.3f" % (rows[0][1][i][0], name, sl))
