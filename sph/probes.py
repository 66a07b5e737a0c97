"""Probes evaluated during a run, so no full field dump is needed at high frequency.

Each probe has a name, an interval and ``sample(state, t) -> rows`` giving
(time, quantity, probe, value) rows in SI units per unit width:

- ``FrontProbe``: largest x of the main fluid body within ``band`` of the bed, plus dx/2;
  clusters of near-bed particles separated by gaps wider than the kernel support (solid
  obstacles do not count as gaps) with fewer than ``min_cluster`` particles are drops.
- ``SectionProbe``: at x_s, depth = integral of the kernel-interpolated fluid fraction
  phi = sum_b V_b W along the bed normal, discharge = integral of phi u_x, velocity =
  discharge / depth, and over a band of width w centred on x_s: momentum = sum m u_x / w,
  kinetic energy = sum m |u|^2 / (2 w), plus the time integral of momentum.
- ``WindowProbe``: gauge pressure max and mean of the fluid particles in a window, force =
  integral over the face x = x_face, 0 <= y <= height of the interpolated pressure
  sum_b V_b P_b W (ghosts included, so a wall face sees its extrapolated pressure), impulse,
  and the time of first contact.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .kernel import w
from .neighbours import min_image, sorted_cells

Row = tuple[float, str, str, float]


@njit(cache=True)
def interpolate(px, py, x, y, m, rho, fields, h, grid, start, order):
    """Kernel sums at points: out[:, 0] = sum V_b W, out[:, 1 + k] = sum V_b f_k(b) W."""
    npt = px.shape[0]
    nfld = fields.shape[0]
    out = np.zeros((npt, 1 + nfld))
    x0, y0, sx, sy = grid[0], grid[1], grid[2], grid[3]
    ncx, ncy, period = int(grid[4]), int(grid[5]), grid[6]
    support2 = 4.0 * h * h
    for i in range(npt):
        ix = int(math.floor((px[i] - x0) / sx))
        iy = int(math.floor((py[i] - y0) / sy))
        for dj in range(-1, 2):
            jy = iy + dj
            if jy < 0 or jy >= ncy:
                continue
            for di in range(-1, 2):
                jx = ix + di
                if period > 0.0:
                    jx = jx % ncx
                elif jx < 0 or jx >= ncx:
                    continue
                c = jy * ncx + jx
                for kk in range(start[c], start[c + 1]):
                    b = order[kk]
                    dx = min_image(px[i] - x[b], period)
                    dy = py[i] - y[b]
                    r2 = dx * dx + dy * dy
                    if r2 >= support2:
                        continue
                    wv = m[b] / rho[b] * w(math.sqrt(r2), h)
                    out[i, 0] += wv
                    for k in range(nfld):
                        out[i, 1 + k] += wv * fields[k, b]
    return out


@dataclass
class State:
    """What probes read: all particles (fluid first, then ghosts) and the cell lists."""

    t: float
    nf: int
    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    v: np.ndarray
    rho: np.ndarray
    p: np.ndarray
    m: np.ndarray
    h: float
    dx: float
    grid: np.ndarray
    start: np.ndarray
    order: np.ndarray

    def kernel_sums(self, px: np.ndarray, py: np.ndarray, *fields: np.ndarray) -> np.ndarray:
        f = np.vstack(fields) if fields else np.zeros((0, len(self.x)))
        return interpolate(px, py, self.x, self.y, self.m, self.rho, f, self.h, self.grid,
                           self.start, self.order)

    def normal_line(self, x_s: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Points along the bed normal at x_s, from the bed to above the highest particle."""
        top = float(self.y[: self.nf].max()) + 2 * self.h if self.nf else 0.0
        dy = self.dx / 4
        ys = (np.arange(max(1, int(math.ceil(top / dy)))) + 0.5) * dy
        return np.full_like(ys, x_s), ys, dy


@dataclass
class Probe:
    name: str
    interval: float

    def sample(self, s: State) -> list[Row]:  # pragma: no cover - interface
        raise NotImplementedError


@dataclass
class FrontProbe(Probe):
    band: float = 0.02
    min_cluster: int = 8
    solids: tuple[tuple[float, float], ...] = ()  # x-intervals of obstacles

    def sample(self, s: State) -> list[Row]:
        xs = np.sort(s.x[: s.nf][s.y[: s.nf] < self.band])
        if len(xs) == 0:
            return [(s.t, "front", self.name, 0.0)]
        gaps = np.diff(xs)
        for lo, hi in self.solids:  # an obstacle's thickness is no gap in the fluid body
            gaps -= np.clip(np.minimum(xs[1:], hi) - np.maximum(xs[:-1], lo), 0.0, None)
        breaks = np.flatnonzero(gaps > 2 * s.h)
        starts = np.concatenate(([0], breaks + 1))
        ends = np.concatenate((breaks, [len(xs) - 1]))
        big = (ends - starts + 1) >= self.min_cluster
        front = xs[ends[big]].max() if big.any() else xs[ends[np.argmax(ends - starts)]]
        return [(s.t, "front", self.name, float(front + s.dx / 2))]


@dataclass
class SectionProbe(Probe):
    x: float = 0.0
    band_width: float = 0.006
    depth_only: bool = False
    min_depth: float = 1e-3
    _integral: float = 0.0
    _last: tuple[float, float] | None = None

    def sample(self, s: State) -> list[Row]:
        px, py, dy = s.normal_line(self.x)
        sums = s.kernel_sums(px, py, s.u)
        depth = float(sums[:, 0].sum() * dy)
        if self.depth_only:
            return [(s.t, "depth", self.name, depth)]
        q = float(sums[:, 1].sum() * dy)
        xf, uf, vf, mf = s.x[: s.nf], s.u[: s.nf], s.v[: s.nf], s.m[: s.nf]
        band = np.abs(xf - self.x) < self.band_width / 2
        mom = float((mf[band] * uf[band]).sum() / self.band_width)
        ke = float((0.5 * mf[band] * (uf[band] ** 2 + vf[band] ** 2)).sum() / self.band_width)
        if self._last is not None:  # trapezoidal time integral of momentum
            self._integral += 0.5 * (mom + self._last[1]) * (s.t - self._last[0])
        self._last = (s.t, mom)
        vel = q / depth if depth > self.min_depth else 0.0
        n = self.name
        return [(s.t, "depth", n, depth), (s.t, "discharge", n, q), (s.t, "velocity", n, vel),
                (s.t, "momentum", n, mom), (s.t, "integrated_momentum", n, self._integral),
                (s.t, "kinetic_energy", n, ke)]


@njit(cache=True)
def window_sample(t, nf, x, y, p, m, rho, h, win, out):
    """One window sample into ``out[win[6]]`` (t, pressure max, mean, force, particles inside)
    and the next sample time into ``win[4]``; ``win`` = (x_face, width, height, interval,
    next time, point spacing, samples). Compiled, so the step loop samples without leaving.
    The face pressure is interpolated from the particles (fluid and ghosts) within 2h of the
    face only, binned on their own: the step loop need not build the cells of every particle.
    """
    x_face, width, height, dy = win[0], win[1], win[2], win[5]
    pmax, psum, inside = -np.inf, 0.0, 0
    for i in range(nf):
        if x_face - width <= x[i] <= x_face and y[i] <= height:
            pmax = max(pmax, p[i])
            psum += p[i]
            inside += 1
    npt = int(math.ceil(height / dy))
    ys = (np.arange(npt) + 0.5) * dy
    ys = ys[ys < height]
    reach = 2.0 * h
    near = np.nonzero((np.abs(x - x_face) < reach) & (y < height + reach))[0]
    xn, yn = x[near], y[near]
    sums = np.zeros((ys.shape[0], 2))
    if near.shape[0] > 0:
        grid, start, order, _, _ = sorted_cells(xn, yn, reach, 0.0)
        sums = interpolate(np.full(ys.shape[0], x_face), ys, xn, yn, m[near], rho[near],
                           p[near].reshape((1, -1)), h, grid, start, order)
    row = int(win[6])
    out[row, 0] = t
    out[row, 1] = pmax if inside else 0.0
    out[row, 2] = psum / inside if inside else 0.0
    out[row, 3] = sums[:, 1].sum() * dy
    out[row, 4] = inside
    win[6] += 1
    win[4] = (math.floor(t / win[3] + 1e-9) + 1.0) * win[3]


@dataclass
class WindowProbe(Probe):
    """Gauge pressure in the window [x_face - width, x_face] x [0, height] and the force on
    the face. The solver samples it inside the step loop (``window_sample``) and hands the
    samples to ``ingest``; ``sample`` gives the same rows from a ``State``."""

    x_face: float = 1.0
    width: float = 0.012
    height: float = 0.05
    first_contact: float | None = None
    _impulse: float = 0.0
    _last: tuple[float, float] | None = None

    def spec(self, dx: float) -> np.ndarray:
        """The ``win`` array of ``window_sample`` (first sample due at t = 0)."""
        return np.array([self.x_face, self.width, self.height, self.interval, 0.0, dx / 4, 0.0])

    def sample(self, s: State) -> list[Row]:
        win = self.spec(s.dx)
        out = np.zeros((1, 5))
        window_sample(s.t, s.nf, s.x, s.y, s.p, s.m, s.rho, s.h,
                      win, out)
        return self.ingest(out)

    def ingest(self, samples: np.ndarray) -> list[Row]:
        """Rows of the samples (t, pmax, pmean, force, inside), with the impulse (trapezoidal
        time integral of the force) and the first contact."""
        rows: list[Row] = []
        n = self.name
        for t, pmax, pmean, force, inside in samples:
            t = float(t)
            if inside and self.first_contact is None:
                self.first_contact = t
                rows.append((t, "first_contact", n, t))
            if self._last is not None:
                self._impulse += 0.5 * (force + self._last[1]) * (t - self._last[0])
            self._last = (t, float(force))
            rows += [(t, "pressure_max", n, float(pmax)), (t, "pressure_mean", n, float(pmean)),
                     (t, "force", n, float(force)), (t, "impulse", n, self._impulse)]
        return rows
