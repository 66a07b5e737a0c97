"""Implicit treatment of the viscous force: removes the explicit limit dt <= 0.125 rho h^2 / mu.

With the pairwise viscous operator of ``forces.momentum`` (Morris et al. 1997), the velocity
after the explicit part of the step, u*, is corrected by solving

.. math::
    u_a - \\Delta t \\sum_b k_{ab} (u_a - u_b) = u^*_a, \\qquad
    k_{ab} = \\frac{m_b\\, \\mu_{ab}\\, x_{ab}\\cdot\\nabla_a W_{ab}}
                  {\\rho_a \\rho_b (r_{ab}^2 + \\eta^2)} \\le 0,

(backward Euler in the viscous term, viscosity lagged at the start of the step). A ghost's
velocity is its parent's times the ghost's sign (-u for a no-slip mirror), so the unknowns are
the fluid velocities only. The matrix is positive definite and symmetric but for the
couplings through ghosts, which take the ghost's density (its parent's, extrapolated
hydrostatically: within 2 g h / c^2 relative). It is solved by conjugate gradients with a
Jacobi preconditioner (Saad 2003, ch. 9), started from u* plus the correction extrapolated
from the last two steps (``start``); the two velocity components share the matrix, so they
are iterated together. The weights |k_ab| per unit time step come from the momentum pass
(``forces.implicit_weight``), which has each pair's separation, densities and viscosities at
hand; dt scales them in every product.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange



@njit(cache=True, parallel=True, inline="always")
def links(nf, ghosts, parent, sign):
    """The unknown each particle's velocity is (``parent``) and its factor (``sign``): a
    fluid particle its own, 1; a ghost (rows of ``ghosts``, after the ``nf`` fluid particles)
    its parent's, times the ghost's sign. Gathered by the momentum pass without a branch."""
    for b in prange(parent.shape[0]):
        if b < nf:
            parent[b], sign[b] = b, 1.0
        else:
            parent[b], sign[b] = int(ghosts[b - nf, 2]), ghosts[b - nf, 6]


@njit(cache=True, parallel=True, inline="always")
def residual(off, count, col, coef, ksum, dt, bu, bv, xu, xv, diag, ru, rv, zu, zv):
    """CG's start from the weights ``momentum`` wrote (``col``, ``coef``: k_ab s_b per unit
    time step, zero for the own mirror; ``ksum``: its row sums, less the own mirror's): the
    diagonal ``diag`` = 1 + dt ksum, the residual (ru, rv) = (bu, bv) - A (xu, xv) and the
    preconditioned one (zu, zv) = r / diag. Returns r . z and max |z| of each component.

    The weights are computed where the momentum pass already has every pair's separation,
    densities and viscosities, before dt is known (the force limit needs that pass's
    accelerations); dt scales them here and in every product (``_row_times``): a pass of
    their own read the positions, densities and viscosities of every pair once more.
    """
    rzu = 0.0
    rzv = 0.0
    wu = 0.0
    wv = 0.0
    for a in prange(xu.shape[0]):
        d = 1.0 + dt * ksum[a]
        diag[a] = d
        su, sv = _row_times(a, np.uint64(off[a]), count[a], col, coef, d, dt, xu, xv)
        r_u, r_v = bu[a] - su, bv[a] - sv
        ru[a], rv[a] = r_u, r_v
        z_u, z_v = r_u / d, r_v / d
        zu[a], zv[a] = z_u, z_v
        rzu += r_u * z_u
        rzv += r_v * z_v
        wu = max(wu, abs(z_u))
        wv = max(wv, abs(z_v))
    return rzu, rzv, wu, wv


@njit(cache=True, inline="always")
def _row_times(a, row, width, col, coef, da, dt, xu, xv):
    """Row a of A times (xu, xv): diagonal ``da``, ``width`` off-diagonal weights at ``row``
    (unsigned) times ``dt``. The one place the product is summed, so the start's residual and
    CG's matrix passes round alike."""
    su, sv = 0.0, 0.0
    for k in range(width):
        cw = coef[row + np.uint64(k)]
        uj = np.uint32(col[row + np.uint64(k)])  # unsigned: no wraparound per gather
        su += cw * xu[uj]
        sv += cw * xv[uj]
    return da * xu[a] - dt * su, da * xv[a] - dt * sv


@njit(cache=True, parallel=True, inline="always")
def _apply2(off, count, col, coef, diag, dt, xu, xv, ou, ov):
    """(ou, ov) = A (xu, xv) with A = diag - dt off-diagonal weights (row a: ``count[a]``
    entries from ``off[a]``): one pass over the matrix for both velocity components; returns
    xu . ou and xv . ov (CG's step length needs them: a parallel loop of their own would cost
    another pass and another launch)."""
    dot_u = 0.0
    dot_v = 0.0
    for a in prange(xu.shape[0]):
        row = np.uint64(off[a])  # unsigned indices: see ``forces.strided_rows``
        su, sv = _row_times(a, row, count[a], col, coef, diag[a], dt, xu, xv)
        ou[a], ov[a] = su, sv
        dot_u += xu[a] * su
        dot_v += xv[a] * sv
    return dot_u, dot_v


@njit(cache=True, parallel=True, inline="always")
def _pcg2(off, count, col, coef, ksum, dt, diag, bu, bv, xu, xv, tol, max_iter):
    """Jacobi-preconditioned conjugate gradients for A xu = bu and A xv = bv together, from the
    start (xu, xv), updated in place; A from the weights (``residual``).

    Two independent CG recurrences (each its own alpha and beta) share every matrix pass and
    parallel loop. A is positive definite and symmetric up to the ghosts' densities (a ghost's
    weight is that of the mirror pair but for them: 3e-5 relative at most on the flume at
    dx = 1 cm, ``tests/test_sph_implicit.py``), close enough for CG. Stops when every residual
    of both, scaled by its diagonal, is below ``tol``, tested as soon as the residuals are
    updated (a search direction made after the last update would not be used); a component
    that has converged is frozen (its step length set to zero). Returns the iterations.
    """
    n = bu.shape[0]
    ru, rv = np.empty(n), np.empty(n)
    zu, pu, qu = np.empty(n), np.empty(n), np.empty(n)
    zv, pv, qv = np.empty(n), np.empty(n), np.empty(n)
    rzu, rzv, wu, wv = residual(off, count, col, coef, ksum, dt, bu, bv, xu, xv, diag, ru, rv,
                                pu, pv)
    if wu < tol and wv < tol:
        return 0
    for it in range(max_iter):
        pqu, pqv = _apply2(off, count, col, coef, diag, dt, pu, pv, qu, qv)
        au = rzu / pqu if wu >= tol and pqu > 0.0 else 0.0
        av = rzv / pqv if wv >= tol and pqv > 0.0 else 0.0
        rzu_new = 0.0
        rzv_new = 0.0
        wu = 0.0
        wv = 0.0
        for a in prange(n):
            xu[a] += au * pu[a]
            xv[a] += av * pv[a]
            ru[a] -= au * qu[a]
            rv[a] -= av * qv[a]
            zu[a], zv[a] = ru[a] / diag[a], rv[a] / diag[a]
            rzu_new += ru[a] * zu[a]
            rzv_new += rv[a] * zv[a]
            wu = max(wu, abs(zu[a]))
            wv = max(wv, abs(zv[a]))
        if wu < tol and wv < tol:
            return it + 1
        bu_ = rzu_new / rzu if au != 0.0 and rzu > 0.0 else 0.0
        bv_ = rzv_new / rzv if av != 0.0 and rzv > 0.0 else 0.0
        rzu, rzv = rzu_new, rzv_new
        for a in prange(n):
            pu[a] = zu[a] + bu_ * pu[a]
            pv[a] = zv[a] + bv_ * pv[a]
    return max_iter


@njit(cache=True, parallel=True, inline="always")
def start(u, v, dudt, dvdt, dt, du, dv, u_star, v_star):
    """The explicit part of the step, u* = u + dt du/dt (into ``u_star``, ``v_star``), and
    CG's start in (u, v): u* plus the correction u - u* extrapolated from the last two steps',
    2 du[0] - du[1] (rows of ``du``, ``dv``: the last step's, the one before; zeros at the
    start). The correction varies smoothly from one step to the next, so the start is closer
    than u* alone or u* + du[0].
    Returns the largest speed of u* (the solve's tolerance is taken relative to it)."""
    scale = 1e-12
    for a in prange(u.shape[0]):
        us, vs = u[a] + dt * dudt[a], v[a] + dt * dvdt[a]
        u_star[a], v_star[a] = us, vs
        u[a] = us + 2.0 * du[0, a] - du[1, a]
        v[a] = vs + 2.0 * dv[0, a] - dv[1, a]
        scale = max(scale, max(abs(us), abs(vs)))  # a prange reduction takes two arguments
    return scale


@njit(cache=True, parallel=True, inline="always")
def solve(u_star, v_star, off, count, col, coef, ksum, dt, diag, u, v, tol, max_iter, du, dv):
    """Solve the viscous system, whose weights ``momentum`` wrote (see ``residual``), for
    (u, v) from (u*, v*), started from ``start``'s (u, v), to the absolute tolerance ``tol``
    (of every residual over its diagonal, written to ``diag``). Returns the iterations (both
    components together); the corrections ``du``, ``dv`` are then shifted to hold this
    step's first.
    """
    its = _pcg2(off, count, col, coef, ksum, dt, diag, u_star, v_star, u, v, tol, max_iter)
    for a in prange(u_star.shape[0]):
        du[1, a], dv[1, a] = du[0, a], dv[0, a]
        du[0, a], dv[0, a] = u[a] - u_star[a], v[a] - v_star[a]
    return its
