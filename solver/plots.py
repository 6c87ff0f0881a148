"""PNG plots in the style of the paper's figure 9: required force over the waypoints,
one line per surface pair, the mated evaluation N+1* marked. Headless (Agg).

The drawing needs only :class:`PlotCable` (names, labels and force rows), a few kB, so
that `solver.outputs.plot_workers` can draw in other processes without the study.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

if TYPE_CHECKING:  # the study is not imported at run time: the plot workers need no solver
    from solver.study import CableResult, GripperResult, StudyResult

FIG_HEIGHT_IN = 4.2
MARGINS_IN = (0.82, 0.1, 0.55, 0.3)   # left, right, bottom, top: room for the axis labels


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "cable"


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


@dataclass
class PlotPair:
    """One curve: a surface pair's forces [N] at waypoints 1…N, N+1* and mating-only."""

    surface_pair: str
    forces: np.ndarray
    mating_only: float


@dataclass
class PlotGripper:
    """The curves of one gripper end (the attributes :func:`plot_gripper` reads)."""

    gripper: str
    pairs: list[PlotPair]


@dataclass
class PlotCable:
    """What one cable's figure shows: the grippers with surface pairs."""

    name: str
    n_waypoints: int
    grippers: list[PlotGripper]

    def labels(self) -> list[str]:
        return [str(i + 1) for i in range(self.n_waypoints)] + [f"{self.n_waypoints + 1}*"]


def plot_data(res: StudyResult) -> list[PlotCable]:
    """One :class:`PlotCable` per cable that has a gripper with surface pairs (in order)."""
    out = []
    for cab in res.cables:
        grs = [PlotGripper(g.gripper, [PlotPair(pf.surface_pair, np.asarray(pf.forces, float),
                                                float(pf.mating_only)) for pf in g.pairs])
               for g in cab.grippers.values() if g.pairs]
        if grs:
            out.append(PlotCable(cab.name, cab.n_waypoints, grs))
    return out


def warm_up() -> None:
    """Load what the first figure would otherwise load (fonts, text layout, the Agg
    renderer): a plot worker does this while the study is being solved."""
    fig, ax = plt.subplots(figsize=(2, 1))
    ax.plot([1, 2], [0, 1], marker="o", label="x")
    ax.set_title("x")
    ax.legend(fontsize=8)
    fig.canvas.draw()
    plt.close(fig)


def plot_path(folder: Path, cable: str) -> Path:
    """The PNG of a cable in the plots folder."""
    return folder / f"{_safe(cable)}.png"


def write_plots(res: StudyResult, folder: Path) -> list[Path]:
    """One PNG per cable with surface pairs (:func:`plot_path`), drawn in this process."""
    folder.mkdir(parents=True, exist_ok=True)
    return draw_cables(plot_data(res), folder)


def draw_cables(cables: list[PlotCable], folder: Path) -> list[Path]:
    """Draw and save the figures of ``cables`` into the existing ``folder``."""
    out = []
    for cab in cables:
        grs = cab.grippers
        width = 6.5 * len(grs)
        fig, axes = plt.subplots(1, len(grs), figsize=(width, FIG_HEIGHT_IN), squeeze=False)
        for ax, gr in zip(axes[0], grs, strict=True):
            plot_gripper(ax, cab, gr)
        # fixed margins (inches) instead of tight_layout, which draws the figure an
        # extra time to measure it (a third of the plotting time)
        fig.subplots_adjust(left=MARGINS_IN[0] / width, right=1 - MARGINS_IN[1] / width,
                            bottom=MARGINS_IN[2] / FIG_HEIGHT_IN,
                            top=1 - MARGINS_IN[3] / FIG_HEIGHT_IN, wspace=0.18)
        path = plot_path(folder, cab.name)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(path)
    return out
