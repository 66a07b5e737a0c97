"""A run that started and then failed: the one exception the command line turns into
``EXIT_RUN_FAILED`` (3), apart from bad input (:class:`compare.case.CaseError`, exit 2).

``reason`` is one line naming the criterion and the simulated time; ``details`` (the end of
a solver log, where the partial run was left) follow it on the lines after.
"""
from __future__ import annotations


class RunFailed(Exception):
    """A run failed after it started (blow-up, solver error, missing output)."""

    def __init__(self, reason: str, details: str = ""):
        self.reason = " ".join(reason.split())
        self.details = details.rstrip("\n")
        super().__init__(self.reason + (f"\n{self.details}" if self.details else ""))
