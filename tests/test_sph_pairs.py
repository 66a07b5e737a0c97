"""The pair list (sph.pairs) against a brute-force search: every particle within 2h, once,
with the cubic spline's (dW/dr) / r (Monaghan 1992, 2D normalisation 10 / (7 pi h^2)); in a
periodic box by the minimum image; and the obstacle's sight test, which drops a pair whose
line crosses a thin wall from face to face and keeps one that only cuts its top corner."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sph.ghosts import GHOST_COLS
from sph.neighbours import sorted_cells
from sph.pairs import MAX_PAIRS, obstacle_anchors, pair_list, strided_rows
from sph.scheme import OBSTACLES

H = 0.012


def _spline_factor(r: float, h: float) -> float:
    """(dW/dr) / r of the 2D cubic spline, from W = 10 / (7 pi h^2) f(r / h) with
    f = 1 - 3/2 q^2 + 3/4 q^3 (q < 1), 1/4 (2 - q)^3 (1 <= q < 2)."""
    q = r / h
    dfdq = -3.0 * q + 2.25 * q * q if q < 1.0 else -0.75 * (2.0 - q) ** 2
    return 10.0 / (7.0 * math.pi * h * h) * dfdq / h / r


def _pairs(x, y, nf, period=0.0, rects=None, scheme=0):
    """The pair list of the first ``nf`` particles among all of (x, y), as {a: {b: factor}}."""
    rects = np.zeros((0, 4)) if rects is None else rects
    grid, start, order, xs, ys = sorted_cells(x, y, 2.0 * H, period)
    gh = np.zeros((len(x) - nf, GHOST_COLS))
    gh[:, 7], gh[:, 8] = x[nf:], y[nf:]  # a ghost's anchor: here the point itself
    anchor, near = obstacle_anchors(x[:nf], y[:nf], gh, rects, 2.0 * H, scheme)
    off = np.empty(nf + 1, dtype=np.int64)
    strided_rows(nf, MAX_PAIRS, off)
    nbr = np.zeros(nf * MAX_PAIRS, dtype=np.int32)
    pf = np.zeros(nf * MAX_PAIRS, dtype=np.float32)
    count = np.zeros(nf, dtype=np.int64)
    most = pair_list(nf, x, y, H, grid, start, order, xs, ys, near, anchor, rects, nbr, pf,
                     count, off, scheme)
    assert most < MAX_PAIRS
    rows = {}
    for a in range(nf):
        row = [(int(nbr[k]), float(pf[k])) for k in range(off[a], off[a] + count[a])]
        assert len({b for b, _ in row}) == len(row)  # no pair twice
        rows[a] = dict(row)
    return rows


def _brute_force(x, y, nf, period=0.0):
    rows = {}
    for a in range(nf):
        dx = x[a] - x
        if period > 0.0:
            dx -= period * np.round(dx / period)
        r = np.hypot(dx, y[a] - y)
        rows[a] = {int(b): _spline_factor(r[b], H) for b in np.flatnonzero((r < 2 * H) & (r > 0))}
    return rows


def _scatter(n, width, height, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.0, width, n), rng.uniform(0.0, height, n)


@pytest.mark.parametrize("period", [0.0, 0.15])
def test_the_pairs_are_every_neighbour_within_2h(period):
    """300 scattered points, the last 50 neighbours only (as ghosts are): the same pairs as
    the brute-force search, with the spline's factor to float32's precision."""
    x, y = _scatter(300, 0.15, 0.1, seed=7)
    nf = 250
    got, want = _pairs(x, y, nf, period), _brute_force(x, y, nf, period)
    assert sum(len(r) for r in want.values()) > 10 * nf  # a real neighbourhood, not a few
    # float32 factors: 1e-6 relative, or float32's epsilon of their largest magnitude (r -> 0)
    # near 2h, where the factor vanishes as (2 - q)^2 (measured: 6.6e-9 of it at worst)
    scale = np.finfo(np.float32).eps * abs(_spline_factor(1e-9, H))
    for a in range(nf):
        assert got[a].keys() == want[a].keys()
        for b, f in want[a].items():
            assert got[a][b] == pytest.approx(f, rel=1e-6, abs=scale)


def test_a_thin_wall_hides_the_pairs_across_it_and_only_those():
    """A 4 mm wall, 5 cm high, between x = 0.100 and 0.104: pairs facing each other through it
    are dropped; pairs on one side, over its top, or cutting only its top corner (one end
    beside a face, the other above the top: the fluid wraps round it) are kept."""
    rects = np.array([[0.100, 0.0, 0.104, 0.05]])
    x = np.array([0.095, 0.109, 0.095, 0.103, 0.097, 0.095, 0.109])
    y = np.array([0.044, 0.044, 0.034, 0.056, 0.040, 0.056, 0.056])
    got = _pairs(x, y, len(x), rects=rects, scheme=OBSTACLES)
    want = _brute_force(x, y, len(x))
    for a, b, seen in ((0, 1, False), (2, 1, False),  # through the wall
                       (0, 2, True),  # the same side
                       (4, 3, True),  # the top corner only
                       (5, 6, True)):  # over the top
        assert b in want[a] and a in want[b]  # within 2h: only the wall can hide them
        assert (b in got[a], a in got[b]) == (seen, seen), (a, b)
    # without the obstacle switch the wall is not looked at
    assert 1 in _pairs(x, y, len(x), rects=rects, scheme=0)[0]
