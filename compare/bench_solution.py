"""The ``solution`` part of ``compare bench``: time to solution of the flume, against VOF's.

For each case of ``Plan.solution_cases`` (``slope20_h5``, the default case, at dx = 6 mm;
``slope20_h0``, whose front agrees with interFoam's, at 6, 8 and 10 mm), SPH runs the case for
10 s at each spacing (implicit viscosity, all threads, a short run of the case first so that
its kernels come from numba's cache) and is compared with the stored VOF baseline
(``compare.bench_error``: front relative L2, depth RMS at X1-X3, filtered peak window pressure
and force). VOF is not run here: its wall times are those recorded with the baseline and with
its stored reruns on other rank counts (``compare/baselines/<case>/foam_np<N>/``, each saying
when and on which CPU it ran). The report gives SPH's wall time over each of them and the
verdict on issue 5's target, SPH's front within 5 % of VOF's in at most a fifth of VOF's wall
time: an agreement at a cost, so the cheapest spacing that reaches the agreement is the one
judged (and each spacing's figures are shown).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from . import bench
from .bench_error import slope_errors, vof_baseline_meta, vof_rank_runs
from .bench_report import _f

# issue 5: SPH's front within 5 % of VOF's, in at most a fifth of VOF's wall time
FRONT_TARGET, TIME_TARGET = 0.05, 0.2


def bench_solution(plan: bench.Plan, work: Path) -> dict[str, dict[str, Any]]:
    """Time to solution of each case of ``plan.solution_cases`` at its spacings
    (``case_solution``), by case."""
    return {case: case_solution(plan, work, case, dxs) for case, dxs in plan.solution_cases}


def case_solution(plan: bench.Plan, work: Path, case: str, dxs: tuple[float, ...]
                  ) -> dict[str, Any]:
    """``case`` for 10 s at each spacing of ``dxs`` (implicit viscosity, all threads) and each
    run's errors against the VOF baseline (``sph``: a row per spacing, or None when the part
    is not run); the baseline's recorded wall time and those of its stored reruns on other
    rank counts."""
    out: dict[str, Any] = {"vof": vof_baseline_meta(case), "vof_reruns": vof_rank_runs(case),
                           "sph": None}
    if "solution" not in plan.parts:
        return out
    out["sph"] = []
    for k, dx in enumerate(dxs):
        over = {"sph.dx": dx, "sph.viscous_scheme": "implicit", "run.snapshot_interval": 0.0}
        label = f"{case}_{1e3 * dx:g}mm"
        if k == 0:  # the compiled variants depend on the switches, not on dx: one warm-up
            # a short run of the case itself: its probes make a variant the step-only
            # warm-up lacks
            bench.warm_up(plan, case, {**over, "run.t_end": 0.01}, run_in=work / f"warm_{case}")
        spec = {"mode": "run", "case": case, "threads": max(plan.threads), "overrides": over,
                "out": str(work / f"solution_{label}")}
        r = bench.sph_child(spec, timeout=4 * 3600)
        if r["ok"]:
            row = {**r["result"], "dx": dx, "rss_mb": r["rss_kb"] / 1024,
                   "errors": slope_errors(work / f"solution_{label}", case)}
            bench.say(plan, f"solution {case} dx={dx:g} 10 s: {row['wall_time_s']:.0f} s, "
                      f"front L2 {_f(row['errors'].get('front_l2'))}")
        else:
            row = {"dx": dx, "error": r["error"]}
            bench.say(plan, f"solution {case} dx={dx:g} FAILED: {r['error']}")
        out["sph"].append(row)
    return out


def solution_section(res: dict[str, dict[str, Any]] | None) -> list[str]:
    """Markdown of part 3: one subsection per case (``bench_solution``'s results)."""
    out = ["## 3. Time to solution, 10 s, against VOF's", ""]
    if res is None:
        return out + ["Not run.", ""]
    for case, r in res.items():
        out += [f"### `{case}`", ""] + case_solution_lines(case, r) + [""]
    return out


def case_solution_lines(case: str, res: dict[str, Any]) -> list[str]:
    """Part 3's lines for one case: SPH's runs, the VOF baseline and its reruns, the ratios
    and the verdict on issue 5's one-fifth target."""
    out = []
    runs = res.get("sph")
    if runs is None:
        out.append("- SPH (10 s): not run in `--quick` (run `compare bench` without it, or "
                   "`--parts solution`).")
    for sph in runs or []:
        mm = f"dx = {1e3 * sph['dx']:g} mm"
        if "error" in sph:
            out.append(f"- SPH, {mm}: failed: {sph['error']}")
            continue
        err = ", ".join(f"{k} {_f(v)}" for k, v in sph.get("errors", {}).items())
        load = sph.get("kernel_load_s")
        load = "" if load is None else (f" (stepping and probes; loading or compiling the "
                                        f"kernels took {load:.1f} s more)")
        out.append(f"- SPH, {mm}, implicit viscosity, {sph['threads']} threads: "
                   f"{sph['wall_time_s']:.0f} s wall{load}, {sph['steps']} steps, binding limit "
                   f"{sph['binding_limit']}, peak RSS {sph['rss_mb']:.0f} MB; against the VOF "
                   f"reference: {err}.")
    v = res["vof"]
    out.append(f"- VOF (stored baseline, dx = {1e3 * v['dx']:g} mm, {v['cells']} cells, "
               f"{v['ranks']} ranks): {v['wall_time_s']:.0f} s wall ({v['wall_time_s'] / 60:.1f} "
               f"min) for {v['t_end']:g} s, {v['steps']} steps, read from "
               f"`compare/baselines/{case}/foam/run.json` (not rerun here).")
    reruns = res.get("vof_reruns") or []
    for r in reruns:
        err = ", ".join(f"{k} {_f(e)}" for k, e in r["errors"].items())
        info = r.get("rerun") or {}
        when, cpu = info.get("stored_utc", "")[:10], info.get("cpu", "")
        out.append(f"- VOF rerun of the same case, {r['ranks']} rank(s): {r['wall_time_s']:.0f} s "
                   f"wall ({r['wall_time_s'] / 60:.1f} min), {r['steps']} steps (stored "
                   f"{when} from a run on {cpu or 'an unrecorded CPU'}, `{r['source']}`, not "
                   f"rerun here); its observables against the baseline: {err}.")
    by = {r["ranks"]: r["wall_time_s"] for r in reruns}
    if 1 in by and len(by) > 1:  # each rerun says where it ran (listed above)
        out.append("- VOF speed-up over the serial rerun: " + ", ".join(
            f"{n} ranks {by[1] / w:.2f}" for n, w in sorted(by.items()) if n != 1) + ".")
    done = [r for r in runs or [] if "error" not in r]
    if done:
        walls = [("the baseline", v["wall_time_s"], v["ranks"])] + [
            ("its rerun", r["wall_time_s"], r["ranks"]) for r in reruns]
        for sph in done:
            out.append(f"- SPH at {1e3 * sph['dx']:g} mm, wall time over VOF's (issue 5: at most "
                       f"{TIME_TARGET:g}): " + ", ".join(
                           f"{sph['wall_time_s'] / w:.3f} ({what}, {n} rank(s))"
                           for what, w, n in walls) + ".")
        out.append(one_fifth_verdict(done, walls))
    if not any(r["ranks"] == 1 for r in reruns):
        out.append("- Serial VOF: not stored (`python -m compare.foam_baselines --rerun --np 1 "
                   f"--runs DIR {case}`, about an hour).")
    return out


def one_fifth_verdict(runs: list[dict[str, Any]], walls: list[tuple[str, float, int]]) -> str:
    """Issue 5's target on one case: SPH's front (relative L2 against the VOF baseline) within
    ``FRONT_TARGET`` in at most ``TIME_TARGET`` of the fastest of VOF's stored wall times (the
    demanding reading: a baseline first made with other work running is slower). The target
    asks for an agreement at a cost, not for a resolution: it is met when the cheapest of the
    ``runs`` (SPH at several spacings) whose front is within the target is fast enough."""
    what, wall, ranks = min(walls, key=lambda w: w[1])

    def front(r: dict[str, Any]) -> float | None:
        return (r.get("errors") or {}).get("front_l2")

    each = "; ".join(
        f"{1e3 * r['dx']:g} mm: front L2 "
        + ("not measured" if front(r) is None else f"{100 * front(r):.2f} %")
        + f", time ratio {r['wall_time_s'] / wall:.3f}" for r in runs)
    agree = [r for r in runs if front(r) is not None and front(r) <= FRONT_TARGET]
    best = min(agree, key=lambda r: r["wall_time_s"], default=None)
    met = best is not None and best["wall_time_s"] / wall <= TIME_TARGET
    how = ("no run's front is within the target" if best is None else
           f"the cheapest run within the front target, at {1e3 * best['dx']:g} mm, takes "
           f"{best['wall_time_s'] / wall:.3f} of it")
    return (f"- One-fifth target (front within {100 * FRONT_TARGET:g} % of VOF's in at most "
            f"{TIME_TARGET:g} of VOF's fastest stored time, {wall:.0f} s: {what}, {ranks} "
            f"rank(s)): **{'met' if met else 'missed'}**: {how} ({each}).")
