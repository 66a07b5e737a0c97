"""Mesh convergence of the VOF reference on ``slope20_h5`` (10, 7 and 5 mm cells).

``python -m compare.foam_convergence run --out DIR [--np 2] [--t-end 5]`` runs the missing
meshes into ``DIR/<n>mm`` (an existing 5 mm baseline run may be linked there instead);
``python -m compare.foam_convergence report DIR ... [--md FILE]`` prints (or writes) the table:
front at 1, 2, 5 s, depth peaks at X1-X3, raw and filtered peak obstacle pressure, peak and
late force, and the VOF pressure rise time (reported only: an incompressible solver has no
acoustic rise, and the rise is shorter than the time step).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from . import cases
from .foam_adapter import run_case
from .series import Series, read_csv, read_json

SIZES_MM = (10, 7, 5)
FILTER_S = 0.005  # moving-average window of the filtered peaks
RESAMPLE_S = 2e-4  # uniform time base for the filter (finer than any VOF step here)


def moving_average(t: np.ndarray, v: np.ndarray, window: float = FILTER_S
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Centred moving average over ``window`` seconds of an irregularly sampled series."""
    if len(t) < 2:
        return t, v
    tu = np.arange(t[0], t[-1], RESAMPLE_S)
    vu = np.interp(tu, t, v)
    n = max(1, int(round(window / RESAMPLE_S)))
    kernel = np.ones(n) / n
    return tu, np.convolve(vu, kernel, mode="same")


def rise_time(t: np.ndarray, v: np.ndarray) -> float:
    """10 % -> 90 % rise of the first peak (s), from the last 10 % crossing before it."""
    i = int(np.argmax(v))
    peak = v[i]
    before = np.nonzero(v[:i] < 0.1 * peak)[0]
    if not len(before):
        return float("nan")
    j0 = before[-1]
    above = np.nonzero(v[j0:i + 1] >= 0.9 * peak)[0]
    return float(t[j0 + above[0]] - t[j0])


def metrics(s: Series, t_max: float) -> dict[str, float]:
    """The convergence quantities of one run, up to ``t_max``."""
    out: dict[str, float] = {}
    t, f = s.get("front", "bed")
    length = float(f.max())  # the front is held at the flume's end once it has left
    for tq in (1.0, 2.0, 5.0):
        v = float(np.interp(tq, t, f)) if t[-1] >= tq - 1e-9 else np.nan
        out[f"front {tq:g} s (m)"] = v if v < length - 1e-9 else np.nan  # nan: left the flume
    at_end = np.nonzero(f >= length - 1e-9)[0]
    out["front leaves the flume (s)"] = float(t[at_end[0]]) if len(at_end) else np.nan
    for x in ("X1", "X2", "X3"):
        t, d = s.get("depth", x)
        out[f"depth peak {x} (m)"] = float(d[t <= t_max].max())
    t, p = s.get("pressure_max", "obstacle")
    keep = t <= t_max
    t, p = t[keep], p[keep]
    out["pressure peak raw (Pa)"] = float(p.max())
    out[f"pressure peak {FILTER_S * 1e3:g} ms avg (Pa)"] = float(moving_average(t, p)[1].max())
    out["pressure peak 50 ms avg (Pa)"] = float(moving_average(t, p, 0.05)[1].max())
    out["pressure rise 10-90 % (ms)"] = 1e3 * rise_time(t, p)
    out[f"pressure max, mean {t_max - 1:g}-{t_max:g} s (Pa)"] = float(p[t >= t_max - 1].mean())
    t, fo = s.get("force", "obstacle")
    keep = t <= t_max
    t, fo = t[keep], fo[keep]
    out["force peak raw (N/m)"] = float(fo.max())
    out[f"force peak {FILTER_S * 1e3:g} ms avg (N/m)"] = float(moving_average(t, fo)[1].max())
    late = t >= t_max - 1.0
    out[f"force mean {t_max - 1:g}-{t_max:g} s (N/m)"] = float(fo[late].mean())
    tc, _ = s.get("first_contact", "obstacle")
    out["first contact (s)"] = float(tc[0]) if len(tc) else float("nan")
    return out


def report(dirs: dict[int, Path], t_max: float) -> str:
    """Markdown table: one column per mesh and the differences to the finest."""
    sizes = sorted(dirs, reverse=True)
    ms = {mm: metrics(read_csv(dirs[mm] / "series.csv"), t_max) for mm in sizes}
    meta = {mm: read_json(dirs[mm] / "run.json") for mm in sizes}
    ref = min(sizes)
    head = " | ".join(f"{mm} mm" for mm in sizes)
    diffs = " | ".join(f"{mm} vs {ref}" for mm in sizes if mm != ref)
    lines = [f"| quantity (t <= {t_max:g} s) | {head} | {diffs} |",
             "|---" * (1 + len(sizes) + len(sizes) - 1) + "|"]
    for key in ms[ref]:
        vals = " | ".join(f"{ms[mm][key]:.4g}" for mm in sizes)
        rel = " | ".join(_rel(ms[mm][key], ms[ref][key]) for mm in sizes if mm != ref)
        lines.append(f"| {key} | {vals} | {rel} |")
    lines.append("| cells | " + " | ".join(str(meta[mm]["cells"]) for mm in sizes) + " |"
                 + " |" * (len(sizes) - 1))
    lines.append("| steps | " + " | ".join(str(meta[mm]["steps"]) for mm in sizes) + " |"
                 + " |" * (len(sizes) - 1))
    lines.append("| wall time (min), ranks | " + " | ".join(
        f"{meta[mm]['wall_time_s'] / 60:.1f}, {meta[mm]['ranks']}" for mm in sizes) + " |"
        + " |" * (len(sizes) - 1))
    return "\n".join(lines) + "\n"


def _rel(v: float, ref: float) -> str:
    if not (np.isfinite(v) and np.isfinite(ref)) or ref == 0:
        return "-"
    return f"{100 * (v - ref) / abs(ref):+.1f} %"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m compare.foam_convergence")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run the missing meshes")
    r.add_argument("--out", type=Path, required=True)
    r.add_argument("--np", type=int, default=2, dest="ranks")
    r.add_argument("--t-end", type=float, default=5.0)
    q = sub.add_parser("report", help="the table from three run folders (…/foam)")
    q.add_argument("dirs", nargs="+", metavar="MM=DIR")
    q.add_argument("--t-max", type=float, default=5.0)
    q.add_argument("--md", type=Path, help="write the table to this file")
    args = ap.parse_args(argv)
    if args.cmd == "run":
        for mm in SIZES_MM:
            out = args.out / f"{mm}mm"
            if (out / "run.json").exists():
                continue
            case = cases.get("slope20_h5", {"foam.dx": mm / 1000, "foam.ranks": args.ranks,
                                            "run.t_end": args.t_end})
            meta = run_case(case, out, progress=True)
            print(f"{mm} mm: {meta['wall_time_s'] / 60:.1f} min", flush=True)
        return 0
    dirs = {int(k.removesuffix("mm")): Path(v) for k, v in (d.split("=", 1) for d in args.dirs)}
    table = report(dirs, args.t_max)
    if args.md:
        args.md.write_text(table, encoding="utf-8")
    print(table, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
