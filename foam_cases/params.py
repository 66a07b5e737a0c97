"""Plain parameters of a flume case for OpenFOAM: geometry, fluid (OpenFOAM units), numerics.

This is all the generator needs; it knows nothing about case files. Lengths in metres, times in
seconds, kinematic viscosities in m^2/s (OpenFOAM's incompressible convention: the mud's
Herschel-Bulkley coefficients are the dynamic ones divided by the density).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any


# the VOF solvers a case may run: the same two-phase model, two ways of advecting alpha
SOLVERS = ("interFoam", "interIsoFoam")


class ParamError(ValueError):
    """Parameters that cannot make a valid OpenFOAM case (one-line message)."""


@dataclass
class FlumeParams:
    """Everything that varies between generated cases.

    Attributes
    ----------
    length, height : float
        Flume length along the bed and height of the domain (m).
    gravity : tuple of float
        Body force per unit mass in the bed-aligned frame (m/s^2), e.g. (g sin t, -g cos t).
    reservoir_length, reservoir_depth : float
        Initial mud block against the upstream wall (m).
    obstacle_x, obstacle_height, obstacle_thickness : float
        Upstream face position, height and thickness of the obstacle (m); height 0 = none.
    window : tuple of float or None
        Pressure window ``(x0, x1, height)``; None = no obstacle probes at all.
    sensors : list of float
        Sensor positions along the bed (m).
    outflow : bool
        Open downstream end; otherwise a wall.
    top_wall : bool
        A wall at the top instead of the open atmosphere.
    rheology : str
        ``"herschel_bulkley"`` (k, n, tau0, nu0 used) or ``"newtonian"`` (nu used).
    rho, nu, k, n, tau0, nu0 : float
        Mud density (kg/m^3) and kinematic coefficients.
    rho_air, nu_air, sigma : float
        Air density, kinematic viscosity and surface tension (N/m).
    dx : float
        Target cell size (m); each block gets the nearest whole number of cells.
    t_end, output_interval, write_interval, max_delta_t : float
        End time, probe interval, full-field write interval and time-step cap (s).
    max_co, max_alpha_co : float
        Courant limits of the adaptive time step.
    ranks : int
        MPI ranks (1 = serial).
    phase : str
        Name of the liquid phase (field ``alpha.<phase>``).
    solver : str
        ``"interFoam"`` (alpha advected by MULES with interface compression) or
        ``"interIsoFoam"`` (geometric advection of the interface, isoAdvector: Roenby et al.
        2016), one of ``SOLVERS``.
    """

    length: float = 3.0
    height: float = 0.4
    gravity: tuple[float, float] = (1.923848, -9.619239)
    reservoir_length: float = 0.45
    reservoir_depth: float = 0.3
    obstacle_x: float = 1.0
    obstacle_height: float = 0.05
    obstacle_thickness: float = 0.01
    window: tuple[float, float, float] | None = (0.988, 1.0, 0.05)
    sensors: list[float] = field(default_factory=lambda: [1.2, 1.5, 1.8])
    outflow: bool = True
    top_wall: bool = False
    rheology: str = "herschel_bulkley"
    rho: float = 2000.0
    nu: float = 0.0
    k: float = 0.01
    n: float = 1.0
    tau0: float = 0.0175
    nu0: float = 0.5
    rho_air: float = 1.0
    nu_air: float = 1.48e-5
    sigma: float = 0.07
    dx: float = 0.01
    t_end: float = 10.0
    output_interval: float = 0.01
    write_interval: float = 0.5
    max_delta_t: float = 0.01
    max_co: float = 0.5
    max_alpha_co: float = 0.5
    ranks: int = 1
    phase: str = "mud"
    solver: str = "interFoam"

    @property
    def has_obstacle(self) -> bool:
        return self.obstacle_height > 0.0

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["gravity"] = list(self.gravity)
        if self.window is not None:
            d["window"] = list(self.window)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "FlumeParams":
        d = dict(d)
        d["gravity"] = tuple(d["gravity"])
        if d.get("window") is not None:
            d["window"] = tuple(d["window"])
        return cls(**d)

    def check(self) -> None:
        """Raise :class:`ParamError` unless the parameters make a meshable, runnable case."""
        for name in ("length", "height", "reservoir_length", "reservoir_depth", "rho", "dx",
                     "t_end", "output_interval", "write_interval", "max_delta_t", "max_co",
                     "max_alpha_co", "rho_air", "nu_air"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParamError(f"{name} must be a positive number, got {v!r}")
        if self.ranks < 1:
            raise ParamError(f"ranks must be at least 1, got {self.ranks}")
        if self.rheology == "newtonian":
            if not self.nu > 0:
                raise ParamError("a Newtonian mud needs nu > 0")
        elif self.rheology == "herschel_bulkley":
            if not (self.k > 0 and self.nu0 > 0 and self.tau0 >= 0 and self.n > 0):
                raise ParamError("Herschel-Bulkley needs k > 0, nu0 > 0, tau0 >= 0, n > 0")
        else:
            raise ParamError(f"unknown rheology {self.rheology!r}")
        if self.reservoir_length > self.length or self.reservoir_depth > self.height:
            raise ParamError("the reservoir does not fit in the flume")
        if self.has_obstacle:
            if self.obstacle_thickness <= 0:
                raise ParamError("obstacle_thickness must be positive")
            if not (self.reservoir_length <= self.obstacle_x
                    and self.obstacle_x + self.obstacle_thickness < self.length):
                raise ParamError("the obstacle must stand between the reservoir and the end")
            if self.obstacle_height >= self.height:
                raise ParamError("the obstacle reaches the top of the domain")
            # Judged on the requested dx, not on the rounded cell count: 1.7 cells rounded
            # up to 2 would hide a mesh too coarse for the obstacle.
            ratio = self.obstacle_height / self.dx
            if ratio < 2 - 1e-9:
                raise ParamError(
                    f"dx = {self.dx} m gives {ratio:.2g} cells over the {self.obstacle_height} m "
                    "obstacle: at least 2 are needed to resolve it")
        if self.window is not None:
            x0, x1, h = self.window
            if not (0 <= x0 < x1 <= self.length and 0 < h < self.height):
                raise ParamError(f"window {self.window} lies outside the flume")
        for x in self.sensors:
            if not (0 < x < self.length):
                raise ParamError(f"sensor x = {x} m lies outside the flume")
        if self.solver not in SOLVERS:
            raise ParamError(f"solver must be {' or '.join(SOLVERS)}, got {self.solver!r}")
        if not self.phase.isidentifier():
            raise ParamError(f"phase name {self.phase!r} is not a plain word")
