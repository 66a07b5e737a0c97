"""Run the reference VOF results and store them as baselines (series.csv + run.json).

``python -m compare.foam_baselines --runs DIR [--np 2] [--deadline HH:MM] CASE ...`` runs each
named case at its reference mesh (``foam.dx`` of the case file, 5 mm) to its ``t_end`` (10 s),
one at a time, stores ``series.csv`` and ``run.json`` in ``compare/baselines/<case>/foam/``
(with ``baseline.json``, through :func:`compare.baseline.store`) and commits those files
alone. A case whose estimated run time (the longest so far, or
``--estimate``) would pass the deadline (UTC) is not started.

With ``--rerun`` each case is run again as its baseline was, on ``--np`` ranks, and stored
beside the baseline in ``foam_np<N>/`` (:func:`compare.baseline.store_rank_run`), which
``compare bench`` reports as the VOF time to solution on that many ranks; the baseline is
kept.
"""
from __future__ import annotations

import argparse
import datetime as dt
import subprocess
import sys
import time
from pathlib import Path

from . import baseline, cases
from .foam_adapter import run_case
from .series import read_json

BASELINES = baseline.BASELINES


def _commit(paths: list[Path], message: str, repo: Path) -> None:
    """Commit only ``paths`` (other staged work in the tree is left alone)."""
    rel = [str(p.relative_to(repo)) for p in paths]
    for attempt in range(30):
        if not (repo / ".git" / "index.lock").exists():
            add = subprocess.run(["git", "add", *rel], cwd=repo, capture_output=True)
            if add.returncode == 0:
                done = subprocess.run(["git", "commit", "-q", "-m", message, "--", *rel],
                                      cwd=repo, capture_output=True, text=True)
                if done.returncode == 0:
                    return
                print(f"git commit failed: {done.stderr.strip()}", file=sys.stderr)
        time.sleep(2 + attempt)
    print(f"could not commit {rel}", file=sys.stderr)


def store(case: cases.Case, run_dir: Path) -> list[Path]:
    """Store a finished run with :func:`compare.baseline.store` (series.csv, run.json with the
    wall time and ranks, baseline.json with the key); returns the files to commit."""
    dest = baseline.store(case, "foam", run_dir, overrides={})
    return [dest / "series.csv", dest / "run.json", dest / "baseline.json"]


def store_rerun(case: cases.Case, run_dir: Path) -> list[Path]:
    """Store a finished rerun beside the baseline; returns the files to commit."""
    dest = baseline.store_rank_run(case, run_dir)
    return [dest / "series.csv", dest / "run.json", dest / "rerun.json"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m compare.foam_baselines")
    ap.add_argument("cases", nargs="+")
    ap.add_argument("--runs", type=Path, required=True, help="folder for the run folders")
    ap.add_argument("--np", type=int, default=2, dest="ranks")
    ap.add_argument("--deadline", help="HH:MM UTC: do not start a case that cannot finish")
    ap.add_argument("--estimate", type=float, default=900.0, help="s, first-case estimate")
    ap.add_argument("--no-commit", action="store_true")
    ap.add_argument("--rerun", action="store_true",
                    help="store beside the baseline as foam_np<N>/ (timing), keep the baseline")
    ap.add_argument("--t-end", type=float, help="testing only: shorter runs (not baselines)")
    ap.add_argument("--dx", type=float, help="testing only: another mesh (not baselines)")
    args = ap.parse_args(argv)
    repo = Path(__file__).resolve().parent.parent
    done_walls = [read_json(p)["wall_time_s"] for p in BASELINES.glob("*/foam/run.json")]
    estimate = max([w * 1.1 for w in done_walls] or [args.estimate])
    for name in args.cases:
        now = dt.datetime.now(dt.timezone.utc)
        if args.deadline:
            hh, mm = map(int, args.deadline.split(":"))
            deadline = now.replace(hour=hh, minute=mm, second=0, microsecond=0)
            if now + dt.timedelta(seconds=estimate) > deadline:
                print(f"{name}: not started (estimate {estimate / 60:.0f} min would pass "
                      f"{args.deadline} UTC)", flush=True)
                continue
        overrides: dict[str, object] = {"foam.ranks": args.ranks}
        if args.t_end is not None:
            overrides["run.t_end"] = args.t_end
        if args.dx is not None:
            overrides["foam.dx"] = args.dx
        case = cases.get(name, overrides)
        out = args.runs / name / "foam"
        print(f"{now:%H:%M:%S} {name}: start (dx {case.foam.dx}, t_end {case.run.t_end}, "
              f"{args.ranks} ranks)", flush=True)
        meta = run_case(case, out, progress=False, resume=False)
        estimate = max(estimate, meta["wall_time_s"] * 1.1)
        print(f"{dt.datetime.now(dt.timezone.utc):%H:%M:%S} {name}: done in "
              f"{meta['wall_time_s'] / 60:.1f} min, {meta['steps']} steps", flush=True)
        if args.t_end is not None or args.dx is not None:
            continue  # a test run is not a baseline
        what = "rerun of the VOF reference" if args.rerun else "VOF reference"
        paths = (store_rerun if args.rerun else store)(cases.get(name), out)
        if not args.no_commit:
            _commit(paths, f"baselines: {name} {what} ({case.foam.dx * 1000:g} mm, "
                    f"{case.run.t_end:g} s, {meta['wall_time_s'] / 60:.1f} min on "
                    f"{meta['ranks']} ranks)", repo)
    return 0


if __name__ == "__main__":
    sys.exit(main())
