"""PNG plots in the style of the paper's figure 9: required force over the waypoints,
one line per surface pair, the mated evaluation N+1* marked. Headless (Agg).

The drawing needs only :class:`~solver.plot_data.PlotCable` (names, labels and
force rows, a few kB), so that `solver.outputs.plot_workers` can draw in other processes.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from solver.plot_data import (
    PlotCable,
    PlotGripper,
    PlotPair,
    _safe,  # noqa: F401 - solver.sweep.plots names its files with it
    plot_data,
    plot_path,
)

__all__ = ["PlotCable", "PlotGripper", "PlotPair", "plot_data", "plot_gripper", "plot_path",
           "render_png", "write_plots"]

if TYPE_CHECKING:  # the study is not imported at run time: the plot workers need no solver
    from solver.study import CableResult, GripperResult, StudyResult

FIG_HEIGHT_IN = 4.2
MARGINS_IN = (0.82, 0.1, 0.55, 0.3)   # left, right, bottom, top: room for the axis labels


def plot_gripper(ax, cab: CableResult | PlotCable, gr: GripperResult | PlotGripper, *,
                 mating_level: bool = True) -> None:
    """Draw one gripper's curves on ``ax`` (shared with the desktop results view)."""
    n = cab.n_waypoints
    x = np.arange(1, n + 2)
    labels = cab.labels()
    for pf in gr.pairs:
        f = np.asarray(pf.forces, float)
        finite = np.where(np.isfinite(f), f, np.nan)
        (line,) = ax.plot(x[:n], finite[:n], marker="o", ms=4, label=pf.surface_pair)
        ax.plot(x[n - 1:], finite[n - 1:], ls=":", color=line.get_color())
        ax.plot(x[n], finite[n], marker="*", ms=11, color=line.get_color(), ls="none")
        if mating_level and np.isfinite(pf.mating_only):
            ax.axhline(pf.mating_only, color=line.get_color(), lw=0.6, ls="--", alpha=0.5)
        bad = ~np.isfinite(f)
        if bad.any():
            top = np.nanmax(finite) if np.isfinite(finite).any() else 1.0
            ax.plot(x[bad], np.full(bad.sum(), top * 1.05), "x", color=line.get_color())
    ax.set_xticks(x)
    ax.set_xticklabels(labels, fontsize=8)
    ax.set_xlabel(f"waypoint ({labels[-1]} = mounted + mating force; dashed: mating only)")
    ax.set_ylabel("required grasp force per jaw [N]")
    ax.set_title(f"{cab.name} — gripper {gr.gripper}")
    ax.grid(True, alpha=0.3)
    ax.set_ylim(bottom=0)
    if gr.pairs:
        ax.legend(fontsize=8)


def write_plots(res: StudyResult, folder: Path) -> list[Path]:
    """One PNG per cable with surface pairs (:func:`plot_path`), drawn in this process."""
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for cab in plot_data(res):
        path = plot_path(folder, cab.name)
        path.write_bytes(render_png(cab))
        out.append(path)
    return out


def render_png(cab: PlotCable) -> bytes:
    """The PNG file of one cable's figure (one panel per gripper with surface pairs)."""
    grs = cab.grippers
    width = 6.5 * len(grs)
    # a bare Figure on the Agg canvas: no pyplot (its import and figure managers) needed
    fig = Figure(figsize=(width, FIG_HEIGHT_IN))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(grs), squeeze=False)
    for ax, gr in zip(axes[0], grs, strict=True):
        plot_gripper(ax, cab, gr)
    # fixed margins (inches) instead of tight_layout, which draws the figure an
    # extra time to measure it (a third of the plotting time)
    fig.subplots_adjust(left=MARGINS_IN[0] / width, right=1 - MARGINS_IN[1] / width,
                        bottom=MARGINS_IN[2] / FIG_HEIGHT_IN,
                        top=1 - MARGINS_IN[3] / FIG_HEIGHT_IN, wspace=0.18)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()
