"""The report's design summary for engineers: the obstacle peak as hydrostatic and dynamic
coefficients of the reference flow, beside the safety coefficients used in practice.

For each code, with P the filtered peak of the obstacle window's maximum pressure and h, U the
depth and velocity through the section at X_obs in that code's reference flow (h0, no
obstacle) at the time of its peak discharge there (:func:`compare.reference.reference_flow`):

    k = P / (rho g cos(theta) h),        alpha = P / (rho U^2) = P / P_th.

Laigle, Lachamp & Naaim (2007) note that engineers design protection structures with safety
coefficients of 2 to 5 on such hydrostatic or dynamic estimates: a k or alpha above the
coefficient in use means that formula, so corrected, still underestimates the load.
"""
from __future__ import annotations

import csv
from importlib import resources
from typing import Any

from .case import Case
from .metrics import Comparison

SAFETY = (2.0, 5.0)  # the range of safety coefficients engineers use (Laigle et al. 2007)
HEADER = ["code", "peak P (Pa)", "P_ref (Pa)", "h at X_obs (m)", "U at X_obs (m/s)",
          "P_th = rho U^2 (Pa)", "k = P/(rho g h)", "alpha = P/(rho U^2)", "note"]


def paper_row(case: Case) -> dict[str, float]:
    """The paper's Table 2 ratios for this slope and obstacle height (empty if none)."""
    text = resources.files("compare.data").joinpath("laigle2007_tables.csv").read_text()
    rows = csv.DictReader(ln for ln in text.splitlines() if not ln.startswith("#"))
    h_cm = round(case.obstacle.height * 100)
    return {r["table"]: float(r["value"]) for r in rows
            if r["table"].startswith("table2") and float(r["slope_percent"]) ==
            case.flume.slope_percent and int(r["obstacle_height_cm"]) == h_cm}


def against_safety(c: float | None) -> str:
    """Where a coefficient falls against the 2-5 range."""
    lo, hi = SAFETY
    if c is None:
        return ""
    if c > hi:
        return f"above {hi:g}"
    return f"within {lo:g}-{hi:g}" if c >= lo else f"below {lo:g}"


def coefficients(peak: float | None, rf: dict[str, Any], case: Case
                 ) -> tuple[float | None, float | None]:
    """(k, alpha) of a peak against a reference flow (None where an input is missing)."""
    g_n = abs(case.gravity_vector[1])  # g cos(theta): gravity normal to the bed
    h, p_th = rf.get("h"), rf.get("P_th")
    k = peak / (case.fluid.density * g_n * h) if peak and h and h > 0 else None
    a = peak / p_th if peak and p_th else None
    return k, a


def rows(comp: Comparison, case: Case, fmt) -> list[list[str]]:
    """One row per code (SPH, VOF), then the paper's, as strings made by ``fmt``."""
    pk = comp.by_name().get("pressure.peak_filtered")
    refs = comp.context.get("reference_flow", {})
    out = []
    for side, code in (("run", "SPH"), ("reference", "VOF")):
        peak = (pk.value if side == "run" else pk.reference) if pk else None
        rf = refs.get(side)
        if rf is None:
            out.append([code, fmt(peak), *["–"] * 6, "no reference (h0) run at hand"])
            continue
        k, a = coefficients(peak, rf, case)
        notes = [f"{key}: {why}" for key, why in rf.get("why", {}).items()]
        if k is not None or a is not None:
            notes.insert(0, f"k {against_safety(k) or '–'}, alpha {against_safety(a) or '–'}"
                         f" (safety coefficients {SAFETY[0]:g}-{SAFETY[1]:g})")
        out.append([code, fmt(peak), fmt(rf.get("P_ref")), fmt(rf.get("h")), fmt(rf.get("U")),
                    fmt(rf.get("P_th")), fmt(k), fmt(a), "; ".join(notes)])
    paper = paper_row(case)
    if paper:
        out.append(["paper (SPH)", "–", "–", "–", "–", "–", "–", fmt(paper["table2_th"]),
                    f"peak / P_ref = {paper['table2_ref']:g} (Laigle et al. 2007, Table 2)"])
    return out


def text(case: Case, h0_notes: str) -> str:
    """The paragraph above the table: definitions, the safety range, where h0 came from."""
    paper = paper_row(case)
    ptxt = (f" The paper (SPH) gives peak / P_ref = {paper['table2_ref']:g} and peak / P_th = "
            f"{paper['table2_th']:g} for this slope and obstacle." if paper else "")
    return ("Peak P = filtered peak of the obstacle window's maximum pressure. k = P / (rho g "
            "cos(theta) h) and alpha = P / (rho U^2), with h and U the depth and velocity "
            "through the section at X_obs (probe Xobs) in the reference flow (h0, no obstacle) "
            "of the same code, at the time of its peak discharge there. Engineers design "
            f"with safety coefficients of {SAFETY[0]:g}-{SAFETY[1]:g} on such hydrostatic or "
            "dynamic estimates (Laigle et al. 2007): a k or alpha above the coefficient in use "
            f"means the formula so corrected still underestimates the load.{ptxt} Reference "
            f"flows: {h0_notes or 'none found'}.")
