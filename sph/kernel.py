"""Cubic spline smoothing kernel (Monaghan & Lattanzio 1985) in 2D.

.. math::
    W(r, h) = \\sigma \\begin{cases} 1 - \\tfrac32 q^2 + \\tfrac34 q^3 & 0 \\le q < 1 \\\\
    \\tfrac14 (2 - q)^3 & 1 \\le q < 2 \\\\ 0 & q \\ge 2 \\end{cases},
    \\qquad q = r / h, \\quad \\sigma = \\frac{10}{7 \\pi h^2}.

The support radius is 2h. Functions are numba ``njit`` so the force loops inline them.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

SUPPORT = 2.0  # kernel support in units of h
F32 = np.float32  # exact for the constants below: keeps float32 arithmetic in float32


@njit(cache=True, inline="always")
def sigma2d(h: float) -> float:
    """Normalisation 10 / (7 pi h^2)."""
    return 10.0 / (7.0 * math.pi * h * h)


@njit(cache=True, inline="always")
def w(r: float, h: float) -> float:
    """Kernel value W(r, h)."""
    q = r / h
    if q < 1.0:
        return sigma2d(h) * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
    if q < 2.0:
        t = 2.0 - q
        return sigma2d(h) * 0.25 * t * t * t
    return 0.0


@njit(cache=True, inline="always")
def dw_dr(r: float, h: float) -> float:
    """Radial derivative dW/dr (non-positive)."""
    q = r / h
    if q < 1.0:
        return sigma2d(h) / h * (-3.0 * q + 2.25 * q * q)
    if q < 2.0:
        t = 2.0 - q
        return -sigma2d(h) / h * 0.75 * t * t
    return 0.0


@njit(cache=True, inline="always")
def grad_factor(r, inv_h, kfac):
    """(dW/dr) / r of the cubic spline for 0 < r < 2h, with inv_h = 1/h and kfac = sigma / h
    hoisted; in the precision of its arguments (float32 in the pair list).

    Both branches are computed and one is selected: where q < 1 or not is random from one pair
    to the next, so a branch would be mispredicted often, and a loop free of branches over a
    particle's pairs vectorises (``pairs.pair_weights``).
    """
    q = r * inv_h
    inner = kfac * (F32(-3.0) + F32(2.25) * q) * inv_h
    t = F32(2.0) - q
    outer = -kfac * F32(0.75) * t * t / r
    return inner if q < F32(1.0) else outer
