"""compare.baseline_fields: a field diagnostic joins a VOF baseline only from a shorter rerun
of its own case, on its ranks, whose series repeats the baseline's rows."""
import pytest

from compare import baseline as B
from compare.baseline_fields import add_field_diagnostics, main
from compare.series import read_json, write_json

from compare_util import flume_series, write_run

AIR = {"times": [0.5], "share": [0.1], "air_l_per_m": [7.0], "max_share": 0.1, "t_max": 0.5,
       "max_air_l_per_m": 7.0}


@pytest.fixture
def store(tmp_path, monkeypatch):
    root = tmp_path / "store"
    monkeypatch.setattr(B, "BASELINES", root)
    write_run(root / "slope20_h5" / "foam", "foam", flume_series(t_end=1.0), ranks=2)
    return root


def _rerun(tmp_path, t_end=0.5, ranks=2, series=None, name="rerun", **meta):
    return write_run(tmp_path / name / "foam", "foam",
                     series or flume_series(t_end=t_end), overrides={"run.t_end": t_end},
                     ranks=ranks, **{"trapped_air": AIR, **meta})


def test_the_diagnostic_joins_the_baseline_with_its_source(store, tmp_path):
    before = (store / "slope20_h5" / "foam" / "series.csv").read_text()
    add_field_diagnostics("slope20_h5", _rerun(tmp_path))
    base = read_json(store / "slope20_h5" / "foam" / "run.json")
    assert base["trapped_air"]["max_share"] == 0.1
    assert base["trapped_air"]["from_rerun"]["t_end"] == 0.5
    assert base["t_end"] == 1.0  # the baseline's own metadata is kept
    assert (store / "slope20_h5" / "foam" / "series.csv").read_text() == before


def test_a_probe_added_after_the_baseline_is_left_out(tmp_path, monkeypatch):
    root = tmp_path / "store"
    monkeypatch.setattr(B, "BASELINES", root)
    write_run(root / "slope20_h5" / "foam", "foam",
              flume_series(t_end=1.0, obstacle_section=False), ranks=2)  # no Xobs rows
    add_field_diagnostics("slope20_h5", _rerun(tmp_path))
    assert "trapped_air" in read_json(root / "slope20_h5" / "foam" / "run.json")


def test_a_rerun_that_is_not_the_baseline_is_refused(store, tmp_path, capsys):
    shifted = flume_series(t_end=0.5, depth_scale=1.01)  # departs from the baseline's rows
    for bad, says in ((_rerun(tmp_path, ranks=1, name="np1"), "ranks"),
                      (_rerun(tmp_path, t_end=2.0, name="long"), "longer"),
                      (_rerun(tmp_path, series=shifted, name="shifted"), "differ"),
                      (write_run(tmp_path / "other" / "foam", "foam", flume_series(t_end=0.5),
                                 overrides={"run.t_end": 0.5, "fluid.density": 1900.0},
                                 ranks=2, trapped_air=AIR), "another case")):
        with pytest.raises(B.BaselineError, match=says):
            add_field_diagnostics("slope20_h5", bad)
        assert main(["slope20_h5", str(bad)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "error" in err[0]
    assert "trapped_air" not in read_json(store / "slope20_h5" / "foam" / "run.json")


def test_a_rerun_without_the_diagnostic_is_refused(store, tmp_path):
    d = _rerun(tmp_path)
    doc = read_json(d / "run.json")
    del doc["trapped_air"]
    write_json(d / "run.json", doc)
    with pytest.raises(B.BaselineError, match="no trapped_air"):
        add_field_diagnostics("slope20_h5", d)
