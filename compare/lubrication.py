"""A slow viscous current down a slope in the lubrication approximation (the reference of case
``current_newtonian``): physics nobody here wrote, solved to a precision the test can check.

A Newtonian fluid of kinematic viscosity nu released on a no-slip bed inclined at theta, thin
and slow (aspect ratio and Reynolds number small), moves as a local half-Poiseuille film.
Its depth h(x, t) along the bed obeys (Huppert 1982; Lister 1992)

.. math::
    \\partial_t h + \\partial_x q = 0, \\qquad
    q = \\frac{g h^3}{3 \\nu} \\left(\\sin\\theta - \\cos\\theta\\, \\partial_x h\\right),

with no flux through the upstream wall at x = 0. Far from the release, with the along-bed
pressure gradient neglected, the front of a current of area A (per unit width) tends to the
similarity solution

.. math::
    x_N = \\left(\\frac{9 A^2 g \\sin\\theta}{4 \\nu}\\right)^{1/3} t^{1/3}, \\qquad
    h = \\left(\\frac{\\nu x}{g \\sin\\theta\\, t}\\right)^{1/2} \\ (x < x_N).

``current`` solves the full equation by finite volumes (upwind mobility for the downslope
flux, centred for the pressure term; explicit Euler at 0.4 of the stability limits) from a
rectangular release, so it holds from the time the current is thin, not only at the
asymptote. References: H. E. Huppert, Nature 300 (1982) 427-429; J. R. Lister, J. Fluid
Mech. 242 (1992) 631-653.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .case import Case
from .series import Series


@dataclass
class Current:
    """Depth profiles ``h[k]`` (cell centres ``x``) at ``times[k]`` and the front there: the
    downslope end of the cells deeper than ``threshold``."""
    x: np.ndarray
    times: np.ndarray
    h: np.ndarray
    front: np.ndarray
    threshold: float


def similarity_front(area: float, g_along: float, nu: float, t: np.ndarray) -> np.ndarray:
    """Huppert's front x_N(t) = (9 A^2 g sin(theta) / (4 nu))^(1/3) t^(1/3)."""
    return (9.0 * area ** 2 * g_along / (4.0 * nu)) ** (1.0 / 3.0) * np.cbrt(t)


@njit(cache=True)
def _advance(h, dx, a_along, a_normal, t_span, safety):
    """Explicit Euler steps of the lubrication equation over ``t_span``, in place; ``a_along``
    = g sin / (3 nu), ``a_normal`` = g cos / (3 nu). Face i + 1/2 lies between cells i and
    i + 1; the wall (face -1/2) and the far end carry no flux. Each step is ``safety`` times
    the explicit limit at the current largest depth H: dx^2 / (2 a_normal H^3) for the
    pressure (diffusive) term, dx / (3 a_along H^2) for the downslope wave. Returns the
    steps taken."""
    n = h.shape[0]
    q = np.zeros(n + 1)
    h_max = h.max()
    t = 0.0
    steps = 0
    while t < t_span:
        dt = safety * min(dx * dx / (2.0 * a_normal * h_max ** 3 + 1e-300),
                          dx / (3.0 * a_along * h_max ** 2 + 1e-300))
        dt = min(dt, t_span - t)
        for i in range(n - 1):
            hu, hd = h[i], h[i + 1]
            hm = 0.5 * (hu + hd)
            q[i + 1] = a_along * hu * hu * hu - a_normal * hm * hm * hm * (hd - hu) / dx
        h_max = 0.0
        for i in range(n):
            h[i] -= dt / dx * (q[i + 1] - q[i])
            h_max = max(h_max, h[i])
        t += dt
        steps += 1
    return steps


def current(length: float, depth: float, g_along: float, g_normal: float, nu: float,
            times: np.ndarray, x_max: float, cell: float = 2e-3,
            threshold: float = 1e-3) -> Current:
    """The lubrication current released from a rectangle ``length`` x ``depth`` against the
    upstream wall, sampled at ``times`` (increasing, from t = 0), on cells of ``cell`` up to
    ``x_max``. ``g_along`` and ``g_normal`` are g sin(theta) and g cos(theta); steps at 0.4
    of the explicit limits (see ``_advance``).
    """
    if min(length, depth, nu, cell, g_along, g_normal) <= 0.0 or x_max <= length:
        raise ValueError("current: length, depth, nu, cell and both gravity components must "
                         "be positive and x_max > length")
    n = int(round(x_max / cell))
    x = (np.arange(n) + 0.5) * cell
    h = np.where(x < length, depth, 0.0)
    a_along, a_normal = g_along / (3.0 * nu), g_normal / (3.0 * nu)
    t = 0.0
    times = np.asarray(times, float)
    out = np.empty((len(times), n))
    for k, t_k in enumerate(times):
        if t_k > t:
            _advance(h, cell, a_along, a_normal, t_k - t, 0.4)
            t = t_k
        out[k] = h
    if out[-1, -1] > 0.0:
        raise ValueError(f"current: the front reached x_max = {x_max} m; give more room")
    front = np.array([_front(x, hk, cell, threshold) for hk in out])
    return Current(x, times, out, front, threshold)


def _front(x: np.ndarray, h: np.ndarray, cell: float, threshold: float) -> float:
    wet = np.flatnonzero(h > threshold)
    return float(x[wet[-1]] + cell / 2) if len(wet) else 0.0


def of_case(case: Case, times: np.ndarray, cell: float = 2e-3) -> Current:
    """The lubrication current of a case's release (its reservoir, slope, gravity and
    Newtonian viscosity). The domain reaches 1.5 flume lengths, or further if the current
    could: the release's length plus twice the similarity front at the last time (the
    along-bed pressure term only slows the front below it), so no run outgrows it."""
    if case.fluid.rheology != "newtonian":
        raise ValueError(f"lubrication: case {case.name!r} is not Newtonian")
    g_along, g_y = case.gravity_vector
    nu = case.fluid.viscosity / case.fluid.density
    length, depth = case.reservoir.length, case.reservoir.depth
    t_last = float(np.max(times, initial=0.0))
    reach = length + 2.0 * float(similarity_front(length * depth, g_along, nu,
                                                  np.array(t_last)))
    return current(length, depth, g_along, -g_y, nu, times,
                   max(1.5 * case.flume.length, reach), cell)


def _reference(case: Case, t: np.ndarray, ref: Current | None) -> Current:
    """``ref`` if it was sampled at every time of ``t``, else the case's current at ``t``."""
    if ref is not None and np.isin(t, ref.times).all():
        return ref
    return of_case(case, t)


def _rows_at(ref: Current, t: np.ndarray) -> np.ndarray:
    return np.searchsorted(ref.times, t)


def front_error(case: Case, t: np.ndarray, front: np.ndarray, t_from: float = 1.0,
                ref: Current | None = None) -> tuple[float, float, float]:
    """Relative front error of a run against the lubrication current of its case, over the
    run's samples from ``t_from`` on (the release must first have become a thin film):
    (largest |x_run / x_lub - 1|, its time, the error at the last sample). ``ref``: the
    case's current already sampled at those times (else it is solved here)."""
    t, front = np.asarray(t, float), np.asarray(front, float)
    keep = t >= t_from
    if not keep.any():
        raise ValueError(f"lubrication: no front sample after t = {t_from} s")
    ref = _reference(case, t[keep], ref)
    rel = front[keep] / ref.front[_rows_at(ref, t[keep])] - 1.0
    k = int(np.argmax(np.abs(rel)))
    return float(abs(rel[k])), float(t[keep][k]), float(rel[-1])


def depth_error(case: Case, t: np.ndarray, depth: np.ndarray, x: float, t_from: float = 1.0,
                ref: Current | None = None) -> float:
    """RMS difference of a run's depth at ``x`` from the lubrication depth there over the
    run's samples from ``t_from`` on, divided by the theory's peak there (the flume's
    ``depth.rms`` metric of compare.metrics, with the theory as the reference); ``ref`` as
    in ``front_error``."""
    t, depth = np.asarray(t, float), np.asarray(depth, float)
    keep = t >= t_from
    if not keep.any():
        raise ValueError(f"lubrication: no depth sample at x = {x} m after t = {t_from} s")
    ref = _reference(case, t[keep], ref)
    h = np.array([np.interp(x, ref.x, ref.h[k]) for k in _rows_at(ref, t[keep])])
    if h.max() <= 0.0:
        raise ValueError(f"lubrication: the current does not reach x = {x} m")
    return float(np.sqrt(np.mean((depth[keep] - h) ** 2)) / h.max())


CASES = ("current_newtonian",)  # the named cases this theory is the reference of


def errors(case: Case, series: Series, t_from: float = 1.0) -> dict[str, float | None]:
    """A run's errors against the theory: the front's largest relative error from ``t_from``
    on, its time and its value at the end; and the depth RMS at each sensor
    (``depth_rms_X1`` ...; None where the run has no depth sample or the theory's current
    has not arrived by the run's end). The theory is solved once, at all the samples' times.
    """
    tf, xf = series.get("front", "bed")
    depths = [series.get("depth", f"X{i + 1}") for i in range(len(case.sensors.x))]
    t_all = np.unique(np.concatenate([tf, *(d[0] for d in depths)]))
    t_all = t_all[t_all >= t_from]
    ref = of_case(case, t_all) if len(t_all) else None
    worst, at, last = front_error(case, tf, xf, t_from, ref)
    out: dict[str, float | None] = {"front_error_max": worst, "front_error_max_at_s": at,
                                    "front_error_end": last}
    for i, (x, (t, d)) in enumerate(zip(case.sensors.x, depths)):
        try:
            out[f"depth_rms_X{i + 1}"] = depth_error(case, t, d, x, t_from, ref)
        except ValueError:
            out[f"depth_rms_X{i + 1}"] = None
    return out
