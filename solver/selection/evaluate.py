"""Required forces with the plug's own loads, over waypoints and acceleration directions.

One :class:`PairLoadCase` per (cable, gripper end, surface pair): the external wrench rows
(waypoints 1…N and N+1*, EC frame) with the weight added, and, with a robot acceleration,
the set of inertial wrenches m·a·d at the centre of mass for the sampled directions d.
The worst direction per row is searched with an exact bound that skips directions which
cannot govern: by subadditivity of the required force g (a gauge),
g(w + v_d) ≤ g(w) + g(v_d), and g(v_d) ≤ m·a·Σᵢ|dᵢ|·g(±eᵢ at the centre of mass) — six
solves per pair and friction. Skipped directions provably do not exceed the maximum found,
so the result equals evaluating every direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.selection.equilibrium import Equilibrium, ExactEquilibrium
from solver.selection.loads import force_at


@dataclass
class PairLoadCase:
    """Rows (k, 6) of external wrenches (EC) and optional inertial wrenches (m, 6)."""

    rows: np.ndarray
    labels: list[str]
    inertia: np.ndarray | None = None          # (m, 6) for the directions below
    directions: np.ndarray | None = None       # (m, 3) unit, EC frame
    inertia_force: float = 0.0                 # m·a (N)
    center_of_mass: np.ndarray | None = None   # m, EC


@dataclass
class RowResult:
    """The worst case of one row: force (N), direction index (None: no inertia) and its
    equilibrium."""

    force: float
    direction: int | None
    equilibrium: Equilibrium


class LoadEvaluator:
    """Exact evaluations of one load case at one friction coefficient."""

    def __init__(self, equilibrium: ExactEquilibrium, case: PairLoadCase):
        self.eq = equilibrium
        self.case = case
        self._axis_gauge: np.ndarray | None = None
        self.solves = 0

    def solve(self, wrench: np.ndarray, start=None) -> Equilibrium:
        self.solves += 1
        return self.eq.solve(wrench, start)

    def force(self, wrench: np.ndarray, start=None) -> float:
        self.solves += 1
        return self.eq.force(wrench, start)[0]

    def axis_gauges(self) -> np.ndarray:
        """g of a unit force along ±x, ±y, ±z (EC) at the centre of mass (2, 3), N per N."""
        if self._axis_gauge is None:
            out = np.zeros((2, 3))
            for s, sign in enumerate((1.0, -1.0)):
                for i in range(3):
                    e = np.zeros(3)
                    e[i] = sign
                    out[s, i] = self.force(force_at(self.case.center_of_mass, e))
            self._axis_gauge = out
        return self._axis_gauge

    def inertia_bounds(self) -> np.ndarray:
        """Upper bound (m,) of g(v_d) for every sampled direction, N."""
        d = self.case.directions
        gauges = self.axis_gauges()
        pos = np.where(d > 0, d, 0.0) @ gauges[0] + np.where(d < 0, -d, 0.0) @ gauges[1]
        return self.case.inertia_force * pos

    def row(self, k: int, start=None, stop_above: float = math.inf) -> RowResult:
        """Worst case of row k; with ``stop_above`` it returns as soon as a direction
        exceeds that force (the row then fails a threshold; the maximum is not searched)."""
        w = self.case.rows[k]
        base = self.solve(w, start)
        if self.case.inertia is None or not math.isfinite(base.force):
            return RowResult(base.force, None, base)
        bounds = base.force + self.inertia_bounds()
        # first-order gain u·v_d orders the search: the likely worst directions first
        order = np.argsort(-self._first_order(base, self.case.inertia))
        best_f, best_i = -math.inf, None
        for i in order:
            if bounds[i] <= best_f:
                continue
            f = self.force(w + self.case.inertia[i], base.dual)
            if f > best_f:
                best_f, best_i = f, int(i)
            if best_f > stop_above or not math.isfinite(best_f):
                break
        if best_i is None or best_f > stop_above:
            return RowResult(best_f, best_i, base)
        # the jaw wrenches only at the governing direction
        e = self.solve(w + self.case.inertia[best_i], base.dual)
        return RowResult(e.force, best_i, e)

    def _first_order(self, base: Equilibrium, inertia: np.ndarray) -> np.ndarray:
        if base.dual is None:
            return np.zeros(len(inertia))
        u = np.asarray(base.dual, float).copy()
        u[3:] /= self.eq.length
        return inertia @ u

    def worst(self, starts=None) -> list[RowResult]:
        """The worst case of every row."""
        out = []
        start = None
        for k in range(len(self.case.rows)):
            r = self.row(k, start)
            start = r.equilibrium.dual if r.direction is None else start
            out.append(r)
        return out

    def holds(self, limit: float, order: list[int]) -> bool:
        """Whether every row's worst case needs at most ``limit`` (N); rows in ``order``
        (the governing first, so that a failure is found fast)."""
        for k in order:
            w = self.case.rows[k]
            f, dual = self.eq.force(w)
            self.solves += 1
            if not f <= limit:
                return False
            if self.case.inertia is None:
                continue
            if f + float(self.inertia_bounds().max()) <= limit:
                continue
            for i in np.argsort(-(f + self.inertia_bounds())):
                if f + self.inertia_bounds()[i] <= limit:
                    break
                if not self.force(w + self.case.inertia[i], dual) <= limit:
                    return False
        return True
