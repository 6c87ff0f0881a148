"""Stability of an equilibrium: lowest eigenpairs of the reduced Hessian.

The reduced Hessian is the Hessian of the energy with the positions eliminated (the Schur
complement of the full banded Hessian on the rotation dofs). An equilibrium is stable when
it is positive definite; along a path its smallest eigenvalue crossing zero marks a
bifurcation or a fold (see docs/rod.md, "Bifurcations").
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import LinAlgError

from .banded import ScaledHessian, band_matvec, cho_solve, cholesky

# deterministic start vectors of the inverse iterations (no random state)
_START_FREQ = 0.7
_ROT_START_FREQ = 0.37


def lowest_scaled_eigenpair(lin: ScaledHessian) -> tuple[float, np.ndarray, float]:
    """Most negative eigenpair of the Jacobi-scaled Hessian by shifted inverse iteration.

    Returns (eigenvalue estimate, unscaled eigenvector, positive-definite shift found).
    """
    tau = 1e-8
    while lin.factor(tau) is None and tau < 1e8:
        tau *= 4.0
    cb = lin.factor(tau)
    m = lin.scaled.shape[1]
    v = np.cos(np.arange(m) * _START_FREQ) + 0.1
    if cb is None:
        return -tau, v * lin.dsc, tau
    for _ in range(8):
        v = cho_solve(cb, v)
        v /= np.linalg.norm(v)
    lam = float(v @ band_matvec(lin.scaled, v))
    return lam, v * lin.dsc, tau


def _rotation_factor(band: np.ndarray, rot: np.ndarray, start: float = 1e-10
                     ) -> tuple[np.ndarray | None, float]:
    """Cholesky factor of the band with the smallest rotation-only diagonal shift ``tau``
    (a geometric sequence from ``start`` x the largest rotation diagonal) that makes it
    positive definite, and ``tau``; (None, inf) if none up to 1e8 x that scale."""
    scale = float(np.abs(band[0][rot]).max())
    tau = start * scale
    while tau < 1e8 * scale:
        mat = band.copy()
        mat[0, rot] += tau
        try:
            return cholesky(mat), tau
        except LinAlgError:
            tau *= 4.0
    return None, np.inf


def rotation_mode(band: np.ndarray) -> np.ndarray:
    """Lowest eigenvector of the rotation Schur complement (positions eliminated) in the
    Euclidean metric of the rotation dofs, by inverse iteration with a rotation-only
    diagonal shift that makes the matrix positive definite. Under compression this is the
    lowest buckling mode (the Jacobi-scaled eigenvector can be a short wave).
    ``band``: free-dof band, node order ``[x_i, w_i]``. Returns the rotation part (k, 3)."""
    m = band.shape[1]
    rot = (np.arange(m) % 6) >= 3
    cb, _ = _rotation_factor(band, rot)
    v = np.where(rot, np.cos(np.arange(m) * _ROT_START_FREQ) + 0.2, 0.0)
    if cb is None:
        return v.reshape(-1, 6)[:, 3:]
    for _ in range(10):
        v = np.where(rot, cho_solve(cb, v), 0.0)
        v /= np.linalg.norm(v)
    return v.reshape(-1, 6)[:, 3:]


def reduced_lowest_eigenpair(band: np.ndarray, iterations: int = 12
                             ) -> tuple[float, np.ndarray] | None:
    """Smallest eigenvalue (N*m/rad) and unit eigenvector (k, 3) of the reduced Hessian
    (rotation Schur complement, positions eliminated, Euclidean metric of the body
    rotation increments) of a stable state, by inverse iteration: solving ``H z = [0, v]``
    gives ``z_w = S^-1 v``. ``band``: free-dof band. None if ``band`` is not positive
    definite (the state is not stable)."""
    lin = ScaledHessian(band)
    if lin.factor(0.0) is None:
        return None
    m = band.shape[1]
    rot = (np.arange(m) % 6) >= 3
    v = np.where(rot, np.cos(np.arange(m) * _ROT_START_FREQ) + 0.2, 0.0)
    v /= np.linalg.norm(v)
    lam = np.inf
    for _ in range(iterations):
        z = np.where(rot, lin.solve(v, 0.0), 0.0)
        vz = float(v @ z)
        lam_new = 1.0 / vz if vz > 0.0 else np.inf
        v = z / np.linalg.norm(z)
        if abs(lam_new - lam) <= 1e-6 * abs(lam_new):
            lam = lam_new
            break
        lam = lam_new
    return lam, v.reshape(-1, 6)[:, 3:]


def reduced_lowest_eigenvalue(band: np.ndarray, iterations: int = 30) -> float:
    """Smallest eigenvalue (N*m/rad, may be negative) of the reduced Hessian (rotation
    Schur complement, Euclidean metric of the body rotation increments) of any state, by
    inverse iteration on ``S + tau I`` with the smallest rotation-only shift ``tau`` that
    makes the band positive definite (the Schur complement of the shifted band is
    ``S + tau I``). ``band``: free-dof band. -inf if no such shift was found."""
    m = band.shape[1]
    rot = (np.arange(m) % 6) >= 3
    cb, tau = _rotation_factor(band, rot, start=1e-14)
    if cb is None:
        return -np.inf
    v = np.where(rot, np.cos(np.arange(m) * _ROT_START_FREQ) + 0.2, 0.0)
    v /= np.linalg.norm(v)
    mu = np.inf
    for _ in range(iterations):
        z = np.where(rot, cho_solve(cb, v), 0.0)
        vz = float(v @ z)
        mu_new = 1.0 / vz if vz > 0.0 else np.inf
        v = z / np.linalg.norm(z)
        if abs(mu_new - mu) <= 1e-8 * abs(mu_new):
            mu = mu_new
            break
        mu = mu_new
    return mu - tau
