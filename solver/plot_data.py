"""What the PNG plots show, as plain data: sent to the plot workers
(`solver.outputs.plot_workers`) and drawn by :func:`solver.plots.render_png`.

No matplotlib here, so that the main process of a run never imports it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from solver.study import CableResult, StudyResult


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "cable"


def plot_path(folder: Path, cable: str) -> Path:
    """The PNG of a cable in the plots folder."""
    return folder / f"{_safe(cable)}.png"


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
    return [p for p in map(cable_plot_data, res.cables) if p is not None]


def cable_plot_data(cab: CableResult) -> PlotCable | None:
    """What one cable's figure shows, None when no gripper of it has surface pairs (no
    figure). ``python -m solver run`` sends it to a plot worker as soon as the cable is
    solved, so that its PNG is drawn while the study goes on."""
    grs = [PlotGripper(g.gripper, [PlotPair(pf.surface_pair, np.asarray(pf.forces, float),
                                            float(pf.mating_only)) for pf in g.pairs])
           for g in cab.grippers.values() if g.pairs]
    return PlotCable(cab.name, cab.n_waypoints, grs) if grs else None
