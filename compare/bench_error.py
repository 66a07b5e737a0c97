"""Run time against error for ``compare bench``.

- ``dambreak_water``: SPH at 3-4 spacings against Martin & Moyce (1952)
  (:func:`compare.experiments.martin_moyce_errors`: front RMS raw and after the best offset,
  column height RMS).
- ``slope20_h5``: SPH (implicit viscosity) at 3 spacings for a short ``t_end`` against the
  stored VOF reference (5 mm) over the common time (:func:`compare.metrics.compare`): front
  relative L2, depth RMS over the reference peak at X1-X3, filtered (5 ms) peak window
  pressure and force, relative.
- VOF meshes given with ``--vof-run`` (``compare/foam_convergence.py`` runs), cut to the same
  ``t_end`` and compared with the same reference.
- ``current_newtonian``: both codes against physics neither wrote, the lubrication current
  (:func:`compare.lubrication.errors`: the front's largest relative error over 1-10 s and at
  10 s, depth RMS at X1-X3), SPH at 3-4 spacings and interFoam at 3 meshes (run here, on as
  many ranks as the plan's largest thread count; a failed row if OpenFOAM is missing).

Cost is the run's wall time (``run.json``: the step and probe loop, kernels from a warm
cache) over its simulated time: wall seconds per simulated second.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from . import baseline, cases, lubrication
from .experiments import martin_moyce_errors
from .metrics import compare, load_tolerances
from .series import Series, read_csv, read_json

MM_DIVISIONS = {True: (25, 30, 35), False: (25, 30, 35, 45)}  # dx = a / n, quick / full
# (coarser, a/16 and a/20, sph.health stops the run: mechanical energy > 1 % above its minimum)
SLOPE_DX = {True: (0.01, 0.009, 0.008), False: (0.01, 0.008, 0.006)}  # m (<= the 1 cm obstacle)
CURRENT_DX = {True: (0.01, 0.008, 0.006), False: (0.01, 0.008, 0.006, 0.004)}  # m
CURRENT_VOF_DX = (0.01, 0.007, 0.005)  # m; 5 mm is the flume reference's mesh
CURRENT_ERRORS = ("front_error_max", "front_error_end", "depth_rms_X1", "depth_rms_X2",
                  "depth_rms_X3")
SLOPE_METRICS = {  # label -> metric name in compare.metrics (the relative diff is taken)
    "front_l2": "front.rel_l2",
    "depth_rms_X1": "depth.rms@X1",
    "depth_rms_X2": "depth.rms@X2",
    "depth_rms_X3": "depth.rms@X3",
    "pressure_peak_5ms": "pressure.peak_filtered",
    "force_peak_5ms": "force.peak_filtered",
}


RUN_META = ("wall_time_s", "ranks", "steps", "cells", "t_end", "dx", "openfoam_version")


def _meta(run_json: Path) -> dict[str, Any]:
    """The RUN_META entries of a VOF run's ``run.json``."""
    meta = read_json(run_json)
    return {k: meta.get(k) for k in RUN_META}


def vof_baseline_meta(name: str = "slope20_h5") -> dict[str, Any]:
    """Wall time, ranks, steps, cells and t_end recorded in the stored VOF baseline."""
    return _meta(baseline.folder(name, "foam") / "run.json")


def vof_rank_runs(name: str = "slope20_h5") -> list[dict[str, Any]]:
    """The stored reruns of the VOF baseline's case (``foam_np<N>/`` beside ``foam/``, from
    ``python -m compare.foam_baselines --rerun``), for time to solution: wall time, ranks,
    steps, when and on which CPU (``rerun.json``), and the observables against the baseline
    (SLOPE_METRICS). The baseline's key leaves ``foam.ranks`` out, so a run on any rank count
    is served by it; these differences say what that costs."""
    out = []
    for d in sorted(baseline.folder(name, "foam").parent.glob("foam_np*")):
        row = _meta(d / "run.json")
        row["errors"] = errors_against_vof(read_csv(d / "series.csv"), name,
                                           float(row["t_end"]))
        row["rerun"] = read_json(d / "rerun.json") if (d / "rerun.json").is_file() else {}
        row["source"] = str(d.relative_to(baseline.BASELINES.parent))
        out.append(row)
    return out


def _clip(s: Series, t_max: float) -> Series:
    keep = s.time <= t_max + 1e-9
    return Series(s.time[keep], s.quantity[keep], s.probe[keep], s.value[keep])


def errors_against_vof(run: Series, name: str, t_end: float) -> dict[str, float | None]:
    """The SLOPE_METRICS of ``run`` against the stored VOF reference over [0, t_end]."""
    ref_dir = baseline.folder(name, "foam")
    ref = _clip(read_csv(ref_dir / "series.csv"), t_end)
    case = cases.get(name, {"run.t_end": t_end})
    by = compare(_clip(run, t_end), ref, case, load_tolerances("cross")).by_name()
    out: dict[str, float | None] = {}
    for label, metric in SLOPE_METRICS.items():
        m = by.get(metric)
        out[label] = None if m is None or m.diff is None else float(m.diff)
    return out


def slope_errors(run_dir: Path, name: str = "slope20_h5") -> dict[str, float | None]:
    """Errors of a finished SPH run folder against the VOF reference over its own t_end."""
    meta = read_json(Path(run_dir) / "run.json")
    return errors_against_vof(read_csv(Path(run_dir) / "series.csv"), name, float(meta["t_end"]))


def _sph_runs(plan: Any, work: Path, case: str, label: str,
              overrides: list[dict[str, Any]]) -> list[dict[str, Any]]:
    from .bench import say, sph_child, warm_up
    warm_up(plan, case, overrides[0])
    rows = []
    for over in overrides:
        out = work / f"{label}_{over['sph.dx']:.6f}"
        spec = {"mode": "run", "case": case, "threads": max(plan.threads), "overrides": over,
                "out": str(out)}
        r = sph_child(spec)
        if not r["ok"]:
            say(plan, f"error {case} dx={over['sph.dx']:.5f} FAILED: {r['error']}")
            rows.append({"code": "sph", "case": case, "dx": over["sph.dx"], "ok": False,
                         "error": r["error"]})
            continue
        res = r["result"]
        row = {"code": "sph", "case": case, "ok": True, **res, "rss_mb": r["rss_kb"] / 1024,
               "wall_per_sim_s": res["wall_time_s"] / res["t_end"]}
        series = read_csv(out / "series.csv")
        if case == "dambreak_water":
            e = martin_moyce_errors(series, cases.get(case, over))
            row["errors"] = {k: e[k] for k in ("front_rms_raw", "front_rms_shifted",
                                               "height_rms")}
        elif case in lubrication.CASES:
            row["errors"] = _theory_errors(cases.get(case, over), series)
        else:
            row["errors"] = errors_against_vof(series, case, res["t_end"])
        say(plan, f"error {case} dx={res['dx']:.5f}: {res['wall_time_s']:.1f} s wall, "
            f"{row['errors']}")
        rows.append(row)
    return rows


def _vof_row(name: str, meta: dict[str, Any], errors: dict[str, float | None],
             source: str) -> dict[str, Any]:
    """A part-4 row for a VOF run; its cost is its recorded wall time over its simulated
    time."""
    return {"code": "vof", "case": name, "ok": True, "dx": meta["dx"], "cells": meta.get("cells"),
            "ranks": meta.get("ranks"), "t_end": meta["t_end"],
            "wall_time_s": meta["wall_time_s"],
            "wall_per_sim_s": meta["wall_time_s"] / meta["t_end"], "errors": errors,
            "source": source}


def vof_rows(runs: tuple[Path, ...], t_end: float, reruns: list[dict[str, Any]],
             name: str = "slope20_h5") -> list[dict[str, Any]]:
    """VOF runs of other meshes (run folders with run.json, series.csv) against the reference
    over [0, t_end], the reference itself, and its reruns (``vof_rank_runs``: their time on
    its own mesh, idle or not, and their differences from it)."""
    rows = [_vof_row(name, _meta(Path(d) / "run.json"),
                     errors_against_vof(read_csv(Path(d) / "series.csv"), name, t_end), str(d))
            for d in runs]
    rows.append(_vof_row(name, vof_baseline_meta(name), {}, "reference (baseline)"))
    rows += [_vof_row(name, r, r["errors"], f"rerun ({r['source']})") for r in reruns]
    return rows


def _theory_errors(case: Any, series: Series) -> dict[str, float | None]:
    e = lubrication.errors(case, series)
    return {k: e.get(k) for k in CURRENT_ERRORS}


def vof_current_rows(plan: Any, work: Path, name: str = "current_newtonian"
                     ) -> list[dict[str, Any]]:
    """interFoam on the slow current at ``CURRENT_VOF_DX``, each against the lubrication
    theory; a run that cannot start or fails (no OpenFOAM) gives a failed row."""
    from .bench import say
    from .foam_adapter import run_case
    rows = []
    for dx in CURRENT_VOF_DX:
        case = cases.get(name, {"foam.dx": dx, "foam.ranks": max(plan.threads)})
        out = work / f"current_vof_{dx:.4f}"
        try:
            run_case(case, out, progress=False)
        except Exception as e:  # noqa: BLE001 - a missing OpenFOAM or a failed run: say so
            say(plan, f"error {name} VOF dx={dx:g} FAILED: {e}")
            rows.append({"code": "vof", "case": name, "dx": dx, "ok": False,
                         "error": f"{type(e).__name__}: {e}"})
            continue
        row = _vof_row(name, _meta(out / "run.json"),
                       _theory_errors(case, read_csv(out / "series.csv")), str(out))
        say(plan, f"error {name} VOF dx={dx:g}: {row['wall_time_s']:.1f} s, {row['errors']}")
        rows.append(row)
    return rows


def bench_error(plan: Any, work: Path, reruns: list[dict[str, Any]]
                ) -> dict[str, list[dict[str, Any]]]:
    """All run-time-against-error rows of the plan; ``reruns`` as ``vof_rank_runs`` gives
    them (part 3 has read them already)."""
    a = cases.get("dambreak_water").reservoir.length
    mm = [{"sph.dx": a / n, "run.snapshot_interval": 0.0}
          for n in MM_DIVISIONS[bool(plan.quick)]]
    slope = [{"sph.dx": dx, "sph.viscous_scheme": "implicit", "run.t_end": plan.error_t_end,
              "run.snapshot_interval": 0.0} for dx in SLOPE_DX[bool(plan.quick)]]
    out = {"dambreak_water": _sph_runs(plan, work, "dambreak_water", "mm", mm),
           "slope20_h5": _sph_runs(plan, work, "slope20_h5", "slope", slope)}
    out["slope20_h5"] += vof_rows(tuple(plan.vof_runs), plan.error_t_end, reruns)
    current = [{"sph.dx": dx} for dx in CURRENT_DX[bool(plan.quick)]]
    out["current_newtonian"] = (_sph_runs(plan, work, "current_newtonian", "current", current)
                                + vof_current_rows(plan, work))
    return out


def finite(v: Any) -> bool:
    """A number that can go on a log axis."""
    return isinstance(v, (int, float)) and bool(np.isfinite(v)) and v > 0
