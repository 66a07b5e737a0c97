"""along_x.py SPH_SNAPSHOT.vtu VOF_CASEDIR T: depth and mean velocity in 0.1 m bins along the bed,
SPH (particles, dx = 1 cm: area 1e-4 m^2 each) beside VOF (cells 5 mm; CASEDIR as in vof_air.py),
each with the ratio of its mean velocity to that of the steady uniform Bingham film of the same
depth on the 20 % slope (compare.analytic.film_velocity averaged over the depth)."""
import sys
import meshio
import numpy as np
from foamlib import FoamFile

sph_file, vd, t = sys.argv[1], sys.argv[2], sys.argv[3]
AREA, CELL = 1e-4, 0.005
G, TAU, K = 2000 * 9.81 * 0.2 / 1.04 ** 0.5, 35.0, 20.0


def u_film(d):
    """Mean velocity of the steady film of depth d: q / d, q = G y0^3/(3K) + u_plug (d - y0)."""
    y0 = max(d - TAU / G, 0.0)
    return (G * y0 ** 3 / (3 * K) + G * y0 ** 2 / (2 * K) * (d - y0)) / d


m = meshio.read(sph_file)
x, y, u = m.points[:, 0], m.points[:, 1], m.point_data["velocity"][:, 0]
C = np.asarray(FoamFile(f"{vd}/2/C")["internalField"])
al = np.asarray(FoamFile(f"{vd}/{t}/alpha.mud")["internalField"])
U = np.asarray(FoamFile(f"{vd}/{t}/U")["internalField"])
print(f"t = {t} s  x bin (m)   SPH: depth (mm)  u_mean  u/u_film | VOF: depth (mm)  u_mean  u/u_film")
for x0 in np.arange(0.8, 3.0, 0.1):
    s = (x >= x0) & (x < x0 + 0.1)
    v = (C[:, 0] >= x0) & (C[:, 0] < x0 + 0.1)
    ds, dv = s.sum() * AREA / 0.1, al[v].sum() * CELL * CELL / 0.1
    if ds == 0 and dv < 1e-4:
        continue
    us = u[s].mean() if s.any() else 0.0
    uv = (al[v] * U[v, 0]).sum() / max(al[v].sum(), 1e-12)
    rs = us / u_film(ds) if ds > 0.0095 else float("nan")
    rv = uv / u_film(dv) if dv > 0.0095 else float("nan")
    print(f"     {x0:.1f}-{x0 + 0.1:.1f}      {ds * 1e3:6.1f}  {us:6.3f}  {rs:5.2f}   |   "
          f"{dv * 1e3:6.1f}  {uv:6.3f}  {rv:5.2f}")
