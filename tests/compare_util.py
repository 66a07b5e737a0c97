"""Synthetic runs with known answers for the comparison tests (no solver)."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from compare import cases
from compare.series import Series, write_csv, write_json

Fn = Callable[[np.ndarray], np.ndarray]


def gauss(amp: float, t0: float, w: float) -> Fn:
    return lambda t: amp * np.exp(-(((t - t0) / w) ** 2))


def flume_series(t_end: float = 1.0, dt: float = 0.01, dtp: float = 2e-4,
                 front: Fn | None = None, depth_scale: float = 1.0, t_shift: float = 0.0,
                 pressure: Fn | None = None, contact: float | None = 0.4,
                 t0: float = 0.0, obstacle_section: bool = True) -> Series:
    """A plausible flume run: a front moving at 2 m/s from 0.45 m, gaussian depth and
    momentum pulses at X1-X3 (and at the obstacle section Xobs, x = 1 m, unless
    ``obstacle_section`` is False: runs made before it existed) as the front passes, at
    2 m/s; a window pressure pulse after contact."""
    t = np.arange(t0, t_end + 1e-9, dt)
    front = front or (lambda tt: np.minimum(0.45 + 2.0 * np.maximum(tt - t_shift, 0), 3.0))
    rows: list[tuple[float, str, str, float]] = []
    rows += [(ti, "front", "bed", v) for ti, v in zip(t, front(t))]
    sections = [(f"X{i + 1}", xs) for i, xs in enumerate((1.2, 1.5, 1.8))]
    sections += [("Xobs", 1.0)] if obstacle_section else []
    for p, xs in sections:
        t_arr = (xs - 0.45) / 2.0 + t_shift
        d = depth_scale * gauss(0.04, t_arr + 0.105, 0.08)(t)
        mom = 2000 * d * 2.0
        im = np.concatenate([[0], np.cumsum(0.5 * (mom[1:] + mom[:-1]) * np.diff(t))])
        for q, v in (("depth", d), ("discharge", d * 2), ("velocity", np.where(d > 1e-3, 2, 0)),
                     ("momentum", mom), ("integrated_momentum", im), ("kinetic_energy", mom)):
            rows += [(ti, q, p, vi) for ti, vi in zip(t, v)]
    rows += [(ti, "depth", "upstream", 0.3) for ti in t]
    tp = np.arange(t0, t_end + 1e-9, dtp)
    pfun = pressure or (lambda tt: np.where(tt >= 0.4, 5000.0 * np.exp(-(tt - 0.4) / 0.05), 0))
    pv = pfun(tp)
    force = pv * 0.05
    imp = np.concatenate([[0], np.cumsum(0.5 * (force[1:] + force[:-1]) * np.diff(tp))])
    for q, v in (("pressure_max", pv), ("pressure_mean", 0.5 * pv), ("force", force),
                 ("impulse", imp)):
        rows += [(ti, q, "obstacle", vi) for ti, vi in zip(tp, v)]
    if contact is not None:
        rows.append((contact, "first_contact", "obstacle", contact))
    return Series.from_rows(rows)


def write_run(folder: Path, code: str, series: Series, case_name: str = "slope20_h5",
              overrides: dict | None = None, **meta) -> Path:
    """A fake finished run folder (series.csv + run.json as the adapters write them)."""
    case = cases.get(case_name, overrides or {})
    folder.mkdir(parents=True, exist_ok=True)
    write_csv(folder / "series.csv", series)
    t_end = float(series.time.max()) if len(series) else 0.0
    doc = {"code": code, "case": case.name, "case_toml": case.to_toml(), "t_end": t_end,
           "dx": getattr(case, code).dx, "wall_time_s": 1.0, "steps": 10}
    if code == "foam":
        doc.update({"openfoam_version": "v1912", "cells": 1000, "ranks": 1,
                    "mapping": {"k": "consistency / density"}})
    else:
        doc.update({"fluid_particles_initial": 100, "threads": 1})
    doc.update(meta)
    write_json(folder / "run.json", doc)
    return folder


# what issue 5 asks a faster method (or another way to run a code) to keep: front, depth at
# X1-X3, peak obstacle pressure
ISSUE_FAMILIES = ("front.rel_l2", "depth.rms", "depth.peak", "pressure.peak_filtered")


def assert_issue_metrics_pass(result) -> None:
    """Every metric of ``result`` (``compare.metrics.compare``) in ISSUE_FAMILIES was judged,
    all of them present, and all pass."""
    named = [m for m in result.metrics if m.family in ISSUE_FAMILIES]
    assert {m.family for m in named} == set(ISSUE_FAMILIES)
    assert all(m.verdict in ("pass", "fail") for m in named)
    assert all(m.verdict == "pass" for m in named), [
        (m.name, m.value, m.reference, m.diff, m.tolerance) for m in named
        if m.verdict != "pass"]


def run_bench_part(tmp_path: Path, monkeypatch, child, part: str) -> tuple:
    """``compare bench --quick --parts PART`` with ``child`` standing in for
    ``compare.bench.sph_child``: (plan, the children's specs, BENCHMARKS.md, that part's CSV
    rows)."""
    import csv

    from compare import bench
    calls: list = []

    def recorded(spec, timeout=7200.0):
        calls.append(spec)
        return child(spec)

    monkeypatch.setattr(bench, "sph_child", recorded)
    plan = bench.Plan.make(True, parts=(part,))
    out = tmp_path / "out"
    bench.run_bench(plan, out)
    with open(out / "benchmarks" / "benchmarks.csv", newline="") as f:
        table = [r for r in csv.DictReader(f) if r["section"] == part]
    return plan, calls, (out / "BENCHMARKS.md").read_text(), table
