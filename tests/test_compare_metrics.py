"""compare.metrics on synthetic runs whose differences are known in advance."""
import numpy as np
import pytest

from compare import cases
from compare.metrics import NEVER_GATED, compare, load_tolerances, reference_flow

from compare_util import flume_series

CASE = cases.get("slope20_h5")
CROSS = load_tolerances("cross")


def metrics(run, ref, **kw):
    return compare(run, ref, CASE, CROSS, **kw).by_name()


def test_identical_runs_pass_everything_gated():
    s = flume_series()
    comp = compare(s, flume_series(), CASE, CROSS)
    gated = [m for m in comp.metrics if m.verdict in ("pass", "fail")]
    assert len(gated) >= 24  # all but momentum at T_max (the pulses are over by 1 s)
    assert not comp.failed()
    for m in gated:
        assert m.diff == pytest.approx(0.0, abs=1e-12), m.name


def test_front_scaled_by_20_percent_has_rel_l2_of_0_2_and_fails():
    ref = flume_series(t_end=0.5)
    run = flume_series(t_end=0.5, front=lambda t: 1.2 * (0.45 + 2.0 * t))
    m = metrics(run, ref)
    assert m["front.rel_l2"].value == pytest.approx(0.2, rel=1e-9)
    assert m["front.rel_l2"].verdict == "fail"
    assert m["front.max_diff"].value == pytest.approx(0.2 * (0.45 + 2.0 * 0.5), rel=1e-9)


def test_front_is_compared_only_until_the_outflow():
    ref = flume_series(t_end=2.0)      # reaches 2.98 m at 1.265 s, then stays at 3 m
    run = flume_series(t_end=2.0, front=lambda t: np.where(t < 1.2, 0.45 + 2.0 * t, 0.0))
    comp = compare(run, ref, CASE, CROSS)
    assert comp.context["front_until"] == pytest.approx((2.98 - 0.45) / 2.0, abs=1e-9)
    # before 1.2 s the fronts agree; the 0 afterwards (t in 1.2..1.265) is still inside
    assert comp.by_name()["front.max_diff"].value == pytest.approx(0.45 + 2.0 * 1.26, abs=0.03)


def test_late_surge_fails_arrival_raw_but_passes_aligned():
    ref, run = flume_series(t_end=1.5), flume_series(t_end=1.5, t_shift=0.15)
    m = metrics(run, ref)
    for i in (1, 2, 3):
        assert m[f"front.arrival@X{i}"].diff == pytest.approx(0.15, abs=1e-9)
        assert m[f"front.arrival@X{i}"].verdict == "fail"
    assert m["front.rel_l2"].verdict == "fail"
    assert m["front.rel_l2_aligned"].value == pytest.approx(0.0, abs=1e-9)
    assert m["front.rel_l2_aligned"].verdict == "reported"   # explains, never gates
    assert m["depth.t_peak@X1"].diff == pytest.approx(0.15, abs=0.011)


def test_arrival_when_only_one_front_arrives():
    ref = flume_series(t_end=1.0, front=lambda t: 0.45 + 0.5 * t)   # never reaches 1.2 m
    m = metrics(flume_series(t_end=1.0), ref)                       # reaches X1 at 0.375 s
    a = m["front.arrival@X1"]
    assert a.lower_bound and a.diff == pytest.approx(1.0 - 0.375, abs=1e-9)
    assert a.verdict == "fail"
    # reaching X3 at 0.675 s in a run ending at 0.7 s: only "at least 0.025 s" -> undecided
    ref = flume_series(t_end=0.7, front=lambda t: 0.45 + 0.5 * t)
    m = metrics(flume_series(t_end=0.7), ref)
    assert m["front.arrival@X3"].verdict == "n/a"


@pytest.mark.parametrize("scale, verdict", [(1.1, "pass"), (1.3, "fail")])
def test_depth_peak_relative_difference(scale, verdict):
    m = metrics(flume_series(depth_scale=scale), flume_series())
    d = m["depth.peak@X1"]
    assert d.value == pytest.approx(0.04 * scale, rel=1e-6)
    assert d.reference == pytest.approx(0.04, rel=1e-6)
    assert d.diff == pytest.approx(scale - 1, rel=1e-6) and d.verdict == verdict
    # RMS of (s - 1) g(t) over the VOF peak: (s-1) * sqrt(mean(g^2)) / 1 with g the gaussian
    t = np.arange(0.0, 1.0 + 1e-9, 0.01)
    g = np.exp(-(((t - 0.48) / 0.08) ** 2))
    assert m["depth.rms@X1"].diff == pytest.approx((scale - 1) * np.sqrt(np.mean(g ** 2)),
                                                   rel=1e-6)


def test_no_flow_at_a_sensor_is_not_applicable():
    m = metrics(flume_series(t_end=0.3), flume_series(t_end=0.3))
    for key in ("depth.peak@X3", "depth.rms@X3", "momentum.at_tmax@X3"):
        assert m[key].verdict == "n/a" and "no flow" in m[key].note


def test_momentum_at_t_max_is_taken_at_the_end_of_the_common_time():
    ref = flume_series(t_end=0.6)
    run = flume_series(t_end=1.0, depth_scale=1.5)
    m = metrics(run, ref)
    # at T_max = 0.6 s both are at the gaussian of X1 (t_arr + 0.105 = 0.48 s)
    g = 0.04 * np.exp(-(((0.6 - 0.48) / 0.08) ** 2)) * 2000 * 2
    assert m["momentum.at_tmax@X1"].reference == pytest.approx(g, rel=1e-6)
    assert m["momentum.at_tmax@X1"].diff == pytest.approx(0.5, rel=1e-6)
    assert m["momentum.at_tmax@X1"].verdict == "fail"


def _box(p0, spike=0.0, start=0.4, rise=0.0):
    def f(t):
        v = np.where(t >= start, p0, 0.0)
        if rise:
            v = np.where((t >= start) & (t < start + rise), p0 * (t - start) / rise, v)
        return v + np.where(np.abs(t - 0.5) < 1e-4, spike, 0.0)
    return f


def test_raw_and_filtered_pressure_peaks():
    ref = flume_series(pressure=_box(2000.0))
    run = flume_series(pressure=_box(2000.0, spike=50000.0))   # one 50 kPa sample at 0.5 s
    m = metrics(run, ref)
    assert m["pressure.peak_raw"].value == pytest.approx(52000.0)
    assert m["pressure.peak_raw"].verdict == "fail"             # 25x: beyond a factor 2
    assert m["pressure.peak_filtered"].value == pytest.approx(2000 + 50000 / 25, rel=1e-6)
    assert m["pressure.peak_filtered"].verdict == "fail"        # +100 %
    assert m["pressure.residual"].diff == pytest.approx(0.0, abs=1e-9)
    assert m["force.peak_filtered"].reference == pytest.approx(2000 * 0.05, rel=1e-6)


def test_rise_time_is_reported_never_gated():
    ref = flume_series(pressure=_box(2000.0, rise=0.002), contact=0.4)
    run = flume_series(pressure=_box(2000.0, rise=0.05), contact=0.4)
    m = metrics(run, ref)
    r = m["pressure.rise_time"]
    assert r.value == pytest.approx(0.05, abs=3e-4) and r.reference == pytest.approx(0.002,
                                                                                       abs=3e-4)
    assert r.verdict == "reported" and r.tolerance is None
    assert set(NEVER_GATED) <= set(m) and all(m[k].verdict == "reported" for k in NEVER_GATED)
    assert m["pressure.first_contact"].diff == 0.0


def test_no_contact_in_either_run():
    m = metrics(flume_series(pressure=lambda t: 0 * t, contact=None),
                flume_series(pressure=lambda t: 0 * t, contact=None))
    assert m["pressure.peak_filtered"].verdict == "n/a"
    assert "no contact" in m["pressure.peak_filtered"].note


def test_ratios_with_reference_flows():
    h0 = flume_series(pressure=_box(1000.0))
    m = metrics(flume_series(pressure=_box(3000.0)), flume_series(pressure=_box(2000.0)),
                run_h0=h0, ref_h0=h0)
    assert m["pressure.peak_over_pref"].value == pytest.approx(3.0, rel=1e-6)
    assert m["pressure.peak_over_pref"].reference == pytest.approx(2.0, rel=1e-6)
    assert m["pressure.peak_over_pref"].verdict == "fail"        # 50 % apart
    rf = reference_flow(h0, CASE, 1.0)
    assert rf["U"] == pytest.approx(2.0) and rf["P_th"] == pytest.approx(2000 * 4.0)
    assert m["pressure.peak_over_pth"].value == pytest.approx(3000 / 8000, rel=1e-6)
    without = metrics(flume_series(), flume_series())
    assert without["pressure.peak_over_pref"].verdict == "n/a"


def test_tolerance_file_covers_every_gated_family_with_a_reason():
    comp = compare(flume_series(), flume_series(), CASE, CROSS)
    fams = {m.family for m in comp.metrics}
    assert fams <= set(CROSS), fams - set(CROSS)
    for name in ("cross", "self", "scheme"):
        for fam, e in load_tolerances(name).items():
            assert len(e["why"]) > 20
            assert e["gate"] == (fam not in NEVER_GATED and e["gate"])
            if e["gate"]:
                assert e["tolerance"] is not None and e["tolerance"] > 0
    assert not any(load_tolerances("cross")[f]["gate"] for f in NEVER_GATED)
