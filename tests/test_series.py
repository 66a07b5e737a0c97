"""Tidy series I/O (compare.series): CSV round trip, atomic writes, lookup sorted by time."""
import os
import stat

import numpy as np
import pytest

from compare import series as S
from compare.series import (HEADER, Series, atomic_write_text, read_csv, read_json, write_csv,
                            write_json)

ROWS = [(0.02, "depth", "X1", 0.012345678), (0.0, "depth", "X1", 0.0),
        (0.01, "depth", "X1", 0.0051), (0.01, "front", "bed", 0.45),
        (0.0, "front", "bed", 0.45), (1e-4, "pressure_max", "obstacle", -1234.5678)]


def test_csv_round_trip(tmp_path):
    s = Series.from_rows(ROWS)
    p = tmp_path / "series.csv"
    write_csv(p, s)
    assert p.read_text().splitlines()[0] == ",".join(HEADER)
    back = read_csv(p)
    assert len(back) == len(ROWS)
    assert back.quantity.tolist() == [r[1] for r in ROWS]
    assert back.probe.tolist() == [r[2] for r in ROWS]
    np.testing.assert_allclose(back.time, [r[0] for r in ROWS], rtol=1e-7)
    np.testing.assert_allclose(back.value, [r[3] for r in ROWS], rtol=1e-9)
    assert back.keys() == s.keys() == [("depth", "X1"), ("front", "bed"),
                                       ("pressure_max", "obstacle")]


def test_round_trip_of_awkward_values(tmp_path):
    s = Series.from_rows([(0.0, "a,b", 'p"q', np.nan), (1.0, "x", "y", np.inf),
                          (2.0, "x", "y", -0.0)])
    write_csv(tmp_path / "s.csv", s)
    back = read_csv(tmp_path / "s.csv")
    assert back.quantity.tolist() == ["a,b", "x", "x"] and back.probe[0] == 'p"q'
    assert np.isnan(back.value[0]) and back.value[1] == np.inf


def test_empty_series_round_trip(tmp_path):
    write_csv(tmp_path / "s.csv", Series.from_rows([]))
    assert len(read_csv(tmp_path / "s.csv")) == 0


def test_read_refuses_other_files(tmp_path):
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(ValueError, match="not a series file"):
        read_csv(tmp_path / "empty.csv")
    (tmp_path / "other.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a series file"):
        read_csv(tmp_path / "other.csv")


def test_get_sorts_by_time():
    s = Series.from_rows(ROWS)
    t, v = s.get("depth", "X1")
    assert t.tolist() == [0.0, 0.01, 0.02]
    assert v.tolist() == [0.0, 0.0051, 0.012345678]
    t, v = s.get("front", "bed")
    assert t.tolist() == [0.0, 0.01]
    t, v = s.get("depth", "bed")
    assert t.size == 0 and v.size == 0


def test_atomic_write_leaves_no_temp_files(tmp_path):
    p = tmp_path / "sub" / "series.csv"
    for i in range(3):
        write_csv(p, Series.from_rows(ROWS[: i + 1]))
    write_json(tmp_path / "sub" / "run.json", {"steps": 3})
    assert sorted(os.listdir(tmp_path / "sub")) == ["run.json", "series.csv"]
    assert len(read_csv(p)) == 3


def test_failed_write_keeps_the_old_file(tmp_path):
    p = tmp_path / "run.json"
    write_json(p, {"old": True})
    with pytest.raises(TypeError):
        write_json(p, {"bad": object()})  # not JSON: fails before any file is touched
    with pytest.raises(UnicodeEncodeError):
        atomic_write_text(p, "half written \udc80")  # fails while writing the temp file
    assert read_json(p) == {"old": True}
    assert os.listdir(tmp_path) == ["run.json"]


def test_written_files_honour_the_umask(tmp_path):
    p = tmp_path / "s.csv"
    write_csv(p, Series.from_rows(ROWS))
    mode = stat.S_IMODE(os.stat(p).st_mode)
    assert mode == S._FILE_MODE
    ref = tmp_path / "ref"
    ref.write_text("x")  # what open() gives
    assert mode == stat.S_IMODE(os.stat(ref).st_mode)


def test_json_takes_numpy_and_paths(tmp_path):
    p = tmp_path / "run.json"
    write_json(p, {"n": np.int64(3), "x": np.float32(0.5), "a": np.arange(3), "p": tmp_path})
    assert read_json(p) == {"n": 3, "x": 0.5, "a": [0, 1, 2], "p": str(tmp_path)}
