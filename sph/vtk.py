"""Particle snapshots as VTK unstructured grids (vertex cells), with a ParaView ``.pvd`` index.

Readable by meshio and ParaView; point data: pressure, velocity (3 components), density,
viscosity and, when given, ``id``: each particle's index in the scene (the step loop puts the
particles back in column order, ``sph.reorder``, so the n-th point of two snapshots is not
the same particle; ParaView follows one by its id). Each file is written under a temporary
name and renamed, so a reader never sees a half-written snapshot.
"""
from __future__ import annotations

import os
from pathlib import Path

import meshio
import numpy as np


def write_vtu(path: Path, x: np.ndarray, y: np.ndarray, u: np.ndarray, v: np.ndarray,
              rho: np.ndarray, p: np.ndarray, mu: np.ndarray,
              ids: np.ndarray | None = None) -> None:
    """One snapshot of the fluid particles (``ids``: their indices in the scene)."""
    path = Path(path)
    n = len(x)
    pts = np.column_stack([x, y, np.zeros(n)])
    cells = [("vertex", np.arange(n).reshape(-1, 1))]
    data = {"pressure": np.asarray(p, float), "density": np.asarray(rho, float),
            "viscosity": np.asarray(mu, float) if len(mu) == n else np.zeros(n),
            "velocity": np.column_stack([u, v, np.zeros(n)])}
    if ids is not None:
        data["id"] = np.asarray(ids, dtype=np.int64)
    tmp = path.with_name(f".{path.stem}.tmp.vtu")
    meshio.write(tmp, meshio.Mesh(pts, cells, point_data=data), binary=True)
    os.replace(tmp, path)


class SnapshotWriter:
    """Numbered snapshots in ``<out>/snapshots/`` and the index ``<out>/snapshots.pvd``."""

    def __init__(self, out: Path):
        self.out = Path(out)
        self.dir = self.out / "snapshots"
        self.dir.mkdir(parents=True, exist_ok=True)
        self.entries: list[tuple[float, str]] = []

    def write(self, t: float, x, y, u, v, rho, p, mu, ids=None) -> None:
        name = f"particles_{len(self.entries):05d}.vtu"
        write_vtu(self.dir / name, x, y, u, v, rho, p, mu, ids)
        self.entries.append((t, f"snapshots/{name}"))
        self._index()

    def _index(self) -> None:
        body = "\n".join(f'    <DataSet timestep="{t:.6g}" part="0" file="{f}"/>'
                         for t, f in self.entries)
        text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                f"  <Collection>\n{body}\n  </Collection>\n</VTKFile>\n")
        tmp = self.out / ".snapshots.pvd.tmp"
        tmp.write_text(text)
        os.replace(tmp, self.out / "snapshots.pvd")

    def close(self) -> None:
        self._index()
