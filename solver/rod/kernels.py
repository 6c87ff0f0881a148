"""Compiled (numba) element kernels; numpy reference implementations live in
:mod:`energy`, which falls back to them when numba is not installed.

:func:`element_hessians` is :func:`energy.element_hessians_numpy` element by element
(same formulas, see there), without the dozens of batched temporaries the numpy version
allocates: at 100 elements it is ~10x faster, which matters because the path follower
assembles the Hessian at every Newton iteration.
"""

from __future__ import annotations

import numpy as np

from solver.jit import cache_enabled

try:
    import numba
except ImportError:   # pragma: no cover - numba is optional
    numba = None


def _delta_scalar(th: float) -> float:
    """``gamma'(th)/th`` with ``gamma = beta'(th)/th`` (as :func:`energy._delta`)."""
    th2 = th * th
    if th < 0.5:
        return 1.0 / 3780.0 + th2 * (1.0 / 50400.0 + th2 * (1.0 / 997920.0
                                                             + th2 * (691.0 / 16345929600.0)))
    half = 0.5 * th
    cot = np.cos(half) / np.sin(half)
    return (32.0 - 6.0 * th * cot - 6.0 * th2 / (1.0 - np.cos(th))
            - th2 * th * cot / np.sin(half) ** 2) / (4.0 * th2 ** 3)


def _hessians(a, phi, u, sig, d, jli, th2, bt, dbt, g_phi, axial, bend, h, out):
    """Element Hessians (n, 9, 9) into ``out``; arguments as in
    :func:`energy.element_hessians_numpy` (``uu`` is rebuilt from ``u``)."""
    n = phi.shape[0]
    hy = np.empty((6, 6))
    jac = np.empty((6, 9))
    m = np.empty((9, 6))
    f2 = np.empty((3, 3))
    sg = np.empty((3, 3))
    og = np.empty((3, 3))
    ss = np.empty((3, 3))
    os_ = np.empty((3, 3))
    gh = np.empty((3, 3))
    dj = np.empty((3, 6))
    full = np.empty((9, 9))
    for e in range(n):
        p0, p1, p2 = phi[e, 0], phi[e, 1], phi[e, 2]
        t2 = th2[e]
        b = bt[e]
        db = dbt[e]
        dl = _delta_scalar(np.sqrt(t2))
        su = sig[e, 0] * u[e, 0] + sig[e, 1] * u[e, 1] + sig[e, 2] * u[e, 2]
        sp = sig[e, 0] * p0 + sig[e, 1] * p1 + sig[e, 2] * p2
        pu = p0 * u[e, 0] + p1 * u[e, 1] + p2 * u[e, 2]
        q = sp * pu - t2 * su
        for i in range(3):
            wv_i = sig[e, i] * pu + u[e, i] * sp - 2.0 * su * phi[e, i]
            for j in range(3):
                wv_j = sig[e, j] * pu + u[e, j] * sp - 2.0 * su * phi[e, j]
                v = (dl * q * phi[e, i] * phi[e, j]
                     + db * (phi[e, i] * wv_j + wv_i * phi[e, j])
                     + b * (sig[e, i] * u[e, j] + u[e, i] * sig[e, j]))
                if i == j:
                    v += db * q - 2.0 * b * su
                f2[i, j] = v
        # d(J_l^{-1}(+-phi) v)/dphi = S +- O for v = sig (ss, os_) and v = g_phi (sg, og)
        for which in range(2):
            if which == 0:
                v0, v1, v2 = sig[e, 0], sig[e, 1], sig[e, 2]
                s_, o_ = ss, os_
            else:
                v0, v1, v2 = g_phi[e, 0], g_phi[e, 1], g_phi[e, 2]
                s_, o_ = sg, og
            pv = p0 * v0 + p1 * v1 + p2 * v2
            vv = (v0, v1, v2)
            pp = (p0, p1, p2)
            for i in range(3):
                p2v_i = pp[i] * pv - t2 * vv[i]
                for j in range(3):
                    o = db * p2v_i * pp[j] + b * (pp[i] * vv[j] - 2.0 * vv[i] * pp[j])
                    if i == j:
                        o += b * pv
                    o_[i, j] = o
            s_[0, 0] = 0.0
            s_[1, 1] = 0.0
            s_[2, 2] = 0.0
            s_[0, 1] = -0.5 * v2
            s_[1, 0] = 0.5 * v2
            s_[0, 2] = 0.5 * v1
            s_[2, 0] = -0.5 * v1
            s_[1, 2] = -0.5 * v0
            s_[2, 1] = 0.5 * v0
        for i in range(3):
            for j in range(3):
                dj[i, j] = d[e, i, j]
                dj[i, 3 + j] = jli[e, i, j]
        for i in range(6):
            for j in range(6):
                acc = 0.0
                for k in range(3):
                    acc += dj[k, i] * axial[k] * dj[k, j]
                hy[i, j] = h * acc
        for i in range(3):
            for j in range(3):
                hy[i, j] += h * f2[i, j]
                dso = h * (ss[i, j] - os_[i, j])
                hy[3 + i, j] -= dso
                hy[j, 3 + i] -= dso
            hy[i, i] += bend[i] / h
        # J: phi rows [-Jli, Jri, 0], u rows [hat(u), 0, A^T/h]
        u0, u1, u2 = u[e, 0], u[e, 1], u[e, 2]
        for i in range(3):
            for j in range(3):
                jac[i, j] = -jli[e, i, j]
                jac[i, 3 + j] = jli[e, j, i]
                jac[i, 6 + j] = 0.0
                jac[3 + i, 3 + j] = 0.0
                jac[3 + i, 6 + j] = a[e, j, i] / h
        jac[3, 0] = 0.0
        jac[4, 1] = 0.0
        jac[5, 2] = 0.0
        jac[3, 1] = -u2
        jac[4, 0] = u2
        jac[3, 2] = u1
        jac[5, 0] = -u1
        jac[4, 2] = -u0
        jac[5, 1] = u0
        # J's zero blocks (phi rows: no chord column; u rows: no w_b column) are skipped:
        # their products are exact zeros, the sums are the same
        for i in range(9):
            k0 = 3 if i >= 6 else 0
            k1 = 3 if 3 <= i < 6 else 6
            for j in range(6):
                acc = 0.0
                for k in range(k0, k1):
                    acc += jac[k, i] * hy[k, j]
                m[i, j] = acc
        # g_u = h J_l^{-T} sig, gh = hat(g_u)
        g0 = h * (jli[e, 0, 0] * sig[e, 0] + jli[e, 1, 0] * sig[e, 1] + jli[e, 2, 0] * sig[e, 2])
        g1 = h * (jli[e, 0, 1] * sig[e, 0] + jli[e, 1, 1] * sig[e, 1] + jli[e, 2, 1] * sig[e, 2])
        g2 = h * (jli[e, 0, 2] * sig[e, 0] + jli[e, 1, 2] * sig[e, 1] + jli[e, 2, 2] * sig[e, 2])
        gh[0, 0] = 0.0
        gh[1, 1] = 0.0
        gh[2, 2] = 0.0
        gh[0, 1] = -g2
        gh[1, 0] = g2
        gh[0, 2] = g1
        gh[2, 0] = -g1
        gh[1, 2] = -g0
        gh[2, 1] = g0
        for i in range(3):
            for j in range(3):
                m[i, j] += sg[i, j] - og[i, j]
                m[i, 3 + j] += gh[i, j]
                m[3 + i, j] += sg[i, j] + og[i, j]
        for i in range(9):
            for j in range(9):
                k0 = 3 if j >= 6 else 0
                k1 = 3 if 3 <= j < 6 else 6
                acc = 0.0
                for k in range(k0, k1):
                    acc += m[i, k] * jac[k, j]
                full[i, j] = acc
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    acc += a[e, i, k] * gh[k, j]
                full[6 + i, j] -= acc / h
        for i in range(9):
            for j in range(9):
                out[e, i, j] = 0.5 * (full[i, j] + full[j, i])
    return out


def _chords(r, h, axial, climit, p, chord0, s, phi, pp, pp2, cosines):
    """Per element ``e`` with ``q = R_e^T R_{e+1}``: ``phi = log q`` (as
    :func:`geometry.log_jl_parts`), ``hat(phi)``, ``hat(phi)^2``, ``P = R_e J_l(phi)``,
    ``chord0 = h P e3``, ``S = P diag(h / axial) P^T`` and ``cos`` of the rotation angle
    (for the geometry check). Returns flags: 1 if some angle is within ~25 deg of pi (then
    the caller uses the numpy path, which resolves the axis there), 2 if some cosine is
    not finite or below ``climit`` (the geometry check fails)."""
    n = r.shape[0] - 1
    q = np.empty((3, 3))
    jl = np.empty((3, 3))
    # the compliances h / axial[k] once (the same quotients as in the loop, ~10 % faster)
    ha = np.empty(3)
    for k in range(3):
        ha[k] = h / axial[k]
    flags = 0
    for e in range(n):
        for i in range(3):
            for j in range(3):
                q[i, j] = r[e, 0, i] * r[e + 1, 0, j] + r[e, 1, i] * r[e + 1, 1, j] \
                    + r[e, 2, i] * r[e + 1, 2, j]
        s0 = 0.5 * (q[2, 1] - q[1, 2])
        s1 = 0.5 * (q[0, 2] - q[2, 0])
        s2 = 0.5 * (q[1, 0] - q[0, 1])
        sn = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        c = 0.5 * (q[0, 0] + q[1, 1] + q[2, 2] - 1.0)
        cosines[e] = c
        if not (np.isfinite(c) and c >= climit):
            flags |= 2
        c = min(max(c, -1.0), 1.0)
        if c < -0.9:
            flags |= 1
        th = np.arctan2(sn, c)
        if th < 1e-4:
            fac = 1.0 + th * th / 6.0
        else:
            fac = th / (sn if sn > 1e-300 else 1.0)
        f0, f1, f2 = fac * s0, fac * s1, fac * s2
        phi[e, 0] = f0
        phi[e, 1] = f1
        phi[e, 2] = f2
        th2 = th * th
        if th < 0.1:
            b = 0.5 - th2 * (1.0 / 24.0 - th2 * (1.0 / 720.0 - th2 * (1.0 / 40320.0)))
            cc = 1.0 / 6.0 - th2 * (1.0 / 120.0 - th2 * (1.0 / 5040.0 - th2 * (1.0 / 362880.0)))
        else:
            b = (1.0 - c) / th2
            cc = (th - sn) / (th2 * th)
        pp[e, 0, 0] = 0.0
        pp[e, 1, 1] = 0.0
        pp[e, 2, 2] = 0.0
        pp[e, 0, 1] = -f2
        pp[e, 1, 0] = f2
        pp[e, 0, 2] = f1
        pp[e, 2, 0] = -f1
        pp[e, 1, 2] = -f0
        pp[e, 2, 1] = f0
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    acc += pp[e, i, k] * pp[e, k, j]
                pp2[e, i, j] = acc
                jl[i, j] = b * pp[e, i, j] + cc * acc
            jl[i, i] += 1.0
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    acc += r[e, i, k] * jl[k, j]
                p[e, i, j] = acc
            chord0[e, i] = h * p[e, i, 2]
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    acc += p[e, i, k] * ha[k] * p[e, j, k]
                s[e, i, j] = acc
    return flags


def _beta_scalar(th: float) -> tuple:
    """``(beta, beta'(th)/th)`` as :func:`geometry.beta`."""
    th2 = th * th
    if th < 0.1:
        b = 1.0 / 12.0 + th2 * (1.0 / 720.0 + th2 * (1.0 / 30240.0 + th2 * (1.0 / 1209600.0)))
        db = 1.0 / 360.0 + th2 * (1.0 / 7560.0 + th2 * (1.0 / 201600.0
                                                         + th2 * (1.0 / 5987520.0)))
        return b, db
    half = 0.5 * th
    cot = np.cos(half) / np.sin(half)
    b = 1.0 / th2 - cot / (2.0 * th)
    db = (-2.0 / (th2 * th) + (th / np.sin(half) ** 2 + 2.0 * cot) / (4.0 * th2)) / th
    return b, db


def _terms(a, dx, phi, pp, pp2, sig, h, axial, bend, energy, g_wa, g_wb, g_dx, jli, u, d,
           g_phi, th2, bt, dbt, uu):
    """:func:`energy.element_terms` (given ``phi``, its hat and square, and ``sig``)
    element by element into the output arrays."""
    n = phi.shape[0]
    for e in range(n):
        p0, p1, p2 = phi[e, 0], phi[e, 1], phi[e, 2]
        t2 = p0 * p0 + p1 * p1 + p2 * p2
        b, db = _beta_scalar(np.sqrt(t2))
        th2[e] = t2
        bt[e] = b
        dbt[e] = db
        for i in range(3):
            for j in range(3):
                jli[e, i, j] = -0.5 * pp[e, i, j] + b * pp2[e, i, j]
            jli[e, i, i] += 1.0
        for i in range(3):
            u[e, i] = (a[e, 0, i] * dx[e, 0] + a[e, 1, i] * dx[e, 1] + a[e, 2, i] * dx[e, 2]) / h
        u0, u1, u2 = u[e, 0], u[e, 1], u[e, 2]
        pu = p0 * u0 + p1 * u1 + p2 * u2
        pv = (p0, p1, p2)
        uv = (u0, u1, u2)
        e_str = 0.0
        e_bend = 0.0
        for i in range(3):
            p2u_i = pv[i] * pu - t2 * uv[i]
            gam = uv[i] - 0.5 * (pp[e, i, 0] * u0 + pp[e, i, 1] * u1 + pp[e, i, 2] * u2) \
                + b * p2u_i
            if i == 2:
                gam -= 1.0
            e_str += gam * sig[e, i]
            e_bend += pv[i] * bend[i] * pv[i] / h
        energy[e] = 0.5 * h * e_str + 0.5 * e_bend
        uu[e, 0, 0] = 0.0
        uu[e, 1, 1] = 0.0
        uu[e, 2, 2] = 0.0
        uu[e, 0, 1] = -u2
        uu[e, 1, 0] = u2
        uu[e, 0, 2] = u1
        uu[e, 2, 0] = -u1
        uu[e, 1, 2] = -u0
        uu[e, 2, 1] = u0
        for i in range(3):
            p2u_i = pv[i] * pu - t2 * uv[i]
            for j in range(3):
                v = 0.5 * uu[e, i, j] + db * p2u_i * pv[j] + b * (pv[i] * uv[j]
                                                                  - 2.0 * uv[i] * pv[j])
                if i == j:
                    v += b * pu
                d[e, i, j] = v
        for j in range(3):
            g_phi[e, j] = h * (d[e, 0, j] * sig[e, 0] + d[e, 1, j] * sig[e, 1]
                               + d[e, 2, j] * sig[e, 2]) + bend[j] * pv[j] / h
        # jg = J_l^{-T} g_phi, js = J_l^{-T} sig (rows of [g_phi, sig] @ jli)
        jg0 = g_phi[e, 0] * jli[e, 0, 0] + g_phi[e, 1] * jli[e, 1, 0] + g_phi[e, 2] * jli[e, 2, 0]
        jg1 = g_phi[e, 0] * jli[e, 0, 1] + g_phi[e, 1] * jli[e, 1, 1] + g_phi[e, 2] * jli[e, 2, 1]
        jg2 = g_phi[e, 0] * jli[e, 0, 2] + g_phi[e, 1] * jli[e, 1, 2] + g_phi[e, 2] * jli[e, 2, 2]
        js0 = sig[e, 0] * jli[e, 0, 0] + sig[e, 1] * jli[e, 1, 0] + sig[e, 2] * jli[e, 2, 0]
        js1 = sig[e, 0] * jli[e, 0, 1] + sig[e, 1] * jli[e, 1, 1] + sig[e, 2] * jli[e, 2, 1]
        js2 = sig[e, 0] * jli[e, 0, 2] + sig[e, 1] * jli[e, 1, 2] + sig[e, 2] * jli[e, 2, 2]
        # g_wa = -jg - h u x js
        g_wa[e, 0] = -jg0 - h * (u1 * js2 - u2 * js1)
        g_wa[e, 1] = -jg1 - h * (u2 * js0 - u0 * js2)
        g_wa[e, 2] = -jg2 - h * (u0 * js1 - u1 * js0)
        for i in range(3):
            g_wb[e, i] = jli[e, i, 0] * g_phi[e, 0] + jli[e, i, 1] * g_phi[e, 1] \
                + jli[e, i, 2] * g_phi[e, 2]
            g_dx[e, i] = a[e, i, 0] * js0 + a[e, i, 1] * js1 + a[e, i, 2] * js2
    return energy


def _rotate(r, lo, hi, dw, alpha, out):
    """``out[lo+i] = r[lo+i] expm(alpha dw[i])`` (Rodrigues, as :func:`geometry.expm`);
    the other frames copied."""
    # (element loops, not ``out[:] = r``: an array assignment makes numba compile its
    # shape-mismatch error message, seconds of compile time)
    for k in range(r.shape[0]):
        for p in range(3):
            for q in range(3):
                out[k, p, q] = r[k, p, q]
    ex = np.empty((3, 3))
    for i in range(hi - lo):
        _exp3(alpha * dw[i, 0], alpha * dw[i, 1], alpha * dw[i, 2], ex)
        k = lo + i
        for p in range(3):
            for q in range(3):
                out[k, p, q] = r[k, p, 0] * ex[0, q] + r[k, p, 1] * ex[1, q] \
                    + r[k, p, 2] * ex[2, q]
    return out


def _scale_band(band, dsc, out):
    """``out[k, j] = band[k, j] dsc[j] dsc[j + k]`` inside the matrix, ``band`` outside."""
    rows, m = band.shape
    for k in range(rows):
        inside = max(m - k, 0)
        src = band[k]
        dst = out[k]
        dk = dsc[k:]
        for j in range(inside):
            dst[j] = src[j] * dsc[j] * dk[j]
        for j in range(inside, m):
            dst[j] = src[j]
    return out


def _assemble(h9, perm, sign, ndof, out):
    """Lower band (12, ndof) of the global Hessian from the element Hessians (n, 9, 9), as
    :func:`energy.assemble_band` (``perm``/``sign``: its ``_P``/``_S``)."""
    out[:] = 0.0
    n = h9.shape[0]
    for e in range(n):
        he = h9[e]
        # entry (i, j), i >= j, goes to band row d = i - j, column 6 e + j; each entry of
        # ``out`` gets at most one term per element, so the loop order is free
        for d in range(12):
            row = out[d, 6 * e:]
            for j in range(12 - d):
                i = j + d
                row[j] += sign[i] * sign[j] * he[perm[i], perm[j]]
    return out


def _band_matvec(ab, v, y, lo, hi):
    """``y = H v`` for symmetric H in lower band storage (entries beyond it ignored), on
    the principal window ``lo:hi`` of H (rows and columns; the rest of ``y`` untouched)."""
    rows = ab.shape[0]
    m = hi - lo
    vw = v[lo:hi]
    up = np.zeros(m)
    for k in range(1, rows):          # in the order np.bincount adds them
        row = ab[k, lo:hi]
        upk = up[k:]
        for j in range(m - k):
            upk[j] += row[j] * vw[j]
    # row j: ab[0, j] v[j] + sum over k = 1.. of ab[k, j] v[j + k], in the order of k
    acc = np.empty(m)
    row = ab[0, lo:hi]
    for j in range(m):
        acc[j] = row[j] * vw[j]
    for k in range(1, rows):
        row = ab[k, lo:hi]
        vk = vw[k:]
        for j in range(m - k):
            acc[j] += row[j] * vk[j]
    yw = y[lo:hi]
    for j in range(m):
        yw[j] = acc[j] + up[j]
    return y


def _sparse_band_matvec(ab, v, y):
    """``y = H v`` (``y`` zeroed first) for a ``v`` whose nonzeros span a short range:
    only the window of rows and columns they reach is multiplied, as
    :func:`banded.sparse_band_matvec`."""
    rows, m = ab.shape
    y[:] = 0.0
    first = -1
    last = -1
    for j in range(m):
        if v[j] != 0.0:
            if first < 0:
                first = j
            last = j
    if first < 0:
        return y
    k = rows - 1
    lo = max(first - k, 0)
    hi = min(last + k + 1, m)
    if hi - lo > m // 2:
        lo, hi = 0, m
    return _band_matvec(ab, v, y, lo, hi)


def _pbtrf(ab):
    """Lower band Cholesky in place (the column order of LAPACK ``dpbtf2``: scale the
    column below the pivot by its reciprocal, then the rank-one update of the trailing
    window). Returns 0, ``j + 1`` if the ``j``-th leading minor is not positive definite
    (LAPACK's ``info``), or -1 if an entry is not finite."""
    rows, m = ab.shape
    for k in range(rows):
        for j in range(m):
            if not np.isfinite(ab[k, j]):
                return -1
    if rows == 12 and m % 6 == 0 and m > 0:
        return _pbtrf_nodes(ab)
    kd = rows - 1
    for j in range(m):
        ajj = ab[0, j]
        if not ajj > 0.0:
            return j + 1
        ajj = np.sqrt(ajj)
        ab[0, j] = ajj
        kn = min(kd, m - j - 1)
        rec = 1.0 / ajj
        for i in range(1, kn + 1):
            ab[i, j] *= rec
        for jj in range(kn):
            temp = -ab[1 + jj, j]
            # indices from 0 (no negative-index wraparound test in the inner loop)
            for ii in range(kn - jj):
                ab[ii, j + 1 + jj] += ab[1 + jj + ii, j] * temp
    return 0


def _pbtrf_nodes(ab):
    """:func:`_pbtrf` for the Hessian of a rod (12 band rows, 6 dofs per node, a node
    couples with its neighbours only: block tridiagonal): the same operations in the same
    order on each entry, node block by node block with fixed 6 x 6 loops, skipping the
    products with the structural zeros (node i with node i + 2), which only add zeros.
    Works on a transposed panel ``pt[c, r]`` (rows r 0-5: the diagonal block, 6-11: the
    block below it; contiguous in r) and the partially updated next diagonal block
    ``nt``."""
    m = ab.shape[1]
    nb = m // 6
    pt = np.empty((6, 12))     # pt[c, r] = panel[r, c]
    nt = np.empty((6, 6))      # nt[c, r] = nxt[r, c]
    for c in range(6):
        for r in range(c, 6):
            nt[c, r] = ab[r - c, c]
    for i in range(nb):
        base = 6 * i
        last = i == nb - 1
        nrow = 6 if last else 12
        for c in range(6):
            for r in range(c, 6):
                pt[c, r] = nt[c, r]
        if not last:
            for c in range(6):
                for a in range(6):
                    pt[c, 6 + a] = ab[6 + a - c, base + c]
                for r in range(c, 6):
                    nt[c, r] = ab[r - c, base + 6 + c]
        for c in range(6):
            pc = pt[c]
            ajj = pc[c]
            if not ajj > 0.0:
                return base + c + 1
            ajj = np.sqrt(ajj)
            pc[c] = ajj
            rec = 1.0 / ajj
            for r in range(c + 1, nrow):
                pc[r] *= rec
            for cc in range(c + 1, 6):
                temp = -pc[cc]
                pcc = pt[cc]
                for r in range(cc, nrow):
                    pcc[r] += pc[r] * temp
            if not last:
                pb = pc[6:]
                for aa in range(6):
                    temp = -pb[aa]
                    na = nt[aa]
                    for a in range(aa, 6):
                        na[a] += pb[a] * temp
        for c in range(6):
            for r in range(c, 6):
                ab[r - c, base + c] = pt[c, r]
            if not last:
                for a in range(6):
                    ab[6 + a - c, base + c] = pt[c, 6 + a]
    return 0


def _pbtrs_nodes(cb, b):
    """:func:`_pbtrs` (one right-hand side, no scaling) for a factor of
    :func:`_pbtrf_nodes`: the same operations in the same order, skipping the structural
    zeros."""
    m = cb.shape[1]
    nb = m // 6
    for i in range(nb):
        base = 6 * i
        nrow = 6 if i == nb - 1 else 12
        bw = b[base:]
        for c in range(6):
            col = cb[:, base + c]
            temp = bw[c] / col[0]
            bw[c] = temp
            # entries below the diagonal: rows c+1.. of the column (band row r - c)
            bc = bw[c + 1:]
            for r in range(nrow - c - 1):
                bc[r] -= temp * col[r + 1]
    for i in range(nb - 1, -1, -1):
        base = 6 * i
        nrow = 6 if i == nb - 1 else 12
        bw = b[base:]
        for c in range(5, -1, -1):
            col = cb[:, base + c]
            temp = bw[c]
            bc = bw[c + 1:]
            for r in range(nrow - c - 1):
                temp -= col[r + 1] * bc[r]
            bw[c] = temp / col[0]
    return b


def _pbtrs(cb, b, pre, post):
    """Solve ``L L^T x = b`` in place for each column of ``b`` (m, k), ``cb`` the lower
    band factor of :func:`_pbtrf` (forward then backward band substitution, as LAPACK
    ``dpbtrs``); ``b`` is first multiplied by ``pre`` and the solution by ``post`` (the
    Jacobi scaling of :class:`banded.ScaledHessian`; length 0: none)."""
    rows, m = cb.shape
    kd = rows - 1
    nodes = rows == 12 and m % 6 == 0 and m > 0
    for c in range(b.shape[1]):
        if pre.shape[0] > 0:
            for j in range(m):
                b[j, c] *= pre[j]
        if nodes:
            col = np.empty(m)
            for j in range(m):
                col[j] = b[j, c]
            _pbtrs_nodes(cb, col)
            for j in range(m):
                b[j, c] = col[j] * post[j] if post.shape[0] > 0 else col[j]
            continue
        for j in range(m):
            temp = b[j, c] / cb[0, j]
            b[j, c] = temp
            for i in range(1, min(kd, m - 1 - j) + 1):
                b[j + i, c] -= temp * cb[i, j]
        for j in range(m - 1, -1, -1):
            temp = b[j, c]
            for i in range(1, min(kd, m - 1 - j) + 1):
                temp -= cb[i, j] * b[j + i, c]
            b[j, c] = temp / cb[0, j]
        if post.shape[0] > 0:
            for j in range(m):
                b[j, c] *= post[j]
    return b


def _solve3(a, b):
    """``a x = b`` for a 3x3 ``a`` (Gaussian elimination with partial pivoting, as LAPACK
    ``dgesv``); ``a`` and ``b`` are overwritten, ``b`` holds the solution."""
    for k in range(3):
        piv = k
        big = abs(a[k, k])
        for i in range(k + 1, 3):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                piv = i
        if piv != k:
            for j in range(3):
                tmp = a[k, j]
                a[k, j] = a[piv, j]
                a[piv, j] = tmp
            tmp = b[k]
            b[k] = b[piv]
            b[piv] = tmp
        rec = 1.0 / a[k, k]
        for i in range(k + 1, 3):
            f = a[i, k] * rec
            a[i, k] = f
            for j in range(k + 1, 3):
                a[i, j] -= f * a[k, j]
            b[i] -= f * b[k]
    for k in range(2, -1, -1):
        acc = b[k]
        for j in range(k + 1, 3):
            acc -= a[k, j] * b[j]
        b[k] = acc / a[k, k]
    return b


def _positions(p, chord0, s, cum, p_a, p_b, t0, close, x, t, sig):
    """Positions ``x`` (n+1, 3), sectional forces ``t`` (n, 3) and stress resultants
    ``sig = P^T t`` (n, 3) for fixed frames, as :func:`energy.eliminate_from_chords`
    (``close``: ``t_0`` from the closure on clamp B at ``p_b``, which ``x[-1]`` is set to)
    or :func:`energy.positions_from_chords` (``t_0`` given; also a free end B, whose
    ``t_0`` is the load sum). Returns ``t_0``."""
    n = p.shape[0]
    t0 = t0.copy()
    if close:
        smat = np.zeros((3, 3))
        rhs = np.empty(3)
        for i in range(3):
            c_sum = 0.0
            m_sum = 0.0
            for e in range(n):
                c_sum += chord0[e, i]
                m_sum += s[e, i, 0] * cum[e, 0] + s[e, i, 1] * cum[e, 1] + s[e, i, 2] * cum[e, 2]
            rhs[i] = ((p_b[i] - p_a[i]) - c_sum) + m_sum
            for j in range(3):
                for e in range(n):
                    smat[i, j] += s[e, i, j]
        t0 = _solve3(smat, rhs)
    acc0, acc1, acc2 = 0.0, 0.0, 0.0
    x[0, 0], x[0, 1], x[0, 2] = p_a[0], p_a[1], p_a[2]
    for e in range(n):
        t[e, 0] = t0[0] - cum[e, 0]
        t[e, 1] = t0[1] - cum[e, 1]
        t[e, 2] = t0[2] - cum[e, 2]
        acc0 += chord0[e, 0] + (s[e, 0, 0] * t[e, 0] + s[e, 0, 1] * t[e, 1]
                                + s[e, 0, 2] * t[e, 2])
        acc1 += chord0[e, 1] + (s[e, 1, 0] * t[e, 0] + s[e, 1, 1] * t[e, 1]
                                + s[e, 1, 2] * t[e, 2])
        acc2 += chord0[e, 2] + (s[e, 2, 0] * t[e, 0] + s[e, 2, 1] * t[e, 1]
                                + s[e, 2, 2] * t[e, 2])
        x[e + 1, 0] = acc0 + p_a[0]
        x[e + 1, 1] = acc1 + p_a[1]
        x[e + 1, 2] = acc2 + p_a[2]
        for i in range(3):
            sig[e, i] = p[e, 0, i] * t[e, 0] + p[e, 1, i] * t[e, 1] + p[e, 2, i] * t[e, 2]
    if close:
        x[n, 0], x[n, 1], x[n, 2] = p_b[0], p_b[1], p_b[2]
    return t0


def _reduced_energy(s, phi, t, x, loads, bend, h):
    """``sum 1/2 t.S t + 1/2 phi.K phi / h - sum f.x`` (J), as :func:`energy.reduced_energy`."""
    n = s.shape[0]
    stretch = 0.0
    bending = 0.0
    for e in range(n):
        for i in range(3):
            stretch += t[e, i] * (s[e, i, 0] * t[e, 0] + s[e, i, 1] * t[e, 1]
                                  + s[e, i, 2] * t[e, 2])
            bending += phi[e, i] * phi[e, i] * bend[i]
    work = 0.0
    for k in range(x.shape[0]):
        work += loads[k, 0] * x[k, 0] + loads[k, 1] * x[k, 1] + loads[k, 2] * x[k, 2]
    return 0.5 * stretch + 0.5 * bending / h - work


def _gradient(g_wa, g_wb, g_dx, loads, g_x, g_w):
    """Nodal gradient from the element blocks, as :func:`energy.gradient`:
    ``g_x = -f - g_dx[e] (node e) + g_dx[e-1] (node e)``, ``g_w = g_wa[e] + g_wb[e-1]``."""
    n = g_wa.shape[0]
    for k in range(n + 1):
        for i in range(3):
            gx = -loads[k, i]
            gw = 0.0
            if k < n:
                gx -= g_dx[k, i]
                gw = g_wa[k, i]
            if k > 0:
                gx += g_dx[k - 1, i]
                gw += g_wb[k - 1, i]
            g_x[k, i] = gx
            g_w[k, i] = gw
    return g_x


def _log3(r, out):
    """``out = log(r)`` of one rotation matrix, as :func:`geometry._log_parts` (the axis
    from the symmetric part near pi)."""
    s0 = 0.5 * (r[2, 1] - r[1, 2])
    s1 = 0.5 * (r[0, 2] - r[2, 0])
    s2 = 0.5 * (r[1, 0] - r[0, 1])
    sn = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    c = min(max(0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0), -1.0), 1.0)
    th = np.arctan2(sn, c)
    if th < 1e-4:
        fac = 1.0 + th * th / 6.0
    else:
        fac = th / (sn if sn > 1e-300 else 1.0)
    out[0], out[1], out[2] = fac * s0, fac * s1, fac * s2
    if c < -0.9:
        k = 0
        for i in range(1, 3):
            if r[i, i] - c > r[k, k] - c:
                k = i
        col = np.empty(3)
        for i in range(3):
            col[i] = 0.5 * (r[i, k] + r[k, i]) - (c if i == k else 0.0)
        nrm = np.sqrt(col[0] * col[0] + col[1] * col[1] + col[2] * col[2])
        sgn = -1.0 if (col[0] * s0 + col[1] * s1 + col[2] * s2) / nrm < 0.0 else 1.0
        for i in range(3):
            out[i] = sgn * th * col[i] / nrm
    return out


def _exp3(v0, v1, v2, out):
    """``out = exp(hat(v))`` of one rotation vector (Rodrigues, as :func:`geometry.expm`)."""
    th = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    if th < 1e-4:
        a = 1.0 - th * th / 6.0
        b = 0.5 - th * th / 24.0
    else:
        a = np.sin(th) / th
        b = (1.0 - np.cos(th)) / (th * th)
    out[0, 0] = 1.0 - b * (v1 * v1 + v2 * v2)
    out[1, 1] = 1.0 - b * (v0 * v0 + v2 * v2)
    out[2, 2] = 1.0 - b * (v0 * v0 + v1 * v1)
    out[0, 1] = -a * v2 + b * v0 * v1
    out[1, 0] = a * v2 + b * v0 * v1
    out[0, 2] = a * v1 + b * v0 * v2
    out[2, 0] = -a * v1 + b * v0 * v2
    out[1, 2] = -a * v0 + b * v1 * v2
    out[2, 1] = a * v0 + b * v1 * v2
    return out


def _element_gradient(a, x, phi, pp, pp2, sig, h, axial, bend, loads, dx, energy, g_wa,
                      g_wb, g_dx, jli, u, d, g_phi, th2, bt, dbt, uu, g_x, g_w):
    """:func:`_terms` on the chords ``dx = x[e+1] - x[e]`` of the positions ``x``, then
    the nodal gradient (:func:`_gradient`): :func:`energy.gradient` in one call."""
    for e in range(dx.shape[0]):
        for i in range(3):
            dx[e, i] = x[e + 1, i] - x[e, i]
    _terms(a, dx, phi, pp, pp2, sig, h, axial, bend, energy, g_wa, g_wb, g_dx, jli, u, d,
           g_phi, th2, bt, dbt, uu)
    _gradient(g_wa, g_wb, g_dx, loads, g_x, g_w)
    return energy


def _jacobi(band, dsc, out):
    """Jacobi scaling of a lower band: ``dsc = |diag|^-1/2`` (1 where the diagonal is 0)
    and the scaled band into ``out`` (:func:`_scale_band`)."""
    m = band.shape[1]
    for j in range(m):
        d = abs(band[0, j])
        dsc[j] = 1.0 / np.sqrt(d if d > 0.0 else 1.0)
    return _scale_band(band, dsc, out)


def _sub_band(full, lo, out):
    """``out`` = the band of the principal submatrix on dofs ``lo:lo + out.shape[1]`` of
    the band ``full`` (padding beyond it zeroed), as :func:`banded.sub_band`."""
    rows, m = out.shape
    for k in range(rows):
        src = full[k, lo:]
        dst = out[k]
        for j in range(max(m - k, 0)):
            dst[j] = src[j]
        for j in range(max(m - k, 0), m):
            dst[j] = 0.0
    return out


def _hessian_system(a, phi, u, sig, d, jli, th2, bt, dbt, g_phi, axial, bend, h, perm,
                    sign, lo, h9, full, band, dsc, scaled, cb):
    """One Newton iteration's Hessian work in one call: element Hessians ``h9``
    (:func:`_hessians`), the full band ``full`` (:func:`_assemble`), the band of the free
    dofs from ``lo`` (:func:`_sub_band`), its Jacobi scaling (:func:`_jacobi`) and the
    Cholesky factor ``cb`` of the scaled band (:func:`_pbtrf`). Returns the factor's
    ``info`` (0: positive definite)."""
    _hessians(a, phi, u, sig, d, jli, th2, bt, dbt, g_phi, axial, bend, h, h9)
    _assemble(h9, perm, sign, full.shape[1], full)
    _sub_band(full, lo, band)
    _jacobi(band, dsc, scaled)
    for k in range(cb.shape[0]):      # (not ``cb[:, :] = scaled``: see _rotate)
        for j in range(cb.shape[1]):
            cb[k, j] = scaled[k, j]
    return _pbtrf(cb)


def _linear_step(full, cb, dsc, g_all, zc, lo, hi, dz, y):
    """:func:`problem.linear_step` given the factor ``cb`` of the Jacobi-scaled free-dof
    band (scaling ``dsc``): ``rhs = g + H zc`` (:func:`_sparse_band_matvec`; ``zc`` of
    length 0: none), ``dz = zc`` with ``dz[lo:hi] -= H_ff^-1 rhs_f``; returns the
    increment of the end-B reaction, rows -6..-4 of ``H dz``. ``y``: scratch (len(g))."""
    m = g_all.shape[0]
    rhs = np.empty(hi - lo)
    gf = g_all[lo:hi]
    if zc.shape[0] > 0:
        _sparse_band_matvec(full, zc, y)
        yf = y[lo:hi]
        for j in range(hi - lo):
            rhs[j] = -(gf[j] + yf[j])
        for j in range(m):
            dz[j] = zc[j]
    else:
        for j in range(hi - lo):
            rhs[j] = -gf[j]
        for j in range(m):
            dz[j] = 0.0
    _pbtrs(cb, rhs.reshape(hi - lo, 1), dsc, dsc)
    df_ = dz[lo:hi]
    for j in range(hi - lo):
        df_[j] += rhs[j]
    # rows -6..-4 of H dz only involve the last 6 + (band - 1) dofs
    w = m - 6 - (full.shape[0] - 1)
    _band_matvec(full, dz, y, w, m)
    df = np.empty(3)
    for i in range(3):
        df[i] = y[m - 6 + i]
    return df


def _energy_chords(r, h, axial, bend, climit, cum, loads, p_a, p_b, t0, close, p, chord0,
                   s, phi, pp, pp2, cosines, x, t, sig):
    """:func:`_chords`, then (geometry valid, no angle near pi) the positions of the exact
    elimination (:func:`_positions`; ``close``: on clamp B, else ``t0`` is the load sum of
    a free end) and their reduced energy (:func:`_reduced_energy`): the exact reduced
    energy at the frames ``r`` in one call. Returns (flags of :func:`_chords`, energy;
    NaN unless the flags are 0)."""
    flags = _chords(r, h, axial, climit, p, chord0, s, phi, pp, pp2, cosines)
    if flags != 0:
        return flags, np.nan
    _positions(p, chord0, s, cum, p_a, p_b, t0, close, x, t, sig)
    return flags, _reduced_energy(s, phi, t, x, loads, bend, h)


def _step_frames(full, cb, dsc, g_all, zc, lo, hi, r, node_lo, node_hi, max_step, dz, y,
                 r_try):
    """The linear Newton step (:func:`_linear_step`) and the frames it leads to:
    ``r_try = r expm(scale dw)`` (:func:`_rotate`) with the rotation increments ``dw`` of
    the free nodes ``node_lo:node_hi`` and ``scale = min(1, max_step / max |dw|)`` (1 where
    that max is 0 or NaN). Returns (df, scale)."""
    df = _linear_step(full, cb, dsc, g_all, zc, lo, hi, dz, y)
    # a C-contiguous copy: _max_abs and _rotate are then compiled for one layout only
    dw = np.ascontiguousarray(dz.reshape(-1, 6)[node_lo:node_hi, 3:])
    big = _max_abs(dw)
    scale = 1.0
    if big > 0.0:
        q = max_step / big
        if q < 1.0:
            scale = q
    _rotate(r, node_lo, node_hi, dw, scale, r_try)
    return df, scale


def _trial(full, cb, dsc, g_all, zc, lo, hi, r, node_lo, node_hi, max_step, h, axial, bend,
           climit, cum, loads, p_a, p_b, t0, close, dz, y, r_try, p, chord0, s, phi, pp, pp2,
           cosines, x, t, sig):
    """The undamped Newton step and its trial frames in one call, as
    :meth:`newton._Newton._undamped`: the step (:func:`_linear_step`), its length
    ``scale = min(1, max_step / max |dw|)`` over the rotation increments ``dw`` of the free
    nodes ``node_lo:node_hi`` (1 where that max is 0 or NaN), the frames
    ``r_try = r expm(scale dw)`` (:func:`_rotate`) and their exact reduced energy
    (:func:`_energy_chords`). Returns (df, scale, flags, energy)."""
    df, scale = _step_frames(full, cb, dsc, g_all, zc, lo, hi, r, node_lo, node_hi,
                             max_step, dz, y, r_try)
    flags, energy = _energy_chords(r_try, h, axial, bend, climit, cum, loads, p_a, p_b, t0,
                                   close, p, chord0, s, phi, pp, pp2, cosines, x, t, sig)
    return df, scale, flags, energy


def _corrected_energy(r_try, r_corr, limit, correct, cb, dsc, full, t_ref, lo, node_lo,
                      node_hi, h, axial, bend, climit, cum, loads, p_a, p_b, t0, close, ch,
                      xts, zc, y):
    """:meth:`steps.Corrector.energy` of the trial frames ``r_try`` (``correct``: with the
    closure correction, :func:`problem.closure_correction`, into ``r_corr``; ``cb``: the
    factor of the scaled Hessian at the step's shift, 0 columns: not positive definite):
    the exact reduced energy (:func:`_energy_chords`), and if it is above ``limit`` that
    of the corrected frames if lower. Returns ``(flags, energy, corrected?)``; flags 1
    (an element rotation near pi: the numpy energy) means that the caller must take the
    Python path, inf energy an invalid geometry."""
    flags, e = _energy_chords(r_try, h, axial, bend, climit, cum, loads, p_a, p_b, t0,
                              close, *ch, *xts)
    if flags & 2:
        return 0, np.inf, False
    if flags != 0:
        return flags, e, False
    e = e + 0.0   # (+ the tip body's energy, 0: none)
    if e <= limit or not correct or cb.shape[1] == 0:
        return 0, e, False
    # positions summed from clamp A at the iterate's force, the gap closed linearly
    _positions(ch[0], ch[1], ch[2], cum, p_a, p_a, t_ref, False, *xts)
    n = xts[0].shape[0] - 1
    m = zc.shape[0]
    for i in range(3):
        zc[m - 6 + i] = p_b[i] - xts[0][n, i]
    _sparse_band_matvec(full, zc, y)
    rhs = np.empty((cb.shape[1], 1))
    for j in range(cb.shape[1]):
        rhs[j, 0] = -y[lo + j]
    _pbtrs(cb, rhs, dsc, dsc)
    dw = np.empty((node_hi - node_lo, 3))
    for k in range(node_hi - node_lo):
        for i in range(3):
            dw[k, i] = rhs[6 * k + 3 + i, 0]
    _rotate(r_try, node_lo, node_hi, dw, 1.0, r_corr)
    flags, e2 = _energy_chords(r_corr, h, axial, bend, climit, cum, loads, p_a, p_b, t0,
                               close, *ch, *xts)
    if flags & 2:
        return 0, e, False
    if flags != 0:
        return flags, e, False
    e2 = e2 + 0.0
    return (0, e2, True) if e2 < e else (0, e, False)


def _copy_frames(src, dst):
    """``dst[...] = src`` for (n+1, 3, 3) frames (element loops, see :func:`_rotate`)."""
    for k in range(src.shape[0]):
        for p in range(3):
            for q in range(3):
                dst[k, p, q] = src[k, p, q]


def _escape_scan(r, node_lo, node_hi, modes, amplitudes, max_rotation, energy, tie, base,
                 correct, full, cb_scan, cb_step, dsc, t_ref, lo, h, axial, bend, climit,
                 cum, loads, p_a, p_b, t0, close, best_r):
    """The trial energies of :func:`steps.escape_step` in one call, the same operations
    in the same order as its Python scan (:func:`steps._mode_scan`,
    :func:`steps._newton_trials`), so the same numbers: for each of the oriented modes
    ``modes[0]``, ``modes[1]`` ((k, 3) rotation increments of the free nodes
    ``node_lo:node_hi``) and each of ``amplitudes`` halvings of ``max_rotation`` (rad) the
    frames ``r expm(+-alpha mode)``, then (``base``: the shifted Newton step's rotation
    increments, 0 rows: none) ``r expm(capped(base + gamma v))`` for gamma = 0, the best
    signed amplitude and its half, with ``v`` the best mode (``modes[2]`` if none
    lowered the energy). Each trial energy is :func:`_corrected_energy` against the best
    energy so far (``correct``, ``full``, ``t_ref``, ``dsc`` and the factors ``cb_scan`` /
    ``cb_step`` of the scan's and the Newton step's shift: the closure correction).
    The lowest energy below ``energy`` goes into ``best_r`` (else ``r``).

    Returns ``(flags, best energy, best signed amplitude, index of the mode that gave it
    (-1: none))``; flags 1: a trial needs the Python path (an element rotation near pi),
    nothing else is valid then."""
    n = r.shape[0] - 1
    ch = _chord_buffers(n)
    xts = (np.empty((n + 1, 3)), np.empty((n, 3)), np.empty((n, 3)))
    zc = np.zeros(full.shape[1])
    y = np.empty(full.shape[1])
    trial = (np.empty_like(r), np.empty_like(r), np.empty_like(r), np.empty_like(r))
    _copy_frames(r, best_r)
    best_e = energy
    best_alpha = 0.0
    winner = -1
    for which in range(2):
        mode = modes[which]
        alpha = max_rotation
        for _ in range(amplitudes):
            _rotate(r, node_lo, node_hi, mode, alpha, trial[0])
            flags, e_p, c_p = _corrected_energy(
                trial[0], trial[1], best_e, correct, cb_scan, dsc, full, t_ref, lo, node_lo,
                node_hi, h, axial, bend, climit, cum, loads, p_a, p_b, t0, close, ch, xts, zc,
                y)
            if flags != 0:
                return flags, best_e, best_alpha, winner
            _rotate(r, node_lo, node_hi, mode, -alpha, trial[2])
            flags, e_m, c_m = _corrected_energy(
                trial[2], trial[3], best_e, correct, cb_scan, dsc, full, t_ref, lo, node_lo,
                node_hi, h, axial, bend, climit, cum, loads, p_a, p_b, t0, close, ch, xts, zc,
                y)
            if flags != 0:
                return flags, best_e, best_alpha, winner
            # +mode wins ties (round-off between mirror images): the symmetry rule
            minus = e_m < e_p - tie
            e_try = e_m if minus else e_p
            if e_try < best_e:
                best_e = e_try
                pick = (3 if c_m else 2) if minus else (1 if c_p else 0)
                _copy_frames(trial[pick], best_r)
                best_alpha = -alpha if minus else alpha
                winner = which
            alpha *= 0.5
    if base.shape[0] == 0:
        return 0, best_e, best_alpha, winner
    v = modes[2] if winner < 0 else modes[winner]
    dw = np.empty_like(base)
    gammas = (0.0, best_alpha, 0.5 * best_alpha)
    for g in range(3):
        gamma = gammas[g]
        # distinct values only, in this order (dict.fromkeys of the Python scan)
        if (g >= 1 and gamma == gammas[0]) or (g == 2 and gamma == gammas[1]):
            continue
        for k in range(base.shape[0]):
            for i in range(3):
                dw[k, i] = base[k, i] + gamma * v[k, i]
        big = _max_abs(dw)
        if big > max_rotation:   # (capped: no node rotates by more than max_rotation)
            q = max_rotation / big
            for k in range(base.shape[0]):
                for i in range(3):
                    dw[k, i] = dw[k, i] * q
        _rotate(r, node_lo, node_hi, dw, 1.0, trial[0])
        flags, e_try, c_try = _corrected_energy(
            trial[0], trial[1], best_e, correct, cb_step, dsc, full, t_ref, lo, node_lo,
            node_hi, h, axial, bend, climit, cum, loads, p_a, p_b, t0, close, ch, xts, zc, y)
        if flags != 0:
            return flags, best_e, best_alpha, winner
        if e_try < best_e:
            best_e = e_try
            _copy_frames(trial[1] if c_try else trial[0], best_r)
    return 0, best_e, best_alpha, winner


def _close(p, q, rtol):
    """``max |p - q| <= rtol max(1, max |q|)`` for flat arrays (False if a difference is
    NaN), as :func:`problem.same_pose`."""
    qmax = 0.0
    for i in range(q.shape[0]):
        qmax = max(qmax, abs(q[i]))   # (a NaN in q makes its difference NaN: False below)
    limit = rtol * (qmax if qmax > 1.0 else 1.0)
    for i in range(p.shape[0]):
        if not abs(p[i] - q[i]) <= limit:
            return False
    return True


def _node_curvature(phi, h, out):
    """|bending curvature| at the nodes (N+1,): ``|phi_e[:2]| / h`` per element, averaged
    onto the interior nodes, as :func:`path.curvature_at_nodes`."""
    n = phi.shape[0]
    kap = np.empty(n)
    for e in range(n):
        kap[e] = np.sqrt(phi[e, 0] * phi[e, 0] + phi[e, 1] * phi[e, 1]) / h
    out[0] = kap[0]
    out[n] = kap[n - 1]
    for i in range(1, n):
        out[i] = 0.5 * (kap[i - 1] + kap[i])
    return out


def _evaluate(a, p, chord0, s, cum, phi, pp, pp2, p_a, p_b, t0, close, h, axial, bend,
              loads, x, t, sig, dx, energy, g_wa, g_wb, g_dx, jli, u, d, g_phi, th2, bt, dbt,
              uu, g_x, g_w):
    """The state at given chord data in one call: positions, forces and stress
    resultants (:func:`_positions`), then element terms and nodal gradient
    (:func:`_element_gradient`), as :meth:`problem.Problem.evaluate`."""
    _positions(p, chord0, s, cum, p_a, p_b, t0, close, x, t, sig)
    _element_gradient(a, x, phi, pp, pp2, sig, h, axial, bend, loads, dx, energy, g_wa,
                      g_wb, g_dx, jli, u, d, g_phi, th2, bt, dbt, uu, g_x, g_w)
    return energy


def _max_abs(a):
    """``max |a|`` of a 2-D array (NaN if an entry is NaN, as numpy's ``abs().max()``)."""
    m = 0.0
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            v = abs(a[i, j])
            if v != v:
                return v
            if v > m:
                m = v
    return m


#: the energy's round-off unit, relative to |E| + scale · L: below ROUNDOFF · (|E| + scale L)
#: an energy change is not told from rounding (the Newton and damped steps' acceptance)
ROUNDOFF = 1e-13
#: why :func:`_undamped_newton` stopped: converged at the top of the Newton loop (the
#: residual within the tolerance at a positive definite Hessian, gap closed), ...
FAST_CONVERGED = 0
#: ... at the top of an iteration that the Python loop (:class:`newton._Newton`) must take
#: (a rejected or indefinite undamped step, a non-finite residual or Hessian, an element
#: rotation near pi, the iteration budget), ...
FAST_HANDOVER = 1
#: ... or before the first evaluation (the start frames need the Python path)
FAST_NOT_STARTED = 2


def _chord_buffers(n):
    """Output arrays of :func:`_chords` for ``n`` elements."""
    return (np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3)),
            np.empty((n, 3, 3)), np.empty((n, 3, 3)), np.empty(n))


def _state_buffers(n):
    """Output arrays of :func:`_evaluate` for ``n`` elements: ``(x, t, sig, dx, energy,
    g_wa, g_wb, g_dx, jli, u, d, g_phi, th2, bt, dbt, uu, g_x, g_w)``."""
    return (np.empty((n + 1, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
            np.empty(n), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
            np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3)),
            np.empty(n), np.empty(n), np.empty(n), np.empty((n, 3, 3)), np.empty((n + 1, 3)),
            np.empty((n + 1, 3)))


def _hessian_buffers(n, m):
    """Output arrays of :func:`_hessian_system`: ``(h9, full, band, dsc, scaled, cb)``
    for ``n`` elements and ``m`` free dofs."""
    return (np.empty((n, 9, 9)), np.empty((12, 6 * (n + 1))), np.empty((12, m)), np.empty(m),
            np.empty((12, m)), np.empty((12, m)))


def _undamped_newton(r, t0, start_mixed, mixed, free, lo, hi, node_lo, node_hi, h, axial,
                     bend, climit, cum, loads, load_sum, p_a, p_b, perm, sign, rtol, scale,
                     length, max_iterations, max_step, slack, at, escape, step):
    """The start and the undamped iterations of :meth:`newton._Newton.run` in one call,
    for a problem without tip body, rotation family or condensed stability test: the
    same operations in the same order (the same kernels), so the iterates are bit for bit
    those of the Python loop. Stops at the top of the loop, where the Python loop takes
    over with the returned state, when converged (:data:`FAST_CONVERGED`) or when the
    next iteration needs it (:data:`FAST_HANDOVER`: it repeats that iteration and takes
    the globalised path), or before the start (:data:`FAST_NOT_STARTED`).

    ``r``: start frames (ends fixed; overwritten), ``t0``: start force of the mixed state
    (``start_mixed``), ``mixed``: undamped steps update the force (clamped end B and
    ``SolverOptions.mixed``), ``free``: free end B (then ``p_b`` = ``p_a``; ``load_sum``:
    its sectional force, the loads on nodes 1..N), ``lo:hi`` the free dofs,
    ``node_lo:node_hi`` the free nodes, ``scale``: the moment scale of
    :class:`problem.Problem`, ``slack``: :data:`newton.ROUNDOFF_SLACK`.

    ``at``: empty arrays, or the element terms ``(phi, u, sig, d, jli, th2, bt, dbt,
    g_phi)`` of an iterate at the frames ``r``: then only the Hessian system there
    (:func:`_hessian_system`; ``code`` = its ``info``, :func:`hessian_system`). One
    compiled function for both: numba compiles the machine code of a function's callees
    again into each compiled function that calls them (the element Hessians: ~9 s).

    ``escape``: :data:`_NO_ESCAPE`, or the data of an escape step's trial energies at the
    frames ``r`` (``(modes, base, full band, factor at the scan's shift, factor at the
    Newton step's shift, dsc, t_ref, energy, tie, amplitudes, correct)``, see
    :func:`_escape_scan`, whose step cap is ``max_step``): then only that scan, returning
    ``(flags, mode index, -1, best energy, best signed amplitude, False, False, best
    frames, ...)`` (:func:`escape_scan`). In this function rather than one of its own:
    each compiled entry point is a cache load of its own (with all its callees' code, here
    ~65 ms) in every fresh process.

    ``step``: :data:`_NO_STEP`, or ``(full band, factor, dsc, g_all, zc, dz, df, r_try,
    energy?)``: then only the linear Newton step from the frames ``r`` and its trial
    frames (:func:`_step_frames` into ``dz``, ``df``, ``r_try``; ``zc`` of length 0:
    none) and, if ``energy?``, their exact reduced energy (:func:`_energy_chords`, as
    :func:`_trial`), returning ``(flags, 0, -1, energy, scale, False, False, r_try, chord
    data, ...)`` (:func:`step_frames`, :func:`trial_step`: the tangent predictor's and the
    Python loop's steps, here for the same reason).

    Returns ``(code, iterations, pd_here (-1: unknown, 0, 1), energy (J), roundoff (J),
    has_gap, has_hessian, frames, chord data, state, Hessian)``: chord data and state as
    the buffers of :func:`_chord_buffers`, :func:`_state_buffers` at the frames, the last
    Hessian as :func:`_hessian_buffers` (valid if ``has_hessian``)."""
    modes, base, full, cb_scan, cb_step, dsc, t_ref, energy0, tie, amplitudes, correct = \
        escape
    if modes.shape[0] > 0:
        best_r = np.empty_like(r)
        flags, best_e, best_alpha, winner = _escape_scan(
            r, node_lo, node_hi, modes, amplitudes, max_step, energy0, tie, base, correct,
            full, cb_scan, cb_step, dsc, t_ref, lo, h, axial, bend, climit, cum, loads, p_a,
            p_b, load_sum if free else np.zeros(3), not free, best_r)
        none = min(r.shape[0], 0)
        return (flags, winner, -1, best_e, best_alpha, False, False, best_r,
                _chord_buffers(none), _state_buffers(none), _hessian_buffers(none, none))
    full_s, cb_s, dsc_s, g_s, zc_s, dz_s, df_s, r_try_s, energy_too = step
    if g_s.shape[0] > 0:
        none = min(r.shape[0], 0)
        df, step_scale = _step_frames(full_s, cb_s, dsc_s, g_s, zc_s, lo, hi, r, node_lo,
                                      node_hi, max_step, dz_s, np.empty(g_s.shape[0]),
                                      r_try_s)
        for i in range(3):
            df_s[i] = df[i]
        ne = r.shape[0] - 1 if energy_too else none
        ch = _chord_buffers(ne)
        flags = 0
        e_step = np.nan
        if energy_too:
            flags, e_step = _energy_chords(
                r_try_s, h, axial, bend, climit, cum, loads, p_a, p_b,
                load_sum if free else np.zeros(3), not free, *ch, np.empty((ne + 1, 3)),
                np.empty((ne, 3)), np.empty((ne, 3)))
        return (flags, 0, -1, e_step, step_scale, False, False, r_try_s, ch,
                _state_buffers(none), _hessian_buffers(none, none))
    if at[0].shape[0] > 0:
        m = at[0].shape[0]
        hs = _hessian_buffers(m, hi - lo)
        info = _hessian_system(r, at[0], at[1], at[2], at[3], at[4], at[5], at[6], at[7],
                               at[8], axial, bend, h, perm, sign, lo, hs[0], hs[1], hs[2],
                               hs[3], hs[4], hs[5])
        none = min(m, 0)   # (not the literal 0: a second specialisation of the buffers)
        return (info, 0, -1, np.nan, 0.0, False, info == 0, r, _chord_buffers(none),
                _state_buffers(none), hs)
    n = r.shape[0] - 1
    ndof = 6 * (n + 1)
    ch, ch_try = _chord_buffers(n), _chord_buffers(n)
    st, st_new = _state_buffers(n), _state_buffers(n)
    # one set of Hessian buffers: an iteration that stops after building its Hessian is
    # repeated by the Python loop, which builds it again before anything reads it
    # (``has_hess`` False)
    hs = _hessian_buffers(n, hi - lo)
    xts = (np.empty((n + 1, 3)), np.empty((n, 3)), np.empty((n, 3)))
    dz, y, g_all, zc = np.empty(ndof), np.empty(ndof), np.empty(ndof), np.zeros(ndof)
    no_zc = np.empty(0)
    r_try = np.empty_like(r)
    zero3 = np.zeros(3)
    t_try = np.empty(3)
    t0_energy = load_sum if free else zero3   # the exact elimination (energies, closure)
    # True wherever it is used (a gap to close means a clamped end B); a variable, not the
    # literal: numba compiles a callee once more for each literal argument
    closing = not free
    iterations = 0
    pd_here = -1
    energy = np.nan
    roundoff = 0.0
    has_gap = False
    has_hess = False
    code = FAST_NOT_STARTED
    if _chords(r, h, axial, climit, *ch) == 0:
        code = FAST_HANDOVER
        has_gap = start_mixed and not free
        t_eval, close = (load_sum, False) if free else ((t0, False) if has_gap
                                                        else (zero3, True))
        _evaluate(r, ch[0], ch[1], ch[2], cum, ch[3], ch[4], ch[5], p_a, p_b, t_eval, close,
                  h, axial, bend, loads, *st)
        x, t = st[0], st[1]
        if has_gap:
            _positions(ch[0], ch[1], ch[2], cum, p_a, p_b, zero3, closing, *xts)
            x, t = xts[0], xts[1]
        energy = _reduced_energy(ch[2], ch[3], t, x, loads, bend, h) + 0.0
        if np.isfinite(energy):
            roundoff = ROUNDOFF * (abs(energy) + scale * length)
    while code == FAST_HANDOVER:
        x, t, sig = st[0], st[1], st[2]
        g_x, g_w = st[16], st[17]
        res = _max_abs(g_w[node_lo:node_hi])
        tol = rtol * (scale + _max_abs(t) * length)
        if not np.isfinite(res):
            break
        if res <= tol and pd_here == 1:
            if not has_gap:
                code = FAST_CONVERGED
                break
            # close the gap exactly, then re-check
            _evaluate(r, ch[0], ch[1], ch[2], cum, ch[3], ch[4], ch[5], p_a, p_b, zero3,
                      closing, h, axial, bend, loads, *st_new)
            st, st_new = st_new, st
            has_gap = False
            continue
        if iterations >= max_iterations:
            break
        # (from here until the iteration is taken, the buffers hold no Hessian the Python
        # loop may use: if it takes over, it repeats this iteration and builds it again)
        has_hess = False
        info = _hessian_system(r, ch[3], st[9], sig, st[10], st[8], st[12], st[13], st[14],
                               st[11], axial, bend, h, perm, sign, lo, hs[0], hs[1], hs[2],
                               hs[3], hs[4], hs[5])
        if info != 0:
            break   # not positive definite (or not finite): the Python loop's case
        if res <= tol and not has_gap:
            has_hess = True
            iterations += 1
            pd_here = 1
            continue
        for k in range(n + 1):
            for i in range(3):
                g_all[6 * k + i] = g_x[k, i]
                g_all[6 * k + 3 + i] = g_w[k, i]
        zc_step = no_zc
        if has_gap:
            for i in range(3):
                zc[ndof - 6 + i] = p_b[i] - x[n, i]
            zc_step = zc
        df, step, flags, e_try = _trial(
            hs[1], hs[5], hs[3], g_all, zc_step, lo, hi, r, node_lo, node_hi, max_step, h,
            axial, bend, climit, cum, loads, p_a, p_b, t0_energy, not free, dz, y, r_try,
            *ch_try, *xts)
        if flags != 0:
            break   # invalid geometry (rejected) or an angle near pi (numpy energy)
        e_try = e_try + 0.0
        near = step == 1.0 and e_try <= energy + slack * roundoff
        if not (e_try <= energy + roundoff or near):
            break
        gap_new = mixed and not free
        t_eval, close = load_sum, False
        if gap_new:
            for i in range(3):
                t_try[i] = t[0, i] + step * df[i]
            t_eval = t_try
        elif not free:
            t_eval, close = zero3, True
        _evaluate(r_try, ch_try[0], ch_try[1], ch_try[2], cum, ch_try[3], ch_try[4],
                  ch_try[5], p_a, p_b, t_eval, close, h, axial, bend, loads, *st_new)
        if not e_try <= energy + roundoff:
            res_new = _max_abs(st_new[17][node_lo:node_hi])
            if not res_new <= 0.5 * res:
                break
        has_hess = True
        iterations += 1
        r, r_try = r_try, r
        ch, ch_try = ch_try, ch
        st, st_new = st_new, st
        energy = e_try
        has_gap = gap_new
        pd_here = 1 if step == 1.0 else 0
    return (code, iterations, pd_here, energy, roundoff, has_gap, has_hess, r, ch, st, hs)


if numba is not None:
    # nogil: the study solves one cable's grasp forces in a second thread beside the next
    # cable's rod (solver.study._solve_cables); holding the GIL in these kernels (most of
    # a rod's time) kept that thread waiting
    _jit = numba.njit(cache=cache_enabled(__file__), error_model="numpy", nogil=True)
    _assemble = _jit(_assemble)
    _band_matvec = _jit(_band_matvec)
    _sparse_band_matvec = _jit(_sparse_band_matvec)
    _delta_scalar = _jit(_delta_scalar)
    _hessians = _jit(_hessians)
    _chords = _jit(_chords)
    _beta_scalar = _jit(_beta_scalar)
    _terms = _jit(_terms)
    _rotate = _jit(_rotate)
    _scale_band = _jit(_scale_band)
    _jacobi = _jit(_jacobi)
    _sub_band = _jit(_sub_band)
    # inlined into its only caller, the compiled Newton loop (as a function of its own it
    # would be compiled with its callees once more: ~9 s)
    _hessian_system = numba.njit(cache=cache_enabled(__file__), error_model="numpy",
                                 nogil=True, inline="always")(_hessian_system)
    _linear_step = _jit(_linear_step)
    _pbtrf_nodes = _jit(_pbtrf_nodes)
    _pbtrs_nodes = _jit(_pbtrs_nodes)
    _pbtrf = _jit(_pbtrf)
    _pbtrs = _jit(_pbtrs)
    _solve3 = _jit(_solve3)
    _positions = _jit(_positions)
    _reduced_energy = _jit(_reduced_energy)
    _gradient = _jit(_gradient)
    _element_gradient = _jit(_element_gradient)
    _evaluate = _jit(_evaluate)
    _energy_chords = _jit(_energy_chords)
    _step_frames = _jit(_step_frames)
    _trial = _jit(_trial)
    _corrected_energy = _jit(_corrected_energy)
    _copy_frames = _jit(_copy_frames)
    _escape_scan = _jit(_escape_scan)
    _close = _jit(_close)
    _max_abs = _jit(_max_abs)
    _node_curvature = _jit(_node_curvature)
    _log3 = _jit(_log3)
    _exp3 = _jit(_exp3)
    _chord_buffers = _jit(_chord_buffers)
    _state_buffers = _jit(_state_buffers)
    _hessian_buffers = _jit(_hessian_buffers)
    _undamped_newton = _jit(_undamped_newton)

#: True when the compiled kernels are used
COMPILED = numba is not None


def element_hessians(a: np.ndarray, phi: np.ndarray, u: np.ndarray, sig: np.ndarray,
                     d: np.ndarray, jli: np.ndarray, th2: np.ndarray, bt: np.ndarray,
                     dbt: np.ndarray, g_phi: np.ndarray, axial: np.ndarray, bend: np.ndarray,
                     h: float) -> np.ndarray:
    """Exact element Hessians (n, 9, 9) in ``(w_a, w_b, dx)`` (see
    :func:`energy.element_hessians_numpy`)."""
    out = np.empty((phi.shape[0], 9, 9))
    return _hessians(np.ascontiguousarray(a), phi, u, sig, d, jli, th2, bt, dbt, g_phi,
                     axial, bend, float(h), out)


def chords(r: np.ndarray, h: float, axial: np.ndarray, climit: float = -1.0
           ) -> tuple[tuple | None, bool]:
    """``(P, chord0, S, phi, hat(phi), hat(phi)^2, cos angle)`` of the elements of the
    frames ``r`` (see :func:`_chords`), None where an angle is near pi; and whether some
    element's cosine is not finite or below ``climit`` (the geometry check)."""
    n = r.shape[0] - 1
    p = np.empty((n, 3, 3))
    chord0 = np.empty((n, 3))
    s = np.empty((n, 3, 3))
    phi = np.empty((n, 3))
    pp = np.empty((n, 3, 3))
    pp2 = np.empty((n, 3, 3))
    cosines = np.empty(n)
    flags = _chords(np.ascontiguousarray(r), float(h), axial, float(climit), p, chord0, s,
                    phi, pp, pp2, cosines)
    bad = bool(flags & 2)
    if flags & 1:
        return None, bad
    return (p, chord0, s, phi, pp, pp2, cosines), bad


def element_terms(a: np.ndarray, dx: np.ndarray, phi: np.ndarray, pp: np.ndarray,
                  pp2: np.ndarray, sig: np.ndarray, h: float, axial: np.ndarray,
                  bend: np.ndarray) -> tuple:
    """``(energy, g_wa, g_wb, g_dx, jli, u, d, g_phi, th2, bt, dbt, uu)`` of
    :func:`energy.element_terms` for known ``phi`` (with ``hat(phi)``, its square) and
    stress resultants ``sig``."""
    n = phi.shape[0]
    out = (np.empty(n), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
           np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3)),
           np.empty(n), np.empty(n), np.empty(n), np.empty((n, 3, 3)))
    _terms(np.ascontiguousarray(a), np.ascontiguousarray(dx), np.ascontiguousarray(phi),
           np.ascontiguousarray(pp), np.ascontiguousarray(pp2), np.ascontiguousarray(sig),
           float(h), axial, bend, *out)
    return out


def rotate(r: np.ndarray, free: slice, dw: np.ndarray, alpha: float) -> np.ndarray:
    """Frames ``r`` with ``r[free] @ expm(alpha * dw)`` (body increments, rad)."""
    lo, hi, _ = free.indices(r.shape[0])
    return _rotate(np.ascontiguousarray(r), lo, hi, np.ascontiguousarray(dw, dtype=float),
                   float(alpha), np.empty_like(r))


def scale_band(band: np.ndarray, dsc: np.ndarray) -> np.ndarray:
    """Symmetric Jacobi scaling of a lower band (padding kept)."""
    return _scale_band(np.ascontiguousarray(band), dsc, np.empty_like(band))


def jacobi(band: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(dsc, scaled band)`` of the Jacobi scaling of a lower band (see :func:`_jacobi`)."""
    band = np.ascontiguousarray(band)
    dsc = np.empty(band.shape[1])
    return dsc, _jacobi(band, dsc, np.empty_like(band))


def sub_band(full: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """The band of the principal submatrix on dofs ``lo:hi`` (see :func:`_sub_band`)."""
    return _sub_band(np.ascontiguousarray(full), int(lo), np.empty((full.shape[0], hi - lo)))


def assemble(h9: np.ndarray, perm: np.ndarray, sign: np.ndarray) -> np.ndarray:
    """Lower band (12, 6(n+1)) of the global Hessian (see :func:`_assemble`)."""
    ndof = 6 * (h9.shape[0] + 1)
    return _assemble(np.ascontiguousarray(h9), perm, sign, ndof, np.empty((12, ndof)))


def band_matvec(ab: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``H v`` for symmetric H in lower band storage (see :func:`_band_matvec`)."""
    return _band_matvec(np.ascontiguousarray(ab), np.ascontiguousarray(v, dtype=float),
                        np.empty(v.shape[0]), 0, v.shape[0])


def sparse_band_matvec(ab: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``H v`` for a ``v`` with a short range of nonzeros (see :func:`_sparse_band_matvec`)."""
    return _sparse_band_matvec(np.ascontiguousarray(ab), np.ascontiguousarray(v, dtype=float),
                               np.empty(v.shape[0]))


def pbtrf(band: np.ndarray, shift: float = 0.0) -> tuple[np.ndarray, int]:
    """Lower band Cholesky factor of ``band`` + ``shift`` I (a new array) and LAPACK's
    ``info`` (0: positive definite; -1: an entry is not finite), see :func:`_pbtrf`."""
    cb = np.array(band, dtype=float, order="C")
    cb[0] += shift
    return cb, int(_pbtrf(cb))


def pbtrs(cb: np.ndarray, rhs: np.ndarray, pre: np.ndarray | None = None,
          post: np.ndarray | None = None) -> np.ndarray:
    """``x = post * (L L^T)^-1 (pre * rhs)`` for the factor ``cb`` of :func:`pbtrf`;
    ``rhs`` (m,) or (m, k), not modified."""
    b = np.array(rhs, dtype=float, order="C")
    none = np.empty(0)
    _pbtrs(cb, b.reshape(b.shape[0], -1), none if pre is None else pre,
           none if post is None else post)
    return b


def positions(p: np.ndarray, chord0: np.ndarray, s: np.ndarray, cum: np.ndarray,
              p_a: np.ndarray, p_b: np.ndarray | None, t0: np.ndarray | None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(x, t, sig)`` for fixed frames (see :func:`_positions`): ``t0`` None closes on
    clamp B at ``p_b`` (exact elimination), else the given ``t_0`` (mixed state, or the
    load sum of a free end B)."""
    n = p.shape[0]
    x, t, sig = np.empty((n + 1, 3)), np.empty((n, 3)), np.empty((n, 3))
    close = t0 is None
    _positions(p, chord0, s, cum, np.asarray(p_a, dtype=float),
               np.asarray(p_a if p_b is None else p_b, dtype=float),
               np.zeros(3) if close else np.asarray(t0, dtype=float), close, x, t, sig)
    return x, t, sig


def reduced_energy(s: np.ndarray, phi: np.ndarray, t: np.ndarray, x: np.ndarray,
                   loads: np.ndarray, bend: np.ndarray, h: float) -> float:
    """See :func:`_reduced_energy`."""
    return float(_reduced_energy(s, phi, t, x, loads, bend, float(h)))


def log3(r: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) of one rotation matrix (see :func:`_log3`)."""
    return _log3(np.ascontiguousarray(r, dtype=float), np.empty(3))


def exp3(v: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of one rotation vector (see :func:`_exp3`)."""
    return _exp3(float(v[0]), float(v[1]), float(v[2]), np.empty((3, 3)))


def element_gradient(a: np.ndarray, x: np.ndarray, phi: np.ndarray, pp: np.ndarray,
                     pp2: np.ndarray, sig: np.ndarray, h: float, axial: np.ndarray,
                     bend: np.ndarray, loads: np.ndarray) -> tuple:
    """``(g_x, g_w, terms)`` with ``terms`` as returned by :func:`element_terms`, for the
    chords of the positions ``x`` (see :func:`_element_gradient`)."""
    n = phi.shape[0]
    terms = (np.empty(n), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
             np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3)),
             np.empty(n), np.empty(n), np.empty(n), np.empty((n, 3, 3)))
    g_x, g_w = np.empty((n + 1, 3)), np.empty((n + 1, 3))
    _element_gradient(np.ascontiguousarray(a), np.ascontiguousarray(x),
                      np.ascontiguousarray(phi), np.ascontiguousarray(pp),
                      np.ascontiguousarray(pp2), np.ascontiguousarray(sig), float(h), axial,
                      bend, np.ascontiguousarray(loads), np.empty((n, 3)), *terms, g_x, g_w)
    return g_x, g_w, terms


def hessian_system(a: np.ndarray, phi: np.ndarray, u: np.ndarray, sig: np.ndarray,
                   d: np.ndarray, jli: np.ndarray, th2: np.ndarray, bt: np.ndarray,
                   dbt: np.ndarray, g_phi: np.ndarray, axial: np.ndarray, bend: np.ndarray,
                   h: float, perm: np.ndarray, sign: np.ndarray, lo: int, hi: int) -> tuple:
    """``(h9, full band, free-dof band, dsc, scaled band, factor or None)`` of one Newton
    iteration (see :func:`_hessian_system`; factor None if the scaled band is not
    positive definite). ValueError if the Hessian is not finite."""
    none2, zero3 = np.empty((0, 3)), np.zeros(3)
    out = _undamped_newton(
        np.ascontiguousarray(a), zero3, False, False, False, int(lo), int(hi), 0, 0, float(h),
        axial, bend, 0.0, none2, none2, zero3, zero3, zero3, perm, sign, 0.0, 0.0, 0.0, 0,
        0.0, 0.0, (phi, u, sig, d, jli, th2, bt, dbt, g_phi), _NO_ESCAPE, _NO_STEP)
    info = out[0]
    h9, full, band, dsc, scaled, cb = out[10]
    if info < 0:
        raise ValueError("array must not contain infs or NaNs")
    return h9, full, band, dsc, scaled, cb if info == 0 else None


def linear_step(full: np.ndarray, cb: np.ndarray, dsc: np.ndarray, g_all: np.ndarray,
                zc: np.ndarray | None, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray]:
    """``(dz, df)`` of :func:`problem.linear_step` (see :func:`_linear_step`)."""
    m = g_all.shape[0]
    dz = np.empty(m)
    df = _linear_step(full, cb, dsc, np.ascontiguousarray(g_all, dtype=float),
                      np.empty(0) if zc is None else np.ascontiguousarray(zc, dtype=float),
                      int(lo), int(hi), dz, np.empty(m))
    return dz, df


def energy_chords(r: np.ndarray, h: float, axial: np.ndarray, bend: np.ndarray,
                  climit: float, cum: np.ndarray, loads: np.ndarray, p_a: np.ndarray,
                  p_b: np.ndarray | None) -> tuple[int, float, tuple, tuple]:
    """``(flags, energy, (P, chord0, S, phi, hat(phi), hat(phi)^2, cos angle), (x, t, sig))``
    of :func:`_energy_chords` (``p_b`` None: free end B)."""
    n = r.shape[0] - 1
    chords_ = (np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3)),
               np.empty((n, 3, 3)), np.empty((n, 3, 3)), np.empty(n))
    state = (np.empty((n + 1, 3)), np.empty((n, 3)), np.empty((n, 3)))
    close = p_b is not None
    p_a = np.asarray(p_a, dtype=float)
    flags, energy = _energy_chords(
        np.ascontiguousarray(r), float(h), axial, bend, float(climit), cum, loads, p_a,
        np.asarray(p_b, dtype=float) if close else p_a,
        np.zeros(3) if close else loads[1:].sum(axis=0), close, *chords_, *state)
    return int(flags), float(energy), chords_, state


def step_frames(full: np.ndarray, cb: np.ndarray, dsc: np.ndarray, g_all: np.ndarray,
                zc: np.ndarray | None, lo: int, hi: int, r: np.ndarray, free: slice,
                max_step: float) -> tuple:
    """``(dz, df, scale, r_try)`` of :func:`_step_frames`: the step of :func:`linear_step`
    (factor ``cb``), its length ``scale`` (rotation increments of the free nodes ``free``
    capped at ``max_step`` rad) and the frames it leads to (through
    :func:`_undamped_newton`)."""
    zero3, none2 = np.zeros(3), np.empty((0, 3))
    out = _step_call(full, cb, dsc, g_all, zc, lo, hi, r, free, max_step, 0.0, zero3, zero3,
                     0.0, none2, none2, zero3, zero3, False)
    return out[0], out[1], out[2], out[3]


def trial_step(full: np.ndarray, cb: np.ndarray, dsc: np.ndarray, g_all: np.ndarray,
               zc: np.ndarray | None, lo: int, hi: int, r: np.ndarray, free: slice,
               max_step: float, h: float, axial: np.ndarray, bend: np.ndarray, climit: float,
               cum: np.ndarray, loads: np.ndarray, p_a: np.ndarray, p_b: np.ndarray | None
               ) -> tuple:
    """``(dz, df, scale, r_try, flags, energy, chords)`` of :func:`_trial`: the step of
    :func:`linear_step` (factor ``cb``), its length ``scale`` (rotation increments capped at
    ``max_step`` rad), the trial frames and the ``(flags, energy, chords)`` of
    :func:`energy_chords` there (``free``: the free nodes; ``p_b`` None: free end B;
    through :func:`_undamped_newton`)."""
    return _step_call(full, cb, dsc, g_all, zc, lo, hi, r, free, max_step, h, axial, bend,
                      climit, cum, loads, p_a, p_b, True)


def _step_call(full, cb, dsc, g_all, zc, lo, hi, r, free, max_step, h, axial, bend, climit,
               cum, loads, p_a, p_b, energy_too):
    """:func:`step_frames` / :func:`trial_step` (``energy_too``) as one call of
    :func:`_undamped_newton` (its ``step``): ``(dz, df, scale, r_try, flags, energy,
    chords)``."""
    m = g_all.shape[0]
    r = np.ascontiguousarray(r)
    node_lo, node_hi, _ = free.indices(r.shape[0])
    dz, df, r_try = np.empty(m), np.empty(3), np.empty_like(r)
    step = (np.ascontiguousarray(full), np.ascontiguousarray(cb), np.ascontiguousarray(dsc),
            np.ascontiguousarray(g_all, dtype=float),
            np.empty(0) if zc is None else np.ascontiguousarray(zc, dtype=float), dz, df,
            r_try, bool(energy_too))
    is_free = p_b is None
    p_a = np.asarray(p_a, dtype=float)
    zero3 = np.zeros(3)
    loads = np.ascontiguousarray(loads)
    out = _undamped_newton(
        r, zero3, False, False, is_free, int(lo), int(hi), node_lo, node_hi, float(h), axial,
        bend, float(climit), cum, loads,
        loads[1:].sum(axis=0) if is_free and energy_too else zero3, p_a,
        p_a if is_free else np.asarray(p_b, dtype=float), *_NO_PERM, 0.0, 0.0, 0.0, 0,
        float(max_step), 0.0, _NO_TERMS, _NO_ESCAPE, step)
    return dz, df, float(out[4]), r_try, int(out[0]), float(out[3]), out[8]


def escape_scan(r: np.ndarray, free: slice, modes: np.ndarray, amplitudes: int,
                max_rotation: float, energy: float, tie: float, base: np.ndarray | None,
                correct: bool, full: np.ndarray, cb_scan: np.ndarray | None,
                cb_step: np.ndarray | None, dsc: np.ndarray, t_ref: np.ndarray, lo: int,
                h: float, axial: np.ndarray, bend: np.ndarray, climit: float,
                cum: np.ndarray, loads: np.ndarray, p_a: np.ndarray, p_b: np.ndarray | None
                ) -> tuple[int, float, float, int, np.ndarray]:
    """``(flags, best energy, best signed amplitude, mode index or -1, best frames)`` of
    :func:`_escape_scan` (through :func:`_undamped_newton`; ``free``: the free nodes;
    ``modes`` (3, k, 3); ``base`` None: no Newton step; ``cb_*`` None: that shift's Hessian
    is not positive definite; ``p_b`` None: free end B)."""
    r = np.ascontiguousarray(r)
    node_lo, node_hi, _ = free.indices(r.shape[0])
    no_factor = np.empty((full.shape[0], 0))
    is_free = p_b is None
    p_a = np.asarray(p_a, dtype=float)
    zero3 = np.zeros(3)
    escape = (np.ascontiguousarray(modes, dtype=float),
              np.empty((0, 3)) if base is None else np.ascontiguousarray(base, dtype=float),
              np.ascontiguousarray(full),
              no_factor if cb_scan is None else np.ascontiguousarray(cb_scan),
              no_factor if cb_step is None else np.ascontiguousarray(cb_step),
              np.ascontiguousarray(dsc), np.ascontiguousarray(t_ref, dtype=float),
              float(energy), float(tie), int(amplitudes), bool(correct))
    out = _undamped_newton(
        r, zero3, False, False, is_free, int(lo), int(lo) + dsc.shape[0], node_lo, node_hi,
        float(h), axial, bend, float(climit), cum, np.ascontiguousarray(loads),
        loads[1:].sum(axis=0) if is_free else zero3, p_a,
        p_a if is_free else np.asarray(p_b, dtype=float), *_NO_PERM, 0.0, 0.0, 0.0, 0,
        float(max_rotation), 0.0, _NO_TERMS, escape, _NO_STEP)
    flags, winner, _, best_e, best_alpha = out[:5]
    return int(flags), float(best_e), float(best_alpha), int(winner), out[7]


def close(p: np.ndarray, q: np.ndarray, rtol: float) -> bool:
    """See :func:`_close` (arrays of equal shape, any layout)."""
    return bool(_close(np.ascontiguousarray(p, dtype=float).reshape(-1),
                       np.ascontiguousarray(q, dtype=float).reshape(-1), float(rtol)))


def node_curvature(phi: np.ndarray, h: float) -> np.ndarray:
    """See :func:`_node_curvature`."""
    return _node_curvature(np.ascontiguousarray(phi), float(h), np.empty(phi.shape[0] + 1))


def evaluate(r: np.ndarray, ct: tuple, p_a: np.ndarray, p_b: np.ndarray | None,
             t0: np.ndarray | None, h: float, axial: np.ndarray, bend: np.ndarray,
             loads: np.ndarray) -> tuple:
    """``((x, t, sig), g_x, g_w, terms)`` at the chord data ``ct`` of
    :func:`energy.chord_terms` (see :func:`_evaluate`): ``t0`` None closes on clamp B at
    ``p_b`` (exact elimination), else the given ``t_0`` (mixed state, or the load sum of a
    free end B); ``terms`` as returned by :func:`element_terms`."""
    p, chord0, s, cum, phi, frame = ct
    n = phi.shape[0]
    state = (np.empty((n + 1, 3)), np.empty((n, 3)), np.empty((n, 3)))
    terms = (np.empty(n), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
             np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3)),
             np.empty(n), np.empty(n), np.empty(n), np.empty((n, 3, 3)))
    g_x, g_w = np.empty((n + 1, 3)), np.empty((n + 1, 3))
    close = t0 is None
    p_a = np.asarray(p_a, dtype=float)
    _evaluate(np.ascontiguousarray(r[:-1]), p, chord0, s, cum, phi, frame["pp"],
              frame["pp2"], p_a, p_a if p_b is None else np.asarray(p_b, dtype=float),
              np.zeros(3) if close else np.asarray(t0, dtype=float), close, float(h), axial,
              bend, np.ascontiguousarray(loads), *state, np.empty((n, 3)), *terms, g_x, g_w)
    return state, g_x, g_w, terms


def max_abs(a: np.ndarray) -> float:
    """``max |a|`` of a non-empty 2-D array (see :func:`_max_abs`)."""
    return float(_max_abs(a))


def undamped_newton(r: np.ndarray, t0: np.ndarray | None, mixed: bool, free: slice,
                    lo: int, hi: int, h: float, axial: np.ndarray, bend: np.ndarray,
                    climit: float, cum: np.ndarray, loads: np.ndarray, p_a: np.ndarray,
                    p_b: np.ndarray | None, perm: np.ndarray, sign: np.ndarray, rtol: float,
                    scale: float, length: float, max_iterations: int, max_step: float,
                    slack: float) -> tuple:
    """The start and undamped iterations of a Newton solve in one call (see
    :func:`_undamped_newton`, whose tuple it returns): start frames ``r`` (ends fixed;
    used as a buffer), start force ``t0`` of the mixed state (None: the exact
    elimination), ``mixed``: steps update the force, ``free``: the free nodes, ``p_b``
    None: free end B."""
    n = r.shape[0] - 1
    node_lo, node_hi, _ = free.indices(n + 1)
    p_a = np.asarray(p_a, dtype=float)
    is_free = p_b is None
    return _undamped_newton(
        np.ascontiguousarray(r), np.zeros(3) if t0 is None else np.asarray(t0, dtype=float),
        t0 is not None, bool(mixed) and not is_free, is_free, int(lo), int(hi), node_lo,
        node_hi, float(h), axial, bend, float(climit), cum, np.ascontiguousarray(loads),
        loads[1:].sum(axis=0) if is_free else np.zeros(3), p_a,
        p_a if is_free else np.asarray(p_b, dtype=float), perm, sign, float(rtol),
        float(scale), float(length), int(max_iterations), float(max_step), float(slack),
        _NO_TERMS, _NO_ESCAPE, _NO_STEP)


#: ``at`` of :func:`_undamped_newton` for the loop (no given iterate)
_NO_TERMS = (np.empty((0, 3)), np.empty((0, 3)), np.empty((0, 3)), np.empty((0, 3, 3)),
             np.empty((0, 3, 3)), np.empty(0), np.empty(0), np.empty(0), np.empty((0, 3)))
#: ``escape`` of :func:`_undamped_newton` for the loop and the Hessian system (no scan)
_NO_ESCAPE = (np.empty((0, 0, 3)), np.empty((0, 3)), np.empty((0, 0)), np.empty((0, 0)),
              np.empty((0, 0)), np.empty(0), np.zeros(3), 0.0, 0.0, 0, False)
#: ``step`` of :func:`_undamped_newton` for the loop, the Hessian system and the escape
_NO_STEP = (np.empty((0, 0)), np.empty((0, 0)), np.empty(0), np.empty(0), np.empty(0),
            np.empty(0), np.empty(3), np.empty((0, 3, 3)), False)
#: ``perm`` and ``sign`` of :func:`_undamped_newton` where no Hessian is assembled (the
#: types of ``energy.NODE_PERM``, ``NODE_SIGN``)
_NO_PERM = (np.zeros(12, dtype=np.int64), np.zeros(12))
