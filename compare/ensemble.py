"""Metrics of one set of realizations against another.

Two runs of the same scheme that differ only in the order of their sums (thread count,
particle order, Verlet skin: the keys ``baseline`` ignores) are different realizations of a
flow whose later details are sensitive to rounding: at dx = 1 cm the depth peak at the third
sensor of ``slope20_h5`` spreads over about 3 mm (4 % of it) between such runs. A tolerance
meant for a scheme's effect (``[scheme]``) then judges the noise of one pair of realizations
as much as the scheme. Comparing sets of realizations separates the two:

- a peak, a time or a value (kinds ``rel`` and ``abs``) is judged on the ensemble means,
  :math:`|\\bar v - \\bar r| / |\\bar r|` (``rel``) or :math:`|\\bar v - \\bar r|` (``abs``):
  the bias of one set against the other, with the rounding noise averaged down;
- a norm of the difference of two series (kind ``err``: front L2, depth RMS) is the mean
  of the pairwise differences over every (run, reference) pair. The norm being convex, that
  mean is at least the norm between the two mean series (for a relative norm, up to the
  spread of the references' own norms): it keeps the noise both realizations carry, and it
  is no looser than a single pair on average.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from compare.case import Case
from compare.metrics import Comparison, Metric, compare, judge
from compare.series import Series


def compare_ensembles(runs: Sequence[Series], refs: Sequence[Series], case: Case,
                      tolerances: dict[str, dict[str, Any]],
                      labels: tuple[str, str] = ("run", "reference")) -> Comparison:
    """Every metric of :func:`compare.metrics.compare`, judged on two sets of realizations.

    Parameters
    ----------
    runs, refs : sequences of Series
        The realizations judged, and those of the reference (at least one each).
    case, tolerances, labels
        As for :func:`compare.metrics.compare`.

    Returns
    -------
    Comparison
        One metric per name of the pairwise comparisons; ``context["realizations"]`` holds the
        two set sizes, the rest of the context is the first pair's.
    """
    if not runs or not refs:
        raise ValueError("an ensemble comparison needs at least one realization on each side")
    pairs = [compare(r, f, case, {}, labels=labels) for r in runs for f in refs]
    ctx = {**pairs[0].context, "realizations": [len(runs), len(refs)]}
    named = [p.by_name() for p in pairs]
    return Comparison([judge(_combined([n.get(name) for n in named], len(refs)), tolerances)
                       for name in named[0]], ctx)


def _combined(ms: list[Metric | None], n_refs: int) -> Metric:
    """One metric from its pairwise values (pairs ordered run-major, ``n_refs`` per run)."""
    first = next(m for m in ms if m is not None)
    out = Metric(first.name, first.family, first.unit, first.kind, None, None)
    if any(m is None or m.diff is None for m in ms):
        out.note = "not defined for every pair of realizations"
        return out
    if first.kind in ("rel", "abs") and not any(m.lower_bound for m in ms) and all(
            m.value is not None and m.reference is not None for m in ms):
        out.value = float(np.mean([m.value for m in ms[::n_refs]]))
        out.reference = float(np.mean([m.reference for m in ms[:n_refs]]))
        out.note = "ensemble means"
        return out
    out.diff = float(np.mean([m.diff for m in ms]))
    if first.kind == "err" and all(m.value is not None for m in ms):
        out.value = float(np.mean([m.value for m in ms]))
    out.lower_bound = any(m.lower_bound for m in ms)
    out.note = f"mean over {len(ms)} pairs"
    return out
