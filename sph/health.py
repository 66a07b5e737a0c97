"""Blow-up detection: criteria that stop a run whose state has become unphysical.

``Monitor.check`` runs after every call of the compiled step loop (``Solver.advance_to``) and
raises :class:`BlowUp` (a ``SimulationError``) with one line naming the step, the time, the
criterion and a particle (index in the solver's arrays at that moment, and position). The
criteria, in the order they are tested:

``non-finite``
    A NaN or infinite position, velocity or density (the particle named is the first one); the
    compiled loop also stops on a non-finite acceleration, which leaves the state finite: the
    particle named is then the one furthest from the reference density.
``density``
    |rho / rho0 - 1| > delta, delta = min(max(K M^2, K' M, floor), cap), M = U / c. A weakly
    compressible flow at Mach number M keeps its relative density change at the Bernoulli
    value M^2 / 2 plus the hydrostatic g H / c^2 (<= M^2 / 2 with U as below); the acoustic
    transient of an impact (water hammer, dp = rho c U) reaches M, a factor 1/M above M^2.
    Measured on the flume (dx = 1 cm, c = 20 m/s, M = 0.21, 1 s through the impact): the
    largest |rho/rho0 - 1| of any particle is 0.45 = 10 M^2 = 2.2 M. Whichever of the two
    scalings holds as c changes, K = 20 and K' = 4 leave a factor of about 2 over that; the
    floor (0.05) covers scenes at rest with a large c; the cap (0.9) applies when K M^2 passes
    1 (c = 10 m/s on the flume): a particle at 1.9 or 0.1 rho0 is beyond any weakly
    compressible regime, and without the cap rho <= 0 could pass.
    U = sqrt(2 dPhi) is the speed of a free fall from the highest initial particle to the
    lowest point of the domain (Phi = -g.r; 4.2 m/s on the slope20 flume): a scale fixed by
    the scene, so that a blow-up cannot widen its own band as one on the running maximum
    speed would.
``wall``
    A particle still outside the walls or inside an obstacle after the guard
    (``guard.clamp``) pushed it back: the guard could not restore it.
``guard``
    The guard finding particles deeper than 0.1 h inside a wall (``guard.clamp``; a
    particle merely touching the bed, pressed onto it in a thin layer, is contact, not a
    crossing: the split-ghost flume at dx = 1 cm makes up to 1 % contacts per step in its
    thin tail after 2 s) on more than ``guard_rate`` (1e-2) of the fluid particle-steps over
    the last ``guard_window`` (100) steps, with at least ``guard_events`` (10) events. Healthy runs
    do use the guard: the flume at dx = 1 cm, c = 20 m/s pushed 1500 particles back in 1 s
    (1.5e-4 of its particle-steps), 7.4e-4 over its worst 100-step window; the threshold is 13
    times that worst window. A wall that lets one particle in a hundred through at every step
    no longer holds. (The guard does not say which particle it pushed: the one named is the
    fluid particle nearest a solid.)
``time step``
    The smallest time step so far below ``dt_floor`` (0.05) times the first one: the acoustic
    limit only does that if a particle moves at 19 c, the force limit if an acceleration is
    400 times the one that equals it to the acoustic limit (c^2 / h, 3400 g at c = 20 m/s,
    h = 1.2 cm). The healthy flume run above stays within a factor 0.84 of its first step.
    The fastest particle is named.
``energy``
    Mechanical energy growing without a source: E = kinetic + potential (-m g.r) + elastic
    (the equation of state's internal energy, int p / rho^2 d rho, so that the release of the
    initial hydrostatic compression is not taken for a source), plus the energy the outflow
    carried away. Gravity is accounted in the potential; everything else (viscosity, artificial
    viscosity, no-slip walls, the guard) dissipates, so E must not rise above its running
    minimum by more than ``energy_tol`` (5 %) of the energy gravity can give the initial mass,
    M U^2 / 2. The healthy flume run above: 1.3e-4; but a healthy run may make a transient
    burst: at c = 150 m/s without smoothing (dx = 1.5 cm) a particle flung at 7 m/s off the
    bed at t = 0.21 s raised E by 1.0 % for 3 ms, then E fell below its minimum again. Runs
    that diverge pass 5 % within milliseconds (c = 150 m/s, n = 20: 0.2, 0.8, 4.4, 25 % at
    5 ms intervals) or tens of them (c = 35 m/s, n = 20, dx = 2 cm: 0.9 to 3.6 % in 25 ms).
    A particle at 100 m/s among the 1350 of the flume at dx = 1 cm is 40 %. The excess must
    hold for ``energy_hold`` (0.05 s) of checks in a row, or pass ``energy_hard`` (20 %) at
    once: growth, not a burst (the runs above pass 20 % within a few ms more). Left out in
    periodic domains, where a body force along the
    period does work that positions wrapped into the period cannot account for. The fastest
    particle is named.

Everything is per unit width (2D). The thresholds are fields of :class:`Limits`.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from . import stepper as st
from .solver import SimulationError


@dataclass(frozen=True)
class Limits:
    """Thresholds of the criteria (see the module docstring for why each value)."""

    density_factor: float = 20.0   # K in delta = min(max(K M^2, K' M, floor), cap)
    density_factor_linear: float = 4.0  # K'
    density_floor: float = 0.05
    density_cap: float = 0.9
    guard_rate: float = 1e-2       # guard events per fluid particle-step
    guard_window: int = 100        # steps the rate is taken over
    guard_events: int = 10         # fewer events than this never fail
    dt_floor: float = 0.05         # of the first time step
    energy_tol: float = 0.05       # of M U^2 / 2 ...
    energy_hold: float = 0.05      # s: ... held that long (a transient burst relaxes) ...
    energy_hard: float = 0.2       # ... or at once above this


@dataclass
class Failure:
    """What stopped a run; ``message()`` is the one line users see."""

    step: int
    t: float
    criterion: str
    detail: str
    particle: int | None = None
    x: float = math.nan
    y: float = math.nan

    def message(self) -> str:
        who = (f"; particle {self.particle} at (x, y) = ({self.x:.4g}, {self.y:.4g}) m"
               if self.particle is not None else "")
        return (f"blow-up at step {self.step}, t = {self.t:.6g} s: {self.criterion}: "
                f"{self.detail}{who}")

    def as_dict(self) -> dict:
        return {"step": self.step, "t": self.t, "criterion": self.criterion,
                "detail": self.detail, "particle": self.particle, "x": self.x, "y": self.y,
                "message": self.message()}


class BlowUp(SimulationError):
    """A ``SimulationError`` carrying its :class:`Failure`."""

    def __init__(self, failure: Failure):
        super().__init__(failure.message())
        self.failure = failure

    def __reduce__(self):  # pickles across processes (dask workers) with its failure
        return (BlowUp, (self.failure,))


# --------------------------------------------------------------------------- array kernels
NONFINITE, RHO_MIN, RHO_MAX, OUTSIDE, FASTEST, NEAREST = range(6)
KINETIC, POTENTIAL, ELASTIC, SPEED2, WALL_DIST, PAST = range(6)


@njit(cache=True)
def elastic_energy(rho, rho0, c, p0):
    """Internal energy per mass of the linear equation of state p = p0 + c^2 (rho - rho0):
    e = int_rho0^rho p / r^2 dr = p0 (1/rho0 - 1/rho) + c^2 (ln(rho/rho0) + rho0/rho - 1)."""
    return p0 * (1.0 / rho0 - 1.0 / rho) + c * c * (math.log(rho / rho0) + rho0 / rho - 1.0)


@njit(cache=True)
def scan(x, y, u, v, rho, m, gx, gy, rho0, c, p0, bounds, rects, past):
    """One pass over the fluid particles.

    Parameters
    ----------
    bounds : (5,) float
        x_lo, x_hi, y_hi of the walls (+-inf where there is none) and 1.0 / 0.0: whether
        particles beyond x_hi are past an outflow (not outside: about to be removed).
    rects : (no, 4) float
        Obstacles x0, y0, x1, y1.
    past : float
        x beyond which particles leave through the outflow (inf without one).

    Returns
    -------
    idx : (6,) int
        First non-finite particle, lowest and highest density, first particle outside the
        walls or inside an obstacle, fastest, nearest a solid (-1: none).
    val : (6,) float
        Kinetic, potential and elastic energy of the particles not past the outflow, the
        largest speed squared, the smallest distance to a solid, the total energy of the
        particles past the outflow.
    """
    idx = np.full(6, -1, dtype=np.int64)
    val = np.zeros(6)
    rmin, rmax, s2max, dmin = math.inf, -math.inf, -1.0, math.inf
    for i in range(x.shape[0]):
        xi, yi, ui, vi, ri = x[i], y[i], u[i], v[i], rho[i]
        if not (math.isfinite(xi) and math.isfinite(yi) and math.isfinite(ui)
                and math.isfinite(vi) and math.isfinite(ri)):
            if idx[NONFINITE] < 0:
                idx[NONFINITE] = i
            continue
        if ri < rmin:
            rmin, idx[RHO_MIN] = ri, i
        if ri > rmax:
            rmax, idx[RHO_MAX] = ri, i
        s2 = ui * ui + vi * vi
        if s2 > s2max:
            s2max, idx[FASTEST] = s2, i
        e_el = m[i] * elastic_energy(ri, rho0, c, p0) if ri > 0.0 else 0.0
        if xi > past:  # removed after this check: its energy is carried out
            val[PAST] += 0.5 * m[i] * s2 - m[i] * (gx * xi + gy * yi) + e_el
            continue
        val[KINETIC] += 0.5 * m[i] * s2
        val[POTENTIAL] -= m[i] * (gx * xi + gy * yi)
        val[ELASTIC] += e_el
        d = min(yi, xi - bounds[0], bounds[1] - xi, bounds[2] - yi)
        out = d < 0.0
        for k in range(rects.shape[0]):
            x0, y0, x1, y1 = rects[k, 0], rects[k, 1], rects[k, 2], rects[k, 3]
            if x0 < xi < x1 and y0 < yi < y1:
                out = True
            # distance to the rectangle (0 inside)
            ddx = max(x0 - xi, 0.0, xi - x1)
            ddy = max(y0 - yi, 0.0, yi - y1)
            d = min(d, math.sqrt(ddx * ddx + ddy * ddy))
        if out and idx[OUTSIDE] < 0:
            idx[OUTSIDE] = i
        if d < dmin:
            dmin, idx[NEAREST] = d, i
    val[SPEED2] = max(s2max, 0.0)
    val[WALL_DIST] = dmin
    return idx, val


# --------------------------------------------------------------------------- pure criteria
def mach_scale(x: np.ndarray, y: np.ndarray, g: tuple[float, float], length: float,
               height: float) -> float:
    """U = sqrt(2 dPhi): free fall from the highest initial particle (Phi = -g.r) to the
    lowest corner of the box [0, length] x [0, height] (m/s)."""
    gx, gy = g
    phi_top = float(np.max(-(gx * x + gy * y))) if len(x) else 0.0
    phi_low = min(-(gx * cx + gy * cy) for cx in (0.0, length) for cy in (0.0, height))
    return math.sqrt(2.0 * max(phi_top - phi_low, 0.0))


def density_band(mach: float, limits: Limits) -> float:
    """delta = min(max(K M^2, K' M, floor), cap): the |rho/rho0 - 1| not to pass."""
    return min(max(limits.density_factor * mach * mach, limits.density_factor_linear * mach,
                   limits.density_floor), limits.density_cap)


def guard_rate(history: deque, steps: int, fsteps: float, clamps: int, window: int
               ) -> tuple[float, int, int]:
    """Guard events per fluid particle-step over the last ``window`` steps (or since the
    start); ``history`` holds (steps, fluid particle-steps, clamps) of earlier checks and is
    pruned in place. Returns (rate, events, steps spanned)."""
    while len(history) > 1 and steps - history[1][0] >= window:
        history.popleft()  # the oldest kept entry is the last one at least ``window`` back
    s0, f0, c0 = history[0] if history else (steps, fsteps, clamps)
    history.append((steps, fsteps, clamps))
    events, span = clamps - c0, steps - s0
    return (events / (fsteps - f0) if fsteps > f0 else 0.0), events, span


@dataclass
class Monitor:
    """The criteria of the module docstring applied to a running ``Solver``.

    Built from the scene at t = 0 (the reference energy and the Mach scale); its state (the
    first time step, the running energy minimum, the guard history, the energy carried out)
    lives here and is pickled with the solver in checkpoints.
    """

    rho0: float
    c: float
    p0: float
    g: tuple[float, float]
    bounds: np.ndarray
    rects: np.ndarray
    past: float
    periodic: bool
    u_ref: float
    mach: float
    band: float
    energy_scale: float
    energy_min: float
    limits: Limits = field(default_factory=Limits)
    dt0: float = 0.0
    energy_out: float = 0.0
    energy_since: float = -1.0     # time the rise first passed energy_tol (-1: below it)
    history: deque = field(default_factory=lambda: deque([(0, 0.0, 0)]))

    @classmethod
    def for_scene(cls, scene, limits: Limits | None = None) -> "Monitor":
        lim = limits or Limits()
        d, num = scene.domain, scene.numerics
        inf = math.inf
        bounds = np.array([0.0 if d.upstream_wall else -inf,
                           d.length if d.downstream_wall else inf,
                           d.height if d.top_wall else inf])
        past = d.length if d.outflow else inf
        rects = d.arrays()["obstacles"]
        u_ref = mach_scale(scene.x, scene.y, scene.body_force, d.length, d.height)
        mach = u_ref / num.sound_speed
        mass = float(np.sum(scene.mass))
        mon = cls(scene.density, num.sound_speed, num.background_pressure,
                  tuple(scene.body_force), bounds, rects, past, d.periodic, u_ref, mach,
                  density_band(mach, lim), 0.5 * mass * u_ref * u_ref, 0.0, lim)
        _, val = mon.scan(scene.x.astype(float), scene.y.astype(float), scene.u.astype(float),
                          scene.v.astype(float), scene.rho.astype(float),
                          scene.mass.astype(float))
        mon.energy_min = float(val[KINETIC] + val[POTENTIAL] + val[ELASTIC])
        return mon

    def scan(self, x, y, u, v, rho, m):
        return scan(x, y, u, v, rho, m, self.g[0], self.g[1], self.rho0, self.c, self.p0,
                    self.bounds, self.rects, self.past)

    def check(self, solver, reason: int) -> None:
        """Raise :class:`BlowUp` if a criterion fails after ``run_steps`` returned ``reason``
        (called before particles past the outflow are removed)."""
        s = solver
        idx, val = self.scan(s.x, s.y, s.u, s.v, s.rho, s.m)
        f = self.failure(s, reason, idx, val)
        if f is not None:
            raise BlowUp(f)

    def failure(self, s, reason: int, idx: np.ndarray, val: np.ndarray) -> Failure | None:
        """The first failed criterion (``None``: healthy), given a ``scan`` of the state."""
        lim = self.limits
        step, t = s.steps, s.t

        def fail(criterion: str, detail: str, i: int) -> Failure:
            if i < 0:
                return Failure(step, t, criterion, detail)
            return Failure(step, t, criterion, detail, int(i), float(s.x[i]), float(s.y[i]))

        if idx[NONFINITE] >= 0:
            i = idx[NONFINITE]
            return fail("non-finite", f"u = ({s.u[i]:.3g}, {s.v[i]:.3g}) m/s, "
                        f"rho = {s.rho[i]:.4g} kg/m3", i)
        dev_hi = s.rho[idx[RHO_MAX]] / self.rho0 - 1.0 if idx[RHO_MAX] >= 0 else 0.0
        dev_lo = 1.0 - s.rho[idx[RHO_MIN]] / self.rho0 if idx[RHO_MIN] >= 0 else 0.0
        worst = idx[RHO_MAX] if dev_hi >= dev_lo else idx[RHO_MIN]
        if reason == st.NOT_FINITE:
            return fail("non-finite", "acceleration (the state is finite; particle furthest "
                        f"from rho0: rho/rho0 - 1 = {max(dev_hi, -dev_lo, key=abs):+.3g})",
                        worst)
        if max(dev_hi, dev_lo) > self.band:
            dev = dev_hi if dev_hi >= dev_lo else -dev_lo
            return fail("density", f"rho/rho0 - 1 = {dev:+.4g} outside +-{self.band:.4g} "
                        f"(M = {self.mach:.3g} at c = {self.c:g} m/s)", worst)
        if idx[OUTSIDE] >= 0:
            return fail("wall", "outside the walls or inside an obstacle after the guard",
                        idx[OUTSIDE])
        rate, events, span = guard_rate(self.history, step, float(s.acc[st.FSTEPS]),
                                        int(s.cnt[st.DEEP]), lim.guard_window)
        if events >= lim.guard_events and rate > lim.guard_rate:
            return fail("guard", f"{events} particles pushed back out of walls in the last "
                        f"{span} steps ({rate:.2g} of particle-steps > {lim.guard_rate:g}; "
                        "particle nearest a solid)", idx[NEAREST])
        dt_min = float(s.acc[st.DTMIN])
        if self.dt0 <= 0.0 and math.isfinite(dt_min):
            self.dt0 = dt_min  # the first check: the smallest of the first steps
        elif self.dt0 > 0.0 and dt_min < lim.dt_floor * self.dt0:
            return fail("time step", f"dt = {dt_min:.3g} s < {lim.dt_floor:g} x the first "
                        f"({self.dt0:.3g} s); fastest particle, |u| = "
                        f"{math.sqrt(val[SPEED2]):.3g} m/s", idx[FASTEST])
        if not self.periodic:
            e = float(val[KINETIC] + val[POTENTIAL] + val[ELASTIC] + val[PAST]) \
                + self.energy_out
            rise = e - self.energy_min
            above = rise > lim.energy_tol * self.energy_scale
            if above and self.energy_since < 0.0:
                self.energy_since = s.t
            if not above:
                self.energy_since = -1.0
            if above and (s.t - self.energy_since >= lim.energy_hold
                          or rise > lim.energy_hard * self.energy_scale):
                return fail("energy", f"mechanical energy {rise / self.energy_scale:.3g} "
                            f"M U^2/2 above its running minimum (> {lim.energy_tol:g}, U = "
                            f"{self.u_ref:.3g} m/s); fastest particle, |u| = "
                            f"{math.sqrt(val[SPEED2]):.3g} m/s", idx[FASTEST])
            self.energy_min = min(self.energy_min, e)
            self.energy_out += float(val[PAST])  # removed by the solver after this check
        return None
