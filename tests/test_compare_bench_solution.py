"""Part 3 of `compare bench` (compare.bench_solution): each case's SPH runs against its VOF
baseline and reruns, the time ratios and the verdict on issue 5's one-fifth target (the
cheapest spacing whose front agrees is judged). SPH's child is a stand-in here (no timing is
checked in tests): it returns the VOF baseline's own series, so that the verdict turns on the
time ratio alone, or that series with its front shifted."""
import csv
import shutil
from pathlib import Path

import numpy as np

from compare import baseline as B
from compare import bench, bench_solution
from compare.series import Series, read_csv, read_json, write_csv


def _fake_child(walls, front_shift=None):
    """An SPH child that 'runs' a case into its out folder: the VOF baseline's series (its front
    moved by ``front_shift[(case, dx)]`` m where given), wall time ``walls[(case, dx)]``."""
    calls = []

    def child(spec, timeout=7200.0):
        calls.append(spec)
        case, out = spec["case"], Path(spec["out"])
        key = (case, spec["overrides"]["sph.dx"])
        out.mkdir(parents=True, exist_ok=True)
        ref = B.folder(case, "foam")
        s = read_csv(ref / "series.csv")
        if front_shift and key in front_shift:
            value = s.value.copy()
            value[s.quantity == "front"] += front_shift[key]
            s = Series(s.time, s.quantity, s.probe, value)
        write_csv(out / "series.csv", s)
        meta = read_json(ref / "run.json")
        res = {"wall_time_s": walls.get(key, 1.0), "threads": 2, "steps": 100,
               "binding_limit": "acoustic", "t_end": meta["t_end"], "kernel_load_s": 0.1}
        shutil.copy(ref / "run.json", out / "run.json")
        return {"ok": True, "result": res, "rss_kb": 2048, "wall_s": 1.0, "error": ""}
    return child, calls


def _run(tmp_path, monkeypatch, walls, front_shift=None):
    child, calls = _fake_child(walls, front_shift)
    monkeypatch.setattr(bench, "sph_child", child)
    plan = bench.Plan.make(True, parts=("solution",))
    out = tmp_path / "out"
    bench.run_bench(plan, out)
    with open(out / "benchmarks" / "benchmarks.csv", newline="") as f:
        table = [r for r in csv.DictReader(f) if r["section"] == "solution"]
    return calls, (out / "BENCHMARKS.md").read_text(), table


def _fastest_vof(case):
    walls = [read_json(B.folder(case, "foam") / "run.json")["wall_time_s"]]
    walls += [read_json(d / "run.json")["wall_time_s"]
              for d in B.folder(case, "foam").parent.glob("foam_np*")]
    return min(walls)


def test_each_case_gets_its_runs_ratios_and_verdict(tmp_path, monkeypatch):
    h0, h5 = _fastest_vof("slope20_h0"), _fastest_vof("slope20_h5")
    # slope20_h0 within a fifth of VOF's fastest time at 1 cm only, slope20_h5 just past it
    walls = {("slope20_h0", 0.006): 0.3 * h0, ("slope20_h0", 0.008): 0.21 * h0,
             ("slope20_h0", 0.01): 0.19 * h0, ("slope20_h5", 0.006): 0.21 * h5}
    calls, md, table = _run(tmp_path, monkeypatch, walls)
    runs = sorted((c["case"], c["overrides"]["sph.dx"]) for c in calls if "warm" not in c["out"])
    assert runs == sorted(walls)
    assert all(c["overrides"]["sph.viscous_scheme"] == "implicit" for c in calls)
    part = md.split("## 3.")[1].split("\n## ")[0]
    h5_text, h0_text = part.split("### `slope20_h5`")[1].split("### `slope20_h0`")
    assert ("**met**: the cheapest run within the front target, at 10 mm, takes 0.190 of it "
            "(6 mm: front L2 0.00 %, time ratio 0.300; 8 mm: front L2 0.00 %, time ratio 0.210; "
            "10 mm: front L2 0.00 %, time ratio 0.190)") in h0_text
    assert "**missed**: the cheapest run within the front target, at 6 mm, takes 0.210" in h5_text
    assert "compare/baselines/slope20_h0/foam/run.json" in h0_text
    assert "- SPH, dx = 8 mm, implicit viscosity, 2 threads" in h0_text
    sph_walls = {(r["case"], float(r["config"][3:])): float(r["median"]) for r in table
                 if r["code"] == "sph" and r["quantity"] == "wall_s"}
    assert sph_walls == walls
    fronts = [r for r in table if r["code"] == "sph" and r["quantity"] == "front_l2"]
    assert len(fronts) == 4 and all(float(r["median"]) == 0.0 for r in fronts)


def test_a_front_off_by_more_than_five_percent_does_not_count(tmp_path, monkeypatch):
    h0 = _fastest_vof("slope20_h0")
    # the fast coarse run misses the front: the verdict falls on the slow fine one
    walls = {("slope20_h0", 0.006): 0.3 * h0, ("slope20_h0", 0.008): 0.25 * h0,
             ("slope20_h0", 0.01): 0.05 * h0}
    _, md, table = _run(tmp_path, monkeypatch, walls, front_shift={("slope20_h0", 0.01): 0.15})
    h0_text = md.split("### `slope20_h0`")[1]
    front = next(float(r["median"]) for r in table
                 if r["config"] == "dx=0.01" and r["quantity"] == "front_l2")
    assert front > 0.05  # the shifted front: 15 cm on a 1-3 m run-out
    assert "**missed**: the cheapest run within the front target, at 8 mm, takes 0.250" in h0_text
    assert f"10 mm: front L2 {100 * front:.2f} %, time ratio 0.050" in h0_text


def test_report_gives_each_rerun_its_wall_time_and_the_speed_up():
    res = {"sph": [{"dx": 0.006, "wall_time_s": 200.0, "threads": 2, "steps": 10,
                    "binding_limit": "acoustic", "rss_mb": 100.0, "errors": {"front_l2": 0.04}},
                   {"dx": 0.01, "error": "it broke"}],
           "vof": {"dx": 0.005, "cells": 100, "ranks": 2, "wall_time_s": 2000.0, "t_end": 10.0,
                   "steps": 5},
           "vof_reruns": [{"ranks": 1, "wall_time_s": 3000.0, "steps": 6, "source": "s1",
                           "errors": {"front_l2": 0.001}, "rerun": {"cpu": "CPU X"}},
                          {"ranks": 2, "wall_time_s": 2000.0, "steps": 5, "source": "s2",
                           "errors": {"front_l2": 0.0}, "rerun": {}}]}
    text = "\n".join(bench_solution.solution_section({"slope20_h5": res}))
    assert "### `slope20_h5`" in text
    assert "1 rank(s): 3000 s wall (50.0 min)" in text and "CPU X" in text
    assert "2 ranks 1.50" in text
    assert "0.100 (the baseline, 2 rank(s)), 0.067 (its rerun, 1 rank(s))" in text
    assert "- SPH, dx = 10 mm: failed: it broke" in text
    assert ("2000 s: the baseline, 2 rank(s)): **met**: the cheapest run within the front "
            "target, at 6 mm, takes 0.100 of it (6 mm: front L2 4.00 %, time ratio 0.100)") in text
    assert "Serial VOF: not stored" not in text
    res["vof_reruns"] = res["vof_reruns"][1:]
    assert "Serial VOF: not stored" in "\n".join(bench_solution.case_solution_lines(
        "slope20_h5", res))
    res["sph"][0]["errors"] = {}
    assert ("**missed**: no run's front is within the target (6 mm: front L2 not measured"
            in bench_solution.one_fifth_verdict(res["sph"][:1], [("x", 2000.0, 2)]))
    res["sph"] = None
    assert "not run in `--quick`" in "\n".join(bench_solution.case_solution_lines(
        "slope20_h5", res))
    assert np.isclose(bench_solution.TIME_TARGET, 0.2) and np.isclose(
        bench_solution.FRONT_TARGET, 0.05)
