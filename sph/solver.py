"""Time integration of a ``Scene``: the Python orchestration around the compiled step loop.

The steps themselves run in ``stepper.run_steps`` (see there for the scheme). This layer
chooses when to stop the loop (at probe and snapshot times, to report progress, to remove
particles that left through the outflow), samples the probes and keeps the accounting.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from typing import Callable

import numba
import numpy as np

from . import scheme as sw
from . import stepper as st
from .probes import Probe, Row, State, WindowProbe
from .scene import Scene

CHUNK = 2000  # steps per compiled call between progress checks


def _interrupt_behind(e: BaseException) -> KeyboardInterrupt | None:
    """The KeyboardInterrupt that ``e`` was raised from, directly or through other exceptions."""
    seen: set[int] = set()
    cause: BaseException | None = e
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, KeyboardInterrupt):
            return cause
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return None


def _call(kernel: Callable, *args):
    """Call a compiled kernel. A Python signal handler that raises (SIGTERM made a
    KeyboardInterrupt by ``compare``, or Ctrl-C) can run while the kernel's returned arrays are
    boxed, after its steps are done (boxing calls numba's ``_numba_unpickle``, Python code):
    CPython then raises a SystemError caused by the interrupt, or by one SystemError per
    boxing call still running, the first of them caused by it. It is the interrupt that the
    caller handles, so it is raised as such."""
    try:
        return kernel(*args)
    except SystemError as e:
        interrupt = _interrupt_behind(e)
        if interrupt is not None:
            raise interrupt from None
        raise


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
    ids: np.ndarray | None = None  # each particle's index in the scene (the loop reorders them)


class Solver:
    """Advance a scene in time, sampling probes; see the module docstring."""

    def __init__(self, scene: Scene, probes: list[Probe], threads: int = 0,
                 general: bool = False):
        self.scene = scene
        self.probes = probes
        num, d = scene.numerics, scene.domain
        self.h = num.h
        walls = d.arrays()
        self.walls = (walls["segments"], walls["concave"], walls["convex"], walls["obstacles"])
        self.rheo = scene.rheology.as_array()
        viscous = not scene.rheology.is_inviscid
        self.prm = np.array([num.h, num.sound_speed, scene.density, num.background_pressure,
                             num.alpha, (num.eta_factor * num.h) ** 2, scene.body_force[0],
                             scene.body_force[1], num.cfl, num.force_factor, num.viscous_factor,
                             d.length, d.height, d.length if d.periodic else 0.0,
                             float(num.smoothing_interval), num.density_diffusion,
                             num.neighbour_skin])
        self.flg = np.array([d.upstream_wall, d.downstream_wall, d.top_wall, d.outflow,
                             num.reorder], dtype=np.int64)
        # the obstacle-window probe is sampled inside the step loop (it is due every few steps)
        self.window = next((p for p in probes if isinstance(p, WindowProbe)), None)
        self.win = self.window.spec(num.dx) if self.window else np.zeros(7)
        self.wbuf = np.zeros((st.WINDOW_ROWS if self.window else 1, 5))
        self.scheme = sw.switches(
            viscous=viscous, stress=num.viscous_operator == "stress",
            implicit=scene.viscous_scheme == "implicit",
            variable_mu=not scene.rheology.is_newtonian, obstacles=len(d.obstacles) > 0,
            diffusion=num.density_diffusion > 0.0, window=self.window is not None,
            split=num.ghost_velocity == "split")
        if general:
            self.scheme |= sw.GENERAL
        if threads:
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        self.x, self.y = scene.x.astype(float).copy(), scene.y.astype(float).copy()
        self.u, self.v = scene.u.astype(float).copy(), scene.v.astype(float).copy()
        self.rho, self.m = scene.rho.astype(float).copy(), scene.mass.astype(float).copy()
        self.rho_acc = np.zeros_like(self.rho)
        # each particle's index in the scene: the step loop reorders the particles
        self.ids = np.arange(len(self.x), dtype=np.int64)
        self.work = self._work_arrays()
        self.lists = st.list_state(len(self.x))  # kept across calls and in checkpoints
        self.rows: list[Row] = []
        self.cnt = np.zeros(st.N_COUNTERS, dtype=np.int64)
        self.acc = np.array([0.0, 0.0, 0.0, 0.0, math.inf, 0.0, 0.0])
        self.mass_out = 0.0
        self.ghosts_last = 0
        self.mu = np.zeros_like(self.x)
        from .health import Monitor  # here: health imports SimulationError from this module
        self.health: Monitor | None = Monitor.for_scene(scene)  # None: no blow-up checks

    def __getstate__(self) -> dict:
        """Checkpoints leave out the work arrays (rewritten by every step before use) and the
        compiled entry points (loaded again on resume)."""
        state = dict(self.__dict__)
        state["work"] = None
        state["kernels"] = None
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        if "ids" not in state:  # a checkpoint from before the particles could be reordered
            self.ids = np.arange(len(self.x), dtype=np.int64)
            self.flg = np.append(self.flg, 0)
        self.work = self._work_arrays()
        if self.lists[4].ndim != 1:  # a checkpoint from before the packed candidate list
            fresh = st.list_state(len(self.x))
            self.lists = (*fresh[:6], *self.lists[6:])  # built again at the next step

    def _work_arrays(self) -> tuple:
        """The step loop's work arrays for the current number of particles."""
        return st.work_arrays(len(self.x))

    @property
    def t(self) -> float:
        return float(self.acc[st.T])

    @property
    def steps(self) -> int:
        return int(self.cnt[st.STEPS])

    def _arrays(self) -> tuple:
        return (self.x, self.y, self.u, self.v, self.rho, self.m, self.rho_acc)

    def _step_args(self, t_stop: float, max_steps: int) -> tuple:
        return (*self._arrays(), self.prm, self.flg, self.rheo, *self.walls, self.cnt,
                self.acc, float(t_stop), float(self.scene.t_end), int(max_steps), self.work,
                self.lists, self.win, self.wbuf, self.ids)

    def _state_args(self) -> tuple:
        return (*self._arrays(), self.prm, self.rheo, *self.walls, self.cnt, self.acc,
                self.work, self.scheme)

    def load_kernels(self) -> float:
        """Load the scene's compiled step loop and probe-state kernel from numba's cache (or
        compile them) now, once per solver; returns the seconds it took.

        ``run`` calls it before its clock starts, so a run's wall time is its stepping and
        probes, like the solve time other codes report: loading takes about 0.08 s in each
        process, a compile a minute or two (reported apart, as ``kernel_load_s``). The entry
        points are kept: asking the dispatcher again costs about 1 ms per call (typing 23
        arguments), and the argument types never change during a run.
        """
        t0 = time.perf_counter()
        # the state arrays are the ones a caller may replace: a new type means new kernels
        key = tuple((a.dtype, a.ndim, a.flags.c_contiguous) for a in self._arrays())
        if getattr(self, "kernels", None) is None or self.kernels[2] != key:
            self.kernels = (sw.compiled_for(st.run_steps, self._step_args(0.0, 0), self.scheme),
                            sw.compiled_for(st.state_now, self._state_args()), key)
        return time.perf_counter() - t0

    def state(self) -> State:
        """The current state with ghosts and cells, for probes (applies the pending density
        update, which the next step then skips)."""
        self.load_kernels()
        out = _call(self.kernels[1], *self._state_args())
        X, Y, U, V, R, P, M, grid, start, order = out[:10]
        self.mu = out[10][: len(self.x)].copy() if len(out[10]) else np.zeros(len(self.x))
        return State(self.t, len(self.x), X, Y, U, V, R, P, M, self.h, self.scene.numerics.dx,
                     grid, start, order)

    def advance_to(self, t_stop: float, max_steps: int = CHUNK) -> None:
        """Step until ``t_stop`` (or ``max_steps``), removing particles past the outflow; the
        run ends at the scene's ``t_end``, so a later ``t_stop`` stops there."""
        self.load_kernels()
        t_stop = min(t_stop, self.scene.t_end)  # the step loop never passes t_end
        while self.t < t_stop and max_steps > 0:
            before = self.steps
            try:
                reason, ng, *rebuilt = _call(self.kernels[0],
                                             *self._step_args(t_stop, max_steps), self.scheme)
            except KeyboardInterrupt:
                self._forget_list()  # a list the call built may be lost with its results
                raise
            self.lists = (*rebuilt, *self.lists[6:])
            self._drain_window()
            max_steps -= self.steps - before
            if self.steps > before:  # a call that only drained the window built no ghosts
                self.ghosts_last = ng
            if getattr(self, "health", None) is not None:  # raises health.BlowUp
                self.health.check(self, reason)
            if reason == st.NOT_FINITE:
                raise SimulationError(f"non-finite velocity or acceleration at step "
                                      f"{self.steps}, t = {self.t:.6g} s")
            if reason == st.OUTFLOW_CROSSED:
                self._remove(self.x > self.scene.domain.length)

    def _drain_window(self) -> None:
        """Rows of the window samples taken inside the step loop."""
        k = int(self.win[st.W_COUNT])
        if k:
            self.rows.extend(self.window.ingest(self.wbuf[:k]))
            self.win[st.W_COUNT] = 0

    def _remove(self, gone: np.ndarray) -> None:
        self.mass_out += float(self.m[gone].sum())
        self._take(~gone)
        self._forget_list()

    def _take(self, index: np.ndarray) -> None:
        """Keep (a mask) or rearrange (a permutation) every per-particle array alike, the
        implicit solve's last corrections included."""
        for name in ("x", "y", "u", "v", "rho", "m", "rho_acc", "ids"):
            setattr(self, name, getattr(self, name)[index])
        du, dv = self.lists[6:]
        self.lists = (*self.lists[:6], du[:, index], dv[:, index])

    def _forget_list(self) -> None:
        """Make the next step build the Verlet list (empty reference positions)."""
        pool, slot, _, _, cand, cand_off, du, dv = self.lists
        self.lists = (pool, slot, np.empty(0), np.empty(0), cand, cand_off, du, dv)

    # ------------------------------------------------------------------ the run
    def run(self, progress: Callable[[float, float, int, float, str], None] | None = None,
            snapshot: Callable[["Solver", State], None] | None = None,
            snapshot_interval: float = 0.0,
            checkpoint: Callable[["Solver"], None] | None = None,
            checkpoint_every: float = 60.0) -> RunResult:
        """Run to the scene's end time (or on from a checkpoint: the loop state lives on self).

        ``checkpoint(self)`` is called every ``checkpoint_every`` seconds of wall time and when
        the run is interrupted (KeyboardInterrupt, or SIGTERM turned into one by the caller).
        """
        sc = self.scene
        eps = 1e-9
        if not hasattr(self, "next_probe"):  # a fresh run; a resumed one keeps its loop state
            self.next_probe = [0.0 for _ in self.probes]
            self.next_snap = 0.0 if snapshot_interval > 0 else math.inf
            self.mass0 = float(self.m.sum())
            self.wall_before = 0.0
        self.kernel_load_s = getattr(self, "kernel_load_s", 0.0) + self.load_kernels()
        t0 = time.perf_counter()
        last_report = last_checkpoint = t0
        try:
            while True:
                finished = self.t >= sc.t_end - eps
                due = [i for i, pr in enumerate(self.probes)
                       if self.t >= self.next_probe[i] - eps
                       and (pr is not self.window or finished)]
                snap_due = snapshot is not None and (self.t >= self.next_snap - eps or finished)
                if due or snap_due or finished:
                    state = self.state()
                    for i in (range(len(self.probes)) if finished else due):
                        pr = self.probes[i]
                        self.rows.extend(pr.sample(state))
                        self.next_probe[i] = (math.floor(self.t / pr.interval + eps) + 1) \
                            * pr.interval
                    if snap_due:
                        snapshot(self, state)
                        self.next_snap = (math.floor(self.t / snapshot_interval + eps) + 1) \
                            * snapshot_interval
                if finished:
                    break
                stops = [t for pr, t in zip(self.probes, self.next_probe) if pr is not self.window]
                self.advance_to(min(min(stops, default=sc.t_end), self.next_snap, sc.t_end))
                if len(self.x) == 0:
                    raise SimulationError(f"no fluid particle left at t = {self.t:.6g} s")
                now = time.perf_counter()
                if progress is not None and now - last_report > 2.0:
                    counts = self.cnt[st.LIM0:st.LIM0 + 3]
                    progress(self.t, sc.t_end, self.steps, float(self.acc[st.DT_LOG]),
                             st.LIMITS[int(np.argmax(counts))])
                    last_report = now
                if checkpoint is not None and now - last_checkpoint > checkpoint_every:
                    self.wall_before += now - t0
                    t0 = now
                    checkpoint(self)
                    last_checkpoint = now
        except KeyboardInterrupt:
            if checkpoint is not None:
                self.wall_before += time.perf_counter() - t0
                checkpoint(self)
            raise
        p = sc.numerics.background_pressure + sc.numerics.sound_speed ** 2 * (
            self.rho - sc.density)
        limit_steps = {k: int(self.cnt[st.LIM0 + i]) for i, k in enumerate(st.LIMITS)}
        wall = self.wall_before + time.perf_counter() - t0
        return RunResult(self.rows, self.x, self.y, self.u, self.v, self.rho, p, self.mu,
                         self.t, self.steps, wall, float(self.acc[st.PSTEPS]),
                         float(self.acc[st.FSTEPS]), self.ghosts_last, limit_steps, self.mass0,
                         self.mass_out, int(self.cnt[st.CLAMPS]), float(self.acc[st.DTMIN]),
                         float(self.acc[st.DTMAX]),
                         {"switches": sw.describe(self.scheme),
                          "kernel_load_s": self.kernel_load_s,
                          "clamped_deep": int(self.cnt[st.DEEP]),
                          "viscous_solver_iterations": int(self.cnt[st.ITERS]),
                          "viscous_solves_capped": int(self.cnt[st.CAPPED]),
                          "neighbour_list_builds": int(self.cnt[st.REBUILDS])},
                         self.ids.copy())


def run(scene: Scene, probes: list[Probe], threads: int = 0, progress: bool = False,
        snapshot: Callable[[Solver, State], None] | None = None,
        snapshot_interval: float = 0.0, solver: Solver | None = None,
        checkpoint: Callable[[Solver], None] | None = None) -> RunResult:
    """Run ``scene`` to its end time (or ``solver``, resumed from a checkpoint, to its end);
    ``progress`` prints simulated time and ETA to stderr."""
    solver = solver if solver is not None else Solver(scene, probes, threads)
    t_start = time.perf_counter()
    t_first = solver.t

    def report(t: float, t_end: float, steps: int, dt: float, limit: str) -> None:
        el = time.perf_counter() - t_start
        eta = el * (t_end - t) / (t - t_first) if t > t_first else math.nan
        print(f"\rsph {scene.name}: t = {t:.4f}/{t_end:g} s  step {steps}  dt {dt:.2e} s "
              f"({limit})  ETA {eta:6.0f} s", end="", file=sys.stderr, flush=True)

    result = solver.run(report if progress else None, snapshot, snapshot_interval, checkpoint)
    if progress:
        print(file=sys.stderr)
    return result
