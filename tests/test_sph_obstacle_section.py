"""The SPH section ``Xobs`` at the obstacle face is recorded whenever the window is."""
from __future__ import annotations

import pytest

from compare import cases
from compare.sph_adapter import OBSTACLE_SECTION, probes_of
from foam_cases.probes import OBSTACLE_SECTION as FOAM_NAME
from sph.probes import SectionProbe


def _sections(name: str) -> dict[str, SectionProbe]:
    return {p.name: p for p in probes_of(cases.get(name)) if isinstance(p, SectionProbe)}


@pytest.mark.parametrize("name", ["slope20_h0", "slope10_h3", "slope20_h5"])
def test_flume_runs_record_the_section_at_the_obstacle(name):
    case = cases.get(name)
    sec = _sections(name)
    assert OBSTACLE_SECTION == FOAM_NAME == "Xobs"  # one name on both sides
    xo = sec[OBSTACLE_SECTION]
    assert xo.x == case.obstacle.x and not xo.depth_only
    assert xo.band_width == case.sensors.band_width
    assert xo.interval == case.run.output_interval
    assert [sec[f"X{i}"].x for i in (1, 2, 3)] == list(case.sensors.x)  # the sensors stay


def test_no_window_no_section():
    assert OBSTACLE_SECTION not in _sections("dambreak_water")
