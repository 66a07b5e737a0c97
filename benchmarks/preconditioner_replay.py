"""Would a multigrid preconditioner cut the implicit solve's work? Replay one step's system.

    python3 benchmarks/preconditioner_replay.py [N_FLUID] [STEP]     (needs scipy)

Runs ``slope20_h5`` (implicit viscosity, 2 threads) at about N_FLUID fluid particles up to
step STEP, keeps that step's viscous system (``sph.implicit``), its right-hand side u* and
its extrapolated start, and solves it again in scipy to the solver's own stopping rule
(every |r_a| / A_aa below 1e-6 of the largest speed), with

- Jacobi-preconditioned CG, the solver's method (its count must equal the solver's);
- two-level aggregation (unsmoothed, aggregates = square cells of 2 or 3 dx, Galerkin coarse
  matrix P^T A P solved exactly): additive, M^-1 = D^-1 + P A_c^-1 P^T, and symmetric
  multiplicative (a damped Jacobi sweep, the coarse correction, a sweep).

Each two-level iteration costs one matrix pass for CG plus, multiplicative, two more for the
smoothing residuals; so the work to compare is matrix passes, not iterations. Prints both
(fine-level passes only: the coarse solve and the transfers come on top, so the two-level
figures are lower bounds).
"""
from __future__ import annotations

import sys

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from compare import cases
from compare.bench import dx_for
from compare.sph_adapter import scene_of
from sph import stepper as st
from sph.solver import Solver


def step_system(n_fluid: int, step: int) -> dict:
    """The viscous system of step ``step`` and that step's u* and CG start."""
    case = cases.get("slope20_h5", {"sph.dx": dx_for(n_fluid),
                                    "sph.viscous_scheme": "implicit"})
    s = Solver(scene_of(case), [], threads=2)
    s.advance_to(s.scene.t_end, max_steps=step - 1)
    du, dv = s.lists[6].copy(), s.lists[7].copy()  # the last two corrections before it
    its0 = int(s.cnt[st.ITERS])
    s.advance_to(s.scene.t_end, max_steps=1)
    off, count = s.lists[5], s.work[0]
    col, coef, diag = s.work[8], s.work[9].astype(float), s.work[10]
    nf = len(s.x)
    rows, cols, vals = [], [], []
    for a in range(nf):
        k = int(count[a])  # the row's entries, one per pair (the own mirror's weight zero)
        rows.append(np.full(k, a))
        cols.append(col[off[a]:off[a] + k])
        vals.append(-coef[off[a]:off[a] + k])
    a_mat = (sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                           shape=(nf, nf)) + sp.diags(diag)).tocsr()
    us, vs = s.u - s.lists[6][0], s.v - s.lists[7][0]  # the solved u less its correction
    return {"A": a_mat, "b": (us, vs), "x0": (us + 2 * du[0] - du[1], vs + 2 * dv[0] - dv[1]),
            "its": int(s.cnt[st.ITERS]) - its0, "x": s.x, "y": s.y, "dx": case.sph.dx}


def pcg(a_mat, b, x0, precondition, tol: float, max_iter: int = 500) -> int:
    """Iterations of preconditioned CG until every |r_a| / A_aa < tol."""
    d = a_mat.diagonal()
    x = x0.copy()
    r = b - a_mat @ x
    z = precondition(r)
    p, rz = z.copy(), r @ z
    for it in range(max_iter):
        if np.abs(r / d).max() < tol:
            return it
        q = a_mat @ p
        alpha = rz / (p @ q)
        x += alpha * p
        r -= alpha * q
        z = precondition(r)
        rz, rz_old = r @ z, rz
        p = z + rz / rz_old * p
    return max_iter


def aggregation(x: np.ndarray, y: np.ndarray, size: float) -> sp.csr_matrix:
    """Piecewise-constant prolongation onto square cells of side ``size``."""
    i = np.floor((x - x.min()) / size).astype(int)
    j = np.floor((y - y.min()) / size).astype(int)
    _, agg = np.unique(i * (j.max() + 1) + j, return_inverse=True)
    return sp.csr_matrix((np.ones(len(x)), (np.arange(len(x)), agg)))


def main() -> None:
    n_fluid = int(sys.argv[1]) if len(sys.argv) > 1 else 160000
    step = int(sys.argv[2]) if len(sys.argv) > 2 else 8
    sysd = step_system(n_fluid, step)
    a_mat, d = sysd["A"], sysd["A"].diagonal()
    tol = st.SOLVE_TOL * max(np.abs(sysd["b"][0]).max(), np.abs(sysd["b"][1]).max())

    def iterations(precondition) -> int:
        return max(pcg(a_mat, b, x0, precondition, tol) for b, x0 in zip(sysd["b"], sysd["x0"]))

    jac = iterations(lambda r: r / d)
    print(f"{a_mat.shape[0]} fluid particles, step {step}: the solver took {sysd['its']} "
          f"iterations; Jacobi-PCG replayed: {jac} iterations = {jac} matrix passes")
    for cells in (2, 3):
        p_mat = aggregation(sysd["x"], sysd["y"], cells * sysd["dx"])
        coarse = spl.splu((p_mat.T @ a_mat @ p_mat).tocsc())

        def additive(r, p_mat=p_mat, coarse=coarse):
            return r / d + p_mat @ coarse.solve(p_mat.T @ r)

        def multiplicative(r, p_mat=p_mat, coarse=coarse, omega=0.6):
            z = omega * r / d
            z = z + p_mat @ coarse.solve(p_mat.T @ (r - a_mat @ z))
            return z + omega * (r - a_mat @ z) / d

        add, mul = iterations(additive), iterations(multiplicative)
        print(f"  aggregates of {cells} dx ({p_mat.shape[1]} coarse unknowns, exact coarse "
              f"solve): additive {add} iterations = {add} passes, multiplicative {mul} "
              f"iterations = {3 * mul} passes")


if __name__ == "__main__":
    main()
