"""Verlet neighbour lists (sph.verlet): the ghost pool refreshed at moved positions is the fresh
ghost table, and a run with a skin is the run without one up to rounding."""
from __future__ import annotations

import numpy as np
import pytest

from compare import cases
from compare.case import CaseError
from compare.sph_adapter import probes_of, scene_of
from sph import stepper as st
from sph.ghosts import ghost_table, make_ghosts, refresh_ghosts
from sph.solver import Solver


def _solver(name: str, overrides: dict) -> Solver:
    case = cases.get(name, {"sph.threads": 1, "run.snapshot_interval": 0.0, **overrides})
    return Solver(scene_of(case), probes_of(case), threads=1)


def test_pool_refreshed_after_moves_is_the_fresh_ghost_table():
    """Particles of the flume (bed, walls, obstacle corners) moved by up to the margin: the
    table refreshed from the pool equals, row for row, the one built from scratch there."""
    s = _solver("slope20_h5", {"sph.dx": 0.01, "run.t_end": 0.01})
    walls = {"segments": s.walls[0], "concave": s.walls[1], "convex": s.walls[2]}
    support, margin = 2.0 * s.h, 0.25 * s.h
    # particles crowded around the obstacle and the bed, where images appear and vanish
    rng = np.random.default_rng(1)
    x = np.concatenate([s.x, rng.uniform(0.95, 1.06, 400)])
    y = np.concatenate([s.y, rng.uniform(0.0, 0.08, 400)])
    keep = ~((x > 1.0) & (x < 1.01) & (y < 0.05))  # none inside the obstacle
    x, y = x[keep], y[keep]
    pool = ghost_table(x, y, len(x), walls["segments"], walls["concave"], walls["convex"],
                      support, margin)
    for trial in range(5):
        ang = rng.uniform(0, 2 * np.pi, len(x))
        r = margin * np.sqrt(rng.uniform(0, 1, len(x)))
        xm, ym = x + r * np.cos(ang), y + r * np.sin(ang)
        slot = np.empty(pool.shape[0], dtype=np.int64)
        got = refresh_ghosts(pool, xm, ym, walls["segments"], walls["concave"], walls["convex"],
                             support, slot)
        want = make_ghosts(xm, ym, len(xm), walls, support)
        assert got.shape == want.shape and got.shape[0] > 100
        np.testing.assert_array_equal(got, want)
        live = slot[slot >= 0]
        np.testing.assert_array_equal(live, np.arange(got.shape[0]))


@pytest.mark.parametrize("name, over, tol", [
    # obstacle, implicit viscosity: rounding may move the solver's stop by an iteration, so
    # the velocities agree to the solver's tolerance
    ("slope20_h5", {"sph.dx": 0.01, "run.t_end": 0.05}, st.SOLVE_TOL),
    ("dambreak_water", {"sph.dx": 0.01, "run.t_end": 0.05}, 1e-9),
])
def test_skin_changes_only_rounding(name, over, tol):
    """Same steps, same ghosts, the state equal to rounding: the pairs are the same, only their
    order within a particle's list differs. The list is rebuilt far less than every step."""
    fresh = _solver(name, {**over, "sph.neighbour_skin": 0.0})
    skin = _solver(name, {**over, "sph.neighbour_skin": 0.5})
    a, b = fresh.run(), skin.run()
    assert a.steps == b.steps > 100
    assert fresh.ghosts_last == skin.ghosts_last > 0
    assert fresh.cnt[st.REBUILDS] == 0
    assert 1 <= skin.cnt[st.REBUILDS] < a.steps / 4
    for q in ("x", "y", "u", "v"):
        va, vb = getattr(a, q), getattr(b, q)
        scale = np.abs(va).max()
        assert np.abs(va - vb).max() <= tol * scale, q
    np.testing.assert_allclose(a.rho, b.rho, rtol=tol)


@pytest.mark.parametrize("skin", [-0.1, 1.5])
def test_skin_out_of_range(skin):
    with pytest.raises(CaseError, match="neighbour_skin"):
        cases.get("slope20_h5", {"sph.neighbour_skin": skin})
