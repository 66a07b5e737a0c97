"""Cell-list neighbour search, O(N): particles binned in square cells of side >= 2h.

The grid is an array (x0, y0, sx, sy, ncx, ncy, period) made by ``make_grid``;
``build_cells`` sorts particle indices by cell (a counting sort, O(N)); the force loops then
visit the 3 x 3 block of cells around each particle. In a periodic direction the cells wrap
around and distances use the minimum image.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def build_cells(x, y, n, grid):
    """Counting sort of particles 0..n-1 by cell.

    Returns ``(cell_of, start, order)``: particle i lies in cell ``cell_of[i]``; the particles
    of cell c are ``order[start[c]:start[c + 1]]``.
    """
    x0, y0, sx, sy = grid[0], grid[1], grid[2], grid[3]
    ncx, ncy = int(grid[4]), int(grid[5])
    cell_of = np.empty(n, dtype=np.int64)
    counts = np.zeros(ncx * ncy + 1, dtype=np.int64)
    for i in range(n):
        ix = int((x[i] - x0) / sx)
        iy = int((y[i] - y0) / sy)
        ix = min(max(ix, 0), ncx - 1)
        iy = min(max(iy, 0), ncy - 1)
        c = iy * ncx + ix
        cell_of[i] = c
        counts[c + 1] += 1
    start = np.cumsum(counts)
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cell_of[i]
        order[fill[c]] = i
        fill[c] += 1
    return cell_of, start, order


@njit(cache=True)
def column_order(x, y, cell, period):
    """The particles in cell order, column by column (cells of side >= ``cell``, x-major; a
    counting sort, O(N)): neighbours then sit close together in memory.

    A flume's particles start in such an order (lattice columns), but the shear flow lets the
    surface overtake the bed, so that a particle's neighbours spread over the arrays: at t = 2
    s of slope20_h5 (dx = 6 mm), put back in this order, a step took 0.875 instead of 1.024
    ms on 2 threads (1.66 against 1.73 on 1), and a random order 1.13.
    """
    grid = make_grid(x, y, cell, period)
    # build_cells' counting sort on the transposed grid: its rows are then the columns
    columns = np.array([grid[1], grid[0], grid[3], grid[2], grid[5], grid[4], 0.0])
    _, _, order = build_cells(y, x, x.shape[0], columns)
    return order


@njit(cache=True, inline="always")
def neighbour_cell(c, di, dj, grid):
    """Index of the cell offset by (di, dj) from cell c, or -1 outside a non-periodic grid."""
    ncx, ncy = int(grid[4]), int(grid[5])
    ix = c % ncx + di
    iy = c // ncx + dj
    if iy < 0 or iy >= ncy:
        return -1
    if grid[6] > 0.0:
        ix = ix % ncx
    elif ix < 0 or ix >= ncx:
        return -1
    return iy * ncx + ix


@njit(cache=True, inline="always")
def min_image(dx, period):
    """Minimum-image separation in a periodic direction (period 0: unchanged)."""
    if period > 0.0:
        dx -= period * math.floor(dx / period + 0.5)
    return dx


@njit(cache=True)
def make_grid(X, Y, cell, period):
    """Cell grid (x0, y0, sx, sy, ncx, ncy, period) covering all particles, cells >= cell."""
    y0 = Y.min() - 1e-9
    ncy = max(1, int(math.floor((Y.max() - y0) / cell)) + 1)
    if period > 0.0:
        ncx = max(3, int(math.floor(period / cell)))
        return np.array([0.0, y0, period / ncx, cell, ncx, ncy, period])
    x0 = X.min() - 1e-9
    ncx = max(1, int(math.floor((X.max() - x0) / cell)) + 1)
    return np.array([x0, y0, cell, cell, ncx, ncy, 0.0])


@njit(cache=True)
def sorted_cells(x, y, cell, period):
    """Grid of cells >= ``cell`` over all particles, its cell lists (``build_cells``) and the
    coordinates in cell order (``xs[k] = x[order[k]]``)."""
    grid = make_grid(x, y, cell, period)
    _, start, order = build_cells(x, y, x.shape[0], grid)
    xs, ys = np.empty(x.shape[0]), np.empty(x.shape[0])
    for k in range(x.shape[0]):
        xs[k], ys[k] = x[order[k]], y[order[k]]
    return grid, start, order, xs, ys
