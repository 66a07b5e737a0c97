"""Part 3 of `compare bench` (compare.bench_solution): each case's SPH run against its VOF
baseline and reruns, the time ratios and the verdict on issue 5's one-fifth target. SPH's
child is a stand-in here (no timing is checked in tests): it returns the VOF baseline's own
series, so that the verdict turns on the time ratio alone, or a series with a shifted front."""
import csv
import shutil

import numpy as np

from compare import baseline as B
from compare import bench, bench_solution
from compare.series import Series, read_csv, read_json, write_csv


def _fake_child(walls, front_shift=None):
    """An SPH child that 'runs' a case into its out folder: the VOF baseline's series (its front
    moved by ``front_shift`` m where given) with run.json's wall time from ``walls``."""
    calls = []

    def child(spec, timeout=7200.0):
        calls.append(spec)
        case, out = spec["case"], bench.Path(spec["out"])
        out.mkdir(parents=True, exist_ok=True)
        ref = B.folder(case, "foam")
        s = read_csv(ref / "series.csv")
        if front_shift and case in front_shift:
            value = s.value.copy()
            value[s.quantity == "front"] += front_shift[case]
            s = Series(s.time, s.quantity, s.probe, value)
        write_csv(out / "series.csv", s)
        meta = read_json(ref / "run.json")
        res = {"wall_time_s": walls.get(case, 1.0), "threads": 2, "steps": 100,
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


def test_each_case_gets_its_run_ratios_and_verdict(tmp_path, monkeypatch):
    h0, h5 = _fastest_vof("slope20_h0"), _fastest_vof("slope20_h5")
    # slope20_h0 just within a fifth of VOF's fastest time, slope20_h5 just past it
    walls = {"slope20_h0": 0.19 * h0, "slope20_h5": 0.21 * h5}
    calls, md, table = _run(tmp_path, monkeypatch, walls)
    runs = [c for c in calls if "warm" not in c["out"]]
    assert sorted(c["case"] for c in runs) == ["slope20_h0", "slope20_h5"]
    assert all(c["overrides"]["sph.viscous_scheme"] == "implicit" for c in runs)
    part = md.split("## 3.")[1].split("\n## ")[0]
    h5_text, h0_text = part.split("### `slope20_h5`")[1].split("### `slope20_h0`")
    assert "**met**, front L2 0.00 %, time ratio 0.190" in h0_text
    assert "**missed**, front L2 0.00 %, time ratio 0.210" in h5_text
    assert "compare/baselines/slope20_h0/foam/run.json" in h0_text
    sph_walls = {r["case"]: float(r["median"]) for r in table
                 if r["code"] == "sph" and r["quantity"] == "wall_s"}
    assert sph_walls == walls
    fronts = [r for r in table if r["code"] == "sph" and r["quantity"] == "front_l2"]
    assert len(fronts) == 2 and all(float(r["median"]) == 0.0 for r in fronts)


def test_a_front_off_by_more_than_five_percent_misses_however_fast(tmp_path, monkeypatch):
    h0 = _fastest_vof("slope20_h0")
    _, md, table = _run(tmp_path, monkeypatch, {"slope20_h0": 0.05 * h0},
                        front_shift={"slope20_h0": 0.15})
    h0_text = md.split("### `slope20_h0`")[1]
    front = next(float(r["median"]) for r in table
                 if r["case"] == "slope20_h0" and r["quantity"] == "front_l2")
    assert front > 0.05  # the shifted front: 15 cm on a 1-3 m run-out
    assert f"**missed**, front L2 {100 * front:.2f} %, time ratio 0.050" in h0_text


def test_report_gives_each_rerun_its_wall_time_and_the_speed_up():
    res = {"sph": {"wall_time_s": 200.0, "threads": 2, "steps": 10, "binding_limit": "acoustic",
                   "rss_mb": 100.0, "errors": {"front_l2": 0.04}},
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
    assert "2000 s: the baseline, 2 rank(s)): **met**, front L2 4.00 %, time ratio 0.100" in text
    assert "Serial VOF: not stored" not in text
    res["vof_reruns"] = res["vof_reruns"][1:]
    assert "Serial VOF: not stored" in "\n".join(bench_solution.case_solution_lines(
        "slope20_h5", res))
    res["sph"]["errors"] = {}
    assert "**missed**, front L2 not measured" in bench_solution.one_fifth_verdict(
        res["sph"], [("x", 2000.0, 2)])
    assert np.isclose(bench_solution.TIME_TARGET, 0.2) and np.isclose(
        bench_solution.FRONT_TARGET, 0.05)
