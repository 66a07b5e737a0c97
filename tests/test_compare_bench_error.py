"""Part 4 of ``compare bench`` on the slow current: SPH and VOF rows against lubrication
theory, with stand-ins for the SPH child and interFoam (no solver runs)."""
from pathlib import Path

import numpy as np
import pytest

from compare import bench, bench_error, cases
from compare.lubrication import of_case
from compare.series import Series
from compare_util import write_run

CASE = cases.get("current_newtonian")


def _series(lead: float) -> Series:
    """The theory's own front times (1 + lead), and its depths at the sensors."""
    t = np.arange(0.0, 10.0 + 1e-9, 0.25)
    ref = of_case(CASE, t)
    rows = [(ti, "front", "bed", (1 + lead) * f) for ti, f in zip(t, ref.front)]
    for i, xs in enumerate(CASE.sensors.x):
        rows += [(ti, "depth", f"X{i + 1}", float(np.interp(xs, ref.x, h)))
                 for ti, h in zip(t, ref.h)]
    return Series.from_rows(rows)


def test_current_rows_of_both_codes(tmp_path, monkeypatch):
    def child(spec, timeout=7200.0):
        if spec.get("mode") != "run":  # the warm-up's few steps
            return {"ok": True, "result": {"blocks": []}, "rss_kb": 1, "wall_s": 1.0,
                    "error": ""}
        dx = spec["overrides"]["sph.dx"]
        write_run(Path(spec["out"]), "sph", _series(3 * dx),  # lead 3 % at 1 cm
                  case_name="current_newtonian")
        res = {"wall_time_s": 60 * (0.01 / dx) ** 3, "t_end": 10.0, "dx": dx}
        return {"ok": True, "result": res, "rss_kb": 2048, "wall_s": 1.0, "error": ""}

    def fake_foam(case, out, progress=True):
        if case.foam.dx == 0.005:
            raise RuntimeError("interFoam not found")
        write_run(out, "foam", _series(0.02), overrides={"foam.dx": case.foam.dx},
                  case_name="current_newtonian", wall_time_s=12.0, ranks=case.foam.ranks)
        return {}

    monkeypatch.setattr(bench, "sph_child", child)
    monkeypatch.setattr("compare.foam_adapter.run_case", fake_foam)
    plan = bench.Plan.make(True, parts=("error",))
    sph = bench_error._sph_runs(plan, tmp_path, "current_newtonian", "current",
                                [{"sph.dx": dx} for dx in bench_error.CURRENT_DX[True]])
    assert [r["dx"] for r in sph] == [0.01, 0.008, 0.006]
    for r in sph:
        assert r["errors"]["front_error_max"] == pytest.approx(3 * r["dx"], rel=1e-6)
        assert r["errors"]["depth_rms_X1"] < 1e-8
        assert r["wall_per_sim_s"] == pytest.approx(r["wall_time_s"] / 10.0)
    vof = bench_error.vof_current_rows(plan, tmp_path)
    assert [r["ok"] for r in vof] == [True, True, False]
    assert vof[0]["errors"]["front_error_end"] == pytest.approx(0.02, rel=1e-6)
    assert vof[0]["ranks"] == max(plan.threads) and vof[0]["wall_per_sim_s"] == 1.2
    assert "interFoam not found" in vof[2]["error"]
