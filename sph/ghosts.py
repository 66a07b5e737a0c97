"""Mirrored ghost particles for walls (Laigle et al. 2007; Libersky et al. 1993).

Each fluid particle a within the kernel support 2h of a wall gets an image across it:

- across a straight wall with inward normal n: x_g = x_a - 2 d n, d = (x_a - p0).n,
  u_g = -u_a (no-slip: the velocity field is continued as an odd function of d);
- at a concave corner (bed meets a wall), the double mirror: x_g = 2c - x_a, u_g = +u_a;
- at a convex corner (an obstacle's top corner, particle in the diagonal quadrant):
  x_g = 2c - x_a, u_g = -u_a, which fills the part of the support that neither face covers.

Which image of the velocity a ghost carries depends on the term (``Numerics.ghost_velocity`` =
"split", the default; "no_slip" uses -u everywhere, as the paper does). No-slip (above) is the
boundary condition of the viscous term only. In the continuity equation and the artificial
viscosity the ghost carries the free-slip image u_g = R u_a (R = I - 2 n n^T: normal component
reversed, tangential kept; at corners see ``slip_velocity``), as Adami, Hu & Adams (2012, J.
Comput. Phys. 231:7057) give the wall its own velocity there and the extrapolated no-slip one
only in the viscous term. Why: with u_g = -u_a, a particle sliding at U over the bed sees d
rho_a/dt pick up 2 U sum_g m dW_ag/dx_a, which vanishes only on a lattice that is symmetric in
x; in a disordered, decelerating layer it compresses the near-bed particles while they spread
apart (measured on slope20_h0 at dx = 1 cm, 0.6 s: rho/rho0 up to 1.16 at the bed and 1.26 in
the flow, window pressure 41 kPa where interFoam has 2 kPa; with the split, 1.02 and 14 kPa).
The free-slip image makes u_a - u_g vanish for any flow along the wall, so only the normal
velocity compresses; the velocity gradient (apparent viscosity) and the viscous force keep the
no-slip image.

Pressure is extrapolated hydrostatically rather than copied, P_g = P_a + rho_a g.(x_g - x_a),
and the ghost density follows from the equation of state. The ghost velocity gradient is the
mirror image of the parent's, G_g = s G_a R with R the reflection and s the velocity sign, so
the ghost stress is consistent with the extrapolated velocity field (see ``ghost_stress``).

Each ghost also stores an anchor on its wall: the pair test that stops particles interacting
through a thin obstacle uses it in place of the ghost's position.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def count_and_fill_ghosts(x, y, nf, segments, concave, convex, support, out, fill):
    """Count the ghosts of the first ``nf`` particles, and write them into ``out`` if ``fill``.

    ``out`` columns: x, y, parent, R00, R01, R11, sign, anchor_x, anchor_y (R symmetric).
    Returns the count.
    """
    k = 0
    for a in range(nf):
        xa, ya = x[a], y[a]
        for s in range(segments.shape[0]):
            p0x, p0y, tx, ty, ln, nx, ny = segments[s, 0], segments[s, 1], segments[s, 2], \
                segments[s, 3], segments[s, 4], segments[s, 5], segments[s, 6]
            rx, ry = xa - p0x, ya - p0y
            d = rx * nx + ry * ny
            if d <= 0.0 or d >= support:
                continue
            t = rx * tx + ry * ty
            if t < 0.0 or t > ln:
                continue
            if fill:
                out[k, 0] = xa - 2.0 * d * nx
                out[k, 1] = ya - 2.0 * d * ny
                out[k, 2] = a
                out[k, 3] = 1.0 - 2.0 * nx * nx
                out[k, 4] = -2.0 * nx * ny
                out[k, 5] = 1.0 - 2.0 * ny * ny
                out[k, 6] = -1.0
                out[k, 7] = xa - d * nx
                out[k, 8] = ya - d * ny
            k += 1
        for table, sign in ((concave, 1.0), (convex, -1.0)):
            for c in range(table.shape[0]):
                cx, cy = table[c, 0], table[c, 1]
                rx, ry = xa - cx, ya - cy
                d1 = rx * table[c, 2] + ry * table[c, 3]
                d2 = rx * table[c, 4] + ry * table[c, 5]
                if d1 <= 0.0 or d2 <= 0.0 or d1 >= support or d2 >= support:
                    continue
                if sign < 0.0 and rx * rx + ry * ry >= support * support:
                    continue
                if fill:
                    out[k, 0] = 2.0 * cx - xa
                    out[k, 1] = 2.0 * cy - ya
                    out[k, 2] = a
                    out[k, 3] = -1.0
                    out[k, 4] = 0.0
                    out[k, 5] = -1.0
                    out[k, 6] = sign
                    out[k, 7] = cx
                    out[k, 8] = cy
                k += 1
    return k


def make_ghosts(x: np.ndarray, y: np.ndarray, nf: int, walls: dict[str, np.ndarray],
                support: float) -> np.ndarray:
    """Ghost table (ng, 9) of the first ``nf`` particles; see ``count_and_fill_ghosts``."""
    segs, conc, conv = walls["segments"], walls["concave"], walls["convex"]
    dummy = np.empty((0, 9))
    n = count_and_fill_ghosts(x, y, nf, segs, conc, conv, support, dummy, False)
    out = np.empty((n, 9))
    count_and_fill_ghosts(x, y, nf, segs, conc, conv, support, out, True)
    return out


@njit(cache=True)
def ghost_state(ghosts, nf, x, y, u, v, rho, p, m, gx, gy, rho0, p0, c2):
    """Fill slots nf.. of the particle arrays with the ghosts' state (see module docstring)."""
    for k in range(ghosts.shape[0]):
        g = nf + k
        a = int(ghosts[k, 2])
        sgn = ghosts[k, 6]
        x[g] = ghosts[k, 0]
        y[g] = ghosts[k, 1]
        u[g] = sgn * u[a]
        v[g] = sgn * v[a]
        p[g] = p[a] + rho[a] * (gx * (x[g] - x[a]) + gy * (y[g] - y[a]))
        rho[g] = rho0 + (p[g] - p0) / c2
        m[g] = m[a]


@njit(cache=True)
def ghost_stress(ghosts, nf, grad, mu, txx, txy, tyy):
    """Ghost stress T_g = 2 mu_a sym(s G_a R), from the parent's velocity gradient G_a.

    ``grad`` rows are (du/dx, du/dy, dv/dx, dv/dy) of the fluid particles.
    """
    for k in range(ghosts.shape[0]):
        g = nf + k
        a = int(ghosts[k, 2])
        r00, r01, r11, s = ghosts[k, 3], ghosts[k, 4], ghosts[k, 5], ghosts[k, 6]
        g00 = s * (grad[a, 0] * r00 + grad[a, 1] * r01)
        g01 = s * (grad[a, 0] * r01 + grad[a, 1] * r11)
        g10 = s * (grad[a, 2] * r00 + grad[a, 3] * r01)
        g11 = s * (grad[a, 2] * r01 + grad[a, 3] * r11)
        txx[g] = 2.0 * mu[a] * g00
        txy[g] = mu[a] * (g01 + g10)
        tyy[g] = 2.0 * mu[a] * g11


@njit(cache=True)
def slip_velocity(ghosts, nf, u, v, us, vs):
    """Ghost slots nf.. of (us, vs): u_g = R u_a, the velocity at which the ghost moves.

    R is the reflection of the ghost table: I - 2 n n^T across a wall (the free-slip image),
    -I at a corner (the double mirror of a concave corner, the point image of a convex one).
    Since x_g = R x_a + const, d x_g/dt = R u_a: with this velocity each fluid-ghost term of
    the continuity sum is the time derivative of m W(x_a - x_g), as every fluid-fluid term
    is, so the density stays the time integral of a kernel sum and cannot drift. (Measured:
    giving a convex-corner ghost the radial mirror u_a - 2 (u_a.e) e instead, a velocity it
    does not move with, let a particle at the obstacle face reach rho/rho0 = 1.5 and the run
    blow up.) Fluid slots of ``us, vs`` are the caller's copy of ``u, v``.
    """
    for k in range(ghosts.shape[0]):
        g = nf + k
        a = int(ghosts[k, 2])
        r00, r01, r11 = ghosts[k, 3], ghosts[k, 4], ghosts[k, 5]
        us[g] = r00 * u[a] + r01 * v[a]
        vs[g] = r01 * u[a] + r11 * v[a]
