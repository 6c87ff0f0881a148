"""The exact model's equilibrium at the required force: the force and each jaw's wrench.

For the jaw-guide loads (SPEC 7.4) the selection needs more than the required force: the
contact wrench each jaw puts on the plug at the optimum. Both exact solvers of
:mod:`solver.contact.exact` return it (``ExactSolution.jaw_wrenches``); this class runs
them at a chosen friction coefficient (``friction_min``, the bisection on μ), the fast
dual solver first, the clarabel SOCP where the dual solver does not certify its answer.
Frames: EC, wrenches on the plug, torque about the EC origin.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from solver.contact.exact import ConicExactSolver, DualExactSolver


@dataclass
class Equilibrium:
    """Required force f (N per jaw; inf = cannot hold), the jaw wrenches (2, 6) on the plug
    (NaN when unknown) and the optimal dual direction (warm start; None when unknown)."""

    force: float
    jaw_wrenches: np.ndarray
    dual: np.ndarray | None = None


class ExactEquilibrium:
    """Required force and jaw wrenches for one surface pair, each jaw's friction capped at
    ``mu`` (None: the jaws' own μ). A cap, so that a pair whose jaws already have a lower μ
    (per-pair friction) is never evaluated at a higher one."""

    def __init__(self, jaws, length: float, mu: float | None = None):
        if mu is not None:
            jaws = tuple(dataclasses.replace(j, mu=min(float(mu), j.mu)) for j in jaws)
        self.jaws = tuple(jaws)
        self.length = length
        self.mu = max(j.mu for j in self.jaws)
        self._dual = DualExactSolver(self.jaws, length) if self.mu > 0 else None
        self._conic: ConicExactSolver | None = None

    @classmethod
    def of_model(cls, model, mu: float | None = None) -> ExactEquilibrium:
        return cls(model.jaws, model.length, mu)

    def solve(self, wrench_ec: np.ndarray, start: np.ndarray | None = None) -> Equilibrium:
        """Equilibrium for the EXTERNAL wrench on the plug (EC frame)."""
        x = -np.asarray(wrench_ec, float)
        if not np.any(x):
            return Equilibrium(0.0, np.zeros((2, 6)))
        if self._dual is not None:
            sol = self._dual.solve(x, start)
            if sol.certified and math.isfinite(sol.force) and sol.jaw_wrenches is not None:
                return Equilibrium(float(sol.force), np.asarray(sol.jaw_wrenches, float),
                                   sol.dual)
        if self._conic is None:
            self._conic = ConicExactSolver(self.jaws, self.length)
        sol = self._conic.solve(x)
        jw = sol.jaw_wrenches if sol.jaw_wrenches is not None else np.full((2, 6), np.nan)
        return Equilibrium(float(sol.force), np.asarray(jw, float))

    def force(self, wrench_ec: np.ndarray, start: np.ndarray | None = None
              ) -> tuple[float, np.ndarray | None]:
        """Required force (N) and the dual direction (None when unknown)."""
        e = self.solve(wrench_ec, start)
        return e.force, e.dual
