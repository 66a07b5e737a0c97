"""The SPH rates of the Laigle et al. (2007) model: continuity, velocity gradient, momentum.

Continuity and velocity gradient (pass 1), for each fluid particle a over neighbours b
(fluid and ghosts; in the continuity sum and the artificial viscosity a ghost carries the
velocity ``us``, which may differ from its no-slip ``u``: see ``ghosts.slip_velocity``):

.. math::
    \\frac{d\\rho_a}{dt} = \\sum_b m_b\\, u_{ab}\\cdot\\nabla_a W_{ab}, \\qquad
    (\\nabla u)_a = \\sum_b \\frac{m_b}{\\rho_b} (u_b - u_a) \\otimes \\nabla_a W_{ab},

then D = sym(grad u), gammadot = sqrt(2 tr D^2), mu = mu(gammadot) and T = 2 mu D.
Momentum (pass 2), with the Cauchy stress sigma = -P I + T and Monaghan's artificial
viscosity entering like a pressure (Monaghan 1992):

.. math::
    \\frac{du_a}{dt} = \\sum_b m_b \\left(\\frac{\\sigma_a + \\sigma_b}{\\rho_a \\rho_b}
    - \\Pi_{ab} I\\right) \\cdot \\nabla_a W_{ab} + g, \\qquad
    \\Pi_{ab} = \\frac{-\\alpha c\\, \\mu_{ab}}{\\bar\\rho_{ab}}, \\;
    \\mu_{ab} = \\frac{h\\, u_{ab}\\cdot x_{ab}}{r_{ab}^2 + \\eta^2} \\text{ if } u_{ab}\\cdot x_{ab}<0.

A wall does not pull a particle that moves into it: in a fluid-ghost pair that approaches,
the pressure sum P_a + P_g is clipped at zero, since a free-surface particle in tension (the
surge tip) would otherwise be sucked through the bed by its own image. Clipping every pair
instead detaches a collapsing column from its wall (measured). The pairs (those not seen
through an obstacle) come from ``sph.pairs``, once per step, and every pass reads them.

Every kernel takes the scene's switch word ``scheme`` (``sph.scheme``), a compile-time
constant in the step loop, and computes only the terms that are on.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .neighbours import min_image
from .rheology import apparent_viscosity, strain_rate
from .scheme import DIFFUSION, FASTMATH, IMPLICIT, STRESS, VARIABLE_MU, VISCOUS


@njit(cache=True, parallel=True, inline="always")
def reciprocals(rho):
    """1 / rho of every particle: one division each, not one per pair."""
    out = np.empty(rho.shape[0])
    for i in prange(rho.shape[0]):
        out[i] = 1.0 / rho[i]
    return out


@njit(cache=True, parallel=True, inline="always")
def volumes(m, rho, wanted):
    """m / rho of every particle (empty unless ``wanted``)."""
    out = np.empty(rho.shape[0] if wanted else 0)
    for i in prange(out.shape[0]):
        out[i] = m[i] / rho[i]
    return out


@njit(cache=True, inline="always")
def gradient_needed(scheme):
    """Whether pass 1 computes the velocity gradient: a variable viscosity or the stress form.

    A flag derived from ``scheme`` is computed inside the parallel loop that tests it: numba
    passes a value computed before a ``prange`` to the loop's body as a runtime argument, so
    its tests stayed in the pair loop (and their dead branches kept registers busy), where
    ``scheme`` itself arrives as a constant (slope20_h5, dx = 6 mm, 2 threads).
    """
    return (scheme & VISCOUS) != 0 and (scheme & (STRESS | VARIABLE_MU)) != 0


@njit(cache=True, parallel=True, inline="always")
def continuity_and_gradient(nf, x, y, period, u, v, us, vs, rho, m, rheo, count, nbr, pf,
                            off, delta_ch, eta2, drho, grad, mu, txx, txy, tyy, scheme):
    """Pass 1: d rho/dt, velocity gradient, apparent viscosity and stress T of fluid particles.

    ``u, v``: velocities for the gradient (ghosts: no-slip image); ``us, vs``: for d rho/dt
    (the same arrays, or ghosts with their free-slip image). ``rheo`` = (K, n, tau_c, mu_max);
    ``grad`` rows are (du/dx, du/dy, dv/dx, dv/dy).
    ``delta_ch`` = delta h c > 0 adds the density diffusion of Molteni & Colagrossi (2009),
    delta h c sum_b V_b 2 (rho_a - rho_b) (x_ab . grad W) / (r^2 + eta^2), which damps the
    pressure checkerboard that the symmetric pressure gradient cannot see (0: the paper).
    The gradient is computed only when the viscosity varies or the stress form needs it; a
    Newtonian fluid's viscosity is K. Returns the largest viscosity found.
    """
    vol = volumes(m, rho, (scheme & DIFFUSION) != 0 or gradient_needed(scheme))
    for a in prange(nf):
        need_grad = gradient_needed(scheme)  # in the loop: see ``gradient_needed``
        xa, ya, ua, va, rhoa = x[a], y[a], u[a], v[a], rho[a]
        dr = 0.0
        diff = 0.0
        g00 = 0.0
        g01 = 0.0
        g10 = 0.0
        g11 = 0.0
        row = np.uint64(off[a])  # unsigned indices: see ``pairs.strided_rows``
        for q in range(count[a]):
            k = row + np.uint64(q)
            b = np.uint32(nbr[k])  # unsigned: no negative-index wraparound per gather
            ex, ey = min_image(xa - x[b], period), ya - y[b]
            f = np.float64(pf[k])
            wx, wy = f * ex, f * ey
            dr += m[b] * ((ua - us[b]) * wx + (va - vs[b]) * wy)
            if scheme & DIFFUSION:
                r2 = ex * ex + ey * ey
                diff += vol[b] * (rhoa - rho[b]) * f * r2 / (r2 + eta2)
            if need_grad:
                du, dv = ua - u[b], va - v[b]
                vb = vol[b]
                g00 -= vb * du * wx
                g01 -= vb * du * wy
                g10 -= vb * dv * wx
                g11 -= vb * dv * wy
        drho[a] = dr + 2.0 * delta_ch * diff if scheme & DIFFUSION else dr
        if scheme & VISCOUS:
            if need_grad:
                grad[a, 0] = g00
                grad[a, 1] = g01
                grad[a, 2] = g10
                grad[a, 3] = g11
            dxx, dxy, dyy = g00, 0.5 * (g01 + g10), g11
            if scheme & VARIABLE_MU:
                mua = apparent_viscosity(strain_rate(dxx, dxy, dyy), rheo[0], rheo[1], rheo[2],
                                         rheo[3])
            else:
                mua = rheo[0]
            mu[a] = mua
            if scheme & STRESS:
                txx[a] = 2.0 * mua * dxx
                txy[a] = 2.0 * mua * dxy
                tyy[a] = 2.0 * mua * dyy
    mu_big = 0.0
    if scheme & VISCOUS:
        for a in range(nf):
            mu_big = max(mu_big, mu[a])
    return mu_big


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def momentum(nf, x, y, period, u, v, us, vs, rho, p, m, txx, txy, tyy, h, c_sound, alpha,
             eta2, gx, gy, count, nbr, pf, off, mu, dudt, dvdt, scheme):
    """Pass 2: acceleration of fluid particles (stress divergence, artificial viscosity, g).

    Viscous terms per ``scheme``: with STRESS, the viscous stress T in the stress form (the
    paper's); otherwise (and not IMPLICIT, where ``implicit`` applies it) Morris et al.'s
    (1997) form with variable viscosity,
    sum_b m_b mu_ab (x_ab . grad W) u_ab / (rho_a rho_b (r^2 + eta^2)), which sees the odd-even
    velocity modes that the stress form (two first derivatives) leaves undamped.
    mu_ab = 4 mu_a mu_b / (mu_a + mu_b), twice the harmonic mean, carries the shear stress
    across a pair as a finite-volume flux would: the arithmetic mean lets a capped plug
    particle (mu_max) drag its sheared neighbour (measured on poiseuille_bingham with n = 1/3:
    L2 error 15.6 % arithmetic, 4.2 % harmonic). ``mu`` holds the viscosity of every particle
    (ghosts: their parent's). ``us, vs`` give the approach velocity u_ab . x_ab of the
    artificial viscosity and the wall clip (see ``continuity_and_gradient``); ``u, v`` the
    viscous term.
    """
    inv_rho = reciprocals(rho)
    visc = -alpha * c_sound * h
    for a in prange(nf):
        # in the loop, not before it: see ``gradient_needed``
        stress = (scheme & VISCOUS) != 0 and (scheme & STRESS) != 0
        laplacian = (scheme & VISCOUS) != 0 and (scheme & (STRESS | IMPLICIT)) == 0
        xa, ya, ua, va, ra, ira = x[a], y[a], u[a], v[a], rho[a], inv_rho[a]
        pa = p[a]
        sxa, sya, sxya = -pa, -pa, 0.0
        if stress:
            sxa += txx[a]
            sya += tyy[a]
            sxya = txy[a]
        ax = 0.0
        ay = 0.0
        row = np.uint64(off[a])
        for q in range(count[a]):
            k = row + np.uint64(q)
            b = np.uint32(nbr[k])  # unsigned: see ``continuity_and_gradient``
            dx, dy = min_image(xa - x[b], period), ya - y[b]
            f = np.float64(pf[k])
            wx, wy = f * dx, f * dy
            rb = rho[b]
            mb = m[b]
            kab = mb * ira * inv_rho[b]
            vr = (ua - us[b]) * dx + (va - vs[b]) * dy
            pb = p[b]
            if b >= np.uint32(nf) and vr < 0.0 and pa + pb < 0.0:
                pb = -pa  # a wall does not pull a particle that moves into it
            r2 = dx * dx + dy * dy
            # computed for every pair and zero for those that separate: whether a pair
            # approaches is random from one to the next, a branch on it was mispredicted
            pi_ab = visc * min(vr, 0.0) / ((r2 + eta2) * 0.5 * (ra + rb))
            sxx = (sxa - pb) * kab - mb * pi_ab
            syy = (sya - pb) * kab - mb * pi_ab
            if stress:
                sxx += txx[b] * kab
                syy += tyy[b] * kab
                sxy = (sxya + txy[b]) * kab
                ax += sxx * wx + sxy * wy
                ay += sxy * wx + syy * wy
            else:
                ax += sxx * wx
                ay += syy * wy
            if laplacian:
                if scheme & VARIABLE_MU:
                    musum = mu[a] + mu[b]
                    mab = 4.0 * mu[a] * mu[b] / musum if musum > 0.0 else 0.0
                else:  # one viscosity for all: 4 mu mu / (2 mu), without its division
                    mab = 2.0 * mu[a]
                lv = kab * mab * f * r2 / (r2 + eta2)
                ax += lv * (ua - u[b])
                ay += lv * (va - v[b])
        dudt[a] = ax + gx
        dvdt[a] = ay + gy
