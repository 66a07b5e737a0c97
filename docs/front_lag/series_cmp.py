"""cmp.py SPH.csv [VOF.csv]: front, depth, velocity and cumulative volume at X1-X3, side by side."""
import sys
import numpy as np
import csv
from collections import defaultdict
def load(path):
    d = defaultdict(list)
    with open(path) as f:
        for r in csv.DictReader(f):
            d[(r["quantity"], r["probe"])].append((float(r["time"]), float(r["value"])))
    return {k: np.array(sorted(v)).T for k, v in d.items()}
a = load(sys.argv[1])
b = load(sys.argv[2] if len(sys.argv) > 2 else "compare/baselines/slope20_h5/foam/series.csv")
def ser(df, q, p):
    return df[(q, p)][0], df[(q, p)][1]
def at(df, q, p, t):
    tt, v = ser(df, q, p); return np.interp(t, tt, v)
def cumvol(df, p, t):
    tt, v = ser(df, "discharge", p); c = np.concatenate([[0], np.cumsum(0.5*(v[1:]+v[:-1])*np.diff(tt))])
    return np.interp(t, tt, c)
tend = ser(a, "front", "bed")[0][-1]
ts = [t for t in [0.4, 0.6, 0.8, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0] if t <= tend + 1e-9]
print("   t   front S/V        " + "  ".join(f"depth{p} S/V(mm)   vel{p} S/V    vol{p} S/V(l/m)" for p in ("X1","X2","X3")))
for t in ts:
    row = f"{t:4.2f}  {at(a,'front','bed',t):.3f}/{at(b,'front','bed',t):.3f}"
    for p in ("X1","X2","X3"):
        row += f"   {1e3*at(a,'depth',p,t):5.1f}/{1e3*at(b,'depth',p,t):5.1f}  {at(a,'velocity',p,t):5.3f}/{at(b,'velocity',p,t):5.3f}  {1e3*cumvol(a,p,t):5.1f}/{1e3*cumvol(b,p,t):5.1f}"
    print(row)
tt, f = ser(a,'front','bed'); tb, fb = ser(b,'front','bed')
m = (tt > 0) & (tt <= min(tend, 3.8))
fv = np.interp(tt[m], tb, fb)
print(f"front rel L2 (t<=min(tend,3.8)) = {np.sqrt(((f[m]-fv)**2).sum()/(fv**2).sum()):.4f}")
