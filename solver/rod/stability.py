"""Stability of an equilibrium: lowest eigenpairs of the reduced Hessian.

The reduced Hessian is the Hessian of the energy with the positions eliminated (the Schur
complement of the full banded Hessian on the rotation dofs). An equilibrium is stable when
it is positive definite; along a path its smallest eigenvalue crossing zero marks a
bifurcation or a fold (see docs/rod.md, "Bifurcations").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.linalg import LinAlgError  # SciPy's LinAlgError is this class

from .banded import ScaledHessian, band_matvec, cho_solve, cholesky

# deterministic start vectors of the inverse iterations (no random state)
_START_FREQ = 0.7
_ROT_START_FREQ = 0.37


def lowest_scaled_eigenpair(lin: ScaledHessian, start: float = 1e-8
                            ) -> tuple[float, np.ndarray, float]:
    """Most negative eigenpair of the Jacobi-scaled Hessian by shifted inverse iteration;
    the shift making it positive definite is searched from ``start`` up (x4).

    Returns (eigenvalue estimate, unscaled eigenvector, positive-definite shift found).
    """
    tau = start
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


# --- the condensed reduced Hessian (rotations only, from the element compliances) ---------

@dataclass
class Condensed:
    """The reduced Hessian (positions eliminated) on the free rotation dofs, built element
    by element: ``S = C + G^T F^-1 G``. ``C`` (lower band, 6 rows, 3 dofs per free node, body
    increments, N*m/rad) sums the element Schur complements ``A_e = H_ww - H_wx H_xx^-1
    H_xw`` of the 9x9 element Hessians in (w_a, w_b, dx) on their chord block; ``G`` (3, m)
    sums ``H_xx^-1 H_xw`` (the chord response, m/rad) and ``F`` = sum ``H_xx^-1`` (m/N, the
    compliance of the whole rod between the clamps): the closure of a clamped end B, a
    rank-3 term (None for a free end B; one more row for a pinned rotation family,
    :func:`condense`). The stiff axial and shear entries (~EA/h) cancel
    inside each element, so C is conditioned like the bending operator (~N^2) instead of
    the full [x, w] band's ~(EA L^2 / EI) N^2 (docs/rod.md, failure 9)."""

    band: np.ndarray
    g: np.ndarray | None
    f: np.ndarray | None


def condense(h9: np.ndarray, free_b: bool, pin=None,
             tip_hessian: np.ndarray | None = None) -> Condensed:
    """:class:`Condensed` from the element Hessians ``h9`` (N, 9, 9), variables
    (w_a, w_b, dx) per element, clamp A fixed (and clamp B unless ``free_b``).

    ``pin`` (:class:`symmetry.Pin` or None): a spring ``k (c . dx_i)^2 / 2`` on node i's
    position, ``dx_i`` = the sum of the chord increments of the elements before it; by
    duality (``k s^2 / 2 = max_nu nu s - nu^2 / (2 k)``) one more row of G and F, with
    the element response ``-c`` for those elements and ``1/k`` on F's diagonal.

    ``tip_hessian`` (3, 3): the Hessian of a tip body's frame-dependent potential
    (:class:`model.TipBody`) on the free end B's rotation, added to C's last node block."""
    n = h9.shape[0]
    ww, wx, xx = h9[:, :6, :6], h9[:, :6, 6:], h9[:, 6:, 6:]
    resp = np.linalg.solve(xx, np.swapaxes(wx, 1, 2))          # (N, 3, 6) = K^-1 X
    a = ww - wx @ resp
    a = 0.5 * (a + np.swapaxes(a, 1, 2))
    m = 3 * (n if free_b else n - 1)                            # free nodes 1 .. n(-1)
    # free-dof index of the element's 6 rotation dofs (node e: 3 (e - 1) + component)
    dof = (3 * (np.arange(n)[:, None] + np.repeat([0, 1], 3)[None, :] - 1)
           + np.tile([0, 1, 2], 2)[None, :])
    valid = (dof >= 0) & (dof < m)
    band = np.zeros((6, m))
    for p in range(6):
        for q in range(6):
            r, c = dof[:, p], dof[:, q]
            use = valid[:, p] & valid[:, q] & (r >= c)
            np.add.at(band, ((r - c)[use], c[use]), a[use, p, q])
    if tip_hessian is not None and free_b:
        for p in range(3):
            for q in range(p + 1):
                band[p - q, m - 3 + q] += tip_hessian[p, q]
    # rows of P_e^T (3, r): the multipliers acting on element e's chord (closure: I;
    # pin: -c on the elements before its node)
    rows = []
    if not free_b:
        rows += [np.tile(e, (n, 1)) for e in np.eye(3)]
    if pin is not None:
        before = (np.arange(n) < pin.node)[:, None]
        rows.append(np.where(before, -np.asarray(pin.direction)[None, :], 0.0))
    if not rows:
        return Condensed(band, None, None)
    proj = np.stack(rows, axis=1)                               # (N, r, 3)
    comp = np.linalg.inv(xx)                                    # (N, 3, 3) = K^-1
    g = np.zeros((len(rows), m))
    ge = proj @ resp                                            # (N, r, 6)
    for p in range(6):
        use = valid[:, p]
        for k in range(len(rows)):
            np.add.at(g[k], dof[use, p], ge[use, k, p])
    f = np.einsum("eri,eij,esj->rs", proj, comp, proj)
    if pin is not None:
        f[-1, -1] += 1.0 / pin.stiffness
    return Condensed(band, g, 0.5 * (f + f.T))


def condensed_lowest_eigenvalue(cond: Condensed, tol: float = 1e-12) -> float:
    """Smallest eigenvalue (N*m/rad) of ``S = C + G^T F^-1 G`` (Euclidean metric of the
    body rotation increments): the shift ``tau >= 0`` making ``C + tau I`` positive
    definite (banded Cholesky), then the largest eigenvalue of ``(S + tau I)^-1`` by
    Lanczos (``eigsh``), applied with the Woodbury identity (a banded solve and a 3x3 one:
    ``F + G (C + tau I)^-1 G^T`` is well conditioned even as EA grows). -inf if no shift
    up to 1e8 x the largest diagonal entry makes C positive definite."""
    band = cond.band
    m = band.shape[1]
    scale = float(np.abs(band[0]).max())
    tau, cb = 0.0, None
    while cb is None and tau <= 1e8 * scale:
        mat = band.copy()
        mat[0] += tau
        try:
            cb = cholesky(mat)
        except LinAlgError:
            tau = max(4.0 * tau, 1e-12 * scale)
    if cb is None:
        return -np.inf
    if cond.g is None:
        def apply(v):
            return cho_solve(cb, v)
    else:
        z = cho_solve(cb, cond.g.T)                            # (m, 3)
        mid = np.linalg.inv(cond.f + cond.g @ z)

        def apply(v):
            y = cho_solve(cb, v)
            return y - z @ (mid @ (cond.g @ y))
    if m <= 12:
        inv = np.column_stack([apply(e) for e in np.eye(m)])
        mu_inv = float(np.linalg.eigvalsh(0.5 * (inv + inv.T)).max())
    else:
        # SciPy's Lanczos (~0.4 s of import) only for the condensed test of a long rod
        from scipy.sparse.linalg import LinearOperator, eigsh

        op = LinearOperator((m, m), matvec=apply, dtype=float)
        v0 = np.cos(np.arange(m) * _ROT_START_FREQ) + 0.2
        mu_inv = float(eigsh(op, k=1, which="LA", v0=v0, tol=tol,
                             return_eigenvectors=False)[0])
    return 1.0 / mu_inv - tau
