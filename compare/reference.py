"""The reference flow (no obstacle, h0) at the obstacle position: P_ref, P_th, U and h.

DESIGN.md, "Observables": P_ref is the peak of the reference window's maximum pressure (here
its moving average over ``window``, as the obstacle peaks it divides); P_th = rho U^2 with U
the velocity through the section at X_obs (probe ``Xobs``) at the time of the peak discharge
there. The engineers' design summary divides the obstacle peak by rho g cos(theta) h (h the
depth at X_obs at that time) and by P_th (Laigle et al. 2007, Table 2).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from . import filters as F
from .case import Case
from .series import Series

FILTER_WINDOW = 0.005  # s: moving average of the window pressure and force (stated in reports)
OBSTACLE_SECTION = "Xobs"  # the section at X_obs (both adapters record it beside X1, X2, ...)
Q_FLOOR = 1e-4  # m^2/s: 1 mm of fluid at 0.1 m/s (as metrics.momentum_floors): no flow below


def filtered_peak(s: Series, quantity: str, lo: float, hi: float, window: float
                  ) -> tuple[float, float] | None:
    """(value, time) of the peak of the moving average of an obstacle quantity in [lo, hi]."""
    t, v = F.clip(*s.get(quantity, "obstacle"), lo, hi)
    if len(t) < 2:
        return None
    return F.peak(*F.moving_average(t, v, window))


def reference_flow(h0: Series, case: Case, t_max: float, window: float = FILTER_WINDOW
                   ) -> dict[str, Any]:
    """P_ref, P_th and the flow at X_obs of a reference (no obstacle) run up to ``t_max``.

    P_ref is the filtered peak of the reference window's maximum pressure (DESIGN.md). At the
    time t_q of the peak discharge through the section at X_obs (probe ``Xobs``), U is the
    velocity and h the depth there, and P_th = rho U^2.

    Returns
    -------
    dict
        ``P_ref``, ``P_th`` (Pa), ``U`` (m/s), ``h`` (m), ``t_q`` (s), each None when not
        available, and ``why``: the reason for each missing one (``P_ref``, ``P_th``). Runs
        made before the ``Xobs`` section existed have no P_th (never a stand-in from another
        section).
    """
    out: dict[str, Any] = {"P_ref": None, "P_th": None, "U": None, "h": None, "t_q": None,
                           "why": {}}
    if not len(h0.get("pressure_max", "obstacle")[0]):
        out["why"]["P_ref"] = "the reference run has no window series"
    else:
        pk = filtered_peak(h0, "pressure_max", 0.0, t_max, window)
        if pk is None or pk[0] <= 0.0:
            out["why"]["P_ref"] = f"the reference flow has not reached X_obs by {t_max:.3g} s"
        else:
            out["P_ref"] = pk[0]
    t, q = F.clip(*h0.get("discharge", OBSTACLE_SECTION), 0.0, t_max)
    if not len(t):
        out["why"]["P_th"] = (f"the reference run has no section at X_obs (probe "
                              f"{OBSTACLE_SECTION}: made before it was recorded)")
    elif q.max() <= Q_FLOOR:
        out["why"]["P_th"] = f"no discharge through X_obs by {t_max:.3g} s"
    else:
        t_q = float(t[int(np.argmax(q))])
        u = F.value_at(*h0.get("velocity", OBSTACLE_SECTION), t_q)
        h = F.value_at(*h0.get("depth", OBSTACLE_SECTION), t_q)
        out.update(t_q=t_q, U=u, h=h)
        if u is None:
            out["why"]["P_th"] = f"no velocity at X_obs at {t_q:.3g} s"
        else:
            out["P_th"] = case.fluid.density * u ** 2
    return out
