"""The implicit viscous solve (sph.implicit) on the system of a real flume state: the matrix is
positive definite and symmetric within the ghosts' densities, the residual its pass returns is
b - A x, and CG stops with a solution within its tolerance of the dense solve."""
from __future__ import annotations

import numpy as np
import pytest

from compare import cases
from compare.sph_adapter import scene_of
from sph import implicit
from sph import stepper as st
from sph.pairs import MAX_PAIRS
from sph.solver import Solver


@pytest.fixture(scope="module")
def system():
    """The viscous system of slope20_h5 at dx = 1 cm after 40 steps (a plug at mu_max and a
    sheared layer at the bed), with the pairs from the cells in rows of MAX_PAIRS."""
    case = cases.get("slope20_h5", {"sph.dx": 0.01, "sph.viscous_scheme": "implicit",
                                    "sph.threads": 1})
    s = Solver(scene_of(case), [], threads=1)
    s.advance_to(1.0, max_steps=40)
    out = st.state_now(*s._state_args())
    X, Y, R, M, mu_all, gh = out[0], out[1], out[4], out[6], out[10], out[15]
    count, nbr, pf = s.work[:3]
    nf = len(s.x)
    off = np.arange(nf + 1, dtype=np.int64) * MAX_PAIRS
    dt = 10.0 * float(s.acc[st.DT_LOG])  # ten acoustic steps: a stiffer system than a step's
    rng = np.random.default_rng(3)
    bu, bv = s.u.copy(), s.v.copy()
    xu, xv = bu + 1e-3 * rng.standard_normal(nf), bv + 1e-3 * rng.standard_normal(nf)
    col = np.empty(nf * MAX_PAIRS, dtype=np.int32)
    coef = np.empty(nf * MAX_PAIRS, dtype=np.float32)
    diag, ru, rv = np.empty(nf), np.empty(nf), np.empty(nf)
    implicit.viscous_system(nf, X, Y, 0.0, R, M, mu_all, gh, dt, s.prm[st.ETA2], count, nbr,
                            pf, off, col, coef, diag, bu, bv, xu, xv, ru, rv)
    a = np.diag(diag)
    for i in range(nf):
        for k in range(off[i], off[i] + count[i]):
            a[i, col[k]] -= float(coef[k])
    return {"A": a, "off": off, "count": count, "col": col, "coef": coef, "diag": diag,
            "b": (bu, bv), "x": (xu, xv), "r": (ru, rv)}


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


def test_the_residual_of_the_system_pass_is_b_minus_a_x(system):
    for b, x, r in zip(system["b"], system["x"], system["r"]):
        assert np.abs(r - (b - system["A"] @ x)).max() <= 1e-12 * np.abs(b).max()


def test_cg_stops_within_its_tolerance_of_the_dense_solution(system):
    """Stopping rule: every |r_a| / A_aa below tol. With A diagonally dominant by 1 per row,
    |A^-1|_inf <= 1, so the error is at most max |r| <= max(A_aa) tol."""
    a, diag = system["A"], system["diag"]
    (bu, bv), (xu, xv) = system["b"], system["x"]
    u, v = xu.copy(), xv.copy()
    ru, rv = system["r"][0].copy(), system["r"][1].copy()
    tol = 1e-8 * max(np.abs(bu).max(), np.abs(bv).max())
    du, dv = np.zeros((2, len(u))), np.zeros((2, len(u)))
    its = implicit.solve(bu, bv, system["off"], system["count"], system["col"],
                         system["coef"], diag, u, v, ru, rv, tol, 500, du, dv)
    assert 1 < its < 500
    for b, x, r in ((bu, u, ru), (bv, v, rv)):
        true_r = b - a @ x
        assert np.abs(true_r / diag).max() <= 1.01 * tol  # the recurrence's r stays the true one
        assert np.abs(x - np.linalg.solve(a, b)).max() <= diag.max() * tol
    assert np.array_equal(du[0], u - bu) and np.array_equal(dv[0], v - bv)


def test_cg_takes_no_iteration_from_the_solution(system):
    a, diag = system["A"], system["diag"]
    bu, bv = system["b"]
    u, v = np.linalg.solve(a, bu), np.linalg.solve(a, bv)
    ru, rv = bu - a @ u, bv - a @ v
    its = implicit.solve(bu, bv, system["off"], system["count"], system["col"],
                         system["coef"], diag, u, v, ru, rv, 1e-9, 500, np.zeros((2, len(u))),
                         np.zeros((2, len(u))))
    assert its == 0


def test_start_extrapolates_the_last_two_corrections():
    u, v = np.array([1.0, -2.0]), np.array([0.5, 0.0])
    du, dv = np.array([[0.1, 0.2], [0.05, 0.3]]), np.array([[0.0, -0.1], [0.2, 0.0]])
    us, vs = np.empty(2), np.empty(2)
    scale = implicit.start(u, v, du, dv, us, vs)
    assert scale == 2.0
    assert np.array_equal(us, [1.0, -2.0]) and np.array_equal(vs, [0.5, 0.0])
    assert np.allclose(u, [1.0 + 0.15, -2.0 + 0.1]) and np.allclose(v, [0.5 - 0.2, -0.2])
