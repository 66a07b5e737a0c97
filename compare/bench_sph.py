"""One SPH benchmark measurement, run in its own process by ``compare.bench``.

``python -m compare.bench_sph SPEC_JSON`` prints one JSON line. ``SPEC_JSON`` holds ``case``
(a named case), ``overrides`` (dotted case keys), ``threads`` and ``mode``:

- ``"steps"``: the cost of the compiled step loop alone. The scene is built, run untimed to
  the flow time ``warm_t`` (if given) and ``warm_steps`` steps more (numba loads or compiles
  the kernels then; all of it is reported apart as ``warm_s``; ``t_timed`` is the time
  reached), then ``repeats`` blocks of ``steps`` steps are each timed with
  ``time.perf_counter`` (wall) and ``time.process_time`` (CPU of all threads: on a shared
  machine it shows the cost apart from the waiting). Per block: wall and CPU time,
  particle-steps (fluid + ghost) and fluid particle-steps, from the solver's own counters;
  no probe is sampled. ``general: true`` runs the unspecialised step loop
  (``Solver(..., general=True)``: every switch of ``sph.scheme.GENERAL`` on). The result names
  the switches of the loop that ran and ``state_sha256``, a digest of the state after the last
  block (step count, time and the float64 bytes of x, y, u, v, rho and the density-smoothing
  accumulator rho_acc): two runs of the same steps agree in it only if they agree in every
  bit; ``state_out`` (a path) also saves that state (``.npz``) for a max-abs-difference check.
  ``from_state`` (a path written by mode ``"state"``) starts from that pickled solver
  instead of the case's initial state, with ``reorder`` (bool) setting whether its particles
  are put back in column order at the Verlet list's rebuilds (``sph.reorder``).
- ``"state"``: the case run without probes to ``t_state`` and the solver pickled to ``out``
  (the start of ``from_state`` children: a flow under way, its particles in whatever order
  the run left them).
- ``"run"``: a whole case run through ``compare.sph_adapter.run_case`` into ``out`` (series,
  run.json); the wall time is the adapter's (the stepping and probe loop, not setup).

Every result carries ``peak_rss_kb``: this process's peak resident set
(``getrusage(RUSAGE_SELF).ru_maxrss``), so it includes Python, numba and LLVM (about 150-250 MB
before any particle exists).
"""
from __future__ import annotations

import hashlib
import json
import resource
import sys
import time
from pathlib import Path
from typing import Any

from . import cases


def _peak_rss_kb() -> int:
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)  # kB on Linux


def _counters(solver: Any) -> tuple[int, float, float, int]:
    """(steps, particle-steps, fluid particle-steps, implicit-solve iterations) so far."""
    from sph import stepper as st
    return (int(solver.cnt[st.STEPS]), float(solver.acc[st.PSTEPS]),
            float(solver.acc[st.FSTEPS]), int(solver.cnt[st.ITERS]))


def _last_dt(solver: Any) -> float:
    from sph import stepper as st
    return float(solver.acc[st.DT_LOG])


STATE_FIELDS = ("x", "y", "u", "v", "rho", "rho_acc")


def state_digest(solver: Any) -> str:
    """sha256 of the step count, the time and the float64 bytes of ``STATE_FIELDS``."""
    import numpy as np
    h = hashlib.sha256(f"{solver.steps};{solver.t!r}".encode())
    for name in STATE_FIELDS:
        h.update(np.ascontiguousarray(getattr(solver, name), dtype=np.float64).tobytes())
    return h.hexdigest()


def measure_steps(spec: dict[str, Any]) -> dict[str, Any]:
    """Time blocks of the step loop of one scene (see the module docstring)."""
    import numpy as np

    from sph import scheme as sw
    from sph.solver import Solver

    from .sph_adapter import scene_of
    t0 = time.perf_counter()
    case = cases.get(spec["case"], spec.get("overrides", {}))
    if spec.get("from_state"):
        solver = _load_state(Path(spec["from_state"]), int(spec["threads"]),
                             bool(spec.get("reorder")))
        scene = solver.scene
    else:
        scene = scene_of(case)
        solver = Solver(scene, [], threads=int(spec["threads"]),
                        general=bool(spec.get("general")))
    setup = time.perf_counter() - t0
    t_end = scene.t_end
    t0 = time.perf_counter()
    if spec.get("warm_t"):
        solver.advance_to(min(float(spec["warm_t"]), t_end), max_steps=10 ** 9)
    solver.advance_to(t_end, max_steps=int(spec["warm_steps"]))
    warm = time.perf_counter() - t0
    t_timed = solver.t
    blocks = []
    for _ in range(int(spec["repeats"])):
        s0, p0, f0, i0 = _counters(solver)
        t0, c0 = time.perf_counter(), time.process_time()
        solver.advance_to(t_end, max_steps=int(spec["steps"]))
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        s1, p1, f1, i1 = _counters(solver)
        if s1 == s0:
            break  # the run reached its end time
        blocks.append({"wall_s": wall, "cpu_s": cpu, "steps": s1 - s0, "particle_steps": p1 - p0,
                       "fluid_particle_steps": f1 - f0, "solver_iterations": i1 - i0})
    if spec.get("state_out"):
        np.savez(spec["state_out"], **{k: getattr(solver, k) for k in STATE_FIELDS})
    return {"fluid_particles": int(scene.n), "setup_s": setup, "warm_s": warm,
            "dx": case.sph.dx, "h": scene.numerics.h, "t_timed": t_timed, "t_reached": solver.t,
            "dt_last": _last_dt(solver),
            "blocks": blocks, "peak_rss_kb": _peak_rss_kb(), "steps_total": solver.steps,
            "switches": sw.describe(solver.scheme), "state_sha256": state_digest(solver)}


def _load_state(path: Path, threads: int, reorder: bool) -> Any:
    """A solver pickled by ``measure_state``, on ``threads`` threads, its reorder flag set."""
    import pickle

    import numba

    from sph import stepper as st
    with open(path, "rb") as f:
        solver = pickle.load(f)
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    solver.flg[st.REORDER] = int(reorder)
    return solver


def measure_state(spec: dict[str, Any]) -> dict[str, Any]:
    """Run a case without probes to ``t_state`` and pickle the solver to ``out``."""
    import pickle

    from sph.solver import Solver

    from .sph_adapter import scene_of
    case = cases.get(spec["case"], spec.get("overrides", {}))
    solver = Solver(scene_of(case), [], threads=int(spec["threads"]))
    t0 = time.perf_counter()
    solver.advance_to(float(spec["t_state"]), max_steps=10 ** 9)
    wall = time.perf_counter() - t0
    with open(spec["out"], "wb") as f:
        pickle.dump(solver, f)
    return {"t_reached": solver.t, "steps_total": solver.steps, "wall_s": wall,
            "fluid_particles": int(len(solver.x)), "peak_rss_kb": _peak_rss_kb()}


def measure_run(spec: dict[str, Any]) -> dict[str, Any]:
    """A whole run of a case into ``spec["out"]``; returns its run.json plus the peak RSS."""
    from .sph_adapter import run_case
    over = dict(spec.get("overrides", {}))
    over["sph.threads"] = int(spec["threads"])
    case = cases.get(spec["case"], over)
    c0 = time.process_time()
    meta = run_case(case, Path(spec["out"]), progress=False)
    cpu = time.process_time() - c0  # all threads; includes setup and output (small)
    keep = ("dx", "h", "fluid_particles_initial", "ghost_particles_last", "steps", "t_end",
            "wall_time_s", "particle_steps_per_s", "fluid_particle_steps_per_s",
            "binding_limit", "limit_steps", "viscous_scheme", "threads",
            "viscous_solver_iterations", "kernel_load_s")
    out = {k: meta.get(k) for k in keep}
    out["peak_rss_kb"] = _peak_rss_kb()
    out["cpu_s"] = cpu
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    spec = json.loads(argv[0])
    if spec.get("mode") == "run":
        res = measure_run(spec)
    elif spec.get("mode") == "state":
        res = measure_state(spec)
    else:
        res = measure_steps(spec)
    print(json.dumps(res), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
