"""Command line: ``compare cases``, ``compare run``.

Every bad input (case file, option, geometry, missing OpenFOAM) ends with one line on stderr and
exit status 2, before anything is written.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any, Sequence

from . import cases
from .case import Case, CaseError, load, parse_override

EXIT_BAD_INPUT = 2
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
    r.add_argument("--code", choices=CODES + ("both",), default="sph")
    r.add_argument("--dx", type=float, help="resolution of each code run (m)")
    r.add_argument("--t-end", type=float, help="simulated time (s)")
    r.add_argument("--np", type=int, dest="ranks", help="MPI ranks for OpenFOAM")
    r.add_argument("--out", type=Path, default=Path("runs"), help="output folder (default runs)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case key, e.g. fluid.yield_stress=50")
    r.add_argument("--force", action="store_true", help="replace an existing result")
    r.add_argument("--resume", action="store_true", help="continue an interrupted run")
    r.add_argument("--quiet", action="store_true", help="no progress line")
    return p


def resolve_case(args: argparse.Namespace) -> Case:
    """The case named or given, with --dx, --t-end, --np and --set applied."""
    overrides: dict[str, Any] = {}
    if getattr(args, "dx", None) is not None:
        overrides["sph.dx"] = args.dx
        overrides["foam.dx"] = args.dx
    if getattr(args, "t_end", None) is not None:
        overrides["run.t_end"] = args.t_end
    if getattr(args, "ranks", None) is not None:
        overrides["foam.ranks"] = args.ranks
    for item in args.set:
        key, value = parse_override(item)
        overrides[key] = value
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
    case = resolve_case(args)
    codes = CODES if args.code == "both" else (args.code,)
    root = args.out / _safe_name(case.name)
    for code in codes:
        target = root / code
        _check_writable(target)
        if (target / "run.json").exists() and not (args.force or args.resume):
            raise CaseError(f"{target} already holds a result (use --force to replace it)")
    runners = [_runner(code) for code in codes]  # fails (exit 2) before anything is written
    for code, runner in zip(codes, runners):
        meta = runner(case, root / code, progress=not args.quiet, resume=args.resume)
        print(f"{code}: {case.name} done in {meta['wall_time_s']:.1f} s -> {root / code}")
    return 0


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
        return cmd_run(args)
    except (CaseError, UsageError) as e:
        msg = " ".join(str(e).split())  # one line, whatever user text the message quotes
        print(f"compare: error: {msg}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("compare: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
