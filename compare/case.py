"""The flume case: one TOML description, validated, in SI units, shared by both codes.

A case file has the sections of ``SCHEMA``; every key has a type, a default (or is required)
and a one-line meaning. Unknown sections or keys, wrong types, non-finite numbers and
impossible geometry raise :class:`CaseError` with a one-line message; the CLI turns it into
exit status 2 before anything is written.

Frame: x along the bed from the upstream wall, y normal to it. Gravity is rotated by the slope,
``tan(theta) = slope_percent / 100``: ``g = (g sin theta, -g cos theta)``.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REQUIRED = object()  # marker: the key has no default


class CaseError(ValueError):
    """A case description that cannot be run (message is one line)."""

    def __init__(self, message: object = "") -> None:
        # user text (a quoted TOML key, a path) may hold newlines: keep the message one line
        super().__init__(_one_line(str(message)))


# section -> key -> (type, default, help). Types: float, int, bool, str, "floats" (list of float).
SCHEMA: dict[str, dict[str, tuple[Any, Any, str]]] = {
    "case": {
        "name": (str, "custom", "case name"),
        "description": (str, "", "one-line description"),
    },
    "flume": {
        "length": (float, REQUIRED, "m, along the bed from the upstream wall"),
        "height": (float, REQUIRED, "m, height of the VOF domain (and of the top wall if any)"),
        "slope_percent": (float, 0.0, "%, tan(theta) = slope/100"),
        "outflow": (bool, True, "open downstream end (material leaving is removed); false = wall"),
        "gravity": (float, 9.81, "m/s^2, magnitude of gravity"),
        "top_wall": (bool, False, "a no-slip wall at y = height (channel flows)"),
        "periodic": (bool, False, "periodic in x (channel flows); implies no end walls"),
        "body_force": ("floats", [], "m/s^2 [fx, fy]: replaces rotated gravity when given"),
    },
    "reservoir": {
        "length": (float, REQUIRED, "m, against the upstream wall"),
        "depth": (float, REQUIRED, "m"),
    },
    "obstacle": {
        "x": (float, 1.0, "m, upstream face"),
        "height": (float, 0.0, "m; 0 = no obstacle (the reference window is still recorded)"),
        "thickness": (float, 0.01, "m"),
        "window_width": (float, 0.012, "m, pressure window upstream of the face"),
        "reference_height": (float, 0.05, "m, window height when there is no obstacle"),
        "enabled": (bool, True, "false: no obstacle window at all (e.g. water column)"),
    },
    "sensors": {
        "x": ("floats", [], "m, sensor positions X1, X2, ..."),
        "band_width": (float, 0.006, "m, momentum band centred on each sensor"),
    },
    "fluid": {
        "density": (float, REQUIRED, "kg/m^3"),
        "rheology": (str, REQUIRED, "newtonian | bingham | herschel_bulkley"),
        "viscosity": (float, 0.0, "Pa s, Newtonian viscosity"),
        "yield_stress": (float, 0.0, "Pa, tau_c"),
        "consistency": (float, 0.0, "Pa s^n, K"),
        "index": (float, 1.0, "flow index n (1 for Bingham)"),
        "viscosity_max": (float, 0.0, "Pa s, cap of the apparent viscosity"),
    },
    "run": {
        "t_end": (float, REQUIRED, "s"),
        "output_interval": (float, 0.01, "s, sensor and front probes"),
        "pressure_interval": (float, 1e-3, "s, obstacle window probe (down to 1e-4)"),
        "snapshot_interval": (float, 0.5, "s, particle / field snapshots; 0 = final only"),
    },
    "sph": {
        "dx": (float, 0.006, "m, particle spacing"),
        "h_factor": (float, 1.2, "smoothing length h = h_factor * dx"),
        "sound_speed": (float, 20.0, "m/s, numerical sound speed c"),
        "smoothing_interval": (int, 20, "steps between density smoothings (0 = off)"),
        "cfl": (float, 0.25, "acoustic CFL: dt <= cfl h / c"),
        "force_factor": (float, 0.25, "body-force limit: dt <= f sqrt(h / |a|max)"),
        "viscous_factor": (float, 0.125, "viscous limit: dt <= f rho h^2 / mu"),
        "alpha": (float, 0.01, "Monaghan artificial viscosity a"),
        "eta_factor": (float, 0.1, "eta = eta_factor * h in the artificial viscosity"),
        "viscous_scheme": (str, "auto", "auto (implicit where the explicit viscous dt limit would bind) | explicit (the paper) | implicit (backward Euler)"),
        "viscous_operator": (str, "laplacian", "laplacian (Morris 1997, default) | stress (the paper's sigma form)"),
        "density_diffusion": (float, 0.1, "delta-SPH density diffusion (Molteni 2009); 0 = paper"),
        "neighbour_skin": (float, 0.3, "Verlet-list skin in units of h (0 = the list rebuilt every step, at most 1)"),
        "ghost_velocity": (str, "split", "split (free-slip image in continuity; Adami 2012) | no_slip (paper)"),
        "reorder": (bool, True, "put the particles back in column order at the Verlet list's rebuilds (faster on long flows; changes only the order of sums)"),
        "threads": (int, 0, "numba threads; 0 = all cores"),
    },
    "foam": {
        "dx": (float, 0.005, "m, cell size"),
        "max_co": (float, 0.5, "maximum Courant number"),
        "max_alpha_co": (float, 0.5, "maximum interface Courant number"),
        "ranks": (int, 1, "MPI ranks (1 = serial)"),
        "air_density": (float, 1.0, "kg/m^3"),
        "air_viscosity": (float, 1.48e-5, "m^2/s, kinematic"),
        "write_interval": (float, 0.5, "s, full field writes"),
        "max_delta_t": (float, 0.01, "s, cap of the adaptive time step"),
        "surface_tension": (float, 0.07, "N/m, liquid-air surface tension"),
    },
}
PHYSICAL_SECTIONS = ("flume", "reservoir", "obstacle", "sensors", "fluid", "run")
RHEOLOGIES = ("newtonian", "bingham", "herschel_bulkley")


class Section:
    """Attribute access over one validated section (read-only by convention)."""

    def __init__(self, values: dict[str, Any]):
        self.__dict__.update(values)

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class Case:
    """A validated case. ``data`` is the full nested dict with defaults filled in."""

    data: dict[str, dict[str, Any]]

    def __getattr__(self, section: str) -> Section:
        if section in SCHEMA:
            return Section(self.data[section])
        raise AttributeError(section)

    @property
    def name(self) -> str:
        return self.data["case"]["name"]

    @property
    def gravity_vector(self) -> tuple[float, float]:
        """Body force per unit mass in the bed-aligned frame (m/s^2)."""
        fl = self.data["flume"]
        if fl["body_force"]:
            return (float(fl["body_force"][0]), float(fl["body_force"][1]))
        theta = math.atan(fl["slope_percent"] / 100.0)
        return (fl["gravity"] * math.sin(theta), -fl["gravity"] * math.cos(theta))

    @property
    def has_obstacle(self) -> bool:
        ob = self.data["obstacle"]
        return ob["enabled"] and ob["height"] > 0.0

    @property
    def window_height(self) -> float:
        """Height of the pressure window: the obstacle's, or the reference height in h0 runs."""
        ob = self.data["obstacle"]
        return ob["height"] if ob["height"] > 0 else ob["reference_height"]

    def with_overrides(self, overrides: dict[str, Any]) -> "Case":
        return from_dict(_apply_overrides(self.data, overrides))

    def to_toml(self) -> str:
        return dumps_toml(self.data)

    def hash(self, sections: tuple[str, ...] = PHYSICAL_SECTIONS) -> str:
        """Stable hash of the given sections (baselines key on physics + one code's numerics)."""
        blob = json.dumps({s: self.data[s] for s in sections}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


# --------------------------------------------------------------------------- loading
def load(path: str | Path, overrides: dict[str, Any] | None = None) -> Case:
    """Read and validate a case file; ``overrides`` maps dotted keys to values."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            raw = f.read(1_000_001)  # never read a huge file whole
    except OSError as e:
        raise CaseError(f"cannot read case file {p}: {e.strerror or e}") from None
    except ValueError as e:  # e.g. an embedded NUL in the path
        raise CaseError(f"cannot read case file {str(p)!r}: {e}") from None
    if len(raw) > 1_000_000:
        raise CaseError(f"case file {p} is larger than 1 MB")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise CaseError(f"case file {p} is not UTF-8 text") from None
    return loads(text, overrides, source=str(p))


def loads(text: str, overrides: dict[str, Any] | None = None, source: str = "<case>") -> Case:
    try:
        data = tomllib.loads(text)
    except ValueError as e:  # TOMLDecodeError, or an integer beyond Python's digit limit
        raise CaseError(f"{source}: malformed TOML: {_one_line(str(e))}") from None
    except RecursionError:
        raise CaseError(f"{source}: malformed TOML: arrays or tables nested too deeply") from None
    return from_dict(_apply_overrides(data, overrides or {}))


def from_dict(data: dict[str, Any]) -> Case:
    """Validate a nested dict (unknown keys, types, ranges, geometry) into a :class:`Case`."""
    if not isinstance(data, dict):
        raise CaseError("a case must be a table of sections")
    out: dict[str, dict[str, Any]] = {}
    for section in data:
        if section not in SCHEMA:
            raise CaseError(f"unknown section [{section}] (known: {', '.join(SCHEMA)})")
        if not isinstance(data[section], dict):
            raise CaseError(f"[{section}] must be a table")
    for section, keys in SCHEMA.items():
        given = data.get(section, {})
        for key in given:
            if key not in keys:
                raise CaseError(f"unknown key {section}.{key} (known: {', '.join(keys)})")
        vals = {}
        for key, (typ, default, _help) in keys.items():
            if key in given:
                vals[key] = _coerce(f"{section}.{key}", given[key], typ)
            elif default is REQUIRED:
                raise CaseError(f"missing required value {section}.{key}")
            else:
                vals[key] = copy.copy(default)
        out[section] = vals
    _validate(out)
    return Case(out)


def parse_override(item: str) -> tuple[str, Any]:
    """Parse ``key=value`` (value as a TOML value, else a bare string)."""
    if "=" not in item:
        raise CaseError(f"--set expects key=value, got {item!r}")
    key, value = item.split("=", 1)
    key = key.strip()
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except (ValueError, KeyError):  # not a TOML value (or no value at all): a bare string
        parsed = value.strip()
    except RecursionError:
        raise CaseError(f"--set {key}: value nested too deeply") from None
    return key, parsed


def _apply_overrides(data: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    data = copy.deepcopy(data)
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        if len(parts) != 2 or parts[0] not in SCHEMA or parts[1] not in SCHEMA[parts[0]]:
            raise CaseError(f"unknown key {dotted!r} in override (use section.key)")
        sec = data.setdefault(parts[0], {})
        if not isinstance(sec, dict):
            raise CaseError(f"[{parts[0]}] must be a table")
        sec[parts[1]] = value
    return data


def _coerce(name: str, value: Any, typ: Any) -> Any:
    if typ is bool:
        if not isinstance(value, bool):
            raise CaseError(f"{name} must be true or false, got {_show(value)}")
        return value
    if typ is str:
        if not isinstance(value, str):
            raise CaseError(f"{name} must be a string, got {_show(value)}")
        if len(value) > 200:
            raise CaseError(f"{name} is longer than 200 characters")
        try:
            value.encode("utf-8")
        except UnicodeEncodeError:
            raise CaseError(f"{name} is not valid Unicode text") from None
        return value
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise CaseError(f"{name} must be an integer, got {_show(value)}")
        if abs(value) > 10**9:
            raise CaseError(f"{name} = {_show(value)} is out of range")
        return value
    if typ is float:
        return _number(name, value)
    if typ == "floats":
        if not isinstance(value, list):
            raise CaseError(f"{name} must be a list of numbers, got {_show(value)}")
        if len(value) > 100:
            raise CaseError(f"{name} has more than 100 entries")
        return [_number(f"{name}[{i}]", v) for i, v in enumerate(value)]
    raise AssertionError(typ)


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CaseError(f"{name} must be a number, got {_show(value)}")
    if isinstance(value, int) and abs(value) > 10**12:  # before float(): no OverflowError
        raise CaseError(f"{name} must be a finite number of sensible size, got {_show(value)}")
    v = float(value)
    if not math.isfinite(v) or abs(v) > 1e12:
        raise CaseError(f"{name} must be a finite number of sensible size, got {_show(value)}")
    return v


# the [sph] keys that name a method: their allowed values
SPH_CHOICES: dict[str, tuple[str, ...]] = {
    "viscous_scheme": ("auto", "explicit", "implicit"),
    "ghost_velocity": ("split", "no_slip"),
    "viscous_operator": ("stress", "laplacian"),
}


def _validate(d: dict[str, dict[str, Any]]) -> None:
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
    for key, allowed in SPH_CHOICES.items():
        if sph[key] not in allowed:
            names = ", ".join(allowed[:-1]) + " or " + allowed[-1]
            raise CaseError(f"sph.{key} must be {names}, got {sph[key]!r}")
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


def _one_line(msg: str) -> str:
    return " ".join(msg.split())


def _show(value: Any, limit: int = 60) -> str:
    """A short repr for messages; never fails (an int beyond the digit limit has no str)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**30:
        return f"an integer of about {value.bit_length() * 0.30103:.0f} digits"
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - whatever a hostile value does, the message stays
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --------------------------------------------------------------------------- writing
def dumps_toml(data: dict[str, dict[str, Any]]) -> str:
    """TOML text of a validated case, with each key's meaning as a comment."""
    lines: list[str] = []
    for section, keys in SCHEMA.items():
        if section not in data:
            continue
        lines.append(f"[{section}]")
        for key, (_t, _d, help_) in keys.items():
            if key in data[section]:
                lines.append(f"{key} = {_toml_value(data[section][key])}  # {help_}")
        lines.append("")
    return "\n".join(lines)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def _toml_string(v: str) -> str:
    """A TOML basic string (json.dumps would write astral characters as surrogate pairs,
    which TOML refuses, and leaves DEL unescaped)."""
    out = []
    for ch in v:
        o = ord(ch)
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif o < 0x20 or o == 0x7F:
            out.append(f"\\u{o:04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'
