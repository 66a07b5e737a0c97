"""The VOF section ``Xobs`` at the obstacle face: where its columns are, and what the reader
makes of hand-made probe output (no OpenFOAM needed)."""
from __future__ import annotations

import numpy as np
import pytest

from compare import cases
from compare.foam_adapter import to_params
from foam_cases import read_rows, write_case
from foam_cases.mesh import build_grid
from foam_cases.probes import OBSTACLE_SECTION, layout

pytestmark = pytest.mark.foam
DX = 0.025


def _layout(name: str, dx: float = DX) -> dict:
    p = to_params(cases.get(name, {"foam.dx": dx}))
    return layout(build_grid(p), p)


def test_h0_brackets_the_obstacle_position_with_two_columns():
    sen = _layout("slope20_h0")["sensors"]
    xo = sen["probes"][OBSTACLE_SECTION]
    assert xo["x"] == pytest.approx(1.0)
    left, right = sen["columns"][xo["left"]], sen["columns"][xo["right"]]
    # the mesh has a face at X_obs: centres half a cell either side, equal weights
    assert (left["x"], right["x"]) == pytest.approx((1.0 - DX / 2, 1.0 + DX / 2))
    assert xo["weight_right"] == pytest.approx(0.5)


def test_with_an_obstacle_the_upstream_column_alone():
    sen = _layout("slope20_h5")["sensors"]
    xo = sen["probes"][OBSTACLE_SECTION]
    assert xo["left"] == xo["right"] and xo["weight_right"] == 0.0
    assert sen["columns"][xo["left"]]["x"] == pytest.approx(1.0 - DX / 2)
    # the sensors keep their own columns
    assert [sen["probes"][f"X{i}"]["x"] for i in (1, 2, 3)] == [1.2, 1.5, 1.8]


def test_no_window_no_section():
    assert OBSTACLE_SECTION not in _layout("dambreak_water", 0.02)["sensors"]["probes"]


def _probe_file(path, times, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["# Probe 0 (0 0 0)", "#        Time"]
    lines += [f"{t:g}  " + "  ".join(r) for t, r in zip(times, rows)]
    path.write_text("\n".join(lines) + "\n")


def test_reader_gives_depth_and_velocity_at_the_obstacle_section(tmp_path):
    """Mud 4 cm deep moving at 1.5 m/s on the two columns either side of X_obs (h0)."""
    case_dir = tmp_path / "case"
    meta = write_case(to_params(cases.get("slope20_h0", {"foam.dx": DX})), case_dir)
    lay = meta["layout"]
    times = [0.1, 0.2]
    ys = np.array([pt[1] for pt in lay["sensors"]["points"]])
    # one cell (25 mm) full, the next 60 % full: depth 0.025 + 0.6 * 0.025 = 0.04 m
    alpha = np.where(ys < DX, 1.0, np.where(ys < 2 * DX, 0.6, 0.0))
    pp = tmp_path / "case" / "postProcessing"
    _probe_file(pp / "sensors" / "0" / "alpha.mud", times,
                [[f"{a:g}" for a in alpha * k] for k in (0.0, 1.0)])
    _probe_file(pp / "sensors" / "0" / "U", times,
                [["(1.5 0 0)"] * len(ys)] * 2)
    nf, nw = len(lay["front"]["points"]), len(lay["window"]["points"])
    _probe_file(pp / "front" / "0" / "alpha.mud", times, [["0"] * nf] * 2)
    for field in ("p", "alpha.mud"):
        _probe_file(pp / "window" / "0" / field, times, [["0"] * nw] * 2)
    got = {(q, pr): v for t, q, pr, v in read_rows(case_dir) if t == 0.2}
    assert got[("depth", OBSTACLE_SECTION)] == pytest.approx(0.04)
    assert got[("discharge", OBSTACLE_SECTION)] == pytest.approx(0.06)
    assert got[("velocity", OBSTACLE_SECTION)] == pytest.approx(1.5)
    assert got[("momentum", OBSTACLE_SECTION)] == pytest.approx(2000 * 0.06)
    # the sensors read the same columns' shape: unchanged by the new section
    assert got[("depth", "X1")] == pytest.approx(0.04)
