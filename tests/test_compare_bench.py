"""`compare bench` (compare.bench): a tiny configuration runs end to end and writes a
well-formed table and CSV; bad options are refused. No timing is checked here (benchmarks
measure speed, tests do not)."""
import csv
import math

import pytest

from compare.cli import main


def test_bad_options_are_refused(tmp_path, capsys):
    for argv in (["--parts", "cost,nope"], ["--sizes", "0"], ["--sizes", "a,b"],
                 ["--threads", "64"], ["--repeats", "0"], ["--vof-run", str(tmp_path)]):
        rc = main(["bench", "--quick", "--out", str(tmp_path / "out"), *argv])
        out, err = capsys.readouterr()
        assert rc == 2, argv
        assert len(err.strip().splitlines()) == 1 and "error" in err, argv
        assert not (tmp_path / "out").exists(), argv


@pytest.mark.slow
def test_tiny_quick_bench_writes_table_and_csv(tmp_path, capsys):
    out = tmp_path / "bench"
    rc = main(["bench", "--quick", "--parts", "cost,pysph", "--sizes", "150", "--threads", "1",
               "--repeats", "1", "--pysph-python", str(tmp_path / "no-venv" / "python"),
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
    with open(out / "benchmarks" / "benchmarks.csv", newline="") as f:
        table = list(csv.DictReader(f))
    cost = [r for r in table if r["quantity"] == "ns_per_particle_step"]
    assert {r["config"].split(";")[-1] for r in cost} == {"explicit", "implicit"}
    for r in cost:
        lo, med, hi = float(r["min"]), float(r["median"]), float(r["max"])
        assert math.isfinite(med) and 0 < lo <= med <= hi
