"""Verlet neighbour lists (sph.verlet): the ghost pool refreshed at moved positions is the fresh
ghost table, the pairs filtered from the list are those found in the cells, and a run with a
skin is the run with the list rebuilt at every step up to rounding, however it is cut into
calls."""
from __future__ import annotations

import pickle

import numpy as np
import pytest

from compare import cases
from compare.case import CaseError
from compare.sph_adapter import probes_of, scene_of
from sph import stepper as st
from sph import verlet
from sph.pairs import MAX_PAIRS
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
        got, n_live = refresh_ghosts(pool, xm, ym, walls["segments"], walls["concave"],
                                     walls["convex"], support, slot)
        want = make_ghosts(xm, ym, len(xm), walls, support)
        assert got.shape[0] == pool.shape[0] and n_live == want.shape[0] > 100
        live = slot >= 0
        assert 0 < live.sum() < len(live)  # some images are gone, some stay
        np.testing.assert_array_equal(got[live], want)
        np.testing.assert_array_equal(slot[live], np.arange(n_live))
        # a gone image sits where no particle can pair with it
        gone = got[~live]
        assert np.all(np.hypot(gone[:, 0, None] - xm, gone[:, 1, None] - ym) > 1e6)


def test_pairs_from_the_list_are_the_pairs_from_the_cells():
    """A list built at one position, particles then moved by up to half the skin: each
    particle's pairs filtered from it (neighbour, kernel factor) are the ones the
    cell scan finds at the new positions, ghosts included, obstacle pairs cut alike."""
    s = _solver("slope20_h5", {"sph.dx": 0.01, "run.t_end": 0.01})
    x, y, u, v, rho, m, _ = s._arrays()
    segments, concave, convex, rects = s.walls
    # particles crowded around the obstacle, where pairs are cut and images come and go
    rng = np.random.default_rng(2)
    keep = lambda px, py: ~((px > 0.995) & (px < 1.015) & (py < 0.055))
    xa, ya = rng.uniform(0.95, 1.06, 60), rng.uniform(0.005, 0.08, 60)
    xa, ya = xa[keep(xa, ya)], ya[keep(xa, ya)]
    x, y = np.concatenate([x, xa]), np.concatenate([y, ya])
    u, v = np.zeros_like(x), np.zeros_like(x)
    rho, m = np.full_like(x, rho[0]), np.full_like(x, m[0])
    prm, h = s.prm, s.h
    skin = prm[st.SKIN] * h
    work_list, work_cells = st.work_arrays(len(x)), st.work_arrays(len(x))
    pool, cand, coff, most = verlet.build(x, y, h, skin, prm[st.PERIOD], segments, concave,
                                          convex)
    assert most <= verlet.MAX_CANDIDATES
    assert coff[0] == 0 and np.all(np.diff(coff) >= 0) and coff[-1] == cand.shape[0]
    ang = rng.uniform(0, 2 * np.pi, len(x))
    r = 0.5 * skin * np.sqrt(rng.uniform(0, 1, len(x)))
    xm, ym = x + r * np.cos(ang), y + r * np.sin(ang)
    count, nbr, pf = work_list[:3]
    slot = np.empty(pool.shape[0], dtype=np.int64)
    got = verlet.neighbourhood_from_list(
        pool, cand, coff, slot, xm, ym, u, v, rho, m, h, prm[st.PERIOD], prm[st.GX],
        prm[st.GY], prm[st.RHO0], prm[st.P0], prm[st.C] ** 2, segments, concave, convex,
        rects, nbr, pf, count, s.scheme)
    want = st.fresh_pairs(xm, ym, u, v, rho, m, prm, segments, concave, convex, rects,
                          work_cells, s.scheme)
    nf, live = len(x), slot >= 0
    # the same ghosts, in the same order, the gone images of the pool apart
    np.testing.assert_array_equal(got[0][live], want[0])
    assert got[8] == want[0].shape[0]
    count_c, nbr_c, pf_c = work_cells[:3]
    off_c = want[-1]
    np.testing.assert_array_equal(count, count_c)
    np.testing.assert_array_equal(off_c, np.arange(len(x) + 1) * MAX_PAIRS)
    # a ghost's index in the list is its pool row; in the fresh table, its compact row
    row_of = slot[np.maximum(nbr - nf, 0)]
    rows = np.where(nbr >= nf, np.where(row_of >= 0, nf + row_of, -1), nbr)
    cut = 0
    for a in range(len(x)):
        k = count[a]
        assert k <= coff[a + 1] - coff[a]
        # the pairs fill the candidates' rows
        mine, theirs = slice(coff[a], coff[a] + k), slice(off_c[a], off_c[a] + k)
        assert np.all(rows[mine] >= 0)  # no gone image was paired
        i, j = np.argsort(rows[mine]), np.argsort(nbr_c[theirs])
        np.testing.assert_array_equal(rows[mine][i], nbr_c[theirs][j])
        # the step's filter is compiled with contracted multiply-adds (scheme.FASTMATH), the
        # cell scan called on its own is not: the float32 factors, a few operations each
        # rounded, agree to a few of float32's ulps (measured: 2)
        np.testing.assert_allclose(pf[mine][i], pf_c[theirs][j],
                                   rtol=4 * np.finfo(np.float32).eps)
        near = np.hypot(xm[a] - got[1], ym[a] - got[2]) < 2 * h
        cut += int(near.sum()) - 1 - k
    assert cut > 0  # some pairs were seen through the obstacle, and cut by both


def test_rows_longer_than_the_build_width_are_found_whole():
    """The widest skin on a crowd about ten times as dense as the lattice at the obstacle's
    foot, where a particle sees the fluid and the images of bed and face: rows longer than
    ``MAX_CANDIDATES`` (up to 338 here; they once overflowed the build) hold every candidate,
    fluid and pool images, within 2h + skin, as a brute-force search finds them."""
    s = _solver("slope20_h5", {"sph.dx": 0.01, "run.t_end": 0.01})
    segments, concave, convex, _ = s.walls
    rng = np.random.default_rng(3)
    xa, ya = rng.uniform(0.96, 0.9945, 150), rng.uniform(0.0005, 0.04, 150)
    x, y = np.concatenate([s.x, xa]), np.concatenate([s.y, ya])
    h, skin = s.h, 1.0 * s.h
    pool, cand, off, most = verlet.build(x, y, h, skin, s.prm[st.PERIOD], segments, concave,
                                         convex)
    assert most > verlet.MAX_CANDIDATES
    assert most == np.diff(off).max() and off[-1] == len(cand)
    px, py = np.concatenate([x, pool[:, 0]]), np.concatenate([y, pool[:, 1]])
    reach2 = (2.0 * h + skin) ** 2
    for a in np.flatnonzero(x > 0.9):
        near = np.flatnonzero((px - x[a]) ** 2 + (py - y[a]) ** 2 < reach2)
        np.testing.assert_array_equal(np.sort(cand[off[a]:off[a + 1]]), near[near != a])


@pytest.mark.parametrize("name, over, tol", [
    # obstacle, implicit viscosity: rounding may move the solver's stop by an iteration, so
    # the velocities agree to the solver's tolerance
    ("slope20_h5", {"sph.dx": 0.01, "run.t_end": 0.05}, st.SOLVE_TOL),
    ("dambreak_water", {"sph.dx": 0.01, "run.t_end": 0.05}, 1e-9),
])
def test_skin_changes_only_rounding(name, over, tol):
    """Same steps, same ghosts, the state equal to rounding: the pairs are the same, only their
    order within a particle's list differs. Without a skin the list is rebuilt at every step
    (every particle moves in every step), with one far less often."""
    fresh = _solver(name, {**over, "sph.neighbour_skin": 0.0, "sph.reorder": True})
    skin = _solver(name, {**over, "sph.neighbour_skin": 0.5, "sph.reorder": True})
    a, b = fresh.run(), skin.run()
    assert a.steps == b.steps > 100
    assert fresh.ghosts_last == skin.ghosts_last > 0
    assert fresh.cnt[st.REBUILDS] == a.steps
    assert 1 <= skin.cnt[st.REBUILDS] < a.steps / 4
    # with a skin (and sph.reorder) the particles are put back in column order at the list's
    # rebuilds; without one (rebuilt at every step) they keep the scene's: compared particle
    # by particle
    assert not np.array_equal(b.ids, np.arange(len(b.ids)))
    ia, ib = np.argsort(a.ids), np.argsort(b.ids)
    for q in ("x", "y", "u", "v"):
        va, vb = getattr(a, q)[ia], getattr(b, q)[ib]
        scale = np.abs(va).max()
        assert np.abs(va - vb).max() <= tol * scale, q
    np.testing.assert_allclose(a.rho[ia], b.rho[ib], rtol=tol)


def test_how_a_run_is_cut_into_calls_changes_no_bit():
    """The Verlet list and the implicit solve's start outlive a call of the step loop: 40 steps
    in 20 calls build the list at the same steps as in one call, and end on the same state.
    Particles removed between calls (as at the outflow) make the next step build again. With
    the particles reordered at the rebuilds too (``sph.reorder``)."""
    over = {"sph.dx": 0.01, "run.t_end": 0.5, "sph.reorder": True}
    one, many = _solver("slope20_h5", over), _solver("slope20_h5", over)
    for s in (one, many):  # the flow under way, the particles shuffled: for the reorder
        s.advance_to(1.0, 300)
        s._remove(np.random.default_rng(0).permutation(len(s.x)) == 0)  # (and a list rebuilt)
        s._take(np.random.default_rng(1).permutation(len(s.x)))
    shuffled = one.ids.copy()
    one.advance_to(1.0, 40)
    for _ in range(20):
        many.advance_to(1.0, 2)
    assert one.steps == many.steps == 340
    assert one.cnt[st.REBUILDS] == many.cnt[st.REBUILDS] < 170
    assert one.cnt[st.ITERS] == many.cnt[st.ITERS] > 0
    for q in ("x", "y", "u", "v", "rho", "ids"):
        np.testing.assert_array_equal(getattr(one, q), getattr(many, q))
    assert not np.array_equal(one.ids, shuffled)  # reordered on the way
    built = many.cnt[st.REBUILDS]
    many._remove(np.arange(len(many.x)) == 0)
    many.advance_to(1.0, 1)
    assert many.cnt[st.REBUILDS] == built + 1


@pytest.mark.parametrize("depth", [1, 3])
def test_an_interrupt_while_results_are_boxed_is_an_interrupt_and_drops_the_list(depth):
    """A signal handler that raises while the step loop's returned arrays are boxed reaches
    Python as a SystemError caused by the interrupt, or (depth 3, seen under SIGTERM in
    test_kill.py) by a chain of SystemErrors, one per boxing call, the first caused by it: the
    solver raises the interrupt, and builds its list afresh at the next step, since the one the
    call built went with its results."""
    s = _solver("slope20_h5", {"sph.dx": 0.02, "run.t_end": 0.05})
    s.advance_to(1.0, 3)
    assert len(s.lists[2]) == len(s.x)  # a list to keep

    def boxed_while_interrupted(*args, level=depth):
        try:
            if level == 1:
                raise KeyboardInterrupt
            boxed_while_interrupted(level=level - 1)
        except (KeyboardInterrupt, SystemError) as e:
            raise SystemError("returned a result with an exception set") from e

    s.kernels = (boxed_while_interrupted, *s.kernels[1:])
    with pytest.raises(KeyboardInterrupt):
        s.advance_to(1.0, 3)
    assert len(s.lists[2]) == 0
    s.kernels = None
    built = s.cnt[st.REBUILDS]
    s.advance_to(1.0, 1)
    assert s.cnt[st.REBUILDS] == built + 1


def test_a_system_error_without_an_interrupt_behind_it_stays_one():
    s = _solver("slope20_h5", {"sph.dx": 0.02, "run.t_end": 0.05})

    def fails(*args):
        try:
            raise ValueError("not an interrupt")
        except ValueError as e:
            raise SystemError("returned a result with an exception set") from e

    s.load_kernels()
    s.kernels = (fails, *s.kernels[1:])
    with pytest.raises(SystemError):
        s.advance_to(1.0, 3)


@pytest.mark.parametrize("skin", [-0.1, 1.5])
def test_skin_out_of_range(skin):
    with pytest.raises(CaseError, match="neighbour_skin"):
        cases.get("slope20_h5", {"sph.neighbour_skin": skin})


def test_advancing_past_the_end_stops_at_the_end():
    """The step loop never passes the scene's t_end; asking for a later time returns there
    (it used to call the loop again and again, each call taking no step)."""
    s = _solver("slope20_h5", {"sph.dx": 0.02, "run.t_end": 0.004})
    s.advance_to(1.0, 10**6)
    assert s.t == 0.004 and s.steps > 0


def test_a_checkpoint_with_the_old_candidate_rows_resumes_with_a_fresh_list():
    """Checkpoints made before the candidate list was packed hold it as rows (nf x 96) with
    counts: unpickled, the solver drops that list and builds one at its next step."""
    s = _solver("slope20_h5", {"sph.dx": 0.02, "run.t_end": 0.05})
    s.advance_to(1.0, 3)
    nf = len(s.x)
    old = (*s.lists[:4], np.zeros((nf, 96), dtype=np.int32), np.zeros(nf, dtype=np.int64),
           *s.lists[6:])
    s.lists = old
    back = pickle.loads(pickle.dumps(s))
    assert back.lists[4].ndim == 1 and len(back.lists[2]) == 0
    np.testing.assert_array_equal(back.lists[6], s.lists[6])  # the solve's start is kept
    built = back.cnt[st.REBUILDS]
    back.advance_to(1.0, 2)
    assert back.steps == s.steps + 2 and back.cnt[st.REBUILDS] == built + 1
