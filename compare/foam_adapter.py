"""``compare run --code foam``: a validated :class:`Case` -> an interFoam run -> series.csv.

The mapping from the case to OpenFOAM's parameters (all in :func:`to_params`):

- geometry as is (bed-aligned frame); gravity = ``case.gravity_vector``;
- the mud's kinematic Herschel-Bulkley coefficients: ``k = K / rho``, ``tau0 = tau_c / rho``,
  ``nu0 = mu_max / rho``, ``n = index`` (Bingham: n = 1); Newtonian: ``nu = mu / rho``;
- the pressure window ``[X_obs - window_width, X_obs] x [0, case.window_height]`` (also in
  h0 runs: the reference window at X_obs);
- numerics from ``[foam]``: dx, max_co, max_alpha_co, max_delta_t, ranks, write_interval;
  probes every ``run.output_interval``, the window every time step;
- sections at X1, X2, ... and ``Xobs`` at X_obs whenever the window is recorded (in h0 runs
  its velocity at peak discharge gives P_th = rho U^2).

Output in ``out_dir`` (``<runs>/<case>/foam/``): ``case/`` (the OpenFOAM case with its logs),
``series.csv``, ``run.json``, ``final_alpha.npz`` (cell centres and alpha at the end).
"""
from __future__ import annotations

import io
import json
import shutil
import time
from pathlib import Path
from typing import Any

import foamlib
import numpy as np
from foamlib import FoamFile

from foam_cases import FlumeParams, ParamError, read_meta, write_case
from foam_cases.bed_air import bed_air
from foam_cases.reader import final_alpha, read_probes, read_rows, read_volume
from foam_cases.runner import FoamError, FoamNotFound, app_log, openfoam_version, run
from foam_cases.trapped_air import trapped_air

from . import outdir
from .case import PHYSICAL_SECTIONS, Case, CaseError
from .failure import RunFailed
from .series import Series, atomic_write_bytes, atomic_write_text, write_csv, write_json

NOT_FOUND = ("OpenFOAM (interFoam) not found: install Debian's openfoam package "
             "(apt-get install -y openfoam) and source /usr/share/openfoam/etc/bashrc")
VOLUME_TOL = 1e-3  # relative drift of the mud volume allowed before the outflow
OUTFLOW_ALPHA = 1e-3  # mud in the last bed cell: the outflow has started


class FoamRunError(RunFailed):
    """interFoam (or a utility) failed: the reason, then the end of the log (exit 3)."""


def check_available() -> str:
    """The OpenFOAM version; raises :class:`CaseError` when interFoam cannot be run."""
    try:
        return openfoam_version()
    except FoamNotFound as e:
        raise CaseError(f"{NOT_FOUND} ({e})") from None


def to_params(case: Case) -> FlumeParams:
    """The OpenFOAM parameters of a case; raises :class:`CaseError` if they cannot be meshed."""
    fl, res, ob, fu, run_, foam = (case.flume, case.reservoir, case.obstacle, case.fluid,
                                   case.run, case.foam)
    if fl.periodic:
        raise CaseError("the OpenFOAM adapter does not support periodic flumes "
                        f"(case {case.name})")
    rho = fu.density
    if fu.rheology == "newtonian":
        rheo: dict[str, Any] = {"rheology": "newtonian", "nu": fu.viscosity / rho}
    else:
        rheo = {"rheology": "herschel_bulkley", "k": fu.consistency / rho, "n": fu.index,
                "tau0": fu.yield_stress / rho, "nu0": fu.viscosity_max / rho}
    window = ((ob.x - ob.window_width, ob.x, case.window_height) if ob.enabled else None)
    p = FlumeParams(
        length=fl.length, height=fl.height, gravity=case.gravity_vector,
        reservoir_length=res.length, reservoir_depth=res.depth,
        obstacle_x=ob.x, obstacle_height=ob.height if case.has_obstacle else 0.0,
        obstacle_thickness=ob.thickness, window=window, sensors=list(case.sensors.x),
        outflow=fl.outflow, top_wall=fl.top_wall, rho=rho, rho_air=foam.air_density,
        nu_air=foam.air_viscosity, sigma=foam.surface_tension, dx=foam.dx,
        t_end=run_.t_end, output_interval=run_.output_interval,
        write_interval=min(foam.write_interval, run_.t_end), max_delta_t=foam.max_delta_t,
        max_co=foam.max_co, max_alpha_co=foam.max_alpha_co, ranks=foam.ranks,
        solver=foam.solver, **rheo)
    try:
        p.check()
    except ParamError as e:
        raise CaseError(f"foam: {e}") from None
    return p


def _mapping(case: Case, p: FlumeParams) -> dict[str, str]:
    fu = case.fluid
    if p.rheology == "newtonian":
        return {"nu": f"viscosity / density = {fu.viscosity} / {fu.density} = {p.nu:.6g} m2/s"}
    return {
        "k": f"consistency / density = {fu.consistency} / {fu.density} = {p.k:.6g} m2/s",
        "tau0": f"yield_stress / density = {fu.yield_stress} / {fu.density} = {p.tau0:.6g} m2/s2",
        "nu0": f"viscosity_max / density = {fu.viscosity_max} / {fu.density} = {p.nu0:.6g} m2/s",
        "n": f"index = {p.n}",
        "gravity": f"case.gravity_vector = ({p.gravity[0]:.6g}, {p.gravity[1]:.6g}) m/s2",
    }


def _same_run(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two parameter sets describe the same run, apart from how long it lasts (a key
    that one set lacks, written before it existed, takes its default)."""
    keys = set(a) | set(b)
    default = FlumeParams().as_dict()
    return all(a.get(k, default.get(k)) == b.get(k, default.get(k))
               for k in keys - {"t_end", "write_interval"})


def _volume_check(case_dir: Path, rows: list) -> dict[str, Any]:
    """Mud volume drift until mud starts to leave through the outflow.

    The outflow starts when the last cell of the bed row holds mud (alpha > 1e-3): the smeared
    nose of the surge leaves before its alpha = 0.5 front reaches the end (measured: 3.71 s
    against 3.84 s at 5 mm), so the front alone would count lost mud as a conservation error.
    """
    t, v = read_volume(case_dir)
    meta = read_meta(case_dir)
    p, lay = meta["params"], meta["layout"]
    tf, a = read_probes(case_dir, "front", f"alpha.{p['phase']}", len(lay["front"]["points"]))
    wet = np.nonzero(a[:, -1] > OUTFLOW_ALPHA)[0]
    t_out = float(tf[wet[0]]) if (p["outflow"] and len(wet)) else None
    front = [(ti, vi) for ti, q, pr, vi in rows if q == "front"]
    t_front = next((ti for ti, xf in front if xf >= p["length"] - 1.5 * p["dx"]), None)
    keep = t <= t_out if t_out is not None else np.ones(len(t), bool)
    drift = float(np.max(np.abs(v[keep] / v[0] - 1.0))) if keep.any() else float("nan")
    return {"initial_m2": float(v[0]), "final_m2": float(v[-1]),
            "max_relative_drift_before_outflow": drift, "outflow_starts_s": t_out,
            "front_at_outflow_s": t_front, "within_tolerance": bool(drift <= VOLUME_TOL)}


def summarize(case: Case, out_dir: Path, wall_time_s: float, resumed: bool = False
              ) -> dict[str, Any]:
    """Read the finished run in ``out_dir/case``; write series.csv, final_alpha.npz and
    run.json (also refreshes them from the run folder after a change of the reader)."""
    p = to_params(case)
    out_dir = Path(out_dir)
    case_dir = out_dir / "case"
    try:
        rows = read_rows(case_dir)
        alpha = final_alpha(case_dir)
        air = trapped_air(case_dir)
    except (OSError, ValueError, KeyError, IndexError) as e:
        raise FoamRunError(f"{p.solver} finished but its output in {case_dir} cannot be read "
                           f"({type(e).__name__}: {e})") from None
    write_csv(out_dir / "series.csv", Series.from_rows(rows))
    buf = io.BytesIO()
    np.savez_compressed(buf, **alpha)
    atomic_write_bytes(out_dir / "final_alpha.npz", buf.getvalue())
    meta = read_meta(case_dir)
    doc = {
        "code": "foam", "case": case.name, "case_hash": case.hash(),
        "case_foam_hash": case.hash(PHYSICAL_SECTIONS + ("foam",)),
        "dx": p.dx, "cells": meta["cells"], "ranks": p.ranks,
        "steps": _count_steps(case_dir, p.solver),
        "t_end": p.t_end, "wall_time_s": wall_time_s, "resumed": resumed,
        "openfoam_version": openfoam_version(), "foamlib_version": foamlib.__version__,
        "solver": p.solver, "decomposition": "simple" if p.ranks > 1 else None,
        "parameters": p.as_dict(), "mapping": _mapping(case, p),
        "grid": meta["grid"], "mud_volume": _volume_check(case_dir, rows),
        "bed_air": bed_air(alpha), "trapped_air": air, "case_toml": case.to_toml(),
    }
    write_json(out_dir / "run.json", doc)
    return doc


def run_case(case: Case, out_dir: Path, progress: bool = True, resume: bool = False
             ) -> dict[str, Any]:
    """Run ``case`` with interFoam into ``out_dir`` and write its series and metadata.

    Parameters
    ----------
    case : Case
    out_dir : Path
        ``<runs>/<case>/foam``; the OpenFOAM case itself goes to ``out_dir/case``.
    progress : bool
        Progress line on stderr.
    resume : bool
        Continue an interrupted run from its latest written time (same case; ``t_end`` may
        grow).

    Returns
    -------
    dict
        The content of run.json (includes ``wall_time_s``).
    """
    p = to_params(case)  # every bad input fails here, before anything is written
    check_available()
    out_dir = Path(out_dir)
    marker = outdir.RESUME_MARKERS["foam"]
    found = outdir.find_partial(out_dir, marker) if resume else None
    if found is not None and not _same_run(read_meta(found / "case")["params"], p.as_dict()):
        raise CaseError(f"{found / 'case'} holds a different run: cannot resume it "
                        "(use --force to start over)")
    # written whole in <out_dir>.partial and swapped in at the end (compare.outdir)
    with outdir.writing(out_dir, marker if found is not None else None) as work:
        return _run(case, p, work, progress, found is not None)


def _run(case: Case, p: FlumeParams, out_dir: Path, progress: bool, resume: bool
         ) -> dict[str, Any]:
    case_dir = out_dir / "case"
    t0 = time.monotonic()
    can_resume = resume and (case_dir / "foam_case.json").is_file()
    if can_resume:
        old = read_meta(case_dir)["params"]
        if not _same_run(old, p.as_dict()):
            raise CaseError(f"{case_dir} holds a different run: cannot resume it "
                            "(use --force to start over)")
        if old["t_end"] != p.t_end:
            _extend(case_dir, p)
    else:
        shutil.rmtree(case_dir, ignore_errors=True)
        out_dir.mkdir(parents=True, exist_ok=True)
        write_case(p, case_dir)
    try:
        info = run(case_dir, progress=progress, resume=can_resume)
    except FoamNotFound as e:
        raise CaseError(f"{NOT_FOUND} ({e})") from None
    except FoamError as e:
        raise FoamRunError(f"foam run of {case.name}: {e.reason}",
                           _details(e, out_dir)) from None
    return summarize(case, out_dir, time.monotonic() - t0, info["resumed"])


def _extend(case_dir: Path, p: FlumeParams) -> None:
    """Let a resumed run go on to a later ``t_end``."""
    meta = read_meta(case_dir)
    meta["params"]["t_end"] = p.t_end
    atomic_write_text(case_dir / "foam_case.json", json.dumps(meta, indent=1))
    FoamFile(case_dir / "system" / "controlDict")["endTime"] = p.t_end


def _details(e: FoamError, out_dir: Path) -> str:
    """The log's last lines and where the failed run was left, for the error message."""
    lines = []
    if e.log is not None:
        lines += [f"last lines of {e.log}:"] + [f"  | {ln}" for ln in e.tail.splitlines()]
    lines.append(f"the failed run is left in {out_dir} (--resume continues it from its "
                 "latest written time, --force starts over)")
    return "\n".join(lines)


def _count_steps(case_dir: Path, solver: str) -> int:
    """Solver time steps in its log (all invocations of a resumed run)."""
    log = app_log(case_dir, solver)
    if not log.is_file():
        return 0
    with open(log, errors="replace") as f:
        return sum(1 for line in f if line.startswith("Time = "))
