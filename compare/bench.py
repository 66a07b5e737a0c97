"""``compare bench``: SPH throughput, PySPH side by side, time to solution, run time vs error.

Every measurement runs in its own child process (``python -m compare.bench_sph`` for ours,
``benchmarks/pysph_dam_break.py`` under PySPH's own interpreter), one after the other, so that
peak memory is the child's own and no two measurements share the two cores. Numba kernels are
loaded from a warm cache: a warm-up child of each scheme runs first, and each child takes a few
untimed steps before its timed blocks (``compare.bench_sph``). The results go to
``BENCHMARKS.md`` in ``--out`` and ``benchmarks/benchmarks.csv`` (tidy: one row per measured
quantity) beside a log-log plot of run time against error (``benchmarks/bench_error.png``).

Parts (``--parts``): ``cost`` (ns per particle-step of ``slope20_h5``, 1 and 2 threads,
explicit and implicit viscosity, peak RSS), ``pysph`` (PySPH's ``dam_break_2d`` WCSPH against
our ``dambreak_water`` on PySPH's tank), ``solution`` (``slope20_h5`` for 10 s at dx = 6 mm,
``slope20_h0`` at 6, 8 and 10 mm, against VOF's stored times; not in ``--quick``; see
``compare.bench_solution``), ``error`` (run time against error, ``compare.bench_error``) and
``specialise`` (the step loop specialised to the scene's switches against the general one,
1 thread, with a bit-for-bit check of the results, ``compare.bench_specialise``) and ``order``
(the step on a flow under way with its particles in column order against the scene's order,
2 threads, ``compare.bench_order``).
"""
from __future__ import annotations

import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

RESERVOIR_AREA = 0.45 * 0.3  # m^2, slope20_h5: N ~ RESERVOIR_AREA / dx^2
SIZES = (2500, 10000, 40000, 160000)
SCHEMES = ("explicit", "implicit")
THREADS = (1, 2)
PARTS = ("cost", "pysph", "solution", "error", "specialise", "order")
MAX_BLOCK_STEPS = 250  # a timed block is at most this many steps (tiny scenes)
# The cost part times the implicit scheme at every size from the same flow time, past CG's
# start-up: from rest its first steps have no earlier corrections to start from (at 160k
# particles 9.4 iterations a step over steps 2-27, 3.4-4.0 from t = 3 ms on, 2.3 at 20 ms),
# and the biggest scene's few timed steps would otherwise all fall in it. The explicit step
# has no iterative part; its limit dt <= 0.125 rho h^2 / mu would make reaching t = 4 ms cost
# 13,000 steps at 160k, so it is timed from rest.
COST_T = 0.004
PYSPH_PYTHON = os.environ.get("COMPARE_PYSPH_PYTHON", "/work/venvs/pysph/bin/python")
PYSPH_DRIVER = Path(__file__).resolve().parents[1] / "benchmarks" / "pysph_dam_break.py"
# (case, dx): dambreak_water at a / 38 (38 x 76 = 2,888 fluid particles), slope20_h5 coarse
SPECIALISE_CASES = (("dambreak_water", 0.0015), ("slope20_h5", 0.01))
# part 3, (case, spacings): the default case at its own spacing, and the case whose front
# agrees with VOF's (slope20_h5's lags interFoam's, docs/front_lag.md) at three, for issue 5's
# one-fifth target, an agreement at a cost
SOLUTION_CASES = (("slope20_h5", (0.006,)), ("slope20_h0", (0.006, 0.008, 0.01)))
ORDER_CASE = ("slope20_h5", 0.006)  # the order part: the default case at its own spacing


@dataclass
class Plan:
    """What one ``compare bench`` invocation measures (``--quick`` shrinks it)."""

    quick: bool = False
    sizes: tuple[int, ...] = SIZES
    threads: tuple[int, ...] = THREADS
    schemes: tuple[str, ...] = SCHEMES
    parts: tuple[str, ...] = PARTS
    repeats: int = 5
    pset: float = 1.0e6            # particle-steps per timed block (sets steps per block)
    cost_t: float = COST_T         # s, flow time the cost part's implicit children reach untimed
    cost_runs: int = 3             # child processes per configuration of the cost part
    pysph_python: str = PYSPH_PYTHON
    pysph_dx: tuple[float, ...] = (0.03, 0.02)
    pysph_tf: float = 0.5
    error_t_end: float = 1.0       # s, slope20_h5 run time vs error
    vof_runs: tuple[Path, ...] = ()
    specialise_cases: tuple[tuple[str, float], ...] = SPECIALISE_CASES
    specialise_pset: float = 1.0e6  # particle-steps per timed block of the specialise part
    specialise_blocks: int = 3      # timed blocks per child of the specialise part
    solution_cases: tuple[tuple[str, tuple[float, ...]], ...] = SOLUTION_CASES
    order_case: tuple[str, float] = ORDER_CASE
    order_t: float = 4.0           # s, the flow's state the order part times from
    order_steps: int = 1000        # steps per timed block of the order part
    order_blocks: int = 3
    log: list[str] = field(default_factory=list)

    @classmethod
    def make(cls, quick: bool, **kw: Any) -> "Plan":
        base = cls(quick=quick)
        if quick:
            base.repeats, base.pset, base.pysph_dx, base.pysph_tf = 3, 4.0e5, (0.03,), 0.2
            base.error_t_end = 0.5
            base.specialise_pset, base.specialise_blocks = 1.5e5, 2
            base.order_blocks = 2
            base.parts = tuple(p for p in PARTS if p != "solution")
        for k, v in kw.items():
            if v is not None:
                setattr(base, k, v)
        return base


def say(plan: Plan, line: str) -> None:
    """Progress on stderr, kept for the notes of BENCHMARKS.md."""
    plan.log.append(line)
    print(f"bench: {line}", file=sys.stderr, flush=True)


def run_child(cmd: list[str], env: dict[str, str] | None = None, timeout: float = 7200.0
              ) -> dict[str, Any]:
    """Run ``cmd``, wait for it with ``os.wait4`` (its own rusage: peak RSS of that child
    alone) and parse the last line of its stdout as JSON.

    Returns ``{"ok", "result", "rss_kb", "wall_s", "error"}``.
    """
    full_env = dict(os.environ)
    full_env.update(env or {})
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, env=full_env)
        timer = threading.Timer(timeout, proc.kill)
        timer.start()
        try:
            _, status, usage = os.wait4(proc.pid, 0)
        except BaseException:  # Ctrl-C or SIGTERM (see cmd_bench): no orphan keeps running
            proc.kill()
            proc.wait()
            raise
        finally:
            timer.cancel()
        proc.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - t0
        out.seek(0)
        err.seek(0)
        text, etext = out.read().decode(errors="replace"), err.read().decode(errors="replace")
    lines = [ln for ln in text.splitlines() if ln.strip().startswith("{")]
    result, error = None, ""
    if proc.returncode == 0 and lines:
        try:
            result = json.loads(lines[-1])
        except json.JSONDecodeError as e:
            error = f"unreadable output: {e}"
    else:
        tail = " | ".join(etext.strip().splitlines()[-2:])
        error = f"exit {proc.returncode}: {tail}"
    return {"ok": result is not None, "result": result, "rss_kb": int(usage.ru_maxrss),
            "wall_s": wall, "error": error}


def sph_child(spec: dict[str, Any], timeout: float = 7200.0) -> dict[str, Any]:
    """One ``compare.bench_sph`` measurement in a fresh interpreter."""
    return run_child([sys.executable, "-m", "compare.bench_sph", json.dumps(spec)],
                     timeout=timeout)


def stats(values: list[float]) -> dict[str, float]:
    """Median, min, max and count of a list (NaN-free)."""
    if not values:
        return {"median": float("nan"), "min": float("nan"), "max": float("nan"), "n": 0}
    return {"median": statistics.median(values), "min": min(values), "max": max(values),
            "n": len(values)}


def dx_for(n_fluid: int) -> float:
    """Particle spacing giving about ``n_fluid`` particles in the slope20_h5 reservoir."""
    return (RESERVOIR_AREA / n_fluid) ** 0.5


def warm_up(plan: Plan, case: str, overrides: dict[str, Any],
            run_in: Path | None = None) -> None:
    """A short child run so that the kernels of this set of switches sit in numba's cache:
    a few steps, or with ``run_in`` a whole run of the case (pass a short ``run.t_end``) into
    that folder, which also compiles the variant its probes make."""
    spec = ({"mode": "run", "case": case, "overrides": overrides, "threads": 1,
             "out": str(run_in)} if run_in is not None else
            {"case": case, "overrides": overrides, "threads": 1, "warm_steps": 2, "steps": 1,
             "repeats": 1})
    r = sph_child(spec)
    say(plan, f"warm-up {case} {overrides}: {r['wall_s']:.1f} s"
        + ("" if r["ok"] else f" FAILED {r['error']}"))


def block_rates(blocks: list[dict[str, Any]]) -> dict[str, list[float]]:
    """ns per particle-step (all, fluid), particles and solver iterations per step of each block."""
    return {
        "ns_per_particle_step": [1e9 * b["wall_s"] / b["particle_steps"] for b in blocks],
        "ns_per_fluid_particle_step": [1e9 * b["wall_s"] / b["fluid_particle_steps"]
                                       for b in blocks],
        "cpu_ns_per_particle_step": [1e9 * b["cpu_s"] / b["particle_steps"] for b in blocks
                                     if "cpu_s" in b],
        "particles_per_step": [b["particle_steps"] / b["steps"] for b in blocks],
        "solver_iterations_per_step": [b["solver_iterations"] / b["steps"] for b in blocks],
        "steps_per_block": [float(b["steps"]) for b in blocks],
    }


def child_cost(res: dict[str, Any]) -> dict[str, float]:
    """Median over a child's blocks of wall and CPU ns per particle-step and particles/step."""
    rates = block_rates(res["blocks"])
    return {"wall": stats(rates["ns_per_particle_step"])["median"],
            "cpu": stats(rates["cpu_ns_per_particle_step"])["median"],
            "particles": stats(rates["particles_per_step"])["median"]}


def alternated_pairs(plan: Plan, label: str, sides: tuple[str, str],
                     spec_of: Callable[[str, int], dict[str, Any]],
                     on_result: Callable[[str, dict[str, Any]], None] | None = None
                     ) -> tuple[dict[str, list[dict[str, float]]], list[dict[str, float]],
                                list[str]]:
    """``plan.repeats`` pairs of children, the two sides alternated (a b, b a, a b, ...) so
    that a drift of the host's speed falls on both: child ``spec_of(side, i)`` of pair i;
    ``on_result(side, result)`` sees each child that timed a block. Returns each side's child
    costs (``child_cost``), the same-pair ratios a / b (wall, CPU) and the failures (the
    alternated parts, ``bench_specialise`` and ``bench_order``)."""
    costs: dict[str, list[dict[str, float]]] = {side: [] for side in sides}
    pairs: list[dict[str, float]] = []
    errors: list[str] = []
    a, b = sides
    for i in range(plan.repeats):
        this: dict[str, dict[str, float]] = {}
        for side in sides if i % 2 == 0 else sides[::-1]:
            r = sph_child(spec_of(side, i))
            if not r["ok"] or not r["result"]["blocks"]:
                errors.append(f"{side} child {i + 1}: {r['error'] or 'no timed block'}")
                say(plan, f"{label} {side} FAILED: {errors[-1]}")
                continue
            this[side] = child_cost(r["result"])
            costs[side].append(this[side])
            if on_result is not None:
                on_result(side, r["result"])
        if len(this) == 2:
            pairs.append({q: this[a][q] / this[b][q] for q in ("wall", "cpu")})
            say(plan, f"{label} pair {i + 1}: {a}/{b} wall {pairs[-1]['wall']:.3f}, "
                f"CPU {pairs[-1]['cpu']:.3f}")
    return costs, pairs, errors


def summarise_pairs(row: dict[str, Any], costs: dict[str, list[dict[str, float]]],
                    pairs: list[dict[str, float]], errors: list[str]) -> None:
    """Fill ``row`` with each side's cost statistics (``<side>_wall``, ``_cpu``,
    ``_particles``), the pairs' same-run ratios (``ratio_wall``, ``ratio_cpu``), the failures
    and the load average after (the alternated parts, ``bench_specialise`` and ``bench_order``)."""
    row["load_after"] = os.getloadavg()
    row["errors"] = errors
    for side, cs in costs.items():
        for q in ("wall", "cpu", "particles"):
            row[f"{side}_{q}"] = stats([c[q] for c in cs])
    row["ratio_wall"] = stats([p["wall"] for p in pairs])
    row["ratio_cpu"] = stats([p["cpu"] for p in pairs])


def cost_spec(plan: Plan, n: int, scheme: str, threads: int) -> dict[str, Any]:
    """The ``compare.bench_sph`` spec of one cost child: slope20_h5 at about ``n`` fluid
    particles, blocks of about ``plan.pset`` particle-steps."""
    steps = min(MAX_BLOCK_STEPS, max(3, round(plan.pset / (1.1 * n))))
    return {"case": "slope20_h5", "threads": threads, "repeats": plan.repeats,
            "overrides": {"sph.dx": dx_for(n), "sph.viscous_scheme": scheme,
                          "sph.threads": threads},
            "warm_t": plan.cost_t if scheme == "implicit" else 0.0,
            "warm_steps": max(2, steps // 4), "steps": steps}


def cost_row(n: int, scheme: str, threads: int, spec: dict[str, Any],
             children: list[dict[str, Any]]) -> dict[str, Any]:
    """One configuration's row from its children (``sph_child`` results): each rate of
    ``block_rates`` as the statistics, over the children that ran, of each child's median
    over its blocks; the largest peak RSS; the failures."""
    done = [c["result"] for c in children if c["ok"]]
    errors = [c["error"] for c in children if not c["ok"]]
    row = {"n_target": n, "scheme": scheme, "threads": threads, "dx": spec["overrides"]["sph.dx"],
           "ok": bool(done), "error": "; ".join(errors), "children": len(done),
           "failed_children": len(errors),
           "rss_mb": max((c["rss_kb"] for c in children if c["ok"]), default=0) / 1024}
    if done:
        medians: dict[str, list[float]] = {}
        for res in done:
            for k, v in block_rates(res["blocks"]).items():
                if v:
                    medians.setdefault(k, []).append(statistics.median(v))
        row.update({"fluid_particles": done[0]["fluid_particles"],
                    "warm_s": statistics.median(r["warm_s"] for r in done),
                    "dt": done[0]["dt_last"],
                    "t_timed": statistics.median(r["t_timed"] for r in done),
                    "blocks_per_child": len(done[0]["blocks"]),
                    **{k: stats(v) for k, v in medians.items()}})
    return row


def bench_cost(plan: Plan) -> list[dict[str, Any]]:
    """SPH cost per particle-step of slope20_h5 at each size, thread count and scheme.

    Each configuration runs in ``plan.cost_runs`` child processes, in rounds over all the
    configurations (round 1 of every one, then round 2, ...), so that a change of the host's
    speed during the part falls on every configuration rather than on one."""
    for scheme in plan.schemes:
        warm_up(plan, "slope20_h5", {"sph.dx": dx_for(min(plan.sizes)),
                                     "sph.viscous_scheme": scheme})
    configs = [(n, scheme, th) for n in plan.sizes for scheme in plan.schemes
               for th in plan.threads]
    specs = {c: cost_spec(plan, *c) for c in configs}
    children: dict[tuple[int, str, int], list[dict[str, Any]]] = {c: [] for c in configs}
    for k in range(plan.cost_runs):
        for n, scheme, th in configs:
            r = sph_child(specs[n, scheme, th])
            children[n, scheme, th].append(r)
            if r["ok"]:
                res = r["result"]
                ns = stats(block_rates(res["blocks"])["ns_per_particle_step"])["median"]
                say(plan, f"cost run {k + 1}/{plan.cost_runs} N={res['fluid_particles']} "
                    f"{scheme} {th} thr: {ns:.0f} ns/particle-step, {r['rss_kb'] / 1024:.0f} MB")
            else:
                say(plan, f"cost run {k + 1}/{plan.cost_runs} N~{n} {scheme} {th} thr "
                    f"FAILED: {r['error']}")
    return [cost_row(n, scheme, th, specs[n, scheme, th], children[n, scheme, th])
            for n, scheme, th in configs]


def run_bench(plan: Plan, out: Path) -> dict[str, Any]:
    """Run the parts of ``plan`` and write BENCHMARKS.md, benchmarks.csv and the plot."""
    from . import (bench_error, bench_order, bench_pysph, bench_report, bench_solution,
                   bench_specialise)
    started = time.time()
    load_before = os.getloadavg()
    results: dict[str, Any] = {"plan": plan, "started": started, "load_before": load_before}
    with tempfile.TemporaryDirectory(prefix="bench-") as tmp:
        work = Path(tmp)
        if "cost" in plan.parts:
            results["cost"] = bench_cost(plan)
        if "solution" in plan.parts or "error" in plan.parts:
            results["solution"] = bench_solution.bench_solution(plan, work)
        if "error" in plan.parts:
            reruns = results["solution"].get("slope20_h5", {}).get("vof_reruns", [])
            results["error"] = bench_error.bench_error(plan, work, reruns)
        if "pysph" in plan.parts:
            results["pysph"] = bench_pysph.bench_pysph(plan, work)
        if "specialise" in plan.parts:
            results["specialise"] = bench_specialise.bench_specialise(plan, work)
        if "order" in plan.parts:
            results["order"] = bench_order.bench_order(plan, work)
    results["load_after"] = os.getloadavg()
    results["wall_s"] = time.time() - started
    return bench_report.write(results, out)


def _ints(text: str | None, what: str) -> tuple[int, ...] | None:
    from .cli import UsageError
    if text is None:
        return None
    try:
        vals = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise UsageError(f"--{what} expects comma-separated integers, got {text!r}") from None
    if not vals or min(vals) < 1:
        raise UsageError(f"--{what} expects positive integers, got {text!r}")
    return vals


def default_out() -> Path:
    """The repo root when run from a checkout (pyproject.toml beside ``compare/``), else '.'."""
    root = Path(__file__).resolve().parents[1]
    return root if (root / "pyproject.toml").is_file() else Path(".")


def _sigterm(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt  # so run_child ends the measurement it waits for


def cmd_bench(args: Any) -> int:
    """``compare bench``: validate the options (exit 2 on a bad one), run, write."""
    from .cli import UsageError, _check_writable
    parts = None
    if args.parts is not None:
        parts = tuple(p.strip() for p in args.parts.split(",") if p.strip())
        bad = [p for p in parts if p not in PARTS]
        if bad or not parts:
            raise UsageError(f"--parts expects some of {','.join(PARTS)}, got {args.parts!r}")
    threads = _ints(args.threads, "threads")
    if threads and max(threads) > (os.cpu_count() or 1):
        raise UsageError(f"--threads: this machine has {os.cpu_count()} cores")
    for flag in ("repeats", "cost_runs"):
        if getattr(args, flag) is not None and getattr(args, flag) < 1:
            raise UsageError(f"--{flag.replace('_', '-')} must be at least 1")
    for d in args.vof_run:
        if not ((d / "run.json").is_file() and (d / "series.csv").is_file()):
            raise UsageError(f"--vof-run {d}: not a run folder (run.json, series.csv)")
    out = args.out if args.out is not None else default_out()
    _check_writable(out)
    plan = Plan.make(args.quick, sizes=_ints(args.sizes, "sizes"), threads=threads,
                     parts=parts, repeats=args.repeats,
                     cost_runs=args.cost_runs,
                     vof_runs=tuple(args.vof_run) or None,
                     pysph_python=args.pysph_python)
    old = signal.signal(signal.SIGTERM, _sigterm)
    try:
        written = run_bench(plan, out)
    finally:
        signal.signal(signal.SIGTERM, old)
    print(f"bench: {written['markdown']}, {written['csv']}", file=sys.stderr)
    return 0
