"""Baseline store (keys, refusal of mismatches, atomic replacement), `compare run` against a
baseline, `compare baseline update --from`, and `compare regress` exit codes. No solver runs:
the SPH runner is replaced by one that writes a prepared series."""
import json

import pytest

from compare import baseline as B
from compare import cases, pipeline
from compare.cli import main
from compare.series import read_json

from compare_util import flume_series, write_run


@pytest.fixture
def store(tmp_path, monkeypatch):
    root = tmp_path / "store"
    monkeypatch.setattr(B, "BASELINES", root)
    monkeypatch.setattr(pipeline, "installed_openfoam", lambda: "v1912")
    return root


def files_under(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*")) if root.exists() else []


def test_keys_foam_ignores_sph_and_execution_settings():
    c = cases.get("slope20_h5")
    k = B.key(c, "foam")
    assert B.key(c.with_overrides({"sph.dx": 0.01, "sph.sound_speed": 40.0}), "foam") == k
    assert B.key(c.with_overrides({"foam.ranks": 2, "run.t_end": 0.5,
                                   "run.snapshot_interval": 0}), "foam") == k
    assert B.key(c.with_overrides({"foam.dx": 0.01}), "foam") != k
    assert B.key(c.with_overrides({"fluid.yield_stress": 50.0}), "foam") != k
    assert B.key(cases.get("slope10_h5"), "foam") != k
    s = B.key(c, "sph")
    assert B.key(c.with_overrides({"foam.dx": 0.01}), "sph") == s
    assert B.key(c.with_overrides({"run.t_end": 0.5}), "sph") != s  # an SPH rerun is exact
    assert B.key(c.with_overrides({"sph.dx": 0.01}), "sph") != s


def test_store_load_round_trip_and_mismatch_refusal(store, tmp_path):
    case = cases.get("slope20_h5")
    run = write_run(tmp_path / "r" / "foam", "foam", flume_series(t_end=0.5),
                    overrides={"foam.ranks": 2, "run.t_end": 0.5})
    dest = B.store(case, "foam", run)
    assert dest == store / "slope20_h5" / "foam"
    b = B.load(case, "foam", openfoam_version="v1912")
    assert len(b.series) == len(flume_series(t_end=0.5)) and b.t_end == 0.5
    assert read_json(dest / "baseline.json")["key"] == B.key(case, "foam")
    with pytest.raises(B.BaselineError, match=r"another case definition: foam.dx 0.005 != 0.01"):
        B.load(case.with_overrides({"foam.dx": 0.01}), "foam")
    with pytest.raises(B.BaselineError, match="made with OpenFOAM v1912, this machine has v2406"):
        B.load(case, "foam", openfoam_version="v2406")
    with pytest.raises(B.BaselineError, match="no sph baseline"):
        B.load(case, "sph")
    with pytest.raises(B.BaselineError, match="another case definition"):  # store refuses too
        B.store(case.with_overrides({"fluid.density": 1000.0}), "foam", run)
    with pytest.raises(B.BaselineError, match="holds a foam run, not sph"):
        B.store(case, "sph", run)


def test_store_replaces_atomically(store, tmp_path):
    case = cases.get("slope20_h5")
    B.store(case, "foam", write_run(tmp_path / "a" / "foam", "foam", flume_series(t_end=0.4)))
    (store / "slope20_h5" / "foam" / "stale").write_text("x")
    B.store(case, "foam", write_run(tmp_path / "b" / "foam", "foam", flume_series(t_end=0.5)))
    assert files_under(store / "slope20_h5") == ["foam", "foam/baseline.json", "foam/run.json",
                                                 "foam/series.csv"]
    assert B.load(case, "foam").t_end == 0.5


def _refused(capsys, argv, *words):
    rc = main(argv)
    out, err = capsys.readouterr()
    assert rc == 2 and err.count("\n") == 1 and err.startswith("compare: error: "), err
    for w in words:
        assert w in err, err
    return err


def test_compare_run_refuses_missing_or_mismatched_baseline_without_openfoam(
        store, tmp_path, capsys, monkeypatch):
    ran = []
    monkeypatch.setattr(pipeline, "installed_openfoam", lambda: None)
    monkeypatch.setattr(pipeline, "sph_runner", lambda: lambda *a, **k: ran.append(a))
    out = tmp_path / "out"
    _refused(capsys, ["run", "--case", "slope20_h5", "--out", str(out)], "no foam baseline",
             "OpenFOAM is not installed")
    B.store(cases.get("slope20_h5"), "foam",
            write_run(tmp_path / "r" / "foam", "foam", flume_series()))
    _refused(capsys, ["run", "--case", "slope20_h5", "--out", str(out), "--set",
                      "fluid.yield_stress=50"], "another case definition",
             "fluid.yield_stress 35.0 != 50")
    _refused(capsys, ["run", "--case", "slope10_h5", "--out", str(out)], "no foam baseline")
    _refused(capsys, ["run", "--case", "slope30_h5", "--out", str(out)], "unknown case")
    _refused(capsys, ["run", "--code", "sph", "--fresh", "--out", str(out)], "--fresh")
    assert not out.exists() and ran == []


def _fake_sph(series):
    def run(case, out, progress=True, resume=False):
        write_run(out, "sph", series, overrides={k: v for k, v in
                                                 (("sph.dx", case.sph.dx),
                                                  ("run.t_end", case.run.t_end))})
        return {"wall_time_s": 0.1}
    return lambda: run


def test_compare_run_with_baseline_writes_report_and_refuses_to_overwrite(
        store, tmp_path, capsys, monkeypatch):
    B.store(cases.get("slope20_h5"), "foam",
            write_run(tmp_path / "r" / "foam", "foam", flume_series()))
    monkeypatch.setattr(pipeline, "sph_runner", _fake_sph(flume_series(t_end=0.6)))
    out = tmp_path / "out"
    argv = ["run", "--case", "slope20_h5", "--dx", "0.01", "--t-end", "0.6", "--out", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "from baseline" in text and "report:" in text
    root = out / "slope20_h5"
    assert read_json(root / "foam" / "run.json")["from_baseline"] == str(store / "slope20_h5" /
                                                                           "foam")
    doc = json.loads((root / "report" / "metrics.json").read_text())
    assert doc["comparison"]["context"]["T_max"] == pytest.approx(0.6)
    before = (root / "report" / "metrics.json").read_bytes()
    _refused(capsys, argv, "already holds a result")
    assert (root / "report" / "metrics.json").read_bytes() == before
    assert main(argv + ["--force"]) == 0


def test_compare_run_without_a_matching_baseline_runs_openfoam(store, tmp_path, capsys,
                                                              monkeypatch):
    got = {}

    def fake_foam(case, out, progress=True, resume=False):
        got["foam_dx"] = case.foam.dx
        write_run(out, "foam", flume_series(t_end=0.3), overrides={"foam.dx": case.foam.dx})
        return {"wall_time_s": 0.1}

    monkeypatch.setattr(pipeline, "sph_runner", _fake_sph(flume_series(t_end=0.3)))
    monkeypatch.setattr(pipeline, "foam_runner", lambda: fake_foam)
    out = tmp_path / "out"
    assert main(["run", "--case", "slope20_h5", "--dx", "0.01", "--out", str(out)]) == 0
    o = capsys.readouterr()
    assert "no foam baseline" in o.err and "running OpenFOAM instead" in o.err
    assert got["foam_dx"] == 0.01          # OpenFOAM runs: --dx sets its cells too
    assert (out / "slope20_h5" / "report" / "index.html").is_file()
    assert "from_baseline" not in read_json(out / "slope20_h5" / "foam" / "run.json")


def test_baseline_update_from_a_run_folder(store, tmp_path, capsys):
    run = write_run(tmp_path / "r" / "sph", "sph", flume_series(t_end=0.3),
                    overrides={"sph.dx": 0.01, "run.t_end": 0.3})
    argv = ["baseline", "update", "--case", "slope20_h5", "--code", "sph", "--from", str(run)]
    _refused(capsys, argv, "another case definition")            # without the same options
    assert main(argv + ["--dx", "0.01", "--t-end", "0.3"]) == 0
    assert B.overrides_of(store / "slope20_h5" / "sph") == {"sph.dx": 0.01, "run.t_end": 0.3}
    _refused(capsys, ["baseline", "update", "--case", "nope", "--from", str(run)],
             "unknown case")


def _sph_baseline(store, tmp_path, series):
    ov = {"sph.dx": 0.01, "run.t_end": 1.0}
    run = write_run(tmp_path / "base" / "sph", "sph", series, overrides=ov)
    B.store(cases.get("slope20_h5", ov), "sph", run, ov)


def test_regress_exit_codes(store, tmp_path, capsys, monkeypatch):
    _refused(capsys, ["regress", "--case", "slope20_h5"], "no sph baseline")
    _refused(capsys, ["regress"], "no SPH baselines")
    _sph_baseline(store, tmp_path, flume_series())
    B.store(cases.get("slope20_h5"), "foam",
            write_run(tmp_path / "r" / "foam", "foam", flume_series()))
    monkeypatch.setattr(pipeline, "sph_runner", _fake_sph(flume_series()))
    assert main(["regress", "--case", "slope20_h5", "--work", str(tmp_path / "w")]) == 0
    out = capsys.readouterr().out
    assert "slope20_h5: no regression" in out and "against the VOF baseline" in out
    assert "front.rel_l2" in out and "verdict" in out
    # the rerun's depth is 3 % higher: beyond [self] depth.peak (2 %), within [cross] (20 %)
    monkeypatch.setattr(pipeline, "sph_runner", _fake_sph(flume_series(depth_scale=1.03)))
    rc = main(["regress", "--work", str(tmp_path / "w2")])
    assert rc == 1, capsys.readouterr()
    out = capsys.readouterr().out
    assert "REGRESSION" in out and "self depth.peak@X1" in out and "vof " not in out.split(
        "REGRESSION")[1]
    # a baseline made with another definition of the case: refused, nothing run
    monkeypatch.setattr(B, "overrides_of", lambda p: {"sph.dx": 0.02, "run.t_end": 1.0})
    _refused(capsys, ["regress", "--case", "slope20_h5"], "another case definition")


def test_regress_flags_a_newly_failing_cross_code_metric(store, tmp_path, capsys, monkeypatch):
    _sph_baseline(store, tmp_path, flume_series())
    B.store(cases.get("slope20_h5"), "foam",
            write_run(tmp_path / "r" / "foam", "foam", flume_series()))
    r = pipeline.Regression("x", pipeline.compare(flume_series(), flume_series(),
                                                  cases.get("slope20_h5"),
                                                  pipeline.load_tolerances("self")))
    assert r.regressions() == []
    monkeypatch.setattr(pipeline, "sph_runner", _fake_sph(flume_series(depth_scale=1.5)))
    assert main(["regress", "--work", str(tmp_path / "w")]) == 1
    out = capsys.readouterr().out
    assert "vof depth.peak@X1" in out
