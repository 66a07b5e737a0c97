"""The pressure the settled pile puts on the obstacle: SPH at its defaults (delta-SPH, implicit
viscosity on the flume) against interFoam's stored reference (5 mm cells), at the end of the
10 s run of slope20_h5.

By then the flow behind the 5 cm wall is nearly at rest, so the window maximum is the
quasi-static pile pressure, rho g h plus the yield stress's share: a quantity both codes must
agree on whatever their impact transients (the weakly compressible impact peak is c-bound and
is reported, not tested, see docs/stability.md). Measured at dx = 1 cm: 1.29 kPa against
interFoam's 1.25 (2.8 %); the tolerance is the cross-code one of ``pressure.residual`` in
compare/baselines/tolerances.toml (30 %, 1.5 cm of pile on 5 cm).
"""
from __future__ import annotations

import pytest

from compare import baseline, cases
from compare import filters as F
from compare.metrics import load_tolerances
from compare.reference import FILTER_WINDOW
from compare.series import Series, read_csv
from compare.sph_adapter import probes_of, scene_of
from sph.solver import Solver

T_END = 10.0


@pytest.mark.slow
def test_residual_window_pressure_matches_interfoam():
    case = cases.get("slope20_h5", {"sph.dx": 0.01, "run.snapshot_interval": 0.0})
    solver = Solver(scene_of(case), probes_of(case, ("obstacle",)), case.sph.threads)
    res = solver.run()
    assert res.t == pytest.approx(T_END)
    run = Series.from_rows(res.rows)
    ref = read_csv(baseline.folder("slope20_h5", "foam") / "series.csv")
    sph, vof = (F.mean_over(*s.get("pressure_max", "obstacle"), T_END - FILTER_WINDOW, T_END)
                for s in (run, ref))
    assert 500.0 < vof < 3000.0  # the baseline's pile: about 1.25 kPa
    tol = load_tolerances("cross")["pressure.residual"]["tolerance"]
    assert sph == pytest.approx(vof, rel=tol)
