"""The time step as one compiled loop: many steps per call, no Python in between.

A step is a symplectic Euler step with one evaluation of the rates, in which density, like
position, is advanced with the newest velocity (updating rho and u both from old values is
forward Euler for the acoustic waves, which grows without bound):

1. ``verlet``: mirror ghosts of the particles near walls, refreshed from a pool, and each
   fluid particle's pairs, filtered from its list of candidates, both rebuilt once a particle
   has moved half the skin (at every step without a skin); every pass below reads the pairs.
   (``fresh_pairs`` builds them from the cells at once, for probes between calls.)
2. ``continuity_and_gradient``: d rho/dt from the current positions and velocities (u^{n+1} of
   the last step), the velocity gradient, apparent viscosity and stress; then
   ``update_density``: rho += dt_last d rho/dt and, every n steps, the reset of each density
   to its mean over those n steps (Laigle et al. 2007);
3. ``momentum`` with the new pressures; the time step from the limits that can bind;
4. u += dt a (with ``implicit``, the viscous force is left out of a and u is then corrected
   by a backward-Euler solve, ``implicit.solve``); x += dt u; particles pushed back out of
   walls and obstacles (a guard, counted).

``run_steps`` returns early when a particle crosses the outflow (the caller removes it), when
the state stops being finite, or once past ``t_stop``, when probes are due: they are sampled at
the end of the step that reaches their time, so no step is shortened for them.

The scene's switch word ``scheme`` (``sph.scheme``) is made a numba literal, so each scene
runs a variant compiled for the terms it has. Work arrays (pair list, per-particle rates,
the implicit system) are allocated once by the caller (``work_arrays``) and reused by every
step; the Verlet list and the implicit solve's start outlive a call (``list_state``): one
rebuilt at every call cost a run sampled every few steps more than its pair filtering
(slope20_h5 at 160k particles, explicit, 2 threads, calls of 3 steps: 624-682 ns per
particle-step, 452-476 with the list kept). With the WINDOW switch, the obstacle-window probe
is sampled inside the loop at its interval (it is due every two or three steps) into a buffer
that the caller drains.

Packed parameters (``prm``): h, c, rho0, p0, alpha, eta^2, gx, gy, cfl, force_factor,
viscous_factor, length, height, period, smoothing_interval, density diffusion delta,
Verlet skin (in units of h).
Flags (``flg``): upstream wall, downstream wall, top wall, outflow (runtime: cheap tests in
the guard), reorder (``Numerics.reorder``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import literally, njit, prange

from .forces import continuity_and_gradient, momentum
from .ghosts import (GHOST_COLS, ghost_state, ghost_stress, ghost_table, slip_velocity,
                     with_ghosts)
from .guard import CONTACT, clamp
from .implicit import solve, start, viscous_system
from .neighbours import column_order, sorted_cells
from .pairs import MAX_PAIRS, obstacle_anchors, pair_list, strided_rows
from .probes import window_sample
from .scheme import FASTMATH, IMPLICIT, SPLIT, STRESS, VISCOUS, WINDOW
from .verlet import build, moved_beyond, neighbourhood_from_list

H, C, RHO0, P0, ALPHA, ETA2, GX, GY, CFL, FF, VF, LENGTH, HEIGHT, PERIOD, NSMOOTH, DELTA, SKIN = \
    range(17)
UPSTREAM, DOWNSTREAM, TOP, OUTFLOW, REORDER = range(5)
# counters (``cnt``): steps, steps since smoothing, clamps, acoustic / force / viscous bound,
# implicit-solve iterations (sum), solves that hit the iteration cap, clamps of particles
# found deeper than ``guard.CONTACT`` h inside a wall (crossings, not contact)
STEPS, SINCE, CLAMPS, LIM0, ITERS, CAPPED, DEEP, REBUILDS = 0, 1, 2, 3, 6, 7, 8, 9
N_COUNTERS = 10
SOLVE_TOL, SOLVE_MAX = 1e-6, 500  # residual / diagonal, relative to the largest speed
# float accumulators (``acc``): t, dt_last (0 once applied to the density), particle-steps,
# fluid particle-steps, dt_min, dt_max, the last dt (for the log)
T, DT_LAST, PSTEPS, FSTEPS, DTMIN, DTMAX, DT_LOG = range(7)
DONE, OUTFLOW_CROSSED, NOT_FINITE, WINDOW_FULL = 0, 1, 2, 3
# window probe (``win``): x_face, width, height, interval, next time, point spacing, samples
# in the buffer; buffer rows (``wbuf``): t, pressure max, mean, force, particles inside
W_FACE, W_WIDTH, W_HEIGHT, W_EVERY, W_NEXT, W_DY, W_COUNT = range(7)
WINDOW_ROWS = 512
LIMITS = ("acoustic", "force", "viscous")  # names of the time-step limits, in ``cnt`` order


def work_arrays(nf: int) -> tuple:
    """Arrays the step loop reuses for ``nf`` fluid particles (or fewer, after outflow):
    pair list (count, nbr, (dW/dr)/r: flat, in rows whose starts come with the list: the Verlet
    candidates' or ``fresh_pairs``'), d rho/dt, viscosity, velocity gradient, accelerations,
    the implicit system (columns, weights, diagonal; in the pairs' rows). Each step rewrites
    them before it reads them.

    The kernel factors and the implicit weights are float32: every pass reads them, and in
    float64 they outgrow the L2 cache at a few thousand particles (slope20_h5, dx = 6 mm,
    t = 0.6 s, Verlet list on, alternated processes: 1,310-1,344 -> 1,084-1,091 ns per
    particle-step on 1 thread, 655 -> 640 on 2, where two caches hold them); their rounding,
    6e-8 relative, is far below the scheme's errors. Sums are accumulated in float64. The
    separations x_a - x_b are not stored: each pass takes them from the positions.
    """
    cap = nf * MAX_PAIRS
    f32 = np.float32
    return (np.zeros(nf, dtype=np.int64), np.zeros(cap, dtype=np.int32),
            np.zeros(cap, dtype=f32),
            np.zeros(nf), np.zeros(nf), np.zeros((nf, 4)), np.zeros(nf), np.zeros(nf),
            np.zeros(cap, dtype=np.int32), np.zeros(cap, dtype=f32), np.zeros(nf))


def list_state(nf: int) -> tuple:
    """The state that outlives a call of ``run_steps`` (the caller keeps it, and checkpoints
    it): the Verlet list (ghost pool, its slots, the positions at the build, the flat
    candidate list and its row starts: ``verlet.build``) and the implicit solve's last two
    corrections (du, dv, rows: the last step's, the one before).

    Empty reference positions mean "build at the next step": the caller starts so, and
    resets them when it removes particles. The list is otherwise valid across calls, whatever
    moved the particles in between, while none has moved half the skin (``moved_beyond``).
    """
    return (np.empty((0, GHOST_COLS)), np.empty(0, dtype=np.int64), np.empty(0), np.empty(0),
            np.zeros(0, dtype=np.int32), np.zeros(nf + 1, dtype=np.int64),
            np.zeros((2, nf)), np.zeros((2, nf)))


@njit(cache=True)
def neighbourhood(x, y, u, v, rho, m, prm, segments, concave, convex, rects, scheme):
    """Ghosts and combined arrays (fluid first), cell lists and the coordinates in cell order,
    obstacle pair-test data (only with obstacles)."""
    nf = x.shape[0]
    support = 2.0 * prm[H]
    gh = ghost_table(x, y, nf, segments, concave, convex, support, 0.0)
    X, Y, U, V, R, P, M = with_ghosts(x, y, u, v, rho, m, gh, prm[GX], prm[GY], prm[RHO0],
                                      prm[P0], prm[C] * prm[C])
    grid, start, order, xs, ys = sorted_cells(X, Y, support, prm[PERIOD])
    anchor, near = obstacle_anchors(x, y, gh, rects, support, scheme)
    return gh, X, Y, U, V, R, P, M, grid, start, order, xs, ys, anchor, near


@njit(cache=True, parallel=True)
def update_density(rho, rho_acc, drho, prm, cnt, acc):
    """rho += dt_last d rho/dt, then every n steps the reset to the mean over those n steps
    (element by element, so parallel loops change no bit)."""
    dt = acc[DT_LAST]
    if dt <= 0.0:
        return
    k = int(prm[NSMOOTH])
    if k > 1:
        for i in prange(rho.shape[0]):
            rho[i] += dt * drho[i]
            rho_acc[i] += rho[i]
        cnt[SINCE] += 1
        if cnt[SINCE] == k:
            for i in prange(rho.shape[0]):
                rho[i] = rho_acc[i] / k
                rho_acc[i] = 0.0
            cnt[SINCE] = 0
    else:
        for i in prange(rho.shape[0]):
            rho[i] += dt * drho[i]
    acc[DT_LAST] = 0.0


@njit(cache=True, parallel=True, inline="always")
def fresh_pairs(x, y, u, v, rho, m, prm, segments, concave, convex, rects, work, scheme):
    """Step 1 from scratch: ghosts, cells, combined arrays and the pair list, in rows of
    ``MAX_PAIRS`` (their starts returned last)."""
    gh, X, Y, U, V, R, P, M, grid, start, order, xs, ys, anchor, near = neighbourhood(
        x, y, u, v, rho, m, prm, segments, concave, convex, rects, scheme)
    count, nbr, pf = work[:3]
    off = np.empty(x.shape[0] + 1, dtype=np.int64)
    strided_rows(x.shape[0], MAX_PAIRS, off)
    most = pair_list(x.shape[0], X, Y, prm[H], grid, start, order, xs, ys, near, anchor, rects,
                     nbr, pf, count, off, scheme)
    return gh, X, Y, U, V, R, P, M, grid, start, order, most, off


@njit(cache=True, parallel=True, inline="always")
def rates(gh, X, Y, U, V, R, P, M, most, x, rho, rho_acc, prm, rheo, cnt, acc, work, off,
          scheme):
    """Step 2 on the step's pair list (rows starting at ``off``): pass 1, density update;
    fresh pressures of all particles, the viscosity of all (ghosts: their parent's) and the
    stresses."""
    if most >= MAX_PAIRS:  # a full row of the cells' list may have lost its last pair
        raise RuntimeError("a particle has more neighbours than the pair list holds "
                           "(compressed far beyond the weakly compressible range)")
    count, nbr, pf, drho, mu, grad = work[:6]
    nf, n = x.shape[0], X.shape[0]
    if scheme & SPLIT:  # ghosts' free-slip image for continuity and artificial viscosity
        US, VS = np.empty(n), np.empty(n)
        for i_us in prange(nf):  # the ghost slots are slip_velocity's
            US[i_us] = U[i_us]
            VS[i_us] = V[i_us]
        slip_velocity(gh, nf, U, V, US, VS)
    else:
        US, VS = U, V
    nt = n if scheme & STRESS else 0
    txx, txy, tyy = np.zeros(nt), np.zeros(nt), np.zeros(nt)
    mu_big = continuity_and_gradient(nf, X, Y, prm[PERIOD], U, V, US, VS, R, M, rheo, count,
                                     nbr, pf, off, prm[DELTA] * prm[H] * prm[C], prm[ETA2],
                                     drho, grad, mu, txx, txy, tyy, scheme)
    if acc[DT_LAST] > 0.0:
        update_density(rho, rho_acc, drho, prm, cnt, acc)
        c2 = prm[C] * prm[C]
        p0_eos, rho0_eos = prm[P0], prm[RHO0]
        for i_eos in prange(nf):
            R[i_eos] = rho[i_eos]
            P[i_eos] = p0_eos + c2 * (rho[i_eos] - rho0_eos)
        ghost_state(gh, nf, X, Y, U, V, R, P, M, prm[GX], prm[GY], prm[RHO0], prm[P0], c2)
    nm = n if scheme & VISCOUS else 0
    mu_all = np.zeros(nm)
    if scheme & VISCOUS:
        for i_mu in prange(nf):
            mu_all[i_mu] = mu[i_mu]
        for k in range(gh.shape[0]):
            mu_all[nf + k] = mu[int(gh[k, 2])]
    if scheme & STRESS:
        ghost_stress(gh, nf, grad, mu, txx, txy, tyy)
    return mu_all, txx, txy, tyy, mu_big, US, VS


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def state_now(x, y, u, v, rho, m, rho_acc, prm, rheo, segments, concave, convex, rects, cnt,
              acc, work, scheme):
    """Steps 1-2 on their own, for probes between calls of ``run_steps`` (the pending density
    update is applied, and the next step then skips it). Not specialised (one compile for
    every scene: it runs once per probe interval, not per step)."""
    gh, X, Y, U, V, R, P, M, grid, start, order, most, off = fresh_pairs(
        x, y, u, v, rho, m, prm, segments, concave, convex, rects, work, scheme)
    mu_all, txx, txy, tyy, mu_big, US, VS = rates(gh, X, Y, U, V, R, P, M, most, x, rho,
                                                  rho_acc, prm, rheo, cnt, acc, work, off,
                                                  scheme)
    return X, Y, U, V, R, P, M, grid, start, order, mu_all, txx, txy, tyy, mu_big, gh, US, VS


@njit(cache=True)
def reorder(order, x, y, u, v, rho, m, rho_acc, du, dv, ids):
    """Permute every per-particle array alike, in place: particle k takes particle
    ``order[k]``'s state (with its implicit-solve corrections and its id)."""
    for arr in (x, y, u, v, rho, m, rho_acc):
        arr[:] = arr[order]
    for k in range(du.shape[0]):
        du[k, :] = du[k][order]
        dv[k, :] = dv[k][order]
    ids[:] = ids[order]


@njit(cache=True, inline="always")
def time_step(speed_max, accel_max, mu_big, rho_min, prm, scheme):
    """min(cfl h / (c + |u|max), f sqrt(h / |a|max), f_nu rho h^2 / mu); binding index.

    The explicit limits of weakly compressible SPH (Monaghan 1992; Morris et al. 1997); the
    viscous one is computed only where it can bind (viscous, explicit scheme).
    """
    h = prm[H]
    dt = prm[CFL] * h / (prm[C] + speed_max)
    lim_k = 0
    if accel_max > 0.0:
        d = prm[FF] * math.sqrt(h / accel_max)
        if d < dt:
            dt, lim_k = d, 1
    if (scheme & VISCOUS) and not (scheme & IMPLICIT):
        if mu_big > 0.0:
            d = prm[VF] * rho_min * h * h / mu_big
            if d < dt:
                dt, lim_k = d, 2
    return dt, lim_k


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def viscous_solve(nf, X, Y, R, M, mu_all, gh, dt, prm, work, off, u, v, du, dv):
    """Backward-Euler viscous correction of (u, v) in place, started from the last two
    steps' corrections ``(du, dv)`` (updated; see ``implicit.solve``), the system in the pair
    list's rows (starting at ``off``); returns the solver iterations."""
    count, nbr, pf = work[:3]
    col, cf, diag = work[8:11]
    u_star, v_star, ru, rv = np.empty(nf), np.empty(nf), np.empty(nf), np.empty(nf)
    scale = start(u, v, du, dv, u_star, v_star)
    viscous_system(nf, X, Y, prm[PERIOD], R, M, mu_all, gh, dt, prm[ETA2], count, nbr, pf, off,
                   col, cf, diag, u_star, v_star, u, v, ru, rv)
    return solve(u_star, v_star, off, count, col, cf, diag, u, v, ru, rv, SOLVE_TOL * scale,
                 SOLVE_MAX, du, dv)


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def run_steps(x, y, u, v, rho, m, rho_acc, prm, flg, rheo, segments, concave, convex, rects,
              cnt, acc, t_stop, t_cut, max_steps, work, lists, win, wbuf, ids, scheme):
    """Advance until the first step that ends at or after ``t_stop`` (probes then read the state
    at that step's time), ``max_steps`` steps, an outflow crossing, a non-finite state or a
    full window buffer; the step that would pass ``t_cut`` (the end of the run) is shortened
    to end on it.

    Local names here must not repeat those of the inlined callees (``k``, ``it``, ...): numba's
    inliner can let a callee's local overwrite the caller's (seen: a neighbour count landing
    in the time-step-limit index). ``neighbourhood_from_list``, ``momentum``, ``guard.clamp`` and
    ``viscous_solve`` are called, not inlined: numba compiles each on its own (for the literal
    switch word it is passed; the solve once for every implicit scene), which cut a cold
    compile of the flume's kernels by a third; ``rates`` stays inlined, faster so (README).

    With the reorder flag, when the Verlet list is rebuilt because particles moved (with a
    skin), they are first put back in column order (``neighbours.column_order``; ``ids``
    follows them): the flow shears their neighbours apart in memory. The order depends only on
    the state, so how a run is cut into calls still changes no bit of it.

    ``lists`` is the state of ``list_state``; the last corrections are updated in place.
    Returns (reason, number of ghosts at the last step, the new ghost pool, its slots, the
    reference positions, the candidates and their row starts): the caller passes them, with
    the rest of ``lists``, to the next call.
    """
    literally(scheme)
    nf = x.shape[0]
    ng_last = 0
    implicit = (scheme & IMPLICIT) != 0
    count, nbr, pf = work[:3]
    dudt, dvdt = work[6], work[7]
    pool, slot, x_ref, y_ref, cand, cand_off, du_last, dv_last = lists
    skin = prm[SKIN] * prm[H]
    for _step in range(max_steps):
        # a full window buffer is drained by the caller before the neighbourhood is built
        sample = (scheme & WINDOW) != 0 and acc[T] >= win[W_NEXT] - 1e-9
        if sample and win[W_COUNT] >= wbuf.shape[0]:
            return WINDOW_FULL, ng_last, pool, slot, x_ref, y_ref, cand, cand_off
        rebuild = x_ref.shape[0] != nf
        if not rebuild and moved_beyond(x, y, x_ref, y_ref, 0.5 * skin, prm[PERIOD]):
            rebuild = True
            if flg[REORDER] and skin > 0.0:  # (without a skin: rebuilt at every step)
                reorder(column_order(x, y, 2.0 * prm[H], prm[PERIOD]), x, y, u, v, rho, m,
                        rho_acc, du_last, dv_last, ids)
        if rebuild:
            pool, cand, cand_off, _ = build(x, y, prm[H], skin, prm[PERIOD], segments,
                                            concave, convex)
            if cand.shape[0] > nbr.shape[0]:  # the pairs fill the candidates' rows
                raise RuntimeError("more Verlet candidates than the pair list holds "
                                   "(compressed, or sph.neighbour_skin too large)")
            slot = np.empty(pool.shape[0], dtype=np.int64)
            x_ref, y_ref = x.copy(), y.copy()
            cnt[REBUILDS] += 1
        gh, X, Y, U, V, R, P, M, ng_live, most = neighbourhood_from_list(
            pool, cand, cand_off, slot, x, y, u, v, rho, m, prm[H], prm[PERIOD], prm[GX],
            prm[GY], prm[RHO0], prm[P0], prm[C] * prm[C], segments, concave, convex, rects,
            nbr, pf, count, scheme)
        # the pairs fill their particles' candidate rows: cand_off is the pair list's too
        mu_all, txx, txy, tyy, mu_big, US, VS = rates(gh, X, Y, U, V, R, P, M, most, x, rho,
                                                      rho_acc, prm, rheo, cnt, acc, work,
                                                      cand_off, scheme)
        ng_last = ng_live  # the ghost arrays also hold the pool's gone images
        n_all = nf + ng_live
        if scheme & WINDOW:  # the literal test keeps the probe out of the other variants
            if sample:
                window_sample(acc[T], nf, X, Y, P, M, R, prm[H], win, wbuf)
        momentum(nf, X, Y, prm[PERIOD], U, V, US, VS, R, P, M, txx, txy, tyy, prm[H], prm[C],
                 prm[ALPHA], prm[ETA2], prm[GX], prm[GY], count, nbr, pf, cand_off, mu_all,
                 dudt, dvdt, scheme)
        speed2 = 0.0
        accel2 = 0.0
        rho_min = prm[RHO0]
        for i in prange(nf):
            speed2 = max(speed2, u[i] * u[i] + v[i] * v[i])
            accel2 = max(accel2, dudt[i] * dudt[i] + dvdt[i] * dvdt[i])
            rho_min = min(rho_min, rho[i])
        if not (math.isfinite(speed2) and math.isfinite(accel2)):
            return NOT_FINITE, ng_last, pool, slot, x_ref, y_ref, cand, cand_off
        dt, lim = time_step(math.sqrt(speed2), math.sqrt(accel2), mu_big, rho_min, prm, scheme)
        last = False
        if acc[T] + dt >= t_cut - 1e-12 * max(1.0, t_cut):
            dt = t_cut - acc[T]
            last = True
        for i in prange(nf):
            u[i] += dt * dudt[i]
            v[i] += dt * dvdt[i]
        if implicit:
            n_its = viscous_solve(nf, X, Y, R, M, mu_all, gh, dt, prm, work, cand_off, u, v,
                                  du_last, dv_last)
            cnt[ITERS] += n_its
            if n_its >= SOLVE_MAX:
                cnt[CAPPED] += 1
        for i in prange(nf):
            x[i] += dt * u[i]
            y[i] += dt * v[i]
        acc[T] = t_cut if last else acc[T] + dt
        acc[DT_LAST] = dt
        acc[PSTEPS] += n_all
        acc[FSTEPS] += nf
        if not last:  # the step cut short to land on t_stop says nothing about stability
            acc[DTMIN] = min(acc[DTMIN], dt)
            acc[DTMAX] = max(acc[DTMAX], dt)
            cnt[LIM0 + lim] += 1
            acc[DT_LOG] = dt
        cnt[STEPS] += 1
        n_clamped, n_deep = clamp(x, y, u, v, prm[LENGTH], prm[HEIGHT], CONTACT * prm[H],
                                  flg[UPSTREAM], flg[DOWNSTREAM], flg[TOP], rects, scheme)
        cnt[CLAMPS] += n_clamped
        cnt[DEEP] += n_deep
        crossed = False
        if prm[PERIOD] > 0.0:
            for i in range(nf):
                x[i] = x[i] % prm[PERIOD]
        elif flg[OUTFLOW]:
            for i in range(nf):
                if x[i] > prm[LENGTH]:
                    crossed = True
        if crossed:
            return OUTFLOW_CROSSED, ng_last, pool, slot, x_ref, y_ref, cand, cand_off
        if last or acc[T] >= t_stop:
            return DONE, ng_last, pool, slot, x_ref, y_ref, cand, cand_off
    return DONE, ng_last, pool, slot, x_ref, y_ref, cand, cand_off
