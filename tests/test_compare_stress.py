"""compare stress: bad options refused (exit 2, nothing written), the plan of variants, the
spread and claim arithmetic on known rows, and a tiny real grid in which one run blows up."""
import csv

import pytest

from compare import stress, stress_report
from compare.case import CaseError
from compare.cli import main


@pytest.mark.parametrize("argv, words", [
    (["--grid", "bogus=1,2"], "--grid expects FACTOR"),
    (["--grid", "c=fast"], "values must be numbers"),
    (["--grid", "c=-5,20"], "positive numbers"),
    (["--grid", "c=nan"], "positive numbers"),
    (["--grid", "max_co=0.5"], "--grid expects FACTOR"),     # a VOF factor for SPH
    (["--code", "lbm"], "invalid choice"),
    (["--workers", "0"], "at least 1"),
    (["--case", "nope"], "unknown case"),
    (["--case", "../etc"], "unknown case"),
    (["--set", "sph.cfl=-1"], "sph.cfl must be positive"),
    (["--grid", "dx=0.2"], "sph.dx"),                         # a variant that cannot run
    (["--quick", "--bogus"], "unrecognized arguments"),
])
def test_bad_options_are_refused(tmp_path, capsys, argv, words):
    out = tmp_path / "stress"
    code = main(["stress", *argv, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and words in err
    assert not out.exists()


def test_output_path_that_is_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["stress", "--quick", "--out", str(f / "sub")]) == 2
    assert "not a folder" in capsys.readouterr().err


def test_plan_varies_one_factor_at_a_time():
    base, variants = stress.plan("slope20_h5", "sph", quick=True)
    assert base["sph.dx"] == 0.01 and base["run.t_end"] == 1.0
    assert base["sph.viscous_scheme"] == "implicit" and base["sph.threads"] == 1
    labels = [v["label"] for v in variants]
    assert labels[0] == "default"
    # the defaults (c = 20, cfl 0.25, mu_max 1e3, n 20, dx 0.01) are the shared default run
    assert "c_20" not in labels and "n_20" not in labels and "dx_0.01" not in labels
    assert {"c_10", "c_35", "c_150", "cfl_0.4", "cfl_0.6", "mu_max_100", "mu_max_10000",
            "n_1", "n_40", "dx_0.015"} == set(labels[1:])
    by = {v["label"]: v["overrides"] for v in variants}
    assert by["n_40"]["sph.smoothing_interval"] == 40
    assert isinstance(by["n_40"]["sph.smoothing_interval"], int)
    assert by["mu_max_10000"]["fluid.viscosity_max"] == 1e4
    for label, ov in by.items():   # one factor changed, the rest at the base
        changed = {k for k in ov if ov[k] != base.get(k)}
        assert len(changed) == (0 if label == "default" else 1), label
    _, full = stress.plan("slope20_h5", "sph", quick=False)
    assert full[0]["overrides"]["sph.dx"] == 0.006 and full[0]["overrides"]["run.t_end"] == 3.0
    _, foam = stress.plan("slope20_h5", "foam", quick=True)
    co = {v["label"]: v["overrides"] for v in foam}
    assert co["max_co_1"]["foam.max_co"] == co["max_co_1"]["foam.max_alpha_co"] == 1.0
    assert co["default"]["foam.dx"] == 0.01


def test_grid_option_parsing():
    assert stress.parse_grid(["c=20,150", "n=1"], "sph") == {"c": [20.0, 150.0], "n": [1.0]}
    with pytest.raises(CaseError):
        stress.parse_grid(["c"], "sph")


def test_spread_and_claim_on_known_rows():
    default = {"p_raw": 100.0, "p_filt": 50.0, "rise_raw": 1e-3, "rise_filt": 2e-3}
    rows = [default,
            {"p_raw": 105.0, "p_filt": 52.0, "rise_raw": 1.2e-3, "rise_filt": 2.1e-3},
            {"p_raw": 96.0, "p_filt": None, "rise_raw": 1.1e-3, "rise_filt": 1.9e-3}]
    assert stress_report.spread(rows, default, "p_raw") == pytest.approx(0.09)
    assert stress_report.spread(rows, default, "p_filt") == pytest.approx(0.04)
    assert stress_report.spread([default], default, "p_raw") is None
    # rise_raw spreads 20 %, but 0.2 ms is within two samples of 0.2 ms: holds
    c = stress_report.claim(rows, default, sample=2e-4)
    assert c["holds"] and c["n"] == 3 and c["rise_raw"] == pytest.approx(0.2)
    # with 0.05 ms samples it does not
    assert not stress_report.claim(rows, default, sample=5e-5)["holds"]
    rows[1]["p_raw"] = 130.0
    assert not stress_report.claim(rows, default, sample=2e-4)["holds"]
    assert not stress_report.claim([default], default, sample=2e-4)["holds"]  # one run shows nothing


@pytest.mark.slow
def test_tiny_grid_maps_a_stable_run_and_a_blow_up(tmp_path, capsys):
    """cfl 0.25 (the default) and 4 on the flume at dx = 2 cm for 0.15 s, with the paper's
    density (no delta-SPH): the second takes time steps up to 16 times the stable acoustic one
    and must be stopped by sph.health. (With delta-SPH, the default, cfl = 4 to 16 runs to
    0.15 s: the force limit then binds at about 3 times the acoustic step.)"""
    out = tmp_path / "stress"
    argv = ["stress", "--case", "slope20_h5", "--grid", "cfl=0.25,4", "--set", "sph.dx=0.02",
            "--set", "run.t_end=0.15", "--set", "sph.density_diffusion=0", "--out", str(out),
            "--workers", "1"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "[2/2]" in printed and "blew up at t = " in printed
    with open(out / "stress_sph.csv") as f:
        rows = {r["label"]: r for r in csv.DictReader(f)}
    assert set(rows) == {"default", "cfl_4"}
    assert rows["default"]["status"] == "stable" and rows["default"]["t_fail"] == ""
    assert float(rows["default"]["front"]) > 0.45      # the front left the reservoir
    assert int(rows["default"]["steps"]) > 0
    bad = rows["cfl_4"]
    assert bad["status"] == "blew up" and 0 < float(bad["t_fail"]) < 0.15
    assert bad["criterion"] in ("non-finite", "density", "wall", "guard", "time step",
                                "energy")
    assert bad["message"].startswith("blow-up at step ") and bad["front"] == ""
    md = (out / "stress_sph.md").read_text()
    assert "| default | – | stable |" in md
    assert f"| cfl | 4 | blew up at t = {float(bad['t_fail']):.4g} s ({bad['criterion']}) |" in md
    assert "| cfl | 1 / 2 |" in md                     # the spread: one stable run of two
    assert "implicit viscous scheme" in md and "## The paper's claim" in md
    # a second stress run resumes: both outcomes are known, nothing runs again
    assert main(argv + ["--quiet"]) == 0
    with open(out / "stress_sph.csv") as f:
        again = {r["label"]: r for r in csv.DictReader(f)}
    assert again == rows
