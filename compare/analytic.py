"""Analytical solutions used to verify the solvers (physics nobody here wrote).

Plane Poiseuille flow of a Herschel-Bulkley fluid between no-slip walls at y = 0 and y = H,
driven by a uniform body force f (pressure-gradient equivalent G = rho f). With s = |y - H/2|
the shear stress is G s; the fluid is unsheared (plug) where G s <= tau_c, i.e. s <= s0 =
tau_c / G, and elsewhere tau_c + K gammadot^n = G s gives (Bird, Armstrong & Hassager 1987)

.. math::
    u(s) = \\frac{n}{n+1} \\frac{1}{G K^{1/n}}
           \\left[(G H/2 - \\tau_c)^{1 + 1/n} - (G s - \\tau_c)^{1 + 1/n}\\right], \\quad s \\ge s_0,

and u(s) = u(s0) in the plug. Newtonian: tau_c = 0, n = 1, K = mu.
"""
from __future__ import annotations

import numpy as np


def poiseuille_velocity(y: np.ndarray, height: float, g_drive: float, k: float,
                        n: float = 1.0, tau_c: float = 0.0) -> np.ndarray:
    """Steady velocity u(y) of the body-force driven channel flow (see module docstring)."""
    s = np.abs(np.asarray(y, float) - height / 2)
    s0 = tau_c / g_drive
    if s0 >= height / 2:
        return np.zeros_like(s)
    e = 1.0 + 1.0 / n
    coef = n / (n + 1.0) / (g_drive * k ** (1.0 / n))
    sheared = np.maximum(g_drive * np.maximum(s, s0) - tau_c, 0.0)
    return coef * ((g_drive * height / 2 - tau_c) ** e - sheared ** e)


def plug_width(height: float, g_drive: float, tau_c: float) -> float:
    """Width 2 tau_c / G of the unsheared core (capped by the channel)."""
    return min(2.0 * tau_c / g_drive, height)


def film_velocity(y: np.ndarray, depth: float, g_drive: float, k: float,
                  tau_c: float = 0.0) -> np.ndarray:
    """Steady velocity u(y) of a uniform Bingham film on an inclined no-slip bed (y = 0) with a
    free surface at y = depth, driven along the bed by G = rho g sin(theta).

    The shear stress is tau(y) = G (depth - y); the fluid is unsheared above
    y0 = depth - tau_c / G, and below it tau_c + K du/dy = G (depth - y) gives
    u(y) = G (y0 y - y^2 / 2) / K, so the plug moves at G y0^2 / (2 K). Newtonian: tau_c = 0,
    K = mu, surface velocity G depth^2 / (2 mu).
    """
    y = np.clip(np.asarray(y, float), 0.0, depth)
    y0 = max(depth - tau_c / g_drive, 0.0)
    ys = np.minimum(y, y0)
    return g_drive * (y0 * ys - 0.5 * ys * ys) / k
