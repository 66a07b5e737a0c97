"""The lubrication reference of case ``current_newtonian`` (compare.lubrication) against what
is known without it: Huppert's (1982) similarity front, which the equation without its
along-bed pressure term reaches exactly once the rarefaction from a rectangular release has
caught the front; the conservation of the released area; and convergence in the cell size."""
import numpy as np
import pytest

from compare import cases
from compare.lubrication import current, front_error, of_case, similarity_front

CASE = cases.get("current_newtonian")
G_ALONG, G_Y = CASE.gravity_vector
NU = CASE.fluid.viscosity / CASE.fluid.density
AREA = CASE.reservoir.length * CASE.reservoir.depth


def test_without_the_pressure_term_the_front_is_huppert_s():
    t = np.array([10.0, 100.0, 1000.0])
    c = current(CASE.reservoir.length, CASE.reservoir.depth, G_ALONG, 1e-9 * -G_Y, NU, t,
                30.0, cell=4e-3)
    exact = similarity_front(AREA, G_ALONG, NU, t)
    assert np.abs(c.front / exact - 1.0).max() < 0.002  # measured 0.0005: one cell at 10 s
    # and the depth profile behind the front: h = (nu x / (g sin t))^(1/2)
    x = c.x[(c.x > 0.3 * c.front[-1]) & (c.x < 0.9 * c.front[-1])]
    h = np.interp(x, c.x, c.h[-1])
    assert np.abs(h / np.sqrt(NU * x / (G_ALONG * t[-1])) - 1.0).max() < 0.01


def test_area_is_conserved_and_cells_converge():
    t = np.array([1.0, 4.0, 10.0])
    fine = of_case(CASE, t, cell=1e-3)
    coarse = of_case(CASE, t, cell=4e-3)
    for c, cell in ((fine, 1e-3), (coarse, 4e-3)):
        assert c.h.sum(axis=1) * cell == pytest.approx(np.full(3, AREA), rel=1e-10)
        assert c.h.min() >= 0.0
    # 4 mm against 1 mm cells: within 0.5 % at every time, a tenth of the 5 % the codes are
    # held to (measured 0.21 %, 3 mm: the front moves by whole cells)
    assert np.abs(coarse.front / fine.front - 1.0).max() < 0.005


def test_front_error_and_bad_input():
    t = np.linspace(0.0, 10.0, 11)
    ref = of_case(CASE, t).front
    worst, at, last = front_error(CASE, t, 1.02 * ref)
    assert worst == pytest.approx(0.02) and last == pytest.approx(0.02) and at >= 1.0
    with pytest.raises(ValueError, match="not Newtonian"):
        of_case(cases.get("slope20_h0"), t)
    with pytest.raises(ValueError, match="room"):
        current(0.6, 0.1, G_ALONG, -G_Y, NU, np.array([10.0]), 1.0)
    with pytest.raises(ValueError, match="positive"):
        current(0.6, -0.1, G_ALONG, -G_Y, NU, np.array([1.0]), 2.0)
