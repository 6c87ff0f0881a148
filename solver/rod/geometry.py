"""Vectorised SO(3) helpers: hat/axial maps, exponential and logarithm, SO(3) Jacobians.

All functions accept arrays with arbitrary leading batch dimensions: vectors have shape
``(..., 3)``, matrices ``(..., 3, 3)``. Rotation vectors are in rad. A rotation matrix
``R`` maps material (body) components to world components; its columns are d1, d2, d3.
"""

from __future__ import annotations

import math

import numpy as np

from solver.frames import skew

from . import kernels

EYE3 = np.eye(3)


_AX_P = np.array([7, 2, 3])   # flat indices of m[2,1], m[0,2], m[1,0]
_AX_M = np.array([5, 6, 1])   # flat indices of m[1,2], m[2,0], m[0,1]

#: skew matrix ``hat(v) @ a == cross(v, a)``, batched: the one helper in solver.frames
hat = skew


def axial(m: np.ndarray) -> np.ndarray:
    """Axial vector of the skew part of ``m`` (inverse of :func:`hat` on skew matrices)."""
    flat = m.reshape(m.shape[:-2] + (9,))
    return 0.5 * (flat[..., _AX_P] - flat[..., _AX_M])


def transpose(m: np.ndarray) -> np.ndarray:
    """Swap the last two axes."""
    return m.swapaxes(-1, -2)


def expm(v: np.ndarray) -> np.ndarray:
    """Rotation matrix ``exp(hat(v))`` (Rodrigues), exact also for ``|v| -> 0``."""
    v = np.asarray(v, dtype=float)
    if kernels.COMPILED and v.shape == (3,):
        return kernels.exp3(v)
    th = np.sqrt(np.einsum("...i,...i->...", v, v))
    a = np.sinc(th / np.pi)                      # sin(th)/th
    b = 0.5 * np.sinc(th / (2.0 * np.pi)) ** 2   # (1-cos th)/th^2
    vv = hat(v)
    return EYE3 + a[..., None, None] * vv + b[..., None, None] * (vv @ vv)


def _log_parts(r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(phi, th, sin th, cos th)`` of the rotations ``r`` (see :func:`logm`)."""
    r = np.asarray(r, dtype=float)
    flat = r.reshape(r.shape[:-2] + (9,))
    s = 0.5 * (flat[..., _AX_P] - flat[..., _AX_M])   # sin(th) * axis
    sn = np.sqrt(np.einsum("...i,...i->...", s, s))
    c = np.clip(0.5 * (flat[..., 0] + flat[..., 4] + flat[..., 8] - 1.0), -1.0, 1.0)
    th = np.arctan2(sn, c)
    safe = np.where(sn > 1e-300, sn, 1.0)
    fac = np.where(th < 1e-4, 1.0 + th * th / 6.0, th / safe)
    phi = fac[..., None] * s
    near_pi = c < -0.9
    if np.any(near_pi):
        rn = r[near_pi]
        cn = c[near_pi]
        bmat = 0.5 * (rn + transpose(rn)) - cn[:, None, None] * EYE3
        diag = np.diagonal(bmat, axis1=-2, axis2=-1)
        k = np.argmax(diag, axis=-1)
        col = np.take_along_axis(bmat, k[:, None, None].repeat(3, axis=1), axis=2)[..., 0]
        axis = col / np.linalg.norm(col, axis=-1, keepdims=True)
        sgn = np.where(np.sum(axis * s[near_pi], axis=-1) < 0.0, -1.0, 1.0)
        phi[near_pi] = (sgn * th[near_pi])[:, None] * axis
    return phi, th, sn, c


def logm(r: np.ndarray) -> np.ndarray:
    """Rotation vector ``phi`` with ``expm(phi) == r``, ``|phi| <= pi``."""
    if kernels.COMPILED and np.shape(r) == (3, 3):
        return kernels.log3(r)
    return _log_parts(r)[0]


def log_jl_parts(r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(phi, J_l(phi), hat(phi), hat(phi)^2)`` for ``phi = logm(r)``."""
    phi, th, sn, c = _log_parts(r)
    th2 = th * th
    small = th < 0.1
    b = 0.5 - th2 * (1.0 / 24.0 - th2 * (1.0 / 720.0 - th2 * (1.0 / 40320.0)))
    cc = 1.0 / 6.0 - th2 * (1.0 / 120.0 - th2 * (1.0 / 5040.0 - th2 * (1.0 / 362880.0)))
    if not small.all():
        ts = np.where(small, 1.0, th)
        b = np.where(small, b, (1.0 - c) / (ts * ts))
        cc = np.where(small, cc, (ts - sn) / ts**3)
    pp = hat(phi)
    pp2 = pp @ pp
    return phi, EYE3 + b[..., None, None] * pp + cc[..., None, None] * pp2, pp, pp2


def jl(phi: np.ndarray) -> np.ndarray:
    """Left Jacobian ``J_l(phi) = sum_k hat(phi)^k/(k+1)! = int_0^1 exp(t hat(phi)) dt``."""
    th2 = np.einsum("...i,...i->...", phi, phi)
    th = np.sqrt(th2)
    b = 0.5 * np.sinc(th / (2.0 * np.pi)) ** 2
    small = th < 0.1
    ts = np.where(small, 1.0, th)
    c = np.where(
        small,
        1.0 / 6.0 - th2 / 120.0 + th2 * th2 / 5040.0 - th2**3 / 362880.0,
        (ts - np.sin(ts)) / ts**3,
    )
    pp = hat(phi)
    return EYE3 + b[..., None, None] * pp + c[..., None, None] * (pp @ pp)


def beta(th: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coefficient of ``hat(phi)^2`` in ``J_l^{-1}`` and its derivative divided by theta.

    ``J_l^{-1}(phi) = I - hat(phi)/2 + beta(|phi|) hat(phi)^2``; returns
    ``(beta, beta'(th)/th)``.
    """
    th2 = th * th
    small = th < 0.1
    b_series = 1.0 / 12.0 + th2 * (1.0 / 720.0 + th2 * (1.0 / 30240.0 + th2 * (1.0 / 1209600.0)))
    db_series = 1.0 / 360.0 + th2 * (1.0 / 7560.0 + th2 * (1.0 / 201600.0
                                                            + th2 * (1.0 / 5987520.0)))
    if small.all():            # typical for fine meshes: skip the closed forms
        return b_series, db_series
    ts = np.where(small, 1.0, th)
    half = 0.5 * ts
    cot = np.cos(half) / np.sin(half)
    b_closed = 1.0 / ts**2 - cot / (2.0 * ts)
    db_closed = (-2.0 / ts**3 + (ts / np.sin(half) ** 2 + 2.0 * cot) / (4.0 * ts**2)) / ts
    return np.where(small, b_series, b_closed), np.where(small, db_series, db_closed)


def slerp(r0: np.ndarray, r1: np.ndarray, t: float) -> np.ndarray:
    """Geodesic interpolation ``r0 exp(t log(r0^T r1))`` for a scalar ``t`` in [0, 1]."""
    return r0 @ expm(t * logm(r0.T @ r1))


def project_so3(r: np.ndarray) -> np.ndarray:
    """Nearest rotation matrix (polar decomposition via SVD)."""
    u, _, vt = np.linalg.svd(r)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


def rotation_angle(r: np.ndarray) -> float:
    """Rotation angle of ``r`` in rad, in [0, pi]."""
    c = 0.5 * (float(r[0, 0]) + float(r[1, 1]) + float(r[2, 2]) - 1.0)
    return math.acos(min(max(c, -1.0), 1.0))
