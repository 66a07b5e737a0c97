"""Martin & Moyce (1952) water column with interFoam: front and residual height against the
experiment (``compare.experiments``, the same code and criteria as the SPH side), and mass."""
from __future__ import annotations

import pytest

from compare import cases
from compare.experiments import martin_moyce_errors
from compare.foam_adapter import run_case
from compare.series import read_csv
from foam_util import needs_foam

pytestmark = [pytest.mark.foam, pytest.mark.slow, needs_foam]

# T = t sqrt(2 g / a) = 3.15 at 0.17 s: the front is compared for T <= 3, the height for
# tau = t sqrt(g / a) <= 2 (0.153 s); 2 mm cells as the case file says.
T_END = 0.17


@pytest.fixture(scope="module")
def column(tmp_path_factory):
    case = cases.get("dambreak_water", {"run.t_end": T_END, "foam.ranks": 2})
    out = tmp_path_factory.mktemp("mm") / "foam"
    meta = run_case(case, out, progress=False)
    return case, meta, read_csv(out / "series.csv")


def test_front_and_height_against_martin_moyce(column):
    case, meta, series = column
    assert meta["dx"] == 0.002
    err = martin_moyce_errors(series, case)
    print(f"Martin & Moyce, interFoam 2 mm: {err}")  # the raw error is reported, not gated
    assert err["front_points"] > 10 and err["height_points"] > 5
    assert abs(err["front_offset_T"]) <= 0.3
    assert err["front_rms_shifted"] < 0.05
    assert err["height_rms"] < 0.03


def test_water_volume_is_conserved(column):
    _, meta, _ = column
    mv = meta["mud_volume"]
    assert mv["front_at_outflow_s"] is None  # a closed tank: nothing leaves
    assert mv["max_relative_drift_before_outflow"] < 1e-3
