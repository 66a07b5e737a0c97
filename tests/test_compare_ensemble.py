"""compare.ensemble: metrics of sets of realizations (synthetic flume series)."""
from __future__ import annotations

import pytest

from compare import cases
from compare.ensemble import compare_ensembles
from compare.metrics import compare, load_tolerances

from compare_util import flume_series

CASE = cases.get("slope20_h5")
SCHEME = load_tolerances("scheme")


def test_one_realization_each_is_the_pairwise_comparison():
    run, ref = flume_series(depth_scale=1.03, t_shift=0.02), flume_series()
    one = compare(run, ref, CASE, SCHEME).by_name()
    ens = compare_ensembles([run], [ref], CASE, SCHEME).by_name()
    assert ens.keys() == one.keys()
    for name, m in one.items():
        assert (ens[name].diff is None) == (m.diff is None), name
        if m.diff is not None:
            assert ens[name].diff == pytest.approx(m.diff, rel=1e-12, abs=1e-15), name
            assert ens[name].verdict == m.verdict, name


def test_peaks_are_judged_on_the_ensemble_means():
    """Depth peaks 5 % and 1 % above the reference's: one pair misses [scheme]'s 4 %, the
    sets differ by their means' 3 %."""
    runs = [flume_series(depth_scale=1.05), flume_series(depth_scale=1.01)]
    refs = [flume_series(), flume_series()]
    tol = SCHEME["depth.peak"]["tolerance"]
    assert compare(runs[0], refs[0], CASE, SCHEME).by_name()["depth.peak@X1"].diff > tol
    m = compare_ensembles(runs, refs, CASE, SCHEME).by_name()["depth.peak@X1"]
    assert m.diff == pytest.approx(0.03, rel=1e-9)
    assert m.value == pytest.approx(1.03 * m.reference, rel=1e-12)
    assert m.verdict == "pass"
    biased = [flume_series(depth_scale=1.05), flume_series(depth_scale=1.045)]
    m = compare_ensembles(biased, refs, CASE, SCHEME).by_name()["depth.peak@X1"]
    assert m.diff == pytest.approx(0.0475, rel=1e-9) and m.verdict == "fail"


def test_series_norms_are_the_mean_over_pairs():
    runs = [flume_series(t_shift=0.01), flume_series(t_shift=0.03)]
    refs = [flume_series(), flume_series(t_shift=-0.01)]
    pair = [compare(r, f, CASE, SCHEME).by_name()["front.rel_l2"].diff for r in runs for f in refs]
    assert len(set(pair)) > 1
    m = compare_ensembles(runs, refs, CASE, SCHEME).by_name()["front.rel_l2"]
    assert m.diff == pytest.approx(sum(pair) / 4, rel=1e-12)
    assert m.diff > min(pair)


def test_a_metric_missing_from_one_pair_is_not_judged():
    """No first contact recorded in one reference: its time is defined for one pair only."""
    refs = [flume_series(), flume_series(contact=None)]
    m = compare_ensembles([flume_series()], refs, CASE, SCHEME).by_name()
    assert m["pressure.first_contact"].diff is None
    assert m["pressure.first_contact"].verdict == "n/a"
    assert m["depth.peak@X1"].diff == 0.0  # the rest is judged as usual


def test_an_empty_set_is_refused():
    with pytest.raises(ValueError, match="at least one realization"):
        compare_ensembles([], [flume_series()], CASE, SCHEME)
