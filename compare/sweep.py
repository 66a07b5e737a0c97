"""``compare sweep``: the paper's Tables 1 and 2 for both codes, cases run on dask.distributed.

Every case ``slope{S}_h{H}`` (the reference flows h0 are always included) runs for each code
into ``<out>/<case>/<code>/``, as ``compare run --code`` would; the VOF side is taken from its
stored baseline when one matches (``fresh``: run OpenFOAM anyway). A case whose ``run.json``
exists is finished and skipped, so an interrupted sweep resumes where it stopped. Cases run in
parallel on a dask cluster: a local one with one single-threaded worker per core by default, or
an existing one (``scheduler``). Then ``<out>/sweep/`` gets the tables side by side with the
paper's (``tables.md``, ``tables.csv``) and plots against obstacle height:

- Table 1: integrated momentum at X1-X3 at T_max, obstacle case / reference flow (h0);
- Table 2: filtered peak obstacle pressure over P_ref and over P_th of the reference flow.
"""
from __future__ import annotations

import csv
import io
import os
import time
from importlib import resources
from pathlib import Path
from typing import Any

from . import baseline as B
from . import cases, outdir
from . import filters as F
from .case import CaseError
from .metrics import (FILTER_WINDOW, filtered_peak, first_contact, momentum_floors,
                      reference_flow)
from .series import Series, atomic_write_text, read_csv, read_json

CODES = ("sph", "foam")


def case_names(slopes: list[int], heights: list[int]) -> list[str]:
    """The flume cases of a sweep (h0 added: every ratio needs the reference flow)."""
    hs = sorted(set(heights) | {0})
    names = [f"slope{s}_h{h}" for s in slopes for h in hs]
    for n in names:
        cases.get(n)  # unknown slope or height: CaseError (exit 2) before anything runs
    return names


def run_one(name: str, code: str, out: str, overrides: dict[str, Any], fresh: bool
            ) -> dict[str, Any]:
    """Run (or fetch from the baseline) one case for one code; runs on a dask worker."""
    from . import pipeline
    dest = Path(out) / name / code
    t0 = time.monotonic()
    if (dest / "run.json").is_file():
        return {"case": name, "code": code, "status": "finished earlier", "wall_s": 0.0}
    if code == "foam" and not fresh:  # the baseline as stored: --dx is not the VOF's here
        try:
            stored = cases.get(name, {k: v for k, v in overrides.items() if k != "foam.dx"})
            base = B.load(stored, "foam", openfoam_version=pipeline.installed_openfoam())
            pipeline.copy_baseline(base, dest)
            return {"case": name, "code": code, "status": f"baseline {base.path}",
                    "wall_s": time.monotonic() - t0}
        except B.BaselineError:
            pass
    case = cases.get(name, overrides)
    runner = pipeline.sph_runner() if code == "sph" else pipeline.foam_runner()
    # an interrupted run of this case (its work folder holds a checkpoint) continues
    resume = outdir.find_partial(dest, outdir.RESUME_MARKERS[code]) is not None
    runner(case, dest, progress=False, resume=resume)
    return {"case": name, "code": code, "status": "ran", "wall_s": time.monotonic() - t0}


def run_sweep(names: list[str], codes: list[str], out: Path, overrides: dict[str, Any],
              fresh: bool = False, scheduler: str | None = None, workers: int | None = None,
              processes: bool = True, progress: bool = True) -> list[dict[str, Any]]:
    """Run every (case, code) on a dask cluster; returns one record per task (errors too)."""
    from dask.distributed import Client, LocalCluster, as_completed
    n_cpu = os.cpu_count() or 1
    if scheduler:
        client, cluster = Client(scheduler), None
    else:
        cluster = LocalCluster(n_workers=workers or n_cpu, threads_per_worker=1,
                               processes=processes, dashboard_address=None)
        client = Client(cluster)
    n_workers = max(1, len(client.scheduler_info().get("workers", {})) or 1)
    ov = {"sph.threads": max(1, n_cpu // n_workers), **overrides}
    t0 = time.monotonic()
    try:
        futs = {client.submit(run_one, n, c, str(out), ov, fresh, key=f"{n}-{c}", pure=False):
                (n, c) for n in names for c in codes}
        done: list[dict[str, Any]] = []
        for k, fut in enumerate(as_completed(futs), 1):
            n, c = futs[fut]
            try:
                rec = fut.result()
            except Exception as e:  # noqa: BLE001 - one failed case does not stop the sweep
                rec = {"case": n, "code": c, "status": "failed", "error": " ".join(str(e).split())}
            done.append(rec)
            if progress:
                el = time.monotonic() - t0
                eta = el / k * (len(futs) - k)
                print(f"[{k}/{len(futs)}] {n} {c}: {rec['status']}"
                      f"{': ' + rec['error'][:200] if 'error' in rec else ''} "
                      f"(elapsed {el:.0f} s, ETA {eta:.0f} s)", flush=True)
        return done
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def paper_tables() -> dict[tuple[str, int, int], list[float]]:
    """The paper's values: (table, slope, height cm) -> [X1, X2, X3] or [value]."""
    text = resources.files("compare.data").joinpath("laigle2007_tables.csv").read_text()
    rows = csv.DictReader(ln for ln in text.splitlines() if not ln.startswith("#"))
    out = {}
    for r in rows:
        k = (r["table"], int(r["slope_percent"]), int(r["obstacle_height_cm"]))
        out[k] = ([float(r[x]) for x in ("X1", "X2", "X3")] if r["table"] == "table1"
                  else [float(r["value"])])
    return out


def _load(out: Path, name: str, code: str) -> tuple[Series, float] | None:
    d = out / name / code
    if not (d / "run.json").is_file():
        return None
    return read_csv(d / "series.csv"), float(read_json(d / "run.json").get("t_end", 0.0))


def tabulate(out: Path, slopes: list[int], heights: list[int], codes: list[str]
             ) -> list[dict[str, Any]]:
    """Rows of (table, slope, height, source, X1, X2, X3 or value) for every code and the paper.

    Ratios use T_max = the shorter of the case's and its reference flow's runs.
    """
    paper = paper_tables()
    rows: list[dict[str, Any]] = []
    for s in slopes:
        for h in sorted(set(heights) - {0}):
            name = f"slope{s}_h{h}"
            case = cases.get(name)
            for code in codes:
                run, ref = _load(out, name, code), _load(out, f"slope{s}_h0", code)
                if run is None or ref is None:
                    continue
                (sr, tr), (s0, t0) = run, ref
                t_max = min(tr, t0)
                floor = momentum_floors(case.fluid.density)[1]
                t1 = []
                for i in range(len(case.sensors.x)):
                    a = F.value_at(*sr.get("integrated_momentum", f"X{i + 1}"), t_max)
                    b = F.value_at(*s0.get("integrated_momentum", f"X{i + 1}"), t_max)
                    # no ratio until the reference flow has passed the sensor
                    t1.append(a / b if a is not None and b is not None and b > floor else None)
                rows.append({"table": "table1", "slope": s, "height_cm": h, "source": code,
                             "values": t1, "T_max": t_max})
                rf = reference_flow(s0, case, t_max)
                pk = filtered_peak(sr, "pressure_max", 0.0, t_max, FILTER_WINDOW)
                hit = all(c is not None and c <= t_max for c in map(first_contact, (sr, s0)))
                for tab, key in (("table2_ref", "P_ref"), ("table2_th", "P_th")):
                    v = pk[0] / rf[key] if hit and pk and rf[key] else None
                    note = "" if v is not None else (
                        rf["why"].get(key) or f"no contact with the obstacle by {t_max:g} s")
                    rows.append({"table": tab, "slope": s, "height_cm": h, "source": code,
                                 "values": [v], "T_max": t_max, "note": note})
            for tab in ("table1", "table2_ref", "table2_th"):
                if (tab, s, h) in paper:
                    rows.append({"table": tab, "slope": s, "height_cm": h, "source": "paper",
                                 "values": paper[(tab, s, h)], "T_max": 10.0})
    return rows


def write_tables(out: Path, rows: list[dict[str, Any]]) -> Path:
    """``<out>/sweep/tables.csv``, ``tables.md`` and the plots; returns the folder."""
    dest = out / "sweep"
    dest.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["table", "slope_percent", "obstacle_height_cm", "source", "T_max", "X1", "X2",
                "X3", "value", "note"])
    for r in rows:
        v = r["values"]
        w.writerow([r["table"], r["slope"], r["height_cm"], r["source"], f"{r['T_max']:g}",
                    *((_f(x) for x in v) if len(v) == 3 else ("", "", "")),
                    _f(v[0]) if len(v) == 1 else "", r.get("note", "")])
    atomic_write_text(dest / "tables.csv", buf.getvalue())
    md = ["# Sweep: the paper's Tables 1 and 2 beside both codes\n",
          "Table 1: integrated momentum at T_max, obstacle / reference flow (h0). Table 2: "
          f"filtered ({FILTER_WINDOW * 1e3:g} ms) peak window pressure over P_ref and over "
          "P_th of the reference flow (P_th = rho U^2, U the velocity through the section at "
          "X_obs, probe Xobs, at its peak discharge there). The paper's values are at T_max = "
          "10 s; ours at the T_max of each row. A ratio that cannot be formed is a dash, with "
          "the reason in the last column.\n"]
    for tab, title, cols in (("table1", "Table 1", ["X1", "X2", "X3"]),
                             ("table2_ref", "Table 2, peak / P_ref", ["value"]),
                             ("table2_th", "Table 2, peak / P_th", ["value"])):
        md.append(f"## {title}\n")
        note = tab != "table1"
        md.append("| slope % | H (cm) | source | T_max (s) | " + " | ".join(cols) + " |"
                  + (" note |" if note else ""))
        md.append("|---|---|---|---|" + "---|" * (len(cols) + note))
        for r in rows:
            if r["table"] == tab:
                md.append(f"| {r['slope']} | {r['height_cm']} | {r['source']} | "
                          f"{r['T_max']:g} | " + " | ".join(_f(x) for x in r["values"]) + " |"
                          + (f" {r.get('note', '')} |" if note else ""))
        md.append("")
    atomic_write_text(dest / "tables.md", "\n".join(md) + "\n")
    _plots(rows, dest)
    return dest


def _f(x: float | None) -> str:
    return "–" if x is None else f"{x:.3g}"


def _plots(rows: list[dict[str, Any]], dest: Path) -> None:
    from . import plots
    plt = plots.plt
    style = {"sph": ("tab:blue", "o-"), "foam": ("tab:orange", "s--"), "paper": ("k", "^:")}
    names = {"sph": "SPH", "foam": "VOF", "paper": "paper (SPH)"}
    for tab, title, ylabel in (
            ("table1", "Table 1: integrated momentum at X1 at T_max, obstacle / reference flow",
             "integrated momentum at X1, obstacle / h0"),
            ("table2_ref", "Table 2: peak obstacle pressure / P_ref", "peak / P_ref"),
            ("table2_th", "Table 2: peak obstacle pressure / P_th (rho U^2 at X_obs)",
             "peak / P_th")):
        fig, ax = plt.subplots(figsize=(7, 4))
        empty = []
        for (src, slope) in sorted({(r["source"], r["slope"]) for r in rows if r["table"] == tab}):
            pts = sorted((r["height_cm"], r["values"][0]) for r in rows if r["table"] == tab
                         and r["source"] == src and r["slope"] == slope
                         and r["values"][0] is not None)
            label = f"{names.get(src, src)} {slope} %"
            if pts:
                c, fmt = style.get(src, ("0.5", "x-"))
                ax.plot(*zip(*pts), fmt, color=c, alpha=1.0 if slope == 20 else 0.55,
                        label=label)
            else:
                empty.append(label)
        ax.set(xlabel="obstacle height (cm)", ylabel=ylabel)
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=8)
        if empty:  # e.g. no P_th: reference runs made before the Xobs section
            fig.text(0.5, -0.01, f"no values for {', '.join(empty)}: see the notes in "
                     "tables.md", ha="center", va="top", fontsize=8)
        plots.save(fig, dest / f"{tab}.png")


def parse_list(text: str, what: str) -> list[int]:
    try:
        vals = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise CaseError(f"--{what} expects comma-separated integers, got {text!r}") from None
    if not vals:
        raise CaseError(f"--{what} is empty")
    return vals
