"""Compiled kernel of the fast exact solver (numba): the dual Newton loop of
:class:`solver.contact.exact.DualExactSolver`, with no numpy call inside the loop.

Problem (scaled coordinates [F, T/ℓ], unit wrench x̂):

    1/f = min_{u·x̂ = 1}  Σⱼ max(0, hⱼ(u)),   hⱼ(u) = Nⱼ·u + Σ_{i∈j} μcᵢ |Bᵢu|,

smoothed as |z| → sqrt(|z|² + δ²), max(0, h) → (h + sqrt(h² + δ²))/2 with continuation
in δ, Newton steps in the 5-D complement of x̂ (Householder basis), the primal-dual
(Chan-Golub-Mulet) Hessian of the norm terms, a trust radius and a safeguarded quadratic
line search. Same algorithm as the numpy reference :meth:`DualExactSolver.solve_numpy`.

Data layout: per element the two rows bᵢ₀, bᵢ₁ of Bᵢ are stored as rows of a (12, M)
array (``b[0:6]`` = bᵢ₀, ``b[6:12]`` = bᵢ₁, jaw A's elements first), so that every
element pass is one contiguous loop the compiler vectorises.

Element loops run over unsigned indices (:func:`_elements`): numba wraps a negative
signed index, a per-element select that LLVM cannot remove from a loop starting at a
run-time ``lo``, and then vectorises the loads as gathers — 7-8x slower per element on
CPUs with the Gather Data Sampling microcode mitigation (~30 cycles per 4-wide gather).

Floating point: ``fastmath={"reassoc", "contract"}`` only lets LLVM reorder the sums
over elements (vectorised reductions) and fuse a multiply with an add (FMA: one rounding
instead of two; ~15 % less time per element pass). No finite-math or reciprocal
approximations are allowed, so NaN/inf propagate as usual; both change results at the
1e-16 level, far below the 2e-6 certification tolerance (checked against the numpy
reference in the tests; the reference study's grasp_forces.csv is byte-identical).

Outputs per wrench: the rigorous lower bound 1/H(u) and the upper bound 1/ν (ν = ∇·x̂,
the smoothed gradient scaled to a contact wrench inside the GWS), the optimal dual
direction u and each jaw's share of the equilibrium wrench (dⱼ∇hⱼ), all in units of
the unit wrench; the caller rescales.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, uint64

from solver.jit import cache_enabled

FASTMATH = {"reassoc", "contract"}

# status codes of solve_one
MAX_ITERATIONS = 0
CONVERGED = 1
NEAR_CANNOT_HOLD = 2
STATUS_TEXT = ("max iterations", "converged", "near cannot-hold")

# parameter vector layout (see DualExactSolver)
P_TOL, P_DELTA0, P_DELTA_MIN, P_MAX_ITER, P_DELTA_FACTOR, P_RESID_TOL, P_RADIUS0, \
    P_DELTA_WARM, P_STAGE_TOL, P_DELTA_POLISH, P_POLISH_ITER, P_KERNEL_RESID_TOL = range(12)
N_PARAMS = 12
#: δ values within this factor of the smallest count as the smallest (δ shrinks by
#: products of the factor, which round)
DELTA_ROUNDING = 1.0000001

_JIT = {"cache": cache_enabled(__file__), "error_model": "numpy", "fastmath": FASTMATH,
        "nogil": True}


@njit(**_JIT)
def _elements(lo, hi):
    """The element indices lo … hi − 1 as unsigned integers (contiguous vector loads, no
    gathers: see the module doc)."""
    return range(uint64(lo), uint64(hi))


@njit(**_JIT)
def _friction_value(u, dd, lo, hi, b, muc):
    """Σ_{lo ≤ i < hi} μcᵢ sqrt(|Bᵢu|² + dd) (no storage)."""
    u0, u1, u2, u3, u4, u5 = u[0], u[1], u[2], u[3], u[4], u[5]
    acc = 0.0
    for i in _elements(lo, hi):
        z0 = b[0, i] * u0 + b[1, i] * u1 + b[2, i] * u2 + b[3, i] * u3 + b[4, i] * u4 \
            + b[5, i] * u5
        z1 = b[6, i] * u0 + b[7, i] * u1 + b[8, i] * u2 + b[9, i] * u3 + b[10, i] * u4 \
            + b[11, i] * u5
        acc += muc[i] * math.sqrt(z0 * z0 + z1 * z1 + dd)
    return acc


@njit(**_JIT)
def _friction_second_order(u, dd, lo, hi, b, muc, wd, use_wd, g, hu):
    """One jaw's friction terms to second order; returns Σ μcᵢsᵢ.

    With zᵢ = Bᵢu and sᵢ = sqrt(|zᵢ|² + dd): adds Σ (μcᵢ/sᵢ) Bᵢᵀzᵢ to g (6,) and the
    upper triangle (21,) of Σ (μcᵢ/sᵢ) Bᵢᵀ Cᵢ Bᵢ to hu, with the primal-dual
    Cᵢ = I − sym(aᵢ rᵢᵀ), rᵢ = zᵢ/sᵢ, aᵢ = the dual direction ``wd`` (or rᵢ).
    A loop of pure sums with no stores, which the compiler vectorises (with per-element
    stores in it, it does not).
    """
    u0, u1, u2, u3, u4, u5 = u[0], u[1], u[2], u[3], u[4], u[5]
    acc = 0.0
    g0 = g1 = g2 = g3 = g4 = g5 = 0.0
    h00 = h01 = h02 = h03 = h04 = h05 = h11 = h12 = h13 = h14 = h15 = 0.0
    h22 = h23 = h24 = h25 = h33 = h34 = h35 = h44 = h45 = h55 = 0.0
    for i in _elements(lo, hi):
        p0, p1, p2, p3, p4, p5 = b[0, i], b[1, i], b[2, i], b[3, i], b[4, i], b[5, i]
        q0, q1, q2, q3, q4, q5 = b[6, i], b[7, i], b[8, i], b[9, i], b[10, i], b[11, i]
        z0 = p0 * u0 + p1 * u1 + p2 * u2 + p3 * u3 + p4 * u4 + p5 * u5
        z1 = q0 * u0 + q1 * u1 + q2 * u2 + q3 * u3 + q4 * u4 + q5 * u5
        si = math.sqrt(z0 * z0 + z1 * z1 + dd)
        acc += muc[i] * si
        w = muc[i] / si
        wz0 = w * z0
        wz1 = w * z1
        g0 += wz0 * p0 + wz1 * q0
        g1 += wz0 * p1 + wz1 * q1
        g2 += wz0 * p2 + wz1 * q2
        g3 += wz0 * p3 + wz1 * q3
        g4 += wz0 * p4 + wz1 * q4
        g5 += wz0 * p5 + wz1 * q5
        r0 = z0 / si
        r1 = z1 / si
        a0 = wd[0, i] if use_wd else r0
        a1 = wd[1, i] if use_wd else r1
        c00 = w * (1.0 - a0 * r0)
        c11 = w * (1.0 - a1 * r1)
        c01 = -0.5 * w * (a0 * r1 + a1 * r0)
        # Cᵢ Bᵢ: t = c00 p + c01 q, r = c01 p + c11 q; then BᵢᵀCᵢBᵢ = p tᵀ + q rᵀ
        t0, t1, t2 = c00 * p0 + c01 * q0, c00 * p1 + c01 * q1, c00 * p2 + c01 * q2
        t3, t4, t5 = c00 * p3 + c01 * q3, c00 * p4 + c01 * q4, c00 * p5 + c01 * q5
        e0, e1, e2 = c01 * p0 + c11 * q0, c01 * p1 + c11 * q1, c01 * p2 + c11 * q2
        e3, e4, e5 = c01 * p3 + c11 * q3, c01 * p4 + c11 * q4, c01 * p5 + c11 * q5
        h00 += p0 * t0 + q0 * e0
        h01 += p0 * t1 + q0 * e1
        h02 += p0 * t2 + q0 * e2
        h03 += p0 * t3 + q0 * e3
        h04 += p0 * t4 + q0 * e4
        h05 += p0 * t5 + q0 * e5
        h11 += p1 * t1 + q1 * e1
        h12 += p1 * t2 + q1 * e2
        h13 += p1 * t3 + q1 * e3
        h14 += p1 * t4 + q1 * e4
        h15 += p1 * t5 + q1 * e5
        h22 += p2 * t2 + q2 * e2
        h23 += p2 * t3 + q2 * e3
        h24 += p2 * t4 + q2 * e4
        h25 += p2 * t5 + q2 * e5
        h33 += p3 * t3 + q3 * e3
        h34 += p3 * t4 + q3 * e4
        h35 += p3 * t5 + q3 * e5
        h44 += p4 * t4 + q4 * e4
        h45 += p4 * t5 + q4 * e5
        h55 += p5 * t5 + q5 * e5
    g[0] += g0
    g[1] += g1
    g[2] += g2
    g[3] += g3
    g[4] += g4
    g[5] += g5
    hu[0] += h00
    hu[1] += h01
    hu[2] += h02
    hu[3] += h03
    hu[4] += h04
    hu[5] += h05
    hu[6] += h11
    hu[7] += h12
    hu[8] += h13
    hu[9] += h14
    hu[10] += h15
    hu[11] += h22
    hu[12] += h23
    hu[13] += h24
    hu[14] += h25
    hu[15] += h33
    hu[16] += h34
    hu[17] += h35
    hu[18] += h44
    hu[19] += h45
    hu[20] += h55
    return acc


@njit(**_JIT)
def _objective(u, dd, normals, b, muc, ma):
    """Smoothed objective Σⱼ (hⱼ + sqrt(hⱼ² + dd))/2 at u; dd = 0: the exact H(u)."""
    m = muc.shape[0]
    total = 0.0
    for j in range(2):
        lo, hi = (0, ma) if j == 0 else (ma, m)
        h = 0.0
        for k in range(6):
            h += normals[j, k] * u[k]
        h += _friction_value(u, dd, lo, hi, b, muc)
        if dd == 0.0:
            total += max(h, 0.0)
        else:
            total += 0.5 * (h + math.sqrt(h * h + dd))
    return total


@njit(**_JIT)
def _second_order(u, dd, normals, b, muc, ma, wd, use_wd, grad, hess, jw, gh, hu):
    """Smoothed objective at u with its gradient grad (6,) and Hessian hess (6, 6).

    Also stores jw (2, 7):
    each jaw's term dⱼ∇hⱼ of the gradient and dⱼ (the jaw's smoothed max(0, ·) slope).
    gh (2, 6) and hu (2, 21) are workspace.
    """
    m = muc.shape[0]
    total = 0.0
    for k in range(6):
        grad[k] = 0.0
        for c in range(6):
            hess[k, c] = 0.0
    for j in range(2):
        lo, hi = (0, ma) if j == 0 else (ma, m)
        h = 0.0
        for k in range(6):
            gh[j, k] = normals[j, k]
            h += normals[j, k] * u[k]
        for k in range(21):
            hu[j, k] = 0.0
        h += _friction_second_order(u, dd, lo, hi, b, muc, wd, use_wd, gh[j], hu[j])
        q = math.sqrt(h * h + dd)
        total += 0.5 * (h + q)
        d1 = 0.5 * (1.0 + h / q)
        d2 = 0.5 * dd / (q * q * q)
        n = 0
        jw[j, 6] = d1
        for k in range(6):
            jw[j, k] = d1 * gh[j, k]
            grad[k] += jw[j, k]
            for c in range(k, 6):
                v = d2 * gh[j, k] * gh[j, c] + d1 * hu[j, n]
                hess[k, c] += v
                n += 1
    for k in range(6):
        for c in range(k):
            hess[k, c] = hess[c, k]
    return total


@njit(**_JIT)
def _dual_update(u, du, dd, b, wd, use_wd, lo, hi, out):
    """Primal-dual update of the elements' dual friction directions for the step du at u.

    With zᵢ = Bᵢu, sᵢ = sqrt(|zᵢ|² + dd), dzᵢ = Bᵢdu, aᵢ the current directions (``wd``
    or zᵢ/sᵢ): nᵢ = (dzᵢ − aᵢ(zᵢ·dzᵢ)/sᵢ + zᵢ)/sᵢ, projected onto the unit disc.
    """
    u0, u1, u2, u3, u4, u5 = u[0], u[1], u[2], u[3], u[4], u[5]
    d0, d1, d2, d3, d4, d5 = du[0], du[1], du[2], du[3], du[4], du[5]
    for i in _elements(lo, hi):
        z0 = b[0, i] * u0 + b[1, i] * u1 + b[2, i] * u2 + b[3, i] * u3 + b[4, i] * u4 \
            + b[5, i] * u5
        z1 = b[6, i] * u0 + b[7, i] * u1 + b[8, i] * u2 + b[9, i] * u3 + b[10, i] * u4 \
            + b[11, i] * u5
        si = math.sqrt(z0 * z0 + z1 * z1 + dd)
        dz0 = b[0, i] * d0 + b[1, i] * d1 + b[2, i] * d2 + b[3, i] * d3 + b[4, i] * d4 \
            + b[5, i] * d5
        dz1 = b[6, i] * d0 + b[7, i] * d1 + b[8, i] * d2 + b[9, i] * d3 + b[10, i] * d4 \
            + b[11, i] * d5
        if use_wd:
            a0 = wd[0, i]
            a1 = wd[1, i]
        else:
            a0 = z0 / si
            a1 = z1 / si
        proj = (z0 * dz0 + z1 * dz1) / si
        n0 = (dz0 - a0 * proj + z0) / si
        n1 = (dz1 - a1 * proj + z1) / si
        nrm = max(math.sqrt(n0 * n0 + n1 * n1), 1.0)
        out[0, i] = n0 / nrm
        out[1, i] = n1 / nrm


@njit(**_JIT)
def _complement_basis(xh, zb):
    """Orthonormal basis zb (6, 5) of the complement of the unit vector xh (Householder)."""
    k = 0
    for i in range(1, 6):
        if abs(xh[i]) > abs(xh[k]):
            k = i
    sign = 1.0 if xh[k] >= 0 else -1.0
    v = np.empty(6)
    for i in range(6):
        v[i] = xh[i]
    v[k] += sign
    vv = 0.0
    for i in range(6):
        vv += v[i] * v[i]
    col = 0
    for c in range(6):
        if c == k:
            continue
        for r in range(6):
            zb[r, col] = (1.0 if r == c else 0.0) - 2.0 * v[r] * v[c] / vv
        col += 1


@njit(**_JIT)
def _reduce_hessian(h, zb, tmp, out):
    """``out[:5, :5] = Zᵀ H Z``: the 6x6 Hessian ``h`` on the 5-D subspace spanned by the
    columns of ``zb`` (6x5); ``tmp`` (6,) is scratch."""
    for c in range(5):
        for k in range(6):
            acc = 0.0
            for r in range(6):
                acc += h[k, r] * zb[r, c]
            tmp[k] = acc
        for r in range(5):
            acc = 0.0
            for k in range(6):
                acc += zb[k, r] * tmp[k]
            out[r, c] = acc


@njit(**_JIT)
def _solve5(hy, gy, step):
    """step = −hy⁻¹gy for the symmetric 5×5 hy (Cholesky; more regularisation if needed)."""
    tr = 0.0
    for i in range(5):
        tr += hy[i, i]
    base = max(tr, 1e-300)
    a = np.empty((5, 5))
    for reg in (1e-14, 1e-10, 1e-6, 1e-2):
        for i in range(5):
            for j in range(5):
                a[i, j] = hy[i, j]
            a[i, i] += reg * base
        ok = True
        for j in range(5):
            d = a[j, j]
            for k in range(j):
                d -= a[j, k] * a[j, k]
            if not d > 0.0:
                ok = False
                break
            d = math.sqrt(d)
            a[j, j] = d
            for i in range(j + 1, 5):
                v = a[i, j]
                for k in range(j):
                    v -= a[i, k] * a[j, k]
                a[i, j] = v / d
        if ok:
            for i in range(5):                 # forward: L w = −gy
                v = -gy[i]
                for k in range(i):
                    v -= a[i, k] * step[k]
                step[i] = v / a[i, i]
            for i in range(4, -1, -1):         # backward: Lᵀ step = w
                v = step[i]
                for k in range(i + 1, 5):
                    v -= a[k, i] * step[k]
                step[i] = v / a[i, i]
            return True
    for i in range(5):
        step[i] = -gy[i] / base
    return False


@njit(**_JIT)
def _norm6(v):
    acc = 0.0
    for i in range(v.shape[0]):
        acc += v[i] * v[i]
    return math.sqrt(acc)


@njit(**_JIT)
def _continuation(xh, zb, u0, delta, delta_end, warm_dual, params, normals, b, muc, ma, work,
                  out_u, out_jw, out_info):
    """Smoothed Newton with continuation in δ from u0 (u0·x̂ = 1), δ from ``delta`` down to
    ``delta_end`` (with extra stages while the bracket is wider than the tolerance, when
    ``delta_end`` is the final δ_min).

    ``warm_dual``: the elements' dual directions start from work[0] (the previous solve's).
    Writes out_u (6,), out_jw (2, 6) = dⱼ∇hⱼ, out_info (8,) =
    [H(u), ν = ∇·x̂, |Zᵀ∇|, iterations, status, δ_final, d_A, d_B].
    """
    tol = params[P_TOL]
    delta_factor = params[P_DELTA_FACTOR]
    delta_min = delta_end
    extra_stages = delta_end <= params[P_DELTA_MIN] * DELTA_ROUNDING
    stage_tol = params[P_STAGE_TOL]
    max_iter = int(params[P_MAX_ITER])
    wd, wdn = work[0], work[1]
    m = muc.shape[0]
    u = np.empty(6)
    ut = np.empty(6)
    du = np.empty(6)
    grad = np.empty(6)
    hess = np.empty((6, 6))
    grad_t = np.empty(6)
    hess_t = np.empty((6, 6))
    jw_t = np.empty((2, 7))
    jw_c = np.empty((2, 7))
    gh = np.empty((2, 6))
    hu = np.empty((2, 21))
    gy = np.empty(5)
    hy = np.empty((5, 5))
    step = np.empty(5)
    tmp = np.empty(6)
    for k in range(6):
        u[k] = u0[k]
    d_abs = delta * _norm6(u)
    it = 0
    status = MAX_ITERATIONS
    radius = params[P_RADIUS0]
    stalled = False
    val = _second_order(u, d_abs * d_abs, normals, b, muc, ma, wd, False, grad, hess, jw_c,
                        gh, hu)
    # dual directions: the previous solve's (left in work[0]) when warm, else z/s
    have_wd = warm_dual
    flipped = False
    while it < max_iter:
        it += 1
        for c in range(5):
            acc = 0.0
            for k in range(6):
                acc += zb[k, c] * grad[k]
            gy[c] = acc
        _reduce_hessian(hess, zb, tmp, hy)
        _solve5(hy, gy, step)
        dec = 0.0
        for c in range(5):
            dec -= gy[c] * step[c]
        final = delta <= delta_min
        # a stage above the smallest δ ends at the stage tolerance also when it is the
        # only stage of this call (solve_one runs them one at a time)
        tight = delta <= params[P_DELTA_MIN] * DELTA_ROUNDING
        thresh = (1e-16 if tight else stage_tol * delta) * max(val, 1e-300)
        if dec <= thresh or stalled:
            if final:
                ev = _objective(u, 0.0, normals, b, muc, ma)
                nu = 0.0
                for k in range(6):
                    nu += grad[k] * xh[k]
                if extra_stages and nu > 0 and ev > 0 and abs(ev - nu) / ev > 0.5 * tol \
                        and delta > 1e-3 * params[P_DELTA_MIN]:
                    delta_min = delta * delta_factor          # one more stage
                    stalled = False
                else:
                    status = CONVERGED
                    break
            delta = max(delta * delta_factor, delta_min)
            stalled = False
            d_abs = delta * _norm6(u)
            # a constant use_wd each: a run-time one would compile a third variant
            if have_wd:
                val = _second_order(u, d_abs * d_abs, normals, b, muc, ma, wd, True, grad,
                                    hess, jw_c, gh, hu)
            else:
                val = _second_order(u, d_abs * d_abs, normals, b, muc, ma, wd, False, grad,
                                    hess, jw_c, gh, hu)
            continue
        if dec < 0:                 # not a descent direction: primal Hessian
            have_wd = False
            val = _second_order(u, d_abs * d_abs, normals, b, muc, ma, wd, False, grad,
                                hess, jw_c, gh, hu)
            continue
        unorm = _norm6(u)
        snorm = 0.0
        for c in range(5):
            snorm += step[c] * step[c]
        snorm = math.sqrt(snorm)
        tstep = min(1.0, radius * unorm / snorm) if snorm > 0 else 1.0
        t_first = tstep
        for k in range(6):
            acc = 0.0
            for c in range(5):
                acc += zb[k, c] * step[c]
            du[k] = acc
        _dual_update(u, du, d_abs * d_abs, b, wd, have_wd, 0, m, wdn)
        for k in range(6):
            ut[k] = u[k] + tstep * du[k]
        v_try = _second_order(ut, d_abs * d_abs, normals, b, muc, ma, wdn, True, grad_t,
                              hess_t, jw_t, gh, hu)
        have_trial = True
        while not v_try <= val - 0.25 * tstep * dec and tstep > 1e-8:
            have_trial = False
            curv = v_try - val + tstep * dec
            t_new = 0.5 * dec * tstep * tstep / curv if curv > 0 else 0.5 * tstep
            tstep = min(max(t_new, 0.02 * tstep), 0.5 * tstep)
            for k in range(6):
                ut[k] = u[k] + tstep * du[k]
            v_try = _objective(ut, d_abs * d_abs, normals, b, muc, ma)
        stalled = tstep <= 1e-8     # line search failed (rounding level): end the stage
        if stalled:
            continue
        if tstep == t_first:
            radius = min(radius * 2.0, 1e6)
        else:
            radius = max(tstep * snorm / max(unorm, 1e-300), 1e-8)
        wd, wdn = wdn, wd
        flipped = not flipped
        have_wd = True
        for k in range(6):
            u[k] = ut[k]
        if not have_trial:
            v_try = _second_order(u, d_abs * d_abs, normals, b, muc, ma, wd, True, grad_t,
                                  hess_t, jw_t, gh, hu)
        grad, grad_t = grad_t, grad
        hess, hess_t = hess_t, hess
        jw_c, jw_t = jw_t, jw_c
        val = v_try
        ynorm = 0.0
        for k in range(6):
            ynorm += (u[k] - xh[k]) ** 2
        if val < 1e-9 or ynorm > 1e18:
            status = NEAR_CANNOT_HOLD
            break
    ev = _objective(u, 0.0, normals, b, muc, ma)
    nu = 0.0
    for k in range(6):
        nu += grad[k] * xh[k]
    resid = 0.0
    for c in range(5):
        acc = 0.0
        for k in range(6):
            acc += zb[k, c] * grad[k]
        resid += acc * acc
    for k in range(6):
        out_u[k] = u[k]
    out_info[0] = ev
    out_info[1] = nu
    out_info[2] = math.sqrt(resid)
    out_info[3] = it
    out_info[4] = status
    out_info[5] = delta
    for j in range(2):
        for k in range(6):
            out_jw[j, k] = jw_c[j, k]
        out_info[6 + j] = jw_c[j, 6]
    if flipped:                                 # leave the final dual directions in work[0]
        for i in range(m):
            wdn[0, i] = wd[0, i]
            wdn[1, i] = wd[1, i]


@njit(**_JIT)
def _solve_dense(a, rhs, n, out):
    """out[:n] = a[:n, :n]⁻¹ rhs[:n] (Gaussian elimination, partial pivoting); False if
    singular. a and rhs are overwritten."""
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(a[r, c]) > abs(a[p, c]):
                p = r
        if not abs(a[p, c]) > 1e-300:
            return False
        if p != c:
            for k in range(n):
                a[c, k], a[p, k] = a[p, k], a[c, k]
            rhs[c], rhs[p] = rhs[p], rhs[c]
        for r in range(c + 1, n):
            f = a[r, c] / a[c, c]
            for k in range(c, n):
                a[r, k] -= f * a[c, k]
            rhs[r] -= f * rhs[c]
    for r in range(n - 1, -1, -1):
        v = rhs[r]
        for k in range(r + 1, n):
            v -= a[r, k] * out[k]
        out[r] = v / a[r, r]
    return True


#: a pivot of the active-set Newton matrix below this fraction of its largest diagonal
#: entry marks it singular (rounding level: a flat direction of the dual, see
#: :func:`_newton_step`)
SINGULAR_PIVOT = 1e-10
#: shift (relative to the trace) of a singular Newton matrix in its Cholesky solves
SINGULAR_SHIFT = 1e-10
# results of _newton_step
STEP_FAILED = 0
STEP_OK = 1
STEP_FLAT_SLOPE = 2


@njit(**_JIT)
def _cholesky_shifted(a, n, shift):
    """In place: the lower Cholesky factor of a[:n, :n] + shift·I; False if not PD."""
    for j in range(n):
        d = a[j, j] + shift
        for k in range(j):
            d -= a[j, k] * a[j, k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        a[j, j] = d
        for i in range(j + 1, n):
            v = a[i, j]
            for k in range(j):
                v -= a[i, k] * a[j, k]
            a[i, j] = v / d
    return True


@njit(**_JIT)
def _cholesky_solve(low, rhs, n, out):
    """out[:n] = (L Lᵀ)⁻¹ rhs[:n] with L the lower triangle of ``low``."""
    for i in range(n):
        v = rhs[i]
        for k in range(i):
            v -= low[i, k] * out[k]
        out[i] = v / low[i, i]
    for i in range(n - 1, -1, -1):
        v = out[i]
        for k in range(i + 1, n):
            v -= low[k, i] * out[k]
        out[i] = v / low[i, i]


@njit(**_JIT)
def _newton_step(a, rhs, n, flat_tol, a_copy, rhs_copy, out, flat):
    """The active-set Newton step out[:n] = a⁻¹ rhs (a, rhs overwritten).

    Returns STEP_OK, STEP_FAILED (no step), or STEP_FLAT_SLOPE with ``flat`` (5,) the
    flat direction described below.

    Without kink jaws (n = 5: every weighted jaw full) ZᵀH_L Z can be singular: the jaws'
    support functions are positively homogeneous (u is a null vector of every Hessian),
    and two parallel flat jaws add the translation along their normal (no element slips
    then). On the constraint plane that leaves a direction along which the dual objective
    is linear, as long as both jaws stay full. Detected by a pivot of the elimination
    below :data:`SINGULAR_PIVOT` of the largest diagonal entry; the direction v (unit) by
    two steps of inverse iteration with the matrix shifted by :data:`SINGULAR_SHIFT`
    times its trace (Cholesky: the matrix is positive semi-definite). Then:

    - the slope v·rhs is within ``flat_tol`` (rounding level: the load has no component
      along the grasp axis, a planar load or a symmetric routing; every point of the
      segment is optimal): the step is the shifted Newton step without its component
      along v (it stays where it is along the flat direction; the others converge as
      before);
    - otherwise the optimum is at the segment's end where one jaw's support value
      reaches 0 (that jaw is at its kink): STEP_FLAT_SLOPE, the caller changes the
      active set.

    Any other matrix is solved as it is.
    """
    for r in range(n):
        rhs_copy[r] = rhs[r]
        for c in range(n):
            a_copy[r, c] = a[r, c]
    ok = _solve_dense(a, rhs, n, out)
    if n != 5:
        return STEP_OK if ok else STEP_FAILED
    big = 0.0
    tr = 0.0
    for r in range(5):
        big = max(big, abs(a_copy[r, r]))
        tr += a_copy[r, r]
    small = math.inf
    for r in range(5):
        small = min(small, abs(a[r, r]))
    if ok and small >= SINGULAR_PIVOT * big:
        return STEP_OK
    if not tr > 0.0 or not _cholesky_shifted(a_copy, 5, SINGULAR_SHIFT * tr):
        return STEP_FAILED
    # the flat direction: inverse iteration from a fixed generic vector
    for i in range(5):
        a[0, i] = 1.0 + 0.1 * i * i
    for _ in range(2):
        _cholesky_solve(a_copy, a[0], 5, flat)
        nrm = 0.0
        for i in range(5):
            nrm += flat[i] * flat[i]
        nrm = math.sqrt(nrm)
        for i in range(5):
            a[0, i] = flat[i] / nrm
    for i in range(5):
        flat[i] = a[0, i]
    slope = 0.0
    for i in range(5):
        slope += flat[i] * rhs_copy[i]
    if abs(slope) > flat_tol:
        return STEP_FLAT_SLOPE
    _cholesky_solve(a_copy, rhs_copy, 5, out)
    along = 0.0
    for i in range(5):
        along += flat[i] * out[i]
    for i in range(5):
        out[i] -= along * flat[i]
    return STEP_OK

@njit(**_JIT)
def _falling_jaw(zb, gh, flat, res):
    """The jaw whose support value falls fastest along the descent direction of a flat
    direction ``flat`` (5,) (reduced coordinates, slope flat·res)."""
    slope = 0.0
    for c in range(5):
        slope += flat[c] * res[c]
    best = 0
    best_rate = math.inf
    for j in range(2):
        rate = 0.0
        for k in range(6):
            dz = 0.0
            for c in range(5):
                dz += zb[k, c] * flat[c]
            rate += gh[j, k] * dz
        rate = -rate if slope > 0 else rate      # along −slope·flat
        if rate < best_rate:
            best_rate = rate
            best = j
    return best


@njit(**_JIT)
def _jaw_terms(u, dd, normals, b, muc, ma, wd, hval, gh, hu):
    """Each jaw's smoothed support value hⱼ (2,), gradient gh (2, 6) and the upper
    triangle of its Hessian hu (2, 21) (the true Hessian of the smoothed norms)."""
    m = muc.shape[0]
    for j in range(2):
        lo, hi = (0, ma) if j == 0 else (ma, m)
        h = 0.0
        for k in range(6):
            gh[j, k] = normals[j, k]
            h += normals[j, k] * u[k]
        for k in range(21):
            hu[j, k] = 0.0
        hval[j] = h + _friction_second_order(u, dd, lo, hi, b, muc, wd, False, gh[j], hu[j])


@njit(**_JIT)
def _kkt(xh, zb, u, d, state, dd, normals, b, muc, ma, wd, hval, gh, hu, res):
    """KKT residual of the active-set problem at (u, d): res[:5] = Zᵀ∇L, then hⱼ of the
    kink jaws (relative to |∇hⱼ|). Returns (|res|, number of kink jaws)."""
    _jaw_terms(u, dd, normals, b, muc, ma, wd, hval, gh, hu)
    nk = 0
    acc2 = 0.0
    for c in range(5):
        acc = 0.0
        for j in range(2):
            w = 1.0 if state[j] == 2 else (d[j] if state[j] == 1 else 0.0)
            for k in range(6):
                acc += w * zb[k, c] * gh[j, k]
        res[c] = acc
        acc2 += acc * acc
    for j in range(2):
        if state[j] == 1:
            res[5 + nk] = hval[j] / max(_norm6(gh[j]), 1e-300)
            acc2 += res[5 + nk] ** 2
            nk += 1
    return math.sqrt(acc2), nk


@njit(**_JIT)
def _polish(xh, zb, u0, d0, delta_rel, params, normals, b, muc, ma, wd, out_u, out_jw,
            out_info):
    """Active-set Newton (SQP) on the nearly unsmoothed dual, from u0 with jaw weights d0.

    Each jaw is off (weight 0, hⱼ ≤ 0), at its kink (hⱼ = 0, weight dⱼ ∈ [0, 1] a
    multiplier) or full (weight 1, hⱼ ≥ 0); the element norms keep a small smoothing
    ``delta_rel``·|u| (tiny: then only a point close to the optimum converges; or the
    last continuation stage's δ, where a jaw whose elements all stick — B_i u ≈ 0 —
    makes the tiny one hopeless, at the price of a wider bracket).
    Newton on  Zᵀ Σⱼ wⱼ∇hⱼ = 0, h_kink = 0  converges quadratically from a
    nearby point (a warm start, or the continuation's result), and its point
    Σⱼ wⱼ∇hⱼ = ν x̂ is a contact wrench inside the GWS with a residual at rounding level,
    so 1/ν is an upper bound to that level. Returns True (and writes the outputs like
    :func:`_continuation`) when it converged with a consistent active set and the bracket
    [1/H(u), 1/ν] is within the tolerance.
    """
    tol = params[P_TOL]
    u = np.empty(6)
    ut = np.empty(6)
    d = np.empty(2)
    dt = np.empty(2)
    state = np.empty(2, np.int64)
    hval = np.empty(2)
    gh = np.empty((2, 6))
    hu = np.empty((2, 21))
    res = np.empty(7)
    res_t = np.empty(7)
    a = np.empty((7, 7))
    rhs = np.empty(7)
    a_copy = np.empty((7, 7))
    rhs_copy = np.empty(7)
    flat = np.empty(5)
    step = np.empty(7)
    hl = np.empty((6, 6))
    tmp = np.empty(6)
    for k in range(6):
        u[k] = u0[k]
    for j in range(2):
        d[j] = min(max(d0[j], 0.0), 1.0)
        # a smoothed slope 1 − d > 3e-4 (h < ~30 δ) marks a kink jaw (likewise near 0); a
        # wrong guess is corrected by the active-set update below
        state[j] = 2 if d[j] > 1.0 - 3e-4 else (0 if d[j] < 3e-4 else 1)
    if state[0] != 2 and state[1] != 2:
        return False
    it = 0
    max_it = int(params[P_POLISH_ITER])
    changes = 0
    while True:
        dd = (delta_rel * _norm6(u)) ** 2
        rn, nk = _kkt(xh, zb, u, d, state, dd, normals, b, muc, ma, wd, hval, gh, hu, res)
        scale = 0.0
        for j in range(2):
            if state[j] != 0:
                scale = max(scale, _norm6(gh[j]))
        converged = False
        to_kink = False
        while it < max_it:
            if rn <= 1e-12 * scale:
                converged = True
                break
            it += 1
            # Newton matrix [ZᵀH_L Z, Zᵀg_K; g_KᵀZ, 0]
            for k in range(6):
                for c in range(6):
                    hl[k, c] = 0.0
            for j in range(2):
                w = 1.0 if state[j] == 2 else (d[j] if state[j] == 1 else 0.0)
                if w == 0.0:
                    continue
                n = 0
                for k in range(6):
                    for c in range(k, 6):
                        hl[k, c] += w * hu[j, n]
                        n += 1
            for k in range(6):
                for c in range(k):
                    hl[k, c] = hl[c, k]
            _reduce_hessian(hl, zb, tmp, a)
            col = 5
            for j in range(2):
                if state[j] != 1:
                    continue
                gn = max(_norm6(gh[j]), 1e-300)
                for r in range(5):
                    acc = 0.0
                    for k in range(6):
                        acc += zb[k, r] * gh[j, k]
                    a[r, col] = acc
                    a[col, r] = acc / gn
                for c in range(5, 5 + nk):
                    a[col, c] = 0.0
                col += 1
            n = 5 + nk
            for r in range(n):
                rhs[r] = -res[r]
            code = _newton_step(a, rhs, n, 1e-12 * scale, a_copy, rhs_copy, step, flat)
            if code == STEP_FAILED:
                return False
            if code == STEP_FLAT_SLOPE:
                # both jaws full on a flat direction with a slope: descending along it,
                # the support value of one jaw falls to 0 — that jaw is at its kink
                kink = _falling_jaw(zb, gh, flat, res)
                state[kink] = 1
                d[kink] = 1.0
                to_kink = True
                break
            # step in u (trust radius 0.5 |u|), then backtrack on the KKT residual
            snorm = 0.0
            for k in range(6):
                acc = 0.0
                for c in range(5):
                    acc += zb[k, c] * step[c]
                tmp[k] = acc
                snorm += acc * acc
            snorm = math.sqrt(snorm)
            t = min(1.0, 0.5 * _norm6(u) / snorm) if snorm > 0 else 1.0
            accepted = False
            for _ in range(12):
                for k in range(6):
                    ut[k] = u[k] + t * tmp[k]
                col = 5
                for j in range(2):
                    dt[j] = d[j]
                    if state[j] == 1:
                        dt[j] = d[j] + t * step[col]
                        col += 1
                rn_t, _nk = _kkt(xh, zb, ut, dt, state, dd, normals, b, muc, ma, wd, hval,
                                 gh, hu, res_t)
                if rn_t < (1.0 - 1e-4 * t) * rn:
                    accepted = True
                    break
                t *= 0.5
            # far from the solution Newton's model of the element norms is poor (the
            # damped steps make no headway): give up early, the caller continues smoothing
            if not accepted or (t < 0.25 and it > 1) or (it > 3 and rn_t > 0.25 * rn):
                converged = rn <= 1e-10 * scale        # stalled at the rounding floor
                break
            for k in range(6):
                u[k] = ut[k]
            for j in range(2):
                d[j] = dt[j]
            for r in range(7):
                res[r] = res_t[r]
            rn = rn_t
        if to_kink:
            changes += 1
            if changes > 3:
                return False
            continue
        if not converged:
            return False
        # active-set consistency: kink weights in [0, 1], full jaws hⱼ ≥ 0, off jaws ≤ 0
        changed = False
        for j in range(2):
            if state[j] == 1 and d[j] > 1.0:
                state[j] = 2
                d[j] = 1.0
                changed = True
            elif state[j] == 1 and d[j] < 0.0:
                state[j] = 0
                d[j] = 0.0
                changed = True
            elif state[j] == 2 and hval[j] < 0.0:
                state[j] = 1
                changed = True
            elif state[j] == 0 and hval[j] > 0.0:
                state[j] = 1
                changed = True
        if not changed:
            break
        changes += 1
        if changes > 3 or (state[0] != 2 and state[1] != 2):
            return False
    # bounds: exact H(u) (lower bound 1/H) and ν = Σ wⱼ∇hⱼ·x̂ (upper bound 1/ν)
    ev = _objective(u, 0.0, normals, b, muc, ma)
    nu = 0.0
    for j in range(2):
        w = 1.0 if state[j] == 2 else (d[j] if state[j] == 1 else 0.0)
        for k in range(6):
            nu += w * gh[j, k] * xh[k]
    if not (ev > 0 and nu > 0) or abs(1.0 / nu - 1.0 / ev) * nu > tol:
        return False
    resid = 0.0
    for c in range(5):
        resid += res[c] * res[c]
    for k in range(6):
        out_u[k] = u[k]
    out_info[0] = ev
    out_info[1] = nu
    out_info[2] = math.sqrt(resid)
    out_info[3] = it
    out_info[4] = CONVERGED
    out_info[5] = delta_rel
    for j in range(2):
        w = 1.0 if state[j] == 2 else (d[j] if state[j] == 1 else 0.0)
        out_info[6 + j] = w
        for k in range(6):
            out_jw[j, k] = w * gh[j, k]
    return True


@njit(**_JIT)
def _start_value(xh, cand, normals, b, muc, ma, ut):
    """The exact value H at ut = cand (6,) scaled to ut·x̂ = 1; inf (ut untouched) when
    cand·x̂ ≤ 0."""
    sx = 0.0
    for k in range(6):
        sx += cand[k] * xh[k]
    if not sx > 0:
        return math.inf
    for k in range(6):
        ut[k] = cand[k] / sx
    return _objective(ut, 0.0, normals, b, muc, ma)


@njit(**_JIT)
def _stages(xh, zb, u, warm, warm_dual, params, normals, b, muc, ma, work, out_u, out_jw,
            out_info):
    """The smoothing continuation from u (u·x̂ = 1), from δ_warm when ``warm`` (u is a
    previous waypoint's optimum) else from δ₀, with (``warm_dual``) the elements' dual
    directions left in work[0] by the previous solve. It runs one δ stage at a time and
    tries the active-set Newton after each (it converges in a few steps once the point
    is close enough); if it never succeeds, the last stage's smoothed result stands.
    Writes out_u, out_jw, out_info[:8] like :func:`solve_one`.
    """
    ut = np.empty(6)
    delta = params[P_DELTA_WARM] if warm else params[P_DELTA0]
    delta_min = params[P_DELTA_MIN]
    iters = 0.0
    while True:
        last = delta <= delta_min * DELTA_ROUNDING
        _continuation(xh, zb, u, delta, delta_min if last else delta, warm_dual, params,
                      normals, b, muc, ma, work, out_u, out_jw, out_info)
        warm_dual = True                        # the stage left its dual directions
        iters += out_info[3]
        for k in range(6):
            u[k] = out_u[k]
        polished = _polish(xh, zb, u, out_info[6:8], params[P_DELTA_POLISH], params, normals,
                           b, muc, ma, work[1], ut, out_jw, out_info)
        if not polished and last:
            polished = _polish(xh, zb, u, out_info[6:8], out_info[5], params, normals, b,
                               muc, ma, work[1], ut, out_jw, out_info)
        if polished:
            for k in range(6):
                out_u[k] = ut[k]
            iters += out_info[3]
            break
        if last:
            break
        delta = max(delta * params[P_DELTA_FACTOR], delta_min)
    out_info[3] = iters


@njit(**_JIT)
def _shortfall(info, params):
    """How far a result is from certified by its own bracket, for choosing between two:
    the relative width |H − ν| / H of [1/H, 1/ν] when the equilibrium residual |Zᵀ∇| is
    at the rounding level that certifies 1/ν (``P_KERNEL_RESID_TOL``), plus 1 when it is
    not (the caller must then bound the residual, which widens the bracket); inf when
    there is no bracket."""
    if not (info[0] > 0 and info[1] > 0):
        return math.inf
    gap = abs(info[0] - info[1]) / info[0]
    return gap if info[2] <= params[P_KERNEL_RESID_TOL] * info[1] else gap + 1.0


@njit(**_JIT)
def solve_one(xh, start, have_start, have_start_dual, params, normals, b, muc, ma, work,
              coarse_b, coarse_muc, coarse_ma, coarse_work, out_u, out_jw, out_info):
    """Minimise the dual for the unit wrench xh (6,), scaled coordinates.

    Starting points, in turn, until the active-set Newton (:func:`_polish`) converges
    from one:

    1. start (8,): a previous optimum (dual direction u, jaw weights d), when
       ``have_start`` and u gives a lower exact value than x̂;
    2. with a coarse model (coarse_b (12, n), coarse_muc (n,), jaw A's coarse_ma first;
       n = 0: none): the optimum of the dual on it, solved cold, when it gives a lower
       exact value than x̂ and than 1.;
    3. the smoothing continuation (:func:`_stages`) from the best of x̂ and these: from
       δ_warm at 1. (with ``have_start_dual`` the previous solve's element dual
       directions, left in work[0]), from δ₀ at 2. or at x̂. When the continuation from
       2. ends with a bracket wider than the tolerance or a residual above the rounding
       level (:func:`_shortfall`), it runs once more from x̂, and the better stands.

    work, coarse_work: buffers from :func:`workspace` for the two models. Writes out_u
    (6,), out_jw (2, 6) = wⱼ∇hⱼ, out_info (9,) = [H(u), ν = ∇·x̂, |Zᵀ∇|, iterations,
    status, δ_final, w_A, w_B, Newton iterations on the coarse model]; the iterations
    count the continuations' steps and those of the active-set Newton that converged
    (not those of one that gave up). Returns True when a continuation ran on the full
    model (work[0] then holds its element dual directions).
    """
    zb = np.empty((6, 5))
    _complement_basis(xh, zb)
    u = np.empty(6)
    for k in range(6):
        u[k] = xh[k]
    best = _objective(u, 0.0, normals, b, muc, ma)
    ut = np.empty(6)
    d = np.ones(2)
    coarse_iter = 0.0
    out_info[8] = 0.0
    warm = False
    val = _start_value(xh, start, normals, b, muc, ma, ut) if have_start else math.inf
    if val < best:
        best = val
        for k in range(6):
            u[k] = ut[k]
        d[0], d[1] = start[6], start[7]
        warm = True
        if _polish(xh, zb, u, d, params[P_DELTA_POLISH], params, normals, b, muc, ma,
                   work[1], out_u, out_jw, out_info):
            return False
    warm_dual = warm and have_start_dual
    from_coarse = False
    if coarse_muc.shape[0] > 0:
        cu = np.empty(6)
        for k in range(6):
            cu[k] = xh[k]
        _stages(xh, zb, cu, False, False, params, normals, coarse_b, coarse_muc, coarse_ma,
                coarse_work, out_u, out_jw, out_info)
        coarse_iter = out_info[3]
        if out_info[0] > 0 and out_info[1] > 0 and \
                _start_value(xh, out_u, normals, b, muc, ma, ut) < best:
            for k in range(6):
                u[k] = ut[k]
            d[0], d[1] = out_info[6], out_info[7]
            if _polish(xh, zb, u, d, params[P_DELTA_POLISH], params, normals, b, muc, ma,
                       work[1], out_u, out_jw, out_info):
                out_info[8] = coarse_iter
                return False
            # if the active-set Newton fails from here, the continuation runs from δ₀
            # at this point: on the reference study faster than from δ_warm here or
            # from δ₀ at x̂ (docs/contact.md)
            warm = False
            warm_dual = False
            from_coarse = True
    _stages(xh, zb, u, warm, warm_dual, params, normals, b, muc, ma, work, out_u, out_jw,
            out_info)
    if from_coarse and _shortfall(out_info, params) > params[P_TOL]:
        kept_u, kept_jw, kept_info = out_u.copy(), out_jw.copy(), out_info.copy()
        for k in range(6):
            u[k] = xh[k]
        _stages(xh, zb, u, False, False, params, normals, b, muc, ma, work, out_u, out_jw,
                out_info)
        spent = kept_info[3] + out_info[3]
        if not _shortfall(out_info, params) < _shortfall(kept_info, params):
            out_u[:] = kept_u
            out_jw[:] = kept_jw
            out_info[:] = kept_info
        out_info[3] = spent
    out_info[8] = coarse_iter
    return True


@njit(**_JIT)
def workspace(m):
    """Buffers (2, 2, M) for solve_one: two sets of per-element dual directions."""
    return np.zeros((2, 2, m))


@njit(**_JIT)
def solve_batch(xs, warm, start, have_start, params, normals, b, muc, ma, coarse_b,
                coarse_muc, coarse_ma, out_u, out_jw, out_info):
    """solve_one for each unit wrench xs[k] (k, 6); a zero row is skipped (info[4] = −1).

    With ``warm`` each solve starts from the previous row's optimal dual direction (along
    a trajectory the wrenches change gradually), the first from ``start`` when
    ``have_start``; a row without a usable start starts from the coarse model's optimum
    (see :func:`solve_one`); out_* have a leading axis of len(xs).
    """
    work = workspace(muc.shape[0])
    coarse_work = workspace(coarse_muc.shape[0])
    prev = np.zeros(8)
    for k in range(8):
        prev[k] = start[k]
    have_prev = have_start
    have_prev_dual = False
    for r in range(xs.shape[0]):
        nx = _norm6(xs[r])
        if nx == 0:
            out_info[r, 4] = -1.0
            continue
        # work[0] holds element dual directions once a continuation ran on the full model
        # (a row the active-set Newton solves alone leaves it as it was)
        have_prev_dual |= solve_one(xs[r], prev, warm and have_prev, warm and have_prev_dual,
                                    params, normals, b, muc, ma, work, coarse_b, coarse_muc,
                                    coarse_ma, coarse_work, out_u[r], out_jw[r], out_info[r])
        ok = out_info[r, 1] > 0 and out_info[r, 0] > 0
        if ok:
            for k in range(6):
                prev[k] = out_u[r, k]
            prev[6] = out_info[r, 6]
            prev[7] = out_info[r, 7]
        have_prev = have_prev or ok


@njit(**_JIT)
def finish_batch(scale, xh, jw, info, length, resid_tol, f_low, f_up, resid, certified,
                 wrenches, jaw_forces):
    """Bounds and wrenches of solve_batch's rows in physical units (no per-row numpy).

    Per row k with norm scale[k] of the scaled wrench, H = info[k, 0] > 0 and ν = info[k, 1]
    > 0 (else f_low = f_up = inf): f_low = scale/H, f_up = scale/ν, the residual
    resid (6,) = Σⱼ wⱼ∇hⱼ − νx̂, certified = |Zᵀ∇|/ν ≤ resid_tol (the residual at rounding
    level; the caller may bound a larger one), jaw_forces = scale/ν · wⱼ and each jaw's
    wrench at that scale with the residual shared in proportion to the weights, torques
    back from [F, T/ℓ] to N·m (×``length``).
    """
    for r in range(info.shape[0]):
        ev, nu = info[r, 0], info[r, 1]
        if not (ev > 0 and nu > 0):
            f_low[r] = math.inf
            f_up[r] = math.inf
            certified[r] = False
            continue
        f_low[r] = scale[r] / ev
        f_up[r] = scale[r] / nu
        certified[r] = info[r, 2] / nu <= resid_tol
        wsum = max(info[r, 6] + info[r, 7], 1e-300)
        at = scale[r] / nu
        for k in range(6):
            resid[r, k] = jw[r, 0, k] + jw[r, 1, k] - nu * xh[r, k]
        for j in range(2):
            jaw_forces[r, j] = at * info[r, 6 + j]
            share = info[r, 6 + j] / wsum
            for k in range(6):
                v = (jw[r, j, k] - share * resid[r, k]) * at
                wrenches[r, j, k] = v * length if k >= 3 else v


@njit(**_JIT)
def unit_rows(xs, length, unit, norms):
    """Each wrench xs[k] (physical [F, T]) in scaled coordinates [F, T/ℓ] (ℓ = ``length``)
    as its norm norms[k] and unit direction unit[k] (a zero row stays zero)."""
    for r in range(xs.shape[0]):
        acc = 0.0
        for k in range(6):
            v = xs[r, k] / length if k >= 3 else xs[r, k]
            unit[r, k] = v
            acc += v * v
        nrm = math.sqrt(acc)
        norms[r] = nrm
        if nrm > 0:
            for k in range(6):
                unit[r, k] /= nrm
