"""The implicit viscous solve (sph.implicit) on the system of a real flume state: the weights
the momentum pass writes are those of its explicit Laplacian form, the matrix is positive
definite and symmetric within the ghosts' densities, the start's residual is b - A x, and CG
stops with a solution within its tolerance of the dense solve."""
from __future__ import annotations

import numpy as np
import pytest

from compare import cases
from compare.sph_adapter import scene_of
from sph import implicit
from sph import stepper as st
from sph.forces import MAX_PAIRS, momentum
from sph.scheme import IMPLICIT
from sph.solver import Solver


def _momentum(s, out, count, nbr, pf, off, scheme):
    """``forces.momentum`` on a state from ``stepper.state_now``: accelerations and, with
    IMPLICIT in ``scheme``, the system's columns, weights and their row sums."""
    X, Y, U, V, R, P, M = out[:7]
    mu_all, txx, txy, tyy, gh, US, VS = out[10], out[11], out[12], out[13], out[15], *out[16:]
    nf = len(s.x)
    prm = s.prm
    col = np.zeros(nf * MAX_PAIRS, dtype=np.int32)
    coef = np.zeros(nf * MAX_PAIRS, dtype=np.float32)
    ksum, dudt, dvdt = np.zeros(nf), np.zeros(nf), np.zeros(nf)
    parent, sign = np.empty(len(X), dtype=np.int32), np.empty(len(X), dtype=np.float32)
    implicit.links(nf, gh, parent, sign)
    momentum(nf, X, Y, 0.0, U, V, US, VS, R, P, M, txx, txy, tyy, prm[st.H], prm[st.C],
             prm[st.ALPHA], prm[st.ETA2], prm[st.GX], prm[st.GY], count, nbr, pf, off, mu_all,
             parent, sign, dudt, dvdt, col, coef, ksum, scheme)
    return dudt, dvdt, col, coef, ksum


@pytest.fixture(scope="module")
def flume():
    """slope20_h5 at dx = 1 cm after 40 steps (a plug at mu_max and a sheared layer at the
    bed), with the pairs from the cells in rows of MAX_PAIRS."""
    case = cases.get("slope20_h5", {"sph.dx": 0.01, "sph.viscous_scheme": "implicit",
                                    "sph.threads": 1})
    s = Solver(scene_of(case), [], threads=1)
    s.advance_to(1.0, max_steps=40)
    out = st.state_now(*s._state_args())
    count, nbr, pf = (w.copy() for w in s.work[:3])
    off = np.arange(len(s.x) + 1, dtype=np.int64) * MAX_PAIRS
    return s, out, count, nbr, pf, off


@pytest.fixture(scope="module")
def system(flume):
    """The viscous system of the flume state, for a time step of ten acoustic ones (a
    stiffer system than a step's)."""
    s, out, count, nbr, pf, off = flume
    nf = len(s.x)
    _, _, col, coef, ksum = _momentum(s, out, count, nbr, pf, off, s.scheme)
    dt = 10.0 * float(s.acc[st.DT_LOG])
    rng = np.random.default_rng(3)
    bu, bv = s.u.copy(), s.v.copy()
    xu, xv = bu + 1e-3 * rng.standard_normal(nf), bv + 1e-3 * rng.standard_normal(nf)
    diag, ru, rv, zu, zv = (np.empty(nf) for _ in range(5))
    implicit.residual(off, count, col, coef, ksum, dt, bu, bv, xu, xv, diag, ru, rv, zu, zv)
    a = np.diag(diag)
    for i in range(nf):
        for k in range(off[i], off[i] + count[i]):
            a[i, col[k]] -= dt * float(coef[k])
    return {"A": a, "off": off, "count": count, "col": col, "coef": coef, "ksum": ksum,
            "dt": dt, "diag": diag, "b": (bu, bv), "x": (xu, xv), "r": (ru, rv),
            "z": (zu, zv)}


def test_the_weights_are_the_explicit_laplacian_s(flume, system):
    """The system is the explicit scheme's viscous force taken at the end of the step: with
    the same state, momentum's acceleration without IMPLICIT (the Laplacian form, applied to
    the ghosts' no-slip velocities) minus that with it is -(A - I) u / dt."""
    s, out, count, nbr, pf, off = flume
    dudt_i, dvdt_i = _momentum(s, out, count, nbr, pf, off, s.scheme)[:2]
    dudt_e, dvdt_e = _momentum(s, out, count, nbr, pf, off, s.scheme & ~IMPLICIT)[:2]
    a, dt = system["A"], system["dt"]
    lap = -(a - np.eye(len(s.x))) / dt
    for explicit, implicit_, vel in ((dudt_e, dudt_i, s.u), (dvdt_e, dvdt_i, s.v)):
        viscous = explicit - implicit_
        assert np.abs(viscous).max() > 1.0  # the viscous force is not negligible here
        assert np.abs(viscous - lap @ vel).max() <= 1e-5 * np.abs(viscous).max()


def test_the_matrix_is_nearly_symmetric_positive_definite_and_diagonally_dominant(system):
    """Fluid pairs are symmetric; a coupling through a ghost uses the ghost's density, the
    parent's extrapolated hydrostatically over at most 2h, so it differs from its transpose by
    up to about 2 x 2 g h / c^2 relative (1.2e-3 here; measured: 3.2e-5 at most, in 438 of
    26,720 entries)."""
    a = system["A"]
    g, h, c = 9.81, 0.012, 20.0
    asym = np.abs(a - a.T) / np.maximum(np.abs(a), 1e-300)
    assert asym[a != 0.0].max() <= 2.0 * 2.0 * g * h / c ** 2
    assert np.linalg.eigvalsh(0.5 * (a + a.T)).min() > 0.0
    off_sum = np.abs(a).sum(axis=1) - np.abs(np.diag(a))
    # A = I + dt L, L a graph Laplacian: a margin of 1 per row, less the float32 rounding of
    # the weights (6e-8 relative each)
    assert (np.diag(a) - off_sum - 1.0).min() >= -1e-7 * np.diag(a).max()
    assert np.diag(a).max() > 5.0  # stiff: the explicit step would be unstable


def test_the_start_s_residual_is_b_minus_a_x(system):
    for b, x, r, z in zip(system["b"], system["x"], system["r"], system["z"]):
        assert np.abs(r - (b - system["A"] @ x)).max() <= 1e-12 * np.abs(b).max()
        assert np.array_equal(z, r / system["diag"])


def test_cg_stops_within_its_tolerance_of_the_dense_solution(system):
    """Stopping rule: every |r_a| / A_aa below tol. With A diagonally dominant by 1 per row,
    |A^-1|_inf <= 1, so the error is at most max |r| <= max(A_aa) tol."""
    a, diag = system["A"], system["diag"]
    (bu, bv), (xu, xv) = system["b"], system["x"]
    u, v = xu.copy(), xv.copy()
    tol = 1e-8 * max(np.abs(bu).max(), np.abs(bv).max())
    du, dv = np.zeros((2, len(u))), np.zeros((2, len(u)))
    its = implicit.solve(bu, bv, system["off"], system["count"], system["col"],
                         system["coef"], system["ksum"], system["dt"], diag, u, v, tol, 500,
                         du, dv)
    assert 1 < its < 500
    for b, x in ((bu, u), (bv, v)):
        true_r = b - a @ x
        # the recurrence's residual, which CG stops on, stays the true one
        assert np.abs(true_r / diag).max() <= 1.01 * tol
        assert np.abs(x - np.linalg.solve(a, b)).max() <= diag.max() * tol
    assert np.array_equal(du[0], u - bu) and np.array_equal(dv[0], v - bv)


def test_cg_takes_no_iteration_from_the_solution(system):
    a, diag = system["A"], system["diag"]
    bu, bv = system["b"]
    u, v = np.linalg.solve(a, bu), np.linalg.solve(a, bv)
    its = implicit.solve(bu, bv, system["off"], system["count"], system["col"],
                         system["coef"], system["ksum"], system["dt"], diag, u, v, 1e-9, 500,
                         np.zeros((2, len(u))), np.zeros((2, len(u))))
    assert its == 0


def test_start_kicks_and_extrapolates_the_last_two_corrections():
    u, v = np.array([1.0, -2.0]), np.array([0.5, 0.0])
    dudt, dvdt = np.array([10.0, 0.0]), np.array([0.0, -20.0])
    du, dv = np.array([[0.1, 0.2], [0.05, 0.3]]), np.array([[0.0, -0.1], [0.2, 0.0]])
    us, vs = np.empty(2), np.empty(2)
    scale = implicit.start(u, v, dudt, dvdt, 0.01, du, dv, us, vs)
    assert scale == 2.0
    assert np.array_equal(us, [1.1, -2.0]) and np.array_equal(vs, [0.5, -0.2])
    assert np.allclose(u, [1.1 + 0.15, -2.0 + 0.1]) and np.allclose(v, [0.5 - 0.2, -0.4])
