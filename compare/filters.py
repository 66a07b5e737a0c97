"""Signal helpers for the metrics: a stated moving-average filter, peaks, windows in time.

The obstacle pressure is sampled every ``run.pressure_interval`` by SPH and at every
(adaptive) time step by interFoam. The filter first puts a signal on a uniform grid inside its
own time range (a fifth of the window or the native step, whichever is finer), then takes the
centred moving average over ``window`` seconds; near the ends the average runs over the
samples that exist (no padding with invented values).
"""
from __future__ import annotations

import numpy as np

from .align import native_step, resample


def clip(t: np.ndarray, v: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """The samples with ``lo <= t <= hi``."""
    keep = (t >= lo - 1e-12) & (t <= hi + 1e-12)
    return t[keep], v[keep]


def uniform(t: np.ndarray, v: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """``v`` on a uniform grid of ``step`` from ``t[0]`` to at most ``t[-1]``."""
    if len(t) < 2:
        return np.asarray(t, float), np.asarray(v, float)
    n = int(np.floor((t[-1] - t[0]) / step + 1e-9)) + 1
    grid = t[0] + step * np.arange(n)
    return grid, resample(t, v, grid)


def moving_average(t: np.ndarray, v: np.ndarray, window: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Centred moving average of ``v(t)`` over ``window`` seconds.

    Parameters
    ----------
    t, v : arrays
        Samples (any spacing, increasing times).
    window : float
        Width of the averaging window (s).

    Returns
    -------
    (grid, filtered) : arrays on the uniform grid the average is taken on.
    """
    t, v = np.asarray(t, float), np.asarray(v, float)
    if len(t) < 2:
        return t, v
    step = min(native_step(t), window / 5.0)
    grid, vu = uniform(t, v, step)
    k = max(1, int(round(window / step)))
    if k % 2 == 0:
        k += 1
    kernel = np.ones(k)
    num = np.convolve(vu, kernel, mode="same")
    den = np.convolve(np.ones_like(vu), kernel, mode="same")
    return grid, num / den


def peak(t: np.ndarray, v: np.ndarray) -> tuple[float, float] | None:
    """(value, time) of the maximum; None for an empty signal."""
    if len(v) == 0:
        return None
    i = int(np.argmax(v))
    return float(v[i]), float(t[i])


def value_at(t: np.ndarray, v: np.ndarray, when: float) -> float | None:
    """``v`` interpolated at ``when``; None outside the samples."""
    if len(t) == 0 or when < t[0] - 1e-12 or when > t[-1] + 1e-12:
        return None
    return float(np.interp(when, t, v))


def mean_over(t: np.ndarray, v: np.ndarray, lo: float, hi: float) -> float | None:
    """Mean of the samples in ``[lo, hi]`` (None when there are none)."""
    _, w = clip(t, v, lo, hi)
    return float(np.mean(w)) if len(w) else None
