"""Implicit treatment of the viscous force: removes the explicit limit dt <= 0.125 rho h^2 / mu.

With the pairwise viscous operator of ``forces.momentum`` (Morris et al. 1997), the velocity
after the explicit part of the step, u*, is corrected by solving

.. math::
    u_a - \\Delta t \\sum_b k_{ab} (u_a - u_b) = u^*_a, \\qquad
    k_{ab} = \\frac{m_b\\, \\mu_{ab}\\, x_{ab}\\cdot\\nabla_a W_{ab}}
                  {\\rho_a \\rho_b (r_{ab}^2 + \\eta^2)} \\le 0,

(backward Euler in the viscous term, viscosity lagged at the start of the step). A ghost's
velocity is its parent's times the ghost's sign (-u for a no-slip mirror), so the unknowns are
the fluid velocities only. The matrix is symmetric positive definite; it is solved by
conjugate gradients with a Jacobi preconditioner (Saad 2003, ch. 9), started from u*.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True, inline="always")
def viscous_system(nf, rho, m, mu, ghosts, dt, eta2, count, nbr, pdx, pdy, pf, col, coef, diag):
    """Fill, for each fluid particle a, ``col[a, :]`` (fluid index, -1 past the end), the
    off-diagonal weights ``coef`` (dt |k_ab| s_b) and ``diag`` (1 + dt sum |k_ab|, own mirror
    folded in), from the step's pair list (see ``forces.pair_list``)."""
    for a in prange(nf):
        ra = rho[a]
        d = 1.0
        k = 0
        for q in range(count[a]):
            b = nbr[a, q]
            r2 = pdx[a, q] * pdx[a, q] + pdy[a, q] * pdy[a, q]
            mab = 4.0 * mu[a] * mu[b] / (mu[a] + mu[b])
            w = -dt * m[b] * mab * pf[a, q] * r2 / (ra * rho[b] * (r2 + eta2))
            d += w
            j, s = b, 1.0
            if b >= nf:
                j, s = int(ghosts[b - nf, 2]), ghosts[b - nf, 6]
            if j == a:
                d -= w * s
            else:
                col[a, k] = j
                coef[a, k] = w * s
                k += 1
        diag[a] = d
        if k < col.shape[1]:
            col[a, k] = -1


@njit(cache=True, parallel=True, inline="always")
def _apply(col, coef, diag, x, out):
    """out = A x with A = diag - off-diagonal weights."""
    for a in prange(x.shape[0]):
        acc = diag[a] * x[a]
        for k in range(col.shape[1]):
            j = col[a, k]
            if j < 0:
                break
            acc -= coef[a, k] * x[j]
        out[a] = acc


@njit(cache=True, parallel=True, inline="always")
def _pcg(col, coef, diag, b, x, tol, max_iter):
    """Jacobi-preconditioned conjugate gradients for A x = b, x holding the first guess.

    A is symmetric positive definite: the pair weights are symmetric, and a ghost's weight
    equals that of the mirror pair. Stops when every residual, scaled by its diagonal, is
    below ``tol``. Returns the iterations. The vector updates and dot products are parallel
    loops too (a serial tail would cap the speed-up of two threads).
    """
    n = b.shape[0]
    r, z, p, ap = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    _apply(col, coef, diag, x, ap)
    rz = 0.0
    for a in prange(n):
        r[a] = b[a] - ap[a]
        z[a] = r[a] / diag[a]
        p[a] = z[a]
        rz += r[a] * z[a]
    for it in range(max_iter):
        worst = 0.0
        for a in prange(n):
            worst = max(worst, abs(z[a]))
        if worst < tol:
            return it
        _apply(col, coef, diag, p, ap)
        pap = 0.0
        for a in prange(n):
            pap += p[a] * ap[a]
        alpha = rz / pap
        rz_new = 0.0
        for a in prange(n):
            x[a] += alpha * p[a]
            r[a] -= alpha * ap[a]
            z[a] = r[a] / diag[a]
            rz_new += r[a] * z[a]
        beta = rz_new / rz
        rz = rz_new
        for a in prange(n):
            p[a] = z[a] + beta * p[a]
    return max_iter


@njit(cache=True, parallel=True, inline="always")
def solve(u_star, v_star, col, coef, diag, u, v, tol, max_iter):
    """Solve the viscous system for (u, v) from (u*, v*), starting from u*; the tolerance is
    relative to the largest speed. Returns the larger iteration count of the two."""
    scale = 1e-12
    for a in range(u_star.shape[0]):
        u[a], v[a] = u_star[a], v_star[a]
        scale = max(scale, abs(u_star[a]), abs(v_star[a]))
    iu = _pcg(col, coef, diag, u_star, u, tol * scale, max_iter)
    iv = _pcg(col, coef, diag, v_star, v, tol * scale, max_iter)
    return max(iu, iv)
