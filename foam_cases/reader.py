"""Read a finished (or interrupted) run: probe files -> tidy rows of observables, final fields.

Rows are ``(time, quantity, probe, value)`` with the names and units of the harness
(DESIGN.md, "Observables"). A resumed run has one ``postProcessing/<fo>/<start>/`` folder per
start; a later start supersedes what an earlier one wrote after it.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from foamlib import FoamFieldFile, FoamFile

from .generate import read_meta

Row = tuple[float, str, str, float]
DRY_DEPTH = 1e-3  # m: below this the velocity (discharge / depth) is reported as 0


def _start_dirs(fo_dir: Path) -> list[tuple[float, Path]]:
    out = []
    for d in fo_dir.glob("*"):
        try:
            out.append((float(d.name), d))
        except ValueError:
            continue
    return sorted(out)


def _parse_probe_file(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Times (m,) and values (m, n) or (m, n, 3) of one probes output file."""
    rows = []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            rows.append(line.replace("(", " ").replace(")", " ").split())
    if not rows:
        return np.zeros(0), np.zeros((0, 0))
    width = max(len(r) for r in rows)  # a line cut short by a kill is dropped
    data = np.array([r for r in rows if len(r) == width], dtype=float)
    return data[:, 0], data[:, 1:]


def read_probes(case_dir: str | Path, fo: str, field: str, n_points: int
                ) -> tuple[np.ndarray, np.ndarray]:
    """One probed field over all starts of a run.

    Returns
    -------
    times : (m,) array
    values : (m, n_points) for scalars or (m, n_points, 3) for vectors
    """
    starts = _start_dirs(Path(case_dir) / "postProcessing" / fo)
    ts, vs = [], []
    for k, (t0, d) in enumerate(starts):
        if not (d / field).is_file():
            continue
        t, v = _parse_probe_file(d / field)
        ncomp = v.shape[1] // n_points if n_points else 1
        if v.size and v.shape[1] != n_points * ncomp:
            raise ValueError(f"{d / field}: {v.shape[1]} values per line for {n_points} probes")
        v = v.reshape(len(t), n_points, ncomp) if ncomp > 1 else v
        if k + 1 < len(starts):  # superseded by the next start
            keep = t <= starts[k + 1][0] * (1 + 1e-12) + 1e-12
            t, v = t[keep], v[keep]
        ts.append(t)
        vs.append(v)
    if not ts:
        raise FileNotFoundError(f"no {fo}/{field} probe output in {case_dir}/postProcessing")
    return np.concatenate(ts), np.concatenate(vs)


def read_volume(case_dir: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Mud volume per unit width (m^2) over time, from the ``mudVolume`` function object."""
    meta = read_meta(case_dir)
    starts = _start_dirs(Path(case_dir) / "postProcessing" / "mudVolume")
    ts, vs = [], []
    for k, (t0, d) in enumerate(starts):
        data = np.loadtxt(d / "volFieldValue.dat", comments="#", ndmin=2)
        if not data.size:
            continue
        if k + 1 < len(starts):
            data = data[data[:, 0] <= starts[k + 1][0] + 1e-12]
        ts.append(data[:, 0])
        vs.append(data[:, 1] / meta["grid"]["depth"])
    return np.concatenate(ts), np.concatenate(vs)


def _cumtrapz(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.zeros_like(v)
    if len(t) > 1:
        out[1:] = np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))
    return out


def _front(x: np.ndarray, alpha: np.ndarray, gap: list[float] | None, length: float
           ) -> np.ndarray:
    """alpha = 0.5 crossing at the downstream end of the wetted first row, per time."""
    out = np.zeros(len(alpha))
    for k, a in enumerate(alpha):
        wet = np.nonzero(a >= 0.5)[0]
        if not len(wet):
            continue
        i = wet[-1]
        if i == len(x) - 1:
            out[k] = length
        elif gap is not None and x[i] < gap[0] < x[i + 1]:
            out[k] = gap[0]  # stopped at the obstacle's upstream face
        else:
            out[k] = x[i] + (a[i] - 0.5) / (a[i] - a[i + 1]) * (x[i + 1] - x[i])
    return out


def read_rows(case_dir: str | Path) -> list[Row]:
    """All observables of a run as tidy rows (see the module docstring)."""
    case_dir = Path(case_dir)
    meta = read_meta(case_dir)
    p, lay = meta["params"], meta["layout"]
    alpha_name, rho = f"alpha.{p['phase']}", float(p["rho"])
    rows: list[Row] = []

    fr = lay["front"]
    t, a = read_probes(case_dir, "front", alpha_name, len(fr["points"]))
    x = np.array([pt[0] for pt in fr["points"]])
    rows += [(ti, "front", "bed", vi) for ti, vi in zip(t, _front(x, a, fr["gap"],
                                                                   p["length"]))]
    rows += _sensor_rows(case_dir, lay["sensors"], alpha_name, rho)
    if lay["window"] is not None:
        rows += _window_rows(case_dir, lay["window"], alpha_name)
    return rows


def _sensor_rows(case_dir: Path, sen: dict[str, Any], alpha_name: str, rho: float
                 ) -> list[Row]:
    n = len(sen["points"])
    t, a = read_probes(case_dir, "sensors", alpha_name, n)
    tu, u = read_probes(case_dir, "sensors", "U", n)
    m = min(len(t), len(tu))  # an interrupted run may have one line more in one file
    t, a, u = t[:m], a[:m], u[:m]
    cols = {}
    for key, c in sen["columns"].items():
        idx, dy = np.array(c["index"], dtype=int), np.array(c["dy"])
        ac, uc = a[:, idx], u[:, idx, :]
        cols[key] = {"depth": ac @ dy, "discharge": (ac * uc[:, :, 0]) @ dy,
                     "ke": (0.5 * rho * ac * (uc[:, :, 0] ** 2 + uc[:, :, 1] ** 2)) @ dy}
    rows: list[Row] = []
    for name, s in sen["probes"].items():
        w = s["weight_right"]
        L, R = cols[s["left"]], cols[s["right"]]
        q = {k: (1 - w) * L[k] + w * R[k] for k in L}
        depth, discharge = q["depth"], q["discharge"]
        vel = np.where(depth >= DRY_DEPTH, discharge / np.maximum(depth, DRY_DEPTH), 0.0)
        mom = rho * discharge  # the mud density: integral of rho_mud alpha u_x dy
        for quantity, v in (("depth", depth), ("discharge", discharge), ("velocity", vel),
                            ("momentum", mom), ("integrated_momentum", _cumtrapz(t, mom)),
                            ("kinetic_energy", q["ke"])):
            rows += [(ti, quantity, name, vi) for ti, vi in zip(t, v)]
    up = cols[sen["upstream"]]["depth"]
    rows += [(ti, "depth", "upstream", vi) for ti, vi in zip(t, up)]
    return rows


def _window_rows(case_dir: Path, win: dict[str, Any], alpha_name: str) -> list[Row]:
    n = len(win["points"])
    t, pr = read_probes(case_dir, "window", "p", n)
    ta, a = read_probes(case_dir, "window", alpha_name, n)
    m = min(len(t), len(ta))
    t, pr, a = t[:m], pr[:m], a[:m]
    cells = np.array(win["cells"], dtype=int)
    pc, ac = pr[:, cells], a[:, cells]
    pmax = pc.max(axis=1)
    # Mean over the mud in the window (alpha-weighted), as the SPH mean runs over particles;
    # 0 while the window is dry.
    wet = ac.sum(axis=1)
    pmean = np.where(wet > 1e-6, (ac * pc).sum(axis=1) / np.maximum(wet, 1e-6), 0.0)
    force = pr[:, np.array(win["face"], dtype=int)] @ np.array(win["face_dy"])
    rows: list[Row] = []
    for quantity, v in (("pressure_max", pmax), ("pressure_mean", pmean), ("force", force),
                        ("impulse", _cumtrapz(t, force))):
        rows += [(ti, quantity, "obstacle", vi) for ti, vi in zip(t, v)]
    hit = np.nonzero((ac > 0.5).any(axis=1))[0]
    if len(hit):
        rows.append((t[hit[0]], "first_contact", "obstacle", t[hit[0]]))
    return rows


def latest_time_dir(case_dir: str | Path) -> Path:
    """The latest written (reconstructed) time folder."""
    times = []
    for d in Path(case_dir).glob("*"):
        try:
            times.append((float(d.name), d))
        except ValueError:
            continue
    return max(times)[1]


def _internal(path: Path, n: int) -> np.ndarray:
    v = FoamFieldFile(path).internal_field
    arr = np.asarray(v, dtype=float)
    return np.broadcast_to(arr, (n,) + arr.shape).copy() if arr.ndim == 0 or (
        arr.ndim == 1 and arr.shape[0] == 3 and n != 3) else arr


def read_field(case_dir: str | Path, name: str, time_dir: Path | None = None) -> np.ndarray:
    """A cell field of a (reconstructed) time folder, the latest by default."""
    case_dir = Path(case_dir)
    td = time_dir or latest_time_dir(case_dir)
    n = read_meta(case_dir)["cells"]
    return _internal(td / name, n)


def final_alpha(case_dir: str | Path) -> dict[str, np.ndarray]:
    """Cell centres (x, y), cell sizes (width, height) and alpha of the latest written time."""
    td = latest_time_dir(Path(case_dir))
    return _alpha_fields(Path(case_dir), _internal_of(Path(case_dir), td), float(td.name))


def _time_dirs(folder: Path) -> dict[float, Path]:
    out = {}
    for d in folder.glob("*"):
        try:
            out[float(d.name)] = d
        except ValueError:
            continue
    return out


def write_times(case_dir: str | Path) -> list[float]:
    """Times whose fields were written: reconstructed, or only in the processor folders (a
    parallel run reconstructs its latest time alone)."""
    case_dir = Path(case_dir)
    times = set(_time_dirs(case_dir))
    times |= set(_time_dirs(case_dir / "processor0"))
    return sorted(t for t in times if t > 0.0 or (case_dir / "0" / "C").is_file())


def alpha_at(case_dir: str | Path, t: float, tol: float = 1e-6) -> dict[str, np.ndarray] | None:
    """:func:`final_alpha` at the written time within ``tol`` of ``t`` (None if none).

    A time found only in ``processor*/`` is gathered through each processor's
    ``cellProcAddressing`` (local cell -> global cell), so no OpenFOAM tool is needed.
    """
    case_dir = Path(case_dir)
    if not (case_dir / "0" / "C").is_file():
        return None
    for where in (case_dir, case_dir / "processor0"):
        hit = [(abs(tt - t), tt, d) for tt, d in _time_dirs(where).items() if abs(tt - t) <= tol]
        if not hit:
            continue
        _, tt, d = min(hit)
        if where == case_dir:
            return _alpha_fields(case_dir, _internal_of(case_dir, d), tt)
        return _alpha_fields(case_dir, _gather(case_dir, d.name), tt)
    return None


def _internal_of(case_dir: Path, td: Path) -> np.ndarray:
    meta = read_meta(case_dir)
    return _internal(td / f"alpha.{meta['params']['phase']}", meta["cells"])


def _gather(case_dir: Path, time_name: str) -> np.ndarray:
    """A decomposed alpha field put together on the global cells."""
    meta = read_meta(case_dir)
    out = np.full(meta["cells"], np.nan)
    for proc in sorted(case_dir.glob("processor*")):
        addr = np.asarray(FoamFile(proc / "constant" / "polyMesh" / "cellProcAddressing")[None],
                          dtype=int)
        out[addr] = _internal(proc / time_name / f"alpha.{meta['params']['phase']}", len(addr))
    if np.isnan(out).any():
        raise ValueError(f"{case_dir}: processor folders do not cover every cell at "
                         f"{time_name}")
    return out


def _alpha_fields(case_dir: Path, alpha: np.ndarray, time: float) -> dict[str, np.ndarray]:
    meta = read_meta(case_dir)
    n = meta["cells"]
    c = _internal(case_dir / "0" / "C", n)
    g = meta["grid"]
    xf, yf = _faces(g["xb"], g["nx"]), _faces(g["yb"], g["ny"])
    ix = np.clip(np.searchsorted(xf, c[:, 0]) - 1, 0, len(xf) - 2)
    iy = np.clip(np.searchsorted(yf, c[:, 1]) - 1, 0, len(yf) - 2)
    return {"x": c[:, 0], "y": c[:, 1], "alpha": alpha, "time": np.array(time),
            "width": xf[ix + 1] - xf[ix], "height": yf[iy + 1] - yf[iy],
            "dx": np.array(meta["params"]["dx"])}


def _faces(breaks: list[float], counts: list[int]) -> np.ndarray:
    parts = [np.linspace(a, b, n + 1)[:-1] for a, b, n in zip(breaks[:-1], breaks[1:], counts)]
    return np.concatenate(parts + [np.array([breaks[-1]])])
