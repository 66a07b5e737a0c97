"""Where the observables are sampled: probe points at cell centres, and how to combine them.

Every probe sits at a cell centre, so ``probes`` returns exact cell values (no interpolation,
no point on a face where the owning cell would be ambiguous). A line "along the normal at x_s"
is the column of cell centres on each side of x_s; the reader interpolates the two column
integrals linearly to x_s. The layout (points and weights) is saved with the case so that the
reader needs nothing else.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from .mesh import Grid
from .params import FlumeParams

# The section at the obstacle's upstream face X_obs (named apart from the sensors X1...): in
# a reference flow (no obstacle) its velocity at peak discharge gives P_th = rho U^2. With an
# obstacle its right-hand column is cut by the obstacle, so the column upstream is used alone.
OBSTACLE_SECTION = "Xobs"


def _column_points(g: Grid, xc: float) -> tuple[list[list[float]], list[float]]:
    """Cell centres of the column at x = xc (skipping holes) and their heights dy."""
    yf = g.y_faces()
    pts, dys = [], []
    for j, yc in enumerate(g.y_centres()):
        if g.is_cell(xc, yc):
            pts.append(_pt(xc, yc, 0.5 * g.depth))
            dys.append(float(yf[j + 1] - yf[j]))
    return pts, dys


def _pt(x: float, y: float, z: float) -> list[float]:
    """A probe point, rounded so the dictionaries stay readable (cells are >> 1e-9 m)."""
    return [round(float(x), 9), round(float(y), 9), round(float(z), 9)]


def _bracket(xcs: np.ndarray, x: float) -> tuple[int, int, float]:
    """Columns left/right of x and the weight of the right one (x between their centres)."""
    r = int(np.searchsorted(xcs, x, side="left"))
    if r <= 0:
        return 0, 0, 0.0
    if r >= len(xcs):
        return len(xcs) - 1, len(xcs) - 1, 0.0
    left = r - 1
    w = (x - xcs[left]) / (xcs[r] - xcs[left])
    return left, r, float(w)


def layout(g: Grid, p: FlumeParams) -> dict[str, Any]:
    """Probe points of the three function objects and the recipe to reduce them.

    Returns
    -------
    dict
        ``front``: points along the first row of cells and the x of the obstacle gap;
        ``columns``: per named column (``X1``..., ``upstream``) its point indices and dy into
        the ``sensors`` points, plus per sensor (and ``Xobs`` at the obstacle face when
        there is a window) the two columns and the weight;
        ``window``: points, the indices of the window cells and of the face column with the
        height of each face-column cell inside the window (for the force integral).
    """
    xcs = g.x_centres()
    y0 = float(g.y_centres()[0])
    front_pts = [_pt(x, y0, 0.5 * g.depth) for x in xcs if g.is_cell(x, y0)]
    gap = [g.xb[1], g.xb[2]] if p.has_obstacle else None

    sensor_pts: list[list[float]] = []
    columns: dict[str, dict[str, Any]] = {}

    def add_column(key: str, i: int) -> None:
        if key in columns:
            return
        pts, dys = _column_points(g, xcs[i])
        start = len(sensor_pts)
        sensor_pts.extend(pts)
        columns[key] = {"x": float(xcs[i]), "index": list(range(start, start + len(pts))),
                        "dy": dys}

    sensors: dict[str, dict[str, Any]] = {}
    sections = [(f"X{s + 1}", x) for s, x in enumerate(p.sensors)]
    if p.window is not None:  # the section at the obstacle (reference flow: U for P_th)
        sections.append((OBSTACLE_SECTION, p.obstacle_x))
    for name, x in sections:
        left, right, w = _bracket(xcs, x)
        if not g.is_cell(xcs[right], y0):  # a column cut by the obstacle: the upstream one
            right, w = left, 0.0
        add_column(f"c{left}", left)
        add_column(f"c{right}", right)
        sensors[name] = {"x": float(x), "left": f"c{left}", "right": f"c{right}",
                         "weight_right": w}
    add_column("c0", 0)  # the upstream column: half a cell from the upstream wall
    out: dict[str, Any] = {"front": {"points": front_pts, "gap": gap},
                           "sensors": {"points": sensor_pts, "columns": columns,
                                       "probes": sensors, "upstream": "c0"},
                           "window": None, "depth": g.depth}
    if p.window is not None:
        out["window"] = _window(g, p.window)
    return out


def _window(g: Grid, window: tuple[float, float, float]) -> dict[str, Any]:
    x0, x1, h = window
    xcs, ycs, yf = g.x_centres(), g.y_centres(), g.y_faces()
    face_col = int(np.searchsorted(xcs, x1, side="left")) - 1  # last centre upstream of x1
    cols = [i for i, x in enumerate(xcs) if x0 <= x <= x1] or [face_col]
    rows = [j for j, y in enumerate(ycs) if y <= h]
    pts: list[list[float]] = []
    index: dict[tuple[int, int], int] = {}

    def point(i: int, j: int) -> int:
        if (i, j) not in index:
            index[(i, j)] = len(pts)
            pts.append(_pt(xcs[i], ycs[j], 0.5 * g.depth))
        return index[(i, j)]

    cells = [point(i, j) for i in cols for j in rows if g.is_cell(xcs[i], ycs[j])]
    face, heights = [], []
    for j in range(len(ycs)):
        inside = min(yf[j + 1], h) - yf[j]
        if inside > 1e-12 and g.is_cell(xcs[face_col], ycs[j]):
            face.append(point(face_col, j))
            heights.append(float(inside))
    return {"points": pts, "cells": cells, "face": face, "face_dy": heights,
            "box": [x0, x1, h], "face_x": float(x1)}
