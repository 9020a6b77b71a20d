# The dispersion table (docs/validation/scenes-1d.md, "Dispersion and dissipation"):
# the packet case's carrier phase speed (measured, and
# the von Neumann prediction for the staggered leap-frog) against points per
# wavelength, from `cspm run --case packet` (the report's `dispersion`), a third
# of a wavelength of travel (t_end 2 ms) so the phase lag stays under pi.
import json, subprocess, sys
cspm = sys.argv[1]
ppws = [4, 5, 8, 10, 20, 40]
def run(ppw, *sets):
    args = [cspm, "run", "--case", "packet", "--dx", str(2.0 / ppw), "--t-end", "0.002"]
    for s in sets:
        args += ["--set", s]
    r = json.loads(subprocess.run(args, capture_output=True, text=True, check=True).stdout)
    return r["dispersion"]
cols = [
    ("cspm, leapfrog, CFL 0.1", ["method=cspm"]),
    ("sph, leapfrog, CFL 0.1", ["method=sph"]),
    ("cspm, leapfrog, CFL 0.5", ["method=cspm", "cfl=0.5"]),
    ("cspm, liu-leapfrog, CFL 0.1", ["method=cspm", "integrator=liu-leapfrog"]),
    ("cspm, h/dx 1.0", ["method=cspm", "h_ratio=1.0"]),
    ("cspm, h/dx 2.0", ["method=cspm", "h_ratio=2.0"]),
]
print("| points per wavelength | " + " | ".join(c for c, _ in cols) + " |")
print("|---" * (len(cols) + 1) + "|")
for ppw in ppws:
    cells = []
    for _, sets in cols:
        d = run(ppw, *sets)
        pred = d["c_ratio_predicted"]
        cell = "%.5f" % d["c_ratio"]
        if pred is not None:
            cell += " (%.5f)" % pred
        if abs(d["amplitude"] - 1) > 5e-4:
            cell += ", amplitude %.4f" % d["amplitude"]
        cells.append(cell)
    print("| %d | %s |" % (ppw, " | ".join(cells)))
