"""Uniform steady free-surface film on the flume's 20 % slope (case ``film_bingham``: periodic
along the bed, no-slip bed, free surface, driven by the rotated gravity) against the analytical
profile of compare.analytic.film_velocity, with the flume's mud, sound speed, kernel and default
numerics (implicit viscosity, split ghosts, delta-SPH).

It checks that the SPH viscous resistance of a free-surface flow on the bed is right: the
surface (plug) velocity and the discharge of the film. Measured at t = 2 s (8 viscous times
H^2 rho / K), dx = 6 mm: H = 5 cm Bingham surface velocity +2.0 %, discharge +1.5 %, L2 1.3 %;
Newtonian (mu = K) +1.6 %, +1.5 %, L2 1.3 %; H = 3 cm Bingham +5.2 %, +2.0 %, L2 3.1 %. SPH is
not slower than the analytical film (the flume's front lag behind interFoam past the obstacle
has another cause: see docs/front_lag.md).
"""
import numpy as np
import pytest

from compare import cases
from compare.analytic import film_velocity
from sph_util import run_named

BASE = cases.get("film_bingham")
G_DRIVE = BASE.fluid.density * BASE.gravity_vector[0]  # rho g sin(theta)
TAU_C = BASE.fluid.yield_stress
K = BASE.fluid.consistency
NEWTONIAN = {"fluid.rheology": "newtonian", "fluid.viscosity": K, "fluid.yield_stress": 0.0}


def film(overrides):
    solver, res = run_named("film_bingham", overrides, with_probes=False)
    case = cases.get("film_bingham", overrides)
    depth = case.reservoir.depth
    tau = case.fluid.yield_stress
    ua = film_velocity(res.y, depth, G_DRIVE, K, tau)
    area = solver.scene.mass[0] / case.fluid.density
    yy = np.linspace(0.0, depth, 4001)
    q_exact = np.trapezoid(film_velocity(yy, depth, G_DRIVE, K, tau), yy)
    q = res.u.sum() * area / case.flume.length
    top = res.y > res.y.max() - 0.5 * case.sph.dx
    return {
        "surface": res.u[top].mean() / film_velocity(np.array([depth]), depth, G_DRIVE, K,
                                                     tau)[0] - 1.0,
        "discharge": q / q_exact - 1.0,
        "l2": float(np.sqrt(((res.u - ua) ** 2).sum() / (ua ** 2).sum())),
        "v_max": float(np.abs(res.v).max()),
        "y_max": float(res.y.max()),
        "u_max": float(ua.max()),
    }


def test_analytic_film_profile():
    h = 0.05
    u = film_velocity(np.array([0.0, h - TAU_C / G_DRIVE, h]), h, G_DRIVE, K, TAU_C)
    y0 = h - TAU_C / G_DRIVE
    assert u[0] == 0.0
    assert u[1] == pytest.approx(G_DRIVE * y0 ** 2 / (2 * K)) and u[2] == u[1]
    assert film_velocity(np.array([h]), h, G_DRIVE, K)[0] == pytest.approx(
        G_DRIVE * h * h / (2 * K))


@pytest.mark.parametrize("label, overrides", [
    ("bingham_5cm", {}),
    ("newtonian_5cm", NEWTONIAN),
])
def test_film_surface_velocity(label, overrides):
    r = film(overrides)
    assert abs(r["surface"]) < 0.05, r
    assert abs(r["discharge"]) < 0.03, r
    assert r["l2"] < 0.03, r
    assert r["v_max"] < 0.01 * r["u_max"], r


def test_thin_bingham_film():
    r = film({"reservoir.depth": 0.03})
    assert abs(r["discharge"]) < 0.05, r
    assert r["l2"] < 0.05, r


@pytest.mark.xfail(strict=True, reason="known miss: with delta-SPH (density_diffusion = 0.1) "
                   "the film swells and speeds up without end: H = 3 cm at dx = 1 cm, 4 s: top "
                   "particle 25.0 -> 27.8 mm, surface velocity +31 %, discharge +21 %; without "
                   "it (density_diffusion = 0): 25.0 mm, +2.7 %, +1.6 %")
def test_film_keeps_its_depth_with_density_diffusion():
    over = {"reservoir.depth": 0.03, "sph.dx": 0.01, "run.t_end": 4.0}
    r = film(over)
    y_top0 = 0.03 - 0.5 * 0.01  # the top lattice row
    assert r["y_max"] < y_top0 + 0.05 * 0.01, r
    assert abs(r["discharge"]) < 0.05, r
