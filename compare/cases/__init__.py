"""Named cases: TOML files shipped with the package, and the flume family derived from one base.

``slopeSS_hH`` is ``flume.toml`` with slope SS % and an obstacle H cm high (h0: no obstacle,
the reference window is still recorded at the obstacle position).
"""
from __future__ import annotations

import re
from importlib import resources
from typing import Any

from ..case import Case, CaseError, loads

FILES = ("dambreak_water", "hydrostatic", "poiseuille_bingham", "film_bingham", "current_newtonian")
FLUME_FAMILY = re.compile(r"^slope(10|20)_h([0-5])$")


def names() -> list[str]:
    flume = [f"slope{s}_h{h}" for s in (10, 20) for h in range(6)]
    return flume + list(FILES)


def _text(stem: str) -> str:
    return resources.files(__package__).joinpath(f"{stem}.toml").read_text(encoding="utf-8")


def get(name: str, overrides: dict[str, Any] | None = None) -> Case:
    """The named case, validated, with optional dotted-key overrides."""
    m = FLUME_FAMILY.match(name)
    if m:
        slope, h_cm = int(m.group(1)), int(m.group(2))
        base = {"case.name": name,
                "case.description": (f"Bingham mud, {slope} % slope, "
                                     + (f"{h_cm} cm obstacle" if h_cm else
                                        "no obstacle (reference flow)")),
                "flume.slope_percent": float(slope), "obstacle.height": h_cm / 100.0}
        return loads(_text("flume"), {**base, **(overrides or {})}, source=name)
    if name in FILES:
        return loads(_text(name), overrides, source=name)
    raise CaseError(f"unknown case {name!r} (see `compare cases`)")

