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
  max(0,h) → (h+sqrt(h²+δ²))/2) with continuation in δ and an active-set Newton on the
  nearly unsmoothed problem, compiled (:mod:`solver.contact._exact_kernel`); a solve
  starts from a previous optimum, else from the optimum on a coarse model of the pair
  (:mod:`solver.contact.coarse`), else from x. At the end it checks its own answer: the
  exact lower bound 1/H(u) against the upper bound 1/ν from the smoothed optimality
  condition; when they differ by more than the tolerance (or the load is near "cannot
  hold") the caller falls back to the conic solver.

Internally lengths are scaled by a characteristic length ℓ (torques by 1/ℓ) and the
wrench to unit norm; the problem is homogeneous, so f scales back linearly.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import clarabel
import numpy as np

from solver.contact.blas import single_threaded_blas
from solver.contact.coarse import COARSE_ELEMENTS, CoarseModel, coarse_model
from solver.contact.conic import GaugeProgram, scaled, unit_direction, unscaled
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
    certificate: np.ndarray | None = None   # direction u (pairs with [F, T/ℓ]) nobody resists
    dual: np.ndarray | None = None          # optimal dual direction u (scaled coordinates)
    jaw_wrenches: np.ndarray | None = None  # (2, 6) each jaw's contact wrench on the plug at
    #                                         the optimum (EC frame, N, N·m about the origin)
    coarse_iterations: int = 0              # Newton iterations on the coarse model (its cold
    #                                         start, solver.contact.coarse) before `iterations`


def _zero_wrench(t0: float) -> ExactSolution:
    """A zero wrench needs no force (certified)."""
    return ExactSolution(0.0, np.zeros(2), "zero wrench", True, 0.0, 0, time.perf_counter() - t0)


def characteristic_length(jaws: tuple[JawSurface, JawSurface]) -> float:
    """RMS distance (m) of all elements from their common centroid (≥ 1 µm)."""
    r = np.concatenate([j.r for j in jaws])
    a = np.concatenate([j.area for j in jaws])
    c = a @ r / a.sum()
    return max(float(np.sqrt(a @ ((r - c) ** 2).sum(axis=1) / a.sum())), 1e-6)


@dataclass(frozen=True)
class _JawData:
    normal: np.ndarray       # (6,) scaled normal wrench at 1 N
    mu_c: np.ndarray         # (m,) μcᵢ
    B: np.ndarray            # (m, 2, 6) scaled tangential maps
    BtB: np.ndarray          # (m, 36)
    B2: np.ndarray           # (2m, 6) the same maps stacked


def _jaw_data(jaw: JawSurface, length: float) -> _JawData:
    b = jaw.tangential_maps().copy()
    b[:, :, 3:] /= length                     # u_T (scaled) = ℓ u_T (physical)
    btb = np.einsum("mki,mkj->mij", b, b).reshape(len(b), 36)
    return _JawData(scaled(jaw.normal_wrench(), length), jaw.mu * jaw.c, b, btb,
                    np.ascontiguousarray(b.reshape(-1, 6)))


class ConicExactSolver:
    """Clarabel SOCP of the exact model; the KKT structure is built once."""

    def __init__(self, jaws: tuple[JawSurface, JawSurface], length: float | None = None,
                 tol: float = 1e-9):
        import scipy.sparse as sp  # see solver.contact.conic.GaugeProgram

        self.length = characteristic_length(jaws) if length is None else length
        data = [_jaw_data(j, self.length) for j in jaws]
        friction = any(j.mu > 0 for j in jaws)       # per-jaw μ (a jaw may be frictionless)
        m = [len(d.mu_c) for d in data] if friction else [0, 0]
        self._normals = np.stack([d.normal for d in data])
        self._bt = [np.transpose(d.B, (2, 0, 1)).reshape(6, -1) for d in data] if friction \
            else []
        ntau = 2 * sum(m)
        nvar = 3 + ntau
        # zero cone: wrench balance (6 rows)
        eq = np.zeros((6, 3))
        eq[:, 1] = data[0].normal
        eq[:, 2] = data[1].normal
        blocks = [sp.csc_matrix(eq)]
        if friction:
            blocks.append(sp.csc_matrix(np.concatenate(self._bt, axis=1)))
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
        self.program = GaugeProgram(sp.vstack(rows_a, format="csc"), cones, tol)

    def solve(self, x: np.ndarray) -> ExactSolution:
        """Required force for the wrench x (6,) the jaws must supply (physical units)."""
        t0 = time.perf_counter()
        xh, scale = unit_direction(x, self.length)
        if scale == 0:
            return _zero_wrench(t0)
        sol = self.program.solve(xh)
        status = str(sol.status)
        dt = time.perf_counter() - t0
        if "Solved" in status and "Infeasible" not in status:
            xv = np.asarray(sol.x)
            return ExactSolution(float(xv[0]) * scale, np.asarray(xv[1:3]) * scale, status,
                                 status == "Solved", float(abs(sol.obj_val - sol.obj_val_dual)),
                                 int(sol.iterations), dt,
                                 jaw_wrenches=self._jaw_wrenches(xv) * scale)
        if "PrimalInfeasible" in status:
            u = -np.asarray(sol.z)[:6]           # scaled pairing with [F, T/ℓ]
            nrm = np.linalg.norm(u)
            return ExactSolution(np.inf, np.full(2, np.nan), status, True, np.inf,
                                 int(sol.iterations), dt, u / nrm if nrm > 0 else None)
        return ExactSolution(np.nan, np.full(2, np.nan), status, False, np.nan,
                             int(sol.iterations), dt)


    def _jaw_wrenches(self, xv: np.ndarray) -> np.ndarray:
        """Each jaw's wrench (2, 6) λⱼNⱼ + Σᵢ Bᵢᵀτᵢ from the primal x = [f, λ, τ]
        (physical units, per unit of the scaled wrench norm)."""
        out = self._normals * xv[1:3, None]
        off = 3
        for j, bt in enumerate(self._bt):
            n = bt.shape[1]
            out[j] += bt @ xv[off:off + n]
            off += n
        return unscaled(out, self.length)


#: one lock for the lazy coarse models of all solvers (a lock per solver would not pickle)
_COARSE_LOCK = threading.Lock()


class DualExactSolver:
    """Fast exact solver over the 6-D wrench space (support functions, smoothed Newton).

    Per-element data are stored as contiguous arrays over both jaws (jaw A's elements
    first): the two rows of the tangential maps as one (6, 2M) matrix and the symmetric
    products bₖbₗᵀ (21 unique entries) as (21, 3M), so that one evaluation of value,
    gradient and Hessian is three (6 × 2M) products, one (21 × 3M) product and a few
    element-wise passes. Each Newton step evaluates its trial point to second order at
    once (the full step is accepted almost always); backtracking uses values only.
    """

    def __init__(self, jaws: tuple[JawSurface, JawSurface], length: float | None = None,
                 tol: float = 2e-6, delta0: float = 1e-2, delta_min: float = 1e-6,
                 max_iter: int = 80, delta_factor: float = 0.03,
                 primal_dual: bool = True, resid_tol: float = 1e-3,
                 radius0: float = 0.3, delta_warm: float = 1e-3, stage_tol: float = 0.1,
                 delta_polish: float = 1e-7, polish_iter: int = 20,
                 kernel_resid_tol: float = 1e-9, coarse_elements: int = COARSE_ELEMENTS):
        self.length = characteristic_length(jaws) if length is None else length
        data = [_jaw_data(j, self.length) for j in jaws]
        self.friction = any(j.mu > 0 for j in jaws)      # per-jaw μ lives in mu_c
        self.normals = np.stack([d.normal for d in data])
        b = np.concatenate([d.B for d in data])
        self.m = len(b)
        self.muc = np.concatenate([d.mu_c for d in data])
        self.ma = len(data[0].mu_c)                 # elements [0, ma) belong to jaw A
        iu = np.triu_indices(6)
        b0, b1 = b[:, 0], b[:, 1]

        def sym(p: np.ndarray, q: np.ndarray) -> np.ndarray:
            return p[:, iu[0]] * q[:, iu[1]]

        # transposed layouts: u @ bt gives both tangential components of every element in
        # one contiguous (2M,) product, prod_t @ coef the Hessian's 21 unique entries in
        # one gemv (both faster than their row-major forms)
        self.bt = np.ascontiguousarray(np.concatenate([b0, b1]).T)              # (6, 2M)
        self.prod_t = np.ascontiguousarray(np.concatenate(
            [sym(b0, b0), sym(b0, b1) + sym(b1, b0), sym(b1, b1)]).T)           # (21, 3M)
        full = np.zeros((6, 6), dtype=np.int64)
        full[iu] = np.arange(21)
        full = np.where(np.triu(np.ones((6, 6), bool)), full, full.T)
        self._idx36 = full.ravel()
        self.tol = tol
        self.delta0 = delta0
        self.delta_min = delta_min
        self.max_iter = max_iter
        self.delta_factor = delta_factor
        self.primal_dual = primal_dual
        self.resid_tol = resid_tol
        # the compiled solver certifies only an equilibrium point at rounding level (its
        # active-set Newton reaches ~1e-13), so 1/ν is an upper bound to ~1e-9 relative
        self.kernel_resid_tol = kernel_resid_tol
        self.radius0 = radius0
        self.delta_warm = delta_warm
        self.stage_tol = stage_tol
        # compiled kernel's layout: rows bᵢ₀ (6) then bᵢ₁ (6) over all elements
        self._kb = np.ascontiguousarray(np.concatenate([b0.T, b1.T]))           # (12, M)
        self._params = np.array([tol, delta0, delta_min, max_iter, delta_factor, resid_tol,
                                 radius0, delta_warm, stage_tol, delta_polish, polish_iter,
                                 kernel_resid_tol], float)
        if not primal_dual:
            raise ValueError("the compiled solver always uses the primal-dual Hessian")
        self._jaws = jaws
        self._basis_gauges: tuple[np.ndarray, np.ndarray] | None = None
        self.coarse_elements = coarse_elements
        self._coarse: CoarseModel | None = None

    def coarse(self) -> CoarseModel:
        """The coarse model the cold solves start from (built at the first call; empty
        when ``coarse_elements`` is 0 or the jaws are small)."""
        with _COARSE_LOCK:          # the study's two threads share a pair's solver
            if self._coarse is None:
                self._coarse = coarse_model(self._kb, self.muc, self.ma, self._jaws,
                                            self.coarse_elements)
        return self._coarse

    # smoothed objective -------------------------------------------------------------
    def _eval(self, u: np.ndarray, delta: float, order: int,
              w_dual: np.ndarray | None = None):
        """Smoothed objective, gradient and (primal-dual) Hessian at u (scaled coords).

        With ``w_dual`` (2, M), the dual friction directions w ≈ z/s per element, the
        Hessian of each norm term is the symmetrised primal-dual form (I − sym(w zᵀ)/s)/s
        of Chan-Golub-Mulet, positive definite for |w| ≤ 1; otherwise the primal Hessian.
        Returns (value, gradient, hessian, jaw weights d1, (z (2, M), s (M,))).
        """
        dd = delta * delta
        h = self.normals @ u
        z = s = None
        if self.friction:
            m, ma = self.m, self.ma
            z = (u @ self.bt).reshape(2, m)
            z0, z1 = z[0], z[1]
            s = np.sqrt(z0 * z0 + z1 * z1 + dd)
            ms = self.muc * s
            sa = float(ms[:ma].sum())
            h = h + np.array([sa, float(ms.sum()) - sa])
        q = np.sqrt(h * h + dd)
        total = float(0.5 * (h + q).sum())
        if order == 0:
            return total, None, None, None, (z, s)
        d1 = 0.5 * (1.0 + h / q)
        gh = self.normals
        if self.friction:
            w = self.muc / s
            zw = (z * w).ravel()
            bt = self.bt
            ga = bt[:, :ma] @ zw[:ma] + bt[:, m:m + ma] @ zw[m:m + ma]
            gh = gh + np.stack([ga, bt @ zw - ga])
        grad = d1 @ gh
        if order == 1:
            return total, grad, None, d1, (z, s)
        d2 = 0.5 * dd / q**3
        hess = (gh.T * d2) @ gh
        if self.friction:
            scale = w.copy()
            scale[:ma] *= d1[0]
            scale[ma:] *= d1[1]
            r = z / s
            a = r if w_dual is None else w_dual
            coef = np.empty(3 * m)
            np.multiply(a[0], r[0], out=coef[:m])
            np.subtract(1.0, coef[:m], out=coef[:m])
            np.multiply(a[1], r[1], out=coef[2 * m:])
            np.subtract(1.0, coef[2 * m:], out=coef[2 * m:])
            mid = coef[m:2 * m]
            np.multiply(a[0], r[1], out=mid)
            mid += a[1] * r[0]
            mid *= -0.5
            coef.reshape(3, m)[:] *= scale
            hess = hess + (self.prod_t @ coef)[self._idx36].reshape(6, 6)
        return total, grad, hess, d1, (z, s)

    def _exact_value(self, u: np.ndarray, z: np.ndarray | None = None) -> float:
        """Exact (unsmoothed) objective H(u); ``z`` (2, M): the tangential products B u."""
        h = self.normals @ u
        if self.friction:
            if z is None:
                z = (u @ self.bt).reshape(2, self.m)
            ms = self.muc * np.sqrt(z[0] * z[0] + z[1] * z[1])
            sa = float(ms[:self.ma].sum())
            h = h + np.array([sa, float(ms.sum()) - sa])
        return float(np.maximum(h, 0.0).sum())

    def solve(self, x: np.ndarray, start: np.ndarray | None = None) -> ExactSolution:
        """Required force for the wrench x (6,) the jaws must supply (physical units).

        ``start``: optional dual direction (``ExactSolution.dual`` of a previous, similar
        wrench) to warm-start from; used when it gives a better bound than the default.
        Compiled kernel; the returned force is the upper end of the certified bracket.
        """
        return self.solve_batch(np.asarray(x, float)[None], start)[0]

    def solve_batch(self, xs: np.ndarray, start: np.ndarray | None = None,
                    warm: bool = True, bound_residual: bool = True) -> list[ExactSolution]:
        """:meth:`solve` for every row of xs (k, 6) in one compiled call.

        With ``warm`` each row starts from the previous row's optimum (waypoints along a
        trajectory), the first from ``start`` if given; a row without a usable start
        begins on the coarse model (:meth:`coarse`). Rows that are not certified are
        returned with ``certified=False`` (the caller decides: conic fallback).
        """
        from solver.contact import _exact_kernel as kernel

        t0 = time.perf_counter()
        # C order always: one compiled signature (a transposed input would add a second)
        xs = np.ascontiguousarray(np.atleast_2d(xs), dtype=float)
        k = len(xs)
        unit, norms = np.empty((k, 6)), np.empty(k)
        kernel.unit_rows(xs, self.length, unit, norms)
        out_u = np.zeros((k, 6))
        out_jw = np.zeros((k, 2, 6))
        info = np.zeros((k, 9))
        have = start is not None
        st = np.zeros(8)
        if start is not None:          # a dual direction (6,), or with the jaw weights (8,)
            start = np.asarray(start, float).ravel()
            st[:len(start)] = start
            if len(start) == 6:
                st[6:] = 1.0
        coarse = self.coarse()
        kernel.solve_batch(unit, warm, st, have, self._params, self.normals, self._kb,
                           self.muc, self.ma, coarse.b, coarse.muc, coarse.ma, out_u, out_jw,
                           info)
        return self._solutions(norms, unit, out_u, out_jw, info,
                               (time.perf_counter() - t0) / max(k, 1), bound_residual)

    def _solutions(self, scale: np.ndarray, xh: np.ndarray, u: np.ndarray, jw: np.ndarray,
                   info: np.ndarray, dt: float, bound_residual: bool) -> list[ExactSolution]:
        """ExactSolutions from the kernel's output rows (unit wrenches → physical).

        The point g = Σⱼ wⱼ∇hⱼ (wⱼ ∈ [0, 1]) lies in the GWS at max wⱼ and equals νx̂ + r.
        With the residual r at rounding level (the active-set Newton's result) 1/ν is
        the upper bound; otherwise, by sublinearity of the gauge,
        f(x̂) ≤ (max wⱼ + Σₖ |qₖ·r| f(∓qₖ)) / ν  for an orthonormal basis qₖ with
        known gauges (:meth:`basis_gauges`): certified when that bound is within the
        tolerance of the lower bound 1/H(u). The bounds and wrenches come from one
        compiled pass over the rows (:func:`~solver.contact._exact_kernel.finish_batch`):
        numpy calls on 6-vectors cost more than a solve at a few hundred elements.
        """
        from solver.contact._exact_kernel import STATUS_TEXT, finish_batch

        k = len(info)
        f_low, f_up, certified = np.empty(k), np.empty(k), np.empty(k, bool)
        resid, wrenches, jaw_forces = np.empty((k, 6)), np.empty((k, 2, 6)), np.empty((k, 2))
        finish_batch(scale, xh, jw, info, self.length, self.kernel_resid_tol, f_low, f_up,
                     resid, certified, wrenches, jaw_forces)
        out = []
        for r in range(k):
            it = int(info[r, 3])
            if info[r, 4] < 0:
                out.append(ExactSolution(0.0, np.zeros(2), "zero wrench", True, 0.0, 0, dt,
                                         jaw_wrenches=np.zeros((2, 6))))
                continue
            status = STATUS_TEXT[int(info[r, 4])]
            up, low = float(f_up[r]), float(f_low[r])
            if math.isinf(up):
                out.append(ExactSolution(np.inf, np.full(2, np.nan), status, False, np.inf,
                                         it, dt, coarse_iterations=int(info[r, 8])))
                continue
            ok = bool(certified[r])
            if not ok and bound_residual and abs(up - low) <= self.tol * up:
                basis, gauges = self.basis_gauges()
                rq = basis @ resid[r]
                f_res = float(np.where(rq < 0, gauges[0], gauges[1]) @ np.abs(rq))
                up = float(scale[r]) * (float(max(info[r, 6:8])) + f_res) / float(info[r, 1])
                ok = math.isfinite(up)
            gap = abs(up - low) / up if math.isfinite(up) else math.inf
            out.append(ExactSolution(max(up, low), jaw_forces[r], status, ok and gap <= self.tol,
                                     gap, it, dt, dual=u[r], jaw_wrenches=wrenches[r],
                                     coarse_iterations=int(info[r, 8])))
        return out

    def basis_gauges(self) -> tuple[np.ndarray, np.ndarray]:
        """A fixed orthonormal basis Q (6, 6) of the scaled wrench space (rows qₖ, generic:
        not along the symmetry axes of a jaw pair) and the required forces (2, 6) per unit
        norm for +qₖ (row 0) and −qₖ (row 1): certified upper bounds (the conic solver's
        where the fast one does not certify); computed once per solver."""
        if self._basis_gauges is None:
            q = np.linalg.qr(np.random.default_rng(12345).standard_normal((6, 6)))[0].T
            e = np.concatenate([q, -q])
            sols = self.solve_batch(unscaled(e, self.length), warm=False, bound_residual=False)
            forces = []
            for s, w in zip(sols, e, strict=True):
                if not s.certified:
                    conic = ConicExactSolver(self._jaws, self.length, tol=1e-12).solve(
                        unscaled(w, self.length))
                    s = conic if "Solved" in conic.status else None
                forces.append(np.inf if s is None else s.force * (1 + 1e-6))
            self._basis_gauges = (q, np.array(forces).reshape(2, 6))
        return self._basis_gauges

    def solve_numpy(self, x: np.ndarray, start: np.ndarray | None = None) -> ExactSolution:
        """The same solver written with numpy (reference for the benchmark and tests)."""
        with single_threaded_blas():
            return self._solve(x, start)

    def _solve(self, x: np.ndarray, start: np.ndarray | None = None) -> ExactSolution:
        t0 = time.perf_counter()
        xh, scale = unit_direction(x, self.length)
        if scale == 0:
            return _zero_wrench(t0)
        # orthonormal basis Z of the complement of x̂; u = x̂ + Z y keeps u·x̂ = 1
        q_full, _ = np.linalg.qr(np.column_stack([xh, np.eye(6)]))
        zb = q_full[:, 1:6]
        y = np.zeros(5)
        delta = self.delta0
        if start is not None and float(start @ xh) > 0:
            u0 = np.asarray(start, float) / float(start @ xh)
            if self._exact_value(u0) < self._exact_value(xh + zb @ y):
                y = zb.T @ u0
                delta = self.delta_warm
        d_abs = delta * float(np.linalg.norm(xh + zb @ y))
        it = 0
        status = "max iterations"
        eye = np.eye(5)
        radius = self.radius0
        delta_min = self.delta_min
        stalled = False
        val, grad, hess, sig, (z, s) = self._eval(xh + zb @ y, d_abs, 2)
        wd = z / s if self.friction else None
        while it < self.max_iter:
            it += 1
            gy = zb.T @ grad
            hy = zb.T @ hess @ zb
            hy += 1e-14 * max(np.trace(hy), 1e-300) * eye
            try:
                step = -np.linalg.solve(hy, gy)
            except np.linalg.LinAlgError:
                step = -np.linalg.lstsq(hy, gy, rcond=None)[0]
            dec = float(-gy @ step)
            final = delta <= delta_min
            if dec <= (1e-16 if final else self.stage_tol * delta) * max(val, 1e-300) \
                    or stalled:
                if final:
                    u_now = xh + zb @ y
                    ev, nu_now = self._exact_value(u_now), float(grad @ xh)
                    if nu_now > 0 and ev > 0 and abs(ev - nu_now) / ev > 0.5 * self.tol \
                            and delta > 1e-3 * self.delta_min:
                        delta_min = delta * self.delta_factor      # one more stage
                        stalled = False
                    else:
                        status = "converged"
                        break
                delta = max(delta * self.delta_factor, delta_min)
                stalled = False
                d_abs = delta * float(np.linalg.norm(xh + zb @ y))
                val, grad, hess, sig, _ = self._eval(xh + zb @ y, d_abs, 2, wd)
                continue
            if dec < 0:               # not a descent direction: fall back to primal Hessian
                wd = None
                val, grad, hess, sig, _ = self._eval(xh + zb @ y, d_abs, 2)
                continue
            # trust radius on |Δu| relative to |u|, then safeguarded quadratic backtracking
            unorm = float(np.linalg.norm(xh + zb @ y))
            snorm = float(np.linalg.norm(step))
            tstep = min(1.0, radius * unorm / snorm) if snorm > 0 else 1.0
            t_first = tstep
            wd_new = wd
            if self.friction and self.primal_dual:
                dz = ((zb @ step) @ self.bt).reshape(2, self.m)
                a = wd if wd is not None else z / s
                proj = (z[0] * dz[0] + z[1] * dz[1]) / s
                nw = (dz - a * proj + z) / s        # = a + (dz − a·proj)/s + (z/s − a)
                wd_new = nw / np.maximum(np.sqrt(nw[0] * nw[0] + nw[1] * nw[1]), 1.0)
            # the full (trust-radius) step is accepted most of the time: evaluate it with
            # its gradient and Hessian at once, backtrack on values only
            trial = self._eval(xh + zb @ (y + tstep * step), d_abs, 2, wd_new)
            v_try = trial[0]
            while not v_try <= val - 0.25 * tstep * dec and tstep > 1e-8:
                trial = None
                curv = v_try - val + tstep * dec
                t_new = 0.5 * dec * tstep * tstep / curv if curv > 0 else 0.5 * tstep
                tstep = min(max(t_new, 0.02 * tstep), 0.5 * tstep)
                v_try = self._eval(xh + zb @ (y + tstep * step), d_abs, 0)[0]
            # line search failed (rounding level): end the stage
            stalled = tstep <= 1e-8
            if stalled:
                continue
            if tstep == t_first:
                radius = min(radius * 2.0, 1e6)
            else:
                radius = max(tstep * snorm / max(unorm, 1e-300), 1e-8)
            wd = wd_new
            y = y + tstep * step
            if trial is None:
                trial = self._eval(xh + zb @ y, d_abs, 2, wd)
            val, grad, hess, sig, (z, s) = trial
            if val < 1e-9 or np.linalg.norm(y) > 1e9:
                status = "near cannot-hold"
                break
        u = xh + zb @ y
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
        certified = gap <= self.tol and resid <= self.resid_tol
        return ExactSolution(max(f_up, f_low), f_up * sig, status, certified, gap, it, dt,
                             dual=u)
