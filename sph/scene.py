"""What the solver is given: particles, walls, material, numerics, and when to stop.

A ``Scene`` knows nothing about flumes or OpenFOAM; the ``compare`` package builds one from a
case file. ``block_of_particles`` and ``hydrostatic_density`` help build initial conditions.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .geometry import Domain
from .rheology import Rheology


@dataclass(frozen=True)
class Numerics:
    """Numerical parameters of the weakly compressible scheme (SI units)."""

    dx: float
    h_factor: float = 1.2
    sound_speed: float = 20.0
    smoothing_interval: int = 20    # steps; 0 = no density smoothing
    cfl: float = 0.25               # dt <= cfl h / (c + |u|max)
    force_factor: float = 0.25      # dt <= f sqrt(h / |a|max)
    viscous_factor: float = 0.125   # dt <= f rho h^2 / mu (explicit viscous limit)
    alpha: float = 0.01             # Monaghan artificial viscosity
    eta_factor: float = 0.1         # eta = eta_factor h
    background_pressure: float = 0.0
    viscous_operator: str = "laplacian"  # "laplacian" (Morris 1997) or "stress" (the paper's)
    # "explicit", "implicit" (laplacian only), or "auto": implicit where the explicit viscous
    # limit is shorter than the acoustic one (see ``viscous_scheme_for``)
    viscous_scheme: str = "auto"
    density_diffusion: float = 0.1       # delta of Molteni & Colagrossi (2009); 0 = the paper
    # "split": ghosts carry the free-slip image of the velocity in continuity and artificial
    # viscosity, the no-slip one in the viscous term (Adami et al. 2012); "no_slip": the paper's
    ghost_velocity: str = "split"
    # Verlet-list skin in units of h (``sph.verlet``); 0 rebuilds the list at every step in
    # which a particle moved
    neighbour_skin: float = 0.3
    # put the particles back in column order at the list's rebuilds (``stepper.run_steps``)
    reorder: bool = True

    @property
    def h(self) -> float:
        return self.h_factor * self.dx


def viscous_scheme_for(numerics: Numerics, rheology: Rheology, density: float) -> str:
    """The viscous time integration a scene needs: ``"implicit"`` or ``"explicit"``.

    ``"auto"`` resolves to implicit when the explicit viscous limit
    dt_nu = f_nu rho0 h^2 / mu_bound would be shorter than the acoustic one at rest,
    dt_c = cfl h / c (the acoustic step only shrinks as the flow speeds up, so it stays the
    binding limit of the implicit run), and to explicit otherwise: the flume's mu_max =
    1000 Pa s gives dt_nu = 1.3e-5 s against dt_c = 9e-5 s at dx = 6 mm; water's dt_nu is
    about a second. The implicit scheme needs the Laplacian viscous operator; the stress
    form stays explicit.
    """
    if numerics.viscous_scheme != "auto":
        return numerics.viscous_scheme
    mu = rheology.mu_bound
    if numerics.viscous_operator != "laplacian" or not mu > 0.0:  # mu = 0: inviscid
        return "explicit"
    h = numerics.h
    dt_nu = numerics.viscous_factor * density * h * h / mu
    dt_c = numerics.cfl * h / numerics.sound_speed
    return "implicit" if dt_nu < dt_c else "explicit"


@dataclass
class Scene:
    """Initial particles (per unit width: mass = rho dx^2), walls, material and run length."""

    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    v: np.ndarray
    rho: np.ndarray
    mass: np.ndarray
    domain: Domain
    rheology: Rheology
    density: float                  # rho0 of the equation of state
    numerics: Numerics
    body_force: tuple[float, float]
    t_end: float
    name: str = "scene"
    extra: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.x)

    @property
    def viscous_scheme(self) -> str:
        """``"explicit"`` or ``"implicit"``: ``numerics.viscous_scheme`` with "auto" resolved."""
        return viscous_scheme_for(self.numerics, self.rheology, self.density)

    def pressure(self) -> np.ndarray:
        """P = P0 + c^2 (rho - rho0)."""
        c = self.numerics.sound_speed
        return self.numerics.background_pressure + c * c * (self.rho - self.density)


def block_of_particles(x0: float, x1: float, y0: float, y1: float,
                       dx: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Particles on a lattice filling [x0, x1] x [y0, y1] exactly (cell centres).

    The counts are the nearest whole numbers of spacings dx; the spacing is then stretched to
    fit (sx = (x1 - x0) / nx, sy likewise), so the block has the requested volume whatever dx:
    a block shorter than its container leaves a gap at a wall that spoils the pressure there
    (measured: 200 % errors at the wall of a tank 33.3 spacings wide). Returns x, y and the
    area sx sy of one particle.
    """
    nx = max(1, int(round((x1 - x0) / dx)))
    ny = max(1, int(round((y1 - y0) / dx)))
    sx, sy = (x1 - x0) / nx, (y1 - y0) / ny
    xs = x0 + (np.arange(nx) + 0.5) * sx
    ys = y0 + (np.arange(ny) + 0.5) * sy
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return gx.ravel(), gy.ravel(), sx * sy


def hydrostatic_density(y: np.ndarray, top: float, gy: float, rho0: float,
                        c: float) -> np.ndarray:
    """Density giving P = rho0 |gy| (top - y) through the linear equation of state."""
    p = rho0 * (-gy) * (top - y)
    return rho0 + p / (c * c)
