"""Put the two codes' series on one time base, without inventing data outside either run.

Both adapters count time from the release of the gate (t = 0), so the *raw* comparison uses
the times as written. The *arrival* comparison shifts the SPH times by the one offset that
makes its front reach the first sensor X1 at the same time as the VOF front; it separates a
difference in timing from a difference in shape.

Resampling is linear interpolation onto a uniform grid that lies inside both codes' time
ranges (never beyond the first or last sample of either), at the coarser of the two native
sampling steps, so neither series is given a resolution it does not have.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .series import Series


@dataclass(frozen=True)
class Alignment:
    """How the SPH times are mapped onto the VOF time base.

    Attributes
    ----------
    name : str
        ``"raw"`` (t = 0 at release in both) or ``"arrival"`` (shifted on the arrival at X1).
    offset : float or None
        Seconds added to the SPH times; None when the alignment is not available.
    reason : str
        Why the alignment is not available (empty when it is).
    """

    name: str
    offset: float | None
    reason: str = ""

    @property
    def available(self) -> bool:
        return self.offset is not None


@dataclass(frozen=True)
class Aligned:
    """Two signals on one uniform grid: ``t`` (s, VOF time base), ``sph`` and ``foam``."""

    t: np.ndarray
    sph: np.ndarray
    foam: np.ndarray

    def __len__(self) -> int:
        return len(self.t)


def native_step(t: np.ndarray) -> float:
    """Median sampling step of a series (s); inf when it has fewer than two samples."""
    d = np.diff(np.asarray(t, float))
    d = d[d > 0]
    return float(np.median(d)) if len(d) else float("inf")


def common_range(ta: np.ndarray, tb: np.ndarray) -> tuple[float, float] | None:
    """The time interval covered by both series, or None when they do not overlap."""
    if len(ta) == 0 or len(tb) == 0:
        return None
    lo, hi = max(ta[0], tb[0]), min(ta[-1], tb[-1])
    return (float(lo), float(hi)) if hi > lo else None


def resample(t: np.ndarray, v: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``v(t)`` at ``grid``; refuses to extrapolate.

    Raises
    ------
    ValueError
        When a grid point lies outside ``[t[0], t[-1]]``.
    """
    t, v, grid = np.asarray(t, float), np.asarray(v, float), np.asarray(grid, float)
    if len(grid) and (len(t) == 0 or grid[0] < t[0] - 1e-12 or grid[-1] > t[-1] + 1e-12):
        raise ValueError("resample: grid leaves the series' time range (no extrapolation)")
    return np.interp(grid, t, v)


def on_common_grid(ta: np.ndarray, va: np.ndarray, tb: np.ndarray, vb: np.ndarray,
                   t_max: float | None = None, step: float | None = None) -> Aligned | None:
    """Both signals on one uniform grid inside both time ranges (and before ``t_max``).

    Parameters
    ----------
    ta, va : arrays
        SPH times (already shifted if aligned) and values.
    tb, vb : arrays
        VOF times and values.
    t_max : float, optional
        Cut the comparison at this time (e.g. when the front reaches the outflow).
    step : float, optional
        Grid step; default the coarser of the two native steps.

    Returns
    -------
    Aligned or None
        None when the series share less than two grid points.
    """
    rng = common_range(ta, tb)
    if rng is None:
        return None
    lo, hi = rng
    if t_max is not None:
        hi = min(hi, t_max)
    step = step or max(native_step(ta), native_step(tb))
    if not np.isfinite(step) or hi - lo < step:
        return None
    n = int(np.floor((hi - lo) / step + 1e-9)) + 1
    grid = lo + step * np.arange(n)
    return Aligned(grid, resample(ta, va, grid), resample(tb, vb, grid))


def arrival_time(t: np.ndarray, front: np.ndarray, x: float) -> float | None:
    """First time the front reaches ``x`` (linear between samples); None if it never does."""
    t, front = np.asarray(t, float), np.asarray(front, float)
    idx = np.nonzero(front >= x)[0]
    if not len(idx):
        return None
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    f0, f1 = front[i - 1], front[i]
    return float(t[i - 1] + (x - f0) / (f1 - f0) * (t[i] - t[i - 1]))


def alignments(sph: Series, foam: Series, x1: float,
               labels: tuple[str, str] = ("SPH", "VOF")) -> list[Alignment]:
    """The raw alignment and the one on the first arrival of the front at ``x1``.

    ``labels`` name the two runs in the reason given when the alignment is not available.
    """
    raw = Alignment("raw", 0.0)
    ts, fs = sph.get("front", "bed")
    tf, ff = foam.get("front", "bed")
    a_s, a_f = arrival_time(ts, fs, x1), arrival_time(tf, ff, x1)
    if a_s is None or a_f is None:
        who = ("neither front reaches" if a_s is None and a_f is None else
               f"the {labels[0] if a_s is None else labels[1]} front does not reach")
        return [raw, Alignment("arrival", None, f"{who} X1 = {x1:g} m in its run")]
    return [raw, Alignment("arrival", a_f - a_s)]


def pair(sph: Series, foam: Series, quantity: str, probe: str, alignment: Alignment,
         t_max: float | None = None) -> Aligned | None:
    """One quantity of both codes on the common grid under ``alignment`` (None if n/a)."""
    if not alignment.available:
        return None
    ts, vs = sph.get(quantity, probe)
    tf, vf = foam.get(quantity, probe)
    return on_common_grid(ts + alignment.offset, vs, tf, vf, t_max=t_max)
