"""compare.align and compare.filters on signals with known answers."""
import numpy as np
import pytest

from compare import filters as F
from compare.align import (alignments, arrival_time, common_range, on_common_grid, pair,
                           resample)

from compare_util import flume_series


def test_resample_never_extrapolates():
    t = np.linspace(0.0, 1.0, 11)
    assert resample(t, 2 * t, np.array([0.25, 0.5]))[1] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="no extrapolation"):
        resample(t, 2 * t, np.array([0.5, 1.1]))
    with pytest.raises(ValueError):
        resample(t, 2 * t, np.array([-0.1]))


def test_common_grid_stays_inside_both_ranges_at_the_coarser_step():
    ta = np.arange(0.0, 1.0 + 1e-9, 0.01)   # SPH: 0..1 s every 10 ms
    tb = np.arange(0.2, 2.0 + 1e-9, 0.05)   # VOF: 0.2..2 s every 50 ms
    a = on_common_grid(ta, 3 * ta + 1, tb, -tb)
    assert a.t[0] == pytest.approx(0.2) and a.t[-1] <= 1.0 + 1e-12
    assert np.allclose(np.diff(a.t), 0.05)
    assert np.allclose(a.sph, 3 * a.t + 1) and np.allclose(a.foam, -a.t)  # linear: exact
    assert on_common_grid(ta, ta, tb + 5, tb) is None                    # no overlap
    assert common_range(ta, tb) == pytest.approx((0.2, 1.0))
    cut = on_common_grid(ta, ta, tb, tb, t_max=0.5)
    assert cut.t[-1] <= 0.5 + 1e-12


def test_arrival_time_interpolates_between_samples():
    t = np.arange(0.0, 1.0, 0.01)
    front = 0.45 + 2.0 * t
    assert arrival_time(t, front, 1.2) == pytest.approx(0.375)
    assert arrival_time(t, front, 5.0) is None
    assert arrival_time(t, front, 0.1) == 0.0


def test_arrival_alignment_recovers_a_known_shift():
    ref = flume_series()
    late = flume_series(t_shift=0.1)   # the same flow 0.1 s later
    raw, arr = alignments(late, ref, 1.2)
    assert raw.offset == 0.0
    assert arr.offset == pytest.approx(-0.1, abs=1e-9)
    p_raw = pair(late, ref, "front", "bed", raw)
    p_arr = pair(late, ref, "front", "bed", arr)
    assert np.max(np.abs(p_raw.sph - p_raw.foam)) > 0.15   # 0.1 s at 2 m/s = 0.2 m
    assert np.max(np.abs(p_arr.sph - p_arr.foam)) < 1e-9


def test_arrival_alignment_unavailable_says_why():
    ref = flume_series(t_end=0.3)      # front at 1.05 m: never reaches X1
    raw, arr = alignments(flume_series(), ref, 1.2)
    assert not arr.available and "VOF front does not reach X1" in arr.reason
    assert pair(flume_series(), ref, "front", "bed", arr) is None


def test_moving_average_of_a_box_and_a_spike():
    dt, P = 2e-4, 1000.0
    t = np.arange(0.0, 0.2, dt)
    v = np.where((t > 0.05) & (t < 0.15), P, 0.0)
    v[500] += 10 * P                   # one sample, inside the box
    tf, vf = F.moving_average(t, v, 0.005)
    # 25 samples in 5 ms: the spike adds 10 P / 25 to the box
    assert vf.max() == pytest.approx(P + 10 * P / 25, rel=1e-9)
    assert F.peak(tf, vf)[1] == pytest.approx(t[500], abs=0.0025 + 1e-9)  # within half a window
    assert vf[375] == pytest.approx(P)    # flat inside the box (t = 0.075 s), away from the spike
    assert vf[0] == 0.0                            # no padding with invented values
