"""vof_slip.py CASEDIR CELL T X0 X1: apparent bed slip length of an interFoam field.

For each column in [X0, X1] whose four cells above the bed cell are mud (alpha > 0.99), fit
u = p0 + p1 y + p2 y^2 to them (the bed cell left out) and report b = p0 / p1, the distance
below the bed at which the extrapolated velocity would vanish (0 for no slip). Also the
mean alpha of the bed cells. CASEDIR as in vof_air.py (cell centres in CASEDIR/2/C)."""
import sys
import numpy as np
from foamlib import FoamFile

d, cell, t, x0, x1 = sys.argv[1], float(sys.argv[2]), sys.argv[3], float(sys.argv[4]), float(sys.argv[5])
C = np.asarray(FoamFile(f"{d}/2/C")["internalField"])
al = np.asarray(FoamFile(f"{d}/{t}/alpha.mud")["internalField"])
U = np.asarray(FoamFile(f"{d}/{t}/U")["internalField"])
bs, abed = [], []
for x in np.unique(np.round(C[(C[:, 0] > x0) & (C[:, 0] < x1), 0], 6)):
    sel = np.nonzero(np.abs(C[:, 0] - x) < 1e-7)[0]
    i = sel[np.argsort(C[sel, 1])]
    if len(i) < 6 or not (al[i[1:5]] > 0.99).all():
        continue
    y, u = C[i[1:5], 1], U[i[1:5], 0]
    p2, p1, p0 = np.polyfit(y, u, 2)
    if p1 > 0:
        bs.append(p0 / p1)
        abed.append(al[i[0]])
bs = np.array(bs)
print(f"{d} t={t} x in [{x0},{x1}]: {len(bs)} columns, slip length median {np.median(bs)*1e3:.2f} mm "
      f"(quartiles {np.percentile(bs, 25)*1e3:.2f}, {np.percentile(bs, 75)*1e3:.2f}), bed-cell alpha {np.mean(abed):.2f}")
