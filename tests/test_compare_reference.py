"""compare.reference: P_ref and P_th of a reference flow (h0), and their absence."""
import numpy as np
import pytest

from compare import cases
from compare.metrics import compare, load_tolerances
from compare.reference import reference_flow
from compare.series import Series

from compare_util import flume_series

CASE = cases.get("slope20_h5")
CROSS = load_tolerances("cross")


def _box(p):
    return lambda t: np.where(t >= 0.4, p, 0.0)


def _with_section(base: Series, t, depth, velocity) -> Series:
    """``base`` plus an Xobs section with the given depth and velocity histories."""
    rows = [(ti, q, "Xobs", vi) for q, v in (("depth", depth), ("velocity", velocity),
                                              ("discharge", depth * velocity))
            for ti, vi in zip(t, v)]
    add = Series.from_rows(rows)
    return Series(*(np.concatenate([getattr(base, c), getattr(add, c)])
                    for c in ("time", "quantity", "probe", "value")))


def test_u_and_h_are_taken_at_x_obs_at_the_peak_discharge():
    t = np.arange(0.0, 1.0001, 0.01)
    # depth peaks at 0.5 s, velocity falls from 3 m/s: discharge d u peaks before the depth
    depth = 0.05 * np.exp(-((t - 0.5) / 0.1) ** 2)
    velocity = np.maximum(3.0 - 4.0 * t, 0.0)
    h0 = _with_section(flume_series(pressure=_box(1000.0), obstacle_section=False), t, depth,
                       velocity)
    rf = reference_flow(h0, CASE, 1.0)
    q = depth * velocity
    i = int(np.argmax(q))
    assert 0 < i < int(np.argmax(depth))  # not the time of the peak depth
    assert rf["t_q"] == pytest.approx(t[i])
    assert rf["U"] == pytest.approx(velocity[i]) and rf["h"] == pytest.approx(depth[i])
    assert rf["P_th"] == pytest.approx(2000.0 * velocity[i] ** 2)
    assert rf["P_ref"] == pytest.approx(1000.0, rel=1e-6)
    assert rf["why"] == {}


def test_a_run_without_the_section_has_no_p_th_and_says_why():
    h0 = flume_series(pressure=_box(1000.0), obstacle_section=False)
    rf = reference_flow(h0, CASE, 1.0)
    assert rf["P_ref"] == pytest.approx(1000.0, rel=1e-6)  # the window is still there
    assert rf["P_th"] is None and rf["U"] is None and rf["h"] is None
    assert "no section at X_obs" in rf["why"]["P_th"]
    # and the metrics carry the reason, with no number
    m = compare(flume_series(pressure=_box(3000.0)), flume_series(pressure=_box(2000.0)),
                CASE, CROSS, run_h0=flume_series(pressure=_box(1000.0)), ref_h0=h0).by_name()
    pth = m["pressure.peak_over_pth"]
    assert pth.value == pytest.approx(3000.0 / 8000.0, rel=1e-6)  # the SPH h0 has Xobs
    assert pth.reference is None and pth.verdict == "n/a"
    assert "P_th not available" in pth.note and "VOF: the reference run has no section" \
        in pth.note
    pref = m["pressure.peak_over_pref"]  # P_ref needs no section: both sides have it
    assert (pref.value, pref.reference) == pytest.approx((3.0, 2.0), rel=1e-6)


def test_before_the_flow_reaches_x_obs_and_without_any_reference_run():
    rf = reference_flow(flume_series(pressure=_box(1000.0)), CASE, 0.15)
    assert rf["P_th"] is None and "no discharge through X_obs by 0.15 s" in rf["why"]["P_th"]
    assert rf["P_ref"] is None and "not reached X_obs" in rf["why"]["P_ref"]
    m = compare(flume_series(pressure=_box(3000.0)), flume_series(pressure=_box(2000.0)),
                CASE, CROSS).by_name()
    for name in ("pressure.peak_over_pref", "pressure.peak_over_pth"):
        assert m[name].value is None and m[name].verdict == "n/a"
        assert "SPH: no reference (h0) run; VOF: no reference (h0) run" in m[name].note
