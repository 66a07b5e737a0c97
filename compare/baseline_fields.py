"""Field diagnostics for a stored VOF baseline, taken from a shorter rerun of its case.

A baseline keeps its series and metadata, not its fields, so a diagnostic of the written
fields added after it was made (``foam_cases.trapped_air``: mud riding on the air sealed
under the nappe) cannot be computed from it. interFoam on the same mesh and rank count is
deterministic (``tests/test_compare_reruns.py``), so a rerun of the baseline's case to an
earlier end time passes through the same states: this checks that its series repeats the
baseline's rows up to its end, then copies the diagnostic into the baseline's ``run.json``
with where it came from. The baseline's series and key are left as they are.

    python -m compare.baseline_fields CASE RUN_DIR    (RUN_DIR: <out>/<case>/foam)
"""
from __future__ import annotations

import argparse
import datetime as dt
import math
import sys
from pathlib import Path
from typing import Any

from .baseline import BaselineError, _checked_run, _stored_case, folder
from .series import read_csv, read_json, write_json

FIELD_KEYS = ("trapped_air",)  # run.json keys computed from the written fields
ROW_RTOL = 2e-8  # two units in the ninth significant digit of series.csv at most


def _rows(csv: Path) -> dict[tuple[float, str, str], float]:
    """series.csv's rows keyed by (time, quantity, probe)."""
    s = read_csv(csv)
    return dict(zip(zip(s.time.tolist(), s.quantity.tolist(), s.probe.tolist()),
                    s.value.tolist()))


def _departing_rows(run_csv: Path, base_csv: Path, t_end: float) -> int:
    """Rows of the rerun's series before its end time (the step that lands on it is not the
    baseline's) that the baseline lacks or holds another value in; raises if it has none.
    A probe the baseline does not have at all (added after it was made, as the obstacle
    section Xobs) is left out.

    Values agree to the last of their nine significant digits (``ROW_RTOL``): the obstacle
    force, summed from the window's samples by numpy, came back one unit off there in 11 of
    16,661 rows of a slope20_h5 rerun on another CPU, where every field value was the same."""
    run, base = _rows(run_csv), _rows(base_csv)
    probes = {k[1:] for k in base}
    early = [k for k in run if k[0] < t_end - 1e-9 and k[1:] in probes]
    if not early:
        raise BaselineError(f"{run_csv}: no rows to check against the baseline")
    return sum(k not in base or not math.isclose(base[k], run[k], rel_tol=ROW_RTOL,
                                                 abs_tol=1e-300)
               for k in early)


def add_field_diagnostics(name: str, run_dir: Path, root: Path | None = None
                          ) -> dict[str, Any]:
    """Copy ``FIELD_KEYS`` from the run in ``run_dir`` into the VOF baseline of case ``name``.

    The run must be the baseline's case but for a shorter ``run.t_end``, on the baseline's
    rank count, and repeat its series row for row (``_departing_rows``). Returns the
    baseline's new run.json.

    Raises
    ------
    BaselineError
        Another case, mesh or rank count, a longer run, a series that departs from the
        baseline's, or a run without the diagnostics.
    """
    run_dir = Path(run_dir)
    where = folder(name, "foam", root)
    base = read_json(where / "run.json")
    meta = read_json(run_dir / "run.json")
    if float(meta.get("t_end", 0.0)) > float(base["t_end"]):
        raise BaselineError(f"{run_dir} runs longer than the baseline ({meta['t_end']} s)")
    # the baseline's case with the run's end time: every other key must agree
    stored = _stored_case(base, where).with_overrides({"run.t_end": meta.get("t_end")})
    _checked_run(stored, "foam", run_dir)
    if meta.get("ranks") != base.get("ranks"):
        raise BaselineError(f"{run_dir} ran on {meta.get('ranks')} ranks, the baseline on "
                            f"{base.get('ranks')}: its states need not be the baseline's")
    bad = _departing_rows(run_dir / "series.csv", where / "series.csv", float(meta["t_end"]))
    if bad:
        raise BaselineError(f"{run_dir}: {bad} rows of its series differ from the baseline's")
    missing = [k for k in FIELD_KEYS if k not in meta]
    if missing:
        raise BaselineError(f"{run_dir}/run.json has no {', '.join(missing)}")
    for k in FIELD_KEYS:
        base[k] = {**meta[k], "from_rerun": {
            "t_end": meta["t_end"], "source": str(run_dir.resolve()),
            "added_utc": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")}}
    write_json(where / "run.json", base)
    return base


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m compare.baseline_fields")
    ap.add_argument("case")
    ap.add_argument("run_dir", type=Path)
    a = ap.parse_args(argv)
    try:
        doc = add_field_diagnostics(a.case, a.run_dir)
    except (BaselineError, OSError, ValueError, KeyError) as e:
        print(f"baseline_fields: error: {e}", file=sys.stderr)
        return 2
    print(f"baseline_fields: {a.case}: {', '.join(FIELD_KEYS)} added "
          f"({ {k: doc[k].get('max_share') for k in FIELD_KEYS} })")
    return 0


if __name__ == "__main__":
    sys.exit(main())
