"""The report's figures (matplotlib, Agg): each function returns a figure, saved as PNG.

SPH is always blue and VOF orange; solid lines are SPH, dashed VOF; filtered signals are
thick, raw ones thin and pale. A missing side is simply not drawn (the legend says what is).
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from . import filters as F  # noqa: E402
from .case import Case  # noqa: E402
from .experiments import load_table  # noqa: E402
from .lubrication import CASES as LUBRICATION_CASES  # noqa: E402
from .lubrication import of_case as lubrication_current  # noqa: E402
from .metrics import first_contact  # noqa: E402
from .series import Series  # noqa: E402

STYLE = {"sph": {"color": "tab:blue", "ls": "-", "label": "SPH"},
         "foam": {"color": "tab:orange", "ls": "--", "label": "VOF"}}
Runs = dict[str, Series]  # code -> series (only the codes that ran)


def _fig(nrows: int = 1, ncols: int = 1, h: float = 3.6, **kw) -> tuple[Figure, np.ndarray]:
    fig, axes = plt.subplots(nrows, ncols, figsize=(9, h * nrows), squeeze=False, **kw)
    return fig, axes.ravel()


def _line(ax, s: Series, code: str, quantity: str, probe: str, scale: float = 1.0,
          **kw) -> None:
    t, v = s.get(quantity, probe)
    if len(t):
        st = {**STYLE[code], **kw}
        ax.plot(t, v * scale, color=st["color"], ls=st["ls"], label=st["label"],
                lw=st.get("lw", 1.6), alpha=st.get("alpha", 1.0))


def _ends(runs: Runs) -> list[float]:
    """The last front sample time of each run."""
    return [float(s.get("front", "bed")[0].max(initial=0.0)) for s in runs.values()]


def time_view(runs: Runs, margin: float = 0.15) -> float | None:
    """End of the time axis when one run is much longer than the other (a 10 s VOF baseline
    beside a short SPH run would squeeze the SPH curves): the shorter end plus ``margin`` of
    it; None when the runs end within a factor 1.5 of each other (or only one ran)."""
    ends = _ends(runs)
    if len(ends) < 2 or min(ends) <= 0.0 or max(ends) <= 1.5 * min(ends):
        return None
    return min(ends) * (1.0 + margin)


def clip_time(s: Series, t_hi: float) -> Series:
    """The rows of a series up to ``t_hi``."""
    keep = s.time <= t_hi
    return Series(s.time[keep], s.quantity[keep], s.probe[keep], s.value[keep])


def save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def front(runs: Runs, case: Case) -> Figure:
    """Front position against time; Martin & Moyce points for the water column."""
    fig, (ax,) = _fig(h=4.2)
    for code, s in runs.items():
        _line(ax, s, code, "front", "bed")
    if case.name == "dambreak_water":
        a, g = case.reservoir.length, case.flume.gravity
        d = load_table("martin_moyce_1952_front.csv")
        ax.plot(d[:, 0] / math.sqrt(2 * g / a), d[:, 1] * a, "ko", ms=4, mfc="none",
                label="Martin & Moyce (1952)")
    ends = _ends(runs)
    if case.name in LUBRICATION_CASES and max(ends, default=0.0) > 0.0:
        t = np.linspace(0.0, max(ends), 101)
        ax.plot(t, lubrication_current(case, t).front, "k:", lw=1.4, label="lubrication theory")
    for i, xs in enumerate(case.sensors.x):
        ax.axhline(xs, color="0.6", lw=0.8, ls=":")
        ax.text(ax.get_xlim()[0], xs, f" X{i + 1}", va="bottom", fontsize=8, color="0.4")
    if case.has_obstacle:
        ax.axhspan(case.obstacle.x, case.obstacle.x + case.obstacle.thickness, color="0.3",
                   alpha=0.3, label=f"obstacle ({case.obstacle.height * 100:g} cm)")
    ax.set(xlabel="time since release t (s)", ylabel="front position x (m)",
           title=f"{case.name}: surge front on the bed")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    return fig


def per_sensor(runs: Runs, case: Case, quantity: str, ylabel: str, title: str) -> Figure:
    """One panel per sensor X1..Xn for ``quantity`` (one y scale: a sensor the flow has not
    reached yet shows a flat line, not its round-off blown up)."""
    n = max(1, len(case.sensors.x))
    fig, axes = _fig(n, 1, h=2.4, sharex=True, sharey=True)
    for i, ax in enumerate(axes):
        probe = f"X{i + 1}"
        for code, s in runs.items():
            _line(ax, s, code, quantity, probe)
        xs = case.sensors.x[i] if case.sensors.x else float("nan")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{probe} (x = {xs:g} m)", fontsize=9, loc="left")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8)  # before the flow arrives: empty
    axes[-1].set_xlabel("time since release t (s)")
    fig.suptitle(f"{case.name}: {title}", y=1.0)
    return fig


def integrated_momentum(runs: Runs, case: Case) -> Figure:
    """Integrated momentum at all sensors on one panel (colour = code, marker = sensor)."""
    fig, (ax,) = _fig(h=4.0)
    markers = "os^vD"
    for code, s in runs.items():
        for i, _ in enumerate(case.sensors.x):
            t, v = s.get("integrated_momentum", f"X{i + 1}")
            if len(t):
                every = max(1, len(t) // 12)
                ax.plot(t, v, color=STYLE[code]["color"], ls=STYLE[code]["ls"],
                        marker=markers[i % 5], markevery=every, ms=5,
                        label=f"{STYLE[code]['label']} X{i + 1}")
    ax.set(xlabel="time since release t (s)", ylabel="integrated momentum (kg/m)",
           title=f"{case.name}: integrated momentum (paper eq. 15)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    return fig


def obstacle(runs: Runs, case: Case, window: float) -> Figure:
    """Window pressure (raw and filtered), a zoom on the rise, and the face force."""
    fig, axes = _fig(3, 1, h=2.8)
    ax_p, ax_z, ax_f = axes
    top, contact, peaks = 0.0, [], []
    for code, s in runs.items():
        t, p = s.get("pressure_max", "obstacle")
        if not len(t):
            continue
        st = STYLE[code]
        tf, pf = F.moving_average(t, p, window)
        rp = F.peak(t, p)
        fp = F.peak(tf, pf)
        top = max(top, fp[0])
        peaks.append(fp[0])
        for ax in (ax_p, ax_z):
            ax.plot(t, p / 1e3, color=st["color"], lw=0.6, alpha=0.35,
                    label=f"{st['label']} raw (peak {rp[0] / 1e3:.3g} kPa)")
            ax.plot(tf, pf / 1e3, color=st["color"], ls=st["ls"], lw=2,
                    label=f"{st['label']} {window * 1e3:g} ms average")
        c = first_contact(s)
        if c is not None:
            contact.append(c)
            ax_z.axvline(c, color=st["color"], lw=0.8, ls=":")
        tF, fF = s.get("force", "obstacle")
        tFf, fFf = F.moving_average(tF, fF, window)
        ax_f.plot(tF, fF, color=st["color"], lw=0.6, alpha=0.35)
        ax_f.plot(tFf, fFf, color=st["color"], ls=st["ls"], lw=2,
                  label=f"{st['label']} force ({window * 1e3:g} ms average)")
    scale = "linear"
    if top > 0:
        for ax in (ax_p, ax_z):
            ax.set_ylim(min(0.0, ax.get_ylim()[0]), 1.5 * top / 1e3)
        if len(peaks) == 2 and min(peaks) > 0 and max(peaks) / min(peaks) > 5:
            scale = "symlog"  # peaks an order of magnitude apart: keep the smaller readable
            for ax in (ax_p, ax_z):
                ax.set_yscale("symlog", linthresh=1.0)
                ax.set_ylim(bottom=-1.0)  # raw suction spikes clipped: the space is for peaks
    if contact:
        ax_z.set_xlim(min(contact) - 0.01, max(contact) + 0.05)
        ax_z.set_title("zoom on the rise (dotted: first contact)", fontsize=9, loc="left")
    what = "obstacle window" if case.has_obstacle else "reference window (no obstacle)"
    ax_p.set_title(f"{case.name}: maximum gauge pressure in the {what} "
                   "(raw clipped at 1.5x the filtered peak)", fontsize=9, loc="left")
    ax_p.legend(fontsize=7, ncol=2, loc="upper left")
    for ax in (ax_p, ax_z):
        ax.set_ylabel("pressure (kPa)" + (", symlog" if scale == "symlog" else ""))
    ax_f.set_ylabel("force (N/m)")
    ax_f.set_title("force on the upstream face (per unit width)", fontsize=9, loc="left")
    ax_f.legend(fontsize=7, loc="upper left")
    ax_f.set_xlabel("time since release t (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
