"""The coarse element model the exact solver's cold solves start from."""

from __future__ import annotations

import numpy as np
import pytest

from solver.contact import cases, shapes
from solver.contact.coarse import COARSE_MIN, COARSE_RATIO, coarse_model, grid_cells
from solver.contact.exact import DualExactSolver


def _support(b: np.ndarray, muc: np.ndarray, ma: int, normals: np.ndarray,
             u: np.ndarray) -> np.ndarray:
    """Each jaw's support value hⱼ(u) = Nⱼ·u + Σ μcᵢ|Bᵢu| (2,) in the kernel's layout."""
    z0, z1 = u @ b[:6], u @ b[6:]
    fr = muc * np.hypot(z0, z1)
    return normals @ u + np.array([fr[:ma].sum(), fr[ma:].sum()])


@pytest.mark.parametrize("target", [20, 60, 150])
def test_grid_cells_hit_the_target_on_a_surface(target):
    pa, _ = shapes.cylinder_pair(n_theta=40, n_len=60)
    labels = grid_cells(pa.centroids, pa.normals, target)
    cells = labels.max() + 1
    assert set(np.unique(labels)) == set(range(cells))     # dense labels
    assert 0.75 * target <= cells <= 1.33 * target


def test_grid_cells_of_coincident_points_are_one_cell_per_normal_bin():
    n = np.tile([0.0, 0.0, 1.0], (7, 1))
    assert np.array_equal(grid_cells(np.ones((7, 3)), n, 10), np.zeros(7, int))
    n[4:] = [0.0, 1.0, 0.0]
    labels = grid_cells(np.ones((7, 3)), n, 10)
    assert sorted(set(labels)) == [0, 1]
    assert len(set(labels[:4])) == 1 and len(set(labels[4:])) == 1


def test_the_flanks_of_a_ridge_are_not_merged():
    case = next(cases.cases(("V-groove 45 deg",), mus=(0.5,)))
    for jaw in case.jaws:
        labels = grid_cells(jaw.r, jaw.n, 40)
        for cell in range(labels.max() + 1):
            normals = jaw.n[labels == cell]
            assert np.abs(normals - normals[0]).max() < 1e-9


@pytest.mark.parametrize("geometry", ["arc 60 deg", "V-groove 45 deg", "HV50 SP1",
                                      "sphere cap 30 deg"])
def test_coarse_model_keeps_the_friction_mass_and_approximates_the_support(geometry):
    """Merging keeps each jaw's Σ μc and its normal wrench; the support values of the
    merged jaws' friction is within a few per cent of the full model's (a start, not an
    answer: the full model certifies the result)."""
    case = next(cases.cases((geometry,), mus=(0.5,)))
    dual = DualExactSolver(case.jaws)
    coarse = coarse_model(dual._kb, dual.muc, dual.ma, case.jaws, 40)
    assert coarse.size > 0 and 0 < coarse.ma < coarse.size
    assert coarse.muc[:coarse.ma].sum() == pytest.approx(dual.muc[:dual.ma].sum(), rel=1e-12)
    assert coarse.muc[coarse.ma:].sum() == pytest.approx(dual.muc[dual.ma:].sum(), rel=1e-12)
    rng = np.random.default_rng(1)
    worst = 0.0
    for u in rng.standard_normal((200, 6)):
        full = _support(dual._kb, dual.muc, dual.ma, dual.normals, u)
        merged = _support(coarse.b, coarse.muc, coarse.ma, dual.normals, u)
        friction = _support(dual._kb, dual.muc, dual.ma, 0 * dual.normals, u)
        worst = max(worst, float(np.max(np.abs(merged - full) / friction)))
    assert worst < 0.05, worst


def test_merging_does_not_depend_on_the_elements_tangent_bases():
    """BᵢᵀBᵢ is the same for any tangent basis of element i: rotating every element's
    basis by its own angle leaves the merged model's support function unchanged."""
    case = next(cases.cases(("arc 90 deg",), mus=(0.5,)))
    dual = DualExactSolver(case.jaws)
    theta = np.random.default_rng(2).uniform(0, 2 * np.pi, dual.m)
    c, s = np.cos(theta), np.sin(theta)
    b0, b1 = dual._kb[:6], dual._kb[6:]
    turned = np.concatenate([c * b0 - s * b1, s * b0 + c * b1])
    one = coarse_model(dual._kb, dual.muc, dual.ma, case.jaws, 30)
    two = coarse_model(turned, dual.muc, dual.ma, case.jaws, 30)
    for u in np.random.default_rng(3).standard_normal((20, 6)):
        np.testing.assert_allclose(_support(one.b, one.muc, one.ma, dual.normals, u),
                                   _support(two.b, two.muc, two.ma, dual.normals, u),
                                   rtol=1e-10)


def test_small_or_frictionless_jaws_get_no_coarse_model():
    small = next(cases.cases(("flat 20x10 mm",), mus=(0.5,)))
    dual = DualExactSolver(small.jaws)
    jaws = small.jaws
    assert coarse_model(dual._kb, dual.muc, dual.ma, jaws, 0).size == 0
    enough = COARSE_MIN * COARSE_RATIO
    assert (coarse_model(dual._kb, dual.muc, dual.ma, jaws).size == 0) == (
        min(dual.ma, dual.m - dual.ma) < enough)
    assert coarse_model(dual._kb, 0 * dual.muc, dual.ma, jaws).size == 0
