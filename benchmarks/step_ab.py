"""Two versions of the solver, side by side in one process: which steps faster?

    python3 benchmarks/step_ab.py TREE_A TREE_B [--threads 2] [--steps 1000] [--pairs 12]
                                  [--t-state 5.0] [--state FILE] [--dx DX] [--scheme S]

TREE_A and TREE_B are checkouts of this repository (``git worktree add``), A the change and
B the baseline. Each tree's ``sph`` package is copied under a name of its own into a scratch
folder, so both import side by side (``sph`` uses relative imports only; numba caches each
copy apart, so the first run compiles both). Both start from one pickled flowing state, the
default case (``slope20_h5``, dx = 6 mm, or ``--dx`` and ``--scheme``) run to ``--t-state``
with the installed tree (kept in ``--state``: delete it when changing the case), and then
step in blocks of ``--steps``, A and B in turn (ABBA order), for ``--pairs`` pairs; the ratio
A / B is taken pair by pair.

Blocks alternated within one process see the same machine: on the 2-vCPU VMs the ratio of
two identical trees spread 0.99-1.00 on 1 thread and 0.93-1.23 on 2 over such pairs, where
whole processes minutes apart spread by 10-25 %. Two trees whose results are bit-identical
step through the same states; otherwise their states drift apart at rounding level, which
does not change the work of a block. The figure is the step loop's alone: a change to what
runs between calls (probes, output) needs the whole run (``compare bench``).
"""
from __future__ import annotations

import argparse
import copy
import importlib
import pickle
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np


def _copy_package(tree: Path, name: str, into: Path) -> None:
    src = tree / "sph"
    if not (src / "solver.py").is_file():
        sys.exit(f"step_ab: {tree} has no sph/solver.py (not a checkout of this repository)")
    shutil.copytree(src, into / name, ignore=shutil.ignore_patterns("__pycache__"))


def _state(path: Path, t_state: float, threads: int, overrides: dict) -> dict:
    """The solver's pickled state at ``t_state`` (made once with the installed tree). Unlike
    ``compare.bench_sph.measure_state`` (no probes), the solver has the case's probes, so its
    step loop samples the obstacle window as the default run's does."""
    if not path.is_file():
        from compare import cases
        from compare.sph_adapter import probes_of, scene_of
        from sph.solver import Solver
        case = cases.get("slope20_h5", {"run.snapshot_interval": 0.0, **overrides})
        s = Solver(scene_of(case), probes_of(case), threads)
        print(f"step_ab: running slope20_h5 {overrides} to t = {t_state} s for the state",
              flush=True)
        s.advance_to(t_state)
        path.write_bytes(pickle.dumps(s))
    return pickle.loads(path.read_bytes()).__getstate__()


def _solver(solver_module, state: dict):
    s = solver_module.Solver.__new__(solver_module.Solver)
    s.__setstate__(copy.deepcopy(state))
    s._forget_list()  # each tree builds its own Verlet list
    s.load_kernels()
    return s


def _block(s, n: int) -> float:
    """Microseconds a step over ``n`` steps."""
    t0, s0 = time.perf_counter(), s.steps
    while s.steps - s0 < n:
        s.advance_to(s.scene.t_end, max_steps=n - (s.steps - s0))
    return (time.perf_counter() - t0) / n * 1e6


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("tree_a", type=Path)
    ap.add_argument("tree_b", type=Path)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--pairs", type=int, default=12)
    ap.add_argument("--t-state", type=float, default=5.0)
    ap.add_argument("--state", type=Path, default=Path(tempfile.gettempdir()) / "step_ab.pkl")
    ap.add_argument("--dx", type=float, help="particle spacing (m; the case's 6 mm if not set)")
    ap.add_argument("--scheme", choices=("explicit", "implicit"),
                    help="viscous scheme (the case's implicit if not set)")
    a = ap.parse_args(argv)
    over = {k: val for k, val in (("sph.dx", a.dx), ("sph.viscous_scheme", a.scheme))
            if val is not None}
    state = _state(a.state, a.t_state, a.threads, over)
    scratch = Path(tempfile.mkdtemp(prefix="step_ab_"))
    try:
        _compare(a, state, scratch)
    finally:  # the copies and their numba caches
        shutil.rmtree(scratch, ignore_errors=True)


def _compare(a: argparse.Namespace, state: dict, scratch: Path) -> None:
    """Copy both trees' packages into ``scratch``, then time and print the pairs."""
    _copy_package(a.tree_a, "sph_a", scratch)
    _copy_package(a.tree_b, "sph_b", scratch)
    sys.path.insert(0, str(scratch))
    mods = [importlib.import_module(f"sph_{k}.solver") for k in "ab"]
    numba.set_num_threads(a.threads)
    sa, sb = (_solver(m, state) for m in mods)
    _block(sa, max(1, a.steps // 4))  # untimed
    _block(sb, max(1, a.steps // 4))
    ta, tb = [], []
    for i in range(a.pairs):
        if i % 2:
            tb.append(_block(sb, a.steps))
            ta.append(_block(sa, a.steps))
        else:
            ta.append(_block(sa, a.steps))
            tb.append(_block(sb, a.steps))
        print(f"pair {i + 1}: A {ta[-1]:.1f} us/step, B {tb[-1]:.1f}", flush=True)
    r = np.array(ta) / np.array(tb)
    print(f"A {np.median(ta):.1f} us/step ({min(ta):.1f}-{max(ta):.1f}), "
          f"B {np.median(tb):.1f} ({min(tb):.1f}-{max(tb):.1f}); A / B {np.median(r):.3f} "
          f"({r.min():.3f}-{r.max():.3f}), {a.pairs} pairs of {a.steps} steps, "
          f"{a.threads} thread(s), from t = {a.t_state} s")


if __name__ == "__main__":
    main()
