"""Air trapped under interFoam's mud: a diagnostic of the written fields.

Mud that jumps the obstacle lands beyond it and seals the air under its nappe. In a 2D
incompressible two-phase model that air can leave only by rising through the mud (in a real
flume it may also escape past the nappe's edges; how much of it one would keep is not known
here), so for a second or two the mud past the obstacle slides on an air layer a centimetre
or two thick, far faster than on the no-slip bed (docs/front_lag.md, section 3: on slope20_h5 at
5 mm cells, 26 % of the mud past the obstacle at 1 s, 21 % at 2 s). The VOF front then runs
ahead of a single-phase model's for a reason that is not the mud's rheology. This measures it
in each written field, so that the run's metadata and report say when the VOF reference
carries it.

A mud cell (alpha > ``MUD``) rides on air when some cell below it in its column holds air
(alpha < ``AIR``). The bed row's air (``foam_cases.bed_air``: alpha 0.6-0.9 under the
front) stays above ``AIR``, so it is not counted here.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .reader import alpha_at, write_times

MUD, AIR = 0.5, 0.1


def air_under_mud(fields: dict[str, np.ndarray]) -> dict[str, float]:
    """Mud riding on air in one field.

    ``fields``: x, y (cell centres), width, height and alpha, as ``reader.alpha_at`` returns
    them (columns are the cells of one x, bottom to top). Returns the mud volume and the part
    of it riding on air, and the air volume under the mud (cells below alpha ``AIR`` beneath a
    column's highest mud cell), all in litres per metre of width.
    """
    x, y = np.asarray(fields["x"], float), np.asarray(fields["y"], float)
    a = np.asarray(fields["alpha"], float)
    area = np.asarray(fields["width"], float) * np.asarray(fields["height"], float)
    cols, inv = np.unique(np.round(x, 9), return_inverse=True)
    order = np.lexsort((y, inv))  # column by column, bottom to top
    inv_o, a_o, area_o = inv[order], a[order], area[order]
    starts = np.flatnonzero(np.r_[True, np.diff(inv_o) != 0])
    # lowest alpha at or below each cell of its column: a running minimum restarted per column
    low = np.empty_like(a_o)
    for s, e in zip(starts, np.r_[starts[1:], len(a_o)]):
        low[s:e] = np.minimum.accumulate(a_o[s:e])
    riding = (a_o > MUD) & (low < AIR)
    # the highest mud cell of each column: air below it is under the mud
    rank = np.arange(len(a_o)) - np.repeat(starts, np.diff(np.r_[starts, len(a_o)]))
    top = np.full(len(cols), -1)
    np.maximum.at(top, inv_o, np.where(a_o > MUD, rank, -1))
    under = (a_o < AIR) & (rank < top[inv_o])
    return {"mud_l_per_m": 1e3 * float((a_o * area_o).sum()),
            "riding_l_per_m": 1e3 * float((a_o * area_o)[riding].sum()),
            "air_l_per_m": 1e3 * float(((1.0 - a_o) * area_o)[under].sum())}


def trapped_air(case_dir: str | Path) -> dict[str, Any]:
    """:func:`air_under_mud` at every written time of a run (reconstructed or only in its
    processor folders), and its largest share of the mud riding on air, with the time.

    Returns ``times``, ``share`` (riding / mud at each), ``air_l_per_m``, ``max_share``,
    ``t_max`` and ``max_air_l_per_m``; None values when no field past t = 0 is written.
    """
    times, share, air = [], [], []
    for t in write_times(case_dir):
        f = alpha_at(case_dir, t) if t > 0.0 else None  # the initial field: no flow yet
        if f is None:
            continue
        r = air_under_mud(f)
        times.append(t)
        share.append(r["riding_l_per_m"] / r["mud_l_per_m"] if r["mud_l_per_m"] > 0 else 0.0)
        air.append(r["air_l_per_m"])
    if not times:
        return {"times": [], "share": [], "air_l_per_m": [], "max_share": None,
                "t_max": None, "max_air_l_per_m": None}
    k = int(np.argmax(share))
    return {"times": times, "share": share, "air_l_per_m": air, "max_share": share[k],
            "t_max": times[k], "max_air_l_per_m": max(air)}
