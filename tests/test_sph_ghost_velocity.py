"""The velocity a ghost carries in the continuity sum (sph.ghosts.slip_velocity).

A ghost sits at x_g = R x_a + const (R the reflection of its wall, -I at a corner), so it moves
at R u_a. With that velocity each fluid-ghost term m (u_a - u_g) . grad_a W of the continuity
sum is the time derivative of m W(x_a - x_g), exactly as a fluid-fluid term is: the density
cannot drift away from the particle arrangement at a wall. The paper's no-slip image -u_a is
not the ghost's velocity: for flow along a wall it adds 2 U sum_g m dW/dx_a, the compression
that made the near-bed density of slope20_h0 rise by up to 26 % (see the ghosts module).
"""
import numpy as np
import pytest

from sph.geometry import Domain, Rect
from sph.ghosts import make_ghosts, slip_velocity
from sph.kernel import dw_dr, w

X0, THICK, HOB = 1.0, 0.01, 0.05  # obstacle: upstream face, thickness, height
H = 0.012
M = 0.2


@pytest.fixture(scope="module")
def walls():
    return Domain(length=3.0, height=0.4, upstream_wall=True, downstream_wall=False,
                  outflow=True, obstacles=(Rect(X0, X0 + THICK, HOB),)).arrays()


def images(x, y, u, v, walls):
    """Ghost table and the ghosts' slip velocities for fluid particles (x, y, u, v)."""
    gh = make_ghosts(x, y, len(x), walls, 2 * H)
    n = len(x) + len(gh)
    us, vs = np.zeros(n), np.zeros(n)
    us[: len(x)], vs[: len(x)] = u, v
    slip_velocity(gh, len(x), u, v, us, vs)
    return gh, us[len(x):], vs[len(x):]


def ghost_kernel_sum(x, y, gh):
    """For each fluid particle a, sum over ghosts g of m W(|x_a - x_g|)."""
    s = np.zeros(len(x))
    for gx, gy in gh[:, :2]:
        for k, r in enumerate(np.hypot(x - gx, y - gy)):
            s[k] += M * w(r, H)
    return s


def ghost_continuity(x, y, u, v, gh, ug, vg):
    """For each fluid particle a, sum over ghosts g of m (u_a - u_g) . grad_a W."""
    s = np.zeros(len(x))
    for (gx, gy), ugk, vgk in zip(gh[:, :2], ug, vg):
        dx, dy = x - gx, y - gy
        r = np.hypot(dx, dy)
        for k in np.nonzero((r > 0) & (r < 2 * H))[0]:
            f = dw_dr(r[k], H) / r[k]
            s[k] += M * f * ((u[k] - ugk) * dx[k] + (v[k] - vgk) * dy[k])
    return s


def test_slip_image_reverses_the_normal_velocity_only(walls):
    # one particle near the bed, one at the obstacle's upstream face, one in each corner
    x = np.array([0.5, X0 - 0.004, X0 - 0.005, X0 - 0.004])
    y = np.array([0.004, 0.03, 0.006, HOB + 0.003])
    u = np.array([2.0, 1.5, 1.0, 1.2])
    v = np.array([-0.3, 0.8, -0.5, 0.4])
    gh, ug, vg = images(x, y, u, v, walls)
    for k, (a, r00, r11) in enumerate(gh[:, [2, 3, 5]]):
        a = int(a)
        if r00 + r11 < -1.0:           # corner ghost: point image, moves at -u_a
            assert (ug[k], vg[k]) == pytest.approx((-u[a], -v[a]))
        elif r11 < 0.0:                # bed: tangential u kept, normal v reversed
            assert (ug[k], vg[k]) == pytest.approx((u[a], -v[a]))
        else:                          # a vertical face: normal u reversed, v kept
            assert (ug[k], vg[k]) == pytest.approx((-u[a], v[a]))
    kinds = {("corner" if r00 + r11 < -1.0 else "bed" if r11 < 0 else "face")
             for r00, r11 in gh[:, [3, 5]]}
    assert kinds == {"corner", "bed", "face"}


def test_ghost_continuity_is_the_rate_of_the_ghost_kernel_sum(walls):
    """Per particle, the finite difference of sum_g m W(x_a - x_g) along the motion against
    the continuity sum with the slip image (agrees to rounding) and the no-slip one (not)."""
    rng = np.random.default_rng(4)
    # particles over the bed upstream of the obstacle, at its face and round its top corner
    x = np.concatenate([rng.uniform(0.93, X0 - 1e-3, 60), rng.uniform(X0 - 0.02, X0, 15)])
    y = np.concatenate([rng.uniform(1e-3, 0.045, 60), rng.uniform(HOB + 1e-3, HOB + 0.02, 15)])
    u = rng.uniform(0.5, 2.0, len(x))   # a surge: mostly along the bed, some up the face
    v = rng.uniform(-0.5, 1.0, len(x))
    gh, ug, vg = images(x, y, u, v, walls)
    eps = 1e-7  # s: no particle crosses a band edge or a corner quadrant
    plus = ghost_kernel_sum(x + eps * u, y + eps * v, make_ghosts(
        x + eps * u, y + eps * v, len(x), walls, 2 * H))
    minus = ghost_kernel_sum(x - eps * u, y - eps * v, make_ghosts(
        x - eps * u, y - eps * v, len(x), walls, 2 * H))
    rate = (plus - minus) / (2 * eps)
    split = ghost_continuity(x, y, u, v, gh, ug, vg)
    assert np.abs(split - rate).max() < 1e-6 * np.abs(rate).max()


def test_sliding_layer_is_not_compressed(walls):
    """A disordered layer sliding at U along the bed keeps its shape, ghosts included: the
    rate is zero. The slip image gives zero; the no-slip image gives 2 U sum_g m dW/dx_a."""
    rng = np.random.default_rng(7)
    x, y = rng.uniform(0.3, 0.6, 80), rng.uniform(1e-3, 0.03, 80)
    U = 2.0
    u, v = np.full(80, U), np.zeros(80)
    gh, ug, vg = images(x, y, u, v, walls)
    split = ghost_continuity(x, y, u, v, gh, ug, vg)
    parent = gh[:, 2].astype(int)
    no_slip = ghost_continuity(x, y, u, v, gh, gh[:, 6] * u[parent], gh[:, 6] * v[parent])
    dwdx = ghost_continuity(x, y, np.ones(80), v, gh, np.zeros(len(gh)), np.zeros(len(gh)))
    assert np.abs(split).max() < 1e-9 * np.abs(no_slip).max()
    assert no_slip == pytest.approx(2 * U * dwdx, rel=1e-12, abs=1e-9)
    assert np.abs(no_slip).max() > 0.0
