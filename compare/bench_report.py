"""``BENCHMARKS.md`` and ``benchmarks/benchmarks.csv``, ``benchmarks/bench_error.png`` (under
``--out``) from the results of ``compare.bench``."""
from __future__ import annotations

import csv
import io
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from .baseline import cpu_model
from .bench_specialise import AGREE_RTOL, verdict
from .series import atomic_write_text

TARGET_NS_BINGHAM_2T = 300.0  # issue 5: Bingham flume step <= 0.3 us per particle-step, 2 threads
TARGET_FLAT = 1.5             # cost flat within 1.5x from 2.5k to 160k particles
TARGET_RSS_MB = 1024.0        # under 1 GB at 160k particles
TARGET_RATIO = 2.0            # ours at least 2x cheaper than PySPH WCSPH
# PySPH 1.0b2 builds from source; without build isolation it needs cyarray and compyle first
PYSPH_SETUP = ("python3 -m venv /work/venvs/pysph\n/work/venvs/pysph/bin/pip install 'cython>=3' "
               "numpy mako setuptools wheel cyarray compyle pytools beaker\n"
               "/work/venvs/pysph/bin/pip install --no-build-isolation pysph==1.0b2")


def _f(v: Any, fmt: str = "{:.3g}") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return fmt.format(v)


def _mmm(s: dict[str, float] | None, fmt: str = "{:.0f}") -> str:
    """median (min-max) of a stats dict."""
    if not s or not s.get("n"):
        return "-"
    return f"{fmt.format(s['median'])} ({fmt.format(s['min'])}-{fmt.format(s['max'])})"


def _clean(text: str, n: int) -> str:
    """An error message fit for a table cell."""
    return " ".join(text.replace("|", "/").split())[:n]


def _machine() -> str:
    return f"{os.cpu_count()} cores ({cpu_model() or '?'}), Python {platform.python_version()}"


def _commit() -> str:
    if os.environ.get("COMPARE_BENCH_COMMIT"):  # set when benchmarking a clean copy of a commit
        return os.environ["COMPARE_BENCH_COMMIT"]
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, cwd=Path(__file__).parent, timeout=10)
        return out.stdout.strip() or "?"
    except (OSError, subprocess.SubprocessError):
        return "?"


def _runs(r: dict[str, Any]) -> str:
    """Child processes of a cost row that ran (and how many failed, if any)."""
    n = r.get("children", r["ns_per_particle_step"]["n"])
    failed = r.get("failed_children", 0)
    return f"{n}" + (f" ({failed} failed)" if failed else "")


def cost_section(rows: list[dict[str, Any]]) -> list[str]:
    """Markdown of part 1 and its targets."""
    out = ["## 1. SPH cost per particle-step, `slope20_h5` (stepping only)", "",
           "| fluid N | dx (mm) | viscous scheme | threads | particles/step (fluid+ghost) | "
           "ns / particle-step | ns / fluid particle-step | CPU ns / particle-step (all "
           "threads) | CG iterations/step | peak RSS (MB) | timed from t (ms) | "
           "runs x blocks x steps |", "|---" * 12 + "|"]
    for r in rows:
        if not r["ok"]:
            out.append(f"| ~{r['n_target']} | {1e3 * r['dx']:.2f} | {r['scheme']} | "
                       f"{r['threads']} | failed: {_clean(r['error'], 80)} |||||||| ")
            continue
        out.append(
            f"| {r['fluid_particles']} | {1e3 * r['dx']:.2f} | {r['scheme']} | {r['threads']} | "
            f"{_f(r['particles_per_step']['median'], '{:.0f}')} | "
            f"{_mmm(r['ns_per_particle_step'])} | {_mmm(r['ns_per_fluid_particle_step'])} | "
            f"{_mmm(r.get('cpu_ns_per_particle_step'))} | "
            f"{_f(r['solver_iterations_per_step']['median'], '{:.1f}')} | "
            f"{r['rss_mb']:.0f} | {_f(1e3 * r.get('t_timed', math.nan), '{:.2f}')} | "
            f"{_runs(r)} x {r.get('blocks_per_child', '?')} x "
            f"{r['steps_per_block']['median']:.0f} |")
    out += ["", "Median (min-max) over the runs: each configuration ran in the child "
            "processes the last column counts, in rounds over all the configurations (so that "
            "a change of the host's speed during the part falls on all of them), and a run's "
            "figure is the median of its timed blocks. The implicit scheme is timed at every "
            "size from the same flow time, reached untimed (`COST_T` in compare/bench.py): "
            "past CG's start-up from rest, where it has no earlier corrections to start from. "
            "The explicit scheme is timed from rest. Targets (issue 5):", ""]
    ok = [r for r in rows if r["ok"]]
    for scheme in sorted({r["scheme"] for r in ok}):
        two = [r for r in ok if r["scheme"] == scheme and r["threads"] == 2]
        if two:
            worst = max(r["ns_per_particle_step"]["median"] for r in two)
            out.append(f"- Bingham step, {scheme} viscosity, 2 threads: {worst:.0f} ns per "
                       f"particle-step at worst over N (target <= {TARGET_NS_BINGHAM_2T:.0f}): "
                       f"{'meets' if worst <= TARGET_NS_BINGHAM_2T else 'misses'}.")
        for th in sorted({r["threads"] for r in ok}):
            sel = [r["ns_per_particle_step"]["median"] for r in ok
                   if r["scheme"] == scheme and r["threads"] == th]
            if len(sel) > 1:
                flat = max(sel) / min(sel)
                out.append(f"- Flatness, {scheme}, {th} thread(s): max/min over N = {flat:.2f} "
                           f"(target <= {TARGET_FLAT}): "
                           f"{'meets' if flat <= TARGET_FLAT else 'misses'}.")
    big = [r for r in ok if r["fluid_particles"] >= 100000]
    if big:
        rss = max(r["rss_mb"] for r in big)
        out.append(f"- Peak RSS at {big[0]['fluid_particles']} fluid particles: {rss:.0f} MB at "
                   f"most (target < {TARGET_RSS_MB:.0f}): "
                   f"{'meets' if rss < TARGET_RSS_MB else 'misses'}.")
    return out + [""]


def pysph_section(res: dict[str, Any]) -> list[str]:
    """Markdown of part 2."""
    out = ["## 2. PySPH `dam_break_2d` (WCSPH) against ours, same run", ""]
    if res.get("skipped"):
        return out + [f"Skipped: {res['skipped']}", "", "PySPH lives in its own virtual "
                      "environment, outside the repo (it is never a dependency of ours):", "",
                      "```sh", PYSPH_SETUP, "```", ""]
    out += ["| code | dx (m) | threads | particles (fluid + boundary/ghost) | fluid | steps | "
            "ns / particle-step | ns / fluid particle-step | CPU ns / particle-step | "
            "wall s per simulated s | runs |", "|---" * 11 + "|"]
    for r in res["rows"]:
        out.append(f"| {r['code']} | {r['dx']:g} | {r['threads']} | {_f(r['particles'], '{:.0f}')} "
                   f"| {_f(r['fluid'], '{:.0f}')} | {_f(r['steps'], '{:.0f}')} | "
                   f"{_mmm(r['ns_per_particle_step'])} | {_mmm(r['ns_per_fluid_particle_step'])} "
                   f"| {_mmm(r.get('cpu_ns_per_particle_step'))} "
                   f"| {_mmm(r['wall_per_sim_s'], '{:.1f}')} | {r['ns_per_particle_step']['n']} |")
    out += ["", f"Ratio PySPH / ours of the medians (target >= {TARGET_RATIO:g} per "
            "particle-step):", ""]
    for q in res["ratios"]:
        pp = q["per_particle_step"]
        verdict = "-" if pp is None else ("meets" if pp >= TARGET_RATIO else "misses")
        out.append(f"- dx {q['dx']:g}, {q['threads']} thread(s): per particle-step "
                   f"{_f(pp, '{:.2f}')} ({verdict}), per fluid particle-step "
                   f"{_f(q['per_fluid_particle_step'], '{:.2f}')}, CPU per particle-step "
                   f"{_f(q.get('per_particle_step_cpu'), '{:.2f}')}, per simulated second "
                   f"{_f(q['per_sim_s'], '{:.2f}')}.")
    out += ["", res.get("note", ""), ""]
    return out


def error_section(res: dict[str, Any], png: str | None) -> list[str]:
    """Markdown of part 4."""
    out = ["## 4. Run time against error", ""]
    for case, rows in res.items():
        keys = sorted({k for r in rows if r.get("ok") for k in r.get("errors", {})})
        out += [f"### `{case}`", "", "| code | dx (mm) | particles / cells | threads / ranks | "
                "t_end (s) | wall (s) | wall s per simulated s |"
                + "".join(f" {k} |" for k in keys),
                "|---" * (7 + len(keys)) + "|"]
        for r in rows:
            if not r.get("ok"):
                out.append(f"| {r['code']} | {1e3 * r['dx']:.2f} | failed: "
                           f"{_clean(r['error'], 100)} |")
                continue
            n = r.get("fluid_particles_initial") or r.get("cells")
            par = r.get("threads") or r.get("ranks")
            errs = "".join(f" {_f(r['errors'].get(k))} |" for k in keys)
            src = str(r.get("source", ""))
            tag = (" (reference)" if src.startswith("reference")
                   else " (rerun of the reference)" if src.startswith("rerun") else "")
            out.append(f"| {r['code']}{tag} | {1e3 * r['dx']:.2f} | {n} | {par} | "
                       f"{r['t_end']:g} | {r['wall_time_s']:.1f} | {r['wall_per_sim_s']:.1f} | "
                       f"{errs}")
        out.append("")
    if png:
        out += [f"![run time against error]({png})", ""]
    return out


def _saving(ratio: dict[str, float]) -> dict[str, float]:
    """1 - ratio of a stats dict (its min from the ratio's max)."""
    return {"median": 1 - ratio["median"], "min": 1 - ratio["max"], "max": 1 - ratio["min"],
            "n": ratio["n"]}


def _pct(s: dict[str, float]) -> str:
    """median % (min to max) of a stats dict of fractions (a saving may be negative)."""
    return f"{100 * s['median']:.1f} % ({100 * s['min']:.1f} to {100 * s['max']:.1f})"


def _sw(names: list[str]) -> str:
    return "+".join(names) or "(none)"


def specialise_section(rows: list[dict[str, Any]]) -> list[str]:
    """Markdown of part 5: the specialised step loop against the general one."""
    out = ["## 5. Specialised step loop against the general path, 1 thread (stepping only)", "",
           ("| case | fluid N | dx (mm) | path | switches | particles/step (fluid+ghost) | "
            "ns / particle-step | CPU ns / particle-step | children x blocks x steps |"),
           "|---" * 9 + "|"]
    notes = []
    for r in rows:
        head = f"| `{r['case']}` | {r.get('fluid_particles', '-')} | {1e3 * r['dx']:.2f} |"
        if not r["ok"]:
            out.append(f"{head} failed: {_clean(r['error'], 100)} ||||||")
            notes.append(f"- `{r['case']}`: failed: {_clean(r['error'], 200)}.")
            continue
        if r["same_switches"]:
            out.append(f"{head} both | {_sw(r['switches']['general'])} | - | - | - | "
                       "not timed |")
            notes.append(f"- `{r['case']}`: the scene's own switches are already those of the "
                         f"general path ({_sw(r['switches']['general'])}), so both paths run the "
                         "same compiled kernel: nothing to save, nothing timed.")
            continue
        for path in ("specialised", "general"):
            out.append(f"{head} {path} | {_sw(r['switches'][path])} | "
                       f"{_f(r[f'{path}_particles']['median'], '{:.0f}')} | "
                       f"{_mmm(r[f'{path}_wall'])} | {_mmm(r[f'{path}_cpu'])} | "
                       f"{r[f'{path}_wall']['n']} x {r['blocks']} x {r['steps']} |")
        rw, rc = r["ratio_wall"], r["ratio_cpu"]
        notes.append(f"- `{r['case']}`, N = {r['fluid_particles']}: specialised / general, per "
                     f"pair of children, median (min-max) over {rw['n']} pairs: wall "
                     f"{_mmm(rw, '{:.3f}')}, CPU {_mmm(rc, '{:.3f}')}; saving (1 - ratio): wall "
                     f"{_pct(_saving(rw))}, CPU {_pct(_saving(rc))}.")
        steps = "/".join(str(k) for k in r["steps_total"]) or "?"
        n_dig = {p: len(r["digests"][p]) for p in ("specialised", "general")}
        if r["identical"]:
            notes.append(f"  Results: identical. After {steps} steps every child of both paths "
                         "ended with the same sha256 of the bytes of x, y, u, v, rho and rho_acc "
                         "(bit for bit the same state).")
        else:
            diff = r.get("difference")
            what = (", ".join(f"{k} {v['abs']:.3g} ({v['rel']:.2g})" for k, v in diff.items())
                    if isinstance(diff, dict) else str(diff))
            notes.append(f"  Results: {verdict(r)}. Distinct final-state digests: "
                         f"{n_dig['specialised']} specialised, {n_dig['general']} general, after "
                         f"{steps} steps; largest absolute difference, first pair (over the "
                         f"field's largest value): {what}; the paths agree to rounding within "
                         f"{AGREE_RTOL:g} of each field's largest value (the compiler may order "
                         "the sums of the two variants differently).")
        if not r["repeatable"]:
            notes.append("  Children of the same path did not all end in the same state (the "
                         "runs are not repeatable).")
        if r.get("errors"):
            notes.append(f"  Failed children: {_clean('; '.join(r['errors']), 200)}.")
        lb, la = r["load_before"], r["load_after"]
        notes.append(f"  Load average (1, 5, 15 min) before this case: {lb[0]:.2f} {lb[1]:.2f} "
                     f"{lb[2]:.2f}, after: {la[0]:.2f} {la[1]:.2f} {la[2]:.2f}.")
    method = ("Median (min-max) over the children; a child's cost is the median of its timed "
              "blocks. The general path is `Solver(..., general=True)`: every switch of "
              "`sph.scheme.GENERAL` on, the terms that are zero for the scene computed anyway. "
              "One warm-up child of each path ran first (numba compile or cache load "
              "excluded), then pairs of children alternating the order (specialised first, "
              "then general first, ...), each child one thread, untimed steps, then its timed "
              "blocks. The ratio is taken within each pair, so both paths of a pair saw about "
              "the same machine load; CPU time (`time.process_time`) is less sensitive to that "
              "load than wall time.")
    out += ["", method, "", *notes]
    return out + [""]


def csv_rows(results: dict[str, Any]) -> list[list[Any]]:
    """Tidy rows: section, case, code, config, threads, quantity, median, min, max, n."""
    rows: list[list[Any]] = []

    def add(sec, case, code, cfg, th, q, s):
        if isinstance(s, dict):
            rows.append([sec, case, code, cfg, th, q, s["median"], s["min"], s["max"], s["n"]])
        elif s is not None:
            rows.append([sec, case, code, cfg, th, q, s, s, s, 1])

    for r in results.get("cost", []):
        if r["ok"]:
            cfg = f"N={r['fluid_particles']};dx={r['dx']:.6g};{r['scheme']}"
            for q in ("ns_per_particle_step", "ns_per_fluid_particle_step",
                      "cpu_ns_per_particle_step", "particles_per_step",
                      "solver_iterations_per_step"):
                if q in r:
                    add("cost", "slope20_h5", "sph", cfg, r["threads"], q, r[q])
            add("cost", "slope20_h5", "sph", cfg, r["threads"], "peak_rss_mb", r["rss_mb"])
            add("cost", "slope20_h5", "sph", cfg, r["threads"], "timed_from_t_s",
                r.get("t_timed"))
    for r in (results.get("pysph") or {}).get("rows", []):
        cfg = f"dx={r['dx']:g};particles={r['particles']}"
        for q in ("ns_per_particle_step", "ns_per_fluid_particle_step",
                  "cpu_ns_per_particle_step", "wall_per_sim_s"):
            if q in r:
                add("pysph", "dam_break_2d", r["code"], cfg, r["threads"], q, r[q])
    for case, res in (results.get("solution") or {}).items():
        vof = res.get("vof")
        for sol in res.get("sph") or []:
            if "error" not in sol:
                cfg = f"dx={sol['dx']:g}"
                add("solution", case, "sph", cfg, sol["threads"], "wall_s", sol["wall_time_s"])
                for k, v in (sol.get("errors") or {}).items():
                    add("solution", case, "sph", cfg, sol["threads"], k, v)
        if vof:
            add("solution", case, "vof", f"dx={vof['dx']}", vof["ranks"], "wall_s",
                vof["wall_time_s"])
        for r in res.get("vof_reruns") or []:
            add("solution", case, "vof_rerun", f"dx={r['dx']}", r["ranks"], "wall_s",
                r["wall_time_s"])
    for case, rs in (results.get("error") or {}).items():
        for r in rs:
            if r.get("ok"):
                cfg = f"dx={r['dx']:.6g};t_end={r['t_end']:g}"
                par = r.get("threads") or r.get("ranks")
                add("error", case, r["code"], cfg, par, "wall_per_sim_s", r["wall_per_sim_s"])
                for k, v in r["errors"].items():
                    add("error", case, r["code"], cfg, par, k, v)
    for r in results.get("specialise") or []:
        if not r["ok"]:
            continue
        base = f"N={r['fluid_particles']};dx={r['dx']:.6g}"
        if r["same_switches"]:
            add("specialise", r["case"], "sph", f"{base};same kernel", 1, "same_switches", 1)
            continue
        for path in ("specialised", "general"):
            for q, key in (("ns_per_particle_step", "wall"), ("cpu_ns_per_particle_step", "cpu"),
                           ("particles_per_step", "particles")):
                add("specialise", r["case"], "sph", f"{base};{path}", 1, q, r[f"{path}_{key}"])
        cfg = f"{base};specialised/general"
        for q in ("wall", "cpu"):
            add("specialise", r["case"], "sph", cfg, 1, f"ratio_{q}", r[f"ratio_{q}"])
            add("specialise", r["case"], "sph", cfg, 1, f"saving_{q}",
                _saving(r[f"ratio_{q}"]))
        add("specialise", r["case"], "sph", cfg, 1, "states_identical", int(r["identical"]))
        add("specialise", r["case"], "sph", cfg, 1, "states_agree", int(r.get("agree", False)))
    if results.get("order"):
        from .bench_order import order_csv_rows
        order_csv_rows(results["order"], add)
    return rows


def write(results: dict[str, Any], out: Path) -> dict[str, Any]:
    """Write BENCHMARKS.md, benchmarks.csv (and the plot) into ``out``; print the Markdown."""
    from .bench_plot import plot_error
    side = out / "benchmarks"  # the CSV and the plot (at the repo root: the benchmarks/ folder)
    side.mkdir(parents=True, exist_ok=True)
    png = None
    if results.get("error"):
        png = "benchmarks/bench_error.png"
        plot_error(results["error"], out / png)
    plan = results["plan"]
    lb, la = results["load_before"], results["load_after"]
    cmd = "compare " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["bench"] else \
        "compare bench" + (" --quick" if plan.quick else "")  # called from Python
    md = ["# Benchmarks", "",
          f"Command: `{cmd}`; "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime(results['started']))}; "
          f"commit {_commit()}; {_machine()}; {results['wall_s'] / 60:.1f} min in all.", "",
          f"Load average (1, 5, 15 min) before: {lb[0]:.2f} {lb[1]:.2f} {lb[2]:.2f}, after: "
          f"{la[0]:.2f} {la[1]:.2f} {la[2]:.2f} (with {os.cpu_count()} cores, a load above "
          f"{os.cpu_count()} means the timings include waiting for the CPU).", "",
          "Each measurement ran in its own process; numba kernels came from a warm cache (a "
          "warm-up process first, then untimed steps in each process). Costs count every "
          "particle of a step (fluid + ghost) and, apart, the fluid alone.", ""]
    if "cost" in results:
        md += cost_section(results["cost"])
    if "pysph" in results:
        md += pysph_section(results["pysph"])
    if "solution" in results:
        from .bench_solution import solution_section  # it imports this module's helpers
        md += solution_section(results["solution"])
    if results.get("error"):
        md += error_section(results["error"], png)
    if results.get("specialise"):
        md += specialise_section(results["specialise"])
    if results.get("order"):
        from .bench_order import order_section
        md += order_section(results["order"])
    text = "\n".join(md).rstrip() + "\n"
    atomic_write_text(out / "BENCHMARKS.md", text)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["section", "case", "code", "config", "threads", "quantity", "median", "min",
                "max", "n"])
    w.writerows(csv_rows(results))
    atomic_write_text(side / "benchmarks.csv", buf.getvalue())
    raw = {k: v for k, v in results.items() if k != "plan"}
    raw["plan"] = {k: (list(map(str, v)) if k == "vof_runs" else v)
                   for k, v in vars(plan).items()}
    atomic_write_text(side / "results.json", json.dumps(raw, indent=1, default=str) + "\n")
    print(text, end="")
    return {"markdown": out / "BENCHMARKS.md", "csv": side / "benchmarks.csv", "text": text}
