"""From a flume case to an SPH scene and its probes, and from the run to series + metadata.

Writes ``<out>/series.csv``, ``<out>/run.json``, particle snapshots ``<out>/snapshots/*.vtu``
indexed by ``<out>/snapshots.pvd``, and ``<out>/final.vtu``. A run that blows up (``sph.health``)
writes instead ``checkpoint.pkl``, the last state ``blowup.vtu`` and ``failure.json`` (step,
time, criterion, particle, message) in its work folder, then raises ``RunFailed`` (the CLI's
exit status 3) from the ``SimulationError`` (``__cause__``, with its ``failure``).
"""
from __future__ import annotations

import pickle
import platform
import signal
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numba
import numpy as np

from sph.geometry import Domain, Rect
from sph.probes import FrontProbe, Probe, SectionProbe, WindowProbe
from sph.rheology import Rheology
from sph.scene import Numerics, Scene, block_of_particles, hydrostatic_density
from sph.solver import SimulationError, Solver, run
from sph.vtk import SnapshotWriter, write_vtu

from . import outdir
from .case import PHYSICAL_SECTIONS, Case, CaseError
from .failure import RunFailed
from .series import Series, atomic_write_bytes, write_csv, write_json

FRONT_BAND = 0.02  # m: the front is taken within 2 cm of the bed (DESIGN.md)
OBSTACLE_SECTION = "Xobs"  # the section at the obstacle face, named apart from X1, X2, ...


def rheology_of(case: Case) -> Rheology:
    fl = case.fluid
    if fl.rheology == "newtonian":
        return Rheology.newtonian(fl.viscosity)
    return Rheology(consistency=fl.consistency, index=fl.index, yield_stress=fl.yield_stress,
                    viscosity_max=fl.viscosity_max)


def numerics_of(case: Case) -> Numerics:
    s = case.sph
    return Numerics(dx=s.dx, h_factor=s.h_factor, sound_speed=s.sound_speed,
                    smoothing_interval=s.smoothing_interval, cfl=s.cfl,
                    force_factor=s.force_factor, viscous_factor=s.viscous_factor,
                    alpha=s.alpha, eta_factor=s.eta_factor, viscous_operator=s.viscous_operator,
                    viscous_scheme=s.viscous_scheme, density_diffusion=s.density_diffusion,
                    ghost_velocity=s.ghost_velocity, neighbour_skin=s.neighbour_skin,
                    reorder=s.reorder)


def domain_of(case: Case) -> Domain:
    fl, ob = case.flume, case.obstacle
    obstacles = (Rect(ob.x, ob.x + ob.thickness, ob.height),) if case.has_obstacle else ()
    return Domain(length=fl.length, height=fl.height, upstream_wall=not fl.periodic,
                  downstream_wall=not (fl.outflow or fl.periodic), top_wall=fl.top_wall,
                  periodic=fl.periodic, outflow=fl.outflow, obstacles=obstacles)


def scene_of(case: Case) -> Scene:
    """The reservoir as a lattice at rest with hydrostatic density, gate gone at t = 0."""
    num = numerics_of(case)
    res, fl = case.reservoir, case.fluid
    x, y, area = block_of_particles(0.0, res.length, 0.0, res.depth, num.dx)
    gx, gy = case.gravity_vector
    rho = hydrostatic_density(y, res.depth, gy, fl.density, num.sound_speed)
    zeros = np.zeros_like(x)
    mass = np.full_like(x, fl.density * area)
    return Scene(x=x, y=y, u=zeros, v=zeros.copy(), rho=rho, mass=mass, domain=domain_of(case),
                 rheology=rheology_of(case), density=fl.density, numerics=num,
                 body_force=(gx, gy), t_end=case.run.t_end, name=case.name)


PROBE_KINDS = ("front", "upstream", "sensors", "obstacle")  # what ``--probes`` may name


def probes_of(case: Case, only: tuple[str, ...] | None = None) -> list[Probe]:
    """The case's probes; ``only`` keeps some kinds (``PROBE_KINDS``) and the solver then
    evaluates nothing else (no window probe: no window code in the step loop)."""
    run_, ob = case.run, case.obstacle
    kinds = set(PROBE_KINDS if only is None else only)
    unknown = kinds - set(PROBE_KINDS)
    if unknown:
        raise CaseError(f"unknown probe kind {sorted(unknown)[0]!r}; known: "
                        + ", ".join(PROBE_KINDS))
    solids = ((ob.x, ob.x + ob.thickness),) if case.has_obstacle else ()
    probes: list[Probe] = []
    if "front" in kinds:
        probes.append(FrontProbe("bed", run_.output_interval, band=FRONT_BAND, solids=solids))
    if "upstream" in kinds:
        probes.append(SectionProbe("upstream", run_.output_interval, x=0.0, depth_only=True))
    for i, xs in enumerate(case.sensors.x if "sensors" in kinds else ()):
        probes.append(SectionProbe(f"X{i + 1}", run_.output_interval, x=xs,
                                   band_width=case.sensors.band_width))
    if ob.enabled and "obstacle" in kinds:
        probes.append(WindowProbe("obstacle", run_.pressure_interval, x_face=ob.x,
                                  width=ob.window_width, height=case.window_height))
        # The section at X_obs, as on the VOF side: in a reference flow (h0) its velocity at
        # peak discharge gives P_th = rho U^2. With an obstacle it sits on the face, where
        # the mirrored ghosts make the discharge vanish; only the h0 run's is used.
        probes.append(SectionProbe(OBSTACLE_SECTION, run_.output_interval, x=ob.x,
                                   band_width=case.sensors.band_width))
    return probes


def _checkpoint_path(out: Path) -> Path:
    return out / outdir.RESUME_MARKERS["sph"]


def _load_checkpoint(out: Path, case: Case) -> tuple[Solver, list]:
    path = _checkpoint_path(out)
    if not path.exists():
        raise CaseError(f"nothing to resume in {out}: no checkpoint.pkl")
    with open(path, "rb") as f:  # our own file, written by _save_checkpoint
        saved = pickle.load(f)
    if saved.get("case_hash") != case.hash(PHYSICAL_SECTIONS + ("sph",)):
        raise CaseError(f"the checkpoint in {out} was made with another case definition")
    return saved["solver"], saved["snapshots"]


def _save_checkpoint(out: Path, case: Case, solver: Solver, writer: SnapshotWriter | None) -> None:
    atomic_write_bytes(_checkpoint_path(out), pickle.dumps(
        {"case_hash": case.hash(PHYSICAL_SECTIONS + ("sph",)), "solver": solver,
         "snapshots": writer.entries if writer else []}))


FAILURE_FILES = ("failure.json", "blowup.vtu")


def _save_failure(out: Path, case: Case, solver: Solver, writer: SnapshotWriter | None,
                  err: SimulationError) -> None:
    """Checkpoint, last state and ``failure.json`` of a run that blew up, for inspection."""
    _save_checkpoint(out, case, solver, writer)
    num, rho0 = solver.scene.numerics, solver.scene.density
    p = num.background_pressure + num.sound_speed ** 2 * (solver.rho - rho0)
    write_vtu(out / "blowup.vtu", solver.x, solver.y, solver.u, solver.v, solver.rho, p,
              solver.mu, solver.ids)
    if writer:
        writer.close()
    failure = getattr(err, "failure", None)
    doc = failure.as_dict() if failure is not None else {
        "step": solver.steps, "t": solver.t, "criterion": "other", "message": str(err)}
    write_json(out / "failure.json", {**doc, "case": case.name, "case_hash": case.hash()})


@contextmanager
def _sigterm_as_interrupt():
    """SIGTERM interrupts like Ctrl-C, so the run checkpoints before it exits."""
    def handler(signum, frame):
        raise KeyboardInterrupt
    try:
        old = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def run_case(case: Case, out: Path, progress: bool = True, resume: bool = False,
             probes: tuple[str, ...] | None = None) -> dict[str, Any]:
    """Run the SPH side of a case into ``out``; returns the run metadata (also run.json).

    The run is written in ``<out>.partial`` and swapped in whole at the end, under a lock
    (:mod:`compare.outdir`): ``out`` holds the old complete result or the new one. A
    checkpoint (``checkpoint.pkl``) is written there every minute of wall time and when the
    run is interrupted (Ctrl-C, SIGTERM); ``resume=True`` continues from it. ``probes``
    keeps only those probe kinds (``PROBE_KINDS``).
    """
    out = Path(out)
    probes_of(case, probes)  # a bad probe kind is refused before anything is written
    if resume and outdir.find_partial(out, outdir.RESUME_MARKERS["sph"]) is None:
        raise CaseError(f"nothing to resume in {out}: no checkpoint.pkl")
    with outdir.writing(out, outdir.RESUME_MARKERS["sph"] if resume else None) as work:
        return _run(case, work, progress, resume, probes)


def _run(case: Case, out: Path, progress: bool, resume: bool,
         kinds: tuple[str, ...] | None = None) -> dict[str, Any]:
    solver, entries = _load_checkpoint(out, case) if resume else (None, [])
    scene = solver.scene if solver else scene_of(case)
    probes = solver.probes if solver else probes_of(case, kinds)
    out.mkdir(parents=True, exist_ok=True)
    writer = SnapshotWriter(out) if case.run.snapshot_interval > 0 else None
    if writer:
        writer.entries = list(entries)

    def snap(solver: Solver, state) -> None:
        writer.write(solver.t, solver.x, solver.y, solver.u, solver.v, solver.rho,
                     state.p[: state.nf], solver.mu, solver.ids)

    t0 = time.time()
    solver = solver or Solver(scene, probes, case.sph.threads)
    with _sigterm_as_interrupt():
        try:
            res = run(scene, probes, threads=case.sph.threads, progress=progress,
                      snapshot=snap if writer else None,
                      snapshot_interval=case.run.snapshot_interval, solver=solver,
                      checkpoint=lambda s: _save_checkpoint(out, case, s, writer))
        except SimulationError as e:
            if progress:
                print(file=sys.stderr)  # end the progress line
            _save_failure(out, case, solver, writer, e)
            raise RunFailed(f"sph: {e}", f"checkpoint.pkl, blowup.vtu (the last state) and "
                            f"failure.json in {out}") from e
    write_vtu(out / "final.vtu", res.x, res.y, res.u, res.v, res.rho, res.p, res.mu, res.ids)
    if writer:
        writer.close()
    write_csv(out / "series.csv", Series.from_rows(res.rows))
    binding = max(res.limit_steps, key=res.limit_steps.get)
    meta = {
        "code": "sph",
        "case": case.name,
        "case_hash": case.hash(),
        "case_toml": case.to_toml(),
        "dx": case.sph.dx,
        "h": scene.numerics.h,
        "fluid_particles_initial": scene.n,
        "fluid_particles_final": int(len(res.x)),
        "ghost_particles_last": res.ghosts_last,
        "steps": res.steps,
        "t_end": res.t,
        "wall_time_s": res.wall_time,
        "started": t0,
        "particle_steps_per_s": res.particle_steps / res.wall_time if res.wall_time else 0.0,
        "fluid_particle_steps_per_s": (res.fluid_particle_steps / res.wall_time
                                       if res.wall_time else 0.0),
        "binding_limit": binding,
        "viscous_scheme": scene.viscous_scheme,
        "viscous_scheme_asked": case.sph.viscous_scheme,
        **res.extra,
        "limit_steps": res.limit_steps,
        "dt_min": res.dt_min,
        "dt_max": res.dt_max,
        "mass_initial": res.mass_initial,
        "mass_out": res.mass_out,
        "mass_final": float(scene.mass[0] * len(res.x)),
        "particle_area": float(scene.mass[0] / case.fluid.density),
        "clamped": res.clamped,
        "threads": numba.get_num_threads(),
        "versions": {"python": platform.python_version(), "numpy": np.__version__,
                     "numba": numba.__version__},
    }
    write_json(out / "run.json", meta)
    _checkpoint_path(out).unlink(missing_ok=True)
    for name in FAILURE_FILES:  # of an earlier attempt that blew up
        (out / name).unlink(missing_ok=True)
    return meta
