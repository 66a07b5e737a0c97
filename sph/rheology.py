"""Apparent viscosity of generalised Newtonian fluids: Newtonian, Bingham, Herschel-Bulkley.

One capped law covers all three (Laigle et al. 2007, after Papanastasiou-type regularisation by
a cap rather than an exponential):

.. math::
    \\mu(\\dot\\gamma) = \\min\\left(K \\dot\\gamma^{\\,n-1} + \\frac{\\tau_c}{\\dot\\gamma},
    \\; \\mu_{max}\\right), \\qquad \\dot\\gamma = \\sqrt{2\\, \\mathrm{tr}(D^2)},

with Newtonian as tau_c = 0, n = 1, K = mu (and no cap), Bingham as n = 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True)
class Rheology:
    """Parameters of the capped Herschel-Bulkley law (SI units)."""

    consistency: float           # K, Pa s^n (the viscosity for a Newtonian fluid)
    index: float = 1.0           # n
    yield_stress: float = 0.0    # tau_c, Pa
    viscosity_max: float = math.inf  # mu_max, Pa s

    @classmethod
    def newtonian(cls, viscosity: float) -> "Rheology":
        return cls(consistency=viscosity)

    @property
    def is_newtonian(self) -> bool:
        return self.yield_stress == 0.0 and self.index == 1.0

    @property
    def is_inviscid(self) -> bool:
        return self.is_newtonian and self.consistency == 0.0

    @property
    def mu_bound(self) -> float:
        """Largest viscosity the law can return (binds the explicit viscous time step)."""
        if self.is_newtonian:
            return self.consistency
        return self.viscosity_max

    def as_array(self) -> np.ndarray:
        cap = self.viscosity_max if math.isfinite(self.viscosity_max) else 1e300
        return np.array([self.consistency, self.index, self.yield_stress, cap])

    def __call__(self, gammadot: np.ndarray) -> np.ndarray:
        """Vectorised apparent viscosity (for tests and post-processing)."""
        g = np.asarray(gammadot, dtype=float)
        out = np.empty_like(g)
        p = self.as_array()
        for i, gi in enumerate(g.ravel()):
            out.ravel()[i] = apparent_viscosity(gi, p[0], p[1], p[2], p[3])
        return out


@njit(cache=True, inline="always")
def apparent_viscosity(gammadot: float, k: float, n: float, tau_c: float, mu_max: float) -> float:
    """mu = min(K gd^(n-1) + tau_c / gd, mu_max); gd = 0 gives mu_max (or K if Newtonian)."""
    if n == 1.0 and tau_c == 0.0:
        return k
    if gammadot <= 0.0:
        return mu_max
    mu = tau_c / gammadot
    if n == 1.0:
        mu += k
    else:
        mu += k * gammadot ** (n - 1.0)
    return mu if mu < mu_max else mu_max


@njit(cache=True, inline="always")
def strain_rate(dxx: float, dxy: float, dyy: float) -> float:
    """gammadot = sqrt(2 tr D^2) for a symmetric 2D rate-of-strain tensor D."""
    return math.sqrt(2.0 * (dxx * dxx + dyy * dyy + 2.0 * dxy * dxy))
