"""foam_cases.bed_air on made-up fields: air in the bed row under the mud, and only there."""
import numpy as np
import pytest

from foam_cases.bed_air import bed_air


def _fields(bed_alpha, depth_cells=6, cell=0.005, nx=40, ny=20):
    x, y = np.meshgrid((np.arange(nx) + 0.5) * cell, (np.arange(ny) + 0.5) * cell)
    alpha = (y < depth_cells * cell).astype(float)
    alpha[0, :] = bed_alpha  # the bed row
    alpha[:, nx // 2:] = 0.0  # the dry half of the flume
    return {"x": x.ravel(), "y": y.ravel(), "alpha": alpha.ravel(),
            "height": np.full(x.size, cell)}


def test_air_in_the_bed_row_under_the_mud():
    r = bed_air(_fields(0.8))
    assert r["columns"] == 20  # the wet half only
    assert r["mean_bed_alpha"] == pytest.approx(0.8)
    assert r["share_with_air"] == 1.0
    assert r["air_mm"] == pytest.approx(1.0)  # 0.2 of a 5 mm cell


def test_no_air_and_no_mud():
    r = bed_air(_fields(1.0))
    assert r["mean_bed_alpha"] == pytest.approx(1.0) and r["share_with_air"] == 0.0
    assert r["air_mm"] == pytest.approx(0.0)
    dry = _fields(0.0, depth_cells=0)
    dry["alpha"][:] = 0.0
    assert bed_air(dry) == {"columns": 0, "mean_bed_alpha": None, "share_with_air": None,
                            "air_mm": None}


def test_a_thin_film_is_not_counted():
    # 1.5 cells of mud: below the 2-cell depth that makes a column "under the mud"
    assert bed_air(_fields(1.0, depth_cells=1))["columns"] == 0
