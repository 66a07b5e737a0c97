"""The capped Herschel-Bulkley law (sph.rheology) and the Poiseuille solution (compare.analytic)
against hand-computed values."""

import numpy as np
import pytest

from compare.analytic import plug_width, poiseuille_velocity
from sph.rheology import Rheology, apparent_viscosity, strain_rate

INF = 1e300
# the default mud: tau_c = 35 Pa, K = 20 Pa s, mu_max = 1000 Pa s
BINGHAM = dict(k=20.0, n=1.0, tau_c=35.0, mu_max=1000.0)


def mu(gd, k, n, tau_c, mu_max):
    return apparent_viscosity(gd, k, n, tau_c, mu_max)


# ----------------------------------------------------------------- apparent viscosity
@pytest.mark.parametrize("gd", [0.0, 1e-9, 0.5, 3.0, 1e6])
def test_newtonian_is_constant(gd):
    assert mu(gd, 0.02, 1.0, 0.0, INF) == 0.02
    assert Rheology.newtonian(1e-3)(np.array([gd]))[0] == 1e-3


@pytest.mark.parametrize("gd, expected", [(1.0, 55.0), (0.1, 370.0), (10.0, 23.5),
                                          (100.0, 20.35)])
def test_bingham_below_the_cap(gd, expected):
    assert mu(gd, **BINGHAM) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("gd", [0.0, 1e-12, 1e-3, 0.01, 35.0 / 980.0 * 0.999])
def test_bingham_cap(gd):
    assert mu(gd, **BINGHAM) == 1000.0


def test_bingham_just_above_the_cap_crossover():
    gd = 35.0 / 980.0 * 1.01  # 20 + 35/gd = 1000 at gd = 35/980
    assert mu(gd, **BINGHAM) == pytest.approx(20.0 + 35.0 / gd, rel=1e-12)
    assert mu(gd, **BINGHAM) < 1000.0


@pytest.mark.parametrize("gd, expected", [
    (8.0, 2.0 * 0.25 + 3.0 / 8.0),       # K 8^(-2/3) = K/4
    (27.0, 2.0 / 9.0 + 3.0 / 27.0),      # K 27^(-2/3) = K/9
    (1.0, 2.0 + 3.0),
    (0.001, 2.0 * 100.0 + 3000.0),       # 0.001^(-2/3) = 100
])
def test_herschel_bulkley_n_one_third(gd, expected):
    assert mu(gd, 2.0, 1.0 / 3.0, 3.0, 1e6) == pytest.approx(expected, rel=1e-9)


def test_herschel_bulkley_cap_and_rest():
    assert mu(0.0, 2.0, 1.0 / 3.0, 3.0, 50.0) == 50.0
    assert mu(1e-4, 2.0, 1.0 / 3.0, 3.0, 50.0) == 50.0


def test_rheology_call_is_the_law_elementwise():
    r = Rheology(consistency=20.0, index=1.0, yield_stress=35.0, viscosity_max=1000.0)
    gd = np.array([[0.0, 0.01], [1.0, 100.0]])
    out = r(gd)
    assert out.shape == gd.shape
    np.testing.assert_allclose(out, [[1000.0, 1000.0], [55.0, 20.35]], rtol=1e-12)
    hb = Rheology(consistency=2.0, index=1.0 / 3.0, yield_stress=3.0, viscosity_max=1e6)
    np.testing.assert_allclose(hb(np.array([8.0, 27.0])), [0.875, 1.0 / 3.0], rtol=1e-9)


def test_rheology_bounds():
    assert Rheology.newtonian(1e-3).mu_bound == 1e-3
    assert Rheology.newtonian(1e-3).is_newtonian
    assert Rheology.newtonian(0.0).is_inviscid
    r = Rheology(consistency=20.0, yield_stress=35.0, viscosity_max=1000.0)
    assert not r.is_newtonian and r.mu_bound == 1000.0


# ----------------------------------------------------------------- strain rate
@pytest.mark.parametrize("shear", [0.0, 1.0, -2.5, 40.0])
def test_strain_rate_simple_shear(shear):
    # u = shear * y: D = [[0, shear/2], [shear/2, 0]], gammadot = |du/dy|
    assert strain_rate(0.0, shear / 2.0, 0.0) == pytest.approx(abs(shear), rel=1e-14)


@pytest.mark.parametrize("eps", [1.0, -0.3, 7.0])
def test_strain_rate_pure_extension(eps):
    # u = eps x, v = -eps y: D = diag(eps, -eps), 2 tr D^2 = 4 eps^2
    assert strain_rate(eps, 0.0, -eps) == pytest.approx(2.0 * abs(eps), rel=1e-14)


def test_strain_rate_is_rotation_invariant():
    # simple shear rotated by 45 degrees is pure extension with eps = shear / 2
    shear = 3.0
    assert strain_rate(shear / 2, 0.0, -shear / 2) == pytest.approx(
        strain_rate(0.0, shear / 2, 0.0), rel=1e-14)


# ----------------------------------------------------------------- Poiseuille
HCH, G = 0.02, 1000.0  # channel height (m), driving G = rho f (Pa/m)


def test_poiseuille_newtonian_is_the_parabola():
    y = np.linspace(0.0, HCH, 41)
    mu_n = 2.0
    u = poiseuille_velocity(y, HCH, G, mu_n)
    np.testing.assert_allclose(u, G * y * (HCH - y) / (2.0 * mu_n), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("n, tau_c", [(1.0, 0.0), (1.0, 2.5), (1.0 / 3.0, 2.5), (0.5, 0.0)])
def test_poiseuille_zero_at_the_walls(n, tau_c):
    u = poiseuille_velocity(np.array([0.0, HCH]), HCH, G, 2.0, n=n, tau_c=tau_c)
    np.testing.assert_allclose(u, 0.0, atol=1e-15)
    assert poiseuille_velocity(np.array([HCH / 2]), HCH, G, 2.0, n=n, tau_c=tau_c)[0] > 0


def test_poiseuille_bingham_plug():
    tau_c, k = 2.5, 2.0
    s0 = tau_c / G  # 2.5 mm
    assert plug_width(HCH, G, tau_c) == pytest.approx(2 * s0)
    y_plug = HCH / 2 + np.linspace(-s0, s0, 11) * 0.999
    u_plug = poiseuille_velocity(y_plug, HCH, G, k, tau_c=tau_c)
    assert np.ptp(u_plug) == 0.0
    # just outside the plug the fluid is sheared: slower
    u_out = poiseuille_velocity(np.array([HCH / 2 + 1.2 * s0]), HCH, G, k, tau_c=tau_c)[0]
    assert u_out < u_plug[0]
    # plug velocity by hand: (G H/2 - tau_c)^2 / (2 G K)
    assert u_plug[0] == pytest.approx((G * HCH / 2 - tau_c) ** 2 / (2 * G * k), rel=1e-12)


def test_poiseuille_no_flow_when_the_yield_stress_holds():
    assert plug_width(HCH, G, 100.0) == HCH
    u = poiseuille_velocity(np.linspace(0, HCH, 9), HCH, G, 2.0, tau_c=G * HCH)
    assert np.all(u == 0.0)


def test_poiseuille_herschel_bulkley_integrates_the_stress_balance():
    # du/ds = -((G s - tau_c)/K)^(1/n) outside the plug: integrate from the wall inward
    n, k, tau_c = 1.0 / 3.0, 2.0, 2.5
    s = np.linspace(HCH / 2, tau_c / G, 20001)  # from the wall to the plug edge
    rate = ((G * s - tau_c) / k) ** (1.0 / n)
    u_num = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * -np.diff(s))])
    u = poiseuille_velocity(HCH / 2 + s, HCH, G, k, n=n, tau_c=tau_c)
    np.testing.assert_allclose(u, u_num, rtol=1e-6, atol=1e-9 * u_num.max())
