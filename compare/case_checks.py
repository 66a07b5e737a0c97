"""Checks of a case beyond its keys' types: ranges, the geometry (reservoir, obstacle, sensors
inside the flume and resolved by dx), the fluid's parameters for its rheology and the [sph]
and [foam] method choices. ``validate`` raises :class:`CaseError` with a one-line message."""
from __future__ import annotations

from typing import Any

from foam_cases.params import SOLVERS

from .case_error import CaseError

RHEOLOGIES = ("newtonian", "bingham", "herschel_bulkley")

# the [sph] keys that name a method: their allowed values
SPH_CHOICES: dict[str, tuple[str, ...]] = {
    "viscous_scheme": ("auto", "explicit", "implicit"),
    "ghost_velocity": ("split", "no_slip"),
    "viscous_operator": ("stress", "laplacian"),
}


# the [foam] keys that name a method: their allowed values
FOAM_CHOICES: dict[str, tuple[str, ...]] = {"solver": SOLVERS}


def _choose(section: str, values: dict[str, Any], choices: dict[str, tuple[str, ...]]) -> None:
    for key, allowed in choices.items():
        if values[key] not in allowed:
            names = ", ".join(allowed[:-1]) + " or " + allowed[-1]
            raise CaseError(f"{section}.{key} must be {names}, got {values[key]!r}")


def validate(d: dict[str, dict[str, Any]]) -> None:
    fl, res, ob, se, fu, run, sph, foam = (d[s] for s in (
        "flume", "reservoir", "obstacle", "sensors", "fluid", "run", "sph", "foam"))

    def positive(sec: str, key: str) -> None:
        if not d[sec][key] > 0:
            raise CaseError(f"{sec}.{key} must be positive, got {d[sec][key]}")

    for sec, key in [("flume", "length"), ("flume", "height"), ("flume", "gravity"),
                     ("reservoir", "length"), ("reservoir", "depth"), ("fluid", "density"),
                     ("run", "t_end"), ("run", "output_interval"), ("run", "pressure_interval"),
                     ("sph", "dx"), ("sph", "h_factor"), ("sph", "sound_speed"), ("sph", "cfl"),
                     ("sph", "force_factor"), ("sph", "viscous_factor"), ("sensors", "band_width"),
                     ("obstacle", "window_width"), ("obstacle", "reference_height"),
                     ("foam", "dx"), ("foam", "max_co"), ("foam", "max_alpha_co"),
                     ("foam", "air_density"), ("foam", "air_viscosity"),
                     ("foam", "write_interval"), ("foam", "max_delta_t")]:
        positive(sec, key)
    for sec, key in [("obstacle", "height"), ("obstacle", "x"), ("sph", "alpha"),
                     ("sph", "density_diffusion"),
                     ("foam", "surface_tension"),
                     ("sph", "eta_factor"), ("run", "snapshot_interval"),
                     ("sph", "smoothing_interval"), ("sph", "threads")]:
        if d[sec][key] < 0:
            raise CaseError(f"{sec}.{key} must not be negative, got {d[sec][key]}")
    if not 0 <= d["sph"]["neighbour_skin"] <= 1:
        raise CaseError(f"sph.neighbour_skin must be in [0, 1] (units of h), got "
                        f"{d['sph']['neighbour_skin']}")
    if fl["slope_percent"] < 0 or fl["slope_percent"] > 100:
        raise CaseError(f"flume.slope_percent must be in [0, 100], got {fl['slope_percent']}")
    if fl["body_force"] and len(fl["body_force"]) != 2:
        raise CaseError("flume.body_force must be [fx, fy]")
    if res["length"] > fl["length"]:
        raise CaseError(f"reservoir.length {res['length']} m is longer than the flume "
                        f"({fl['length']} m)")
    if res["depth"] > fl["height"]:
        raise CaseError(f"reservoir.depth {res['depth']} m exceeds the flume height "
                        f"({fl['height']} m)")
    if run["pressure_interval"] < 1e-4 - 1e-12:
        raise CaseError(f"run.pressure_interval must be at least 1e-4 s, got "
                        f"{run['pressure_interval']}")
    if run["t_end"] > 1e5:
        raise CaseError(f"run.t_end = {run['t_end']} s is unreasonably long")
    _validate_fluid(fu)
    if ob["enabled"] and ob["height"] > 0:
        positive("obstacle", "thickness")
        if ob["x"] + ob["thickness"] > fl["length"]:
            raise CaseError(f"obstacle [{ob['x']}, {ob['x'] + ob['thickness']}] m lies outside "
                            f"the flume (length {fl['length']} m)")
        if ob["x"] - ob["window_width"] < res["length"]:
            raise CaseError(f"obstacle at x = {ob['x']} m (window from "
                            f"{ob['x'] - ob['window_width']:.4g} m) sits on the reservoir "
                            f"(0 to {res['length']} m)")
        if ob["height"] >= fl["height"]:
            raise CaseError(f"obstacle.height {ob['height']} m reaches the flume top")
        if sph["dx"] > ob["height"]:
            raise CaseError(f"sph.dx = {sph['dx']} m is larger than the obstacle height "
                            f"({ob['height']} m): the obstacle would not be resolved")
    elif ob["enabled"] and not (0 <= ob["x"] <= fl["length"]):
        raise CaseError(f"obstacle.x = {ob['x']} m (reference window) lies outside the flume")
    for i, x in enumerate(se["x"]):
        if not (0 <= x <= fl["length"]):
            raise CaseError(f"sensors.x[{i}] = {x} m lies outside the flume")
    if sph["dx"] > min(res["length"], res["depth"]) / 2:
        raise CaseError(f"sph.dx = {sph['dx']} m is too coarse for the reservoir "
                        f"({res['length']} x {res['depth']} m): need at least 2 particles a side")
    n_est = (res["length"] / sph["dx"]) * (res["depth"] / sph["dx"])
    if n_est > 5e6:
        raise CaseError(f"sph.dx = {sph['dx']} m would need {n_est:.3g} particles (limit 5e6)")
    _choose("sph", sph, SPH_CHOICES)
    _choose("foam", foam, FOAM_CHOICES)
    if sph["viscous_scheme"] == "implicit" and sph["viscous_operator"] != "laplacian":
        raise CaseError("sph.viscous_scheme = implicit needs sph.viscous_operator = laplacian")
    if foam["ranks"] < 1:
        raise CaseError(f"foam.ranks must be at least 1, got {foam['ranks']}")
    if fl["periodic"] and fl["outflow"]:
        raise CaseError("flume.periodic and flume.outflow exclude each other")


def _validate_fluid(fu: dict[str, Any]) -> None:
    rh = fu["rheology"]
    if rh not in RHEOLOGIES:
        raise CaseError(f"unknown fluid.rheology {rh!r} (known: {', '.join(RHEOLOGIES)})")
    for key in ("viscosity", "yield_stress", "consistency", "viscosity_max"):
        if fu[key] < 0:
            raise CaseError(f"fluid.{key} must not be negative, got {fu[key]}")
    if rh == "newtonian":
        return
    if fu["consistency"] <= 0:
        raise CaseError(f"fluid.consistency must be positive for {rh}")
    if fu["viscosity_max"] <= 0:
        raise CaseError(f"fluid.viscosity_max must be positive for {rh} (the cap of mu)")
    if rh == "bingham" and fu["index"] != 1.0:
        raise CaseError(f"fluid.index must be 1 for bingham, got {fu['index']} "
                        "(use herschel_bulkley)")
    if not (0.05 <= fu["index"] <= 3.0):
        raise CaseError(f"fluid.index must be in [0.05, 3], got {fu['index']}")
