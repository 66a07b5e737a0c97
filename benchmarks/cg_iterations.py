"""The implicit solve's CG iterations a step, block by block, from rest.

    python3 benchmarks/cg_iterations.py [--dx 0.00091856] [--blocks 30] [--steps 50]
                                        [--threads 2]

Runs ``slope20_h5`` with the implicit viscous scheme from its initial state and prints, for
each block of ``--steps`` steps, the flow time, CG's iterations a step and the wall time a
step (a rough figure: for costs use ``compare bench``). Its first steps have no earlier
corrections to start CG from (``sph.implicit.start``), so they take more iterations than the
flow that follows; ``compare bench`` times the implicit scheme past them (``COST_T``).
"""
from __future__ import annotations

import argparse
import time


def main() -> None:
    ap = argparse.ArgumentParser(prog="cg_iterations.py")
    ap.add_argument("--dx", type=float, default=0.00091856, help="m (160k particles)")
    ap.add_argument("--blocks", type=int, default=30)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    from compare import cases
    from compare.sph_adapter import scene_of
    from sph import stepper as st
    from sph.solver import Solver
    case = cases.get("slope20_h5", {"sph.dx": a.dx, "sph.viscous_scheme": "implicit",
                                    "run.snapshot_interval": 0.0})
    s = Solver(scene_of(case), [], threads=a.threads)
    s.advance_to(case.run.t_end, max_steps=2)  # compiles or loads the kernels
    for _ in range(a.blocks):
        i0, n0 = int(s.cnt[st.ITERS]), int(s.cnt[st.STEPS])
        t0 = time.perf_counter()
        s.advance_to(case.run.t_end, max_steps=a.steps)
        wall = time.perf_counter() - t0
        n = int(s.cnt[st.STEPS]) - n0
        if n == 0:
            break
        print(f"steps {n0}-{n0 + n}: t = {1e3 * s.t:.2f} ms, "
              f"{(int(s.cnt[st.ITERS]) - i0) / n:.2f} iterations a step, "
              f"{1e3 * wall / n:.1f} ms a step", flush=True)


if __name__ == "__main__":
    main()
