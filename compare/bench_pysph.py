"""PySPH's ``dam_break_2d`` (WCSPH) and our ``dambreak_water`` side by side, for ``compare bench``.

PySPH runs under its own interpreter (``Plan.pysph_python``, a virtual environment outside the
repo) through ``benchmarks/pysph_dam_break.py``; without it this part is skipped in one line.

Ours runs ``dambreak_water`` on PySPH's tank: the case's physics (water, Newtonian, no density
smoothing) with the flume, column, sound speed and kernel support of the example, so that
particle counts, time steps and neighbour counts match:

- tank 4 m x 4 m, water column 1 m wide and 2 m high against the upstream wall;
- c0 = 10 sqrt(2 g H) = 62.6 m/s, as the example;
- h = 1.3 dx (the example's hdx): our cubic spline and its Wendland quintic both reach 2h =
  2.6 dx.

PySPH counts its four layers of fixed boundary particles in every step; we count our mirror
ghosts. Both costs are given per particle of a step (fluid + boundary/ghost) and per fluid
particle. PySPH's time is its solve loop (``Solver.solve``, output off, after setup and code
generation); ours the run loop of ``run_case`` (run.json ``wall_time_s``, probes every 10 ms).
CPU time (all threads) is given beside: PySPH's of its solve, ours of the whole ``run_case``.
Repeats alternate the two codes so both see the same machine load.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from sph import OPENMP_ENV

from .bench import PYSPH_DRIVER, run_child, say, sph_child, stats, warm_up

G, H_COLUMN = 9.81, 2.0
C0 = 10.0 * math.sqrt(2 * G * H_COLUMN)  # the example's sound speed
HDX = 1.3


def our_overrides(dx: float, tf: float) -> dict[str, Any]:
    """``dambreak_water`` on PySPH's tank (see the module docstring)."""
    return {"flume.length": 4.0, "flume.height": 4.0, "reservoir.length": 1.0,
            "reservoir.depth": H_COLUMN, "sph.sound_speed": C0, "sph.h_factor": HDX,
            "sph.dx": dx, "run.t_end": tf, "run.snapshot_interval": 0.0,
            "run.output_interval": 0.01, "run.pressure_interval": 0.01}


def pysph_available(python: str) -> str | None:
    """None when PySPH imports under ``python``, else the reason in a few words."""
    if not Path(python).exists():
        return f"no PySPH environment at {python}"
    if not PYSPH_DRIVER.exists():
        return f"driver {PYSPH_DRIVER} missing"
    r = run_child([python, "-c", "import json, pysph; print(json.dumps({'v': pysph.__version__}))"],
                  timeout=120)
    return None if r["ok"] else f"PySPH does not import under {python} ({r['error'][:100]})"


def pysph_run(python: str, dx: float, tf: float, threads: int) -> dict[str, Any]:
    """One PySPH run; ``threads`` > 1 uses the OpenMP build."""
    cmd = [python, str(PYSPH_DRIVER), "--dx", repr(dx), "--tf", repr(tf)]
    env = {"OMP_NUM_THREADS": str(threads), **OPENMP_ENV}  # OpenMP waits as ours
    if threads > 1:
        cmd.append("--openmp")
    r = run_child(cmd, env=env, timeout=3600)
    if not r["ok"]:
        return {"ok": False, "error": r["error"]}
    p = r["result"]
    n = p["fluid"] + p["boundary"]
    return {"ok": True, "particles": n, "fluid": p["fluid"], "steps": p["steps"],
            "ns_pp": 1e9 * p["solve_s"] / (p["steps"] * n),
            "ns_fp": 1e9 * p["solve_s"] / (p["steps"] * p["fluid"]),
            "cpu_ns_pp": 1e9 * p.get("solve_cpu_s", math.nan) / (p["steps"] * n),
            "wall_per_sim_s": p["solve_s"] / p["t"], "rss_mb": r["rss_kb"] / 1024}


def ours_run(work: Path, dx: float, tf: float, threads: int, k: int) -> dict[str, Any]:
    """One run of ours on PySPH's tank."""
    spec = {"mode": "run", "case": "dambreak_water", "threads": threads,
            "overrides": our_overrides(dx, tf), "out": str(work / f"ours_{dx:g}_{threads}_{k}")}
    r = sph_child(spec, timeout=3600)
    if not r["ok"]:
        return {"ok": False, "error": r["error"]}
    m = r["result"]
    n_all = m["particle_steps_per_s"] * m["wall_time_s"] / m["steps"]
    return {"ok": True, "particles": n_all, "fluid": m["fluid_particles_initial"],
            "steps": m["steps"], "ns_pp": 1e9 / m["particle_steps_per_s"],
            "ns_fp": 1e9 / m["fluid_particle_steps_per_s"],
            "cpu_ns_pp": 1e9 * m.get("cpu_s", math.nan) / (n_all * m["steps"]),
            "wall_per_sim_s": m["wall_time_s"] / m["t_end"], "rss_mb": r["rss_kb"] / 1024}


def _row(code: str, dx: float, threads: int, runs: list[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in runs if r["ok"]]
    first = ok[0] if ok else {}
    return {"code": code, "dx": dx, "threads": threads, "particles": first.get("particles"),
            "fluid": first.get("fluid"), "steps": first.get("steps"),
            "ns_per_particle_step": stats([r["ns_pp"] for r in ok]),
            "ns_per_fluid_particle_step": stats([r["ns_fp"] for r in ok]),
            "cpu_ns_per_particle_step": stats([r["cpu_ns_pp"] for r in ok
                                               if math.isfinite(r["cpu_ns_pp"])]),
            "wall_per_sim_s": stats([r["wall_per_sim_s"] for r in ok]),
            "errors": [r["error"] for r in runs if not r["ok"]]}


def bench_pysph(plan: Any, work: Path) -> dict[str, Any]:
    """Both codes at each ``plan.pysph_dx`` and thread count, ``plan.repeats`` times each."""
    why = pysph_available(plan.pysph_python)
    if why:
        say(plan, f"PySPH comparison skipped: {why}")
        return {"skipped": f"{why} (build it: see BENCHMARKS.md, part 2)."}
    tf = plan.pysph_tf
    for th in plan.threads:  # PySPH generates and compiles its code on a first run
        r = pysph_run(plan.pysph_python, plan.pysph_dx[0], 0.002, th)
        say(plan, f"PySPH warm-up ({th} thread(s)): {'ok' if r['ok'] else r['error']}")
    warm_up(plan, "dambreak_water", our_overrides(plan.pysph_dx[0], tf))
    rows, ratios = [], []
    for dx in plan.pysph_dx:
        for th in plan.threads:
            theirs, ours = [], []
            for k in range(plan.repeats):
                theirs.append(pysph_run(plan.pysph_python, dx, tf, th))
                ours.append(ours_run(work, dx, tf, th, k))
                say(plan, f"pysph dx={dx:g} {th} thr #{k}: PySPH "
                    f"{theirs[-1].get('ns_pp', float('nan')):.0f} ns/particle-step, ours "
                    f"{ours[-1].get('ns_pp', float('nan')):.0f}"
                    + "".join(f" [{r['error']}]" for r in (theirs[-1], ours[-1]) if not r["ok"]))
            a, b = _row("PySPH WCSPH", dx, th, theirs), _row("ours", dx, th, ours)
            rows += [a, b]

            def ratio(q: str) -> float | None:
                x, y = a[q]["median"], b[q]["median"]
                return x / y if a[q]["n"] and b[q]["n"] else None

            ratios.append({"dx": dx, "threads": th,
                           "per_particle_step": ratio("ns_per_particle_step"),
                           "per_fluid_particle_step": ratio("ns_per_fluid_particle_step"),
                           "per_particle_step_cpu": ratio("cpu_ns_per_particle_step"),
                           "per_sim_s": ratio("wall_per_sim_s")})
    note = (f"Both at dx as given, tf = {tf:g} s, PySPH's tank (4 x 4 m, column 1 x 2 m), "
            f"c0 = {C0:.1f} m/s, support 2h = {2 * HDX:g} dx; PySPH: its example's WCSPH "
            "scheme (PEC integrator, adaptive dt, Wendland quintic, 4 boundary layers), serial "
            "build on 1 thread, OpenMP build with OMP_NUM_THREADS=2 on 2; ours: `dambreak_water` "
            f"physics on that tank (`compare.bench_pysph.our_overrides`). PySPH python: "
            f"`{plan.pysph_python}`; "
            + ", ".join(f"{k}={v}" for k, v in OPENMP_ENV.items())
            + " for both (sph/__init__.py). "
            "CPU time: PySPH's of its solve, ours of the whole run (setup and output "
            "included), so our CPU figure exceeds our wall figure even on one thread.")
    return {"rows": rows, "ratios": ratios, "note": note}
