"""The order part of ``compare bench``: its plan and report with stand-in children (no timing
is measured here), and the two child modes it adds, run for real on a coarse flume."""
from __future__ import annotations

import json

import numpy as np
import pytest

from compare import bench, bench_sph

from compare_util import run_bench_part


def _fake_child(fail_state=False):
    """Column order 800 ns per particle-step (CPU 700), the scene's 1000 (900)."""
    def child(spec, timeout=7200.0):
        if spec.get("mode") == "state":
            if fail_state:
                return {"ok": False, "result": None, "rss_kb": 0, "wall_s": 1.0,
                        "error": "state child died"}
            res = {"t_reached": spec["t_state"], "wall_s": 30.0, "fluid_particles": 3750,
                   "steps_total": 1000}
        else:
            wall, cpu = (800e-9, 700e-9) if spec["reorder"] else (1000e-9, 900e-9)
            ps = 5000.0 * spec["steps"]
            res = {"fluid_particles": 3750, "blocks": [
                {"wall_s": wall * ps, "cpu_s": cpu * ps, "steps": spec["steps"],
                 "particle_steps": ps, "fluid_particle_steps": 0.75 * ps,
                 "solver_iterations": 0} for _ in range(spec["repeats"])]}
        return {"ok": True, "result": res, "rss_kb": 1000, "wall_s": 1.0, "error": ""}
    return child


def _run(tmp_path, monkeypatch, fail_state=False):
    return run_bench_part(tmp_path, monkeypatch, _fake_child(fail_state), "order")


def test_order_part_plan_report_and_csv(tmp_path, monkeypatch):
    assert "order" in bench.PARTS and "order" in bench.Plan.make(True).parts
    plan, calls, md, table = _run(tmp_path, monkeypatch)
    state, timed = calls[0], calls[1:]
    assert state["mode"] == "state" and state["t_state"] == plan.order_t
    assert state["overrides"]["sph.reorder"] is False  # the flow left in the scene's order
    assert (state["case"], state["overrides"]["sph.dx"]) == plan.order_case
    assert len(timed) == 2 * plan.repeats
    assert [c["reorder"] for c in timed] == [True, False, False, True, True, False][:len(timed)]
    assert {c["from_state"] for c in timed} == {state["out"]}
    assert all(c["threads"] == 2 and c["steps"] == plan.order_steps for c in timed)
    assert "## 6. Particle order on a flow under way" in md
    assert "column / scene, pair by pair: wall 0.800 (0.800-0.800), CPU 0.778" in md
    q = {(r["config"].split(";")[-1], r["quantity"]): r for r in table}
    assert float(q["column/scene", "ratio_wall"]["median"]) == pytest.approx(0.8)
    assert float(q["scene", "ns_per_particle_step"]["median"]) == pytest.approx(1000.0)
    assert q["column", "ns_per_particle_step"]["n"] == str(plan.repeats)


def test_a_failed_state_is_reported_not_timed(tmp_path, monkeypatch):
    _, calls, md, table = _run(tmp_path, monkeypatch, fail_state=True)
    assert len(calls) == 1 and table == []
    assert "Not measured: state: state child died." in md


def test_the_state_and_from_state_modes(tmp_path, capsys):
    """A coarse flume to 0.1 s, pickled; two children from it, one in column order: the same
    steps from the same time, the particles in another order (same set of positions)."""
    over = {"sph.dx": 0.02, "sph.reorder": False, "run.snapshot_interval": 0.0}
    path = tmp_path / "state.pkl"
    assert bench_sph.main([json.dumps({"mode": "state", "case": "slope20_h5", "threads": 1,
                                       "overrides": over, "t_state": 0.1,
                                       "out": str(path)})]) == 0
    state = json.loads(capsys.readouterr().out)
    assert state["t_reached"] >= 0.1 and path.is_file()
    got = {}
    for reorder in (True, False):
        spec = {"case": "slope20_h5", "overrides": over, "threads": 1, "from_state": str(path),
                "reorder": reorder, "warm_steps": 20, "steps": 200, "repeats": 2,
                "state_out": str(tmp_path / f"{reorder}.npz")}
        got[reorder] = bench_sph.measure_steps(spec)
        assert len(got[reorder]["blocks"]) == 2
        assert got[reorder]["t_reached"] > state["t_reached"]
    assert got[True]["steps_total"] == got[False]["steps_total"] == state["steps_total"] + 420
    with np.load(tmp_path / "True.npz") as a, np.load(tmp_path / "False.npz") as b:
        assert not np.array_equal(a["x"], b["x"])  # reordered on the way
        np.testing.assert_allclose(np.sort(a["x"]), np.sort(b["x"]), rtol=0, atol=1e-9)
