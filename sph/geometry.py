"""Wall geometry of a 2D scene: straight no-slip walls, rectangular obstacles, their corners.

The walls are described as arrays the ghost kernel reads:

- ``segments`` (ns, 7): p0x, p0y, tx, ty, length, nx, ny -- a wall from p0 along the unit
  tangent t, with the unit normal n pointing into the fluid;
- ``concave`` (nc, 6): cx, cy, n1x, n1y, n2x, n2y -- a corner seen from inside the fluid
  (bed meets a wall): fluid where both (x - c).n1 > 0 and (x - c).n2 > 0;
- ``convex`` (nv, 6): the same for an obstacle's top corners, where the fluid wraps around.
- ``obstacles`` (no, 4): x0, y0, x1, y1 of each solid rectangle (pairs seeing each other
  through one are cut, and no particle may enter one).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FAR = 1.0e3  # m: half-length of walls that are infinite in a periodic direction


@dataclass(frozen=True)
class Rect:
    """An axis-aligned solid rectangle standing on the bed: [x0, x1] x [0, height]."""

    x0: float
    x1: float
    height: float


@dataclass(frozen=True)
class Domain:
    """A box [0, length] x [0, height] with optional walls and obstacles on the bed."""

    length: float
    height: float
    upstream_wall: bool = True
    downstream_wall: bool = False
    top_wall: bool = False
    periodic: bool = False
    outflow: bool = False
    obstacles: tuple[Rect, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if self.periodic and (self.upstream_wall or self.downstream_wall or self.outflow):
            raise ValueError("a periodic domain has no end walls and no outflow")
        for ob in self.obstacles:
            if not (0.0 < ob.x0 < ob.x1 <= self.length and 0.0 < ob.height < self.height):
                raise ValueError(f"obstacle {ob} does not fit in the domain")

    def arrays(self) -> dict[str, np.ndarray]:
        """The wall description the kernels read (see the module docstring)."""
        L, H = self.length, self.height
        x_lo, x_hi = (-FAR, FAR) if self.periodic else (0.0, L)
        segs = [_seg((x_lo, 0.0), (x_hi, 0.0), (0.0, 1.0))]
        conc: list[tuple[float, ...]] = []
        conv: list[tuple[float, ...]] = []
        if self.top_wall:
            segs.append(_seg((x_lo, H), (x_hi, H), (0.0, -1.0)))
        if self.upstream_wall:
            segs.append(_seg((0.0, 0.0), (0.0, H), (1.0, 0.0)))
            conc.append((0.0, 0.0, 0.0, 1.0, 1.0, 0.0))
            if self.top_wall:
                conc.append((0.0, H, 0.0, -1.0, 1.0, 0.0))
        if self.downstream_wall:
            segs.append(_seg((L, 0.0), (L, H), (-1.0, 0.0)))
            conc.append((L, 0.0, 0.0, 1.0, -1.0, 0.0))
            if self.top_wall:
                conc.append((L, H, 0.0, -1.0, -1.0, 0.0))
        for ob in self.obstacles:
            segs.append(_seg((ob.x0, 0.0), (ob.x0, ob.height), (-1.0, 0.0)))
            segs.append(_seg((ob.x0, ob.height), (ob.x1, ob.height), (0.0, 1.0)))
            segs.append(_seg((ob.x1, 0.0), (ob.x1, ob.height), (1.0, 0.0)))
            conc.append((ob.x0, 0.0, 0.0, 1.0, -1.0, 0.0))
            conc.append((ob.x1, 0.0, 0.0, 1.0, 1.0, 0.0))
            conv.append((ob.x0, ob.height, -1.0, 0.0, 0.0, 1.0))
            conv.append((ob.x1, ob.height, 1.0, 0.0, 0.0, 1.0))
        rects = [(ob.x0, 0.0, ob.x1, ob.height) for ob in self.obstacles]
        return {
            "segments": np.array(segs, dtype=np.float64).reshape(-1, 7),
            "concave": np.array(conc, dtype=np.float64).reshape(-1, 6),
            "convex": np.array(conv, dtype=np.float64).reshape(-1, 6),
            "obstacles": np.array(rects, dtype=np.float64).reshape(-1, 4),
        }


def _seg(p0: tuple[float, float], p1: tuple[float, float],
         n: tuple[float, float]) -> tuple[float, ...]:
    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    length = float(np.hypot(dx, dy))
    return (p0[0], p0[1], dx / length, dy / length, length, n[0], n[1])
