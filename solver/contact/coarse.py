"""A coarse element model of a jaw pair: the cold start of the exact dual solver.

From x̂ the smoothing continuation of :mod:`solver.contact._exact_kernel` needs 12–15
Newton steps; the active-set Newton converges in 3–5 from a point near the optimum. The
same problem on a few hundred merged elements has nearly the same optimum u, at a tenth
of the cost per step: solved cold on this model, its optimum starts the full model (the
answer is the full model's own, certified as before; only the path to it changes).

Merging (per jaw, over the element centroids in the EC frame): a uniform grid of cubes
with about :data:`COARSE_ELEMENTS` occupied cells, each split by the direction of the
elements' normals (:data:`NORMAL_BIN`); a cell's elements i become one
element with μc = Σ μcᵢ and a 2 × 6 tangential map B whose BᵀB is the μc-weighted mean
of the BᵢᵀBᵢ (its best rank-2 factor: the mean itself has rank ≤ 2·n). BᵢᵀBᵢ does not
depend on the element's choice of tangent basis, so elements of a cell with different
bases or normals merge consistently; the jaw's normal wrench stays the full model's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.contact.jaw import JawSurface

#: occupied grid cells per jaw the coarse model aims at (elements of the coarse model)
COARSE_ELEMENTS = 100
#: a jaw is merged only when it has at least this many elements per coarse element
COARSE_RATIO = 5
#: no coarse model when a jaw would get fewer coarse elements than this (small jaws:
#: the full model is as cheap)
COARSE_MIN = 16
#: width of the bins of each component of the unit normal that split a grid cell
NORMAL_BIN = 0.5
#: grid refinements while the occupied cells are off the target by more than a third
_GRID_TRIES = 6


@dataclass(frozen=True)
class CoarseModel:
    """The merged elements of both jaws in the kernel's layout (jaw A's first).

    b (12, n): rows bᵢ₀ then bᵢ₁ of each merged element's tangential map (scaled
    coordinates, like the full model's); muc (n,): μc per merged element (N per N of
    jaw force); ma: jaw A's merged elements.
    """

    b: np.ndarray
    muc: np.ndarray
    ma: int

    @classmethod
    def empty(cls) -> CoarseModel:
        """No coarse model (the kernel then starts cold from x̂)."""
        return cls(np.zeros((12, 0)), np.zeros(0), 0)

    @property
    def size(self) -> int:
        return len(self.muc)


def grid_cells(r: np.ndarray, n: np.ndarray, target: int) -> np.ndarray:
    """Cell index (m,) of each element (centroid r (m, 3), unit normal n (m, 3)) on a
    uniform grid of cubes with about ``target`` occupied cells (indices 0 … cells − 1),
    elements of a cube whose normals differ by more than a bin of :data:`NORMAL_BIN` in a
    component kept apart (the two flanks of a ridge)."""
    lo = r.min(axis=0)
    ext = r.max(axis=0) - lo
    span = float(ext.max())
    nb = np.floor(n / NORMAL_BIN).astype(np.int64)
    nb -= nb.min(axis=0)
    n_bins = nb.max(axis=0) + 1
    normal_key = (nb[:, 0] * n_bins[1] + nb[:, 1]) * n_bins[2] + nb[:, 2]
    if span <= 0:
        return np.unique(normal_key, return_inverse=True)[1].ravel()
    flat = ext > 1e-6 * span                  # the dimensions the points extend in
    dim = max(int(flat.sum()), 1)
    h = float(np.prod(ext[flat])) ** (1 / dim) / target ** (1 / dim)
    labels = np.zeros(len(r), np.int64)
    for _ in range(_GRID_TRIES):
        key = np.floor((r - lo) / h).astype(np.int64)
        n_axis = key.max(axis=0) + 1
        flat_key = (key[:, 0] * n_axis[1] + key[:, 1]) * n_axis[2] + key[:, 2]
        _, labels = np.unique(flat_key * int(np.prod(n_bins)) + normal_key,
                              return_inverse=True)
        cells = int(labels.max()) + 1
        if 0.75 * target <= cells <= 1.33 * target:
            break
        # occupied cells scale like h^-dim on a dim-dimensional point set
        h *= (cells / target) ** (1 / dim)
    return labels.ravel()


def _merge(b: np.ndarray, muc: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray,
                                                                          np.ndarray]:
    """Merged maps (12, n) and μc (n,) of the elements b (12, m), muc (m,) per label."""
    n = int(labels.max()) + 1
    rows = np.stack([b[:6].T, b[6:].T], axis=1)                     # (m, 2, 6)
    weighted = np.einsum("mki,mkj->mij", rows, rows) * muc[:, None, None]
    order = np.argsort(labels, kind="stable")
    starts = np.searchsorted(labels[order], np.arange(n))
    total = np.add.reduceat(weighted[order], starts, axis=0)        # (n, 6, 6)
    mass = np.add.reduceat(muc[order], starts)
    mean = total / np.where(mass > 0, mass, 1.0)[:, None, None]
    val, vec = np.linalg.eigh(mean)                                 # ascending
    top = vec[:, :, -2:] * np.sqrt(np.maximum(val[:, None, -2:], 0.0))   # (n, 6, 2)
    return np.concatenate([top[:, :, 1].T, top[:, :, 0].T]), mass


def coarse_model(b: np.ndarray, muc: np.ndarray, ma: int, jaws: tuple[JawSurface, JawSurface],
                 target: int = COARSE_ELEMENTS) -> CoarseModel:
    """The coarse model of the full kernel layout b (12, M), muc (M,) (jaw A's ``ma``
    elements first) of the two ``jaws`` (their element centroids and normals, EC frame);
    empty when a jaw is too small to gain from it or ``target`` is 0."""
    sizes = (ma, len(muc) - ma)
    cells = [min(target, m // COARSE_RATIO) for m in sizes]
    if min(cells) < COARSE_MIN or not np.any(muc > 0):
        return CoarseModel.empty()
    parts = []
    for lo, m, jaw, n in zip((0, ma), sizes, jaws, cells, strict=True):
        parts.append(_merge(b[:, lo:lo + m], muc[lo:lo + m], grid_cells(jaw.r, jaw.n, n)))
    return CoarseModel(np.ascontiguousarray(np.concatenate([p[0] for p in parts], axis=1)),
                       np.concatenate([p[1] for p in parts]), len(parts[0][1]))
