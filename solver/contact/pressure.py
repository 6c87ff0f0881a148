"""Pressure distributions over a patch (shape only; normalised in :mod:`jaw`).

- ``"uniform"``: constant pressure.
- ``"hertz"``: elliptical (Hertzian) profile p ∝ sqrt(1 − r²), r² = (s₁/a₁)² + (s₂/a₂)²,
  where s₁, s₂ are coordinates of the element centroid along the patch's two principal
  directions (area-weighted PCA about the patch centroid) and a₁, a₂ the patch's
  half-extents along them (from its vertices). The profile vanishes at the patch's
  extreme points along the principal axes.
"""

from __future__ import annotations

import numpy as np

from solver.errors import InputError
from solver.formats import PRESSURE_MODELS


def principal_axes(points: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weighted centroid and principal directions (rows, largest spread first)."""
    w = weights / weights.sum()
    c = w @ points
    d = points - c
    cov = (d * w[:, None]).T @ d
    evals, evecs = np.linalg.eigh(cov)
    order = np.argsort(evals)[::-1]
    return c, evecs[:, order].T


def pressure_shape(model: str, centroids: np.ndarray, areas: np.ndarray,
                   vertices: np.ndarray, field: str = "pressure") -> np.ndarray:
    """Relative pressure per element (m,), max 1; the caller normalises it."""
    if model == "uniform":
        return np.ones(len(centroids))
    if model == "hertz":
        c, axes = principal_axes(centroids, areas)
        a = np.abs((vertices - c) @ axes[:2].T).max(axis=0)
        if np.any(a <= 0):
            raise InputError("hertz pressure needs a two-dimensional patch", field=field)
        s = (centroids - c) @ axes[:2].T / a
        p = np.sqrt(np.clip(1.0 - (s**2).sum(axis=1), 0.0, None))
        if p.max() <= 0:
            raise InputError("hertz pressure vanishes on every element", field=field)
        return p / p.max()
    raise InputError(f"unknown pressure model {model!r}; use one of {PRESSURE_MODELS}",
                     field=field)
