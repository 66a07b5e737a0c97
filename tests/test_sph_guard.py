"""The wall guard (sph.guard): a particle a step carried through a wall is mirrored back across
it with its velocity into the wall removed, one inside an obstacle leaves by the nearest face,
the walls whose flags are off are not walls, and crossings deeper than the threshold are
counted apart from contacts."""
from __future__ import annotations

import numpy as np
import pytest

from sph.guard import clamp
from sph.scheme import OBSTACLES

LENGTH, HEIGHT, TOO_DEEP = 3.0, 0.4, 0.001
WALL = np.array([[1.0, 0.0, 1.01, 0.05]])  # x0, y0, x1, y1: the flume's 5 cm obstacle


def _clamp(points, velocities, walls=(1, 1, 1), rects=WALL, scheme=OBSTACLES):
    x, y = (np.array(c, dtype=float) for c in zip(*points))
    u, v = (np.array(c, dtype=float) for c in zip(*velocities))
    n, deep = clamp(x, y, u, v, LENGTH, HEIGHT, TOO_DEEP, *walls, rects, scheme)
    return n, deep, x, y, u, v


def test_a_particle_inside_the_fluid_is_left_alone():
    n, deep, x, y, u, v = _clamp([(0.5, 0.1)], [(-1.0, -2.0)])
    assert (n, deep) == (0, 0)
    assert (x[0], y[0], u[0], v[0]) == (0.5, 0.1, -1.0, -2.0)


@pytest.mark.parametrize("point, velocity, where, speed", [
    ((0.5, -0.002), (1.0, -0.5), (0.5, 0.002), (1.0, 0.0)),  # through the bed
    ((-0.003, 0.1), (-0.2, 0.3), (0.003, 0.1), (0.0, 0.3)),  # the upstream wall
    ((3.004, 0.1), (0.5, 0.3), (2.996, 0.1), (0.0, 0.3)),  # the downstream wall
    ((0.5, 0.402), (0.1, 0.7), (0.5, 0.398), (0.1, 0.0)),  # the top
])
def test_a_wall_crossed_mirrors_the_particle_and_stops_it_going_in(point, velocity, where,
                                                                     speed):
    n, deep, x, y, u, v = _clamp([point], [velocity])
    assert (n, deep) == (1, 1)  # 2-4 mm deep: past the 1 mm threshold
    assert (x[0], y[0]) == pytest.approx(where, abs=1e-12)
    assert (u[0], v[0]) == pytest.approx(speed, abs=1e-12)


def test_a_particle_moving_away_keeps_its_velocity():
    """Mirrored, but already leaving the wall (a bounce in the same step): kept."""
    _, _, _, y, _, v = _clamp([(0.5, -0.002)], [(0.0, 0.4)])
    assert (y[0], v[0]) == pytest.approx((0.002, 0.4))


@pytest.mark.parametrize("point, where, speed", [
    ((1.002, 0.02), (0.998, 0.02), (0.0, -1.0)),  # nearest the upstream face
    ((1.009, 0.02), (1.011, 0.02), (1.0, -1.0)),  # nearest the downstream face: leaving
    ((1.005, 0.049), (1.005, 0.051), (1.0, 0.0)),  # nearest the top
])
def test_a_particle_in_the_obstacle_leaves_by_the_nearest_face(point, where, speed):
    """Moving at (1, -1) m/s inside a 1 cm thick, 5 cm high wall: put out through the
    nearest face, mirrored, and its velocity component back into the wall removed."""
    n, _, x, y, u, v = _clamp([point], [(1.0, -1.0)])
    assert n == 1
    assert (x[0], y[0]) == pytest.approx(where, abs=1e-12)
    assert (u[0], v[0]) == pytest.approx(speed, abs=1e-12)


def test_walls_switched_off_and_obstacles_without_the_switch_are_not_walls():
    points = [(-0.003, 0.1), (3.004, 0.1), (0.5, 0.402), (1.005, 0.02)]
    n, _, x, y, _, _ = _clamp(points, [(0.0, 0.0)] * 4, walls=(0, 0, 0), scheme=0)
    assert n == 0
    assert list(zip(x, y)) == points


def test_a_contact_counts_as_a_clamp_but_not_as_deep():
    """A particle resting on the bed a hair below it (the routine event) against one 2 mm
    through it."""
    n, deep, _, y, _, _ = _clamp([(0.5, -1e-11), (0.7, -0.002)], [(0.0, -0.1)] * 2)
    assert (n, deep) == (2, 1)
    assert y[0] == pytest.approx(1e-11) and y[1] == pytest.approx(0.002)
