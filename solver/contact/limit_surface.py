"""The 6-D limit surface (6DLS) of Xu et al.: sampled unit twists → frictional wrenches →
6-D ellipsoid wᵀAw = 1.

Normalisation (per jaw, at 1 N jaw force): wrenches are taken about the patch's pressure
centroid c (EC axes) and scaled to ŵ = [F/F₀, T_c/(F₀L)] with F₀ = μΣcᵢ (the friction
force capacity) and L the RMS distance of the elements from c. Twists are normalised as
|[v_c, ωL]| = 1.

The fit works in the span of the samples: a flat patch has a 3-D friction set (in-plane
force and torsion), so the ellipsoid has rank k ≤ 6. It is stored as
E = {Ĺ z : |z| ≤ 1} (Ĺ 6×k, normalised; its columns are the principal semi-axes) and as
A = (ĹĹᵀ)⁺ (pseudo-inverse if k < 6).
The fit is linear least squares of yᵀA_k y = 1 over the k(k+1)/2 unique entries of A_k
(y = sample coordinates in the span), followed by projection onto positive definite
matrices (eigenvalues clipped at 1e-8·max).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.contact.blas import single_threaded_blas
from solver.contact.jaw import JawSurface


def sample_twists(jaw: JawSurface, n_twists: int, seed: int = 0) -> np.ndarray:
    """Unit twists (n, 6) [v, ω] with v at the EC origin, spread over the 5-sphere.

    Mix (normalised at the patch centroid c, length L): 40 % uniform on the 5-sphere,
    15 % pure translations, 15 % pure rotations about axes through random points of the
    patch, 30 % screws through such points with pitches log-uniform in ±[0.1L, 10L].
    """
    rng = np.random.default_rng(seed)
    c, length = jaw.centroid, patch_length(jaw)
    n1 = int(round(0.40 * n_twists))
    n2 = int(round(0.15 * n_twists))
    n3 = int(round(0.15 * n_twists))
    n4 = max(n_twists - n1 - n2 - n3, 0)
    g = rng.standard_normal((n1, 6))
    tw_c = [np.concatenate([g[:, :3], g[:, 3:] / length], axis=1)]
    v = rng.standard_normal((n2, 3))
    tw_c.append(np.concatenate([v, np.zeros((n2, 3))], axis=1))
    for k, with_pitch in ((n3, False), (n4, True)):
        w = rng.standard_normal((k, 3))
        w /= np.linalg.norm(w, axis=1, keepdims=True) * length
        q = jaw.r[rng.integers(0, jaw.m, size=k)] + 0.25 * length * rng.standard_normal((k, 3))
        vc = np.cross(w, c - q)
        if with_pitch:
            pitch = length * 10 ** rng.uniform(-1, 1, size=k) * rng.choice([-1.0, 1.0], size=k)
            vc = vc + pitch[:, None] * w
        tw_c.append(np.concatenate([vc, w], axis=1))
    tw = np.concatenate(tw_c)
    scale = np.linalg.norm(np.concatenate([tw[:, :3], tw[:, 3:] * length], axis=1), axis=1)
    tw = tw / scale[:, None]
    v_origin = tw[:, :3] - np.cross(tw[:, 3:], c)
    return np.concatenate([v_origin, tw[:, 3:]], axis=1)


def patch_length(jaw: JawSurface) -> float:
    """RMS distance (m) of the elements from the pressure centroid (area-weighted)."""
    d = jaw.r - jaw.centroid
    return float(np.sqrt((jaw.area @ (d**2).sum(axis=1)) / jaw.area.sum()))


@dataclass(frozen=True)
class LimitSurface6D:
    """Fitted 6DLS of one jaw at 1 N jaw force (see module docstring for frames)."""

    A: np.ndarray            # (6, 6) normalised ellipsoid matrix (pseudo-inverse if rank < 6)
    shape_norm: np.ndarray   # (6, k) Ĺ, normalised coordinates about the centroid
    shape: np.ndarray        # (6, k) L: friction ellipsoid {L z} in EC wrench coordinates
    rank: int
    f0: float                # N, friction capacity μΣcᵢ
    length: float            # m
    centroid: np.ndarray     # (3,) m
    fit_rms: float           # RMS of sqrt(ŵᵀAŵ) − 1 over the samples
    fit_max: float           # max |sqrt(ŵᵀAŵ) − 1|
    n_twists: int
    support_check: float     # max |−ξ·w(ξ) − μΣcᵢ|v_t,i|| / (F₀) over the samples

    def normaliser(self) -> np.ndarray:
        """Linear map (6, 6) from normalised centroid wrenches to EC wrenches."""
        m = np.eye(6)
        m[3:, :3] = _skew(self.centroid)
        return m @ np.diag([self.f0] * 3 + [self.f0 * self.length] * 3)

    def support(self, u: np.ndarray) -> np.ndarray:
        """Support function |Lᵀu| of the friction ellipsoid (EC wrench space), u (k, 6)."""
        return np.linalg.norm(np.atleast_2d(u) @ self.shape, axis=1)

    def to_dict(self) -> dict:
        return {"A_normalised": self.A.tolist(), "rank": self.rank, "F0_N": self.f0,
                "length_m": self.length, "centroid_m": self.centroid.tolist(),
                "fit_rms": self.fit_rms, "fit_max": self.fit_max, "n_twists": self.n_twists,
                "support_check": self.support_check,
                "normalisation": "w_hat = [F/F0, T_centroid/(F0*L)], friction only"}


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def fit_limit_surface(jaw: JawSurface, n_twists: int = 600, seed: int = 0,
                      twists: np.ndarray | None = None) -> tuple[LimitSurface6D, np.ndarray,
                                                                  np.ndarray]:
    """Sample twists, compute frictional wrenches and fit the 6DLS ellipsoid.

    Returns (limit surface, twists (k, 6), wrenches (k, 6) in EC coordinates).
    """
    with single_threaded_blas():
        return _fit(jaw, n_twists, seed, twists)


def _fit(jaw: JawSurface, n_twists: int, seed: int,
         twists: np.ndarray | None) -> tuple[LimitSurface6D, np.ndarray, np.ndarray]:
    tw = sample_twists(jaw, n_twists, seed) if twists is None else np.atleast_2d(twists)
    w, slip = jaw.friction_and_dissipation(tw)
    length = patch_length(jaw)
    f0 = jaw.mu * jaw.total_normal
    centroid = jaw.centroid
    dissipation = -np.einsum("ki,ki->k", tw, w)
    check = float(np.max(np.abs(dissipation - slip))) / max(f0, 1e-300) if f0 > 0 else 0.0
    if f0 <= 0:
        return (LimitSurface6D(np.zeros((6, 6)), np.zeros((6, 0)), np.zeros((6, 0)), 0, 0.0,
                               length, centroid, 0.0, 0.0, len(tw), check), tw, w)
    wc = w.copy()
    wc[:, 3:] = w[:, 3:] - np.cross(centroid, w[:, :3])
    what = np.concatenate([wc[:, :3] / f0, wc[:, 3:] / (f0 * length)], axis=1)
    _, sv, vt = np.linalg.svd(what, full_matrices=False)
    k = int(np.sum(sv > 1e-6 * sv[0]))
    basis = vt[:k].T                                     # (6, k)
    y = what @ basis                                     # (K, k)
    iu = np.triu_indices(k)
    factor = np.where(iu[0] == iu[1], 1.0, 2.0)
    design = y[:, iu[0]] * y[:, iu[1]] * factor
    coef, *_ = np.linalg.lstsq(design, np.ones(len(y)), rcond=None)
    ak = np.zeros((k, k))
    ak[iu] = coef
    ak = ak + np.triu(ak, 1).T
    ev, evec = np.linalg.eigh(ak)
    ev = np.clip(ev, 1e-8 * max(ev.max(), 1e-300), None)
    ak = (evec * ev) @ evec.T
    resid = np.sqrt(np.einsum("ki,ij,kj->k", y, ak, y)) - 1.0
    shape_k = evec / np.sqrt(ev)                          # principal semi-axes (columns)
    shape_norm = basis @ shape_k
    a_full = basis @ ak @ basis.T
    ls = LimitSurface6D(a_full, shape_norm, np.zeros((6, k)), k, f0, length, centroid,
                        float(np.sqrt(np.mean(resid**2))), float(np.max(np.abs(resid))),
                        len(tw), check)
    ls = LimitSurface6D(**{**ls.__dict__, "shape": ls.normaliser() @ shape_norm})
    return ls, tw, w
