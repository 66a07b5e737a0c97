"""A run's bits do not depend on the number of threads.

Every sum over particles is taken in one order (the per-particle passes write their own rows;
the implicit solve's dot products are serial loops: ``sph/__init__.py``), so the thread count
changes the speed of a run, not its result. Before CG's sums were serial, the implicit flume
on 1 and 2 threads parted by 6e-9 m within 0.3 s; rounding differences of that kind grow,
over 10 s, to a spread of 70.6-73.8 mm in the depth peak at X3 (``tests/test_sph_flume_10s.py``).
"""
import numba
import numpy as np
import pytest

from compare import cases
from compare.sph_adapter import probes_of, scene_of
from sph.solver import Solver

FIELDS = ("x", "y", "u", "v", "rho", "mu")


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two threads")
@pytest.mark.parametrize("scheme", ["implicit", "explicit"])
def test_one_and_two_threads_give_the_same_bits(scheme):
    case = cases.get("slope20_h5", {"sph.dx": 0.01, "run.t_end": 0.2,
                                    "run.snapshot_interval": 0.0,
                                    "sph.viscous_scheme": scheme})
    runs = [Solver(scene_of(case), probes_of(case), threads).run() for threads in (1, 2)]
    assert runs[0].steps == runs[1].steps > 1000
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(runs[0], name), getattr(runs[1], name), name)
    assert runs[0].rows == runs[1].rows  # every probe's samples
    if scheme == "implicit":
        its = [r.extra["viscous_solver_iterations"] for r in runs]
        assert its[0] == its[1] > 0
