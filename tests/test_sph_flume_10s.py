"""The flume run to its end: slope20_h5 at dx = 1 cm for 10 s with SPH's defaults (delta-SPH,
implicit viscosity through "auto"), one run checked against two references nobody here tuned.

- The explicit run that honours every stability limit (the paper's time integration: the
  viscous limit dt <= 0.125 rho h^2 / mu_max binds 244 thousand of its 247 thousand steps),
  run once and stored in ``tests/data/slope20_h5_explicit_1cm/`` (its README says how),
  with five more realizations of it: the same run with its sums in other orders (particle
  order, Verlet skin). The implicit run takes the acoustic step instead (68 thousand steps).
  Every metric of ``compare.metrics`` is compared under the ``[scheme]`` tolerances of
  compare/baselines/tolerances.toml, set before the comparison at a fifth of the cross-code
  ones (a time integration that moved a result by a sizeable part of the SPH-VOF difference
  would not be an acceptable shortcut). At this resolution rounding alone moves some of them
  by as much: the depth peak at X3 spreads 70.1-71.2 mm over the explicit realizations and
  70.6-73.8 mm over eight implicit ones (1 and 2 threads, both orders, skins 0.2-0.4), so
  one pair of runs judges its noise as much as the scheme (0.03-5.3 % apart over the 48
  pairs, for a 4 % tolerance; the means of the eight and the six differ by 1.3 %). Three
  implicit realizations are therefore compared with the six explicit ones (``compare.ensemble``: peaks on the ensemble means, series norms
  averaged over the pairs). The observables issue 5 names (front, depth at X1-X3, peak
  obstacle pressure) are gated; the others miss that rule where they are ill-conditioned or
  noisy, and an xfail test records by how much. The gated ones are also checked at the
  default dx = 6 mm, against an explicit run stored there
  (``tests/data/slope20_h5_explicit_6mm/``), where issue 5 sets its time-to-solution target.
- interFoam's stored reference, for the pressure of the settled pile. By then the flow behind
  the 5 cm wall is nearly at rest, so the window maximum is the quasi-static pile pressure,
  rho g h plus the yield stress's share: a quantity both codes must agree on whatever their
  impact transients (the weakly compressible impact peak is c-bound and is reported, not
  tested, see docs/stability.md). A maximum over the few particles in the window moves by
  tens of percent with their arrangement: at dx = 1 cm the three implicit realizations give
  0.90, 1.08 and 1.00 kPa (the six explicit ones 0.86-1.61; 1.54, 1.01 and 1.05 before the
  kernels' sums were reassociated, ``sph.scheme.FASTMATH``), so their mean is compared:
  0.99 kPa against interFoam's 1.25 (-20 %; 1.20 before); the tolerance is the cross-code
  one of ``pressure.residual`` (30 %, 1.5 cm of pile on 5 cm).
"""
from __future__ import annotations

from pathlib import Path

import pytest

from compare import baseline, cases
from compare import filters as F
from compare.ensemble import compare_ensembles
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


# other realizations of the run: the same scheme with other orders of its sums (the keys
# compare.baseline ignores), the particles in the scene's order or a smaller Verlet skin
OTHER_ORDERS = ({"sph.reorder": False}, {"sph.neighbour_skin": 0.2})


def _against(run: tuple, stored: Path):
    """Every metric of a run against a stored explicit one, under [scheme] tolerances."""
    case, _, series = run
    return compare(series, read_csv(stored / "series.csv.gz"), case, load_tolerances("scheme"),
                   labels=("implicit", "explicit"))


def explicit_realizations() -> list[Series]:
    """The stored explicit run and its realizations (the same run with other sum orders)."""
    more = sorted((EXPLICIT / "realizations").glob("*.csv.gz"))
    return [read_csv(p) for p in [EXPLICIT / "series.csv.gz", *more]]


@pytest.fixture(scope="module")
def implicit_runs(flume_10s):
    """The run and two more realizations of it (``OTHER_ORDERS``)."""
    return [flume_10s] + [_run_10s({"sph.dx": 0.01, **o}) for o in OTHER_ORDERS]


def _residual(series: Series) -> float:
    return F.mean_over(*series.get("pressure_max", "obstacle"), T_END - FILTER_WINDOW, T_END)


@pytest.mark.slow
def test_residual_window_pressure_matches_interfoam(implicit_runs):
    ref = read_csv(baseline.folder("slope20_h5", "foam") / "series.csv")
    sph = sum(_residual(run[2]) for run in implicit_runs) / len(implicit_runs)
    vof = _residual(ref)
    assert 500.0 < vof < 3000.0  # the baseline's pile: about 1.25 kPa
    tol = load_tolerances("cross")["pressure.residual"]["tolerance"]
    assert sph == pytest.approx(vof, rel=tol)


@pytest.fixture(scope="module")
def against_explicit(implicit_runs):
    """Every metric of three implicit realizations against the six explicit ones (computed
    once): peaks and times on the ensemble means, series norms averaged over the pairs."""
    refs = explicit_realizations()
    assert len(refs) == 6
    return compare_ensembles([run[2] for run in implicit_runs], refs, implicit_runs[0][0],
                             load_tolerances("scheme"), labels=("implicit", "explicit"))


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
    Measured (dx = 1 cm, 10 s, the three realizations against the six): front L2 0.63 %,
    depth RMS 3.2 / 2.4 / 3.0 % and peaks 0.3 / 1.5 / 0.8 % at X1-X3, filtered window peak
    5.0 % (tolerances 2, 5, 4 and 6 %; before the reassociated sums: 0.63 %,
    2.8 / 2.2 / 2.8 %, 0.08 / 0.42 / 2.5 %, 5.0 %). Single pairs of the runs before them:
    depth peak at X3 0.35-5.3 %."""
    assert_issue_metrics_pass(against_explicit)


@pytest.mark.slow
def test_at_the_default_resolution_too():
    """The same at dx = 6 mm, the resolution of issue 5's 10 s time-to-solution target, against
    the explicit run stored there (753 thousand steps, 752 thousand viscous-bound; this run's
    114 thousand are acoustic-bound). Measured (particles in column order, 2 threads): front
    L2 0.21 %, depth RMS 2.0 / 2.1 / 1.8 % and peaks 1.3 / 1.0 / 0.25 % at X1-X3, filtered
    window peak 5.06 % (tolerance 6 %; before the reassociated sums 0.19 %,
    1.7 / 2.0 / 1.7 %, 1.0 / 2.1 / 0.5 %, 5.0 %, and in the scene's order 0.20 %,
    1.9 / 2.0 / 1.6 %, 1.1 / 2.1 / 0.5 %, 5.0 %). One realization against one: at this
    resolution the gated metrics stayed within tolerance in both orders."""
    run = _run_10s({})
    stored = read_json(EXPLICIT_6MM / "run.json")
    assert stored["dx"] == run[0].sph.dx  # the default resolution, as stored
    assert stored["limit_steps"]["viscous"] > 0.9 * stored["steps"]
    assert run[1].limit_steps["acoustic"] > 0.9 * run[1].steps
    assert_issue_metrics_pass(_against(run, EXPLICIT_6MM))


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "misses the a-priori [scheme] rule on metrics the issue does not name (dx = 1 cm, 10 s, "
    "three implicit realizations against six explicit ones): front max difference 0.29 m "
    "(one instant), time of the depth peak at X1 / X2 / X3 0.07 / 0.05 / 0.09 s (flat "
    "peaks), momentum at T_max at X1 / X3 32 / 8 % (the flow has nearly stopped), time of "
    "the filtered pressure peak 0.07 s (two maxima of similar height), the residual window "
    "pressure 19 % (a maximum over a few particles: the explicit realizations alone spread "
    "0.86-1.61 kPa); integrated momentum, which missed it in single pairs, is within it on "
    "the ensembles"))
def test_implicit_viscosity_within_every_scheme_tolerance(against_explicit):
    assert not against_explicit.failed()
