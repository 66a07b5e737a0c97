"""Martin & Moyce (1952) water column collapse (case ``dambreak_water``) against the shipped
experimental data, with the criteria of issue 2: front within 5 % RMS after one fitted time
offset dT <= 0.3 (the experiment's gate took time to open); column height for tau <= 2 within
3 % RMS with no shift. The raw front error is reported, not gated."""
import pytest

from compare import cases
from compare.experiments import martin_moyce_errors
from compare.series import Series
from sph_util import run_named


@pytest.fixture(scope="module")
def errors():
    case = cases.get("dambreak_water")
    _, res = run_named("dambreak_water")
    err = martin_moyce_errors(Series.from_rows(res.rows), case)
    print(f"Martin & Moyce SPH: {err}")
    return err


def test_front_after_one_offset(errors):
    assert errors["front_points"] >= 12
    assert abs(errors["front_offset_T"]) <= 0.3
    assert errors["front_rms_shifted"] < 0.05


def test_column_height(errors):
    # 2.3 % RMS at dx = a/25 with the split ghost velocity and delta-SPH (the defaults; 2.9 %
    # without delta-SPH); the paper's no-slip image everywhere gave 7.1 %: the column drained
    # too slowly.
    assert errors["height_points"] >= 8
    assert errors["height_rms"] < 0.03
