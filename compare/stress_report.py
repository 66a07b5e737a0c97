"""The tables of ``compare stress`` (:mod:`compare.stress`): stability map, sensitivity, the
spread of each quantity over each factor, and the paper's claim, as Markdown and CSV.

Spread of a quantity over a factor: (max - min) over the factor's stable runs, the default run
included, relative to the default run (rise times: in ms, since interFoam's peaks at contact and
its default can be ~0). The paper's claim (peak pressure and rise time independent of c over
20-150 m/s and of n) "holds" when every spread is within ``CLAIM_TOL`` (10 %), or for a rise
time within two pressure samples, the resolution it is measured at.
"""
from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

from . import cases
from .metrics import FILTER_WINDOW
from .series import atomic_write_text

CLAIM_TOL = 0.10  # relative spread below which a quantity "does not depend" on a factor
METRICS = ("front", "depth_X1", "depth_X2", "depth_X3", "p_raw", "p_filt", "rise_raw",
           "rise_filt")


def spread(rows: list[dict[str, Any]], default: dict[str, Any], metric: str
           ) -> float | None:
    """(max - min) over the stable rows, relative to the default run's value."""
    vals = [r[metric] for r in rows if r.get(metric) is not None]
    ref = default.get(metric)
    if len(vals) < 2 or not ref:
        return None
    return (max(vals) - min(vals)) / abs(ref)


def abs_spread(rows: list[dict[str, Any]], metric: str) -> float | None:
    """max - min over the rows that have the quantity (None under two)."""
    vals = [r[metric] for r in rows if r.get(metric) is not None]
    return max(vals) - min(vals) if len(vals) >= 2 else None


def _spread_cell(rows: list[dict[str, Any]], default: dict[str, Any], m: str) -> str:
    """A rise time's spread in ms (its default can be ~0: interFoam peaks at contact), the
    others' in % of the default run."""
    if m.startswith("rise"):
        a = abs_spread(rows, m)
        return "–" if a is None else f"{a * 1e3:.3g} ms"
    sp = spread(rows, default, m)
    return "–" if sp is None else f"{sp * 100:.1f} %"


def claim(rows: list[dict[str, Any]], default: dict[str, Any], sample: float
          ) -> dict[str, Any]:
    """Do the peak pressures and rise times not depend on the factor of ``rows``?

    "Holds" when every relative spread is within ``CLAIM_TOL`` (10 %), or for a rise time
    within two pressure samples (``sample``, s), which is the resolution it is measured at.
    """
    res: dict[str, Any] = {"n": len([r for r in rows if r.get("p_raw") is not None])}
    ok = res["n"] >= 2
    for m in ("p_raw", "p_filt", "rise_raw", "rise_filt"):
        sp = spread(rows, default, m)
        res[m] = sp
        vals = [r[m] for r in rows if r.get(m) is not None]
        absolute = max(vals) - min(vals) if len(vals) >= 2 else None
        within = sp is not None and (sp <= CLAIM_TOL or (m.startswith("rise") and absolute
                                                         is not None and absolute <= 2 * sample))
        ok = ok and within
    res["holds"] = ok
    return res


def _f(x: Any, scale: float = 1.0, fmt: str = ".3g") -> str:
    if x is None:
        return "–"
    return format(int(x), fmt) if fmt == "d" else format(x * scale, fmt)


def verdict(row: dict[str, Any]) -> str:
    if row["status"] == "blew up":
        return f"blew up at t = {row['t_fail']:.4g} s ({row['criterion']})"
    if row["status"] in ("failed", "error"):
        return f"{row['status']}: {row.get('message', '')[:120]}"
    return row["status"]


def write_tables(out: Path, case_name: str, code: str, quick: bool,
                 rows: list[dict[str, Any]], command: str, base_overrides: dict[str, Any],
                 t_front: float) -> Path:
    """``<out>/stress_<code>.md`` and ``.csv``; returns the Markdown path."""
    out.mkdir(parents=True, exist_ok=True)
    cols = ["code", "label", "factor", "value", "status", "t_fail", "criterion", "steps",
            "wall_s", "dt_min", "clamped", "first_contact", *METRICS, "message"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([code if c == "code" else ("" if r.get(c) is None else r.get(c))
                    for c in cols])
    atomic_write_text(out / f"stress_{code}.csv", buf.getvalue())

    default = next(r for r in rows if r["label"] == "default")
    base = cases.get(case_name, base_overrides)
    md = [f"# Stress test: {case_name}, {code.upper()}{' (quick)' if quick else ''}\n",
          f"Command: `{command}`\n"]
    md.append(_intro(code, base))
    md += ["## Stability map\n", "| factor | value | verdict | steps | dt min (s) | guard "
           "events | wall (s) |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['factor']} | {_f(r['value'])} | {verdict(r)} | "
                  f"{_f(r.get('steps'), fmt='d')} | {_f(r.get('dt_min'))} | "
                  f"{_f(r.get('clamped'), fmt='d')} | {_f(r.get('wall_s'), fmt='.0f')} |")
    md += ["", "## Sensitivity\n",
           f"| factor | value | front at {t_front:g} s (m) | depth peak X1 / X2 / X3 (mm) | "
           "peak pressure raw / filtered (kPa) | rise time raw / filtered (ms) |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['factor']} | {_f(r['value'])} | {_f(r.get('front'), fmt='.3f')} | "
                  + " / ".join(_f(r.get(f"depth_X{i}"), 1e3) for i in (1, 2, 3)) + " | "
                  f"{_f(r.get('p_raw'), 1e-3)} / {_f(r.get('p_filt'), 1e-3)} | "
                  f"{_f(r.get('rise_raw'), 1e3)} / {_f(r.get('rise_filt'), 1e3)} |")
    md += ["", "## Spread per factor\n",
           "(max - min) over the factor's stable runs (the default run included), relative "
           "to the default run (rise times: in ms); – where fewer than two stable runs have "
           "the quantity.\n",
           "| factor | stable / runs | " + " | ".join(METRICS) + " |",
           "|---|---|" + "---|" * len(METRICS)]
    for f in dict.fromkeys(r["factor"] for r in rows if r["factor"] != "default"):
        group = [default] + [r for r in rows if r["factor"] == f]
        stable = [r for r in group if r["status"] == "stable"]
        md.append(f"| {f} | {len(stable)} / {len(group)} | "
                  + " | ".join(_spread_cell(stable, default, m) for m in METRICS) + " |")
    if code == "sph":
        md += ["", _claim_section(rows, default, cases.get(case_name).run.pressure_interval)]
    atomic_write_text(out / f"stress_{code}.md", "\n".join(md) + "\n")
    return out / f"stress_{code}.md"


def _intro(code: str, case) -> str:
    if code == "sph":
        sp, fl = case.sph, case.fluid
        return (f"One factor at a time around the defaults (c = {sp.sound_speed:g} m/s, cfl = "
                f"{sp.cfl:g}, mu_max = {fl.viscosity_max:g} Pa s, n = {sp.smoothing_interval}, "
                f"dx = {sp.dx * 1e3:g} mm) over {case.run.t_end:g} s of flow, every run with "
                "the implicit viscous scheme: the explicit viscous limit dt <= 0.125 rho h^2 / "
                "mu_max (1.3e-6 s at mu_max = 1e4 Pa s, dx = 6 mm) would make mu_max = 1e4 "
                "unaffordable and keep c and the cfl from setting the time step. Verdicts from "
                "`sph.health` (the criterion that stopped the run). n = 1 is no smoothing. "
                "Pressures are the obstacle window's maximum, filtered by a "
                f"{FILTER_WINDOW * 1e3:g} ms moving average; rise time = first contact to "
                "peak.\n")
    fo = case.foam
    return (f"interFoam, one factor at a time around {fo.dx * 1e3:g} mm cells and maxCo = "
            f"{fo.max_co:g} over {case.run.t_end:g} s (maxCo and maxAlphaCo set together).\n")


def _claim_section(rows: list[dict[str, Any]], default: dict[str, Any], sample: float
                   ) -> str:
    lines = ["## The paper's claim\n",
             "Laigle et al. (2007): the peak pressure and its rise time depend neither on c "
             "over 20-150 m/s nor on the smoothing interval n. Spread as above; the claim "
             f"holds here when every spread is within {CLAIM_TOL:.0%} (a rise time also when "
             f"within two pressure samples, {2 * sample * 1e3:g} ms).\n",
             "| over | stable runs | p raw | p filt | rise raw | rise filt | holds |",
             "|---|---|---|---|---|---|---|"]
    for title, pick in (("c in 20-150 m/s", lambda r: r["factor"] == "c"
                         and 20 <= r["value"] <= 150),
                        ("n", lambda r: r["factor"] == "n")):
        group = [default] + [r for r in rows if pick(r)]
        stable = [r for r in group if r["status"] == "stable"]
        c = claim(stable, default, sample)
        holds = ("yes" if c["holds"] else "no") if c["n"] >= 2 else "n/a (under two runs)"
        lines.append(f"| {title} | {c['n']} / {len(group)} | " + " | ".join(
            _spread_cell(stable, default, m) for m in ("p_raw", "p_filt", "rise_raw",
                                                       "rise_filt")) + f" | {holds} |")
    return "\n".join(lines) + "\n"
