"""The block structure of the flume mesh and the cell centres it produces.

The domain [0, L] x [0, H] is cut by x breaks (upstream wall, obstacle faces or the reference
face, downstream end) and y breaks (bed, obstacle top, top). Each interval gets the nearest whole
number of cells to ``dx``, so every block shares its cell lines with its neighbours. The block
under the obstacle is left out: its faces become the ``obstacle`` patch.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import FlumeParams


@dataclass
class Grid:
    """Tensor-product grid of blocks with holes.

    Attributes
    ----------
    xb, yb : list of float
        Block breaks along x and y.
    nx, ny : list of int
        Cells per x interval and per y interval.
    holes : set of (int, int)
        Block indices (i, j) left out of the mesh.
    depth : float
        Thickness of the one-cell-deep 2D mesh (m).
    """

    xb: list[float]
    yb: list[float]
    nx: list[int]
    ny: list[int]
    holes: set[tuple[int, int]]
    depth: float

    # ---------------------------------------------------------------- cell geometry
    def x_faces(self) -> np.ndarray:
        """x of every vertical cell line, from 0 to L."""
        return _faces(self.xb, self.nx)

    def y_faces(self) -> np.ndarray:
        return _faces(self.yb, self.ny)

    def x_centres(self) -> np.ndarray:
        f = self.x_faces()
        return 0.5 * (f[1:] + f[:-1])

    def y_centres(self) -> np.ndarray:
        f = self.y_faces()
        return 0.5 * (f[1:] + f[:-1])

    def is_cell(self, x: float, y: float) -> bool:
        """Whether the point lies in the mesh (not in a hole)."""
        i = int(np.searchsorted(self.xb, x, side="right")) - 1
        j = int(np.searchsorted(self.yb, y, side="right")) - 1
        return (i, j) not in self.holes

    @property
    def n_cells(self) -> int:
        total = sum(self.nx) * sum(self.ny)
        return total - sum(self.nx[i] * self.ny[j] for i, j in self.holes)


def _faces(breaks: list[float], counts: list[int]) -> np.ndarray:
    parts = [np.linspace(a, b, n + 1)[:-1] for a, b, n in zip(breaks[:-1], breaks[1:], counts)]
    return np.concatenate(parts + [np.array([breaks[-1]])])


def _cells(length: float, dx: float) -> int:
    return max(1, int(round(length / dx)))


def build_grid(p: FlumeParams) -> Grid:
    """The block grid of a flume (call ``p.check()`` first)."""
    xb = [0.0, p.length]
    yb = [0.0, p.height]
    holes: set[tuple[int, int]] = set()
    if p.has_obstacle:
        xb = [0.0, p.obstacle_x, p.obstacle_x + p.obstacle_thickness, p.length]
        yb = [0.0, p.obstacle_height, p.height]
        holes = {(1, 0)}
    elif p.window is not None:
        # The virtual face of an h0 run is a cell line, like the real face.
        xb = [0.0, p.window[1], p.length] if p.window[1] < p.length else xb
    nx = [_cells(b - a, p.dx) for a, b in zip(xb[:-1], xb[1:])]
    ny = [_cells(b - a, p.dx) for a, b in zip(yb[:-1], yb[1:])]
    return Grid(xb, yb, nx, ny, holes, depth=p.dx)


def block_mesh_entries(g: Grid, p: FlumeParams) -> dict[str, object]:
    """``vertices``, ``blocks``, ``boundary`` (and friends) of a blockMeshDict, as foamlib values."""
    NX, NY = len(g.xb), len(g.yb)

    def v(i: int, j: int, k: int) -> int:
        return k * NX * NY + j * NX + i

    vertices = [[x, y, z] for z in (0.0, g.depth) for y in g.yb for x in g.xb]
    blocks: list[object] = []
    faces: dict[str, list[list[int]]] = {}

    def add(patch: str, face: list[int]) -> None:
        faces.setdefault(patch, []).append(face)

    top = "topWall" if p.top_wall else "atmosphere"
    end = "outflow" if p.outflow else "downstreamWall"
    nbx, nby = NX - 1, NY - 1
    for j in range(nby):
        for i in range(nbx):
            if (i, j) in g.holes:
                continue
            blocks += ["hex", [v(i, j, 0), v(i + 1, j, 0), v(i + 1, j + 1, 0), v(i, j + 1, 0),
                               v(i, j, 1), v(i + 1, j, 1), v(i + 1, j + 1, 1), v(i, j + 1, 1)],
                       [g.nx[i], g.ny[j], 1], "simpleGrading", [1, 1, 1]]
            # Outward-oriented faces of the block's sides that are not shared with a block.
            south = [v(i, j, 0), v(i + 1, j, 0), v(i + 1, j, 1), v(i, j, 1)]
            north = [v(i, j + 1, 0), v(i, j + 1, 1), v(i + 1, j + 1, 1), v(i + 1, j + 1, 0)]
            west = [v(i, j, 0), v(i, j, 1), v(i, j + 1, 1), v(i, j + 1, 0)]
            east = [v(i + 1, j, 0), v(i + 1, j + 1, 0), v(i + 1, j + 1, 1), v(i + 1, j, 1)]
            if j == 0:
                add("bed", south)
            elif (i, j - 1) in g.holes:
                add("obstacle", south)
            if j == nby - 1:
                add(top, north)
            if i == 0:
                add("upstreamWall", west)
            elif (i - 1, j) in g.holes:
                add("obstacle", west)
            if i == nbx - 1:
                add(end, east)
            elif (i + 1, j) in g.holes:
                add("obstacle", east)
            add("frontAndBack", [v(i, j, 0), v(i, j + 1, 0), v(i + 1, j + 1, 0), v(i + 1, j, 0)])
            add("frontAndBack", [v(i, j, 1), v(i + 1, j, 1), v(i + 1, j + 1, 1), v(i, j + 1, 1)])

    kinds = {"bed": "wall", "upstreamWall": "wall", "obstacle": "wall", "downstreamWall": "wall",
             "topWall": "wall", "atmosphere": "patch", "outflow": "patch",
             "frontAndBack": "empty"}
    order = ["bed", "upstreamWall", "obstacle", "downstreamWall", "topWall", "atmosphere",
             "outflow", "frontAndBack"]
    boundary = [(name, {"type": kinds[name], "faces": faces[name]})
                for name in order if name in faces]
    return {"scale": 1, "vertices": vertices, "blocks": blocks, "edges": [],
            "boundary": boundary, "mergePatchPairs": []}
