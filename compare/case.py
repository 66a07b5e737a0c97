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

from .case_checks import validate
from .case_error import CaseError, one_line, show_value

REQUIRED = object()  # marker: the key has no default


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
        "solver": (str, "interFoam", "interFoam (alpha by MULES, the stored baselines') | interIsoFoam (geometric, isoAdvector: less air under the mud, docs/front_lag.md)"),
    },
}
PHYSICAL_SECTIONS = ("flume", "reservoir", "obstacle", "sensors", "fluid", "run")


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
        raise CaseError(f"{source}: malformed TOML: {one_line(str(e))}") from None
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
    validate(out)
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
            raise CaseError(f"{name} must be true or false, got {show_value(value)}")
        return value
    if typ is str:
        if not isinstance(value, str):
            raise CaseError(f"{name} must be a string, got {show_value(value)}")
        if len(value) > 200:
            raise CaseError(f"{name} is longer than 200 characters")
        try:
            value.encode("utf-8")
        except UnicodeEncodeError:
            raise CaseError(f"{name} is not valid Unicode text") from None
        return value
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise CaseError(f"{name} must be an integer, got {show_value(value)}")
        if abs(value) > 10**9:
            raise CaseError(f"{name} = {show_value(value)} is out of range")
        return value
    if typ is float:
        return _number(name, value)
    if typ == "floats":
        if not isinstance(value, list):
            raise CaseError(f"{name} must be a list of numbers, got {show_value(value)}")
        if len(value) > 100:
            raise CaseError(f"{name} has more than 100 entries")
        return [_number(f"{name}[{i}]", v) for i, v in enumerate(value)]
    raise AssertionError(typ)


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CaseError(f"{name} must be a number, got {show_value(value)}")
    if isinstance(value, int) and abs(value) > 10**12:  # before float(): no OverflowError
        raise CaseError(f"{name} must be a finite number of sensible size, got {show_value(value)}")
    v = float(value)
    if not math.isfinite(v) or abs(v) > 1e12:
        raise CaseError(f"{name} must be a finite number of sensible size, got {show_value(value)}")
    return v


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
