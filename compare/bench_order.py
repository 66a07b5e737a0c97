"""The ``order`` part of ``compare bench``: the step's cost with the particles in column order
against the scene's order, on a flow under way.

The cost part times early states, where the particles still sit in the lattice order the
scene made them in; the flume's shear flow then lets the surface overtake the bed, and a
particle's neighbours spread over the arrays. ``sph.reorder`` (the default) puts them back in
column order at each Verlet rebuild. This part measures that on ``Plan.order_case`` (the
default case at its own spacing), 2 threads:

- one child runs the case in the scene's order (``sph.reorder = false``) to
  ``Plan.order_t`` and pickles the solver (``compare.bench_sph``, mode ``state``): the same
  start for every timed child;
- then ``Plan.repeats`` pairs of children alternating the orders (column, scene; scene,
  column; ...), each from that state: ``column`` with the reorder flag on (the particles are
  sorted at the first rebuild, within a few steps, and at every rebuild after), ``scene``
  with it off; untimed steps first, then ``Plan.order_blocks`` timed blocks of
  ``Plan.order_steps`` steps; a child's cost is the median of its blocks (wall and CPU ns per
  particle-step, fluid + ghost);
- the ratio column / scene is taken per pair; its median (min-max) is reported.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from . import bench
from .bench import Plan, alternated_pairs, say, summarise_pairs

ORDERS = ("column", "scene")


def bench_order(plan: Plan, work: Path) -> dict[str, Any]:
    """The state, the alternating pairs and their ratio (see the module docstring)."""
    case, dx = plan.order_case
    over = {"sph.dx": dx, "sph.reorder": False, "run.snapshot_interval": 0.0}
    row: dict[str, Any] = {"case": case, "dx": dx, "t_state": plan.order_t, "threads": 2,
                           "ok": False, "error": "", "load_before": os.getloadavg()}
    state = work / f"order-{case}.pkl"
    r = bench.sph_child({"mode": "state", "case": case, "overrides": over, "threads": 2,
                         "t_state": plan.order_t, "out": str(state)})
    if not r["ok"]:
        row["error"] = f"state: {r['error']}"
        say(plan, f"order {case} FAILED: {row['error']}")
        return row
    row["fluid_particles"] = int(r["result"]["fluid_particles"])
    say(plan, f"order {case}: state at t = {r['result']['t_reached']:.3g} s in "
        f"{r['result']['wall_s']:.0f} s")

    def spec_of(order: str, i: int) -> dict[str, Any]:
        return {"case": case, "overrides": over, "threads": 2, "from_state": str(state),
                "reorder": order == "column", "warm_steps": plan.order_steps // 4,
                "steps": plan.order_steps, "repeats": plan.order_blocks}

    costs, pairs, errors = alternated_pairs(plan, f"order {case}", ORDERS, spec_of)
    summarise_pairs(row, costs, pairs, errors)
    row["ok"] = bool(pairs)
    if not pairs:
        row["error"] = "; ".join(errors) or "no pair measured"
    return row


def _range(s: dict[str, float], fmt: str = ".0f") -> str:
    return f"{s['median']:{fmt}} ({s['min']:{fmt}}-{s['max']:{fmt}})"


def order_section(row: dict[str, Any]) -> list[str]:
    """Markdown of the order part."""
    md = ["## 6. Particle order on a flow under way", ""]
    if not row["ok"]:
        return md + [f"Not measured: {row['error']}.", ""]
    md += [f"`{row['case']}` at dx = {row['dx'] * 1000:g} mm, N = {row['fluid_particles']}, "
           f"from its state at t = {row['t_state']:g} s (run in the scene's order), "
           f"{row['threads']} threads, {row['ratio_wall']['n']} alternated pairs of processes:",
           "",
           f"- column order (`sph.reorder`, the default): {_range(row['column_wall'])} ns per "
           f"particle-step (CPU {_range(row['column_cpu'])});",
           f"- the scene's order: {_range(row['scene_wall'])} ns (CPU "
           f"{_range(row['scene_cpu'])});",
           f"- column / scene, pair by pair: wall {_range(row['ratio_wall'], '.3f')}, CPU "
           f"{_range(row['ratio_cpu'], '.3f')}.", ""]
    if row["errors"]:
        md += [f"Failed children: {'; '.join(row['errors'])}.", ""]
    return md


def order_csv_rows(row: dict[str, Any], add: Any) -> None:
    """Rows of the order part through ``bench_report``'s ``add``."""
    if not row.get("ok"):
        return
    base = f"N={row['fluid_particles']};dx={row['dx']:.6g};t={row['t_state']:g}"
    for order in ORDERS:
        for q, key in (("ns_per_particle_step", "wall"), ("cpu_ns_per_particle_step", "cpu"),
                       ("particles_per_step", "particles")):
            add("order", row["case"], "sph", f"{base};{order}", row["threads"], q,
                row[f"{order}_{key}"])
    for q in ("wall", "cpu"):
        add("order", row["case"], "sph", f"{base};column/scene", row["threads"], f"ratio_{q}",
            row[f"ratio_{q}"])
