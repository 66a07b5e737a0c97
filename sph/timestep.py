"""Explicit time-step limits of weakly compressible SPH (Monaghan 1992; Morris et al. 1997).

.. math::
    \\Delta t = \\min\\left(C_{cfl} \\frac{h}{c + |u|_{max}},\\;
    C_f \\sqrt{\\frac{h}{|a|_{max}}},\\; C_\\nu \\frac{\\rho h^2}{\\mu_{max}}\\right)

Only the limits that can bind are evaluated: an inviscid scene has no viscous limit.
"""
from __future__ import annotations

import math

import numpy as np

LIMITS = ("acoustic", "force", "viscous")


def time_step(h: float, c: float, speed_max: float, accel_max: float, mu_max: float,
              rho_min: float, cfl: float, force_factor: float, viscous_factor: float,
              viscous: bool) -> tuple[float, str]:
    """The time step and the name of the binding limit."""
    dts = [cfl * h / (c + speed_max),
           force_factor * math.sqrt(h / accel_max) if accel_max > 0 else math.inf,
           viscous_factor * rho_min * h * h / mu_max if viscous and mu_max > 0 else math.inf]
    k = int(np.argmin(dts))
    return dts[k], LIMITS[k]
