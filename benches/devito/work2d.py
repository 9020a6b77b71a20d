"""The picks' work (points x steps) from compare2d.py's artifacts file:
    python3 benches/devito/work2d.py artifacts/devito-compare2d.json"""
import json, sys
d = json.load(open(sys.argv[1]))
for t, p in d["picks"].items():
    o, s2, s4 = p["ours"], p["so2"], p["so4"]
    wo, w2, w4 = o["particles"] * o["steps"], s2["points"] * s2["steps"], s4["points"] * s4["steps"]
    print(f"l_error <= {float(t):g}: point-steps ours {o['particles']} x {o['steps']} = {wo:.3e}, "
          f"so2 {s2['points']} x {s2['steps']} = {w2:.3e}, so4 {s4['points']} x {s4['steps']} = {w4:.3e}; "
          f"ours / so2 {wo / w2:.1f}, ours / so4 {wo / w4:.1f}")
