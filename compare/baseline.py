"""Stored baselines: ``compare/baselines/<case>/<code>/{series.csv, run.json, baseline.json}``.

A baseline is keyed by a hash of what determines its results:

- VOF (``foam``): the physical sections and ``[foam]``, never ``[sph]``; plus the OpenFOAM
  version, checked separately so the message can say which of the two differs;
- SPH (``sph``): the physical sections and ``[sph]``.

Keys leave out what does not change a result: ``run.snapshot_interval`` (field dumps),
``foam.ranks`` and ``foam.write_interval`` (how a run is executed and how often full fields are
written), ``sph.threads``, ``sph.neighbour_skin`` and ``sph.reorder`` (they change only the
order of sums: ``tests/test_sph_verlet.py``), and for the VOF side ``run.t_end``: a baseline
run longer than the run it is compared with serves it over the common time (the comparison
says so).

The key is recomputed from the ``case_toml`` the adapters record in ``run.json``, so baselines
stored by another tool (``compare.foam_baselines``) are checked the same way. A baseline is
replaced atomically: the new folder is written beside the old one and renamed into place, so a
reader finds the old complete baseline or the new complete one (:mod:`compare.outdir`).
"""
from __future__ import annotations

import datetime as dt
import hashlib
import json
import os
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import outdir
from .case import PHYSICAL_SECTIONS, Case, CaseError, loads
from .series import Series, atomic_copy, read_csv, read_json, write_json

# the store; COMPARE_BASELINES points elsewhere (a scratch store for trials and tests)
BASELINES = Path(os.environ.get("COMPARE_BASELINES") or Path(__file__).parent / "baselines")
CODES = ("sph", "foam")
IGNORED = {"run": ("snapshot_interval",), "foam": ("ranks", "write_interval"),
           "sph": ("threads", "neighbour_skin", "reorder")}
IGNORED_FOAM_ONLY = {"run": ("t_end",)}


class BaselineError(CaseError):
    """A baseline that is missing or was made with another case (one line, exit 2)."""


def _keyed(case: Case, code: str) -> dict[str, dict[str, Any]]:
    """The sections (and keys) a baseline of ``code`` is keyed on."""
    if code not in CODES:
        raise CaseError(f"unknown code {code!r} (known: {', '.join(CODES)})")
    out = {}
    for sec in PHYSICAL_SECTIONS + (code,):
        drop = set(IGNORED.get(sec, ())) | (set(IGNORED_FOAM_ONLY.get(sec, ()))
                                            if code == "foam" else set())
        out[sec] = {k: v for k, v in case.data[sec].items() if k not in drop}
    return out


def key(case: Case, code: str) -> str:
    """The baseline key of a case for one code (16 hex digits)."""
    blob = json.dumps(_keyed(case, code), sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def differences(a: Case, b: Case, code: str, limit: int = 4) -> str:
    """The first keyed values that differ between two cases, as ``sec.key a != b``."""
    ka, kb = _keyed(a, code), _keyed(b, code)
    diffs = [f"{s}.{k} {ka[s].get(k)!r} != {kb[s].get(k)!r}"
             for s in ka for k in sorted(set(ka[s]) | set(kb[s]))
             if ka[s].get(k) != kb[s].get(k)]
    more = f" (+{len(diffs) - limit} more)" if len(diffs) > limit else ""
    return "; ".join(diffs[:limit]) + more


@dataclass
class Baseline:
    """A loaded baseline: its folder, series, run metadata and the case it was made with."""

    path: Path
    code: str
    series: Series
    meta: dict[str, Any]
    case: Case

    @property
    def t_end(self) -> float:
        return float(self.meta.get("t_end", self.case.run.t_end))


def folder(case_name: str, code: str, root: Path | None = None) -> Path:
    return (root or BASELINES) / case_name / code


def _stored_case(run_json: dict[str, Any], where: Path) -> Case:
    text = run_json.get("case_toml")
    if not text:
        raise BaselineError(f"baseline {where} has no case_toml in run.json: cannot check it")
    try:
        return loads(text, source=str(where / "run.json"))
    except CaseError as e:
        raise BaselineError(f"baseline {where}: its case no longer validates ({e})") from None


def load(case: Case, code: str, root: Path | None = None,
         openfoam_version: str | None = None) -> Baseline:
    """The stored baseline of ``case`` for ``code``, checked against the case.

    Parameters
    ----------
    case : Case
        The case to compare with (its name selects the folder).
    code : {"sph", "foam"}
    root : Path, optional
        Baseline store (default ``compare/baselines``).
    openfoam_version : str, optional
        The installed OpenFOAM version; a VOF baseline made with another version is refused.
        None (OpenFOAM not installed): the version cannot be checked and is not.

    Raises
    ------
    BaselineError
        Missing, unreadable, or made with another case definition or OpenFOAM version.
    """
    where = folder(case.name, code, root)
    if not (where / "run.json").is_file() or not (where / "series.csv").is_file():
        raise BaselineError(f"no {code} baseline for {case.name} in {where} "
                            f"(run `compare baseline update --case {case.name} --code {code}`)")
    try:
        meta = read_json(where / "run.json")
        series = read_csv(where / "series.csv")
    except (OSError, ValueError) as e:
        raise BaselineError(f"baseline {where} cannot be read: {e}") from None
    stored = _stored_case(meta, where)
    if key(stored, code) != key(case, code):
        raise BaselineError(f"the {code} baseline of {case.name} was made with another case "
                            f"definition: {differences(stored, case, code)} "
                            f"(baseline != this run)")
    made = meta.get("openfoam_version")
    if code == "foam" and openfoam_version and made and made != openfoam_version:
        raise BaselineError(f"the foam baseline of {case.name} was made with OpenFOAM {made}, "
                            f"this machine has {openfoam_version} (use --fresh to rerun)")
    return Baseline(where, code, series, meta, stored)


def _checked_run(case: Case, code: str, run_dir: Path) -> dict[str, Any]:
    """``run.json`` of a finished run folder, refused unless it is a ``code`` run of
    ``case`` (by key)."""
    meta = read_json(run_dir / "run.json")
    if meta.get("code") != code:
        raise BaselineError(f"{run_dir} holds a {meta.get('code')} run, not {code}")
    made = _stored_case(meta, run_dir)
    if key(made, code) != key(case, code):
        raise BaselineError(f"{run_dir} was run with another case definition: "
                            f"{differences(made, case, code)}")
    return meta


def _write_run(dest: Path, run_dir: Path, record_name: str, record: dict[str, Any]) -> None:
    """series.csv and run.json of ``run_dir`` plus ``record`` (as ``record_name``) in
    ``dest``: locked, written aside, swapped in whole."""
    with outdir.writing(dest) as tmp:
        atomic_copy(run_dir / "series.csv", tmp / "series.csv")
        atomic_copy(run_dir / "run.json", tmp / "run.json")
        write_json(tmp / record_name, {
            **record, "stored_utc": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
            "source": str(run_dir.resolve()), "code_version": code_version()})


def store(case: Case, code: str, run_dir: Path, overrides: dict[str, Any] | None = None,
          root: Path | None = None) -> Path:
    """Copy a finished run (``series.csv``, ``run.json``) into the store, atomically.

    ``baseline.json`` records the key, the overrides of the named case it was made with (so
    ``compare regress`` can rebuild it), the time and the source folder.
    """
    run_dir = Path(run_dir)
    meta = _checked_run(case, code, run_dir)
    dest = folder(case.name, code, root)
    _write_run(dest, run_dir, "baseline.json", {
        "case": case.name, "code": code, "key": key(case, code), "overrides": overrides or {},
        "t_end": meta.get("t_end"), "openfoam_version": meta.get("openfoam_version")})
    return dest


def store_rank_run(case: Case, run_dir: Path, root: Path | None = None) -> Path:
    """Store a finished VOF rerun of a baseline's case, on any rank count, beside the
    baseline as ``foam_np<ranks>/`` (series.csv, run.json, rerun.json: when, on which CPU,
    from where), atomically; it times the baseline's run on that many ranks and shows what
    the rank count changes. The baseline itself is left as it is."""
    run_dir = Path(run_dir)
    meta = _checked_run(case, "foam", run_dir)
    if float(meta["t_end"]) < case.run.t_end:
        raise BaselineError(f"{run_dir} has a shorter t_end ({meta['t_end']} s) than the "
                            f"{case.name} baseline's case ({case.run.t_end} s)")
    dest = folder(case.name, "foam", root).with_name(f"foam_np{int(meta['ranks'])}")
    _write_run(dest, run_dir, "rerun.json", {
        "case": case.name, "ranks": meta["ranks"], "wall_time_s": meta["wall_time_s"],
        "cpu": cpu_model(), "cores": os.cpu_count()})
    return dest


def cpu_model(cpuinfo: str | None = None) -> str:
    """The CPU's model name with its family and model numbers, from ``cpuinfo`` (by default
    /proc/cpuinfo, Linux), or '' where it does not say. Virtual machines may show a bare "AMD
    EPYC" for several generations (family 23 is Zen 2, 25 Zen 3): the numbers tell them
    apart."""
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text()
        except OSError:
            return ""
    fields: dict[str, str] = {}
    for line in cpuinfo.splitlines():
        key, _, value = line.partition(":")
        key = key.strip()
        if key in ("model name", "cpu family", "model") and key not in fields:
            fields[key] = value.strip()
        if not line.strip() and fields:  # the first processor's block is enough
            break
    name = fields.get("model name", "")
    if name and "cpu family" in fields:
        name += f" (family {fields['cpu family']}, model {fields.get('model', '?')})"
    return name


def replace_dir(new: Path, dest: Path) -> None:
    """Put the complete folder ``new`` in place of ``dest`` (:func:`compare.outdir.swap_in`)."""
    outdir.swap_in(new, dest)


def code_version() -> dict[str, Any]:
    """The git commit of the package and whether its solver folders had uncommitted changes
    when a baseline was stored (None outside a git checkout)."""
    repo = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True,
                              text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "sph", "foam_cases",
                                "compare"], cwd=repo, capture_output=True, text=True,
                               timeout=10)
    except (OSError, subprocess.SubprocessError):
        return {"commit": None}
    if head.returncode != 0:
        return {"commit": None}
    changed = [ln[3:] for ln in dirty.stdout.splitlines() if ln[3:].endswith(".py")]
    return {"commit": head.stdout.strip(), "uncommitted": changed}


def overrides_of(path: Path) -> dict[str, Any]:
    """The named-case overrides a baseline was stored with (empty when unknown)."""
    p = Path(path) / "baseline.json"
    return read_json(p).get("overrides", {}) if p.is_file() else {}
