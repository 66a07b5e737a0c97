"""Shared helpers for the SPH tests: run a named case in-process, return solver and result."""
from __future__ import annotations

from typing import Any

from compare import cases
from compare.sph_adapter import probes_of, scene_of
from sph.solver import RunResult, Solver


def run_named(name: str, overrides: dict[str, Any] | None = None,
              with_probes: bool = True) -> tuple[Solver, RunResult]:
    case = cases.get(name, overrides or {})
    solver = Solver(scene_of(case), probes_of(case) if with_probes else [], case.sph.threads)
    return solver, solver.run()
