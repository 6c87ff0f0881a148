"""Compiled simplex for the vertex LP of the 6DLS route (numba).

The gauge of x̂ in conv({0} ∪ V_A) ⊕ conv({0} ∪ V_B) as a standard-form LP with only
8 rows (its dual has 8 variables), whatever the number of vertices:

    min f   s.t.  Σₐ αₐ aₐ + Σ_b β_b b_b = x̂          (6 rows, scaled wrench coordinates)
                  Σₐ αₐ + s_A − f = 0,  Σ_b β_b + s_B − f = 0
                  f, α, β, s ≥ 0.

Columns (8, n) are given in the order [f, α…, β…, s_A, s_B]; only the right-hand side
changes between calls. Revised primal simplex with a dense 8 × 8 basis inverse (updated
per pivot, refactorised every few pivots), Dantzig pricing with Bland's rule after a run
of degenerate pivots (no cycling), phase 1 with six artificial columns. A previous
optimal basis that is still primal feasible for the new right-hand side skips phase 1
(along a trajectory it is usually optimal already or a few pivots away).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from solver.jit import cache_enabled

OPTIMAL = 0
INFEASIBLE = 1
FAILED = 2

_M = 8
_JIT = {"cache": cache_enabled(__file__), "error_model": "numpy", "nogil": True}


@njit(**_JIT)
def _column(cols, sgn, j, out):
    """Column j of [A | artificials] (artificial r: sgn[r]·e_r, j = n + r)."""
    n = cols.shape[1]
    if j < n:
        for r in range(_M):
            out[r] = cols[r, j]
    else:
        for r in range(_M):
            out[r] = 0.0
        out[j - n] = sgn[j - n]


@njit(**_JIT)
def _refactor(cols, sgn, basis, binv, b, xb, a, col):
    """binv = B⁻¹ of the basis columns (Gauss-Jordan, partial pivoting); xb = B⁻¹b."""
    for c in range(_M):
        _column(cols, sgn, basis[c], col)
        for r in range(_M):
            a[r, c] = col[r]
    for r in range(_M):
        for c in range(_M):
            binv[r, c] = 1.0 if r == c else 0.0
    for c in range(_M):
        p = c
        for r in range(c + 1, _M):
            if abs(a[r, c]) > abs(a[p, c]):
                p = r
        if not abs(a[p, c]) > 1e-14:
            return False
        if p != c:
            for k in range(_M):
                a[c, k], a[p, k] = a[p, k], a[c, k]
                binv[c, k], binv[p, k] = binv[p, k], binv[c, k]
        piv = a[c, c]
        for k in range(_M):
            a[c, k] /= piv
            binv[c, k] /= piv
        for r in range(_M):
            if r != c and a[r, c] != 0.0:
                f = a[r, c]
                for k in range(_M):
                    a[r, k] -= f * a[c, k]
                    binv[r, k] -= f * binv[c, k]
    for r in range(_M):
        acc = 0.0
        for k in range(_M):
            acc += binv[r, k] * b[k]
        xb[r] = acc
    return True


@njit(**_JIT)
def _simplex(cols, sgn, cost, phase1, basis, binv, b, xb, max_iter, work):
    """Primal simplex from a feasible basis. Returns (status, pivots)."""
    n = cols.shape[1]
    ntot = n + 6
    y = work[0]
    w = work[1]
    col = work[2]
    a = np.empty((_M, _M))
    red = np.empty(n)  # reduced costs
    in_basis = np.zeros(ntot, np.bool_)
    for r in range(_M):
        in_basis[basis[r]] = True
    degenerate = 0
    pivots = 0
    since_refactor = 0
    while pivots < max_iter:
        # prices y = c_Bᵀ B⁻¹
        for k in range(_M):
            acc = 0.0
            for r in range(_M):
                j = basis[r]
                cj = (1.0 if j >= n else 0.0) if phase1 else (cost[j] if j < n else 0.0)
                acc += cj * binv[r, k]
            y[k] = acc
        # reduced costs d_j = c_j - Σ_k y_k a_kj, row by row of the columns: contiguous
        # (SIMD) loops with each d_j summed in the order k = 0..7, as one column at a time
        for j in range(n):
            red[j] = 0.0 if phase1 else cost[j]
        for k in range(_M):
            yk = y[k]
            for j in range(n):
                red[j] -= yk * cols[k, j]
        bland = degenerate > 50
        best = 0.0
        q = -1
        for j in range(n):
            if in_basis[j]:
                continue
            d = red[j]
            if d < -1e-12 and (q < 0 or (not bland and d < best)):
                best = d
                q = j
                if bland:
                    break
        if q < 0:
            return OPTIMAL, pivots
        _column(cols, sgn, q, col)
        for r in range(_M):
            acc = 0.0
            for k in range(_M):
                acc += binv[r, k] * col[k]
            w[r] = acc
        # ratio test; in phase 2 an artificial still basic (at zero) leaves first
        p = -1
        ratio = np.inf
        for r in range(_M):
            if not phase1 and basis[r] >= n and abs(w[r]) > 1e-11:
                p = r
                ratio = 0.0
                break
            if w[r] > 1e-11:
                t = max(xb[r], 0.0) / w[r]
                if t < ratio - 1e-15 or (abs(t - ratio) <= 1e-15 and p >= 0
                                         and basis[r] < basis[p]):
                    ratio = t
                    p = r
        if p < 0:
            return FAILED, pivots                # unbounded: cannot happen (f ≥ 0)
        degenerate = degenerate + 1 if ratio <= 1e-14 else 0
        piv = w[p]
        for k in range(_M):
            binv[p, k] /= piv
        xb[p] = ratio if ratio > 0 else 0.0
        for r in range(_M):
            if r != p and w[r] != 0.0:
                f = w[r]
                for k in range(_M):
                    binv[r, k] -= f * binv[p, k]
                xb[r] -= f * xb[p]
        in_basis[basis[p]] = False
        basis[p] = q
        in_basis[q] = True
        pivots += 1
        since_refactor += 1
        if since_refactor >= 20:
            if not _refactor(cols, sgn, basis, binv, b, xb, a, col):
                return FAILED, pivots
            since_refactor = 0
    return FAILED, pivots


@njit(**_JIT)
def gauge_lp(cols, cost, x, warm_basis, have_warm, out_basis, max_iter):
    """Solve the LP for the unit wrench x (6,). Returns (status, f, pivots).

    warm_basis (8,): a previous optimal basis (column indices), tried first when
    ``have_warm``; out_basis receives the optimal basis.
    """
    n = cols.shape[1]
    b = np.zeros(_M)
    sgn = np.ones(_M)
    for r in range(6):
        b[r] = x[r]
        sgn[r] = 1.0 if x[r] >= 0 else -1.0
    basis = np.empty(_M, np.int64)
    binv = np.empty((_M, _M))
    xb = np.empty(_M)
    work = np.empty((3, _M))
    a = np.empty((_M, _M))
    total = 0
    # the phase flags are run-time booleans: literal True / False arguments would make
    # numba compile _simplex twice, once per literal (~2.6 s each on first use)
    phase1 = n >= 0
    phase2 = not phase1
    warm_ok = False
    if have_warm:
        warm_ok = True
        for r in range(_M):
            basis[r] = warm_basis[r]
            if basis[r] < 0 or basis[r] >= n:
                warm_ok = False
        if warm_ok:
            warm_ok = _refactor(cols, sgn, basis, binv, b, xb, a, work[2])
        if warm_ok:
            for r in range(_M):
                if xb[r] < -1e-12:
                    warm_ok = False
    if not warm_ok:
        for r in range(6):
            basis[r] = n + r                    # artificials: B = diag(sgn), x_B = |x|
        basis[6] = n - 2                        # s_A
        basis[7] = n - 1                        # s_B
        _refactor(cols, sgn, basis, binv, b, xb, a, work[2])
        status, piv = _simplex(cols, sgn, cost, phase1, basis, binv, b, xb, max_iter, work)
        total += piv
        if status != OPTIMAL:
            return status, np.nan, total
        infeas = 0.0
        for r in range(_M):
            if basis[r] >= n:
                infeas += max(xb[r], 0.0)
        if infeas > 1e-9:
            return INFEASIBLE, np.inf, total
    status, piv = _simplex(cols, sgn, cost, phase2, basis, binv, b, xb, max_iter, work)
    total += piv
    if status != OPTIMAL:
        return status, np.nan, total
    f = 0.0
    for r in range(_M):
        out_basis[r] = basis[r]
        if basis[r] == 0:
            f = max(xb[r], 0.0)
    return OPTIMAL, f, total
