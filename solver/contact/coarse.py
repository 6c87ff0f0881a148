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
#: a jaw that would get fewer coarse elements than this is not merged (its elements enter
#: the coarse model as they are); with both jaws that small there is no coarse model
COARSE_MIN = 16
#: width of the bins of each component of the unit normal that split a grid cell
NORMAL_BIN = 0.5
#: occupied cells accepted within this factor of the target (either way)
_TARGET_SLACK = 4 / 3
#: grid sizes tried before a jaw whose cells stay off the target is given up
_GRID_TRIES = 12
#: largest change of log h from one try to the next
_MAX_STEP = float(np.log(8.0))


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


def _cell_labels(r: np.ndarray, lo: np.ndarray, h: float, normal_key: np.ndarray,
                 n_normal: int) -> np.ndarray:
    """Dense labels (m,) of the cubes of edge h (from lo) × normal bins of the points r."""
    key = np.floor((r - lo) / h).astype(np.int64)
    n_axis = key.max(axis=0) + 1
    if float(np.prod(n_axis.astype(float))) * n_normal < 2.0 ** 62:
        cube = (key[:, 0] * n_axis[1] + key[:, 1]) * n_axis[2] + key[:, 2]
    else:               # so many cubes that one integer index could overflow: rows
        cube = np.unique(key, axis=0, return_inverse=True)[1].ravel()
    return np.unique(cube * n_normal + normal_key, return_inverse=True)[1].ravel()


def grid_cells(r: np.ndarray, n: np.ndarray, target: int) -> np.ndarray | None:
    """Cell index (m,) of each element (centroid r (m, 3), unit normal n (m, 3)) on a
    uniform grid of cubes with about ``target`` occupied cells (within a factor 4/3;
    indices 0 … cells − 1), elements of a cube whose normals differ by more than a bin of
    :data:`NORMAL_BIN` in a component kept apart (the two flanks of a ridge). None when
    no grid size within :data:`_GRID_TRIES` tries gives that many cells (e.g. the normals
    alone split the elements into more)."""
    nb = np.floor(n / NORMAL_BIN).astype(np.int64)
    nb -= nb.min(axis=0)
    n_bins = nb.max(axis=0) + 1
    normal_key = (nb[:, 0] * n_bins[1] + nb[:, 1]) * n_bins[2] + nb[:, 2]
    n_normal = int(np.prod(n_bins))
    lo = r.min(axis=0)
    ext = r.max(axis=0) - lo
    span = float(ext.max())

    def accepted(cells: int) -> bool:
        return target / _TARGET_SLACK <= cells <= target * _TARGET_SLACK

    if span <= 0:                          # coincident points: the normal bins alone
        labels = np.unique(normal_key, return_inverse=True)[1].ravel()
        return labels if labels.max() + 1 <= target * _TARGET_SLACK else None
    extends = ext > 1e-6 * span            # the dimensions the points extend in
    dim = max(int(extends.sum()), 1)
    # occupied cells ~ (size / h)^dim on a dim-dimensional set: the first guess; then a
    # secant in log h on the cells counted (a thin direction or the normal bins change
    # the apparent exponent), bounded by the sizes known to give too many / too few
    log_h = float(np.log(np.prod(ext[extends]) ** (1 / dim) / target ** (1 / dim)))
    previous = None                        # (log h, log cells) of the try before
    small, large = -np.inf, np.inf         # log h giving too many / too few cells
    for _ in range(_GRID_TRIES):
        labels = _cell_labels(r, lo, float(np.exp(log_h)), normal_key, n_normal)
        cells = int(labels.max()) + 1
        if accepted(cells):
            return labels
        if cells > target:
            small = max(small, log_h)
        else:
            large = min(large, log_h)
        log_cells = float(np.log(cells))
        slope = -float(dim)
        if previous is not None and log_cells != previous[1]:
            slope = (log_cells - previous[1]) / (log_h - previous[0])
            slope = min(max(slope, -3.0), -0.25)
        previous = (log_h, log_cells)
        # at most a factor 8 in h per try (a flat slope would jump far)
        log_h += float(np.clip((np.log(target) - np.log(cells)) / slope, -_MAX_STEP,
                               _MAX_STEP))
        if np.isfinite(small) and np.isfinite(large) and not small < log_h < large:
            log_h = 0.5 * (small + large)  # bisect between the two bounds
    return None


def _merge(b: np.ndarray, muc: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray,
                                                                          np.ndarray]:
    """Merged maps (12, n) and μc (n,) of the elements b (12, m), muc (m,) per label."""
    n = int(labels.max()) + 1
    iu, ju = np.triu_indices(6)
    p, q = b[:6], b[6:]
    upper = (p[iu] * p[ju] + q[iu] * q[ju]) * muc                   # (21, m): μc BᵢᵀBᵢ
    order = np.argsort(labels, kind="stable")
    starts = np.searchsorted(labels[order], np.arange(n))
    total = np.add.reduceat(upper[:, order], starts, axis=1)        # (21, n)
    mass = np.add.reduceat(muc[order], starts)
    mean = np.empty((n, 6, 6))
    mean[:, iu, ju] = (total / np.where(mass > 0, mass, 1.0)).T
    mean[:, ju, iu] = mean[:, iu, ju]
    val, vec = np.linalg.eigh(mean)                                 # ascending
    top = vec[:, :, -2:] * np.sqrt(np.maximum(val[:, None, -2:], 0.0))   # (n, 6, 2)
    return np.concatenate([top[:, :, 1].T, top[:, :, 0].T]), mass


def _coarse_jaw(b: np.ndarray, muc: np.ndarray, jaw: JawSurface, target: int
                ) -> tuple[np.ndarray, np.ndarray, bool] | None:
    """One jaw's part of the coarse model: (maps (12, n), μc (n,), merged). Its elements
    with friction only (the others add nothing to its support function), merged on
    :func:`grid_cells` when it has enough of them, else as they are; None when its grid
    misses the target (the coarse model would not be cheaper)."""
    keep = muc > 0
    b, muc = b[:, keep], muc[keep]
    cells = min(target, len(muc) // COARSE_RATIO)
    if cells < COARSE_MIN:
        return b, muc, False
    labels = grid_cells(jaw.r[keep], jaw.n[keep], cells)
    if labels is None:
        return None
    return (*_merge(b, muc, labels), True)


def coarse_model(b: np.ndarray, muc: np.ndarray, ma: int, jaws: tuple[JawSurface, JawSurface],
                 target: int = COARSE_ELEMENTS) -> CoarseModel:
    """The coarse model of the full kernel layout b (12, M), muc (M,) (jaw A's ``ma``
    elements first) of the two ``jaws`` (their element centroids and normals, EC frame);
    empty when ``target`` is 0, neither jaw is large enough to merge, or a jaw's grid
    misses the target. A jaw without friction has no elements in it (its support
    function is its normal term alone, exactly)."""
    if target <= 0:
        return CoarseModel.empty()
    parts = []
    for lo, hi, jaw in zip((0, ma), (ma, len(muc)), jaws, strict=True):
        part = _coarse_jaw(b[:, lo:hi], muc[lo:hi], jaw, target)
        if part is None:
            return CoarseModel.empty()
        parts.append(part)
    if not any(merged for _b, _m, merged in parts):
        return CoarseModel.empty()
    return CoarseModel(np.ascontiguousarray(np.concatenate([p[0] for p in parts], axis=1)),
                       np.concatenate([p[1] for p in parts]), len(parts[0][1]))
