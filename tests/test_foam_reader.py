"""The reader's reductions on hand-made probe data (no OpenFOAM needed)."""
from __future__ import annotations

import numpy as np
import pytest

from foam_cases.reader import _front, _parse_probe_file, read_probes

pytestmark = pytest.mark.foam


def test_front_is_the_interpolated_half_crossing():
    x = np.array([0.005, 0.015, 0.025, 0.035])
    a = np.array([[1.0, 0.8, 0.2, 0.0]])
    # 0.8 at 0.015 and 0.2 at 0.025: 0.5 halfway
    assert _front(x, a, None, 0.04)[0] == pytest.approx(0.020)


def test_front_stops_at_the_obstacle_face_and_at_the_end():
    x = np.array([0.985, 0.995, 1.015, 1.025])  # a gap [1.0, 1.01] between 2nd and 3rd
    wet_to_face = np.array([[1.0, 0.9, 0.0, 0.0]])
    assert _front(x, wet_to_face, [1.0, 1.01], 1.03)[0] == 1.0
    over = np.array([[1.0, 1.0, 0.7, 0.1]])
    assert _front(x, over, [1.0, 1.01], 1.03)[0] == pytest.approx(1.015 + 0.2 / 0.6 * 0.01)
    assert _front(x, np.ones((1, 4)), [1.0, 1.01], 1.03)[0] == 1.03
    assert _front(x, np.zeros((1, 4)), None, 1.03)[0] == 0.0


def _write(path, times, values):
    lines = ["# Probe 0 (0 0 0)", "# Probe 1 (1 0 0)", "#       Probe   0   1", "#        Time"]
    lines += [f"{t:g}  " + "  ".join(f"({v} {2 * v} 0)" for v in row)
              for t, row in zip(times, values)]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


def test_restarts_are_merged_and_a_cut_line_is_dropped(tmp_path):
    fo = tmp_path / "postProcessing" / "sensors"
    _write(fo / "0" / "U", [0.1, 0.2, 0.3, 0.4], [[1, 2], [3, 4], [5, 6], [7, 8]])
    # the run was stopped after 0.4 and resumed from the write at 0.2
    _write(fo / "0.2" / "U", [0.3, 0.4, 0.5], [[50, 60], [70, 80], [90, 100]])
    with open(fo / "0.2" / "U", "a") as f:
        f.write("0.6  (1 2 0)  (3")  # killed while writing
    t, v = read_probes(tmp_path, "sensors", "U", 2)
    assert t.tolist() == [0.1, 0.2, 0.3, 0.4, 0.5]
    assert v.shape == (5, 2, 3)
    assert v[:, 0, 0].tolist() == [1, 3, 50, 70, 90]  # the restart supersedes after 0.2
    assert v[:, 1, 1].tolist() == [4, 8, 120, 160, 200]
    t1, v1 = _parse_probe_file(fo / "0" / "U")
    assert t1.tolist() == [0.1, 0.2, 0.3, 0.4] and v1.shape == (4, 6)
