"""The ``specialise`` part of ``compare bench``: the specialised step loop against the general one.

The solver compiles one numba variant of its step loop per set of scene switches
(``sph.scheme``); ``Solver(..., general=True)`` runs the unspecialised variant, with every
switch of ``sph.scheme.GENERAL`` on (terms that are zero for the scene computed anyway). This
part measures what specialising saves, per case of ``Plan.specialise_cases`` (``dambreak_water``
at dx = 1.5 mm, 38 x 76 = 2,888 fluid particles; ``slope20_h5`` at dx = 10 mm), 1 thread:

- a warm-up child of each path first (2 steps), so that the numba compile or cache load of
  both variants is done before anything is timed; it also names the switches of each path.
  When the two switch words are equal the paths run the same kernel and nothing is timed;
- then ``Plan.repeats`` pairs of children, alternating the paths in the order S G, G S, S G,
  ... (so that a drift of the machine load weighs on both alike); each child takes untimed
  steps, then ``Plan.specialise_blocks`` timed blocks (``compare.bench_sph``, mode ``steps``);
  a child's cost is the median of its blocks (wall and CPU ns per particle-step, fluid +
  ghost particles);
- the same-run ratio specialised / general is taken per pair, and its median (min-max) over
  the pairs is reported, with the saving 1 - ratio;
- every child runs the same number of steps from the same initial state, and reports a sha256
  of its final state (x, y, u, v, rho, rho_acc bytes): the results match when all digests of
  both paths are equal. The first pair also saves its final states, so that a mismatch is
  reported as the largest absolute difference per field, and relative to the field's largest
  value: within ``AGREE_RTOL`` the paths agree to rounding. Bit for bit is not guaranteed:
  LLVM may vectorise the two variants apart (seen with AVX-512 on a Zen 4 machine: 3.8e-15
  relative), while a dropped term of physical size would move the state far more.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from . import bench
from .bench import MAX_BLOCK_STEPS, Plan, alternated_pairs, say, summarise_pairs
from .bench_sph import STATE_FIELDS

PATHS = ("specialised", "general")
AGREE_RTOL = 1e-12  # as tests/test_sph_scheme.py allows between the two paths


def child_spec(case: str, dx: float, path: str, warm_steps: int, steps: int, blocks: int,
               state_out: Path | None = None) -> dict[str, Any]:
    """The ``compare.bench_sph`` spec of one child of ``path`` (1 thread, no snapshots)."""
    spec: dict[str, Any] = {"case": case, "threads": 1, "general": path == "general",
                            "overrides": {"sph.dx": dx, "sph.threads": 1,
                                          "run.snapshot_interval": 0.0},
                            "warm_steps": warm_steps, "steps": steps, "repeats": blocks}
    if state_out is not None:
        spec["state_out"] = str(state_out)
    return spec


def steps_per_block(plan: Plan, n_fluid: int) -> int:
    """Steps of one timed block: about ``Plan.specialise_pset`` particle-steps."""
    return min(MAX_BLOCK_STEPS, max(3, round(plan.specialise_pset / (1.1 * n_fluid))))


def state_difference(a: Path, b: Path) -> dict[str, dict[str, float]] | str:
    """Per field of two saved states, the largest absolute difference (``abs``) and that
    difference over the field's largest magnitude in ``a`` (``rel``; 0 for a field of zeros
    in both), or why there is none."""
    import numpy as np
    if not (a.is_file() and b.is_file()):
        return "states not saved"
    out = {}
    with np.load(a) as sa, np.load(b) as sb:
        if any(sa[k].shape != sb[k].shape for k in STATE_FIELDS):
            return "particle counts differ"
        for k in STATE_FIELDS:
            d = float(np.max(np.abs(sa[k] - sb[k]), initial=0.0))
            scale = float(np.max(np.abs(sa[k]), initial=0.0))
            out[k] = {"abs": d, "rel": d / scale if scale > 0 else (0.0 if d == 0 else np.inf)}
    return out


def agree_to_rounding(diff: dict[str, dict[str, float]] | str) -> bool:
    """Whether every field of a ``state_difference`` lies within ``AGREE_RTOL``."""
    return isinstance(diff, dict) and all(v["rel"] <= AGREE_RTOL for v in diff.values())


def bench_case(plan: Plan, work: Path, case: str, dx: float) -> dict[str, Any]:
    """Warm-ups, alternating timed pairs and the state check of one case (module docstring)."""
    row: dict[str, Any] = {"case": case, "dx": dx, "ok": False, "error": "",
                           "load_before": os.getloadavg()}
    warm: dict[str, dict[str, Any]] = {}
    for path in PATHS:
        r = bench.sph_child(child_spec(case, dx, path, 2, 1, 1))
        say(plan, f"specialise warm-up {case} {path}: {r['wall_s']:.1f} s"
            + ("" if r["ok"] else f" FAILED {r['error']}"))
        if not r["ok"]:
            row["error"] = f"warm-up {path}: {r['error']}"
            return row
        warm[path] = r["result"]
    row["switches"] = {p: warm[p]["switches"] for p in PATHS}
    row["fluid_particles"] = n = int(warm["specialised"]["fluid_particles"])
    row["same_switches"] = set(row["switches"]["specialised"]) == set(row["switches"]["general"])
    if row["same_switches"]:
        row["ok"] = True
        say(plan, f"specialise {case}: both paths have the switches "
            f"{'+'.join(row['switches']['general'])}: the same kernel, not timed")
        return row
    steps = steps_per_block(plan, n)
    row.update(steps=steps, blocks=plan.specialise_blocks, warm_steps=max(2, steps // 4))
    digests: dict[str, list[str]] = {p: [] for p in PATHS}
    totals: set[int] = set()

    def spec_of(path: str, i: int) -> dict[str, Any]:
        out = work / f"specialise-{case}-{path}.npz" if i == 0 else None
        return child_spec(case, dx, path, row["warm_steps"], steps, plan.specialise_blocks, out)

    def record(path: str, res: dict[str, Any]) -> None:
        digests[path].append(res["state_sha256"])
        totals.add(int(res["steps_total"]))

    costs, pairs, errors = alternated_pairs(plan, f"specialise {case}", PATHS, spec_of, record)
    summarise_pairs(row, costs, pairs, errors)
    row["steps_total"] = sorted(totals)
    row["digests"] = {p: sorted(set(digests[p])) for p in PATHS}
    both = digests["specialised"] + digests["general"]
    row["identical"] = (bool(digests["specialised"]) and bool(digests["general"])
                        and len(set(both)) == 1 and len(totals) == 1)
    row["repeatable"] = all(len(set(digests[p])) <= 1 for p in PATHS)
    row["agree"] = row["identical"]
    if not row["identical"]:
        row["difference"] = state_difference(work / f"specialise-{case}-specialised.npz",
                                             work / f"specialise-{case}-general.npz")
        row["agree"] = len(totals) == 1 and agree_to_rounding(row["difference"])
    row["ok"] = bool(pairs)
    if not pairs:
        row["error"] = "; ".join(errors) or "no pair measured"
    say(plan, f"specialise {case}: N={n}, saving wall "
        f"{1 - row['ratio_wall']['median']:.1%}, CPU {1 - row['ratio_cpu']['median']:.1%}, "
        f"states {verdict(row)}" if pairs else
        f"specialise {case} FAILED: {row['error']}")
    return row


def verdict(row: dict[str, Any]) -> str:
    """Whether the two paths' final states are ``identical`` (bit for bit), the same to
    rounding (within ``AGREE_RTOL``) or ``DIFFER``: the log's and the report's words."""
    if row["identical"]:
        return "identical"
    return "the same to rounding, not bit for bit" if row.get("agree") else "DIFFER"


def bench_specialise(plan: Plan, work: Path) -> list[dict[str, Any]]:
    """One row per case of ``plan.specialise_cases`` (see the module docstring)."""
    return [bench_case(plan, work, case, dx) for case, dx in plan.specialise_cases]
