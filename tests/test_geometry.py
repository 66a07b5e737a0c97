"""Wall description (sph.geometry) and mirrored ghosts (sph.ghosts) on hand-placed particles."""
import numpy as np
import pytest

from sph.geometry import FAR, Domain, Rect
from sph.ghosts import GHOST_COLS, SEGMENT, make_ghosts

X0, THICK, HOB = 1.0, 0.01, 0.05  # obstacle: upstream face, thickness, height
X1 = X0 + THICK
H = 1.2 * 0.006
SUPPORT = 2 * H  # 14.4 mm


@pytest.fixture(scope="module")
def flume():
    return Domain(length=3.0, height=0.4, upstream_wall=True, downstream_wall=False,
                  outflow=True, obstacles=(Rect(X0, X1, HOB),))


@pytest.fixture(scope="module")
def walls(flume):
    return flume.arrays()


def in_fluid(px, py):
    """The fluid region of the flume: the box minus the obstacle."""
    in_box = 0.0 < px < 3.0 and 0.0 < py < 0.4
    in_obstacle = X0 < px < X1 and 0.0 < py < HOB
    return in_box and not in_obstacle


def ghosts_of(walls, *points):
    x = np.array([p[0] for p in points], float)
    y = np.array([p[1] for p in points], float)
    return make_ghosts(x, y, len(x), walls, SUPPORT)


# ----------------------------------------------------------------- Domain.arrays
def test_flume_counts(walls):
    # bed, upstream wall, three obstacle faces; no downstream wall (outflow)
    assert walls["segments"].shape == (5, 7)
    assert walls["concave"].shape == (3, 6)   # upstream corner, both feet of the obstacle
    assert walls["convex"].shape == (2, 6)    # the obstacle's top corners
    np.testing.assert_array_equal(walls["obstacles"], [[X0, 0.0, X1, HOB]])


def test_segments_tangents_lengths(walls):
    for p0x, p0y, tx, ty, ln, nx, ny in walls["segments"]:
        assert np.hypot(tx, ty) == pytest.approx(1.0)
        assert np.hypot(nx, ny) == pytest.approx(1.0)
        assert tx * nx + ty * ny == pytest.approx(0.0)
        assert ln > 0


def test_normals_point_into_the_fluid(walls):
    eps = 1e-4
    for p0x, p0y, tx, ty, ln, nx, ny in walls["segments"]:
        for frac in (0.25, 0.5, 0.75):
            mx, my = p0x + frac * ln * tx, p0y + frac * ln * ty
            assert in_fluid(mx + eps * nx, my + eps * ny), (mx, my, nx, ny)
            assert not in_fluid(mx - eps * nx, my - eps * ny), (mx, my, nx, ny)


def test_concave_corners(walls):
    corners = {(c[0], c[1]) for c in walls["concave"]}
    assert corners == {(0.0, 0.0), (X0, 0.0), (X1, 0.0)}
    for c in walls["concave"]:
        quadrants = _quadrants(c, walls["segments"])
        # fluid only in the quadrant where both distances are positive
        assert quadrants == {"both": True, "only1": False, "only2": False, "none": False}, c


def test_convex_corners(walls):
    corners = {(c[0], c[1]) for c in walls["convex"]}
    assert corners == {(X0, HOB), (X1, HOB)}
    for c in walls["convex"]:
        quadrants = _quadrants(c, walls["segments"])
        # the fluid wraps around: solid only where both distances are negative
        assert quadrants == {"both": True, "only1": True, "only2": True, "none": False}, c
        # the diagonal quadrant is beside neither face
        px, py = c[0] + 1e-3 * (c[2] + c[4]), c[1] + 1e-3 * (c[3] + c[5])
        assert py > HOB and not (X0 <= px <= X1)


def _quadrants(corner, segments, eps=1e-4):
    cx, cy, n1x, n1y, n2x, n2y = corner
    normals = {(s[5], s[6]) for s in segments}
    assert (n1x, n1y) in normals and (n2x, n2y) in normals
    assert n1x * n2x + n1y * n2y == 0.0
    at = lambda a, b: in_fluid(cx + eps * (a * n1x + b * n2x), cy + eps * (a * n1y + b * n2y))
    return {"both": at(1, 1), "only1": at(1, -1), "only2": at(-1, 1), "none": at(-1, -1)}


def test_walls_of_a_channel_and_a_closed_tank():
    ch = Domain(length=0.01, height=0.02, upstream_wall=False, top_wall=True,
                periodic=True).arrays()
    assert ch["segments"].shape[0] == 2
    np.testing.assert_allclose(ch["segments"][:, 4], 2 * FAR)
    assert ch["concave"].shape[0] == 0 and ch["convex"].shape[0] == 0
    tank = Domain(length=0.2, height=0.15, downstream_wall=True, top_wall=True).arrays()
    assert tank["segments"].shape[0] == 4 and tank["concave"].shape[0] == 4


@pytest.mark.parametrize("kwargs", [
    dict(periodic=True),                                        # periodic with an end wall
    dict(obstacles=(Rect(2.995, 3.005, 0.05),)),                # sticks out downstream
    dict(obstacles=(Rect(1.0, 1.01, 0.4),)),                    # as high as the domain
    dict(obstacles=(Rect(1.0, 1.01, 0.0),)),                    # no height
])
def test_domain_refuses_impossible_walls(kwargs):
    with pytest.raises(ValueError):
        Domain(length=3.0, height=0.4, **kwargs)


# ----------------------------------------------------------------- ghosts
def test_bed_mirror(walls):
    d = 0.004
    g = ghosts_of(walls, (0.5, d))
    assert g.shape == (1, GHOST_COLS)
    xg, yg, parent, r00, r01, r11, sign, ax, ay, kind, _ = g[0]
    assert kind == SEGMENT
    assert (xg, yg) == pytest.approx((0.5, -d))
    assert parent == 0 and sign == -1.0
    assert (r00, r01, r11) == (1.0, 0.0, -1.0)  # reflection across y = 0
    assert (ax, ay) == pytest.approx((0.5, 0.0))


def test_upstream_corner_gets_two_mirrors_and_the_point_reflection(walls):
    px, py = 0.003, 0.005
    g = ghosts_of(walls, (px, py))
    assert g.shape[0] == 3
    got = {(round(r[0], 12), round(r[1], 12), r[6]) for r in g}
    assert got == {(px, -py, -1.0), (-px, py, -1.0), (-px, -py, 1.0)}
    corner = g[g[:, 6] == 1.0][0]
    assert (corner[7], corner[8]) == (0.0, 0.0)
    assert (corner[3], corner[4], corner[5]) == (-1.0, 0.0, -1.0)


@pytest.mark.parametrize("point", [(0.5, 0.2), (0.5, SUPPORT), (0.5, SUPPORT + 1e-6),
                                   (SUPPORT + 1e-4, 0.1), (2.0, 0.3)])
def test_beyond_the_support_no_ghost(walls, point):
    assert ghosts_of(walls, point).shape[0] == 0


def test_just_inside_the_support(walls):
    assert ghosts_of(walls, (0.5, SUPPORT * 0.999)).shape[0] == 1


def test_obstacle_top_corner_diagonal_quadrant(walls):
    px, py = X0 - 0.005, HOB + 0.004  # upstream of the face, above the top: r = 6.4 mm
    g = ghosts_of(walls, (px, py))
    assert g.shape[0] == 1
    xg, yg, parent, r00, r01, r11, sign, ax, ay = g[0, :9]
    assert (xg, yg) == pytest.approx((2 * X0 - px, 2 * HOB - py))
    assert sign == -1.0  # no-slip: velocity reversed
    assert (ax, ay) == (X0, HOB)


def test_top_corner_quadrant_beyond_the_radius(walls):
    # both distances below the support, but the corner itself farther than 2h
    assert ghosts_of(walls, (X0 - 0.012, HOB + 0.012)).shape[0] == 0


def test_obstacle_faces(walls):
    g = ghosts_of(walls, (X0 - 0.004, 0.03))  # upstream face only
    assert g.shape[0] == 1
    assert (g[0, 0], g[0, 1]) == pytest.approx((X0 + 0.004, 0.03))
    g = ghosts_of(walls, (X0 + 0.005, HOB + 0.003))  # above the top face
    assert g.shape[0] == 1
    assert (g[0, 0], g[0, 1]) == pytest.approx((X0 + 0.005, HOB - 0.003))
    g = ghosts_of(walls, (X1 + 0.004, 0.03))  # downstream face only
    assert (g.shape[0], g[0, 0]) == (1, pytest.approx(X1 - 0.004))


def test_obstacle_foot_gets_three_ghosts(walls):
    g = ghosts_of(walls, (X0 - 0.003, 0.002))
    got = {(round(r[0], 12), round(r[1], 12), r[6]) for r in g}
    assert got == {(round(X0 - 0.003, 12), -0.002, -1.0), (round(X0 + 0.003, 12), 0.002, -1.0),
                   (round(X0 + 0.003, 12), -0.002, 1.0)}


def test_anchor_is_the_midpoint_and_parents_are_right(walls):
    pts = [(0.5, 0.004), (0.003, 0.005), (X0 - 0.005, HOB + 0.004), (0.5, 0.2), (X0 - 0.003, 0.002)]
    g = ghosts_of(walls, *pts)
    x = np.array([p[0] for p in pts])
    y = np.array([p[1] for p in pts])
    par = g[:, 2].astype(int)
    np.testing.assert_allclose(g[:, 7], 0.5 * (g[:, 0] + x[par]), atol=1e-15)
    np.testing.assert_allclose(g[:, 8], 0.5 * (g[:, 1] + y[par]), atol=1e-15)
    assert np.bincount(par, minlength=len(pts)).tolist() == [1, 3, 1, 0, 3]
    # every ghost lies outside the fluid
    for xg, yg in g[:, :2]:
        assert not in_fluid(xg, yg)


def test_only_the_first_nf_particles_get_ghosts(walls):
    x = np.array([0.5, 0.5])
    y = np.array([0.004, 0.003])
    assert make_ghosts(x, y, 1, walls, SUPPORT).shape[0] == 1
    assert make_ghosts(x, y, 2, walls, SUPPORT).shape[0] == 2
