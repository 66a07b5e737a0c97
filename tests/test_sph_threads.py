"""The explicit scheme's bits do not depend on the number of threads.

Its passes write each particle's own row and its only reductions over particles are maxima
and minima, which do not depend on the order they are taken in. The implicit scheme's CG takes
its dot products as parallel reductions, whose partial sums follow the thread count: on the
1 cm flume, 1 and 2 threads part by 6e-9 m within 0.3 s, rounding that grows over 10 s to a
spread of 70.6-73.8 mm in the depth peak at X3 (``tests/test_sph_flume_10s.py``). Serial dot
products and vector loops made it thread-independent too, but the default run was slower on
2 threads (README, "Tried and dropped").
"""
import numba
import numpy as np
import pytest

from compare import cases
from compare.sph_adapter import probes_of, scene_of
from sph.solver import Solver

FIELDS = ("x", "y", "u", "v", "rho", "mu")


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two threads")
def test_one_and_two_threads_give_the_same_bits_explicit():
    case = cases.get("slope20_h5", {"sph.dx": 0.01, "run.t_end": 0.2,
                                    "run.snapshot_interval": 0.0,
                                    "sph.viscous_scheme": "explicit"})
    runs = [Solver(scene_of(case), probes_of(case), threads).run() for threads in (1, 2)]
    assert runs[0].steps == runs[1].steps > 1000
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(runs[0], name), getattr(runs[1], name), name)
    assert runs[0].rows == runs[1].rows  # every probe's samples
