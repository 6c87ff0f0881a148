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
        for i in range(9):
            for j in range(6):
                acc = 0.0
                for k in range(6):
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
                acc = 0.0
                for k in range(6):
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


def _chords(r, h, axial, p, chord0, s, phi, pp, pp2, cosines):
    """Per element ``e`` with ``q = R_e^T R_{e+1}``: ``phi = log q`` (as
    :func:`geometry.log_jl_parts`), ``hat(phi)``, ``hat(phi)^2``, ``P = R_e J_l(phi)``,
    ``chord0 = h P e3``, ``S = P diag(h / axial) P^T`` and ``cos`` of the rotation angle
    (for the geometry check). Returns False if some angle is within ~25 deg of pi (then
    the caller uses the numpy path, which resolves the axis there)."""
    n = r.shape[0] - 1
    q = np.empty((3, 3))
    jl = np.empty((3, 3))
    ok = True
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
        c = min(max(c, -1.0), 1.0)
        if c < -0.9:
            ok = False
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
                    acc += p[e, i, k] * (h / axial[k]) * p[e, j, k]
                s[e, i, j] = acc
    return ok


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
    out[:] = r
    ex = np.empty((3, 3))
    for i in range(hi - lo):
        v0, v1, v2 = alpha * dw[i, 0], alpha * dw[i, 1], alpha * dw[i, 2]
        th = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        if th < 1e-4:
            a = 1.0 - th * th / 6.0
            b = 0.5 - th * th / 24.0
        else:
            a = np.sin(th) / th
            b = (1.0 - np.cos(th)) / (th * th)
        ex[0, 0] = 1.0 - b * (v1 * v1 + v2 * v2)
        ex[1, 1] = 1.0 - b * (v0 * v0 + v2 * v2)
        ex[2, 2] = 1.0 - b * (v0 * v0 + v1 * v1)
        ex[0, 1] = -a * v2 + b * v0 * v1
        ex[1, 0] = a * v2 + b * v0 * v1
        ex[0, 2] = a * v1 + b * v0 * v2
        ex[2, 0] = -a * v1 + b * v0 * v2
        ex[1, 2] = -a * v0 + b * v1 * v2
        ex[2, 1] = a * v0 + b * v1 * v2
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
        for j in range(m):
            if j + k < m:
                out[k, j] = band[k, j] * dsc[j] * dsc[j + k]
            else:
                out[k, j] = band[k, j]
    return out


def _assemble(h9, perm, sign, ndof, out):
    """Lower band (12, ndof) of the global Hessian from the element Hessians (n, 9, 9), as
    :func:`energy.assemble_band` (``perm``/``sign``: its ``_P``/``_S``)."""
    out[:] = 0.0
    n = h9.shape[0]
    for e in range(n):
        base = 6 * e
        for i in range(12):
            pi = perm[i]
            si = sign[i]
            for j in range(i + 1):
                out[i - j, base + j] += si * sign[j] * h9[e, pi, perm[j]]
    return out


def _band_matvec(ab, v, y):
    """``y = H v`` for symmetric H in lower band storage (entries beyond it ignored)."""
    rows, m = ab.shape
    up = np.zeros(m)
    for k in range(1, rows):          # in the order np.bincount adds them
        for j in range(m - k):
            up[j + k] += ab[k, j] * v[j]
    for j in range(m):
        acc = ab[0, j] * v[j]
        for k in range(1, rows):
            if j + k < m:
                acc += ab[k, j] * v[j + k]
        y[j] = acc + up[j]
    return y


if numba is not None:
    _jit = numba.njit(cache=cache_enabled(__file__), error_model="numpy")
    _assemble = _jit(_assemble)
    _band_matvec = _jit(_band_matvec)
    _delta_scalar = _jit(_delta_scalar)
    _hessians = _jit(_hessians)
    _chords = _jit(_chords)
    _beta_scalar = _jit(_beta_scalar)
    _terms = _jit(_terms)
    _rotate = _jit(_rotate)
    _scale_band = _jit(_scale_band)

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


def chords(r: np.ndarray, h: float, axial: np.ndarray) -> tuple | None:
    """``(P, chord0, S, phi, hat(phi), hat(phi)^2, cos angle)`` of the elements of the
    frames ``r`` (see :func:`_chords`), None where an angle is near pi."""
    n = r.shape[0] - 1
    p = np.empty((n, 3, 3))
    chord0 = np.empty((n, 3))
    s = np.empty((n, 3, 3))
    phi = np.empty((n, 3))
    pp = np.empty((n, 3, 3))
    pp2 = np.empty((n, 3, 3))
    cosines = np.empty(n)
    if not _chords(np.ascontiguousarray(r), float(h), axial, p, chord0, s, phi, pp, pp2,
                   cosines):
        return None
    return p, chord0, s, phi, pp, pp2, cosines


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


def assemble(h9: np.ndarray, perm: np.ndarray, sign: np.ndarray) -> np.ndarray:
    """Lower band (12, 6(n+1)) of the global Hessian (see :func:`_assemble`)."""
    ndof = 6 * (h9.shape[0] + 1)
    return _assemble(np.ascontiguousarray(h9), perm, sign, ndof, np.empty((12, ndof)))


def band_matvec(ab: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``H v`` for symmetric H in lower band storage (see :func:`_band_matvec`)."""
    return _band_matvec(np.ascontiguousarray(ab), np.ascontiguousarray(v, dtype=float),
                        np.empty(v.shape[0]))
