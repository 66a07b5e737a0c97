"""End to end with the real SPH solver (coarse and short): `compare run` against the stored VOF
baseline, and `compare regress` against the stored coarse SPH baseline."""
import json

import pytest

from compare import baseline as B
from compare import cases
from compare.cli import main

pytestmark = pytest.mark.slow

ARGS = ["--case", "slope20_h5", "--dx", "0.01", "--t-end", "0.3", "--set",
        "run.snapshot_interval=0"]


def test_compare_run_against_the_vof_baseline(tmp_path, capsys):
    case = cases.get("slope20_h5", {"sph.dx": 0.01, "run.t_end": 0.3})
    try:
        B.load(case, "foam")
    except B.BaselineError as e:
        pytest.skip(f"no usable VOF baseline for slope20_h5 in {B.BASELINES}: {e}")
    out = tmp_path / "runs"
    assert main(["run", *ARGS, "--out", str(out), "--quiet"]) == 0
    root = out / "slope20_h5"
    doc = json.loads((root / "report" / "metrics.json").read_text())
    by = {m["name"]: m for m in doc["comparison"]["metrics"]}
    ctx = doc["comparison"]["context"]
    assert ctx["T_max"] == pytest.approx(0.3, abs=0.011)
    # the surge has left the reservoir in both codes by 0.3 s and the front metric is defined
    assert by["front.rel_l2"]["value"] is not None and by["front.rel_l2"]["verdict"] in (
        "pass", "fail")
    assert (root / "report" / "index.html").stat().st_size > 50_000
    assert json.loads((root / "foam" / "run.json").read_text())["from_baseline"]
    # the reference's mud rode on the nappe's air (from a rerun: compare.baseline_fields)
    assert "of its mud rode on air trapped beneath it" in (
        root / "report" / "report.md").read_text()
    capsys.readouterr()
    assert main(["report", str(root)]) == 0   # re-render without rerunning


def test_regress_against_the_coarse_sph_baseline(tmp_path, capsys):
    if not (B.folder("slope20_h5", "sph") / "run.json").is_file():
        pytest.skip(f"no SPH baseline for slope20_h5 in {B.BASELINES}")
    rc = main(["regress", "--case", "slope20_h5", "--work", str(tmp_path), "--quiet"])
    out = capsys.readouterr().out
    assert "against the last SPH baseline" in out
    assert rc == 0, out
