"""Required forces with the plug's own loads, over waypoints and acceleration directions.

One :class:`PairLoadCase` per (cable, gripper end, surface pair): the external wrench rows
(waypoints 1…N and N+1*, EC frame) with the weight added and, with a robot acceleration,
the inertial wrenches v_d = m·a·d at the centre of mass for the sampled directions d.

The worst case F* = max over rows k and directions d of g(w_k + v_d), with g the required
force (a gauge: convex, positively homogeneous). Exact bounds keep the number of solves
small without changing the result:

- lower: for any dual direction u, g(w + v) ≥ u·(−w − v) / H(u), H(u) = Σⱼ max(0, hⱼ(u))
  with hⱼ the support function of jaw j's set at 1 N. With u the optimum for w this is the
  linearisation of g about w, for every direction at the cost of a product;
- upper: g(w + v_d) ≤ g(w) + g(v_d) and g(v_d) ≤ m·a·Σᵢ|dᵢ|·g(±eᵢ) (a unit force along an
  EC axis at the centre of mass; six solves per pair and friction).

A row whose upper bound is below the best lower bound cannot govern and is not searched;
within a searched row, a direction whose upper bound is below the best value found is
skipped. The rows that cannot govern are evaluated once, at their linearised worst
direction (their jaw-guide loads are taken there).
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
    """One row: force (N) at direction index ``direction`` (None: no inertia), its
    equilibrium, and whether all directions were searched (False: the row provably does
    not govern and was evaluated at its linearised worst direction)."""

    force: float
    direction: int | None
    equilibrium: Equilibrium
    searched: bool = True


class LoadEvaluator:
    """Exact evaluations of one load case at one friction coefficient."""

    def __init__(self, equilibrium: ExactEquilibrium, case: PairLoadCase):
        self.eq = equilibrium
        self.case = case
        self._bounds: np.ndarray | None = None
        self.solves = 0

    def solve(self, wrench: np.ndarray, start=None) -> Equilibrium:
        self.solves += 1
        return self.eq.solve(wrench, start)

    def force(self, wrench: np.ndarray, start=None) -> tuple[float, np.ndarray | None]:
        self.solves += 1
        return self.eq.force(wrench, start)

    # ------------------------------------------------------------------ bounds
    def inertia_bounds(self) -> np.ndarray:
        """Upper bound (m,) of g(v_d) for every sampled direction, N."""
        if self._bounds is None:
            gauges = np.zeros((2, 3))
            for s, sign in enumerate((1.0, -1.0)):
                for i in range(3):
                    e = np.zeros(3)
                    e[i] = sign
                    gauges[s, i] = self.force(force_at(self.case.center_of_mass, e))[0]
            d = self.case.directions
            pos = np.where(d > 0, d, 0.0) @ gauges[0] + np.where(d < 0, -d, 0.0) @ gauges[1]
            self._bounds = self.case.inertia_force * pos
        return self._bounds

    def lower_bounds(self, w: np.ndarray, base: Equilibrium) -> np.ndarray:
        """Lower bound (m,) of g(w + v_d) from the optimal dual direction at w."""
        if base.dual is None:
            return np.full(len(self.case.inertia), base.force)
        u = np.asarray(base.dual, float).copy()
        u[3:] /= self.eq.length                    # pairs with [F, T] in N, N·m
        h = sum(max(0.0, float(j.support(u)[0])) for j in self.eq.jaws)
        if not h > 0:
            return np.full(len(self.case.inertia), base.force)
        lb = (-(w[None] + self.case.inertia) @ u) / h
        return np.minimum(lb, base.force + self.inertia_bounds())

    # ------------------------------------------------------------------ evaluation
    def worst(self) -> list[RowResult]:
        """Every row: searched where it may govern F*, else at its linearised worst."""
        rows = self.case.rows
        bases, start = [], None
        for w in rows:
            b = self.solve(w, start)
            start = b.dual if b.dual is not None else start
            bases.append(b)
        if self.case.inertia is None:
            return [RowResult(b.force, None, b) for b in bases]
        finite = [math.isfinite(b.force) for b in bases]
        if not all(finite):          # cannot hold already without inertia
            return [RowResult(b.force, None, b) for b in bases]
        ub_add = float(self.inertia_bounds().max())
        lbs = [self.lower_bounds(w, b) for w, b in zip(rows, bases, strict=True)]
        best = max(float(lb.max()) for lb in lbs)
        out: list[RowResult | None] = [None] * len(rows)
        for k in sorted(range(len(rows)), key=lambda i: -bases[i].force):
            if bases[k].force + ub_add > best:
                out[k] = self._search(k, bases[k], lbs[k])
                best = max(best, out[k].force)
        for k, r in enumerate(out):
            if r is None:
                i = int(np.argmax(lbs[k]))
                e = self.solve(rows[k] + self.case.inertia[i], bases[k].dual)
                out[k] = RowResult(e.force, i, e, searched=False)
        return out

    def _search(self, k: int, base: Equilibrium, lb: np.ndarray,
                stop_above: float = math.inf) -> RowResult:
        w = self.case.rows[k]
        ub = base.force + self.inertia_bounds()
        best_f, best_i = -math.inf, None
        for i in np.argsort(-lb):
            if ub[i] <= best_f:
                continue
            f = self.force(w + self.case.inertia[i], base.dual)[0]
            if f > best_f:
                best_f, best_i = f, int(i)
            if best_f > stop_above or not math.isfinite(best_f):
                break
        if best_i is None or best_f > stop_above:
            return RowResult(best_f, best_i, base)
        e = self.solve(w + self.case.inertia[best_i], base.dual)   # jaw wrenches there
        return RowResult(e.force, best_i, e)

    def holds(self, limit: float, order: list[int]) -> bool:
        """Whether every row's worst case needs at most ``limit`` (N); rows in ``order``
        (the governing first, so that a failure is found fast)."""
        for k in order:
            w = self.case.rows[k]
            f, dual = self.force(w)
            if not f <= limit:
                return False
            if self.case.inertia is None or f + float(self.inertia_bounds().max()) <= limit:
                continue
            base = Equilibrium(f, np.full((2, 6), np.nan), dual)
            lb = self.lower_bounds(w, base)
            if lb.max() > limit:
                return False
            ub = f + self.inertia_bounds()
            for i in np.argsort(-lb):
                if ub[i] <= limit:
                    continue
                if not self.force(w + self.case.inertia[i], dual)[0] <= limit:
                    return False
        return True
