"""PNG plots in the style of the paper's figure 9: required force over the waypoints,
one line per surface pair, the mated evaluation N+1* marked. Headless (Agg).

The drawing needs only :class:`~solver.plot_data.PlotCable` (names, labels and
force rows, a few kB), so that `solver.outputs.plot_workers` can draw in other processes.
"""

from __future__ import annotations

import io
import threading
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
PNG_COMPRESS_LEVEL = 3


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
        # the dotted step to N+1* and its star in one artist (the star on the last point)
        ax.plot(x[n - 1:], finite[n - 1:], ls=":", marker="*", ms=11, markevery=[1],
                color=line.get_color())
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
    fig = _blank_figure(len(cab.grippers))
    for ax, gr in zip(fig.axes, cab.grippers, strict=True):
        plot_gripper(ax, cab, gr)
    buf = io.BytesIO()
    # zlib level 3 instead of Pillow's 6: a third less encoding time, files ~5 % larger
    fig.savefig(buf, format="png", dpi=110, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    return buf.getvalue()


#: this thread's figures by number of panels, kept between calls (:func:`_blank_figure`)
_FIGURES = threading.local()


def _blank_figure(n_panels: int) -> Figure:
    """An empty figure of ``n_panels`` gripper panels, reused between the calls of one
    thread: creating the axes' ticks and texts is about a third of a figure's time, and a
    plot worker draws several cables. Each call empties the panels to their fresh state
    (no curves, legend or marks, autoscaling on, colour cycle from the start)."""
    figures = _FIGURES.__dict__.setdefault("by_panels", {})
    fig = figures.get(n_panels)
    if fig is None:
        fig = figures[n_panels] = _new_figure(n_panels)
        return fig
    for ax in fig.axes:
        for artist in [*ax.lines, *ax.collections, *ax.texts, *ax.patches]:
            artist.remove()
        if ax.get_legend() is not None:
            ax.get_legend().remove()
        ax.set_prop_cycle(None)
        ax.relim()
        ax.set_autoscale_on(True)
    return fig


def _new_figure(n_panels: int) -> Figure:
    """A bare Figure on the Agg canvas (no pyplot, its import and figure managers), with
    ``n_panels`` axes side by side, 6.5 in wide each and ``FIG_HEIGHT_IN`` high."""
    width = 6.5 * n_panels
    fig = Figure(figsize=(width, FIG_HEIGHT_IN))
    FigureCanvasAgg(fig)
    fig.subplots(1, n_panels, squeeze=False)
    # fixed margins (inches) instead of tight_layout, which draws the figure an
    # extra time to measure it (a third of the plotting time)
    fig.subplots_adjust(left=MARGINS_IN[0] / width, right=1 - MARGINS_IN[1] / width,
                        bottom=MARGINS_IN[2] / FIG_HEIGHT_IN,
                        top=1 - MARGINS_IN[3] / FIG_HEIGHT_IN, wspace=0.18)
    return fig
