"""Air in interFoam's bed row under the mud: a diagnostic of the final field.

Where the front of a VOF current has run over the dry no-slip bed, the first row of cells
keeps air (alpha 0.6-0.9; docs/front_lag.md, sections 3b and 6), and the mud slides on it as
on a slip length of a few millimetres. The flume's VOF front leads SPH's on that account, and
a slow Newtonian current at 5 mm cells leads lubrication theory by 10 %
(tests/test_foam_current.py). This measures it in a run's last field, so that the run's
metadata and report say when the VOF reference carries it.
"""
from __future__ import annotations

from typing import Any

import numpy as np

AIR_ALPHA = 0.9  # a bed cell under the mud with less mud than this holds air


def bed_air(fields: dict[str, np.ndarray], wet_cells: float = 2.0) -> dict[str, Any]:
    """Air in the bed cells (those touching y = 0) of the columns holding more than
    ``wet_cells`` cells of mud (sum of alpha times the cell height).

    ``fields``: x, y (cell centres), height and alpha, as ``reader.final_alpha`` returns
    them. Returns the number of such columns, the mean alpha of their bed cells, the share
    of them whose bed cell holds air (alpha < ``AIR_ALPHA``) and the mean air thickness
    (1 - alpha) times the cell height, in mm; counts of zero and None values when no column
    holds that much mud.
    """
    x, y = np.asarray(fields["x"], float), np.asarray(fields["y"], float)
    a, hgt = np.asarray(fields["alpha"], float), np.asarray(fields["height"], float)
    cols, inv = np.unique(np.round(x, 9), return_inverse=True)
    depth = np.bincount(inv, weights=a * hgt, minlength=len(cols))
    bed = np.abs(y - hgt / 2) < 1e-6 * np.maximum(hgt, 1e-12)
    cell_of = np.full(len(cols), -1)
    cell_of[inv[bed]] = np.flatnonzero(bed)
    wet = (cell_of >= 0) & (depth > wet_cells * np.where(cell_of >= 0, hgt[cell_of], np.inf))
    if not wet.any():
        return {"columns": 0, "mean_bed_alpha": None, "share_with_air": None,
                "air_mm": None}
    ab, hb = a[cell_of[wet]], hgt[cell_of[wet]]
    return {"columns": int(wet.sum()), "mean_bed_alpha": float(ab.mean()),
            "share_with_air": float(np.mean(ab < AIR_ALPHA)),
            "air_mm": float(1e3 * np.mean((1.0 - np.clip(ab, 0.0, 1.0)) * hb))}
