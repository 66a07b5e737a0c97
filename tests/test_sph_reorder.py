"""Particles put back in column order (``neighbours.column_order``, ``stepper.reorder``): a
permutation that sorts them by cell column, then by cell within it, and moves every
per-particle array alike. In a run it happens at the Verlet list's rebuilds; the ids say where
each particle came from (tests/test_sph_verlet.py compares runs particle by particle)."""
import numpy as np

from sph.neighbours import column_order
from sph.stepper import reorder


def test_column_order_sorts_by_column_then_cell():
    rng = np.random.default_rng(3)
    x, y = rng.uniform(0.0, 3.0, 500), rng.uniform(0.0, 0.2, 500)
    cell = 0.0144
    order = column_order(x, y, cell, 0.0)
    assert np.array_equal(np.sort(order), np.arange(500))
    ix = np.floor((x[order] - x.min() + 1e-9) / cell)
    iy = np.floor((y[order] - y.min() + 1e-9) / cell)
    key = ix * (iy.max() + 1) + iy
    assert np.all(np.diff(key) >= 0)
    for k in np.unique(key):  # stable: within a cell, the old order
        assert np.all(np.diff(order[key == k]) > 0)


def test_column_order_wraps_in_a_periodic_direction():
    x = np.array([0.05, 0.95, 0.5, 0.15])
    y = np.zeros(4)
    order = column_order(x, y, 0.1, 1.0)
    assert list(x[order]) == sorted(x)


def test_reorder_moves_every_array_alike():
    n = 6
    order = np.array([3, 0, 5, 1, 4, 2])
    base = np.arange(n, dtype=float)
    arrays = [base + 10 * k for k in range(7)]
    du, dv = np.vstack([base, base + 100]), np.vstack([base + 200, base + 300])
    ids = np.arange(n, dtype=np.int64)
    reorder(order, *arrays, du, dv, ids)
    for k, arr in enumerate(arrays):
        assert np.array_equal(arr, order + 10.0 * k)
    assert np.array_equal(du, np.vstack([order, order + 100.0]))
    assert np.array_equal(dv, np.vstack([order + 200.0, order + 300.0]))
    assert np.array_equal(ids, order)
