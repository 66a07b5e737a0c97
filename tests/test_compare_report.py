"""Report rendering from small fake run folders (no solver)."""
import base64
import json
import re

import numpy as np
import pytest

from compare.cli import main
from compare.report import render
from sph.vtk import write_vtu

from compare_util import flume_series, write_run


@pytest.fixture
def run_dir(tmp_path):
    root = tmp_path / "runs" / "slope20_h5"
    write_run(root / "sph", "sph", flume_series(t_end=0.6, depth_scale=1.4))
    write_run(root / "foam", "foam", flume_series(t_end=0.8))
    x, y = np.meshgrid(np.linspace(0.3, 0.9, 30), np.linspace(0.0, 0.08, 8))
    x, y = x.ravel(), y.ravel()
    z = np.zeros_like(x)
    write_vtu(root / "sph" / "final.vtu", x, y, z, z, z + 2000, 2000 * 9.8 * (0.08 - y), z)
    cx, cy = np.meshgrid(np.arange(0.0025, 1.5, 0.005), np.arange(0.0025, 0.2, 0.005))
    alpha = ((cx < 1.0) & (cy < 0.06)).astype(float)
    np.savez(root / "foam" / "final_alpha.npz", x=cx.ravel(), y=cy.ravel(),
             alpha=alpha.ravel(), time=np.array(0.6), dx=np.array(0.005))
    return root


def test_report_files_and_contents(run_dir):
    doc = render(run_dir)
    rep = run_dir / "report"
    names = {p.name for p in rep.iterdir()}
    assert {"index.html", "report.md", "metrics.json", "front.png", "depth.png",
            "momentum.png", "integrated_momentum.png", "obstacle.png", "snapshot_0.png"} <= names
    # the 40 % deeper SPH flow fails the depth peaks; the verdict line names them
    by = {m["name"]: m for m in doc["comparison"]["metrics"]}
    assert by["depth.peak@X1"]["verdict"] == "fail"
    assert by["depth.peak@X1"]["diff"] == pytest.approx(0.4, rel=1e-6)
    assert "depth.peak@X1" in doc["verdict"]
    assert json.loads((rep / "metrics.json").read_text())["verdict"] == doc["verdict"]
    html = (rep / "index.html").read_text()
    imgs = re.findall(r'<img[^>]*src="([^"]+)"', html)
    assert len(imgs) == len([n for n in names if n.endswith(".png")])
    for src in imgs:  # self-contained: every image is an embedded, decodable PNG
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<link" not in html and "<script" not in html and 'src="http' not in html
    md = (rep / "report.md").read_text()
    for png in re.findall(r"\]\(([^)]+\.png)\)", md):
        assert (rep / png).is_file()
    for text in ("Parameter mapping", "Design summary", "safety coefficients", "2-5",
                 "k = P/(rho g h)", "alpha = P/(rho U^2)", "pressure.rise_time", "never gated",
                 "depth.peak@X1 | 0.056"):
        assert text in md, text
    assert "| fail |" in md and "<tr class=\"fail\">" in html


def test_one_code_only_renders_without_metrics(tmp_path):
    root = tmp_path / "slope20_h5"
    write_run(root / "sph", "sph", flume_series(t_end=0.5))
    doc = render(root)
    assert doc["comparison"] is None and "one code only" in doc["verdict"]
    assert (root / "report" / "front.png").is_file()


def test_rerender_replaces_the_report_whole(run_dir):
    render(run_dir)
    (run_dir / "report" / "stale.txt").write_text("old")
    render(run_dir)
    assert not (run_dir / "report" / "stale.txt").exists()
    assert not [p for p in run_dir.iterdir() if p.name.startswith(".report")]


def test_cli_report_and_its_bad_input(run_dir, tmp_path, capsys):
    assert main(["report", str(run_dir)]) == 0
    assert "report:" in capsys.readouterr().out
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["report", str(empty)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no sph/ or foam/ run" in err
    assert list(empty.iterdir()) == []
    assert main(["report", str(tmp_path / "missing")]) == 2


def test_dambreak_report_has_the_experiment(tmp_path):
    a, g = 0.05715, 9.81
    t = np.arange(0.0, 0.2, 0.002)
    T = t * np.sqrt(2 * g / a)
    rows = [(ti, "front", "bed", a * (1 + 0.5 * Ti ** 1.5)) for ti, Ti in zip(t, T)]
    rows += [(ti, "depth", "upstream", 2 * a * max(0.2, 1 - 0.2 * ti * np.sqrt(g / a)))
             for ti in t]
    from compare.series import Series
    root = tmp_path / "dambreak_water"
    write_run(root / "sph", "sph", Series.from_rows(rows), case_name="dambreak_water")
    doc = render(root)
    assert "front_rms_raw" in doc["experiment"]["sph"]
    assert "Martin & Moyce" in (root / "report" / "report.md").read_text()


def test_current_report_has_the_lubrication_theory(tmp_path):
    from compare import cases
    from compare.lubrication import of_case
    from compare.series import Series
    case = cases.get("current_newtonian")
    t = np.arange(0.0, 4.0, 0.05)
    ref = of_case(case, t)
    rows = [(ti, "front", "bed", 1.03 * f) for ti, f in zip(t, ref.front)]
    for i, xs in enumerate(case.sensors.x):  # the theory's own depth: no error
        rows += [(ti, "depth", f"X{i + 1}", float(np.interp(xs, ref.x, h)))
                 for ti, h in zip(t, ref.h)]
    root = tmp_path / "current_newtonian"
    write_run(root / "sph", "sph", Series.from_rows(rows), case_name="current_newtonian")
    doc = render(root)
    e = doc["theory"]["sph"]
    assert e["front_error_max"] == pytest.approx(0.03) and e["front_error_end"] == pytest.approx(0.03)
    assert e["depth_rms_X1"] < 1e-8 and e["depth_rms_X2"] < 1e-8  # series.csv rounding
    assert e["depth_rms_X3"] is None  # the theory's current reaches X3 at 4.5 s
    assert "Lubrication theory" in (root / "report" / "report.md").read_text()


def test_report_says_when_the_vof_bed_holds_air(tmp_path):
    root = tmp_path / "runs" / "slope20_h5"
    write_run(root / "sph", "sph", flume_series(t_end=0.6))
    air = {"columns": 300, "mean_bed_alpha": 0.78, "share_with_air": 0.9, "air_mm": 1.09}
    write_run(root / "foam", "foam", flume_series(t_end=0.6), bed_air=air)
    render(root)
    text = (root / "report" / "report.md").read_text()
    assert "holds air under 90 % of the mud's columns (mean alpha 0.78, 1.09 mm" in text
    write_run(root / "foam", "foam", flume_series(t_end=0.6),
              bed_air={**air, "share_with_air": 0.1})
    render(root)
    assert "holds air under" not in (root / "report" / "report.md").read_text()


def test_report_says_when_the_vof_mud_rode_on_trapped_air(tmp_path):
    root = tmp_path / "runs" / "slope20_h5"
    write_run(root / "sph", "sph", flume_series(t_end=0.6))
    air = {"times": [0.5, 1.0], "share": [0.06, 0.106], "air_l_per_m": [7.7, 7.6],
           "max_share": 0.106, "t_max": 1.0, "max_air_l_per_m": 7.7}
    write_run(root / "foam", "foam", flume_series(t_end=0.6), trapped_air=air)
    render(root)
    text = (root / "report" / "report.md").read_text()
    assert "at 1 s, 11 % of its mud rode on air trapped beneath it (up to 7.7 l/m" in text
    assert "max_share 0.106, t_max 1, max_air_l_per_m 7.7" in text  # the runs table
    write_run(root / "foam", "foam", flume_series(t_end=0.6),
              trapped_air={**air, "max_share": 0.01})
    render(root)
    assert "rode on air" not in (root / "report" / "report.md").read_text()


def test_design_summary_uses_the_reference_flows_beside_the_run(tmp_path, monkeypatch):
    import math

    from compare import pipeline
    monkeypatch.setattr(pipeline, "installed_openfoam", lambda: None)
    box = (lambda p: (lambda t: np.where(t >= 0.4, p, 0.0)))
    runs = tmp_path / "runs"
    for code in ("sph", "foam"):
        write_run(runs / "slope20_h0" / code, code, flume_series(pressure=box(1000.0)),
                  case_name="slope20_h0")
    write_run(runs / "slope20_h5" / "sph", "sph", flume_series(pressure=box(3000.0)))
    write_run(runs / "slope20_h5" / "foam", "foam", flume_series(pressure=box(2000.0)))
    doc = pipeline.render_report(runs / "slope20_h5")
    by = {m["name"]: m for m in doc["comparison"]["metrics"]}
    assert by["pressure.peak_over_pref"]["value"] == pytest.approx(3.0, rel=1e-6)
    assert by["pressure.peak_over_pref"]["reference"] == pytest.approx(2.0, rel=1e-6)
    assert by["pressure.peak_over_pth"]["value"] == pytest.approx(3000 / 8000, rel=1e-6)
    assert "from " + str(runs / "slope20_h0" / "sph") in doc["h0"]
    md = (runs / "slope20_h5" / "report" / "report.md").read_text()
    # h = 4 cm and U = 2 m/s through Xobs at the peak discharge of the h0 run
    k = 3000 / (2000 * 9.81 * math.cos(math.atan(0.2)) * 0.04)
    assert f"| SPH | 3000 | 1000 | 0.04 | 2 | 8000 | {k:.4g} | 0.375 | k within 2-5, alpha " \
           "below 2 (safety coefficients 2-5) |" in md
    assert "| paper (SPH) | – | – | – | – | – | – | 3.55 |" in md
    assert "peak / P_ref = 3.89" in md      # the paper's value for 20 %, 5 cm


def test_design_summary_without_the_reference_flows_says_why(tmp_path, monkeypatch):
    """No SPH h0 at hand, and a VOF h0 (as the stored baselines) without the Xobs section:
    no k, no alpha, each with its reason; P_ref still from the VOF window."""
    from compare import pipeline
    monkeypatch.setattr(pipeline, "installed_openfoam", lambda: None)
    box = (lambda p: (lambda t: np.where(t >= 0.4, p, 0.0)))
    runs = tmp_path / "runs"
    write_run(runs / "slope20_h0" / "foam", "foam",
              flume_series(pressure=box(1000.0), obstacle_section=False),
              case_name="slope20_h0")
    write_run(runs / "slope20_h5" / "sph", "sph", flume_series(pressure=box(3000.0)))
    write_run(runs / "slope20_h5" / "foam", "foam", flume_series(pressure=box(2000.0)))
    pipeline.render_report(runs / "slope20_h5")
    md = (runs / "slope20_h5" / "report" / "report.md").read_text()
    assert "| SPH | 3000 | – | – | – | – | – | – | no reference (h0) run at hand |" in md
    assert ("| VOF | 2000 | 1000 | – | – | – | – | – | P_th: the reference run has no "
            "section at X_obs") in md
    assert "SPH no run in " + str(runs / "slope20_h0" / "sph") in md


def test_damaged_or_disjoint_runs(tmp_path, capsys):
    root = tmp_path / "slope20_h5"
    write_run(root / "sph", "sph", flume_series(t_end=0.3))
    write_run(root / "foam", "foam", flume_series(t_end=0.8, t0=0.5))  # no common time
    doc = render(root)
    assert doc["comparison"] is None and "share no time" in doc["verdict"]
    (root / "sph" / "run.json").write_text("{broken")
    assert main(["report", str(root)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot read its runs" in err
