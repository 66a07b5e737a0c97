"""Cubic spline kernel (sph.kernel): normalisation, derivative, support, continuity."""
import math

import numpy as np
import pytest

from sph.kernel import SUPPORT, dw_dr, sigma2d, w

H = 0.0072  # the default h = 1.2 dx at dx = 6 mm


def test_sigma_is_the_2d_normalisation():
    assert sigma2d(H) == pytest.approx(10.0 / (7.0 * math.pi * H * H), rel=1e-15)


def test_integral_over_the_plane_is_one():
    # radial quadrature: int_0^2h 2 pi r W(r) dr
    r = np.linspace(0.0, SUPPORT * H, 20001)
    f = np.array([2.0 * math.pi * ri * w(ri, H) for ri in r])
    integral = float(np.sum((f[1:] + f[:-1]) * 0.5 * np.diff(r)))
    assert integral == pytest.approx(1.0, abs=1e-3)


def test_lattice_sum_is_one():
    # sum of W dx^2 over a square lattice (what an SPH interpolation of 1 sees), dx = h / 1.2
    dx = H / 1.2
    n = 6
    total = 0.0
    for i in range(-n, n + 1):
        for j in range(-n, n + 1):
            total += w(math.hypot(i * dx, j * dx), H) * dx * dx
    assert total == pytest.approx(1.0, abs=1e-2)


@pytest.mark.parametrize("q", [0.05, 0.3, 0.7, 0.99, 1.01, 1.4, 1.8, 1.99])
def test_derivative_matches_finite_difference(q):
    r, eps = q * H, 1e-7 * H
    fd = (w(r + eps, H) - w(r - eps, H)) / (2 * eps)
    assert dw_dr(r, H) == pytest.approx(fd, rel=1e-5, abs=1e-6 * sigma2d(H) / H)


def test_derivative_is_zero_at_the_centre_and_never_positive():
    assert dw_dr(0.0, H) == 0.0
    for q in np.linspace(0.0, 2.5, 251):
        assert dw_dr(q * H, H) <= 0.0


def test_compact_support_2h():
    assert SUPPORT == 2.0
    assert w(2.0 * H * (1 - 1e-9), H) > 0.0
    for q in (2.0, 2.0 + 1e-12, 2.5, 10.0):
        assert w(q * H, H) == 0.0
        assert dw_dr(q * H, H) == 0.0


@pytest.mark.parametrize("q", [1.0, 2.0])
def test_continuous_at_the_joins(q):
    eps = 1e-9
    lo, hi = (q - eps) * H, (q + eps) * H
    scale = sigma2d(H)
    assert abs(w(lo, H) - w(hi, H)) < 1e-7 * scale
    assert abs(dw_dr(lo, H) - dw_dr(hi, H)) < 1e-7 * scale / H


def test_values_at_the_joins():
    s = sigma2d(H)
    assert w(0.0, H) == pytest.approx(s)
    assert w(H, H) == pytest.approx(0.25 * s)
    assert dw_dr(H, H) == pytest.approx(-0.75 * s / H)


def test_grad_factor_is_dw_dr_over_r():
    from sph.kernel import grad_factor, sigma2d
    h = 0.0072
    for q in (0.1, 0.5, 0.99, 1.0, 1.5, 1.99):
        r = q * h
        assert grad_factor(r, 1.0 / h, sigma2d(h) / h) == pytest.approx(dw_dr(r, h) / r,
                                                                         rel=1e-12)
