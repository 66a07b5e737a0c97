"""The wall guard: particles that a step carried through a wall or into an obstacle are put
back, mirrored across it, and counted.

SPH's mirrored ghosts keep the fluid off the walls through the pressure of the images; the
guard catches what they let through in one step (``sph.health`` watches how often, and how
deep). A plain kernel over the particle arrays, called by the step loop after the drift.
"""
from __future__ import annotations

from numba import njit, prange

from .scheme import OBSTACLES

CONTACT = 0.1  # in h: crossings deeper than this are counted apart (contacts are routine)


@njit(cache=True, parallel=True)
def clamp(x, y, u, v, length, height, too_deep, upstream, downstream, top, rects, scheme):
    """Push particles that crossed a wall or entered an obstacle back out; returns the count
    and how many of them were deeper than ``too_deep`` inside (the step loop: ``CONTACT`` h).

    The bed (y = 0), and where their flags are set the upstream (x = 0) and downstream
    (x = ``length``) walls and the top (y = ``height``), mirror a particle back across them
    and take away its velocity into them; a particle inside an obstacle rectangle (rows of
    ``rects``: x0, y0, x1, y1; with OBSTACLES in ``scheme``) leaves it by the nearest of its
    upstream, downstream and top faces, the same way.

    A particle pressed onto a wall by gravity in a layer one or two particles thick touches
    it (y ~ -1e-11): the kernel gradient vanishes as it meets its own mirror image, so
    nothing pushes it back up before contact. Those are the guard's routine events in the
    tail of a flume flow (thousands a second); a crossing deeper than 0.1 h is not.
    """
    n = 0
    deep = 0
    for i in prange(x.shape[0]):
        moved = False
        depth = 0.0
        if y[i] < 0.0:
            depth = max(depth, -y[i])
            y[i] = -y[i]
            v[i] = max(v[i], 0.0)
            moved = True
        if top and y[i] > height:
            depth = max(depth, y[i] - height)
            y[i] = 2 * height - y[i]
            v[i] = min(v[i], 0.0)
            moved = True
        if upstream and x[i] < 0.0:
            depth = max(depth, -x[i])
            x[i] = -x[i]
            u[i] = max(u[i], 0.0)
            moved = True
        if downstream and x[i] > length:
            depth = max(depth, x[i] - length)
            x[i] = 2 * length - x[i]
            u[i] = min(u[i], 0.0)
            moved = True
        nr = rects.shape[0] if scheme & OBSTACLES else 0
        for k in range(nr):
            x0, y0, x1, y1 = rects[k, 0], rects[k, 1], rects[k, 2], rects[k, 3]
            if x0 < x[i] < x1 and y0 < y[i] < y1:
                d_up, d_down, d_top = x[i] - x0, x1 - x[i], y1 - y[i]
                depth = max(depth, min(d_up, d_down, d_top))
                if d_up <= d_down and d_up <= d_top:
                    x[i] = x0 - d_up
                    u[i] = min(u[i], 0.0)
                elif d_down <= d_top:
                    x[i] = x1 + d_down
                    u[i] = max(u[i], 0.0)
                else:
                    y[i] = y1 + d_top
                    v[i] = max(v[i], 0.0)
                moved = True
        if moved:
            n += 1
            if depth > too_deep:
                deep += 1
    return n, deep
