"""vof_air.py CASEDIR T...: (CASEDIR: a reconstructed interFoam case with cell centres C written
at time 2: `reconstructPar -time 1,2,3; postProcess -func writeCellCentres -time 2`)
 mud riding on air in a VOF field, downstream of x = 1.01 m.
A mud cell (alpha > 0.5) 'rides on air' when some cell below it in its column has alpha < 0.1.
Prints the mud volume, the share riding on air, the discharge and the share carried by it,
and the air volume trapped under the mud surface (alpha < 0.1 cells below a mud cell)."""
import sys
import numpy as np
from foamlib import FoamFile
d = sys.argv[1]
C = np.asarray(FoamFile(f"{d}/2/C")["internalField"])
dA = 0.005 * 0.005
for t in sys.argv[2:]:
    al = np.asarray(FoamFile(f"{d}/{t}/alpha.mud")["internalField"])
    U = np.asarray(FoamFile(f"{d}/{t}/U")["internalField"])
    xs = np.unique(np.round(C[:, 0], 6))
    vol = vol_air = q = q_air = trapped = 0.0
    for x in xs[xs > 1.01]:
        sel = np.nonzero(np.abs(C[:, 0] - x) < 1e-7)[0]
        i = sel[np.argsort(C[sel, 1])]
        a, u = al[i], U[i, 0]
        low = np.minimum.accumulate(a)  # smallest alpha at or below each cell
        ride = (a > 0.5) & (low < 0.1)
        vol += a.sum() * dA; vol_air += a[ride].sum() * dA
        q += (a * u).sum() * 0.005; q_air += (a[ride] * u[ride]).sum() * 0.005
        wet = np.nonzero(a > 0.5)[0]
        if len(wet):
            below = a[: wet.max()] < 0.1
            trapped += below.sum() * dA
    nx = len(xs[xs > 1.01])
    print(f"{d.split('/')[-1]} t={t}: mud vol x>1.01 = {vol*1e3:.2f} l/m, riding on air {vol_air/vol:.1%}; "
          f"column-summed discharge share on air {q_air/q:.1%}; air trapped under mud {trapped*1e3:.2f} l/m")
