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
from numba import njit, prange


GHOST_COLS = 11  # x, y, parent, R00, R01, R11, sign, anchor_x, anchor_y, kind, element
SEGMENT, CONCAVE, CONVEX = 0, 1, 2  # kinds of wall element (column 9; column 10 its row)


@njit(cache=True, inline="always")
def image(xa, ya, a, kind, j, segments, concave, convex, support, margin, out, k, fill):
    """Whether particle a at (xa, ya) has an image across wall element j of ``kind``, and its
    row k of ``out`` if ``fill`` (see ``ghost_table``).

    ``margin`` > 0 widens every bound by that much: the pool of ``ghost_table`` then holds
    each image that can appear while its parent moves less than ``margin``.
    """
    if kind == SEGMENT:
        p0x, p0y, tx, ty, ln, nx, ny = segments[j, 0], segments[j, 1], segments[j, 2], \
            segments[j, 3], segments[j, 4], segments[j, 5], segments[j, 6]
        rx, ry = xa - p0x, ya - p0y
        d = rx * nx + ry * ny
        if d <= -margin or d >= support + margin:
            return False
        t = rx * tx + ry * ty
        if t < -margin or t > ln + margin:
            return False
        if fill:
            out[k, 0] = xa - 2.0 * d * nx
            out[k, 1] = ya - 2.0 * d * ny
            out[k, 3] = 1.0 - 2.0 * nx * nx
            out[k, 4] = -2.0 * nx * ny
            out[k, 5] = 1.0 - 2.0 * ny * ny
            out[k, 6] = -1.0
            out[k, 7] = xa - d * nx
            out[k, 8] = ya - d * ny
    else:
        table = concave if kind == CONCAVE else convex
        cx, cy = table[j, 0], table[j, 1]
        rx, ry = xa - cx, ya - cy
        d1 = rx * table[j, 2] + ry * table[j, 3]
        d2 = rx * table[j, 4] + ry * table[j, 5]
        if (d1 <= -margin or d2 <= -margin or d1 >= support + margin
                or d2 >= support + margin):
            return False
        reach = support + margin
        if kind == CONVEX and rx * rx + ry * ry >= reach * reach:
            return False
        if fill:
            out[k, 0] = 2.0 * cx - xa
            out[k, 1] = 2.0 * cy - ya
            out[k, 3] = -1.0
            out[k, 4] = 0.0
            out[k, 5] = -1.0
            out[k, 6] = 1.0 if kind == CONCAVE else -1.0
            out[k, 7] = cx
            out[k, 8] = cy
    if fill:
        out[k, 2] = a
        out[k, 9] = kind
        out[k, 10] = j
    return True


@njit(cache=True, inline="always")
def images_of(a, x, y, segments, concave, convex, support, margin, out, k, fill):
    """The images of particle a, written from row k of ``out`` if ``fill``, in the order
    segments, concave corners, convex corners; returns their count."""
    n = 0
    sizes = (segments.shape[0], concave.shape[0], convex.shape[0])
    for kind in range(3):
        for j in range(sizes[kind]):
            if image(x[a], y[a], a, kind, j, segments, concave, convex, support, margin, out,
                     k + n, fill):
                n += 1
    return n


@njit(cache=True, parallel=True)
def ghost_table(x, y, nf, segments, concave, convex, support, margin):
    """The ghost table of the first ``nf`` particles; with ``margin`` > 0, the pool of every
    image that can exist while no particle moves more than ``margin`` from (x, y).

    Columns: x, y, parent, R00, R01, R11, sign, anchor_x, anchor_y (R symmetric), kind and
    row of the wall element. Rows come by parent, then segments, concave corners, convex
    corners. The images are counted per particle, then written from each particle's offset
    (both loops parallel: serial, the pool was half of a Verlet build, about 1 ms of 2 on
    slope20_h5 at dx = 6 mm).
    """
    first = np.zeros(nf + 1, dtype=np.int64)
    none = np.empty((0, GHOST_COLS))
    for a in prange(nf):
        first[a + 1] = images_of(a, x, y, segments, concave, convex, support, margin, none, 0,
                                 False)
    for a in range(nf):
        first[a + 1] += first[a]
    table = np.empty((first[nf], GHOST_COLS))
    for a in prange(nf):
        images_of(a, x, y, segments, concave, convex, support, margin, table, first[a], True)
    return table


# Where an image that is gone now sits: no particle comes within 2h of it, so no pair finds
# it, and its extrapolated state, though huge, stays finite.
ABSENT = 1.0e12


@njit(cache=True, parallel=True)
def refresh_ghosts(pool, x, y, segments, concave, convex, support, slot):
    """The ghost table of the current positions, on the rows of ``pool``: row q is pool entry
    q's image now, redone with no margin, or, if it has none, the pool's row moved to
    (``ABSENT``, ``ABSENT``). Provided no parent moved more than the pool's margin, the rows
    that are live are those ``ghost_table`` would make, in the same order. ``slot[q]`` is the
    row of entry q in that compact table, -1 if it has no image now. Returns the table and the
    number of live images.

    The table keeps the pool's rows so that a Verlet candidate's index is its row: the pair
    filter then needs no remap, whose branch (ghost or not, random along a row near a wall)
    was a quarter of the filter (slope20_h5, dx = 6 mm, t = 3 s, 2 threads: 350 -> 260 us
    with the remap removed, measured alone).
    """
    n = pool.shape[0]
    out = np.empty((n, GHOST_COLS))
    for q in prange(n):
        a = int(pool[q, 2])
        live = image(x[a], y[a], a, int(pool[q, 9]), int(pool[q, 10]), segments, concave,
                     convex, support, 0.0, out, q, True)
        if not live:
            for c in range(GHOST_COLS):
                out[q, c] = pool[q, c]
            out[q, 0] = ABSENT
            out[q, 1] = ABSENT
        slot[q] = 1 if live else 0
    k = 0
    for q in range(n):
        if slot[q]:
            slot[q] = k
            k += 1
        else:
            slot[q] = -1
    return out, k


def make_ghosts(x: np.ndarray, y: np.ndarray, nf: int, walls: dict[str, np.ndarray],
                support: float) -> np.ndarray:
    """Ghost table (ng, GHOST_COLS) of the first ``nf`` particles; see ``ghost_table``."""
    return ghost_table(x, y, nf, walls["segments"], walls["concave"], walls["convex"], support,
                      0.0)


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


@njit(cache=True, parallel=True)
def with_ghosts(x, y, u, v, rho, m, ghosts, gx, gy, rho0, p0, c2):
    """Fluid arrays followed by the ghosts' state: X, Y, U, V, rho, P (equation of state
    P = p0 + c^2 (rho - rho0)), m. The fluid copy is parallel: at 160k particles it streams
    13 arrays a step, which a second core halves."""
    nf, n = x.shape[0], x.shape[0] + ghosts.shape[0]
    X, Y, U, V = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    R, P, M = np.empty(n), np.empty(n), np.empty(n)
    for i in prange(nf):
        X[i], Y[i], U[i], V[i], R[i], M[i] = x[i], y[i], u[i], v[i], rho[i], m[i]
        P[i] = p0 + c2 * (rho[i] - rho0)
    ghost_state(ghosts, nf, X, Y, U, V, R, P, M, gx, gy, rho0, p0, c2)
    return X, Y, U, V, R, P, M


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
