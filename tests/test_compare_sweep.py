"""compare.sweep: tables from fake run folders with known ratios; the dask driver with a fake
runner (in-process cluster), resumption, and bad input."""
import numpy as np
import pytest

from compare import baseline as B
from compare import pipeline, sweep
from compare.cli import main

from compare_util import flume_series, write_run


def _scaled(factor, p_peak):
    """A run whose momentum is ``factor`` times the reference and whose window pressure is a
    plateau at ``p_peak`` from 0.4 s."""
    return flume_series(depth_scale=factor,
                        pressure=lambda t: np.where(t >= 0.4, p_peak, 0.0))


@pytest.fixture
def fake_runs(tmp_path):
    out = tmp_path / "runs"
    for h, f, p in ((0, 1.0, 1000.0), (1, 0.8, 2500.0), (3, 0.5, 4000.0)):
        write_run(out / f"slope20_h{h}" / "sph", "sph", _scaled(f, p),
                  case_name=f"slope20_h{h}")
    return out


def test_tables_have_the_known_ratios_and_the_paper(fake_runs):
    rows = sweep.tabulate(fake_runs, [20], [0, 1, 3], ["sph"])
    t1 = {(r["height_cm"], r["source"]): r["values"] for r in rows if r["table"] == "table1"}
    # momentum pulses are over by T_max = 1 s: integrated momentum scales exactly with depth
    assert t1[(1, "sph")] == pytest.approx([0.8] * 3, rel=1e-6)
    assert t1[(3, "sph")] == pytest.approx([0.5] * 3, rel=1e-6)
    assert t1[(3, "paper")] == [0.82, 0.79, 0.74]
    t2 = {(r["height_cm"], r["source"]): r["values"][0] for r in rows
          if r["table"] == "table2_ref"}
    assert t2[(1, "sph")] == pytest.approx(2.5, rel=1e-6) and t2[(3, "paper")] == 3.05
    th = {(r["height_cm"], r["source"]): r["values"][0] for r in rows
          if r["table"] == "table2_th"}
    assert th[(3, "sph")] == pytest.approx(4000.0 / (2000 * 2.0 ** 2), rel=1e-6)
    dest = sweep.write_tables(fake_runs, rows)
    md = (dest / "tables.md").read_text()
    assert "| 20 | 3 | sph | 1 | 0.5 | 0.5 | 0.5 |" in md
    assert {p.name for p in dest.iterdir()} >= {"tables.csv", "tables.md", "table1.png",
                                                "table2_ref.png", "table2_th.png"}


def test_sweep_runs_each_case_once_and_resumes(tmp_path, monkeypatch, capsys):
    store = tmp_path / "store"
    monkeypatch.setattr(B, "BASELINES", store)
    monkeypatch.setattr(pipeline, "installed_openfoam", lambda: None)
    ran = []

    def fake(case, out, progress=True, resume=False):
        ran.append(case.name)
        h = case.obstacle.height
        write_run(out, "sph", _scaled(1 - 5 * h, 1000 + 1e5 * h), case_name=case.name,
                  overrides={"sph.threads": case.sph.threads})
        return {"wall_time_s": 0.0}

    monkeypatch.setattr(pipeline, "sph_runner", lambda: fake)
    out = tmp_path / "runs"
    recs = sweep.run_sweep(sweep.case_names([20], [2]), ["sph"], out, {}, workers=1,
                           processes=False, progress=True)
    assert sorted(ran) == ["slope20_h0", "slope20_h2"]
    assert {r["status"] for r in recs} == {"ran"}
    assert "[2/2]" in capsys.readouterr().out
    recs = sweep.run_sweep(sweep.case_names([20], [2]), ["sph"], out, {}, workers=1,
                           processes=False, progress=False)
    assert len(ran) == 2 and {r["status"] for r in recs} == {"finished earlier"}
    rows = sweep.tabulate(out, [20], [2], ["sph"])
    t1 = [r for r in rows if r["table"] == "table1" and r["source"] == "sph"]
    assert t1[0]["values"] == pytest.approx([0.9] * 3, rel=1e-6)


@pytest.mark.parametrize("argv, words", [
    (["--slopes", "15"], "unknown case"),
    (["--heights", "7"], "unknown case"),
    (["--heights", "a,b"], "comma-separated integers"),
    (["--code", "fortran"], "--code"),
    (["--workers", "0"], "--workers"),
    (["--set", "fluid.density=-1"], "fluid.density must be positive"),
])
def test_sweep_bad_input(tmp_path, capsys, argv, words):
    out = tmp_path / "runs"
    assert main(["sweep", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err, err
    assert not out.exists()


def test_no_ratio_before_the_reference_flow_has_passed(tmp_path):
    out = tmp_path / "runs"
    for h in (0, 2):   # 0.3 s: no front at X1 (1.2 m) and no contact (0.4 s) yet
        write_run(out / f"slope20_h{h}" / "foam", "foam",
                  flume_series(t_end=0.3, contact=None), case_name=f"slope20_h{h}")
    rows = [r for r in sweep.tabulate(out, [20], [2], ["foam"]) if r["source"] == "foam"]
    assert len(rows) == 3 and all(v is None for r in rows for v in r["values"])


def test_reference_flow_without_the_obstacle_section_has_p_ref_but_no_p_th(tmp_path):
    """A VOF h0 baseline made before the Xobs section existed: Table 2 keeps peak / P_ref,
    and peak / P_th is a dash with its reason, never a number from another section."""
    out = tmp_path / "runs"
    write_run(out / "slope20_h0" / "foam", "foam",
              flume_series(pressure=lambda t: np.where(t >= 0.4, 1000.0, 0.0),
                           obstacle_section=False), case_name="slope20_h0")
    write_run(out / "slope20_h2" / "foam", "foam", _scaled(0.8, 3000.0),
              case_name="slope20_h2")
    rows = {r["table"]: r for r in sweep.tabulate(out, [20], [2], ["foam"])
            if r["source"] == "foam"}
    assert rows["table2_ref"]["values"] == [pytest.approx(3.0, rel=1e-6)]
    assert rows["table2_th"]["values"] == [None]
    assert "no section at X_obs" in rows["table2_th"]["note"]
    dest = sweep.write_tables(out, list(rows.values()))
    md = (dest / "tables.md").read_text()
    assert "| 20 | 2 | foam | 1 | – | the reference run has no section at X_obs" in md
    assert "no section at X_obs" in (dest / "tables.csv").read_text()
