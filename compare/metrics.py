"""Metrics of one run against a reference run, each with a tolerance and a verdict.

Used twice: SPH against VOF (cross-code verification, tolerances ``[cross]``) and SPH against
its own last baseline (regression, tolerances ``[self]``); both sets live in
``compare/baselines/tolerances.toml`` with a one-line reason per value.

Every metric is computed over the *common* time of the two runs (the overlap of their time
ranges; the front also stops where either front reaches the outflow). ``T_max`` is the end of
the common time. Kinds of comparison:

- ``rel``: ``|value - reference| / |reference|``;
- ``abs``: ``|value - reference|`` in the metric's unit;
- ``err``: the metric is itself an error measure of the pair (``value``), e.g. a relative L2.

Verdicts: ``pass`` / ``fail`` against the tolerance; ``reported`` when the metric is never
gated (rise times: interFoam's time step at 5 mm is longer than the SPH acoustic rise, and an
incompressible solver has no acoustic rise at all, see DESIGN.md); ``n/a`` when the quantity
does not exist in the common time (the flow has not reached a sensor, no obstacle, ...).
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import filters as F
from .align import Alignment, alignments, arrival_time, common_range, pair
from .case import Case
# re-exported: the sweep, the plots and the report take them from here
from .reference import FILTER_WINDOW, OBSTACLE_SECTION, filtered_peak, reference_flow  # noqa: F401
from .series import Series

TOLERANCES = Path(__file__).parent / "baselines" / "tolerances.toml"
DRY_DEPTH = 1e-3       # m: a sensor whose peak depth stays below this saw no flow
OUTFLOW_MARGIN = 0.02  # m: the front "reaches the outflow" this close to the flume end
NEVER_GATED = ("pressure.rise_time", "pressure.rise_time_filtered")


@dataclass
class Metric:
    """One compared quantity (``value``: the run judged; ``reference``: the other run)."""

    name: str
    family: str
    unit: str
    kind: str
    value: float | None
    reference: float | None
    diff: float | None = None
    tolerance: float | None = None
    verdict: str = "n/a"
    note: str = ""
    lower_bound: bool = False  # diff is only known to be at least this large

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class Comparison:
    """All metrics of one pair and the context they were computed in."""

    metrics: list[Metric]
    context: dict[str, Any] = field(default_factory=dict)

    def by_name(self) -> dict[str, Metric]:
        return {m.name: m for m in self.metrics}

    def failed(self) -> list[Metric]:
        return [m for m in self.metrics if m.verdict == "fail"]

    def as_dict(self) -> dict[str, Any]:
        return {"context": self.context, "metrics": [m.as_dict() for m in self.metrics]}


def load_tolerances(which: str = "cross", path: Path | None = None
                    ) -> dict[str, dict[str, Any]]:
    """``family -> {"tolerance": float, "why": str, "gate": bool}`` of one tolerance set."""
    with open(path or TOLERANCES, "rb") as f:
        data = tomllib.load(f)
    if which not in data:
        raise KeyError(f"no [{which}] tolerances in {path or TOLERANCES}")
    out = {}
    for fam, entry in data[which].items():
        if not isinstance(entry, dict) or not entry.get("why"):
            raise ValueError(f"tolerance {which}.{fam} needs a 'why'")
        gate = bool(entry.get("gate", True)) and fam not in NEVER_GATED
        out[fam] = {"tolerance": entry.get("tolerance"), "why": entry["why"], "gate": gate}
    return out


def judge(m: Metric, tol: dict[str, dict[str, Any]]) -> Metric:
    """Fill ``diff`` (unless set), ``tolerance`` and ``verdict`` of a metric."""
    entry = tol.get(m.family)
    if m.diff is None and m.kind == "err" and m.value is not None:
        m.diff = m.value
    elif m.diff is None and m.value is not None and m.reference is not None:
        if m.kind == "abs":
            m.diff = abs(m.value - m.reference)
        elif m.kind == "rel":
            m.diff = (abs(m.value - m.reference) / abs(m.reference) if m.reference != 0
                      else (0.0 if m.value == 0 else math.inf))
    if entry is not None and entry["tolerance"] is not None:
        m.tolerance = float(entry["tolerance"])
    if m.diff is None:
        m.verdict = "n/a"
    elif entry is None or not entry["gate"] or m.tolerance is None:
        m.verdict = "reported"
    else:
        m.verdict = "pass" if m.diff <= m.tolerance else "fail"
        if m.lower_bound and m.verdict == "pass":
            m.verdict = "n/a"  # "at least d" with d within tolerance decides nothing
    return m


def _has(s: Series, quantity: str, probe: str) -> bool:
    return len(s.get(quantity, probe)[0]) > 0


def compare(run: Series, ref: Series, case: Case, tolerances: dict[str, dict[str, Any]],
            run_h0: Series | None = None, ref_h0: Series | None = None,
            window: float = FILTER_WINDOW, labels: tuple[str, str] = ("SPH", "VOF")
            ) -> Comparison:
    """All metrics of ``run`` (usually SPH) against ``ref`` (VOF, or an SPH baseline).

    Parameters
    ----------
    run, ref : Series
        The two runs' tidy series (t = 0 at release).
    case : Case
        The case both ran (sensor positions, flume length, density, gravity).
    tolerances : dict
        One set of :func:`load_tolerances`.
    run_h0, ref_h0 : Series, optional
        The reference flows (no obstacle) of each side, for peak / P_ref and peak / P_th.
    window : float
        Moving-average window of the filtered pressure and force (s).
    labels : (str, str)
        Names of the two runs in the notes.
    """
    t_run, _ = run.get("front", "bed")
    t_ref, _ = ref.get("front", "bed")
    rng = common_range(t_run, t_ref)
    if rng is None:
        raise ValueError("the two runs share no time (front/bed series do not overlap)")
    lo, hi = rng
    t_out = _outflow_time(run, ref, case, hi)
    aligns = alignments(run, ref, case.sensors.x[0], labels) if case.sensors.x else [
        Alignment("raw", 0.0), Alignment("arrival", None, "the case has no sensors")]
    ctx = {"t_common": [lo, hi], "T_max": hi, "t_end_run": float(t_run[-1]),
           "t_end_reference": float(t_ref[-1]), "front_until": t_out,
           "filter_window_s": window,
           "alignments": {a.name: {"offset_s": a.offset, "reason": a.reason} for a in aligns}}
    ms: list[Metric] = []
    ms += _front(run, ref, case, aligns, lo, hi, t_out, labels[0])
    for i, xs in enumerate(case.sensors.x):
        probe = f"X{i + 1}"
        ms += _depth(run, ref, probe, aligns, lo, hi, labels[0])
        ms += _momentum(run, ref, probe, hi, case.fluid.density)
    if _has(run, "pressure_max", "obstacle") and _has(ref, "pressure_max", "obstacle"):
        ms += _pressure(run, ref, window)
        if case.has_obstacle:
            ms += _ratios(run, ref, run_h0, ref_h0, case, window, ctx, labels)
    return Comparison([judge(m, tolerances) for m in ms], ctx)


def _outflow_time(run: Series, ref: Series, case: Case, hi: float) -> float:
    """When the first of the two fronts reaches the outflow (or ``hi``)."""
    if not case.flume.outflow:
        return hi
    x_out = case.flume.length - OUTFLOW_MARGIN
    times = [arrival_time(*s.get("front", "bed"), x_out) for s in (run, ref)]
    return min([t for t in times if t is not None] + [hi])


def _front(run: Series, ref: Series, case: Case, aligns: list[Alignment], lo: float,
           hi: float, t_out: float, who: str) -> list[Metric]:
    ms = []
    for a in aligns:
        sfx = "" if a.name == "raw" else "_aligned"
        p = pair(run, ref, "front", "bed", a, t_max=t_out)
        note = a.reason or (f"{who} shifted by {a.offset:+.4f} s" if a.name != "raw" else "")
        if p is None or len(p) < 2:
            l2 = dmax = None
            note = note or "no common time"
        else:
            l2 = float(np.linalg.norm(p.sph - p.foam) / np.linalg.norm(p.foam))
            dmax = float(np.max(np.abs(p.sph - p.foam)))
        ms.append(Metric(f"front.rel_l2{sfx}", f"front.rel_l2{sfx}", "-", "err", l2, None,
                         note=note))
        ms.append(Metric(f"front.max_diff{sfx}", f"front.max_diff{sfx}", "m", "err", dmax,
                         None, note=note))
    for i, xs in enumerate(case.sensors.x):
        ms.append(_arrival(run, ref, f"X{i + 1}", xs, hi))
    return ms


def _arrival(run: Series, ref: Series, probe: str, xs: float, hi: float) -> Metric:
    """Arrival of the front at a sensor within the common time."""
    got = []
    for s in (run, ref):
        t, f = F.clip(*s.get("front", "bed"), 0.0, hi)
        got.append(arrival_time(t, f, xs))
    m = Metric(f"front.arrival@{probe}", "front.arrival", "s", "abs", got[0], got[1])
    if got[0] is None and got[1] is None:
        m.note = f"neither front reaches {probe} = {xs:g} m by {hi:.3g} s"
    elif got[0] is None or got[1] is None:
        known = got[0] if got[0] is not None else got[1]
        who = "reference" if got[1] is None else "run"
        m.diff, m.lower_bound = hi - known, True  # the other front has not arrived by hi
        m.note = (f"the {who} front has not reached {probe} by {hi:.3g} s: "
                  f"difference at least {m.diff:.3g} s")
    return m


def _depth(run: Series, ref: Series, probe: str, aligns: list[Alignment], lo: float,
           hi: float, who: str) -> list[Metric]:
    peaks = [F.peak(*F.clip(*s.get("depth", probe), lo, hi)) for s in (run, ref)]
    if any(p is None for p in peaks):
        return [Metric(f"depth.peak@{probe}", "depth.peak", "m", "rel", None, None,
                       note="no depth series")]
    (pv, tv), (pr, tr) = peaks
    if max(pv, pr) < DRY_DEPTH:
        note = f"no flow at {probe} in either run by {hi:.3g} s"
        return [Metric(f"{fam}@{probe}", fam, u, k, None, None, note=note) for fam, u, k in
                (("depth.rms", "m", "err"), ("depth.peak", "m", "rel"),
                 ("depth.t_peak", "s", "abs"))]
    ms = []
    for a in aligns:
        sfx = "" if a.name == "raw" else "_aligned"
        p = pair(run, ref, "depth", probe, a)
        m = Metric(f"depth.rms{sfx}@{probe}", f"depth.rms{sfx}", "m", "err", None, None,
                   note=a.reason)
        if p is not None:
            m.value = float(np.sqrt(np.mean((p.sph - p.foam) ** 2)))
            m.diff = m.value / max(pr, DRY_DEPTH)
            m.note = "diff = RMS / reference peak" + (
                f"; {who} shifted by {a.offset:+.4f} s" if a.name != "raw" else "")
        ms.append(m)
    ms.append(Metric(f"depth.peak@{probe}", "depth.peak", "m", "rel", pv, pr))
    ms.append(Metric(f"depth.t_peak@{probe}", "depth.t_peak", "s", "abs", tv, tr))
    return ms


def momentum_floors(rho: float) -> tuple[float, float]:
    """Momentum (kg/(m s)) and integrated momentum (kg/m) below which no flow passed a sensor:
    1 mm of fluid at 0.1 m/s, and that for 0.1 s."""
    floor = rho * DRY_DEPTH * 0.1
    return floor, floor * 0.1


def _momentum(run: Series, ref: Series, probe: str, hi: float, rho: float) -> list[Metric]:
    m_floor, im_floor = momentum_floors(rho)
    ms = []
    for q, fam, unit, fl in (("momentum", "momentum.at_tmax", "kg/(m s)", m_floor),
                             ("integrated_momentum", "integrated_momentum.at_tmax", "kg/m",
                              im_floor)):
        v = [F.value_at(*s.get(q, probe), hi) for s in (run, ref)]
        m = Metric(f"{fam}@{probe}", fam, unit, "rel", v[0], v[1])
        if None in v:
            m.value = m.reference = None
            m.note = f"a series ends before T_max = {hi:.3g} s"
        elif max(abs(v[0]), abs(v[1])) < fl:
            m.diff, m.verdict = None, "n/a"
            m.note = f"both below {fl:.3g} {unit} at T_max = {hi:.3g} s (no flow)"
            m.value = m.reference = None
        ms.append(m)
    return ms


def first_contact(s: Series) -> float | None:
    t, v = s.get("first_contact", "obstacle")
    return float(v[0]) if len(v) else None


def _pressure(run: Series, ref: Series, window: float) -> list[Metric]:
    rng = common_range(run.get("pressure_max", "obstacle")[0],
                       ref.get("pressure_max", "obstacle")[0])
    if rng is None:
        return []
    lo, hi = rng
    fc = [first_contact(s) for s in (run, ref)]
    fc = [c if c is not None and c <= hi else None for c in fc]
    if fc == [None, None]:
        return [Metric("pressure.peak_filtered", "pressure.peak_filtered", "Pa", "rel", None,
                       None, note=f"no contact with the obstacle in either run by {hi:.3g} s")]
    raw = [F.peak(*F.clip(*s.get("pressure_max", "obstacle"), lo, hi)) for s in (run, ref)]
    filt = [filtered_peak(s, "pressure_max", lo, hi, window) for s in (run, ref)]
    force = [filtered_peak(s, "force", lo, hi, window) for s in (run, ref)]
    resid = [F.mean_over(*s.get("pressure_max", "obstacle"), hi - window, hi)
             for s in (run, ref)]
    imp = [F.value_at(*s.get("impulse", "obstacle"), hi) for s in (run, ref)]

    def two(i, pk):
        return [p[i] if p is not None else None for p in pk]

    def rise(pk):
        return [p[1] - c if p is not None and c is not None else None for p, c in zip(pk, fc)]

    wtxt = f"moving average {window * 1000:g} ms"
    return [
        Metric("pressure.peak_raw", "pressure.peak_raw", "Pa", "rel", *two(0, raw),
               note="largest sample of the window maximum"),
        Metric("pressure.peak_filtered", "pressure.peak_filtered", "Pa", "rel",
               *two(0, filt), note=wtxt),
        Metric("pressure.t_peak", "pressure.t_peak", "s", "abs", *two(1, filt),
               note=f"time of the filtered peak ({wtxt})"),
        Metric("pressure.first_contact", "pressure.first_contact", "s", "abs", *fc),
        Metric("pressure.rise_time", "pressure.rise_time", "s", "abs", *rise(raw),
               note="first contact to raw peak; never gated"),
        Metric("pressure.rise_time_filtered", "pressure.rise_time_filtered", "s", "abs",
               *rise(filt), note="first contact to filtered peak; never gated"),
        Metric("pressure.residual", "pressure.residual", "Pa", "rel", *resid,
               note=f"mean window maximum over the last {window * 1000:g} ms before "
                    f"{hi:.3g} s"),
        Metric("force.peak_filtered", "force.peak_filtered", "N/m", "rel", *two(0, force),
               note=wtxt),
        Metric("impulse.at_tmax", "impulse.at_tmax", "N s/m", "rel", *imp,
               note=f"at {hi:.3g} s"),
    ]


def _ratios(run: Series, ref: Series, run_h0: Series | None, ref_h0: Series | None,
            case: Case, window: float, ctx: dict[str, Any],
            labels: tuple[str, str] = ("SPH", "VOF")) -> list[Metric]:
    hi = ctx["T_max"]
    vals: dict[str, list[float | None]] = {"P_ref": [None, None], "P_th": [None, None]}
    whys: dict[str, list[str]] = {"P_ref": ["", ""], "P_th": ["", ""]}
    for k, (s, h0) in enumerate(((run, run_h0), (ref, ref_h0))):
        if h0 is None:
            for key in whys:
                whys[key][k] = "no reference (h0) run"
            continue
        rf = reference_flow(h0, case, hi, window)
        ctx.setdefault("reference_flow", {})[("run", "reference")[k]] = rf
        pk = filtered_peak(s, "pressure_max", 0.0, hi, window)
        for key in vals:
            if pk and rf[key]:
                vals[key][k] = pk[0] / rf[key]
            else:
                whys[key][k] = rf["why"].get(key, "no obstacle pressure")
    ms = []
    for key, fam in (("P_ref", "pressure.peak_over_pref"), ("P_th", "pressure.peak_over_pth")):
        m = Metric(fam, fam, "-", "rel", *vals[key], note=f"filtered peak / {key}")
        if None in vals[key]:
            m.note = f"{key} not available: " + "; ".join(
                f"{who}: {why}" for who, why in zip(labels, whys[key]) if why)
        ms.append(m)
    return ms
