"""`compare bench` (compare.bench): a tiny configuration runs end to end and writes a
well-formed table and CSV; bad options are refused. No timing is checked here (benchmarks
measure speed, tests do not)."""
import csv
import math

import pytest

from compare.cli import main

from compare_util import run_bench_part


def test_bad_options_are_refused(tmp_path, capsys):
    for argv in (["--parts", "cost,nope"], ["--sizes", "0"], ["--sizes", "a,b"],
                 ["--threads", "64"], ["--repeats", "0"], ["--cost-runs", "0"],
                 ["--vof-run", str(tmp_path)]):
        rc = main(["bench", "--quick", "--out", str(tmp_path / "out"), *argv])
        out, err = capsys.readouterr()
        assert rc == 2, argv
        assert len(err.strip().splitlines()) == 1 and "error" in err, argv
        assert not (tmp_path / "out").exists(), argv


@pytest.mark.slow
def test_tiny_quick_bench_writes_table_and_csv(tmp_path, capsys):
    out = tmp_path / "bench"
    rc = main(["bench", "--quick", "--parts", "cost,pysph", "--sizes", "150", "--threads", "1",
               "--repeats", "1", "--cost-runs", "2",
               "--pysph-python", str(tmp_path / "no-venv" / "python"),
               "--out", str(out)])
    assert rc == 0
    _, err = capsys.readouterr()
    assert sum("PySPH comparison skipped" in ln for ln in err.splitlines()) == 1
    md = (out / "BENCHMARKS.md").read_text()
    assert "## 1. SPH cost per particle-step" in md and "Load average" in md
    assert "Skipped: no PySPH environment" in md
    rows = [ln for ln in md.splitlines() if ln.startswith("| ") and "slope" not in ln]
    body = [ln for ln in rows if ln.split("|")[3].strip() in ("explicit", "implicit")]
    assert len(body) == 2  # one size, two schemes, one thread count
    header = rows[0].count("|")
    assert all(ln.count("|") == header for ln in body)
    assert all(ln.split("|")[12].strip().startswith("2 x 1 x ") for ln in body)  # runs x blocks
    with open(out / "benchmarks" / "benchmarks.csv", newline="") as f:
        table = list(csv.DictReader(f))
    cost = [r for r in table if r["quantity"] == "ns_per_particle_step"]
    assert {r["config"].split(";")[-1] for r in cost} == {"explicit", "implicit"}
    for r in cost:
        lo, med, hi = float(r["min"]), float(r["median"]), float(r["max"])
        assert math.isfinite(med) and 0 < lo <= med <= hi and r["n"] == "2"
    # the implicit scheme is timed past a flow time reached untimed (compare.bench.COST_T),
    # the explicit one from rest, each after a quarter block's warm steps
    t0 = {r["config"].split(";")[-1]: float(r["median"]) for r in table
          if r["quantity"] == "timed_from_t_s"}
    assert 0.0 < t0["explicit"] < t0["implicit"]


def test_a_cost_row_takes_the_median_over_its_runs():
    """A configuration's figure is the median over its child processes of each child's median
    block; a failed child is counted apart and leaves the others' figures alone."""
    from compare.bench import cost_row

    def child(ns_blocks, rss_kb=2048):
        blocks = [{"wall_s": ns * 1e-9 * 1000, "cpu_s": ns * 1e-9 * 1000, "steps": 10,
                   "particle_steps": 1000, "fluid_particle_steps": 900,
                   "solver_iterations": 20} for ns in ns_blocks]
        return {"ok": True, "error": "", "rss_kb": rss_kb, "result": {
            "fluid_particles": 90, "warm_s": 1.0, "dt_last": 1e-4, "t_timed": 0.004,
            "blocks": blocks}}
    spec = {"overrides": {"sph.dx": 0.01}}
    runs = [child([100, 101, 300]), child([200, 210, 190], rss_kb=4096), child([150, 160, 999]),
            {"ok": False, "error": "killed", "rss_kb": 0}]
    row = cost_row(90, "explicit", 2, spec, runs)
    assert row["ok"] and row["children"] == 3 and row["failed_children"] == 1
    assert row["ns_per_particle_step"] == {"median": 160.0, "min": 101.0, "max": 200.0, "n": 3}
    assert row["solver_iterations_per_step"]["median"] == 2.0
    assert row["rss_mb"] == 4.0 and row["blocks_per_child"] == 3 and "killed" in row["error"]
    assert not cost_row(90, "explicit", 2, spec, runs[3:])["ok"]


def test_a_cost_child_is_timed_from_its_warm_up_time():
    from compare import bench_sph
    spec = {"case": "slope20_h5", "threads": 1, "overrides": {"sph.dx": 0.03},
            "warm_t": 0.02, "warm_steps": 1, "steps": 2, "repeats": 1}
    res = bench_sph.measure_steps(spec)
    # warm_t, then one step more (dt about 0.4 ms at this size), then the timed block
    assert 0.02 < res["t_timed"] < 0.02 + 3.0 * res["dt_last"]
    assert res["t_reached"] > res["t_timed"] and res["blocks"][0]["steps"] == 2


SPECIALISED = ["viscous", "split"]
GENERAL = ["viscous", "variable_mu", "obstacles", "diffusion", "split"]


def _fake_sph_child(differ=0.0):
    """A stand-in for ``compare.bench.sph_child`` in the specialise part: fixed costs (general
    1000 ns, specialised 900 ns per particle-step; CPU 800 and 600), switch words as a water
    scene's (slope20_h5: the general ones on both paths) and a state digest per path (the
    general path's state moved by ``differ``)."""
    import numpy as np

    def child(spec, timeout=7200.0):
        general = spec["general"]
        same = spec["case"] == "slope20_h5"
        ps = 3000.0 * spec["steps"]
        wall, cpu = (1000e-9, 800e-9) if general else (900e-9, 600e-9)
        blocks = [{"wall_s": wall * ps, "cpu_s": cpu * ps, "steps": spec["steps"],
                   "particle_steps": ps, "fluid_particle_steps": 0.9 * ps,
                   "solver_iterations": 0} for _ in range(spec["repeats"])]
        x = np.arange(5.0) + (differ if general else 0.0)
        if spec.get("state_out"):
            np.savez(spec["state_out"], **{k: x for k in ("x", "y", "u", "v", "rho", "rho_acc")})
        res = {"fluid_particles": 2888, "blocks": blocks, "switches":
               GENERAL if general or same else SPECIALISED,
               "steps_total": spec["warm_steps"] + spec["steps"] * spec["repeats"],
               "state_sha256": "g" if general and differ else "s"}
        return {"ok": True, "result": res, "rss_kb": 1000, "wall_s": 1.0, "error": ""}
    return child


def _specialise_run(tmp_path, monkeypatch, differ=0.0):
    return run_bench_part(tmp_path, monkeypatch, _fake_sph_child(differ), "specialise")


def test_specialise_part_plan_report_and_csv(tmp_path, monkeypatch):
    """Warm-ups of both paths first, then alternating pairs at 1 thread with the same steps;
    the report gives the same-run saving and says the states matched (faked children: no
    timing is measured here)."""
    from compare import bench
    assert "specialise" in bench.Plan.make(True).parts and "specialise" in bench.PARTS
    plan, calls, md, table = _specialise_run(tmp_path, monkeypatch)
    water = [c for c in calls if c["case"] == "dambreak_water"]
    assert all(c["threads"] == 1 and c["overrides"]["sph.threads"] == 1 for c in calls)
    assert water[0]["overrides"]["sph.dx"] == 0.0015
    assert [c["general"] for c in water[:2]] == [False, True]  # the warm-ups
    assert all(c["steps"] == 1 for c in water[:2])
    timed = water[2:]
    assert len(timed) == 2 * plan.repeats
    assert [c["general"] for c in timed] == [False, True, True, False, False, True][:len(timed)]
    assert len({(c["steps"], c["warm_steps"], c["repeats"]) for c in timed}) == 1
    assert sum("state_out" in c for c in timed) == 2  # the first pair keeps its states
    # slope20_h5: both paths have the same switches, so only the warm-ups ran
    assert [c["general"] for c in calls if c["case"] == "slope20_h5"] == [False, True]
    assert "## 5. Specialised step loop against the general path" in md
    assert "Results: identical." in md and "same compiled kernel" in md
    assert "saving (1 - ratio): wall 10.0 % (10.0 to 10.0), CPU 25.0 % (25.0 to 25.0)" in md
    lines = [ln for ln in md.splitlines() if ln.startswith("| `dambreak_water`")]
    assert [ln.split("|")[4].strip() for ln in lines] == ["specialised", "general"]
    assert lines[0].split("|")[5].strip() == "viscous+split"
    q = {(r["case"], r["config"].split(";")[-1], r["quantity"]): r for r in table}
    assert float(q["dambreak_water", "specialised/general", "saving_wall"]["median"]) == \
        pytest.approx(0.1)
    assert float(q["dambreak_water", "specialised/general", "ratio_cpu"]["median"]) == \
        pytest.approx(0.75)
    assert q["dambreak_water", "specialised/general", "states_identical"]["median"] == "1"
    assert q["dambreak_water", "specialised/general", "states_agree"]["median"] == "1"
    assert float(q["dambreak_water", "general", "ns_per_particle_step"]["median"]) == \
        pytest.approx(1000.0)
    assert q["dambreak_water", "specialised", "ns_per_particle_step"]["n"] == str(plan.repeats)
    assert q["slope20_h5", "same kernel", "same_switches"]["median"] == "1"


def test_specialise_part_reports_differing_states(tmp_path, monkeypatch):
    _, _, md, table = _specialise_run(tmp_path, monkeypatch, differ=1e-6)
    assert "Results: DIFFER." in md and "Results: identical" not in md
    assert "x 1e-06 (2.5e-07)" in md  # the largest difference of the first pair, and over 4
    q = {r["quantity"]: r["median"] for r in table if r["quantity"].startswith("states_")}
    assert q == {"states_identical": "0", "states_agree": "0"}


def test_specialise_part_tells_rounding_from_a_difference(tmp_path, monkeypatch):
    """States apart by 2.5e-15 of the field's largest value (as two vectorisations of the same
    sums can be) agree to rounding; they are still not called identical."""
    _, _, md, table = _specialise_run(tmp_path, monkeypatch, differ=1e-14)
    assert "Results: the same to rounding, not bit for bit." in md
    assert "DIFFER" not in md and "Results: identical" not in md
    q = {r["quantity"]: r["median"] for r in table if r["quantity"].startswith("states_")}
    assert q == {"states_identical": "0", "states_agree": "1"}
