"""The exact model's equilibrium at the required force: the force and each jaw's wrench.

For the jaw-guide loads (SPEC 7.4) the selection needs more than the required force: the
contact wrench each jaw puts on the plug at the optimum. The fast dual solver gives the
optimal direction u of the dual problem; at the optimum each jaw's wrench is λⱼ·Sⱼ(u),
with Sⱼ(u) = Nⱼ + Σᵢ μcᵢ Bᵢᵀ(Bᵢu)/|Bᵢu| the point of jaw j's set at 1 N that supports u,
and λⱼ ∈ [0, f] found by bounded least squares on the balance. When that balance does not
close (a non-unique optimum, an uncertified dual) the clarabel SOCP's primal solution is
used instead. Frames: EC, wrenches on the plug, torque about the EC origin.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from solver.contact.exact import ConicExactSolver, DualExactSolver, scaled

BALANCE_TOL = 1e-6     # relative residual of the recovered jaw wrenches


@dataclass
class Equilibrium:
    """Required force f (N per jaw; inf = cannot hold) and jaw wrenches (2, 6) on the plug."""

    force: float
    jaw_wrenches: np.ndarray | None
    dual: np.ndarray | None = None


class ExactEquilibrium:
    """Required force and jaw wrenches for one surface pair at friction ``mu``."""

    def __init__(self, jaws, length: float, mu: float | None = None):
        if mu is not None:
            jaws = tuple(dataclasses.replace(j, mu=float(mu)) for j in jaws)
        self.jaws = tuple(jaws)
        self.length = length
        self.mu = self.jaws[0].mu
        self._dual = DualExactSolver(self.jaws, length) if self.mu > 0 else None
        self._conic: ConicExactSolver | None = None
        self._maps = [j.tangential_maps() for j in self.jaws]
        self._normals = np.stack([j.normal_wrench() for j in self.jaws])

    @classmethod
    def of_model(cls, model, mu: float | None = None) -> ExactEquilibrium:
        return cls(model.jaws, model.length, mu)

    def solve(self, wrench_ec: np.ndarray, start: np.ndarray | None = None) -> Equilibrium:
        """Equilibrium for the EXTERNAL wrench on the plug (EC frame)."""
        x = -np.asarray(wrench_ec, float)
        if not np.any(x):
            return Equilibrium(0.0, np.zeros((2, 6)))
        eq = self._dual_solve(x, start)
        return eq if eq is not None and eq.jaw_wrenches is not None else self._conic_solve(x)

    def force(self, wrench_ec: np.ndarray, start: np.ndarray | None = None
              ) -> tuple[float, np.ndarray | None]:
        """Required force only (N) and the dual direction, without the jaw wrenches."""
        x = -np.asarray(wrench_ec, float)
        if not np.any(x):
            return 0.0, None
        eq = self._dual_solve(x, start)
        if eq is not None:
            return eq.force, eq.dual
        return self._conic_solve(x).force, None

    def _dual_solve(self, x: np.ndarray, start) -> Equilibrium | None:
        """The fast dual solver's answer when it is certified: by its own check, or by the
        jaw wrenches recovered from it (a primal point that balances x at that force, with
        the dual's exact lower bound within its tolerance). ``jaw_wrenches`` is None when
        only the dual's own check holds."""
        if self._dual is None:
            return None
        sol = self._dual.solve(x, start)
        if not math.isfinite(sol.force):
            return None
        if not (sol.certified or sol.gap <= self._dual.tol):
            return None
        jw = self._recover(x, sol.force, sol.dual)
        if jw is None and not sol.certified:
            return None
        return Equilibrium(float(sol.force), jw, sol.dual)

    def _recover(self, x: np.ndarray, f: float, u_scaled: np.ndarray) -> np.ndarray | None:
        u = np.asarray(u_scaled, float).copy()
        u[3:] /= self.length                       # pairs with [F, T] in physical units
        support = []
        for j, jaw in enumerate(self.jaws):
            z = self._maps[j] @ u                  # (m, 2) tangential slip directions
            nrm = np.linalg.norm(z, axis=1)
            t = z / np.where(nrm > 0, nrm, 1.0)[:, None]
            fric = np.einsum("mki,mk->i", self._maps[j], jaw.mu * jaw.c[:, None] * t)
            support.append(self._normals[j] + fric)
        a = scaled(np.stack(support, axis=1).T, self.length).T          # (6, 2)
        b = scaled(x, self.length)
        lam = lsq_linear(a, b, bounds=(0.0, f), method="bvls").x
        if np.linalg.norm(a @ lam - b) > BALANCE_TOL * np.linalg.norm(b):
            return None
        return lam[:, None] * np.stack(support)

    def _conic_solve(self, x: np.ndarray) -> Equilibrium:
        if self._conic is None:
            self._conic = ConicExactSolver(self.jaws, self.length)
        c = self._conic
        xs = scaled(x, self.length)
        scale = float(np.linalg.norm(xs))
        sol = c.program.solve(xs / scale)
        status = str(sol.status)
        if "Infeasible" in status:
            return Equilibrium(math.inf, np.full((2, 6), np.nan))
        if "Solved" not in status:
            return Equilibrium(math.nan, np.full((2, 6), np.nan))
        z = np.asarray(sol.x) * scale
        f, lam = float(z[0]), z[1:3]
        tau = z[3:]
        out = np.zeros((2, 6))
        start = 0
        for j, jaw in enumerate(self.jaws):
            b = self._maps[j].reshape(-1, 6)               # physical maps, rows (m·2, 6)
            n = 2 * jaw.m if self.mu > 0 else 0
            tj = tau[start:start + n]
            start += n
            w = lam[j] * self._normals[j]
            if n:
                # the program's τ pairs with the scaled maps: same forces, torques / ℓ
                w = w + b.T @ tj
            out[j] = w
        return Equilibrium(f, out)
