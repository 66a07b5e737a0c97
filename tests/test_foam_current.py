"""interFoam's front over a dry no-slip bed against lubrication theory (case
``current_newtonian``; compare.lubrication), the check tests/test_sph_current.py makes of SPH.

On 1 cm cells the front agrees with the theory (2.3 %; depth RMS at X1-X3 0.1 / 8.6 / 13.0 %).
On the 5 mm cells of the flume's VOF reference it runs ahead, 11.3 % (and 11.2 % on 2.5 mm
cells): the cells on the bed hold air (alpha 0.7-0.9, as on the flume's bed, see
docs/front_lag.md), the mud slides on it, and the current at 10 s is a slab about 38 mm deep
where the theory has 23-53 mm (depth RMS 5.0 / 25.2 / 36.1 %). The strict xfail keeps that
measured; it will report when a change of the VOF set-up mends it.

interIsoFoam (``foam.solver``, geometric advection) on 1 cm cells is within 1.0 % of the
theory throughout (depth RMS 0.1 / 3.8 / 5.7 %; air in 1.5 % of the bed cells under the mud,
0.09 % of the mud lost). On the 5 mm cells it leaves air in 12 %
of the bed cells under the mud (interFoam 90 %) and ends 0.5 % from the theory, but leads it
by up to 7.6 % on the way (at 3.3 s) and loses 0.36 % of its mud (interFoam 4e-6): its
strict xfails keep those two.
"""
import pytest

from compare import cases
from compare.foam_adapter import VOLUME_TOL, run_case
from compare.lubrication import errors as theory_errors
from compare.report import BED_AIR_WARN
from compare.series import read_csv
from foam_util import needs_foam

pytestmark = [pytest.mark.foam, pytest.mark.slow, needs_foam]
FRONT_TOL = 0.05  # issue 5's front agreement, as for SPH
DEPTH_TOL = 0.25  # the cross-code depth RMS tolerance, as tests/test_sph_current.py holds SPH


def _against_theory(out, dx, solver="interFoam"):
    """Run the current with ``solver`` on ``dx`` cells into ``out``: (run.json, its errors
    against the theory)."""
    case = cases.get("current_newtonian", {"foam.dx": dx, "foam.ranks": 2,
                                           "foam.solver": solver})
    meta = run_case(case, out, progress=False)
    e = theory_errors(case, read_csv(out / "series.csv"))
    print(f"{solver} {dx * 1e3:g} mm: {e}, bed air {meta['bed_air']}, "
          f"mud {meta['mud_volume']}")
    return meta, e


def _front_error(tmp_path, dx):
    return _against_theory(tmp_path / "foam", dx)[1]["front_error_max"]


def test_front_on_1cm_cells_is_within_5_percent_of_lubrication(tmp_path):
    assert _front_error(tmp_path, 0.01) < FRONT_TOL  # measured 2.3 % (+2.2 % at 10 s)


@pytest.mark.xfail(strict=True, reason="interFoam at 5 mm: front 11.3 % ahead of lubrication "
                   "theory (at 5.25 s; +10.1 % at 10 s): air in the bed cells")
def test_front_on_the_reference_mesh_is_within_5_percent_of_lubrication(tmp_path):
    assert _front_error(tmp_path, 0.005) < FRONT_TOL


def test_interisofoam_on_1cm_cells_is_within_5_percent_of_lubrication(tmp_path):
    e = _against_theory(tmp_path / "foam", 0.01, "interIsoFoam")[1]
    assert e["front_error_max"] < FRONT_TOL  # measured 0.97 % (at 9.95 s)
    for k in ("depth_rms_X1", "depth_rms_X2", "depth_rms_X3"):
        assert e[k] < DEPTH_TOL, k  # measured 0.1 / 3.8 / 5.7 %


@pytest.fixture(scope="module")
def iso_5mm(tmp_path_factory):
    """interIsoFoam on the reference's 5 mm cells: (run.json, errors against the theory)."""
    return _against_theory(tmp_path_factory.mktemp("iso") / "foam", 0.005, "interIsoFoam")


def test_interisofoam_ends_on_the_theory_with_little_bed_air(iso_5mm):
    meta, e = iso_5mm
    assert meta["solver"] == "interIsoFoam"
    assert abs(e["front_error_end"]) < FRONT_TOL  # measured +0.5 % at 10 s
    assert meta["bed_air"]["share_with_air"] < BED_AIR_WARN  # measured 12 % (interFoam 90 %)


@pytest.mark.xfail(strict=True, reason="interIsoFoam at 5 mm: front 7.6 % ahead of the theory "
                   "at 3.3 s (0.5 % at 10 s)")
def test_interisofoam_front_is_within_5_percent_throughout(iso_5mm):
    assert iso_5mm[1]["front_error_max"] < FRONT_TOL


@pytest.mark.xfail(strict=True, reason="interIsoFoam at 5 mm loses 0.36 % of its mud over 10 s "
                   "(the volume check allows 0.1 %)")
def test_interisofoam_keeps_its_mud(iso_5mm):
    assert iso_5mm[0]["mud_volume"]["max_relative_drift_before_outflow"] <= VOLUME_TOL
