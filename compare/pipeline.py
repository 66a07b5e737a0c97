"""The end-to-end commands behind the CLI: compare a case, update baselines, check regressions.

``compare_case`` is ``compare run`` without ``--code``: run SPH, take the VOF side from the
stored baseline when it matches (else, with ``fresh``, run interFoam), then write the report.
``regress`` reruns the SPH side of a stored SPH baseline and compares it with that baseline
(tolerances ``[self]``) and with the VOF baseline (``[cross]``).
"""
from __future__ import annotations

import re
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from . import baseline as B
from . import cases, outdir
from .case import Case, CaseError, from_dict, loads
from .metrics import Comparison, compare, load_tolerances
from .series import Series, atomic_copy, read_csv, read_json, write_json

Runner = Callable[..., dict[str, Any]]


def sph_runner() -> Runner:
    from .sph_adapter import run_case
    return run_case


def foam_runner() -> Runner:
    from .foam_adapter import check_available, run_case
    check_available()
    return run_case


def installed_openfoam() -> str | None:
    """The installed OpenFOAM version, or None when OpenFOAM is not installed."""
    try:
        from .foam_adapter import check_available
        return check_available()
    except (CaseError, ImportError):
        return None


def copy_baseline(base: B.Baseline, dest: Path) -> None:
    """Put a stored baseline into a run folder as if it had run there (marked as such);
    the folder is replaced whole (:func:`compare.outdir.writing`)."""
    with outdir.writing(dest) as work:
        atomic_copy(base.path / "series.csv", work / "series.csv")
        meta = dict(base.meta)
        meta["from_baseline"] = str(base.path)
        write_json(work / "run.json", meta)


def h0_case(case: Case) -> Case | None:
    """The reference flow (no obstacle) of a case: the same case with obstacle height 0."""
    if not case.has_obstacle:
        return None
    name = re.sub(r"_h[0-9]+$", "_h0", case.name)
    name = name if name != case.name else f"{case.name}_h0"
    data = {s: dict(v) for s, v in case.data.items()}
    data["obstacle"]["height"] = 0.0
    data["case"]["name"] = name
    return from_dict(data)


def _sibling(ref: Case, code: str, case_dir: Path) -> tuple[Series | None, str]:
    """The h0 run of ``code`` beside ``case_dir`` (``<out>/<h0 case>/<code>``) if it matches."""
    sib = Path(case_dir).parent / ref.name / code
    if not (sib / "run.json").is_file():
        return None, f"no run in {sib}"
    made = loads(read_json(sib / "run.json")["case_toml"])
    if B.key(made, code) != B.key(ref, code):
        return None, f"{sib} has other settings ({B.differences(made, ref, code)})"
    return read_csv(sib / "series.csv"), f"from {sib}"


def h0_references(cases_: dict[str, Case], case_dir: Path, openfoam: str | None
                  ) -> tuple[Series | None, Series | None, str]:
    """The reference flows (h0) of each code and a note on where they came from.

    Each code's h0 is its own case with obstacle height 0: a matching run beside
    ``case_dir`` (as ``compare sweep`` leaves them), else, for VOF, the stored baseline.
    """
    found: dict[str, Series | None] = {"sph": None, "foam": None}
    notes = []
    for code, case in cases_.items():
        ref = h0_case(case)
        if ref is None:
            return None, None, "not needed (no obstacle)"
        found[code], note = _sibling(ref, code, case_dir)
        if found[code] is None and code == "foam":
            try:
                base = B.load(ref, "foam", openfoam_version=openfoam)
                found[code], note = base.series, f"from baseline {base.path}"
            except B.BaselineError as e:
                note = f"{note}; {e}"
        notes.append(f"{code.upper() if code == 'sph' else 'VOF'} {note}")
    return found["sph"], found["foam"], "; ".join(notes)


def render_report(case_dir: Path) -> dict[str, Any]:
    """Re-render ``<case_dir>/report`` from the runs already there."""
    from .report import load_runs, render
    try:
        runs = load_runs(Path(case_dir))
    except (OSError, ValueError, KeyError) as e:  # a damaged run.json or series.csv
        raise CaseError(f"{case_dir}: cannot read its runs ({type(e).__name__}: {e})") from None
    if not runs:
        raise CaseError(f"{case_dir} holds no sph/ or foam/ run to report on")
    s_h0, f_h0, note = h0_references({c: r.case for c, r in runs.items()}, case_dir,
                                     installed_openfoam())
    return render(case_dir, s_h0, f_h0, note)


def compare_case(case: Case, root: Path, fresh: bool, progress: bool, resume: bool,
                 case_fresh: Case | None = None) -> int:
    """``compare run`` with both sides: SPH run, VOF baseline (or an OpenFOAM run), report.

    ``case`` is the case with the VOF side as stored (``--dx`` set the SPH spacing only);
    ``case_fresh`` the case to run when OpenFOAM runs (``--dx`` then sets both codes). The VOF
    side comes from the baseline when it matches; with ``fresh``, or when no baseline matches
    and OpenFOAM is installed, interFoam runs; with neither, the command stops (exit 2)
    before anything is written.
    """
    openfoam = installed_openfoam()
    base = None
    if not fresh:
        try:
            base = B.load(case, "foam", openfoam_version=openfoam)
        except B.BaselineError as e:
            if openfoam is None:
                raise B.BaselineError(f"{e}; OpenFOAM is not installed to run it instead"
                                      ) from None
            print(f"note: {e}: running OpenFOAM instead", file=sys.stderr)
    if base is None:
        case = case_fresh or case
        foam_run = foam_runner()  # exit 2 now if OpenFOAM is missing
    elif base.t_end < case.run.t_end:
        print(f"note: the VOF baseline ends at {base.t_end:g} s; the comparison stops there",
              file=sys.stderr)
    meta = sph_runner()(case, root / "sph", progress=progress, resume=resume)
    print(f"sph: {case.name} done in {meta['wall_time_s']:.1f} s -> {root / 'sph'}")
    if base is None:
        m = foam_run(case, root / "foam", progress=progress, resume=resume)
        print(f"foam: {case.name} done in {m['wall_time_s']:.1f} s -> {root / 'foam'}")
    else:
        copy_baseline(base, root / "foam")
        print(f"foam: {case.name} from baseline {base.path} "
              f"(OpenFOAM {base.meta.get('openfoam_version')}, dx {base.meta.get('dx')} m)")
    doc = render_report(root)
    print(f"report: {root / 'report' / 'index.html'} ({doc['verdict']})")
    return 0


def update_baseline(case: Case, code: str, overrides: dict[str, Any],
                    from_dir: Path | None, progress: bool) -> Path:
    """Run ``code`` on ``case`` (or take the finished run in ``from_dir``) and store it."""
    if from_dir is not None:
        if not (from_dir / "run.json").is_file():
            raise CaseError(f"{from_dir} holds no finished run (no run.json)")
        return B.store(case, code, from_dir, overrides)
    runner = sph_runner() if code == "sph" else foam_runner()
    with tempfile.TemporaryDirectory(prefix=f"baseline-{case.name}-") as tmp:
        runner(case, Path(tmp) / code, progress=progress, resume=False)
        return B.store(case, code, Path(tmp) / code, overrides)


@dataclass
class Regression:
    """Outcome of one case's regression check."""

    case: str
    self_check: Comparison
    cross_new: Comparison | None = None
    cross_old: Comparison | None = None
    notes: list[str] = field(default_factory=list)

    def regressions(self) -> list[str]:
        """Metrics that moved beyond the [self] tolerance, or that passed against VOF with the
        baseline SPH run and fail with the new one."""
        out = [f"self {m.name}" for m in self.self_check.failed()]
        if self.cross_new is not None and self.cross_old is not None:
            old = self.cross_old.by_name()
            out += [f"vof {m.name}" for m in self.cross_new.metrics
                    if m.verdict == "fail" and old.get(m.name) is not None
                    and old[m.name].verdict == "pass"]
        return out


def regress_case(name: str, workdir: Path, progress: bool) -> Regression:
    """Rerun the SPH baseline of ``name`` and compare (see :class:`Regression`)."""
    where = B.folder(name, "sph")
    if not (where / "run.json").is_file():
        raise B.BaselineError(f"no sph baseline for {name} in {where} "
                              f"(run `compare baseline update --case {name} --code sph`)")
    case = cases.get(name, B.overrides_of(where))
    old = B.load(case, "sph")  # refuses a baseline made with another case definition
    vof = None
    notes = []
    try:
        vof = B.load(case, "foam", openfoam_version=installed_openfoam())
    except B.BaselineError as e:
        notes.append(f"no VOF comparison: {e}")
    out = workdir / name / "sph"
    sph_runner()(case, out, progress=progress, resume=False)
    new = read_csv(out / "series.csv")
    r = Regression(name, compare(new, old.series, case, load_tolerances("self"),
                                 labels=("new SPH", "baseline SPH")), notes=notes)
    if vof is not None:
        cross = load_tolerances("cross")
        r.cross_new = compare(new, vof.series, case, cross)
        r.cross_old = compare(old.series, vof.series, case, cross)
    return r


def _f(v: Any) -> str:
    return "-" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v)


def print_regression(r: Regression, file=None) -> None:
    """The table: metric, value, baseline, tolerance, verdict (SPH and VOF references)."""
    file = file or sys.stdout
    print(f"== {r.case}", file=file)
    head = f"{'metric':36s} {'value':>11s} {'baseline':>11s} {'diff':>10s} {'tol':>8s}  verdict"
    for title, comp in (("against the last SPH baseline", r.self_check),
                        ("against the VOF baseline", r.cross_new)):
        if comp is None:
            continue
        print(f"-- {title}\n{head}", file=file)
        for m in comp.metrics:
            print(f"{m.name:36s} {_f(m.value):>11s} {_f(m.reference):>11s} {_f(m.diff):>10s} "
                  f"{_f(m.tolerance):>8s}  {m.verdict}", file=file)
    for n in r.notes:
        print(f"note: {n}", file=file)
    bad = r.regressions()
    print(f"{r.case}: " + (f"REGRESSION in {', '.join(bad)}" if bad else "no regression"),
          file=file)
