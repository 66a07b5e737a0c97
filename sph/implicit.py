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
are iterated together.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .neighbours import min_image


@njit(cache=True, parallel=True, inline="always")
def viscous_system(nf, x, y, period, rho, m, mu, ghosts, dt, eta2, count, nbr, pf, off, col,
                   coef, diag, bu, bv, xu, xv, ru, rv):
    """Fill, for each fluid particle a, its row of ``col`` (fluid indices, one per pair), the
    off-diagonal weights ``coef`` (dt |k_ab| s_b; zero for the own mirror, folded into the
    diagonal) and ``diag`` (1 + dt sum |k_ab|), from the step's pair list (see
    ``pairs.pair_list``), in its rows: row a is ``off[a]:off[a] + count[a]``, as the pairs';
    and the residual (ru, rv) = (bu, bv) - A (xu, xv) of CG's start.

    The residual is taken from each row just written, while it is in cache: as a pass of its
    own (``_apply2``) it read the whole matrix once more per step, and most steps of the flume
    take one or two CG iterations. Both sum through ``_row_times``, so the residual is the
    same to the bit.
    """
    for a in prange(nf):
        xa, ya, ra = x[a], y[a], rho[a]
        d = 1.0
        row = np.uint64(off[a])  # unsigned indices: see ``pairs.strided_rows``
        n = count[a]
        for q in range(n):
            i = row + np.uint64(q)
            b = nbr[i]
            ub = np.uint32(b)  # unsigned: no negative-index wraparound per gather
            ex, ey = min_image(xa - x[ub], period), ya - y[ub]
            r2 = ex * ex + ey * ey
            # one division per pair: mu_ab = 4 mu_a mu_b / (mu_a + mu_b) folded in
            w = (-dt * m[ub] * 4.0 * mu[a] * mu[ub] * np.float64(pf[i]) * r2
                 / ((mu[a] + mu[ub]) * ra * rho[ub] * (r2 + eta2)))
            d += w
            j, s = b, 1.0
            if b >= nf:
                j, s = int(ghosts[b - nf, 2]), ghosts[b - nf, 6]
            ws = w * s
            # the own mirror folds into the diagonal; its slot stays, weight zero: a row
            # compacted past it made the loop's store index depend on the last branch
            if j == np.int64(a):  # the prange index is unsigned: mixed, they compare as floats
                d -= ws
                ws = 0.0
            col[i] = j
            coef[i] = ws
        diag[a] = d
        su, sv = _row_times(a, row, n, col, coef, d, xu, xv)
        ru[a], rv[a] = bu[a] - su, bv[a] - sv


@njit(cache=True, inline="always")
def _row_times(a, row, width, col, coef, da, xu, xv):
    """Row a of A times (xu, xv): diagonal ``da``, ``width`` off-diagonal entries at ``row``
    (unsigned). The one place the product is summed, so the system pass's residual and CG's
    matrix passes round alike."""
    su, sv = da * xu[a], da * xv[a]
    for k in range(width):
        cw = coef[row + np.uint64(k)]
        uj = np.uint32(col[row + np.uint64(k)])  # unsigned: no wraparound per gather
        su -= cw * xu[uj]
        sv -= cw * xv[uj]
    return su, sv


@njit(cache=True, parallel=True, inline="always")
def _apply2(off, count, col, coef, diag, xu, xv, ou, ov):
    """(ou, ov) = A (xu, xv) with A = diag - off-diagonal weights (row a: ``count[a]``
    entries from ``off[a]``): one pass over the matrix for both velocity components; returns
    xu . ou and xv . ov (CG's step length needs them: a parallel loop of their own would cost
    another pass and another launch)."""
    dot_u = 0.0
    dot_v = 0.0
    for a in prange(xu.shape[0]):
        row = np.uint64(off[a])  # unsigned indices: see ``pairs.strided_rows``
        su, sv = _row_times(a, row, count[a], col, coef, diag[a], xu, xv)
        ou[a], ov[a] = su, sv
        dot_u += xu[a] * su
        dot_v += xv[a] * sv
    return dot_u, dot_v


@njit(cache=True, parallel=True, inline="always")
def _pcg2(off, count, col, coef, diag, ru, rv, xu, xv, tol, max_iter):
    """Jacobi-preconditioned conjugate gradients for A xu = bu and A xv = bv together, from the
    start (xu, xv) and its residual (ru, rv) = b - A x (``viscous_system``); both updated.

    Two independent CG recurrences (each its own alpha and beta) share every matrix pass and
    parallel loop. A is positive definite and symmetric up to the ghosts' densities (a ghost's
    weight is that of the mirror pair but for them: 3e-5 relative at most on the flume at
    dx = 1 cm, ``tests/test_sph_implicit.py``), close enough for CG. Stops when every residual
    of both, scaled by its diagonal, is below ``tol``, tested as soon as the residuals are
    updated (a search direction made after the last update would not be used); a component
    that has converged is frozen (its step length set to zero). Returns the iterations.
    """
    n = ru.shape[0]
    zu, pu, qu = np.empty(n), np.empty(n), np.empty(n)
    zv, pv, qv = np.empty(n), np.empty(n), np.empty(n)
    rzu = 0.0
    rzv = 0.0
    wu = 0.0
    wv = 0.0
    for a in prange(n):
        zu[a], zv[a] = ru[a] / diag[a], rv[a] / diag[a]
        pu[a], pv[a] = zu[a], zv[a]
        rzu += ru[a] * zu[a]
        rzv += rv[a] * zv[a]
        wu = max(wu, abs(zu[a]))
        wv = max(wv, abs(zv[a]))
    if wu < tol and wv < tol:
        return 0
    for it in range(max_iter):
        pqu, pqv = _apply2(off, count, col, coef, diag, pu, pv, qu, qv)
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
def start(u, v, du, dv, u_star, v_star):
    """Write CG's start into (u, v), which hold u* on entry (copied to ``u_star``, ``v_star``):
    u* plus the correction u - u* extrapolated from the last two steps', 2 du[0] - du[1]
    (rows of ``du``, ``dv``: the last step's, the one before; zeros at the start). The
    correction varies smoothly from one step to the next, so the start is closer than u* alone
    or u* + du[0].
    Returns the largest speed of u* (the solve's tolerance is taken relative to it)."""
    scale = 1e-12
    for a in prange(u.shape[0]):
        us, vs = u[a], v[a]
        u_star[a], v_star[a] = us, vs
        u[a] = us + 2.0 * du[0, a] - du[1, a]
        v[a] = vs + 2.0 * dv[0, a] - dv[1, a]
        scale = max(scale, max(abs(us), abs(vs)))  # a prange reduction takes two arguments
    return scale


@njit(cache=True, parallel=True, inline="always")
def solve(u_star, v_star, off, count, col, coef, diag, u, v, ru, rv, tol, max_iter, du, dv):
    """Solve the viscous system for (u, v) from (u*, v*), started from ``start``'s (u, v),
    whose residual is (ru, rv), to the absolute tolerance ``tol``. Returns the iterations (both
    components together); the corrections ``du``, ``dv`` are then shifted to hold this
    step's first.
    """
    its = _pcg2(off, count, col, coef, diag, ru, rv, u, v, tol, max_iter)
    for a in prange(u_star.shape[0]):
        du[1, a], dv[1, a] = du[0, a], dv[0, a]
        du[0, a], dv[0, a] = u[a] - u_star[a], v[a] - v_star[a]
    return its
