"""The cross-code verification report of one run folder ``<out>/<case>/``.

Reads ``sph/`` and ``foam/`` (each ``series.csv`` + ``run.json``; the VOF side may be a copy of
a stored baseline), computes the metrics, and writes ``report/``: ``index.html`` (self-contained,
PNGs embedded as base64), ``report.md`` (the Markdown twin, linking the PNG files beside it),
the PNGs and ``metrics.json``. The folder is written aside and replaced as a whole, under a
lock (:func:`compare.outdir.writing`), so a reader never sees half a report.
"""
from __future__ import annotations

import base64
import datetime as dt
import html
import math
from pathlib import Path
from typing import Any

from . import design
from . import lubrication
from . import snapshots
from . import outdir, plots
from .case import Case, loads
from .experiments import martin_moyce_errors
from .metrics import FILTER_WINDOW, Comparison, compare, load_tolerances
from .series import Series, atomic_write_text, read_csv, read_json, write_json

CODES = ("sph", "foam")
BED_AIR_WARN = 0.25  # share of the mud's columns: at 1 cm the slow current had 20 % (front +2 %)
# share of the flume's mud riding on trapped air at a written time (foam_cases.trapped_air):
# interFoam's slope20_h5 reaches 10.6 % at 1 s on 1 cm cells (4.3 % on 2 cm cells, too coarse
# to hold the 1-2 cm layer), slope20_h0 0.2 % at most
TRAPPED_AIR_WARN = 0.05
NAMES = {"sph": "SPH", "foam": "VOF"}  # which VOF solver: the runs table (foam.solver)


class Run:
    """One code's results in a run folder."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.series: Series = read_csv(self.path / "series.csv")
        self.meta: dict[str, Any] = read_json(self.path / "run.json")
        self.case: Case = loads(self.meta["case_toml"], source=str(self.path / "run.json"))


def load_runs(case_dir: Path) -> dict[str, Run]:
    """The codes present in ``case_dir`` (a folder with ``run.json`` and ``series.csv``)."""
    return {c: Run(case_dir / c) for c in CODES
            if (case_dir / c / "run.json").is_file() and (case_dir / c / "series.csv").is_file()}


def render(case_dir: Path, sph_h0: Series | None = None, foam_h0: Series | None = None,
           h0_notes: str = "") -> dict[str, Any]:
    """Write ``<case_dir>/report/`` and return the metrics document (also metrics.json).

    Parameters
    ----------
    case_dir : Path
        ``<out>/<case>`` holding ``sph/`` and/or ``foam/``.
    sph_h0, foam_h0 : Series, optional
        The reference flows (h0) of each code, for the peak ratios and the design summary.
    h0_notes : str
        Where the reference flows came from (or why they are missing), shown in the report.
    """
    case_dir = Path(case_dir)
    runs = load_runs(case_dir)
    if not runs:
        raise FileNotFoundError(f"{case_dir} holds no sph/ or foam/ run (series.csv + run.json)")
    case = (runs.get("sph") or runs["foam"]).case
    comp: Comparison | None = None
    why_not = ""
    if len(runs) == 2:
        try:
            comp = compare(runs["sph"].series, runs["foam"].series, case,
                           load_tolerances("cross"), sph_h0, foam_h0)
        except ValueError as e:  # e.g. the two runs share no time
            why_not = str(e)
    doc: dict[str, Any] = {
        "case": case.name, "generated_utc": _now(),
        "codes": {c: _run_summary(r) for c, r in runs.items()},
        "comparison": comp.as_dict() if comp else None,
        "verdict": _overall(comp, why_not), "h0": h0_notes,
        "experiment": _experiment(runs, case), "theory": _theory(runs, case)}
    with outdir.writing(case_dir / "report") as tmp:
        figs = _figures(runs, case, tmp)
        write_json(tmp / "metrics.json", doc)
        sections = _sections(runs, case, comp, doc)
        atomic_write_text(tmp / "report.md", _markdown(case, sections, figs))
        atomic_write_text(tmp / "index.html", _html(case, sections, figs, tmp))
    return doc


def _now() -> str:
    return dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")


def _overall(comp: Comparison | None, why_not: str = "") -> str:
    if comp is None:
        return f"no comparison ({why_not or 'one code only'})"
    failed = comp.failed()
    n_pass = sum(m.verdict == "pass" for m in comp.metrics)
    return (f"{len(failed)} failed, {n_pass} passed" +
            (f": {', '.join(m.name for m in failed)}" if failed else ""))


def _run_summary(r: Run) -> dict[str, Any]:
    m = r.meta
    keys = ("code", "dx", "t_end", "wall_time_s", "steps", "fluid_particles_initial",
            "fluid_particles_final", "ghost_particles_last", "cells", "ranks", "threads",
            "binding_limit", "particle_steps_per_s", "openfoam_version", "foamlib_version",
            "versions", "from_baseline")
    return {k: m[k] for k in keys if k in m}


def _each_code(runs: dict[str, Run], errors_of: Any) -> dict[str, Any]:
    """``errors_of(series, case)`` of each code's run; a run it cannot judge gets its
    reason (``{"error": ...}``)."""
    out = {}
    for c, r in runs.items():
        try:
            out[c] = errors_of(r.series, r.case)
        except ValueError as e:
            out[c] = {"error": str(e)}
    return out


def _experiment(runs: dict[str, Run], case: Case) -> dict[str, Any] | None:
    """Each code's errors against Martin & Moyce (1952), for the water column."""
    if case.name != "dambreak_water":
        return None
    return _each_code(runs, martin_moyce_errors)


def _theory(runs: dict[str, Run], case: Case) -> dict[str, Any] | None:
    """Each code's errors against the lubrication current, for the cases it is the
    reference of (compare.lubrication)."""
    if case.name not in lubrication.CASES:
        return None
    return _each_code(runs, lambda series, c: lubrication.errors(c, series))


# --------------------------------------------------------------------------- figures
def _figures(runs: dict[str, Run], case: Case, dest: Path) -> list[tuple[str, str]]:
    """Render all PNGs into ``dest``; returns (file name, caption) pairs."""
    s = {c: r.series for c, r in runs.items()}
    out = []
    cut = ""
    t_view = plots.time_view(s)
    if t_view is not None:  # a long VOF baseline beside a short SPH run: keep SPH readable
        ends = ", ".join(f"{NAMES[c]} to {float(x.get('front', 'bed')[0].max()):.3g} s"
                         for c, x in s.items())
        cut = f" Time axis cut at {t_view:.3g} s ({ends})."
        s = {c: plots.clip_time(x, t_view) for c, x in s.items()}

    def add(fig, name, caption, timed=True):
        if fig is not None:
            plots.save(fig, dest / name)
            out.append((name, caption + (cut if timed else "")))

    add(plots.front(s, case), "front.png", "Front position (largest x of the fluid body "
        "within 2 cm of the bed)." + (" Circles: Martin & Moyce (1952)."
                                      if case.name == "dambreak_water" else ""))
    if case.sensors.x:
        add(plots.per_sensor(s, case, "depth", "depth (m)", "flow depth at the sensors"),
            "depth.png", "Flow depth (integral of the fluid fraction along the bed normal).")
        add(plots.per_sensor(s, case, "momentum", "kg/(m s)", "momentum at the sensors"),
            "momentum.png", "Momentum through each sensor (mud density times discharge).")
        add(plots.integrated_momentum(s, case), "integrated_momentum.png",
            "Integrated momentum (time integral of the momentum, the paper's Table 1 "
            "quantity).")
    if any(len(x.get("pressure_max", "obstacle")[0]) for x in s.values()):
        add(plots.obstacle(s, case, FILTER_WINDOW), "obstacle.png",
            f"Obstacle window: raw maximum pressure (pale) and its {FILTER_WINDOW * 1e3:g} ms "
            "moving average (thick); zoom on the rise; force on the upstream face.")
    sph, foam = runs.get("sph"), runs.get("foam")
    snaps = snapshots.report_figures(
        sph.path if sph else None, float(sph.meta.get("t_end", case.run.t_end)) if sph else None,
        foam.path if foam else None, foam.series if foam else None, case)
    for k, (fig, caption) in enumerate(snaps):
        add(fig, f"snapshot_{k}.png", caption, timed=False)
    return out


# --------------------------------------------------------------------------- text
def _fmt(v: Any) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return "inf" if math.isinf(v) else f"{v:.4g}"
    return str(v)


def _sections(runs: dict[str, Run], case: Case, comp: Comparison | None,
              doc: dict[str, Any]) -> list[tuple[str, list[str], list[list[str]], str]]:
    """(title, table header, table rows, paragraph) of each text section."""
    out = []
    out.append(("Verdict", [], [], doc["verdict"] + ". " + (
        "Only metrics both codes resolve are gated; rise times are reported, never gated "
        "(interFoam's time step at 5 mm exceeds the SPH acoustic rise, and an incompressible "
        "solver has no acoustic rise)." if comp else "") + _bed_air_warning(runs)
        + _trapped_air_warning(runs)))
    out.append(("Case", ["section", "values"],
                [[sec, ", ".join(f"{k} = {_fmt(v)}" for k, v in case.data[sec].items())]
                 for sec in ("flume", "reservoir", "obstacle", "sensors", "fluid", "run")], ""))
    out.append(("Parameter mapping", ["code", "parameter", "value"], _mapping(runs, case), ""))
    out.append(("Runs", ["", *[NAMES[c] for c in runs]], _runs_table(runs), ""))
    if comp is not None:
        ctx = comp.context
        al = ctx["alignments"]["arrival"]
        para = (f"Common time {ctx['t_common'][0]:.3g}-{ctx['t_common'][1]:.3g} s "
                f"(SPH to {ctx['t_end_run']:.3g} s, VOF to {ctx['t_end_reference']:.3g} s; "
                f"T_max = {ctx['T_max']:.3g} s); front compared until "
                f"{ctx['front_until']:.3g} s. Arrival alignment: " +
                (f"SPH shifted by {al['offset_s']:+.4f} s." if al["offset_s"] is not None
                 else f"not available ({al['reason']})."))
        rows = [[m.name, _fmt(m.value), _fmt(m.reference), _fmt(m.diff) +
                 (" (at least)" if m.lower_bound else ""), _fmt(m.tolerance), m.verdict,
                 m.unit, m.note] for m in comp.metrics]
        out.append(("Metrics (SPH against VOF)", ["metric", "SPH", "VOF", "diff", "tolerance",
                                                  "verdict", "unit", "note"], rows, para))
        out.append(("Design summary", design.HEADER, design.rows(comp, case, _fmt),
                    design.text(case, doc.get("h0", ""))))
    if doc.get("experiment"):
        rows = [[NAMES[c], *(_fmt(e.get(k)) for k in ("front_rms_raw", "front_rms_shifted",
                                                      "front_offset_T", "height_rms"))]
                for c, e in doc["experiment"].items()]
        out.append(("Martin & Moyce (1952)", ["code", "front RMS raw", "front RMS shifted",
                                              "offset dT", "height RMS (tau<=2)"], rows,
                    "Criteria (issue 2): front within 5 % RMS after one offset dT <= 0.3; "
                    "height within 3 % RMS with no shift."))
    if doc.get("theory"):
        out.append(_theory_section(doc["theory"], case))
    return out


def _theory_section(theory: dict[str, Any], case: Case
                    ) -> tuple[str, list[str], list[list[str]], str]:
    """The section of each code's errors against the lubrication current."""
    sensors = [f"X{i + 1}" for i in range(len(case.sensors.x))]
    keys = ["front_error_max", "front_error_max_at_s", "front_error_end",
            *(f"depth_rms_{p}" for p in sensors)]
    header = ["code", "front error, max over t >= 1 s", "at (s)", "front error at the end",
              *(f"depth RMS {p}" for p in sensors), "note"]
    rows = [[NAMES[c], *(_fmt(e.get(k)) for k in keys), e.get("error", "")]
            for c, e in theory.items()]
    return ("Lubrication theory (Huppert 1982)", header, rows,
            "The reference is the thin-film equation solved from the release "
            "(compare.lubrication). Front error: x_run / x_theory - 1; depth RMS over the "
            "theory's peak at the sensor. tests/test_sph_current.py and "
            "tests/test_foam_current.py hold the codes to 5 % on the front.")


def _mapping(runs: dict[str, Run], case: Case) -> list[list[str]]:
    fu = case.fluid
    rows = [["both", "apparent viscosity",
             "mu = min(K gammadot^(n-1) + tau_c / gammadot, mu_max)"]]
    if "sph" in runs:
        s = runs["sph"].case.sph
        rows += [["SPH", "dx, h", f"{s.dx:g} m, {s.h_factor:g} dx"],
                 ["SPH", "sound speed, smoothing", f"{s.sound_speed:g} m/s, every "
                  f"{s.smoothing_interval} steps"],
                 ["SPH", "rheology (dynamic)", f"K = {fu.consistency:g} Pa s^n, "
                  f"tau_c = {fu.yield_stress:g} Pa, n = {fu.index:g}, "
                  f"mu_max = {fu.viscosity_max:g} Pa s"]]
    if "foam" in runs:
        for k, v in runs["foam"].meta.get("mapping", {}).items():
            rows.append(["VOF", k, v])
        f = runs["foam"].case.foam
        rows.append(["VOF", "mesh, maxCo", f"{f.dx:g} m cells, {f.max_co:g}"])
    return rows


def _vof_air(runs: dict[str, Run], key_: str, share: str, warn: float
             ) -> dict[str, Any] | None:
    """The VOF run's air diagnostic ``key_`` from its metadata when its ``share`` reaches
    ``warn``, else None (no VOF run, a run made before the diagnostic, or little air)."""
    air = runs["foam"].meta.get(key_) if "foam" in runs else None
    return air if air and (air.get(share) or 0.0) >= warn else None


def _bed_air_warning(runs: dict[str, Run]) -> str:
    """A sentence when the VOF run's bed cells under the mud hold air (foam_cases.bed_air):
    its mud then slides on it, and its front runs ahead of a no-slip one."""
    air = _vof_air(runs, "bed_air", "share_with_air", BED_AIR_WARN)
    if air is None:
        return ""
    return (f" VOF: the bed cell holds air under {100 * air['share_with_air']:.0f} % of the "
            f"mud's columns (mean alpha {air['mean_bed_alpha']:.2f}, {air['air_mm']:.2f} mm of "
            "air): its mud slides on it, so its front runs ahead of a no-slip bed's "
            "(docs/front_lag.md).")


def _trapped_air_warning(runs: dict[str, Run]) -> str:
    """A sentence when, at some written time, much of the VOF run's mud rode on air trapped
    beneath it (foam_cases.trapped_air): the nappe's air, sealed in 2D."""
    air = _vof_air(runs, "trapped_air", "max_share", TRAPPED_AIR_WARN)
    if air is None:
        return ""
    return (f" VOF: at {air['t_max']:g} s, {100 * air['max_share']:.0f} % of its mud rode on "
            f"air trapped beneath it (up to {air['max_air_l_per_m']:.1f} l/m of air): in 2D "
            "the air under the nappe past the obstacle can leave only through the mud, and "
            "the mud slides on it faster than on the bed (docs/front_lag.md, section 3).")


def _runs_table(runs: dict[str, Run]) -> list[list[str]]:
    labels = [("dx", "resolution (m)"), ("t_end", "simulated time (s)"),
              ("wall_time_s", "wall time (s)"), ("steps", "time steps"),
              ("fluid_particles_initial", "fluid particles"), ("cells", "cells"),
              ("solver", "solver"), ("ranks", "MPI ranks"), ("threads", "threads"),
              ("binding_limit", "binding time-step limit"),
              ("particle_steps_per_s", "particle-steps per second"),
              ("bed_air", "air in the bed cells under the mud (final field)"),
              ("trapped_air", "mud riding on trapped air (written fields)"),
              ("openfoam_version", "OpenFOAM"), ("versions", "Python packages"),
              ("from_baseline", "taken from baseline")]
    rows = []
    for key_, label in labels:
        vals = [runs[c].meta.get(key_) for c in runs]
        if key_ == "trapped_air":  # its largest share, not the series
            vals = [None if v is None else {
                **{k: v.get(k) for k in ("max_share", "t_max", "max_air_l_per_m")},
                **({"from a rerun to (s)": v["from_rerun"]["t_end"]} if "from_rerun" in v
                   else {})} for v in vals]
        if any(v is not None for v in vals):
            rows.append([label, *(_fmt(v if not isinstance(v, dict) else ", ".join(
                f"{a} {_fmt(b)}" for a, b in v.items())) for v in vals)])
    return rows


def _table_md(header: list[str], rows: list[list[str]]) -> str:
    if not header:
        return ""
    esc = [[c.replace("|", "\\|") for c in r] for r in rows]
    return "\n".join(["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] +
                     ["| " + " | ".join(r) + " |" for r in esc]) + "\n"


def _markdown(case: Case, sections, figs) -> str:
    parts = [f"# Cross-code verification: {case.name}\n",
             f"{case.data['case']['description']}. Generated {_now()}.\n"]
    for title, header, rows, para in sections:
        parts.append(f"## {title}\n")
        if para:
            parts.append(para + "\n")
        parts.append(_table_md(header, rows))
    parts.append("## Figures\n")
    parts += [f"![{cap}]({name})\n\n{cap}\n" for name, cap in figs]
    return "\n".join(parts)


def _html(case: Case, sections, figs, folder: Path) -> str:
    e = html.escape
    body = [f"<h1>Cross-code verification: {e(case.name)}</h1>",
            f"<p>{e(case.data['case']['description'])}. Generated {_now()}.</p>"]
    for title, header, rows, para in sections:
        body.append(f"<h2>{e(title)}</h2>")
        if para:
            body.append(f"<p>{e(para)}</p>")
        if header:
            body.append("<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in header) + "</tr>")
            for r in rows:
                cls = f' class="{r[5]}"' if len(r) > 5 and r[5] in ("pass", "fail") else ""
                body.append(f"<tr{cls}>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>")
            body.append("</table>")
    body.append("<h2>Figures</h2>")
    for name, cap in figs:
        data = base64.b64encode((folder / name).read_bytes()).decode()
        body.append(f'<figure><img alt="{e(cap)}" src="data:image/png;base64,{data}">'
                    f"<figcaption>{e(cap)}</figcaption></figure>")
    style = ("body{font-family:sans-serif;max-width:1000px;margin:auto;padding:1em}"
             "table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ccc;"
             "padding:2px 6px;text-align:left}tr.fail td{background:#fdd}"
             "tr.pass td{background:#dfd}img{max-width:100%}")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(case.name)}</title>"
            f"<style>{style}</style></head><body>{''.join(body)}</body></html>\n")
