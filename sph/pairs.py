"""The pair list: each fluid particle's neighbours within the kernel support 2h that it sees.

Found from a cell grid (``pair_list``; the cells from ``neighbours.sorted_cells``), either
every step or, as candidates within 2h plus a skin, at a Verlet list's builds
(``sph.verlet``, which filters them each step with ``keep_pair`` and ``pair_weights``).
The list is flat, in rows of known capacity (``strided_rows`` or the candidates' rows), and
holds the neighbour's index and the kernel factor (dW/dr) / r in float32; the passes of
``sph.forces`` take the separations from the positions.

Pairs whose line of sight crosses a solid obstacle from one side face to the other are
dropped (a thin wall is thinner than the kernel support; see ``blocked``); only pairs where
both ends are flagged near an obstacle (``obstacle_anchors``) are tested.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .kernel import grad_factor, sigma2d
from .neighbours import min_image
from .scheme import OBSTACLES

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
