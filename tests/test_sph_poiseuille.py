"""Plane Poiseuille flow (case ``poiseuille_bingham``, periodic, body-force driven) against the
analytical profiles of compare.analytic: Newtonian within 2 %, Bingham within 5 % (L2) with
the plug width within 2 dx, Herschel-Bulkley n = 1/3 within 5 %."""
import numpy as np
import pytest

from compare import cases
from compare.analytic import plug_width, poiseuille_velocity
from sph_util import run_named

BASE = cases.get("poiseuille_bingham")
HEIGHT = BASE.flume.height
G_DRIVE = BASE.fluid.density * BASE.flume.body_force[0]
TAU_C = BASE.fluid.yield_stress
K = BASE.fluid.consistency
PLUG_TOL = 5e-3  # a particle is "in the plug" when within 0.5 % of the centreline velocity


def l2(u, ua):
    return float(np.sqrt(((u - ua) ** 2).sum() / (ua ** 2).sum()))


def plug_extent(y, u):
    """Width of the band of particles moving within PLUG_TOL of the fastest."""
    core = u >= (1 - PLUG_TOL) * u.max()
    return float(y[core].max() - y[core].min())


def test_newtonian():
    over = {"fluid.rheology": "newtonian", "fluid.viscosity": K, "fluid.yield_stress": 0.0,
            "run.t_end": 0.12}
    _, res = run_named("poiseuille_bingham", over, with_probes=False)
    ua = poiseuille_velocity(res.y, HEIGHT, G_DRIVE, K)
    assert l2(res.u, ua) < 0.02
    assert np.abs(res.v).max() < 1e-3 * ua.max()


@pytest.mark.slow
def test_bingham_profile_and_plug():
    solver, res = run_named("poiseuille_bingham", with_probes=False)
    ua = poiseuille_velocity(res.y, HEIGHT, G_DRIVE, K, 1.0, TAU_C)
    assert l2(res.u, ua) < 0.05
    # the analytical plug under the same velocity criterion as the particles
    yy = np.linspace(0, HEIGHT, 4001)
    plug_exact = plug_extent(yy, poiseuille_velocity(yy, HEIGHT, G_DRIVE, K, 1.0, TAU_C))
    assert plug_exact >= plug_width(HEIGHT, G_DRIVE, TAU_C)
    dx = solver.scene.numerics.dx
    assert abs(plug_extent(res.y, res.u) - plug_exact) <= 2 * dx


@pytest.mark.slow
def test_herschel_bulkley_shear_thinning():
    n, k = 1.0 / 3.0, 3.8
    over = {"fluid.rheology": "herschel_bulkley", "fluid.index": n, "fluid.consistency": k}
    _, res = run_named("poiseuille_bingham", over, with_probes=False)
    ua = poiseuille_velocity(res.y, HEIGHT, G_DRIVE, k, n, TAU_C)
    assert l2(res.u, ua) < 0.05
