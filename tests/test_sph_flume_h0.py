"""slope20_h0 (no obstacle) for 10 s at dx = 1 cm against interFoam's stored reference: issue
5's agreement, the front within 5 % of VOF's (relative L2 over the run, ``compare.metrics``).

This is the run that meets issue 5's one-fifth target: 37 s of SPH wall time on 2 threads
against 483 s for interFoam on 2 ranks on the same machine (AMD EPYC Zen 3 VM; ``compare bench
--parts solution``, which also runs 8 and 6 mm). Measured: front L2 3.65 % at 1 cm (4.0 % at
8 mm, 4.36 % at 6 mm). The 5 % is the issue's own figure, not a tolerance chosen here (the
cross-code gate on the front is 10 %, compare/baselines/tolerances.toml).
"""
from __future__ import annotations

import pytest

from compare import baseline, cases
from compare.bench_error import errors_against_vof
from compare.bench_solution import FRONT_TARGET
from compare.series import Series
from compare.sph_adapter import probes_of, scene_of
from sph.solver import Solver


@pytest.mark.slow
def test_front_within_five_percent_of_interfoam_at_1cm():
    case = cases.get("slope20_h0", {"sph.dx": 0.01, "run.snapshot_interval": 0.0})
    assert case.obstacle.height == 0.0 and case.run.t_end == 10.0
    res = Solver(scene_of(case), probes_of(case), case.sph.threads).run()
    assert res.t == pytest.approx(10.0)
    assert (baseline.folder("slope20_h0", "foam") / "series.csv").is_file()
    errors = errors_against_vof(Series.from_rows(res.rows), "slope20_h0", 10.0)
    assert 0.0 < errors["front_l2"] <= FRONT_TARGET
