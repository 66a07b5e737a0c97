"""Snapshots for the report: SPH particles coloured by pressure over the VOF free surface.

Times: the SPH snapshots (``<run>/sph/snapshots.pvd``) nearest 0.25, 0.5, 1 and 2 s (within a
quarter of the target), then the final state; the VOF side at each time is the alpha = 0.5
contour of the field written then (``foam.write_interval``; read from ``<run>/foam/case`` by
:func:`foam_cases.reader.alpha_at`, or ``final_alpha.npz``). A stored baseline keeps no fields:
its front and sensor depths at that time (from its series) are marked instead, and the title
says so.

Rendering: pyvista off screen (VTK picks EGL or OSMesa when there is no display) draws the
particles and the contour into an image, which matplotlib frames with axes in metres, the
obstacle and a colour bar. Whether pyvista can render here is tried once, in a subprocess (a
VTK without any OpenGL can abort the process); if not, matplotlib draws everything and the
caption says why.
"""
from __future__ import annotations

import functools
import importlib.util
import subprocess
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import filters as F
from .case import Case
from .series import Series

TARGETS = (0.25, 0.5, 1.0, 2.0)  # s: the snapshot times asked for (issue 4)
MAX_SNAPSHOTS = 4
VOF_TOL = 2e-3     # s: a VOF write time this close to the SPH snapshot time is "the same"
EXAGGERATION = 2.0  # vertical scale of the snapshots (flows are a few cm deep on a 3 m flume)
WIDTH_PX = 2000     # pyvista image width


@dataclass
class Frame:
    """One snapshot time: SPH particles (x, y, pressure), the VOF field, and what it is."""

    t: float
    particles: dict[str, np.ndarray] | None
    vof: dict[str, np.ndarray] | None
    vof_note: str


def pick_times(available: list[float], t_final: float | None) -> list[float]:
    """Snapshot times nearest each target (within a quarter of it), then the final time."""
    avail = sorted(t for t in available if t > 0.0)
    out: list[float] = []
    for target in TARGETS:
        if not avail:
            break
        t = min(avail, key=lambda a: abs(a - target))
        if abs(t - target) <= 0.25 * target and t not in out:
            out.append(t)
    if t_final is not None and t_final > 0.0 and all(abs(t - t_final) > 1e-9 for t in out):
        out.append(t_final)
    if len(out) < 2 and len(avail) > len(out):  # no target in the run: spread over it
        idx = np.unique(np.linspace(0, len(avail) - 1, MAX_SNAPSHOTS).round().astype(int))
        out = sorted(set(out) | {avail[i] for i in idx})
    out = sorted(out)
    return out[-MAX_SNAPSHOTS:] if len(out) > MAX_SNAPSHOTS else out


def pvd_entries(sph_dir: Path) -> list[tuple[float, Path]]:
    """(time, file) of the SPH snapshots listed in ``snapshots.pvd`` that exist."""
    pvd = Path(sph_dir) / "snapshots.pvd"
    if not pvd.is_file():
        return []
    root = ET.parse(pvd).getroot()
    return [(float(d.get("timestep")), Path(sph_dir) / d.get("file"))
            for d in root.iter("DataSet") if (Path(sph_dir) / d.get("file")).is_file()]


def read_particles(path: Path) -> dict[str, np.ndarray]:
    import meshio
    m = meshio.read(path)
    return {"x": m.points[:, 0], "y": m.points[:, 1],
            "pressure": np.asarray(m.point_data["pressure"], float)}


def frames(sph_dir: Path | None, sph_t_end: float | None, foam_dir: Path | None
           ) -> list[Frame]:
    """The frames of a run folder (SPH times; VOF fields where written)."""
    items: dict[float, Path] = {}
    if sph_dir is not None:
        items = dict(pvd_entries(sph_dir))
        if (Path(sph_dir) / "final.vtu").is_file() and sph_t_end is not None:
            items = {t: p for t, p in items.items() if abs(t - sph_t_end) > 1e-9}
            items[sph_t_end] = Path(sph_dir) / "final.vtu"
    final_npz = Path(foam_dir) / "final_alpha.npz" if foam_dir else None
    if not items and final_npz is not None and final_npz.is_file():
        with np.load(final_npz) as z:
            items = {float(z["time"]): None}
    t_final = max(items) if items else None
    out = []
    for t in pick_times(list(items), t_final):
        vof, note = _vof_at(foam_dir, t)
        out.append(Frame(t, read_particles(items[t]) if items[t] else None, vof, note))
    return out


def _vof_at(foam_dir: Path | None, t: float) -> tuple[dict[str, np.ndarray] | None, str]:
    if foam_dir is None:
        return None, "no VOF run"
    foam_dir = Path(foam_dir)
    if (foam_dir / "case" / "foam_case.json").is_file():
        from foam_cases.reader import alpha_at
        try:
            got = alpha_at(foam_dir / "case", t, tol=VOF_TOL)
        except (OSError, ValueError) as e:
            return None, f"VOF field at {t:.3g} s unreadable ({e})"
        if got is not None:
            return got, "VOF alpha = 0.5 (orange line)"
    npz = foam_dir / "final_alpha.npz"
    if npz.is_file():
        with np.load(npz) as z:
            if abs(float(z["time"]) - t) <= VOF_TOL:
                return {k: z[k] for k in z.files}, "VOF alpha = 0.5 (orange line)"
    if (foam_dir / "case").is_dir():
        return None, (f"no VOF field written at {t:.3g} s (foam.write_interval): front "
                      "(dashed) and sensor depths")
    return None, "VOF fields not stored with the baseline: front (dashed) and sensor depths"


# --------------------------------------------------------------------------- rendering
_PROBE = """
import numpy as np, pyvista as pv
pv.OFF_SCREEN = True
pl = pv.Plotter(off_screen=True, window_size=(64, 32))
pl.set_background("white")
pl.add_mesh(pv.PolyData(np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.0]])), color="black",
            point_size=10)
img = pl.screenshot(return_img=True)
pl.close()
assert img.shape[:2] == (32, 64) and (img < 128).any(), "blank image"
"""


@functools.lru_cache(maxsize=1)
def renderer() -> tuple[str, str]:
    """("pyvista", "") when pyvista renders off screen here, else ("matplotlib", why)."""
    if importlib.util.find_spec("pyvista") is None:
        return "matplotlib", "pyvista is not installed"
    try:
        r = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                           timeout=120)
    except subprocess.TimeoutExpired:
        return "matplotlib", "pyvista off-screen rendering timed out"
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or ["no message"])[-1][:160]
        return "matplotlib", f"pyvista cannot render off screen here ({last})"
    return "pyvista", ""


def _vof_grid(vof: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell-centre coordinates and alpha on the tensor grid (holes: alpha 0)."""
    xs, ix = np.unique(np.round(vof["x"], 9), return_inverse=True)
    ys, iy = np.unique(np.round(vof["y"], 9), return_inverse=True)
    a = np.zeros((len(ys), len(xs)))
    a[iy, ix] = vof["alpha"]
    return xs, ys, a


def render_image(fr: Frame, box: tuple[float, float, float, float], clim: tuple[float, float],
                 point_px: float) -> np.ndarray:
    """The particles and the VOF contour of one frame as an RGB image covering ``box``
    exactly (x0, x1, y0, y1 in metres; y stretched by EXAGGERATION to square pixels)."""
    import pyvista as pv
    from vtkmodules.vtkCommonCore import vtkLogger
    # VTK tries an X display before EGL and logs a warning users cannot act on
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)
    pv.OFF_SCREEN = True
    x0, x1, y0, y1 = box
    e = EXAGGERATION
    h_px = max(8, int(round(WIDTH_PX * (y1 - y0) * e / (x1 - x0))))
    pl = pv.Plotter(off_screen=True, window_size=(WIDTH_PX, h_px))
    pl.set_background("white")
    if fr.particles is not None and len(fr.particles["x"]):
        p = fr.particles
        cloud = pv.PolyData(np.column_stack([p["x"], p["y"] * e, np.zeros(len(p["x"]))]))
        cloud["p"] = p["pressure"] / 1e3
        pl.add_mesh(cloud, scalars="p", cmap="viridis", clim=clim, point_size=point_px,
                    show_scalar_bar=False, lighting=False)
    if fr.vof is not None:
        xs, ys, a = _vof_grid(fr.vof)
        grid = pv.RectilinearGrid(xs, ys * e, np.array([0.01]))
        grid.point_data["alpha"] = a.ravel()  # x varies fastest, as the grid's points
        line = grid.contour([0.5], scalars="alpha")
        if line.n_points:
            pl.add_mesh(line, color="darkorange", line_width=6, lighting=False)
    cam = pl.camera
    cam.parallel_projection = True
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1) * e
    cam.focal_point, cam.position, cam.up = (cx, cy, 0.0), (cx, cy, 10.0), (0.0, 1.0, 0.0)
    cam.parallel_scale = 0.5 * (y1 - y0) * e
    img = pl.screenshot(return_img=True)
    pl.close()
    return img


def view_box(frs: list[Frame], case: Case, foam: Series | None) -> tuple[float, ...]:
    """(x0, x1, y0, y1): the same for every frame, from the upstream wall to past the fluid."""
    reach = [case.obstacle.x + case.obstacle.thickness if case.has_obstacle else 0.1]
    top = [case.obstacle.height if case.has_obstacle else 0.0]
    for fr in frs:
        if fr.particles is not None and len(fr.particles["x"]):
            reach.append(float(fr.particles["x"].max()))
            top.append(float(fr.particles["y"].max()))
        if fr.vof is not None:
            wet = fr.vof["alpha"] > 0.5
            reach.append(float(fr.vof["x"][wet].max(initial=0.0)))
            top.append(float(fr.vof["y"][wet].max(initial=0.0)))
        elif foam is not None:
            v = F.value_at(*foam.get("front", "bed"), fr.t)
            reach.append(v if v is not None else 0.0)
    x1 = min(case.flume.length, max(reach) + 0.1)
    y1 = min(case.flume.height, max(top) + 0.03)
    return 0.0, x1, -0.01, y1


def pressure_range(frs: list[Frame]) -> tuple[float, float]:
    """Colour range (kPa) shared by all frames: 1st to 99th percentile of their pressures."""
    p = [fr.particles["pressure"] for fr in frs if fr.particles is not None
         and len(fr.particles["pressure"])]
    if not p:
        return 0.0, 1.0
    allp = np.concatenate(p) / 1e3
    lo, hi = float(np.percentile(allp, 1)), float(np.percentile(allp, 99))
    return min(lo, 0.0), hi if hi > min(lo, 0.0) else min(lo, 0.0) + 1.0


def figure(fr: Frame, case: Case, box: tuple[float, ...], clim: tuple[float, float],
           foam: Series | None, engine: str):
    """One snapshot as a matplotlib figure (``engine``: "pyvista" or "matplotlib")."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    from .plots import plt
    x0, x1, y0, y1 = box
    e = EXAGGERATION
    ax_h = 8.6 * (y1 - y0) * e / (x1 - x0)
    fig, ax = plt.subplots(figsize=(10, max(1.6, ax_h + 1.0)))
    has_p = fr.particles is not None and len(fr.particles["x"])
    if engine == "pyvista":
        px = max(2.0, 0.9 * case.sph.dx * WIDTH_PX / (x1 - x0))
        ax.imshow(render_image(fr, box, clim, px), extent=(x0, x1, y0, y1),
                  interpolation="antialiased")
    else:
        if has_p:
            p = fr.particles
            ax.scatter(p["x"], p["y"], c=p["pressure"] / 1e3, s=3, cmap="viridis",
                       vmin=clim[0], vmax=clim[1], linewidths=0)
        if fr.vof is not None:
            xs, ys, a = _vof_grid(fr.vof)
            ax.contour(xs, ys, a, levels=[0.5], colors="darkorange", linewidths=1.8)
    if fr.vof is None and foam is not None:  # a baseline: what its series tell at t
        xf = F.value_at(*foam.get("front", "bed"), fr.t)
        if xf is not None:
            ax.axvline(xf, color="darkorange", ls="--", lw=1.5)
            pts = [(xs_, F.value_at(*foam.get("depth", f"X{i + 1}"), fr.t))
                   for i, xs_ in enumerate(case.sensors.x) if xs_ < xf]
            pts = [(a_, d) for a_, d in pts if d is not None]
            if pts:
                ax.plot(*zip(*pts), "s", color="darkorange", ms=6, mfc="none")
    if case.has_obstacle:
        ob = case.obstacle
        ax.add_patch(plt.Rectangle((ob.x, 0), ob.thickness, ob.height, color="0.25"))
    ax.axhline(0, color="k", lw=1)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect(e)
    if has_p:
        fig.colorbar(ScalarMappable(Normalize(*clim), "viridis"), ax=ax, pad=0.01,
                     fraction=0.03, label="SPH pressure (kPa)")
    ax.set_title(f"t = {fr.t:.3g} s   SPH particles (colour: pressure)   {fr.vof_note}",
                 fontsize=9, loc="left")
    ax.set_xlabel("x along the bed (m)")
    ax.set_ylabel(f"y (m; vertical scale x{e:g})")
    return fig


def report_figures(sph_dir: Path | None, sph_t_end: float | None, foam_dir: Path | None,
                   foam: Series | None, case: Case) -> list[tuple[Any, str]]:
    """(figure, caption) of each snapshot of a run folder, in time order."""
    frs = frames(sph_dir, sph_t_end, foam_dir)
    if not frs:
        return []
    engine, why = renderer()
    box, clim = view_box(frs, case, foam), pressure_range(frs)
    how = ("rendered with pyvista off screen" if engine == "pyvista"
           else f"drawn with matplotlib: {why}")
    out = []
    for fr in frs:
        cap = (f"t = {fr.t:.3g} s: SPH particles coloured by pressure (one colour scale for "
               f"all snapshots) over the VOF free surface; {fr.vof_note}; vertical scale "
               f"x{EXAGGERATION:g}; {how}.")
        out.append((figure(fr, case, box, clim, foam, engine), cap))
    return out
