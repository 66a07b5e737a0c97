"""SPH's front over a dry no-slip bed against lubrication theory (case ``current_newtonian``: a
Newtonian current slow and thin enough for it, Reynolds number 0.06; compare.lubrication).

The flume's front is judged against interFoam's, and the two disagree past the obstacle
(docs/front_lag.md); this case judges it against physics neither code wrote. Measured (front
error, the largest over 1-10 s; at 10 s):

- dx = 1 cm: 6.5 % (6.3 %, SPH ahead); without delta-SPH 3.5 % at 1.7 s (-0.4 %): the lead is
  the density diffusion's swelling of a thin film (tests/test_sph_film.py's strict xfail);
- dx = 6 mm (the flume's default): 3.5 % (3.4 %); dx = 4 mm: 1.8 % (1.6 %): it converges.

Depth at the sensors (0.3, 0.9, 1.2 m; RMS over the theory's peak there, the flume's
``depth.rms``): 0.7 / 6.2 / 12.1 % at 1 cm, 0.6 / 4.5 / 8.2 % at 6 mm. Most of X3's is the
front's lead (the current arrives 0.2 s early there).
"""
import pytest

from compare import cases
from compare.lubrication import errors as theory_errors
from compare.series import Series
from sph_util import run_named

pytestmark = pytest.mark.slow
FRONT_TOL = 0.05  # issue 5's front agreement
DEPTH_TOL = 0.25  # the cross-code depth.rms tolerance (compare/baselines/tolerances.toml)


def _errors(overrides):
    """(front_error's triple, depth_error at each sensor) of one SPH run."""
    _, res = run_named("current_newtonian", overrides)
    case = cases.get("current_newtonian", overrides)
    e = theory_errors(case, Series.from_rows(res.rows))
    front = e["front_error_max"], e["front_error_max_at_s"], e["front_error_end"]
    depth = [e[f"depth_rms_X{i + 1}"] for i in range(len(case.sensors.x))]
    print(f"SPH {overrides}: front error {front[0]:.4f} at {front[1]:.2f} s, {front[2]:+.4f} "
          f"at the end; depth RMS {', '.join(f'{d:.4f}' for d in depth)}")
    return front, depth


@pytest.fixture(scope="module")
def errors():
    return {dx: _errors({"sph.dx": dx}) for dx in (0.01, 0.006)}


def test_front_and_depth_at_the_default_dx_agree_with_lubrication(errors):
    front, depth = errors[0.006]
    assert front[0] < FRONT_TOL
    assert max(depth) < DEPTH_TOL


def test_front_error_shrinks_with_dx(errors):
    # at least as dx^(1/2) from 1 cm to 6 mm (measured 6.3 -> 3.4 %, about dx^1.2)
    e10, e6 = errors[0.01][0][2], errors[0.006][0][2]
    assert 0.0 < e6 < e10 * (0.6 ** 0.5)


def test_without_density_diffusion_the_coarse_front_is_within_5_percent():
    front, _ = _errors({"sph.dx": 0.01, "sph.density_diffusion": 0.0})
    assert front[0] < FRONT_TOL
