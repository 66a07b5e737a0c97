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
instead detaches a collapsing column from its wall (measured). Pairs whose line of sight
crosses a solid obstacle from one side face to the other are skipped (a thin wall is thinner
than the kernel support; see ``blocked``); only pairs where both ends are flagged near an
obstacle are tested. The pairs are found once per step (``pair_list``) and every pass reads
them.

Every kernel takes the scene's switch word ``scheme`` (``sph.scheme``), a compile-time
constant in the step loop, and computes only the terms that are on.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .kernel import grad_factor, sigma2d
from .neighbours import min_image
from .rheology import apparent_viscosity, strain_rate
from .scheme import DIFFUSION, IMPLICIT, OBSTACLES, STRESS, VARIABLE_MU, VISCOUS


@njit(cache=True, inline="always")
def crosses_rect(ax, ay, bx, by, rects, i):
    """True if the open segment a-b passes through the interior of rectangle ``rects[i]``
    (Liang-Barsky). The row is read element by element: a row view, ``rects[i]``, costs a
    reference count taken and dropped, two calls, per pair and rectangle."""
    eps = 1e-9
    x0, y0 = rects[i, 0] + eps, rects[i, 1] + eps
    x1, y1 = rects[i, 2] - eps, rects[i, 3] - eps
    dx, dy = bx - ax, by - ay
    t0, t1 = 0.0, 1.0
    for k in range(4):
        if k == 0:
            pk, qk = -dx, ax - x0
        elif k == 1:
            pk, qk = dx, x1 - ax
        elif k == 2:
            pk, qk = -dy, ay - y0
        else:
            pk, qk = dy, y1 - ay
        if pk == 0.0:
            if qk < 0.0:
                return False
        else:
            t = qk / pk
            if pk < 0.0:
                if t > t1:
                    return False
                if t > t0:
                    t0 = t
            else:
                if t < t0:
                    return False
                if t < t1:
                    t1 = t
    return t0 < t1


@njit(cache=True, inline="always")
def blocked(a, b, near, anchor, rects):
    """Whether the pair (a, b) sees each other through an obstacle: the segment between the
    two anchors crosses its interior from one side face to the other (it spans the thickness).

    A pair that only cuts a top corner, one end beside a side face and the other above the
    top, is kept: the fluid wraps round the corner, and cutting such a pair while its kernel
    weight is large (a particle turning over the corner) leaves its contribution to the
    continuity sum behind in its neighbour's density, which then ratchets up (measured on
    slope20_h5 at dx = 1 cm: rho/rho0 = 1.2 at the face below the corner).
    """
    if near[a] == 0 or near[b] == 0:  # most pairs, far from any obstacle: predictable
        return False
    ax, ay, bx, by = anchor[a, 0], anchor[a, 1], anchor[b, 0], anchor[b, 1]
    for k in range(rects.shape[0]):
        if (min(ax, bx) <= rects[k, 0] + 1e-9 and max(ax, bx) >= rects[k, 2] - 1e-9
                and crosses_rect(ax, ay, bx, by, rects, k)):
            return True
    return False


@njit(cache=True, inline="always")
def drop_blocked(a, k, row, cap, near, anchor, rects, nbr, pf):
    """Remove from a's first k pairs (at ``row``, unsigned, of the flat list; ``cap`` slots)
    those ``blocked`` by an obstacle, keeping the order; returns the new count (a row past
    its capacity has overflowed: left for the caller).

    A pass of its own over the kept pairs of a particle near an obstacle, for both lists
    (``pair_list``, ``verlet.pair_filter``): inside the candidate loop, the obstacle test kept
    a dozen registers busy and made the loop spill to the stack for every candidate
    (slope20_h5, dx = 6 mm, t = 3 s, 2 threads).
    """
    if near[a] == 0 or k > cap:
        return k
    kept = 0
    for j in range(k):
        b = nbr[row + np.uint64(j)]
        if not blocked(a, b, near, anchor, rects):
            nbr[row + np.uint64(kept)] = b
            pf[row + np.uint64(kept)] = pf[row + np.uint64(j)]
            kept += 1
    return kept


@njit(cache=True)
def near_flags(anchor, rects, reach):
    """1 where an anchor lies within ``reach`` of an obstacle rectangle."""
    out = np.zeros(anchor.shape[0], dtype=np.int8)
    for i in range(anchor.shape[0]):
        for k in range(rects.shape[0]):
            if (rects[k, 0] - reach < anchor[i, 0] < rects[k, 2] + reach
                    and anchor[i, 1] < rects[k, 3] + reach):
                out[i] = 1
    return out


@njit(cache=True)
def obstacle_anchors(x, y, ghosts, rects, reach, scheme):
    """Anchors of the pair test ``blocked`` (fluid: the particle; ghost: its wall point) and
    the flags of those within ``reach`` of an obstacle; empty without obstacles."""
    if not (scheme & OBSTACLES):
        return np.zeros((0, 2)), np.zeros(0, dtype=np.int8)
    nf = x.shape[0]
    anchor = np.empty((nf + ghosts.shape[0], 2))
    for i in range(nf):
        anchor[i, 0], anchor[i, 1] = x[i], y[i]
    for k in range(ghosts.shape[0]):
        anchor[nf + k, 0], anchor[nf + k, 1] = ghosts[k, 7], ghosts[k, 8]
    return anchor, near_flags(anchor, rects, reach)


MAX_PAIRS = 64  # neighbours within 2h: 20 on the initial lattice, ~30 at 40 % compression


@njit(cache=True, parallel=True, inline="always")
def strided_rows(nf, width, off):
    """Row starts ``off[a] = a * width`` (``nf + 1`` of them): rows of one fixed capacity, for
    a list whose counts are not known before it is filled.

    The kernels index a flat list as ``np.uint64(off[a]) + np.uint64(q)``, q counted from 0:
    an index whose sign the compiler cannot see gets a negative-index wraparound test per
    access, which also kept ``pair_weights`` from vectorising (slope20_h5, 2.5k particles,
    1 thread, Intel VM: the Verlet filter took 95 ns per fluid particle so, 57 unsigned, 59
    with the rows of a 2D array before).
    """
    for a in prange(nf + 1):
        off[a] = a * width


@njit(cache=True, inline="always")
def _scan(a, xa, ya, lo, hi, xs, ys, order, period, reach2, row, cap, nbr, pf, k,
          index_only):
    """Append the neighbours of a among sorted slots lo..hi-1 to its row (at ``row`` of the
    flat list, ``cap`` slots); returns the new count."""
    for kk in range(lo, hi):
        dx = min_image(xa - xs[kk], period)
        dy = ya - ys[kk]
        r2 = dx * dx + dy * dy
        b = order[kk]
        # a candidate may sit on a right now (a particle on its own image); a pair may not
        near_enough = (r2 < reach2) & (b != a) if index_only else (r2 < reach2) & (r2 > 0.0)
        k = keep_pair(b, r2, near_enough, k, row, cap, nbr, pf, not index_only)
    return k


@njit(cache=True, inline="always")
def keep_pair(b, r2, keep, k, row, cap, nbr, pf, geometry):
    """Write b, at squared distance r2, after the k pairs of the row at ``row`` (unsigned) of
    the flat list, which has ``cap`` slots; the row grows only if ``keep``. Returns the new
    count (``cap`` or more: overflow, the last slot overwritten, and the caller must stop).
    With ``geometry``, r2 is stored in ``pf``, which ``pair_weights`` then turns into the
    kernel factors of the whole row; pairs seen through an obstacle are removed before that
    (``drop_blocked``).

    Whether a candidate is kept is random from one to the next, so it is not a branch: the
    slot is written either way (on slope20_h5, dx = 6 mm, t = 0.6 s, 1 thread, the Verlet
    filter went from 317 to 145 ns per particle, ghosts counted, with this and
    ``pair_weights``).
    """
    j = row + np.uint64(min(k, cap - 1))
    nbr[j] = b
    if geometry:
        pf[j] = r2
    return k + 1 if keep else k


@njit(cache=True, inline="always")
def pair_weights(row, cap, k, pf, inv_h, kfac):
    """(dW/dr) / r of the first k pairs of the row at ``row`` (unsigned; ``cap`` slots), in
    float32, in place of their squared distances.

    A loop of its own, without branches: the square root and the division are most of a pair's
    cost, and here they vectorise (slope20_h5, dx = 6 mm, t = 0.6 s, 1 thread: the Verlet
    filter took 276-302 ns per fluid particle with the factors computed in its own loop,
    183-191 with this one).
    """
    for q in range(min(k, cap)):
        j = row + np.uint64(q)
        pf[j] = grad_factor(math.sqrt(pf[j]), inv_h, kfac)


@njit(cache=True, parallel=True, inline="always")
def pair_list(nf, x, y, h, grid, start, order, xs, ys, near, anchor, rects, nbr, pf, count,
              off, scheme, reach=0.0):
    """Neighbours of each fluid particle a within the support 2h that it sees (not through an
    obstacle): ``nbr[off[a]:off[a] + count[a]]`` (a flat list: row a may hold up to
    ``off[a + 1] - off[a]``), with (dW/dr) / r (``pair_weights``) at the same places of
    ``pf``. The passes take x_a - x_b from the positions: stored, the separations were two
    more float32 arrays that the list wrote and every pass read, which outgrow the caches at
    large N. The caller lays out the rows (``strided_rows``, or a Verlet list's: see
    ``verlet.pair_filter``).

    With ``reach`` > 0, the candidates of a Verlet list instead (``sph.verlet``): only the
    indices of every particle within ``reach``, the obstacle test left to each step.

    ``xs, ys`` are the coordinates in cell order (``xs[k] = x[order[k]]``): the three cells of
    a row of the 3 x 3 block are consecutive in that order, so each row is one contiguous scan
    (a periodic grid wraps the row ends into separate scans). Returns the largest neighbour
    count (as many as a row holds, or more, means overflow: the candidates scanned after the
    row filled overwrote its last slot, and the caller must stop).
    """
    index_only = reach > 0.0
    reach2 = reach * reach if index_only else 4.0 * h * h
    x0, y0, sx, sy = grid[0], grid[1], grid[2], grid[3]
    ncx, ncy, period = int(grid[4]), int(grid[5]), grid[6]
    inv_h, kfac = np.float32(1.0 / h), np.float32(sigma2d(h) / h)
    for a in prange(nf):
        xa, ya = x[a], y[a]
        row, cap = np.uint64(off[a]), off[a + 1] - off[a]
        ix = min(max(int((xa - x0) / sx), 0), ncx - 1)
        iy = min(max(int((ya - y0) / sy), 0), ncy - 1)
        k = 0
        wrap = period > 0.0 and (ix == 0 or ix == ncx - 1)
        for jy in range(max(iy - 1, 0), min(iy + 2, ncy)):
            crow = jy * ncx
            for sg in range(3 if wrap else 1):  # one call site: each inlined copy costs compile
                if wrap:
                    c = crow + (ix - 1 + sg) % ncx
                    lo, hi = start[c], start[c + 1]
                else:
                    lo, hi = start[crow + max(ix - 1, 0)], start[crow + min(ix + 1, ncx - 1) + 1]
                k = _scan(a, xa, ya, lo, hi, xs, ys, order, period, reach2, row, cap, nbr, pf,
                          k, index_only)
        if not index_only:
            if scheme & OBSTACLES:
                k = drop_blocked(a, k, row, cap, near, anchor, rects, nbr, pf)
            pair_weights(row, cap, k, pf, inv_h, kfac)
        count[a] = k
    return largest(count, nf)


@njit(cache=True, inline="always")
def largest(count, nf):
    """The largest of ``count[:nf]`` (0 if empty)."""
    most = 0
    for a in range(nf):
        most = max(most, count[a])
    return most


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
        row = np.uint64(off[a])  # unsigned indices: see ``strided_rows``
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


@njit(cache=True, parallel=True)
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
