"""``compare stress``: the numerical choices varied one at a time, a stability map, and how much
each choice moves the results.

Around the case's defaults, every value of one factor at a time runs over the first seconds of
flow (3 s, past the impact; ``quick``: dx = 1 cm and 1 s), on a dask cluster as ``compare
sweep`` does, resuming: a variant whose ``run.json`` (finished) or ``failure.json`` (blew up,
:mod:`sph.health`) exists is not run again, one with a checkpoint is resumed. A run that blows
up is a result (its criterion and time go into the map), never the end of the stress run.

SPH factors: sound speed c, the acoustic CFL (time-step safety factor), mu_max, the density
smoothing interval n (n = 1: no smoothing, the mean over one step is the density itself), dx.
Every SPH variant uses the implicit viscous scheme: with the explicit one the viscous limit
dt <= 0.125 rho h^2 / mu_max binds (1.3e-5 s at mu_max = 1e3 Pa s, dx = 6 mm; 1.3e-6 s at
1e4 Pa s), so mu_max = 1e4 Pa s would take 100 times the acoustic number of steps, and c and
the CFL would not set the time step at all. VOF factors (``code = "foam"``): the Courant
number (``max_co`` and ``max_alpha_co`` together, else the interface limit binds) at 10 mm
cells, and the cell size, over 1 s.

For every variant: front position at ``t_front`` (2 s; 1 s quick), the depth peak at each
sensor, the peak obstacle pressure raw and filtered (moving average, ``metrics.FILTER_WINDOW``)
and their rise times (first contact to the peak). Per factor, the spread (max - min) of each
over the factor's stable runs, relative to the default run. The paper (Laigle et al. 2007)
states that the peak pressure and its rise time depend neither on c over 20-150 m/s nor on n:
:func:`compare.stress_report.claim` says whether ours holds, with the criterion it uses.

Writes ``<out>/stress_<code>.md`` and ``.csv`` (:mod:`compare.stress_report`); the runs are in
``<out>/runs/<label>/<code>``.
"""
from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Any

from . import cases
from . import filters as F
from . import outdir
from .case import CaseError
from .metrics import DRY_DEPTH, FILTER_WINDOW, filtered_peak, first_contact
from .series import read_csv, read_json

# factor -> (case key, full values, quick values); the default of each is the case's own
SPH_FACTORS: dict[str, tuple[str, list[float], list[float]]] = {
    "c": ("sph.sound_speed", [10, 20, 35, 150], [10, 20, 35, 150]),
    "cfl": ("sph.cfl", [0.1, 0.25, 0.4, 0.6], [0.25, 0.4, 0.6]),
    "mu_max": ("fluid.viscosity_max", [1e2, 1e3, 1e4], [1e2, 1e3, 1e4]),
    "n": ("sph.smoothing_interval", [1, 10, 20, 40], [1, 20, 40]),
    "dx": ("sph.dx", [0.006, 0.008, 0.01], [0.01, 0.015]),
}
FOAM_FACTORS: dict[str, tuple[str, list[float], list[float]]] = {
    "max_co": ("foam.max_co", [0.25, 0.5, 1.0], [0.25, 0.5, 1.0]),
    "dx": ("foam.dx", [0.01, 0.0075], [0.01, 0.0075]),
}
FULL = {"sph": {"sph.dx": 0.006, "run.t_end": 3.0}, "foam": {"foam.dx": 0.01, "run.t_end": 1.0}}
QUICK = {"sph": {"sph.dx": 0.01, "run.t_end": 1.0}, "foam": {"foam.dx": 0.01, "run.t_end": 1.0}}
FIXED = {"sph": {"sph.viscous_scheme": "implicit", "sph.threads": 1,
                 "run.snapshot_interval": 0.0},
         "foam": {"run.snapshot_interval": 0.0, "foam.ranks": 1}}
T_FRONT = {"full": 2.0, "quick": 1.0}


def factors_of(code: str) -> dict[str, tuple[str, list[float], list[float]]]:
    return SPH_FACTORS if code == "sph" else FOAM_FACTORS


def parse_grid(items: list[str], code: str) -> dict[str, list[float]]:
    """``FACTOR=V1,V2`` items (``--grid``) -> {factor: values}; CaseError on bad input."""
    known = factors_of(code)
    out: dict[str, list[float]] = {}
    for item in items:
        name, sep, vals = item.partition("=")
        name = name.strip()
        if not sep or name not in known:
            raise CaseError(f"--grid expects FACTOR=V1,V2,... with FACTOR one of "
                            f"{', '.join(known)} for {code}, got {item!r}")
        try:
            values = [float(v) for v in vals.split(",") if v.strip()]
        except ValueError:
            raise CaseError(f"--grid {name}: values must be numbers, got {vals!r}") from None
        if not values or not all(math.isfinite(v) and v > 0 for v in values):
            raise CaseError(f"--grid {name}: values must be positive numbers, got {vals!r}")
        out[name] = values
    return out


def _value(key: str, v: float) -> Any:
    return int(v) if key == "sph.smoothing_interval" else float(v)


def plan(case_name: str, code: str, quick: bool, grid: dict[str, list[float]] | None = None,
         base: dict[str, Any] | None = None) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The base overrides and the variants: dicts of label, factor, value, overrides.

    The default run (every factor at the case's value, with ``base``) comes first and is
    shared by all factors. Every variant is validated here (CaseError: nothing runs).
    """
    factors = factors_of(code)
    ov = {**(QUICK if quick else FULL)[code], **FIXED[code], **(base or {})}
    default_case = cases.get(case_name, ov)
    chosen = grid or {f: (q if quick else full) for f, (_, full, q) in factors.items()}
    variants = [{"label": "default", "factor": "default", "value": None, "overrides": ov}]
    for f, values in chosen.items():
        key = factors[f][0]
        sec, k = key.split(".")
        here = getattr(default_case, sec).as_dict()[k]
        for v in values:
            if math.isclose(float(v), float(here), rel_tol=1e-9):
                continue  # the default run
            over = {**ov, key: _value(key, v)}
            if code == "foam" and key == "foam.max_co":
                over["foam.max_alpha_co"] = float(v)
            cases.get(case_name, over)
            variants.append({"label": f"{f}_{v:g}", "factor": f, "value": float(v),
                             "overrides": over})
    return ov, variants


def front_time(quick: bool, base: dict[str, Any]) -> float:
    """When the front is read: 2 s (1 s quick), or the end of a shorter run."""
    return min(T_FRONT["quick" if quick else "full"], float(base["run.t_end"]))


def run_variant(case_name: str, code: str, overrides: dict[str, Any], dest: str
                ) -> dict[str, Any]:
    """Run one variant into ``dest`` (on a dask worker); a blow-up is a result, not an error."""
    from .failure import RunFailed
    from .pipeline import foam_runner, sph_runner
    d = Path(dest)
    known = _known_outcome(d)
    if known is not None:
        return {**known, "note": "finished earlier"}
    case = cases.get(case_name, overrides)
    runner = sph_runner() if code == "sph" else foam_runner()
    resume = outdir.find_partial(d, outdir.RESUME_MARKERS[code]) is not None
    try:
        runner(case, d, progress=False, resume=resume)
    except RunFailed as e:
        out = _known_outcome(d)
        if out is None:  # a failure without failure.json (e.g. OpenFOAM): its reason
            out = {"status": "failed", "message": e.reason}
        return out
    return {"status": "stable"}


def _known_outcome(d: Path) -> dict[str, Any] | None:
    if (d / "run.json").is_file():
        return {"status": "stable"}
    fj = outdir.partial_of(d) / "failure.json"
    if fj.is_file():
        doc = json.loads(fj.read_text())
        return {"status": "blew up", "t_fail": doc.get("t"), "criterion": doc.get("criterion"),
                "message": doc.get("message", "")}
    return None


def cost(overrides: dict[str, Any], case_name: str) -> float:
    """Relative cost of an SPH variant, particles x steps ~ t_end (c + 4 m/s) / (cfl dx^3),
    to submit the longest first (the stress run then ends soonest); 1 for VOF."""
    case = cases.get(case_name, overrides)
    if "sph.dx" not in overrides:
        return 1.0
    sp = case.sph
    return case.run.t_end * (sp.sound_speed + 4.0) / (sp.cfl * sp.dx ** 3)


def run_all(case_name: str, code: str, variants: list[dict[str, Any]], out: Path,
            workers: int | None = None, processes: bool = True, progress: bool = True
            ) -> dict[str, dict[str, Any]]:
    """Every variant on a local dask cluster (one single-threaded worker per core by
    default); returns label -> outcome. A task that raises is recorded as failed."""
    from dask.distributed import Client, LocalCluster, as_completed
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                           processes=processes, dashboard_address=None)
    client = Client(cluster)
    t0 = time.monotonic()
    done: dict[str, dict[str, Any]] = {}
    try:
        order = sorted(variants, key=lambda v: -cost(v["overrides"], case_name))
        futs = {client.submit(run_variant, case_name, code, v["overrides"],
                              str(run_dir(out, v["label"], code)), key=f"stress-{v['label']}",
                              pure=False, priority=-k): v["label"] for k, v in enumerate(order)}
        for k, fut in enumerate(as_completed(futs), 1):
            label = futs[fut]
            try:
                rec = fut.result()
            except Exception as e:  # noqa: BLE001 - one broken variant does not stop the rest
                rec = {"status": "error", "message": " ".join(str(e).split())[:300]}
            done[label] = rec
            if progress:
                el = time.monotonic() - t0
                what = rec["status"] + (f" at t = {rec['t_fail']:.4g} s ({rec['criterion']})"
                                        if rec["status"] == "blew up" else "")
                print(f"[{k}/{len(futs)}] {code} {label}: {what} (elapsed {el:.0f} s, "
                      f"ETA {el / k * (len(futs) - k):.0f} s)", flush=True)
    finally:
        client.close()
        cluster.close()
    return done


def run_dir(out: Path, label: str, code: str) -> Path:
    return Path(out) / "runs" / label / code


def summarize(d: Path, t_front: float, sensors: int = 3) -> dict[str, Any]:
    """The sensitivity quantities of one finished run folder (None where undefined)."""
    s = read_csv(d / "series.csv")
    meta = read_json(d / "run.json")
    t_end = float(meta.get("t_end", 0.0))
    out: dict[str, Any] = {"front": F.value_at(*s.get("front", "bed"), t_front)}
    for i in range(sensors):
        pk = F.peak(*F.clip(*s.get("depth", f"X{i + 1}"), 0.0, t_end))
        # below DRY_DEPTH the flow has not reached the sensor: no peak to compare
        out[f"depth_X{i + 1}"] = pk[0] if pk and pk[0] >= DRY_DEPTH else None
    fc = first_contact(s)
    # peaks from first contact on (interFoam's window sees the air pressure before it)
    lo = fc if fc is not None else 0.0
    raw = F.peak(*F.clip(*s.get("pressure_max", "obstacle"), lo, t_end))
    filt = filtered_peak(s, "pressure_max", lo, t_end, FILTER_WINDOW)
    out["p_raw"], out["p_filt"] = (raw[0] if raw else None), (filt[0] if filt else None)
    out["rise_raw"] = raw[1] - fc if raw and fc is not None else None
    out["rise_filt"] = filt[1] - fc if filt and fc is not None else None
    out["first_contact"] = fc
    out["steps"] = meta.get("steps")
    out["wall_s"] = meta.get("wall_time_s")
    out["dt_min"] = meta.get("dt_min")
    out["clamped"] = meta.get("clamped")
    return out


def tabulate(case_name: str, code: str, quick: bool, variants: list[dict[str, Any]],
             outcomes: dict[str, dict[str, Any]], out: Path) -> list[dict[str, Any]]:
    """One row per variant: factor, value, verdict and the quantities of :func:`summarize`."""
    t_front = front_time(quick, variants[0]["overrides"])
    rows = []
    for v in variants:
        oc = outcomes.get(v["label"]) or _known_outcome(run_dir(out, v["label"], code)) or {
            "status": "not run"}
        row = {"label": v["label"], "factor": v["factor"], "value": v["value"], **oc}
        if oc["status"] == "stable":
            row.update(summarize(run_dir(out, v["label"], code), t_front))
        rows.append(row)
    return rows


def run_stress(case_name: str, code: str = "sph", quick: bool = False,
               out: Path | None = None, grid: dict[str, list[float]] | None = None,
               base: dict[str, Any] | None = None, workers: int | None = None,
               processes: bool = True, progress: bool = True, command: str = "") -> Path:
    """Plan, run (resuming) and tabulate a stress test; returns the Markdown table's path."""
    out = Path(out) if out is not None else Path("runs") / case_name / "stress"
    base_overrides, variants = plan(case_name, code, quick, grid, base)
    if progress:
        print(f"stress: {len(variants)} {code} runs of {case_name} into {out}"
              + (" (implicit viscous scheme: the explicit viscous time-step limit makes "
                 "mu_max = 1e4 Pa s unaffordable)" if code == "sph" else ""), flush=True)
    outcomes = run_all(case_name, code, variants, out, workers, processes, progress)
    rows = tabulate(case_name, code, quick, variants, outcomes, out)
    from .stress_report import write_tables
    return write_tables(out, case_name, code, quick, rows, command or
                        f"compare stress --case {case_name}{' --quick' if quick else ''}",
                        base_overrides, front_time(quick, base_overrides))
