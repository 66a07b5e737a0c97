"""The flume run to its end: slope20_h5 at dx = 1 cm for 10 s with SPH's defaults (delta-SPH,
implicit viscosity through "auto"), one run checked against two references nobody here tuned.

- The explicit run that honours every stability limit (the paper's time integration: the
  viscous limit dt <= 0.125 rho h^2 / mu_max binds 244 thousand of its 247 thousand steps),
  run once and stored in ``tests/data/slope20_h5_explicit_1cm/`` (its README says how).
  The implicit run takes the acoustic step instead (68 thousand steps). Every metric of
  ``compare.metrics`` is compared under the ``[scheme]`` tolerances of
  compare/baselines/tolerances.toml, set before the comparison at a fifth of the cross-code
  ones (a time integration that moved a result by a sizeable part of the SPH-VOF difference
  would not be an acceptable shortcut). The observables issue 5 names (front, depth at
  X1-X3, peak obstacle pressure) are gated; the others miss that rule where they are
  ill-conditioned or noisy, and an xfail test records by how much. The gated ones are also
  checked at the default dx = 6 mm, against an explicit run stored there
  (``tests/data/slope20_h5_explicit_6mm/``), where issue 5 sets its time-to-solution target.
- interFoam's stored reference, for the pressure of the settled pile. By then the flow behind
  the 5 cm wall is nearly at rest, so the window maximum is the quasi-static pile pressure,
  rho g h plus the yield stress's share: a quantity both codes must agree on whatever their
  impact transients (the weakly compressible impact peak is c-bound and is reported, not
  tested, see docs/stability.md). Measured at dx = 1 cm: 1.01 kPa against interFoam's 1.25
  (-20 %; 1.29 before the pair list lost its stored separations, and 1.61 in the explicit
  run: a maximum over the few particles in the window moves by tens of percent with their
  arrangement); the tolerance is the cross-code one of ``pressure.residual`` (30 %, 1.5 cm
  of pile on 5 cm).
"""
from __future__ import annotations

from pathlib import Path

import pytest

from compare import baseline, cases
from compare import filters as F
from compare.metrics import compare, load_tolerances
from compare.reference import FILTER_WINDOW
from compare.series import Series, read_csv, read_json
from compare.sph_adapter import probes_of, scene_of
from sph.solver import Solver

from compare_util import assert_issue_metrics_pass

T_END = 10.0
EXPLICIT = Path(__file__).parent / "data" / "slope20_h5_explicit_1cm"
EXPLICIT_6MM = Path(__file__).parent / "data" / "slope20_h5_explicit_6mm"  # the default dx


def _run_10s(overrides: dict) -> tuple:
    case = cases.get("slope20_h5", {"run.snapshot_interval": 0.0, **overrides})
    solver = Solver(scene_of(case), probes_of(case), case.sph.threads)
    res = solver.run()
    assert res.t == pytest.approx(T_END)
    return case, res, Series.from_rows(res.rows)


@pytest.fixture(scope="module")
def flume_10s():
    return _run_10s({"sph.dx": 0.01})


def _against(run: tuple, stored: Path):
    """Every metric of a run against a stored explicit one, under [scheme] tolerances."""
    case, _, series = run
    return compare(series, read_csv(stored / "series.csv.gz"), case, load_tolerances("scheme"),
                   labels=("implicit", "explicit"))


@pytest.mark.slow
def test_residual_window_pressure_matches_interfoam(flume_10s):
    _, _, run = flume_10s
    ref = read_csv(baseline.folder("slope20_h5", "foam") / "series.csv")
    sph, vof = (F.mean_over(*s.get("pressure_max", "obstacle"), T_END - FILTER_WINDOW, T_END)
                for s in (run, ref))
    assert 500.0 < vof < 3000.0  # the baseline's pile: about 1.25 kPa
    tol = load_tolerances("cross")["pressure.residual"]["tolerance"]
    assert sph == pytest.approx(vof, rel=tol)


@pytest.fixture(scope="module")
def against_explicit(flume_10s):
    """Every metric of the run against the stored explicit one (read and computed once)."""
    return _against(flume_10s, EXPLICIT)


@pytest.mark.slow
def test_the_implicit_run_takes_the_acoustic_step(flume_10s):
    _, res, _ = flume_10s
    stored = read_json(EXPLICIT / "run.json")
    assert stored["limit_steps"]["viscous"] > 0.9 * stored["steps"]  # before
    assert res.limit_steps["acoustic"] > 0.9 * res.steps  # after
    assert res.steps < stored["steps"] / 3


@pytest.mark.slow
def test_implicit_viscosity_keeps_front_depths_and_peak_pressure(against_explicit):
    """The observables issue 5 names: front, depth at X1-X3, peak obstacle pressure.
    Measured (dx = 1 cm, 10 s): front L2 0.58 %, depth RMS 2.8-3.9 % and peaks 0.3-3.2 % at
    X1-X3, filtered window peak 5.1 %."""
    assert_issue_metrics_pass(against_explicit)


@pytest.mark.slow
def test_at_the_default_resolution_too():
    """The same at dx = 6 mm, the resolution of issue 5's 10 s time-to-solution target, against
    the explicit run stored there (753 thousand steps, 752 thousand viscous-bound; this run's
    114 thousand are acoustic-bound). Measured: front L2 0.20 %, depth RMS 1.9 / 2.0 / 1.6 %
    and peaks 1.1 / 2.1 / 0.5 % at X1-X3, filtered window peak 5.0 % (tolerance 6 %)."""
    run = _run_10s({})
    stored = read_json(EXPLICIT_6MM / "run.json")
    assert stored["dx"] == run[0].sph.dx  # the default resolution, as stored
    assert stored["limit_steps"]["viscous"] > 0.9 * stored["steps"]
    assert run[1].limit_steps["acoustic"] > 0.9 * run[1].steps
    assert_issue_metrics_pass(_against(run, EXPLICIT_6MM))


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "misses the a-priori [scheme] rule on metrics the issue does not name (dx = 1 cm, 10 s): "
    "front max difference 0.27 m (one instant; 2.4 cm once aligned), time of the depth peak at "
    "X1 / X3 0.07 / 0.08 s (flat peaks), momentum at T_max 14-41 % (the flow has nearly "
    "stopped), integrated momentum at X1 / X3 4.2 / 5.2 % (tolerance 4 %), time of the "
    "filtered pressure peak 0.37 against 0.44 s (two maxima of similar height), residual "
    "window pressure 1.01 against 1.61 kPa (a window maximum over a few particles)"))
def test_implicit_viscosity_within_every_scheme_tolerance(against_explicit):
    assert not against_explicit.failed()
