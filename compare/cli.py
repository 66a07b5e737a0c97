"""Command line: ``compare cases``, ``compare run``, ``compare report``, ``compare baseline
update``, ``compare regress``, ``compare sweep``, ``compare stress``, ``compare bench``
(``compare.bench``).

``compare run`` without ``--code`` is the comparison: SPH runs, the VOF side comes from the
stored baseline when it matches the case (else, or with ``--fresh``, OpenFOAM runs; without
OpenFOAM a missing or mismatched baseline is an error), then the report is written.
``--code sph|foam|both`` runs codes alone. Every bad input (case file, option,
geometry, missing OpenFOAM, missing or mismatched baseline, an existing result, a result
folder another run is writing) ends with one line on stderr and exit status 2, before anything
is written. A run that starts and then fails (:class:`compare.failure.RunFailed`) ends with
one line naming the criterion and the time, then its details, and exit status 3.
``compare regress`` exits 1 on a regression.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any, Sequence

from . import cases, outdir
from .case import Case, CaseError, load, parse_override
from .failure import RunFailed

EXIT_BAD_INPUT = 2
EXIT_RUN_FAILED = 3  # a run that started and failed (blow-up, solver error): not bad input
CODES = ("sph", "foam")
DEFAULT_CASE = "slope20_h5"


class UsageError(Exception):
    """A bad option (one line, exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, no usage dump
        raise UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="compare", description="SPH vs VOF mudflow verification harness")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)

    c = sub.add_parser("cases", help="list the named cases")
    c.add_argument("--show", metavar="NAME", help="print the full TOML of a case")

    r = sub.add_parser("run", help="run a case with one or both codes")
    src = r.add_mutually_exclusive_group()
    # default None, not the name: argparse misses --case X --case-file Y when X *is* the default
    # string object (as in main(["run", "--case", "slope20_h5", ...]) called from Python)
    src.add_argument("--case", default=None, help=f"named case (default {DEFAULT_CASE})")
    src.add_argument("--case-file", type=Path, help="your own case TOML")
    r.add_argument("--code", choices=CODES + ("both",), default=None,
                   help="run one code alone (default: compare SPH with the VOF baseline)")
    r.add_argument("--fresh", action="store_true",
                   help="compare: run OpenFOAM even when a stored VOF baseline matches")
    r.add_argument("--dx", type=float, help="resolution of each code run (m); when the VOF "
                   "side comes from its baseline, the SPH spacing only")
    r.add_argument("--t-end", type=float, help="simulated time (s)")
    r.add_argument("--np", type=int, dest="ranks", help="MPI ranks for OpenFOAM")
    r.add_argument("--out", type=Path, default=Path("runs"), help="output folder (default runs)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case key, e.g. fluid.yield_stress=50")
    r.add_argument("--force", action="store_true", help="replace an existing result")
    r.add_argument("--resume", action="store_true", help="continue an interrupted run")
    r.add_argument("--probes", help="with --code sph: evaluate only these probe kinds, "
                   "comma-separated (front, upstream, sensors, obstacle)")
    r.add_argument("--quiet", action="store_true", help="no progress line")

    rep = sub.add_parser("report", help="re-render the report of an existing run folder")
    rep.add_argument("dir", type=Path, help="<out>/<case> folder holding sph/ and/or foam/")

    b = sub.add_parser("baseline", help="manage stored baselines")
    bsub = b.add_subparsers(dest="action", parser_class=_Parser)
    bu = bsub.add_parser("update", help="run a case (or take a finished run) and store it")
    bu.add_argument("--case", required=True, help="named case")
    bu.add_argument("--code", choices=CODES, default="sph")
    bu.add_argument("--from", dest="from_dir", type=Path,
                    help="store this finished run folder (<out>/<case>/<code>) instead")
    bu.add_argument("--dx", type=float, help="resolution of the code (m)")
    bu.add_argument("--t-end", type=float, help="simulated time (s)")
    bu.add_argument("--np", type=int, dest="ranks", help="MPI ranks for OpenFOAM")
    bu.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    bu.add_argument("--quiet", action="store_true", help="no progress line")

    w = sub.add_parser("sweep", help="run the paper's Tables 1 and 2 for both codes (dask)")
    w.add_argument("--slopes", default="10,20", help="comma-separated slopes (%%)")
    w.add_argument("--heights", default="0,1,2,3,4,5", help="obstacle heights (cm)")
    w.add_argument("--code", default="sph,foam", help="codes, comma-separated")
    w.add_argument("--dx", type=float, help="resolution of each code run (m)")
    w.add_argument("--t-end", type=float, help="simulated time (s)")
    w.add_argument("--np", type=int, dest="ranks", help="MPI ranks per OpenFOAM case")
    w.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    w.add_argument("--out", type=Path, default=Path("runs"), help="output folder")
    w.add_argument("--fresh", action="store_true", help="run OpenFOAM even with a baseline")
    w.add_argument("--scheduler", help="address of an existing dask scheduler")
    w.add_argument("--workers", type=int, help="local workers (default: one per core)")
    w.add_argument("--quiet", action="store_true", help="no progress lines")

    s = sub.add_parser("stress", help="numerical choices one at a time: stability map and "
                       "sensitivity (compare.stress)")
    s.add_argument("--case", default=DEFAULT_CASE, help=f"named case (default {DEFAULT_CASE})")
    s.add_argument("--quick", action="store_true", help="dx = 1 cm, 1 s of flow, fewer values")
    s.add_argument("--code", choices=CODES, default="sph", help="sph (default) or foam")
    s.add_argument("--grid", action="append", default=[], metavar="FACTOR=V1,V2",
                   help="run only these factors, with these values (repeatable)")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case key of every run")
    s.add_argument("--out", type=Path, help="output folder (default runs/<case>/stress)")
    s.add_argument("--workers", type=int, help="local dask workers (default: one per core)")
    s.add_argument("--quiet", action="store_true", help="no progress lines")

    g = sub.add_parser("regress", help="rerun SPH baselines and compare (exit 1 on regression)")
    g.add_argument("--case", action="append", default=[], help="named case (repeatable; "
                   "default: every case with an SPH baseline)")
    g.add_argument("--work", type=Path, help="folder for the reruns (default: a temporary one)")
    g.add_argument("--quiet", action="store_true", help="no progress line")
    bench = sub.add_parser("bench", help="SPH throughput, PySPH side by side, run time vs "
                           "error: BENCHMARKS.md + CSV")
    bench.add_argument("--quick", action="store_true", help="fewer repeats, short runs, no "
                       "10 s time to solution")
    bench.add_argument("--out", type=Path, help="output folder (default: the repo root)")
    bench.add_argument("--parts", help="comma-separated: cost,pysph,specialise,solution,error")
    bench.add_argument("--sizes", help="fluid particle counts of the cost part, comma-separated")
    bench.add_argument("--threads", help="thread counts, comma-separated (default 1,2)")
    bench.add_argument("--repeats", type=int, help="timed repeats per measurement")
    bench.add_argument("--cost-runs", type=int, dest="cost_runs",
                       help="child processes per configuration of the cost part (default 3)")
    bench.add_argument("--vof-run", action="append", default=[], type=Path,
                       help="a VOF run folder of another mesh for the error part (repeatable)")
    bench.add_argument("--pysph-python", help="python of the PySPH virtual environment")
    return p


def overrides_of(args: argparse.Namespace, codes: tuple[str, ...] = CODES) -> dict[str, Any]:
    """The dotted-key overrides of --dx (for ``codes``), --t-end, --np and --set."""
    overrides: dict[str, Any] = {}
    if getattr(args, "dx", None) is not None:
        for code in codes:
            overrides[f"{code}.dx"] = args.dx
    if getattr(args, "t_end", None) is not None:
        overrides["run.t_end"] = args.t_end
    if getattr(args, "ranks", None) is not None:
        overrides["foam.ranks"] = args.ranks
    for item in args.set:
        key, value = parse_override(item)
        overrides[key] = value
    return overrides


def resolve_case(args: argparse.Namespace, dx_codes: tuple[str, ...] = CODES) -> Case:
    """The case named or given, with --dx (for ``dx_codes``), --t-end, --np and --set."""
    overrides = overrides_of(args, dx_codes)
    if args.case_file is not None:
        return load(args.case_file, overrides)
    return cases.get(args.case if args.case is not None else DEFAULT_CASE, overrides)


def _safe_name(name: str) -> str:
    if (not name or any(ch in name for ch in "/\\") or any(ord(ch) < 32 or ord(ch) == 127
                                                          for ch in name)
            or name in (".", "..") or len(name) > 100):
        raise CaseError(f"case name {name!r} cannot be used as a folder name")
    return name


def _check_writable(target: Path) -> None:
    """Refuse (exit 2, nothing written) an output path that cannot become a folder."""
    try:
        _check_writable_path(target)
    except (OSError, ValueError) as e:  # name too long, embedded NUL, ...
        raise CaseError(f"output path {str(target)!r} cannot be used: "
                        f"{getattr(e, 'strerror', None) or e}") from None


def _check_writable_path(target: Path) -> None:
    p = target
    while not p.exists():
        if p.is_symlink():  # a dangling link
            raise CaseError(f"output path {p} is a broken symbolic link")
        if p.parent == p:
            return
        p = p.parent
    if not p.is_dir():
        raise CaseError(f"output path {p} exists and is not a folder")
    if not os.access(p, os.W_OK | os.X_OK):
        raise CaseError(f"output folder {p} is not writable")


def cmd_cases(args: argparse.Namespace) -> int:
    if args.show:
        print(cases.get(args.show).to_toml(), end="")
        return 0
    for name in cases.names():
        print(f"{name:20s} {cases.get(name).data['case']['description']}")
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    if args.code is None:
        return cmd_compare(args)
    if args.fresh:
        raise UsageError("--fresh applies to the comparison (no --code)")
    if args.probes is not None and args.code != "sph":
        raise UsageError("--probes applies to --code sph")
    case = resolve_case(args)
    if args.probes is not None:
        from .sph_adapter import probes_of
        args.probes = tuple(k.strip() for k in args.probes.split(",") if k.strip())
        probes_of(case, args.probes)  # an unknown kind: exit 2 before anything is written
    codes = CODES if args.code == "both" else (args.code,)
    root = args.out / _safe_name(case.name)
    for code in codes:
        target = root / code
        _check_writable(target)
        if (target / "run.json").exists() and not (args.force or args.resume):
            raise CaseError(f"{target} already holds a result (use --force to replace it)")
    runners = [_runner(code) for code in codes]  # fails (exit 2) before anything is written
    with outdir.locked(*(root / code for code in codes)):
        return _run_codes(args, case, root, codes, runners)


def _run_codes(args: argparse.Namespace, case: Case, root: Path, codes: tuple[str, ...],
               runners: list) -> int:
    for code in codes:  # again under the lock: another run may have finished meanwhile
        if (root / code / "run.json").exists() and not (args.force or args.resume):
            raise CaseError(f"{root / code} already holds a result (use --force to replace it)")
    for code, runner in zip(codes, runners):
        extra = {"probes": args.probes} if code == "sph" and args.probes is not None else {}
        meta = runner(case, root / code, progress=not args.quiet, resume=args.resume, **extra)
        print(f"{code}: {case.name} done in {meta['wall_time_s']:.1f} s -> {root / code}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from .pipeline import compare_case
    # the VOF side comes from its baseline unless OpenFOAM runs: --dx then sets SPH only
    case = resolve_case(args, CODES if args.fresh else ("sph",))
    case_fresh = resolve_case(args, CODES)
    root = args.out / _safe_name(case.name)
    for part in ("sph", "foam", "report"):
        _check_writable(root / part)
        done = (root / part / "run.json").exists() or (part == "report" and
                                                        (root / part).exists())
        if done and not (args.force or args.resume):
            raise CaseError(f"{root / part} already holds a result (use --force to replace "
                            "it or --resume to continue)")
    with outdir.locked(*(root / part for part in ("sph", "foam", "report"))):
        return compare_case(case, root, fresh=args.fresh, progress=not args.quiet,
                            resume=args.resume, case_fresh=case_fresh)


def cmd_report(args: argparse.Namespace) -> int:
    from .pipeline import render_report
    d = args.dir
    if not d.is_dir():
        raise CaseError(f"{d} is not a run folder")
    with outdir.locked(d / "report"):
        doc = render_report(d)
    print(f"report: {d / 'report' / 'index.html'} ({doc['verdict']})")
    return 0


def cmd_baseline(args: argparse.Namespace) -> int:
    from .pipeline import update_baseline
    if args.action != "update":
        raise UsageError("baseline: expected `update`")
    overrides = overrides_of(args, (args.code,))
    case = cases.get(args.case, overrides)
    if args.from_dir is None:
        _runner(args.code)  # exit 2 now if OpenFOAM is missing
    dest = update_baseline(case, args.code, overrides, args.from_dir, progress=not args.quiet)
    print(f"baseline: {case.name} {args.code} -> {dest}")
    return 0


def cmd_regress(args: argparse.Namespace) -> int:
    import tempfile

    from . import baseline
    from .pipeline import print_regression, regress_case
    names = args.case or sorted(p.parent.parent.name
                               for p in baseline.BASELINES.glob("*/sph/run.json"))
    if not names:
        raise CaseError("no SPH baselines to check (compare baseline update --case NAME)")
    for n in names:
        cases.get(n)  # unknown names: exit 2 before anything runs
    bad = []
    with tempfile.TemporaryDirectory(prefix="regress-") as tmp:
        work = args.work or Path(tmp)
        for n in names:
            r = regress_case(n, work, progress=not args.quiet)
            print_regression(r)
            bad += r.regressions()
    return 1 if bad else 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from . import sweep
    slopes = sweep.parse_list(args.slopes, "slopes")
    heights = sweep.parse_list(args.heights, "heights")
    codes = [c.strip() for c in args.code.split(",") if c.strip()]
    bad = [c for c in codes if c not in CODES]
    if bad or not codes:
        raise UsageError(f"--code expects sph and/or foam, got {args.code!r}")
    if args.workers is not None and args.workers < 1:
        raise UsageError("--workers must be at least 1")
    names = sweep.case_names(slopes, heights)
    overrides = overrides_of(args)
    for n in names:  # every case validates (with the overrides) before anything runs
        cases.get(n, overrides)
        _check_writable(args.out / n)
    if "foam" in codes and args.fresh:
        _runner("foam")
    recs = sweep.run_sweep(names, codes, args.out, overrides, fresh=args.fresh,
                           scheduler=args.scheduler, workers=args.workers,
                           progress=not args.quiet)
    dest = sweep.write_tables(args.out, sweep.tabulate(args.out, slopes, heights, codes))
    failed = [r for r in recs if r["status"] == "failed"]
    print(f"sweep: {len(recs) - len(failed)} of {len(recs)} runs finished; tables in {dest}")
    return 1 if failed else 0


def cmd_stress(args: argparse.Namespace) -> int:
    from . import stress
    if args.workers is not None and args.workers < 1:
        raise UsageError("--workers must be at least 1")
    grid = stress.parse_grid(args.grid, args.code)
    base = overrides_of(args)
    stress.plan(args.case, args.code, args.quick, grid, base)  # every variant validates
    out = args.out if args.out is not None else Path("runs") / _safe_name(args.case) / "stress"
    _check_writable(out)
    if args.code == "foam":
        _runner("foam")
    cmd = "compare " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["stress"] else ""
    md = stress.run_stress(args.case, args.code, args.quick, out, grid or None, base,
                           args.workers, progress=not args.quiet, command=cmd)
    print(f"stress: {md} and {md.with_suffix('.csv')}")
    return 1 if "| error: " in md.read_text() else 0


def _runner(code: str):
    if code == "sph":
        from .sph_adapter import run_case
        return run_case
    from .foam_adapter import check_available, run_case
    check_available()
    return run_case


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return EXIT_BAD_INPUT
        if args.command == "cases":
            return cmd_cases(args)
        if args.command == "report":
            return cmd_report(args)
        if args.command == "baseline":
            return cmd_baseline(args)
        if args.command == "regress":
            return cmd_regress(args)
        if args.command == "sweep":
            return cmd_sweep(args)
        if args.command == "stress":
            return cmd_stress(args)
        if args.command == "bench":
            from .bench import cmd_bench
            return cmd_bench(args)
        return cmd_run(args)
    except (CaseError, UsageError) as e:
        msg = " ".join(str(e).split())  # one line, whatever user text the message quotes
        print(f"compare: error: {msg}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RunFailed as e:
        print(f"compare: run failed: {e.reason}", file=sys.stderr)
        if e.details:
            print(e.details, file=sys.stderr)
        return EXIT_RUN_FAILED
    except KeyboardInterrupt:
        print("compare: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
