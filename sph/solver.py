"""Time integration of a ``Scene``: the orchestration around the numba kernels.

One step is a symplectic Euler step with one evaluation of the rates, in which density, like
position, is advanced with the newest velocity (updating rho and u both from old values is
forward Euler for the acoustic waves, which grows without bound):

1. mirror ghosts of the particles near walls (``ghosts``), bin all particles in cells;
2. pass 1: d rho/dt from the current positions and velocities (which are u^{n+1} of the last
   step), velocity gradient, apparent viscosity, stress; then rho += dt_last d rho/dt, and
   every n steps the density is reset to its mean over those n steps (Laigle et al. 2007);
3. pass 2: accelerations with the new pressures; the time step from the limits that can bind;
4. u += dt a; x += dt u;
5. particles pushed back out of walls and obstacles (a guard; counted), outflow removed.

Probes are sampled at their own intervals from the state of step 1, so they cost no extra
neighbour search.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from typing import Callable

import numba
import numpy as np
from numba import njit

from .forces import continuity_and_gradient, momentum
from .ghosts import ghost_state, ghost_stress, make_ghosts
from .kernel import SUPPORT
from .neighbours import build_cells, make_grid
from .probes import Probe, Row, State
from .scene import Scene
from .timestep import LIMITS, time_step


class SimulationError(RuntimeError):
    """The run became unphysical (NaN, a particle lost); the message names step and time."""


@dataclass
class RunResult:
    """What a run returns: the probe rows, the final state and the run's accounting."""

    rows: list[Row]
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    v: np.ndarray
    rho: np.ndarray
    p: np.ndarray
    mu: np.ndarray
    t: float
    steps: int
    wall_time: float
    particle_steps: float        # sum over steps of fluid + ghost particles
    fluid_particle_steps: float
    ghosts_last: int
    limit_steps: dict[str, int]  # how many steps each time-step limit bound
    mass_initial: float
    mass_out: float
    clamped: int                 # particles pushed back out of a wall (should stay ~0)
    dt_min: float
    dt_max: float
    extra: dict = field(default_factory=dict)


@njit(cache=True)
def _clamp(x, y, u, v, length, height, upstream, downstream, top, rects):
    """Push particles that crossed a wall or entered an obstacle back out; returns the count."""
    n = 0
    for i in range(x.shape[0]):
        moved = False
        if y[i] < 0.0:
            y[i] = -y[i]
            v[i] = max(v[i], 0.0)
            moved = True
        if top and y[i] > height:
            y[i] = 2 * height - y[i]
            v[i] = min(v[i], 0.0)
            moved = True
        if upstream and x[i] < 0.0:
            x[i] = -x[i]
            u[i] = max(u[i], 0.0)
            moved = True
        if downstream and x[i] > length:
            x[i] = 2 * length - x[i]
            u[i] = min(u[i], 0.0)
            moved = True
        for k in range(rects.shape[0]):
            x0, y0, x1, y1 = rects[k, 0], rects[k, 1], rects[k, 2], rects[k, 3]
            if x0 < x[i] < x1 and y0 < y[i] < y1:
                d_up, d_down, d_top = x[i] - x0, x1 - x[i], y1 - y[i]
                if d_up <= d_down and d_up <= d_top:
                    x[i] = x0 - d_up
                    u[i] = min(u[i], 0.0)
                elif d_down <= d_top:
                    x[i] = x1 + d_down
                    u[i] = max(u[i], 0.0)
                else:
                    y[i] = y1 + d_top
                    v[i] = max(v[i], 0.0)
                moved = True
        if moved:
            n += 1
    return n


@njit(cache=True)
def _near_flags(ax, rects, reach):
    """1 where an anchor lies within ``reach`` of an obstacle rectangle."""
    out = np.zeros(ax.shape[0], dtype=np.int8)
    for i in range(ax.shape[0]):
        for k in range(rects.shape[0]):
            if (rects[k, 0] - reach < ax[i, 0] < rects[k, 2] + reach
                    and ax[i, 1] < rects[k, 3] + reach):
                out[i] = 1
    return out


class Solver:
    """Advance a scene in time, sampling probes; see the module docstring."""

    def __init__(self, scene: Scene, probes: list[Probe], threads: int = 0):
        self.scene = scene
        self.probes = probes
        num = scene.numerics
        self.h = num.h
        self.support = SUPPORT * self.h
        self.walls = scene.domain.arrays()
        self.rects = self.walls["obstacles"]
        self.viscous = not scene.rheology.is_inviscid
        self.laplacian = self.viscous and num.viscous_operator == "laplacian"
        self.rheo = scene.rheology.as_array()
        if threads:
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        self.x, self.y = scene.x.astype(float).copy(), scene.y.astype(float).copy()
        self.u, self.v = scene.u.astype(float).copy(), scene.v.astype(float).copy()
        self.rho, self.m = scene.rho.astype(float).copy(), scene.mass.astype(float).copy()
        self.rho_acc = np.zeros_like(self.rho)
        self.t = 0.0
        self.steps = 0
        self._dt_last = 0.0
        self._since_smooth = 0

    # ------------------------------------------------------------------ one evaluation
    def _neighbourhood(self):
        """Ghosts, combined arrays, cells and obstacle flags for the current fluid state."""
        sc, num = self.scene, self.scene.numerics
        nf = len(self.x)
        gh = make_ghosts(self.x, self.y, nf, self.walls, self.support)
        n = nf + len(gh)
        X, Y, U, V, R, P, M = (np.empty(n) for _ in range(7))
        X[:nf], Y[:nf], U[:nf], V[:nf], R[:nf], M[:nf] = (self.x, self.y, self.u, self.v,
                                                           self.rho, self.m)
        c2 = num.sound_speed ** 2
        P[:nf] = num.background_pressure + c2 * (self.rho - sc.density)
        gx, gy = sc.body_force
        ghost_state(gh, nf, X, Y, U, V, R, P, M, gx, gy, sc.density, num.background_pressure, c2)
        period = sc.domain.length if sc.domain.periodic else 0.0
        grid = make_grid(X, Y, self.support, period).as_array()
        cell_of, start, order = build_cells(X, Y, n, grid)
        if len(self.rects):
            anchor = np.empty((n, 2))
            anchor[:nf, 0], anchor[:nf, 1] = self.x, self.y
            anchor[nf:] = gh[:, 7:9]
            near = _near_flags(anchor, self.rects, self.support)
        else:
            anchor, near = np.zeros((n, 2)), np.zeros(n, dtype=np.int8)
        return gh, (X, Y, U, V, R, P, M), grid, (cell_of, start, order), anchor, near

    def step(self, dt_cap: float) -> tuple[float, str, State]:
        sc, num = self.scene, self.scene.numerics
        nf = len(self.x)
        gh, (X, Y, U, V, R, P, M), grid, (cell_of, start, order), anchor, near = \
            self._neighbourhood()
        n = len(X)
        drho, mu = np.empty(nf), np.zeros(nf)
        grad = np.empty((nf, 4))
        txx, txy, tyy = np.zeros(n), np.zeros(n), np.zeros(n)
        mu_big = continuity_and_gradient(nf, X, Y, U, V, R, M, self.h, grid, cell_of, start,
                                         order, near, anchor, self.rects, self.rheo, drho, grad,
                                         mu, txx, txy, tyy)
        if self._dt_last > 0.0:
            self._update_density(drho)
            R[:nf] = self.rho
            c2 = num.sound_speed ** 2
            P[:nf] = num.background_pressure + c2 * (self.rho - sc.density)
            ghost_state(gh, nf, X, Y, U, V, R, P, M, sc.body_force[0], sc.body_force[1],
                        sc.density, num.background_pressure, c2)
        if self.viscous:
            ghost_stress(gh, nf, grad, mu, txx, txy, tyy)
        mu_all = np.empty(n)
        mu_all[:nf] = mu
        mu_all[nf:] = mu[gh[:, 2].astype(np.int64)]
        dudt, dvdt = np.empty(nf), np.empty(nf)
        gx, gy = sc.body_force
        momentum(nf, X, Y, U, V, R, P, M, txx, txy, tyy, self.h, num.sound_speed, num.alpha,
                 (num.eta_factor * self.h) ** 2, gx, gy, grid, cell_of, start, order, near,
                 anchor, self.rects, self.viscous, self.laplacian, mu_all, dudt, dvdt)
        state = State(self.t, nf, X, Y, U, V, R, P, M, self.h, num.dx, grid, start, order)
        self._mu = mu
        speed = math.sqrt(float(np.max(self.u ** 2 + self.v ** 2))) if nf else 0.0
        accel = math.sqrt(float(np.max(dudt ** 2 + dvdt ** 2))) if nf else 0.0
        dt, limit = time_step(self.h, num.sound_speed, speed, accel, mu_big,
                              float(self.rho.min()) if nf else sc.density, num.cfl,
                              num.force_factor, num.viscous_factor, self.viscous)
        if dt_cap < dt:
            dt, limit = dt_cap, limit
        self._pending = (dudt, dvdt)
        self.ghosts_last = len(gh)
        self.n_all = n
        return dt, limit, state

    def _update_density(self, drho: np.ndarray) -> None:
        """rho += dt_last d rho/dt, then the periodic reset to the running mean."""
        self.rho += self._dt_last * drho
        k = self.scene.numerics.smoothing_interval
        if k > 1:
            self.rho_acc += self.rho
            self._since_smooth += 1
            if self._since_smooth == k:
                self.rho[:] = self.rho_acc / k
                self.rho_acc[:] = 0.0
                self._since_smooth = 0

    def advance(self, dt: float) -> int:
        """Apply the rates of the last ``step`` over dt; returns the number of clamps."""
        sc, num = self.scene, self.scene.numerics
        dudt, dvdt = self._pending
        self.u += dt * dudt
        self.v += dt * dvdt
        self.x += dt * self.u
        self.y += dt * self.v
        self.steps += 1
        self.t += dt
        self._dt_last = dt
        d = sc.domain
        clamped = _clamp(self.x, self.y, self.u, self.v, d.length, d.height, d.upstream_wall,
                         d.downstream_wall, d.top_wall, self.rects)
        if d.periodic:
            self.x %= d.length
        if d.outflow:
            keep = self.x <= d.length
            if not keep.all():
                self.mass_out += float(self.m[~keep].sum())
                for name in ("x", "y", "u", "v", "rho", "m", "rho_acc"):
                    setattr(self, name, getattr(self, name)[keep])
        return clamped

    # ------------------------------------------------------------------ the run
    def run(self, progress: Callable[[float, float, int, float, str], None] | None = None,
            snapshot: Callable[["Solver", State], None] | None = None,
            snapshot_interval: float = 0.0) -> RunResult:
        sc = self.scene
        rows: list[Row] = []
        next_probe = [0.0 for _ in self.probes]
        next_snap = 0.0 if snapshot_interval > 0 else math.inf
        limit_steps = {k: 0 for k in LIMITS}
        self.mass_out = 0.0
        mass0 = float(self.m.sum())
        ps = fps = 0.0
        clamped = 0
        dt_min, dt_max = math.inf, 0.0
        t0 = time.perf_counter()
        last_report = t0
        eps = 1e-12
        while True:
            finishing = self.t >= sc.t_end - eps
            cap = sc.t_end - self.t if not finishing else math.inf
            dt, limit, state = self.step(max(cap, eps))
            for i, pr in enumerate(self.probes):
                if self.t >= next_probe[i] - eps or finishing:
                    rows.extend(pr.sample(state))
                    next_probe[i] = (math.floor(self.t / pr.interval + eps) + 1) * pr.interval
            if snapshot is not None and (self.t >= next_snap - eps or finishing):
                snapshot(self, state)
                next_snap = (math.floor(self.t / snapshot_interval + eps) + 1) * snapshot_interval
            if finishing:
                break
            if self.steps % 50 == 0 and not np.isfinite(state.p[: state.nf]).all():
                raise SimulationError(f"non-finite pressure at step {self.steps}, "
                                      f"t = {self.t:.6g} s")
            clamped += self.advance(dt)
            limit_steps[limit] += 1
            dt_min, dt_max = min(dt_min, dt), max(dt_max, dt)
            ps += self.n_all
            fps += state.nf
            now = time.perf_counter()
            if progress is not None and now - last_report > 2.0:
                progress(self.t, sc.t_end, self.steps, dt, limit)
                last_report = now
        if not (np.isfinite(self.x).all() and np.isfinite(self.u).all()):
            raise SimulationError(f"non-finite state at the end, step {self.steps}")
        p = sc.numerics.background_pressure + sc.numerics.sound_speed ** 2 * (
            self.rho - sc.density)
        return RunResult(rows, self.x, self.y, self.u, self.v, self.rho, p, self._mu, self.t,
                         self.steps, time.perf_counter() - t0, ps, fps, self.ghosts_last,
                         limit_steps, mass0, self.mass_out, clamped, dt_min, dt_max)


def run(scene: Scene, probes: list[Probe], threads: int = 0, progress: bool = False,
        snapshot: Callable[[Solver, State], None] | None = None,
        snapshot_interval: float = 0.0) -> RunResult:
    """Run ``scene`` to its end time; ``progress`` prints simulated time and ETA to stderr."""
    solver = Solver(scene, probes, threads)
    t_start = time.perf_counter()

    def report(t: float, t_end: float, steps: int, dt: float, limit: str) -> None:
        el = time.perf_counter() - t_start
        eta = el * (t_end - t) / t if t > 0 else math.nan
        print(f"\rsph {scene.name}: t = {t:.4f}/{t_end:g} s  step {steps}  dt {dt:.2e} s "
              f"({limit})  ETA {eta:6.0f} s", end="", file=sys.stderr, flush=True)

    result = solver.run(report if progress else None, snapshot, snapshot_interval)
    if progress:
        print(file=sys.stderr)
    return result
