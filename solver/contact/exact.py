"""Exact element-level Coulomb model of a surface pair: the required grasp force without
twist sampling, ellipsoid fit or linearisation.

Problem (EC frame, wrenches on the plug, x = −w_ext the wrench the jaws must supply):

    minimise f  s.t.  Σⱼ λⱼNⱼ + Σᵢ Bᵢᵀτᵢ = x,   |τᵢ| ≤ μcᵢλ_{j(i)},   0 ≤ λⱼ ≤ f,

with Nⱼ the jaw's normal wrench at 1 N, cᵢ the element normal force at 1 N and τᵢ the
element friction force in tangent coordinates (one Coulomb disc = one second-order cone
per element). Its optimal f is the gauge of x in W = conv(0, S_A) + conv(0, S_B).

Two solvers, same answer:

- :class:`ConicExactSolver`: the conic program above with clarabel, built once per pair
  as sparse matrices; each evaluation only changes the right-hand side (the wrench).
  Detects infeasibility ("cannot hold") with a certificate.
- :class:`DualExactSolver` (fast path): the dual  1/f = min_{u·x=1} Σⱼ max(0, hⱼ(u)),
  hⱼ(u) = Σᵢcᵢ(aᵢ·u + μ|Bᵢu|) the support function of jaw j's set at 1 N, a 5-D convex
  problem solved by Newton's method on a smoothed objective (|z| → sqrt(|z|²+δ²),
  max(0,h) → (h+sqrt(h²+δ²))/2) with continuation δ → 1e-9, vectorised over elements.
  At the end it checks its own answer: the exact lower bound 1/H(u) against the upper
  bound 1/ν from the smoothed optimality condition; when they differ by more than the
  tolerance (or the load is near "cannot hold") the caller falls back to the conic solver.

Internally lengths are scaled by a characteristic length ℓ (torques by 1/ℓ) and the
wrench to unit norm; the problem is homogeneous, so f scales back linearly.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

from solver.contact.jaw import JawSurface


@dataclass
class ExactSolution:
    force: float                 # N (inf: cannot hold)
    jaw_forces: np.ndarray       # (2,) λ_A, λ_B, N
    status: str
    certified: bool
    gap: float                   # relative gap between bounds (dual solver) or solver gap
    iterations: int
    time_s: float
    certificate: np.ndarray | None = None   # wrench direction (EC, physical) nobody resists


def characteristic_length(jaws: tuple[JawSurface, JawSurface]) -> float:
    """RMS distance (m) of all elements from their common centroid (≥ 1 µm)."""
    r = np.concatenate([j.r for j in jaws])
    a = np.concatenate([j.area for j in jaws])
    c = a @ r / a.sum()
    return max(float(np.sqrt(a @ ((r - c) ** 2).sum(axis=1) / a.sum())), 1e-6)


def scaled(w: np.ndarray, length: float) -> np.ndarray:
    """Wrench(es) in scaled coordinates [F, T/ℓ]."""
    w = np.array(w, dtype=float)
    w[..., 3:] /= length
    return w


@dataclass(frozen=True)
class _JawData:
    normal: np.ndarray       # (6,) scaled normal wrench at 1 N
    mu_c: np.ndarray         # (m,) μcᵢ
    B: np.ndarray            # (m, 2, 6) scaled tangential maps
    BtB: np.ndarray          # (m, 36)


def _jaw_data(jaw: JawSurface, length: float) -> _JawData:
    b = jaw.tangential_maps().copy()
    b[:, :, 3:] *= length                     # u_T (scaled) = ℓ u_T (physical)
    btb = np.einsum("mki,mkj->mij", b, b).reshape(len(b), 36)
    return _JawData(scaled(jaw.normal_wrench(), length), jaw.mu * jaw.c, b, btb)


class ConicExactSolver:
    """Clarabel SOCP of the exact model; the KKT structure is built once."""

    def __init__(self, jaws: tuple[JawSurface, JawSurface], length: float | None = None,
                 tol: float = 1e-9):
        self.length = characteristic_length(jaws) if length is None else length
        data = [_jaw_data(j, self.length) for j in jaws]
        self.mu = jaws[0].mu
        friction = self.mu > 0
        m = [len(d.mu_c) for d in data] if friction else [0, 0]
        ntau = 2 * sum(m)
        nvar = 3 + ntau
        # zero cone: wrench balance (6 rows)
        eq = np.zeros((6, 3))
        eq[:, 1] = data[0].normal
        eq[:, 2] = data[1].normal
        blocks = [sp.csc_matrix(eq)]
        if friction:
            bt = np.concatenate([np.transpose(d.B, (2, 0, 1)).reshape(6, -1) for d in data],
                                axis=1)
            blocks.append(sp.csc_matrix(bt))
        a_eq = sp.hstack(blocks, format="csc")
        # nonnegative cone: λ ≥ 0, f − λ ≥ 0
        a_nn = sp.csc_matrix(np.array([[0, -1, 0], [0, 0, -1], [-1, 1, 0], [-1, 0, 1]], float))
        a_nn = sp.hstack([a_nn, sp.csc_matrix((4, ntau))], format="csc")
        rows_a = [a_eq, a_nn]
        cones = [clarabel.ZeroConeT(6), clarabel.NonnegativeConeT(4)]
        if friction:
            mtot = sum(m)
            jaw_col = np.concatenate([np.full(m[0], 1), np.full(m[1], 2)])
            muc = np.concatenate([d.mu_c for d in data])
            r0 = 3 * np.arange(mtot)
            rows = np.concatenate([r0, r0 + 1, r0 + 2])
            cols = np.concatenate([jaw_col, 3 + 2 * np.arange(mtot), 4 + 2 * np.arange(mtot)])
            vals = np.concatenate([-muc, -np.ones(2 * mtot)])
            rows_a.append(sp.csc_matrix((vals, (rows, cols)), shape=(3 * mtot, nvar)))
            cones += [clarabel.SecondOrderConeT(3)] * mtot
        self.A = sp.vstack(rows_a, format="csc")
        self.q = np.zeros(nvar)
        self.q[0] = 1.0
        self.P = sp.csc_matrix((nvar, nvar))
        self.cones = cones
        self.nrows = self.A.shape[0]
        s = clarabel.DefaultSettings()
        s.verbose = False
        s.tol_gap_abs = tol
        s.tol_gap_rel = tol
        s.tol_feas = tol
        s.presolve_enable = False
        self.settings = s
        self._solver: clarabel.DefaultSolver | None = None

    def solve(self, x: np.ndarray) -> ExactSolution:
        """Required force for the wrench x (6,) the jaws must supply (physical units)."""
        t0 = time.perf_counter()
        xs = scaled(x, self.length)
        scale = float(np.linalg.norm(xs))
        if scale == 0:
            return ExactSolution(0.0, np.zeros(2), "zero wrench", True, 0.0, 0,
                                 time.perf_counter() - t0)
        b = np.zeros(self.nrows)
        b[:6] = xs / scale
        if self._solver is None or not self._solver.is_data_update_allowed():
            self._solver = clarabel.DefaultSolver(self.P, self.q, self.A, b, self.cones,
                                                  self.settings)
        else:
            self._solver.update(b=b)
        sol = self._solver.solve()
        status = str(sol.status)
        dt = time.perf_counter() - t0
        if "Solved" in status and "Infeasible" not in status:
            xv = np.asarray(sol.x)
            return ExactSolution(float(xv[0]) * scale, np.asarray(xv[1:3]) * scale, status,
                                 status == "Solved", float(abs(sol.obj_val - sol.obj_val_dual)),
                                 int(sol.iterations), dt)
        if "PrimalInfeasible" in status:
            z = np.asarray(sol.z)[:6]
            u = -z
            u[3:] /= self.length                 # back to physical pairing [u_F, u_T]
            nrm = np.linalg.norm(u)
            return ExactSolution(np.inf, np.full(2, np.nan), status, True, np.inf,
                                 int(sol.iterations), dt, u / nrm if nrm > 0 else None)
        return ExactSolution(np.nan, np.full(2, np.nan), status, False, np.nan,
                             int(sol.iterations), dt)


class DualExactSolver:
    """Fast exact solver over the 6-D wrench space (support functions, smoothed Newton)."""

    def __init__(self, jaws: tuple[JawSurface, JawSurface], length: float | None = None,
                 tol: float = 1e-7, delta0: float = 1e-1, delta_min: float = 1e-10,
                 max_iter: int = 120):
        self.length = characteristic_length(jaws) if length is None else length
        self.data = [_jaw_data(j, self.length) for j in jaws]
        self.friction = jaws[0].mu > 0
        self.tol = tol
        self.delta0 = delta0
        self.delta_min = delta_min
        self.max_iter = max_iter

    # smoothed objective -------------------------------------------------------------
    def _eval(self, u: np.ndarray, delta: float, order: int):
        total = 0.0
        grad = np.zeros(6)
        hess = np.zeros((6, 6))
        sig = np.zeros(2)
        for j, d in enumerate(self.data):
            h = d.normal @ u
            if self.friction:
                z = np.einsum("mki,i->mk", d.B, u)
                s = np.sqrt(np.einsum("mk,mk->m", z, z) + delta * delta)
                h += d.mu_c @ s
            q = np.sqrt(h * h + delta * delta)
            total += 0.5 * (h + q)
            if order == 0:
                continue
            d1 = 0.5 * (1.0 + h / q)
            sig[j] = d1
            gh = d.normal.copy()
            if self.friction:
                w = d.mu_c / s
                gh += np.einsum("m,mk,mki->i", w, z, d.B)
            grad += d1 * gh
            if order == 1:
                continue
            d2 = 0.5 * delta * delta / q**3
            hj = np.zeros((6, 6))
            if self.friction:
                hj = (w @ d.BtB).reshape(6, 6)
                qz = np.einsum("mk,mki->mi", z, d.B)
                hj -= (qz * (w / s**2)[:, None]).T @ qz
            hess += d1 * hj + d2 * np.outer(gh, gh)
        return total, grad, hess, sig

    def _exact_value(self, u: np.ndarray) -> float:
        val = 0.0
        for d in self.data:
            h = d.normal @ u
            if self.friction:
                h += d.mu_c @ np.linalg.norm(np.einsum("mki,i->mk", d.B, u), axis=1)
            val += max(h, 0.0)
        return val

    def solve(self, x: np.ndarray) -> ExactSolution:
        t0 = time.perf_counter()
        xs = scaled(x, self.length)
        scale = float(np.linalg.norm(xs))
        if scale == 0:
            return ExactSolution(0.0, np.zeros(2), "zero wrench", True, 0.0, 0,
                                 time.perf_counter() - t0)
        xh = xs / scale
        # orthonormal basis Z of the complement of x̂
        q_full, _ = np.linalg.qr(np.column_stack([xh, np.eye(6)]))
        zb = q_full[:, 1:6]
        y = np.zeros(5)
        delta = self.delta0
        it = 0
        status = "max iterations"
        while it < self.max_iter:
            u = xh + zb @ y
            d_abs = delta * float(np.linalg.norm(u))
            val, grad, hess, sig = self._eval(u, d_abs, 2)
            gy = zb.T @ grad
            hy = zb.T @ hess @ zb
            reg = 1e-14 * max(np.trace(hy), 1e-300)
            try:
                step = -np.linalg.solve(hy + reg * np.eye(5), gy)
            except np.linalg.LinAlgError:
                step = -np.linalg.lstsq(hy + reg * np.eye(5), gy, rcond=None)[0]
            dec = float(-gy @ step)
            it += 1
            final = delta <= self.delta_min
            if dec <= (1e-20 if final else 1e-3 * delta * delta) * max(val, 1e-300):
                if final:
                    status = "converged"
                    break
                delta = max(delta * 0.1, self.delta_min)
                continue
            # backtracking line search (Armijo)
            tstep = 1.0
            while tstep > 1e-12:
                v_new = self._eval(xh + zb @ (y + tstep * step), d_abs, 0)[0]
                if v_new <= val - 0.25 * tstep * dec:
                    break
                tstep *= 0.5
            y = y + tstep * step
            if val < 1e-9 or np.linalg.norm(y) > 1e9:
                status = "near cannot-hold"
                break
        u = xh + zb @ y
        val, grad, _, sig = self._eval(u, delta * float(np.linalg.norm(u)), 1)
        exact_val = self._exact_value(u)
        nu = float(grad @ xh)
        gy = zb.T @ grad
        dt = time.perf_counter() - t0
        if exact_val <= 0 or nu <= 0:
            return ExactSolution(np.inf, np.full(2, np.nan), status, False, np.inf, it, dt)
        f_low = scale / exact_val
        f_up = scale / nu
        gap = abs(f_up - f_low) / f_up
        resid = float(np.linalg.norm(gy)) / nu
        certified = status == "converged" and gap <= self.tol and resid <= 1e-8
        return ExactSolution(0.5 * (f_low + f_up), f_up * sig, status, certified, gap, it, dt)
