"""Tank at rest (case ``hydrostatic``): P = rho g (H - y) within 2 % away from the free
surface after settling, and the particles stay put."""
import numpy as np
import pytest

from sph_util import run_named

H, RHO, G = 0.1, 1000.0, 9.81


@pytest.fixture(scope="module")
def tank():
    return run_named("hydrostatic", {"run.t_end": 0.4}, with_probes=False)


def test_pressure_is_hydrostatic(tank):
    solver, res = tank
    dx = solver.scene.numerics.dx
    deep = res.y < H - 3 * dx  # the kernel is truncated within ~2h of the free surface
    ref = RHO * G * (H - res.y[deep])
    err = np.abs(res.p[deep] - ref) / ref
    assert err.max() < 0.02, err.max()


def test_particles_stay_put(tank):
    solver, res = tank
    dx = solver.scene.numerics.dx
    moved = np.hypot(res.x - solver.scene.x, res.y - solver.scene.y)
    assert moved.max() < 0.1 * dx, moved.max()
    assert np.hypot(res.u, res.v).max() < 1e-3
    assert res.clamped == 0


def test_density_diffusion_keeps_the_tank_at_rest():
    """The delta-SPH option (Molteni & Colagrossi 2009) must not disturb hydrostatics."""
    solver, res = run_named("hydrostatic", {"run.t_end": 0.2, "sph.density_diffusion": 0.1},
                            with_probes=False)
    deep = res.y < H - 3 * solver.scene.numerics.dx
    ref = RHO * G * (H - res.y[deep])
    assert (np.abs(res.p[deep] - ref) / ref).max() < 0.02
    assert np.hypot(res.u, res.v).max() < 1e-3


def test_reservoir_is_filled_whatever_dx():
    """A dx that does not divide the reservoir still fills it: same mass, no gap at a wall."""
    from compare import cases
    from compare.sph_adapter import scene_of
    case = cases.get("slope20_h5", {"sph.dx": 0.007})  # 0.45 / 0.007 = 64.3 spacings
    sc = scene_of(case)
    assert sc.mass.sum() == pytest.approx(2000.0 * 0.45 * 0.3, rel=1e-12)
    sx = 0.45 / round(0.45 / 0.007)
    assert sc.x.max() + sx / 2 == pytest.approx(0.45, rel=1e-12)
