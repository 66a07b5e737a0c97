"""The log-log plot of run time against error for ``compare bench``."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import FuncFormatter, LogLocator  # noqa: E402

from .bench_error import finite  # noqa: E402

SHOWN = {  # case -> error keys drawn (the table has them all)
    "dambreak_water": ("front_rms_shifted", "front_rms_raw", "height_rms"),
    "slope20_h5": ("front_l2", "depth_rms_X1", "pressure_peak_5ms", "force_peak_5ms"),
    "current_newtonian": ("front_error_max", "depth_rms_X2", "depth_rms_X3"),
}
TITLES = {"dambreak_water": "dambreak_water vs Martin & Moyce (1952)",
          "slope20_h5": "slope20_h5 vs VOF reference (5 mm)",
          "current_newtonian": "current_newtonian vs lubrication theory"}


def plot_error(res: dict[str, list[dict[str, Any]]], path: Path) -> None:
    """One panel per case: error against wall seconds per simulated second, one line per
    error measure and code (SPH filled, VOF open markers)."""
    cases = [c for c in SHOWN if c in res]
    fig, axes = plt.subplots(1, len(cases), figsize=(5.5 * len(cases), 4.2), squeeze=False)
    markers = "osD^v"
    for ax, case in zip(axes[0], cases):
        drawn = False
        for i, key in enumerate(SHOWN[case]):
            for code, fill in (("sph", True), ("vof", False)):
                # joined coarse to fine: a line follows the resolution, not the timing noise
                pts = sorted(((-r["dx"], r["wall_per_sim_s"], r["errors"].get(key))
                              for r in res[case] if r.get("ok") and r["code"] == code
                              and finite(r["errors"].get(key)) and finite(r["wall_per_sim_s"])))
                if not pts:
                    continue
                _, xs, ys = zip(*pts)
                ax.plot(xs, ys, marker=markers[i % len(markers)], linestyle="-" if fill else "--",
                        color=f"C{i}", markerfacecolor=f"C{i}" if fill else "none",
                        label=f"{code.upper()} {key}")
                if i == 0:
                    for mdx, x, y in pts:
                        ax.annotate(f"{-1e3 * mdx:.3g} mm", (x, y), textcoords="offset points",
                                    xytext=(4, -10), fontsize=7)
                drawn = True
        ax.set_xscale("log")
        ax.set_yscale("log")
        xs_all = [x for line in ax.get_lines() for x in line.get_xdata()]
        if xs_all and max(xs_all) < 3 * min(xs_all):  # widen a narrow range: some ticks show
            mid = (min(xs_all) * max(xs_all)) ** 0.5
            ax.set_xlim(mid / 2, mid * 2)
        ax.xaxis.set_minor_locator(LogLocator(base=10, subs=(2.0, 5.0)))
        ax.xaxis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.set_xlabel("wall time per simulated second (s/s)")
        ax.set_ylabel("relative error")
        ax.set_title(TITLES[case], fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        if drawn:
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
