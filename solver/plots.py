"""PNG plots in the style of the paper's figure 9: required force over the waypoints,
one line per surface pair, the mated evaluation N+1* marked. Headless (Agg)."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from solver.study import CableResult, GripperResult, StudyResult  # noqa: E402

FIG_HEIGHT_IN = 4.2
MARGINS_IN = (0.82, 0.1, 0.55, 0.3)   # left, right, bottom, top: room for the axis labels


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "cable"


def plot_gripper(ax, cab: CableResult, gr: GripperResult, *, mating_level: bool = True) -> None:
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
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for cab in res.cables:
        grs = [g for g in cab.grippers.values() if g.pairs]
        if not grs:
            continue
        width = 6.5 * len(grs)
        fig, axes = plt.subplots(1, len(grs), figsize=(width, FIG_HEIGHT_IN), squeeze=False)
        for ax, gr in zip(axes[0], grs, strict=True):
            plot_gripper(ax, cab, gr)
        # fixed margins (inches) instead of tight_layout, which draws the figure an
        # extra time to measure it (a third of the plotting time)
        fig.subplots_adjust(left=MARGINS_IN[0] / width, right=1 - MARGINS_IN[1] / width,
                            bottom=MARGINS_IN[2] / FIG_HEIGHT_IN,
                            top=1 - MARGINS_IN[3] / FIG_HEIGHT_IN, wspace=0.18)
        path = folder / f"{_safe(cab.name)}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out.append(path)
    return out
