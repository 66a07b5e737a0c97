"""foam_cases.trapped_air on made-up fields: mud riding on an air layer is counted, the bed
row's air and the air above the mud are not."""
import numpy as np
import pytest

from foam_cases.trapped_air import air_under_mud
from foam_util import needs_foam

CELL = 0.005


def _fields(alpha_of_row, nx=10, ny=20):
    """Columns of ``ny`` cells; ``alpha_of_row(j)`` fills row j (0 = bed) of every column.
    Cells are listed in a scrambled order: the diagnostic must not rely on the mesh's."""
    x, y = np.meshgrid((np.arange(nx) + 0.5) * CELL, (np.arange(ny) + 0.5) * CELL)
    alpha = np.array([[alpha_of_row(j)] * nx for j in range(ny)], dtype=float)
    p = np.random.default_rng(1).permutation(x.size)
    return {"x": x.ravel()[p], "y": y.ravel()[p], "alpha": alpha.ravel()[p],
            "width": np.full(x.size, CELL), "height": np.full(x.size, CELL)}


def test_mud_on_an_air_layer():
    # bed film (rows 0-1), air (rows 2-3), mud (rows 4-9), air above
    r = air_under_mud(_fields(lambda j: 1.0 if j < 2 or 4 <= j < 10 else 0.0))
    cell_l = 1e3 * CELL * CELL * 10  # one row of the 10 columns, l/m
    assert r["mud_l_per_m"] == pytest.approx(8 * cell_l)
    assert r["riding_l_per_m"] == pytest.approx(6 * cell_l)
    assert r["air_l_per_m"] == pytest.approx(2 * cell_l)


def test_bed_row_air_and_air_above_are_not_trapped():
    # the bed cell holds some air (alpha 0.7, as interFoam's under a front), mud above it
    r = air_under_mud(_fields(lambda j: 0.7 if j == 0 else (1.0 if j < 8 else 0.0)))
    assert r["riding_l_per_m"] == 0.0 and r["air_l_per_m"] == 0.0
    assert r["mud_l_per_m"] > 0.0


def test_partly_filled_cells_count_by_their_alpha():
    # a thin air layer (alpha 0.05) under a mud cell at alpha 0.8: the air counts 0.95 of
    # its cell, the mud 0.8 of its own
    r = air_under_mud(_fields(lambda j: {0: 1.0, 1: 0.05, 2: 0.8}.get(j, 0.0)))
    cell_l = 1e3 * CELL * CELL * 10
    assert r["riding_l_per_m"] == pytest.approx(0.8 * cell_l)
    assert r["air_l_per_m"] == pytest.approx(0.95 * cell_l)


def test_no_mud():
    r = air_under_mud(_fields(lambda j: 0.0))
    assert r == {"mud_l_per_m": 0.0, "riding_l_per_m": 0.0, "air_l_per_m": 0.0}


@pytest.fixture(scope="module")
def flume_runs(tmp_path_factory):
    """slope20_h5 and slope20_h0 with interFoam at 1 cm, 1.5 s, 2 ranks (about 25 s each),
    fields written every 0.5 s."""
    from compare.cli import main
    out = tmp_path_factory.mktemp("trapped")
    for name in ("slope20_h5", "slope20_h0"):
        assert main(["run", "--case", name, "--code", "foam", "--dx", "0.01", "--t-end", "1.5",
                     "--np", "2", "--out", str(out), "--quiet"]) == 0
    return out


@pytest.mark.foam
@needs_foam
def test_the_obstacle_traps_air_under_the_vof_mud_and_the_bare_bed_does_not(flume_runs):
    """The mud that jumps the 5 cm obstacle (front there at about 0.4 s) lands beyond it and
    seals the air under its nappe; without the obstacle no air gets under the mud. Measured
    here: slope20_h5 6.2 / 10.6 / 7.4 % of the mud at 0.5 / 1 / 1.5 s (7.7 l/m of air),
    slope20_h0 at most 0.2 %; docs/front_lag.md section 3 found the same contrast in the 5 mm
    reference's fields with a script of its own."""
    from compare.report import TRAPPED_AIR_WARN
    from compare.series import read_json
    h5 = read_json(flume_runs / "slope20_h5" / "foam" / "run.json")["trapped_air"]
    h0 = read_json(flume_runs / "slope20_h0" / "foam" / "run.json")["trapped_air"]
    assert h5["times"] == h0["times"] == [0.5, 1.0, 1.5]
    assert h5["max_share"] > 2 * TRAPPED_AIR_WARN and 0.5 < h5["t_max"] <= 1.5
    assert h5["max_air_l_per_m"] > 3.0
    assert h0["max_share"] < 0.01 and h0["max_air_l_per_m"] < 1.0
