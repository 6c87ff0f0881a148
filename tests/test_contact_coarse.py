"""The coarse element model the exact solver's cold solves start from."""

from __future__ import annotations

import numpy as np
import pytest

from solver.contact import cases, shapes
from solver.contact.coarse import COARSE_MIN, COARSE_RATIO, coarse_model, grid_cells
from solver.contact.exact import ConicExactSolver, DualExactSolver
from solver.contact.pair import build_jaws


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


def _flat_jaws(na_a: int, na_b: int, mu: float = 0.5, mu_b: float | None = None):
    """Facing flat jaws with na × na/2 grid cells (2 triangles each) on jaw A / jaw B."""
    big_a, _ = shapes.flat_pair(na=na_a, nb=na_a // 2)
    _, small_b = shapes.flat_pair(na=na_b, nb=na_b // 2)
    _, ja, jb = build_jaws(big_a, small_b, mu, "uniform", mu_b=mu_b)
    return ja, jb


def test_small_jaws_get_no_coarse_model_and_zero_target_turns_it_off():
    jaws = _flat_jaws(6, 6)                                     # 36 elements per jaw
    assert min(j.m for j in jaws) < COARSE_MIN * COARSE_RATIO
    dual = DualExactSolver(jaws)
    assert dual.coarse().size == 0
    big = DualExactSolver(_flat_jaws(20, 20))
    assert big.coarse().size > 0
    assert coarse_model(big._kb, big.muc, big.ma, big._jaws, 0).size == 0
    assert DualExactSolver(big._jaws, coarse_elements=0).coarse().size == 0


def test_a_small_jaw_enters_the_coarse_model_unmerged():
    """A 400-element jaw A against a 36-element jaw B: A is merged, B's elements enter as
    they are (its support function exactly), and a cold solve still starts there."""
    ja, jb = _flat_jaws(20, 6)
    dual = DualExactSolver((ja, jb))
    coarse = dual.coarse()
    assert 0 < coarse.ma < ja.m and coarse.size - coarse.ma == jb.m
    np.testing.assert_array_equal(coarse.b[:, coarse.ma:], dual._kb[:, dual.ma:])
    sol = dual.solve(np.array([-20.0, 0.0, 10.0, 0.01, 0.0, 0.0]))
    assert sol.certified and sol.coarse_iterations > 0


def test_a_frictionless_jaw_has_no_coarse_elements():
    """μ_B = 0: jaw B's support function is its normal term alone, in both models."""
    ja, jb = _flat_jaws(20, 20, mu=0.5, mu_b=0.0)
    dual = DualExactSolver((ja, jb))
    coarse = dual.coarse()
    assert coarse.size == coarse.ma > 0
    assert coarse_model(dual._kb, 0 * dual.muc, dual.ma, (ja, jb)).size == 0
    # 5 N along z from jaw A's friction alone, with the torque its offset from the
    # origin (x = −5 mm) gives: λ_A = 5 N / 0.5
    w = np.array([0.0, 0.0, 5.0, 0.0, 0.025, 0.0])
    ref = ConicExactSolver((ja, jb), dual.length, tol=1e-12).solve(w)
    sol = dual.solve(w)
    assert sol.certified and sol.coarse_iterations > 0
    assert sol.force == pytest.approx(ref.force, rel=1e-6)
    assert sol.force == pytest.approx(10.0, rel=1e-9)


def test_elements_without_normal_force_are_left_out():
    """With a Hertz pressure the rim elements carry no normal force (μc = 0): they add
    nothing to a support function and take no coarse cell."""
    case = next(cases.cases(("arc 60 deg",), mus=(0.5,)))
    pa, pb = case.patches
    _, ja, jb = build_jaws(pa, pb, 0.5, "hertz")
    dual = DualExactSolver((ja, jb))
    assert np.any(dual.muc == 0)
    coarse = dual.coarse()
    assert coarse.size > 0 and np.all(coarse.muc > 0)
    assert coarse.muc.sum() == pytest.approx(dual.muc.sum(), rel=1e-12)


def test_grid_cells_gives_up_when_the_normals_alone_split_too_much():
    rng = np.random.default_rng(4)
    n = rng.standard_normal((500, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    r = np.zeros((500, 3))
    r[:, 0] = np.linspace(0, 1, 500)
    assert grid_cells(r, n, 10) is None
    labels = grid_cells(r, np.tile([0.0, 0.0, 1.0], (500, 1)), 10)
    assert labels is not None and 7 <= labels.max() + 1 <= 13


def test_grid_cells_hit_the_target_on_a_thin_strip():
    """A strip 20 mm × 0.1 µm of 100 × 1 cells: the thin direction counts as an extent,
    so the first guess is far off; the secant in log h still meets the target."""
    from solver.contact.patches import Patch

    v, f = shapes.rectangle(0.02, 1e-7, centre=(0, 0, 0), normal=(0, 0, 1), na=100, nb=1,
                            u_dir=(1, 0, 0))
    strip = Patch.from_arrays(v, f, "strip")
    labels = grid_cells(strip.centroids, strip.normals, 40)
    assert labels is not None and 30 <= labels.max() + 1 <= 53


def test_cell_labels_of_far_apart_points_do_not_overflow():
    """1e8 cubes per axis (1e24 in all) cannot be one int64 index: the cubes are then
    numbered as rows; distinct cubes keep distinct labels."""
    from solver.contact.coarse import _cell_labels

    r = np.array([[0.0, 0.0, 0.0], [1e7, 1e7, 1e7], [1e7, 0.0, 0.0], [1e7, 0.0, 0.0]])
    labels = _cell_labels(r, r.min(axis=0), 0.1, np.zeros(4, np.int64), 125)
    assert sorted(set(labels)) == [0, 1, 2] and labels[2] == labels[3]
    assert len({labels[0], labels[1], labels[2]}) == 3
