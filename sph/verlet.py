"""Verlet neighbour lists with a skin (Verlet 1967; Allen & Tildesley 2017, sec. 5.3).

Building the pair list from the cell grid at every step (``pairs.pair_list``) scans the
3 x 3 block of 2h cells, about 46 candidates for 16 neighbours: it was 35-40 % of a flume step
(measured on slope20_h5, dx = 6 mm). A Verlet list keeps, for each fluid particle, the
candidates within 2h + s, found once in cells of side 2h + s (``build``), and each step only
filters them down to the pairs within 2h (``pair_filter``). The list stays complete while no
particle has moved more than s/2 since it was built: two particles now closer than 2h were
then closer than 2h + s (``moved_beyond`` tells when to build again).

Ghosts are images, not fixed particles: the list holds a pool of every image that can appear
while particles move less than s/2 (``ghosts.ghost_table``, each bound of the image test
widened by s/2), and each step takes its ghost table from the pool, redoing each image's test
at the current positions (``ghosts.refresh_ghosts``). The step's ghost arrays keep the pool's
rows (an image that is gone sits far away, where no pair finds it), so a candidate's index is
its row. A step therefore sees the same ghosts and the same pairs as a fresh build; only the
ghosts' indices and the order of the pairs within a particle's list, and so the rounding of
its sums, differ.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .ghosts import ghost_table, refresh_ghosts, with_ghosts
from .kernel import sigma2d
from .neighbours import min_image, sorted_cells
from .pairs import (drop_blocked, keep_pair, largest, obstacle_anchors, pair_list, pair_weights,
                    strided_rows)
from .scheme import FASTMATH, OBSTACLES

MAX_CANDIDATES = 96  # within 2.3 h: 21 on the flume at dx = 6 mm, 52 at most at t = 5 s


@njit(cache=True, parallel=True)
def build(x, y, h, skin, period, segments, concave, convex):
    """Candidates of each fluid particle within 2h + ``skin``: returns the ghost pool, the
    flat candidate list ``cand`` (fluid indices, then nf + k for pool entry k), its row starts
    ``off`` (row a is ``cand[off[a]:off[a + 1]]``) and the largest candidate count.

    The rows are found in rows of fixed capacity (``MAX_CANDIDATES``, or, if a row fills them,
    found again one wider than the longest: a compressed corner, where a particle sees the fluid
    and the images of two walls, or a wide skin), then packed end to end: every step's pair
    list then shares the packed rows (a pair is a candidate), so the filter and every pass
    stream dense arrays. In rows of 96 candidates and 64 pairs (about 20 used), the filter
    cost twice as much per particle at 160k particles as at 2.5k (slope20_h5, explicit,
    1 thread, in the first steps, Intel VM: 102 against 47 ns per fluid particle; 51 with
    rows of 24; packed, 73 at 160k).
    """
    nf = x.shape[0]
    support = 2.0 * h
    pool = ghost_table(x, y, nf, segments, concave, convex, support, 0.5 * skin)
    n = nf + pool.shape[0]
    px, py = np.empty(n), np.empty(n)
    px[:nf] = x
    py[:nf] = y
    px[nf:] = pool[:, 0]
    py[nf:] = pool[:, 1]
    grid, start, order, xs, ys = sorted_cells(px, py, support + skin, period)
    ncand = np.empty(nf, dtype=np.int64)
    wide_off = np.empty(nf + 1, np.int64)
    width = MAX_CANDIDATES
    while True:  # a row found as long as the width: again, in rows wider than the longest
        wide = np.empty(nf * width, dtype=np.int32)
        strided_rows(nf, width, wide_off)
        most = pair_list(nf, px, py, h, grid, start, order, xs, ys, np.zeros(0, dtype=np.int8),
                         np.zeros((0, 2)), np.zeros((0, 4)), wide, np.empty(0, dtype=np.float32),
                         ncand, wide_off, 0, support + skin)
        if most < width:  # a full row's last slot takes the writes of the candidates after
            break
        width = most + 1
    off = np.zeros(nf + 1, dtype=np.int64)
    for a in range(nf):
        off[a + 1] = off[a] + ncand[a]
    cand = np.empty(off[nf], dtype=np.int32)
    for a in prange(nf):
        w, o = wide_off[a], off[a]
        for q in range(ncand[a]):
            cand[o + q] = wide[w + q]
    return pool, cand, off, most


@njit(cache=True, parallel=True)
def moved_beyond(x, y, x_ref, y_ref, limit, period):
    """Whether a particle lies farther than ``limit`` from where it was at the last build
    (a parallel count rather than a serial scan that stops at the first: on most steps no
    particle has, and the whole arrays are read either way)."""
    lim2 = limit * limit
    far = 0
    for i in prange(x.shape[0]):
        dx = min_image(x[i] - x_ref[i], period)
        dy = y[i] - y_ref[i]
        far += 1 if dx * dx + dy * dy > lim2 else 0
    return far > 0


@njit(cache=True, parallel=True, inline="always")
def pair_filter(nf, x, y, h, period, cand, coff, near, anchor, rects, nbr, pf, count, scheme):
    """The pair list of ``pairs.pair_list`` from the candidates: those within 2h, not seen
    through an obstacle (tested once the row is found: ``drop_blocked``), in the rows of the
    candidate list, which the passes then read through ``coff`` (a pair is a candidate, so a
    row cannot overflow; ``nbr`` and ``pf`` must hold ``coff[nf]`` entries). Ghost
    candidates index the pool's rows, which ``x, y`` hold (a gone image far away). Returns
    the largest neighbour count."""
    support2 = 4.0 * h * h
    inv_h, kfac = np.float32(1.0 / h), np.float32(sigma2d(h) / h)
    for a in prange(nf):
        xa, ya = x[a], y[a]
        row, cap = np.uint64(coff[a]), coff[a + 1] - coff[a]  # see ``pairs.strided_rows``
        k = 0
        for q in range(cap):
            ub = np.uint32(cand[row + np.uint64(q)])  # unsigned: no wraparound per gather
            dx = min_image(xa - x[ub], period)
            dy = ya - y[ub]
            r2 = dx * dx + dy * dy
            k = keep_pair(ub, r2, (r2 < support2) & (r2 > 0.0), k, row, cap, nbr, pf, True)
        if scheme & OBSTACLES:
            k = drop_blocked(a, k, row, cap, near, anchor, rects, nbr, pf)
        pair_weights(row, cap, k, pf, inv_h, kfac)
        count[a] = k
    return largest(count, nf)


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def neighbourhood_from_list(pool, cand, coff, slot, x, y, u, v, rho, m, h, period, gx, gy,
                            rho0, p0, c2, segments, concave, convex, rects, nbr, pf, count,
                            scheme):
    """This step's ghosts (the pool's rows: ``ghosts.refresh_ghosts``), combined arrays
    (fluid first) and pair list from a Verlet list; returns them with the number of live
    ghosts and the largest neighbour count."""
    support = 2.0 * h
    gh, live = refresh_ghosts(pool, x, y, segments, concave, convex, support, slot)
    X, Y, U, V, R, P, M = with_ghosts(x, y, u, v, rho, m, gh, gx, gy, rho0, p0, c2)
    anchor, near = obstacle_anchors(x, y, gh, rects, support, scheme)
    most = pair_filter(x.shape[0], X, Y, h, period, cand, coff, near, anchor, rects, nbr, pf,
                       count, scheme)
    return gh, X, Y, U, V, R, P, M, live, most
