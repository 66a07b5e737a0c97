"""Property: every valid case runs (a few steps, finite state). The values are drawn across
the ranges the schema accepts, on a coarse flume; the switches stay those of the flume
(obstacle, yield stress) so that one compiled variant serves every example."""
from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from compare import cases
from compare.case import CaseError
from compare.sph_adapter import probes_of, scene_of
from sph.solver import Solver

VALID = st.fixed_dictionaries({
    "sph.sound_speed": st.floats(10.0, 150.0),
    "sph.cfl": st.floats(0.05, 0.5),
    "sph.smoothing_interval": st.integers(0, 40),
    "fluid.yield_stress": st.floats(1.0, 200.0),
    "fluid.consistency": st.floats(0.1, 100.0),
    "fluid.viscosity_max": st.floats(200.0, 1e4),
    "fluid.density": st.floats(1000.0, 2500.0),
    "flume.slope_percent": st.floats(0.0, 40.0),
    "reservoir.depth": st.floats(0.1, 0.35),
    "reservoir.length": st.floats(0.2, 0.8),
    "obstacle.height": st.floats(0.04, 0.2),
    "obstacle.x": st.floats(1.0, 2.5),
})


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(VALID)
def test_every_valid_case_runs_a_few_steps(over):
    try:
        case = cases.get("slope20_h5", {**over, "sph.dx": 0.02, "run.t_end": 0.05,
                                        "sph.threads": 1, "run.snapshot_interval": 0.0})
    except CaseError:  # a combination the validation refuses (e.g. geometry): not valid
        assume(False)
    s = Solver(scene_of(case), probes_of(case), threads=1)
    s.advance_to(case.run.t_end, 5)
    assert s.steps == 5
    for a in (s.x, s.y, s.u, s.v, s.rho):
        assert np.all(np.isfinite(a))
