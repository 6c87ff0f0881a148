"""Symmetric banded matrices in LAPACK lower band storage, and the Jacobi-scaled Hessian
on the free dofs with shifted Cholesky solves.

Storage: ``ab[k, j] = H[j + k, j]`` for ``k = 0..rows-1`` (``rows - 1`` = half-bandwidth);
entries beyond the matrix (``j + k >= m``) are padding and ignored.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.linalg import LinAlgError  # SciPy's LinAlgError is this class

from . import kernels


@lru_cache(maxsize=16)
def shift_index(rows: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """For lower band storage (rows, m): index ``[k, j] -> j + k`` (the row of entry
    ``ab[k, j]``; ``m`` = padding beyond the matrix) and the mask of entries outside it.
    Read-only arrays (shared between calls)."""
    idx = np.arange(m)[None, :] + np.arange(rows)[:, None]
    outside = idx >= m
    idx = np.where(outside, m, idx)
    idx.setflags(write=False)
    outside.setflags(write=False)
    return idx, outside


def band_matvec(ab: np.ndarray, v: np.ndarray) -> np.ndarray:
    """y = H v for symmetric H in lower band storage (entries outside the matrix ignored)."""
    if kernels.COMPILED:
        return kernels.band_matvec(ab, v)
    m = v.size
    idx, outside = shift_index(ab.shape[0], m)
    vp = np.append(v, 0.0)
    lower = ab * vp[idx]                          # ab[k, j] * v[j + k] -> row j
    lower[outside] = 0.0
    y = lower.sum(axis=0)
    upper = ab[1:] * v                            # ab[k, j] * v[j] -> row j + k
    upper[outside[1:]] = 0.0
    y += np.bincount(idx[1:].ravel(), weights=upper.ravel(), minlength=m + 1)[:m]
    return y


def sparse_band_matvec(ab: np.ndarray, v: np.ndarray) -> np.ndarray:
    """:func:`band_matvec` for a ``v`` whose nonzeros span a short range (e.g. clamp
    increments at one end): only the window of rows and columns it touches is multiplied."""
    if kernels.COMPILED:
        return kernels.sparse_band_matvec(ab, v)
    nz = np.flatnonzero(v)
    m = v.size
    y = np.zeros(m)
    if nz.size == 0:
        return y
    k = ab.shape[0] - 1
    lo, hi = max(int(nz[0]) - k, 0), min(int(nz[-1]) + k + 1, m)
    if hi - lo > m // 2:
        return band_matvec(ab, v)
    y[lo:hi] = band_matvec(ab[:, lo:hi], v[lo:hi])
    return y


def cholesky(mat: np.ndarray, shift: float = 0.0) -> np.ndarray:
    """Lower band Cholesky factor of ``mat`` + ``shift`` I (LAPACK ``pbtrf``, or its
    compiled equivalent :func:`kernels.pbtrf`; ``mat`` is not modified); LinAlgError if
    not positive definite, ValueError if an entry is not finite."""
    if kernels.COMPILED:
        cb, info = kernels.pbtrf(mat, shift)
        if info < 0:
            raise ValueError("array must not contain infs or NaNs")
        if info > 0:
            raise LinAlgError(f"{info}-th leading minor not positive definite")
        return cb
    from scipy.linalg.lapack import dpbtrf  # without numba only (SciPy: ~0.4 s of import)

    if shift != 0.0:
        mat = mat.copy()
        mat[0] += shift
    if not np.isfinite(mat).all():
        raise ValueError("array must not contain infs or NaNs")
    cb, info = dpbtrf(mat, lower=1)
    if info > 0:
        raise LinAlgError(f"{info}-th leading minor not positive definite")
    if info < 0:
        raise ValueError(f"illegal value in {-info}-th argument of internal pbtrf")
    return cb


def cho_solve(cb: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve with a lower band Cholesky factor (LAPACK ``pbtrs``, or its compiled
    equivalent :func:`kernels.pbtrs`); ``rhs`` (m,) or (m, k)."""
    if kernels.COMPILED:
        return kernels.pbtrs(cb, rhs)
    from scipy.linalg.lapack import dpbtrs

    x, info = dpbtrs(cb, rhs, lower=1)
    if info != 0:
        raise ValueError(f"illegal value in {-info}-th argument of internal pbtrs")
    return x


def sub_band(full_band: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """The band of the principal submatrix on dofs ``lo:hi`` (padding zeroed)."""
    if kernels.COMPILED:
        return kernels.sub_band(full_band, lo, hi)
    band = full_band[:, lo:hi].copy()
    band[shift_index(band.shape[0], band.shape[1])[1]] = 0.0
    return band


class ScaledHessian:
    """Jacobi-scaled banded Hessian ``D^-1/2 H D^-1/2`` on the free dofs, with shifted
    Cholesky factors computed on demand (one per shift, kept for this matrix only)."""

    def __init__(self, band: np.ndarray):
        self.band = band
        if kernels.COMPILED:
            self.dsc, self.scaled = kernels.jacobi(band)
        else:
            diag = np.abs(band[0])
            self.dsc = 1.0 / np.sqrt(np.where(diag > 0.0, diag, 1.0))
            idx, outside = shift_index(band.shape[0], band.shape[1])
            self.scaled = band * (np.append(self.dsc, 0.0)[idx] * self.dsc)
            self.scaled[outside] = band[outside]
        self._factors: dict[float, np.ndarray | None] = {}

    @classmethod
    def from_parts(cls, band: np.ndarray, dsc: np.ndarray, scaled: np.ndarray,
                   factor: np.ndarray | None) -> ScaledHessian:
        """From a band, its Jacobi scaling ``dsc``, the scaled band and its Cholesky factor
        (None: not positive definite), computed together (:func:`kernels.hessian_system`)."""
        out = cls.__new__(cls)
        out.band, out.dsc, out.scaled = band, dsc, scaled
        out._factors = {0.0: factor}
        return out

    def factor(self, shift: float) -> np.ndarray | None:
        """Cholesky factor of the scaled matrix + ``shift`` I, None if not positive definite."""
        if shift not in self._factors:
            try:
                self._factors[shift] = cholesky(self.scaled, shift)
            except LinAlgError:
                self._factors[shift] = None
        return self._factors[shift]

    @property
    def positive_definite(self) -> bool:
        return self.factor(0.0) is not None

    def solve(self, rhs: np.ndarray, shift: float) -> np.ndarray | None:
        """``(H + shift D) d = rhs`` (D the Jacobi diagonal), or None if not PD."""
        cb = self.factor(shift)
        if cb is None:
            return None
        if kernels.COMPILED:
            return kernels.pbtrs(cb, rhs, self.dsc, self.dsc)
        return cho_solve(cb, rhs * self.dsc) * self.dsc
