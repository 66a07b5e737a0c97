"""Time PySPH's ``dam_break_2d`` example (WCSPH scheme) at a given particle spacing.

Runs under PySPH's own interpreter (``/work/venvs/pysph/bin/python``), never ours: PySPH is a
benchmark tool, not a dependency of the package. Used by ``compare bench``
(``compare.bench_pysph``).

    python benchmarks/pysph_dam_break.py --dx 0.03 --tf 0.5 [--openmp] [--dir DIR]

(threads: ``OMP_NUM_THREADS`` with ``--openmp``; without it the serial build runs.)

Why a driver: the example (PySPH 1.0b2) takes ``--dx`` for the lattice, but gives its particle
arrays the smoothing length and mass of its default spacing (module constants h = 1.3 * 0.03,
m = 0.03^2 rho0), so at any other ``--dx`` the particles are wrong and the run crashes. Here
h = hdx dx and m = dx^2 rho0 are set from the spacing actually used. Runs stay at tf <= 0.6 s:
at the default resolution the example segfaults near t = 0.94 s.

Prints one JSON line: fluid and boundary particle counts, steps, simulated time, and the wall
time of the solve alone (``Application.solve``: after setup, which includes PySPH's code
generation and compilation) and of the setup, and the CPU time of the solve (all threads).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dx", type=float, default=0.03, help="particle spacing (m)")
    ap.add_argument("--tf", type=float, default=0.5, help="final time (s), <= 0.6")
    ap.add_argument("--openmp", action="store_true", help="OpenMP build (OMP_NUM_THREADS)")
    ap.add_argument("--dir", help="PySPH output folder (default: a temporary one)")
    args = ap.parse_args(argv)
    if not 0 < args.tf <= 0.6:
        print("pysph_dam_break: --tf must be in (0, 0.6] (the example crashes near 0.94 s)",
              file=sys.stderr)
        return 2

    from compyle.config import get_config
    from pysph.examples import dam_break_2d as db

    class TimedDamBreak(db.DamBreak2D):
        """The example with h and m taken from the spacing in use."""

        def create_particles(self):
            arrays = super().create_particles()
            h, m = self.hdx * self.dx, self.dx ** 2 * db.ro
            for pa in arrays:
                pa.h[:] = h
                pa.m[:] = m
            return arrays

    out = args.dir or tempfile.mkdtemp(prefix="pysph-db-")
    app = TimedDamBreak(fname="dam_break_2d")
    # PySPH's own --openmp (compyle's parser sets its config from it, default off)
    argv = ["--dx", str(args.dx), "--tf", str(args.tf), "--disable-output", "--quiet", "-d", out]
    t0 = time.perf_counter()
    app.setup(argv + (["--openmp"] if args.openmp else []))
    setup = time.perf_counter() - t0
    t0, c0 = time.perf_counter(), time.process_time()
    app.solver.solve(False)  # the stepping loop only (Application.solve adds info files)
    solve, solve_cpu = time.perf_counter() - t0, time.process_time() - c0
    arrays = {pa.name: pa for pa in app.particles}
    if get_config().use_openmp != bool(args.openmp):
        print("pysph_dam_break: PySPH did not take the OpenMP setting", file=sys.stderr)
        return 1
    print(json.dumps({
        "fluid": int(arrays["fluid"].get_number_of_particles()),
        "boundary": int(arrays["boundary"].get_number_of_particles()),
        "steps": int(app.solver.count), "t": float(app.solver.t), "dx": args.dx,
        "h": app.hdx * args.dx, "solve_s": solve, "solve_cpu_s": solve_cpu, "setup_s": setup,
        "openmp": bool(args.openmp), "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
    }), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
