"""Film check (case film_bingham): python3 film.py [key=value ...] (case overrides, e.g.
reservoir.depth=0.03 sph.dx=0.01); prints the start-up and the steady layer profile against
compare.analytic.film_velocity."""
import sys, time, math
import numpy as np
from compare import cases
from compare.analytic import film_velocity
from compare.sph_adapter import scene_of
from sph.solver import Solver

over = {"sph.threads": 1}
for a in sys.argv[1:]:
    k, v = a.split("=", 1)
    try:
        v = float(v) if "." in v or "e" in v else int(v)
    except ValueError:
        pass
    over[k] = v
case = cases.get("film_bingham", over)
sc = scene_of(case)
H, L = case.reservoir.depth, case.flume.length
G = case.fluid.density * case.gravity_vector[0]
newt = case.fluid.rheology == "newtonian"
k = case.fluid.viscosity if newt else case.fluid.consistency
tau = 0.0 if newt else case.fluid.yield_stress
yy = np.linspace(0, H, 2001)
ua = film_velocity(yy, H, G, k, tau)
q_a = np.trapezoid(ua, yy)
s = Solver(sc, [], 1)
area = sc.mass[0] / case.fluid.density
dx = case.sph.dx
t0 = time.time()
print(f"case H={H} dx={dx} G={G:.1f} k={k} tau={tau} N={sc.n} u_top_exact={ua[-1]:.4f} q_exact={q_a:.5f}  {over}")
times = [0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0]
for t in [t for t in times if t <= case.run.t_end + 1e-9]:
    while s.t < t - 1e-9:
        s.advance_to(t)
    top = s.y > s.y.max() - 0.5 * dx - 1e-3 * dx
    q = (s.u.sum() * area) / L
    print(f"t={s.t:5.2f} rho_mean={s.rho.mean():.1f} rho_top={s.rho[top].mean():.1f} u_top={s.u[top].mean():.4f} ({s.u[top].mean()/ua[-1]-1:+.3%}) "
          f"q={q:.5f} ({q/q_a-1:+.3%}) ymax={s.y.max():.4f} |v|max={np.abs(s.v).max():.2e} steps={s.steps} wall={time.time()-t0:.0f}s", flush=True)
st = s.state()
mu = s.mu
# layer table
order = np.argsort(s.y)
ys = np.round(s.y / dx * 2) / 2
print(" layer y(mm)   u_sph    u_exact   ratio   mu_sph   mu_exact  n")
for yl in np.unique(np.round(s.y / (dx * 0.5)).astype(int)):
    sel = np.round(s.y / (dx * 0.5)).astype(int) == yl
    if sel.sum() < 2:
        continue
    ym = s.y[sel].mean()
    ue = film_velocity(np.array([ym]), H, G, k, tau)[0]
    taue = G * (H - ym)
    gde = max((taue - tau) / k, 0.0)
    mue = min(case.fluid.viscosity_max if not newt else 1e30, (tau / gde + k) if gde > 0 else case.fluid.viscosity_max) if not newt else k
    print(f"  {ym*1e3:7.2f}  {s.u[sel].mean():.4f}  {ue:.4f}  {s.u[sel].mean()/ue if ue else float('nan'):.4f}  {mu[sel].mean():8.2f} {mue:8.2f}  {sel.sum()}")
l2 = math.sqrt(((s.u - film_velocity(s.y, H, G, k, tau))**2).sum() / (film_velocity(s.y, H, G, k, tau)**2).sum())
print(f"L2 = {l2:.4f}")
