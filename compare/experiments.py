"""Experimental reference data shipped with the package, and errors of a run against them.

Martin & Moyce (1952), collapse of a water column of width a and height n^2 a with n^2 = 2:
front Z = x_front / a against T = t sqrt(2 g / a), residual height H = eta / (2 a) at the
upstream wall against tau = t sqrt(g / a). Simulations release the column instantly while the
experiment's gate took time to open, so the front is compared both raw and after the single
time offset dT that fits best (a simulation that leads by dT reaches Z_i at T_i - dT).
"""
from __future__ import annotations

import math
from importlib import resources

import numpy as np

from .case import Case
from .series import Series

FRONT_T_MAX = 3.0    # compare the front for T <= 3 (data to 3.33; the surge nears the far wall)
HEIGHT_TAU_MAX = 2.0
OFFSET_RANGE = (-0.5, 1.0)


def load_table(name: str) -> np.ndarray:
    """A shipped CSV (comment lines ``#``, one header line) as a 2-column float array."""
    text = resources.files("compare.data").joinpath(name).read_text(encoding="utf-8")
    rows = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    return np.array([[float(v) for v in ln.split(",")] for ln in rows[1:]])


def _rms_rel(sim: np.ndarray, ref: np.ndarray) -> float:
    return float(np.sqrt(np.mean(((sim - ref) / ref) ** 2)))


def martin_moyce_errors(series: Series, case: Case) -> dict[str, float]:
    """Front and column-height errors of a run of ``dambreak_water`` against the experiment.

    Returns
    -------
    dict with ``front_rms_raw`` and ``front_rms_shifted`` (RMS relative error of Z for
    T <= 3, raw and after the best offset), ``front_offset_T`` (that offset, in T units),
    ``height_rms`` (RMS relative error of H for tau <= 2, no shift) and the point counts.
    """
    a = case.reservoir.length
    g = case.flume.gravity
    t, xf = series.get("front", "bed")
    th, eta = series.get("depth", "upstream")
    if len(t) < 2 or len(th) < 2:
        raise ValueError("series lacks front/bed or depth/upstream")
    T_sim, Z_sim = t * math.sqrt(2 * g / a), xf / a
    front = load_table("martin_moyce_1952_front.csv")
    front = front[front[:, 0] <= FRONT_T_MAX]

    def err(dT: float) -> float:
        Tq = front[:, 0] - dT
        ok = (Tq >= T_sim[0]) & (Tq <= T_sim[-1])
        if ok.sum() < len(front) // 2:
            return math.inf
        return _rms_rel(np.interp(Tq[ok], T_sim, Z_sim), front[ok, 1])

    grid = np.arange(OFFSET_RANGE[0], OFFSET_RANGE[1] + 1e-9, 0.002)
    errs = np.array([err(d) for d in grid])
    best = int(np.argmin(errs))

    height = load_table("martin_moyce_1952_height.csv")
    height = height[height[:, 0] <= HEIGHT_TAU_MAX]
    tau_sim, H_sim = th * math.sqrt(g / a), eta / (2 * a)
    ok = (height[:, 0] >= tau_sim[0]) & (height[:, 0] <= tau_sim[-1])
    return {
        "front_rms_raw": err(0.0),
        "front_rms_shifted": float(errs[best]),
        "front_offset_T": float(grid[best]),
        "height_rms": _rms_rel(np.interp(height[ok, 0], tau_sim, H_sim), height[ok, 1]),
        "front_points": int(len(front)),
        "height_points": int(ok.sum()),
    }
