"""Surface pair: required grasp force against analytic values; method agreement."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solver.contact import Patch, SurfacePairModel, shapes

MU = 0.5
CYL_ANALYTIC = 75 * math.sin(math.pi / 6) / (2 * MU * math.pi / 6)   # 71.620 N


@pytest.fixture(scope="module")
def flat():
    return SurfacePairModel.build(*shapes.flat_pair(), MU, n_vertices=16, n_twists=300)


@pytest.fixture(scope="module")
def cylinder():
    return SurfacePairModel.build(*shapes.cylinder_pair(), MU, n_vertices=16, n_twists=300)


def _random_wrenches(k, seed=0, force=40.0, torque=0.3):
    rng = np.random.default_rng(seed)
    w = rng.standard_normal((k, 6))
    w[:, :3] *= force
    w[:, 3:] *= torque
    return w


def test_flat_pair_75N(flat):
    # mating wrench along the jaw planes through the contact centre: f = F/(2μ)
    for method in ("exact", "exact-conic"):
        res = flat.required_force([0, 0, -75, 0, 0, 0], method)
        assert res.force == pytest.approx(75.0, rel=1e-6), method
        assert res.reason == ""
    assert flat.required_force([0, 40, 0, 0, 0, 0]).force == pytest.approx(40.0, rel=1e-6)


def test_flat_pair_tilt_taken_by_friction_couple(flat):
    # jaws 10 mm apart: 0.2 N·m about z with 40 N along y puts all 40 N on one jaw
    res = flat.required_force([0, 40, 0, 0, 0, 0.2])
    assert res.force == pytest.approx(40 / MU, rel=1e-6)
    assert min(res.jaw_forces) >= 0


def test_flat_pair_pressure_model_does_not_change_translation_capacity():
    model = SurfacePairModel.build(*shapes.flat_pair(), MU, pressure="hertz", n_twists=100)
    assert model.required_force([0, 0, -75, 0, 0, 0]).force == pytest.approx(75.0, rel=1e-6)


def test_cylinder_pair_wedge_effect(cylinder):
    res = cylinder.required_force([0, 0, -75, 0, 0, 0])
    assert CYL_ANALYTIC == pytest.approx(71.620, abs=1e-3)
    assert res.force == pytest.approx(CYL_ANALYTIC, rel=5e-3)       # not 75 N
    conic = cylinder.required_force([0, 0, -75, 0, 0, 0], "exact-conic")
    assert conic.force == pytest.approx(res.force, rel=1e-6)


def test_cylinder_converges_with_refinement():
    errors = []
    for n_theta in (3, 6, 12, 24):
        model = SurfacePairModel.build(*shapes.cylinder_pair(n_theta=n_theta, n_len=4), MU,
                                       n_twists=60, max_edge=None)
        errors.append(abs(model.required_force([0, 0, 75, 0, 0, 0]).force / CYL_ANALYTIC - 1))
    assert all(e2 < e1 for e1, e2 in zip(errors, errors[1:], strict=False))
    assert errors[-1] < 1e-3


def test_disc_pair_torsion():
    radius = 0.005
    model = SurfacePairModel.build(*shapes.disc_pair(radius), MU, n_twists=60)
    torque = 0.1
    f = model.required_force([0, 0, 0, torque, 0, 0]).force
    assert f == pytest.approx(torque / (2 * 2 / 3 * MU * radius), rel=2e-3)


def test_hull_equals_lp_and_bounds(flat, cylinder):
    for model in (flat, cylinder):
        for w in _random_wrenches(6, seed=1):
            lp = model.required_force(w, "lp").force
            highs = model.required_force(w, "lp-highs").force
            hull = model.required_force(w, "hull").force
            assert highs == pytest.approx(lp, rel=1e-6)
            socp = model.required_force(w, "socp").force
            assert hull == pytest.approx(lp, rel=1e-6)
            # vertices lie on the ellipsoid: the polytope is inside it → LP ≥ SOCP
            assert lp >= socp * (1 - 1e-6)


def test_dual_and_conic_exact_agree(cylinder, flat):
    for model in (cylinder, flat):
        for w in _random_wrenches(10, seed=2):
            a = model.required_force(w, "exact")
            b = model.required_force(w, "exact-conic")
            if math.isinf(b.force):
                assert math.isinf(a.force)
            else:
                assert a.force == pytest.approx(b.force, rel=1e-5)


def test_rigid_motion_invariance():
    pa, pb = shapes.cylinder_pair(n_theta=12, n_len=10)
    rot = Rotation.from_euler("xyz", [20, -35, 60], degrees=True).as_matrix()
    p = np.array([0.01, -0.03, 0.045])
    base = SurfacePairModel.build(pa, pb, MU, n_twists=60)
    moved = SurfacePairModel.build(pa.transformed(rot, p), pb.transformed(rot, p), MU,
                                   n_twists=60)
    np.testing.assert_allclose(moved.grasp_axis, rot @ base.grasp_axis, atol=1e-12)
    for w in _random_wrenches(5, seed=3, torque=0.1):
        force = rot @ w[:3]
        w_moved = np.concatenate([force, rot @ w[3:] + np.cross(p, force)])
        f0 = base.required_force(w).force
        f1 = moved.required_force(w_moved).force
        assert f1 == pytest.approx(f0, rel=1e-6)


def test_zero_wrench_needs_no_force(flat):
    for method in ("exact", "exact-conic", "lp", "lp-highs", "socp", "hull"):
        assert flat.required_force(np.zeros(6), method).force == 0.0


def test_frictionless_tangential_load_cannot_hold():
    model = SurfacePairModel.build(*shapes.flat_pair(), 0.0, n_twists=20)
    res = model.required_force([0, 0, -75, 0, 0, 0])
    assert math.isinf(res.force)
    assert "cannot hold" in res.reason and "μ = 0" in res.reason
    # a push along the grasp axis is held by one jaw alone, friction or not
    assert model.required_force([-30, 0, 0, 0, 0, 0]).force == pytest.approx(30.0, rel=1e-6)


def test_unresistable_direction_reported():
    # flat jaws with fixed pressure shape: a load pushing the plug along +x is taken by
    # jaw B (it pushes −x) -> finite; with μ > 0 a huge in-plane load stays finite.
    model = SurfacePairModel.build(*shapes.flat_pair(), MU, n_twists=20)
    assert math.isfinite(model.required_force([0, 1e3, 0, 0, 0, 0]).force)
    res = model.required_force([30, 0, 0, 0, 0, 0], "exact-conic")
    assert res.force == pytest.approx(30.0, rel=1e-6)


def test_required_forces_vectorised(flat):
    w = _random_wrenches(4, seed=5)
    out = flat.required_forces(w)
    assert out.shape == (4,)
    for wi, fi in zip(w, out, strict=True):
        assert fi == pytest.approx(flat.required_force(wi).force)


def test_summary_and_gws_points(cylinder):
    cylinder.hull()
    summary = cylinder.summary()
    text = json.dumps(summary)
    assert "A_normalised" in text
    assert summary["jaws"][0]["elements"] == cylinder.jaws[0].m
    assert len(summary["jaws"][0]["limit_surface"]["A_normalised"]) == 6
    assert summary["hull"]["facets"] > 0
    hull_pts = cylinder.gws_points("hull")
    exact_pts = cylinder.gws_points("exact", n_directions=200)
    assert hull_pts.shape[1] == 6 and exact_pts.shape == (200, 6)
    va, vb = cylinder.vertices()
    assert va.shape == (16, 6)


def test_given_grasp_axis_sign_is_normalised():
    pa, pb = shapes.flat_pair()
    a = SurfacePairModel.build(pa, pb, MU, grasp_axis=np.array([-1.0, 0, 0]), n_twists=20)
    np.testing.assert_allclose(a.grasp_axis, [1.0, 0, 0])


def test_patch_swap_gives_same_force(cylinder):
    pa, pb = shapes.cylinder_pair()
    swapped = SurfacePairModel.build(pb, pa, MU, n_twists=60)
    for w in _random_wrenches(3, seed=7, torque=0.1):
        assert swapped.required_force(w).force == pytest.approx(
            cylinder.required_force(w).force, rel=1e-6)


def test_accepts_plain_patch_objects():
    pa, pb = shapes.flat_pair()
    assert isinstance(pa, Patch)


def test_warm_started_sequence_matches_cold(cylinder):
    t = np.linspace(0, 1, 6)[:, None]
    wrenches = np.hstack([20 * np.sin(3 * t), 10 * np.cos(2 * t), -30 - 40 * t,
                          0.1 * np.sin(t), 0.05 * t, 0.2 * np.cos(4 * t)])
    warm = cylinder.required_forces(wrenches)
    cold = [cylinder.required_force(w, "exact-conic").force for w in wrenches]
    np.testing.assert_allclose(warm, cold, rtol=1e-5)


def test_bench_smoke():
    from solver.contact import bench

    lines = []
    # 6-D hulls over 16 vertices per jaw (133 hull vertices, ~8 000 facets; the bench's 40
    # cost ~3 s each, four of them): hull = LP over the same vertices at any count
    out = bench.run(report=lines.append, sizes=(120,), n_wrenches=3, repeats=1,
                    hull_vertices=16)
    assert out["sizes"] and out["cases"] and lines
    row = next(iter(out["sizes"].values()))
    assert row["hull_vertices"] > 100 and row["hull_vs_lp_max_rel"] < 1e-6
    assert abs(out["cases"]["cylinder 2x60 deg, 75 N axial"]["exact_vs_analytic"]) < 5e-3
    pattern = out["study_pattern"]
    assert set(pattern) == {"flat 20x16 mm", "cylinder 2x60 deg"}
    for row in pattern.values():
        assert row["solves"] == 17 and row["fallbacks"] == 0
        assert set(row["iterations"]) == {"noise", "waypoints", "N+1*", "mating-only"}
    coarse = out["coarse_start"]
    assert coarse["solves"] == 6 and coarse["max_rel_difference"] < 1e-9


def test_exact_gws_boundary_points_need_one_newton(cylinder, flat):
    # a support point of the exact GWS at 1 N lies on its boundary: supplying it needs 1 N
    rng = np.random.default_rng(4)
    for model in (cylinder, flat):
        u = rng.standard_normal((6, 6))
        u[:, 3:] /= model.length
        support = sum(np.maximum(j.support(u), 0.0) for j in model.jaws)
        np.testing.assert_allclose(np.einsum("ki,ki->k", model.exact_support_points(u), u),
                                   support, rtol=1e-10)
        pts = model.gws_points("exact", n_directions=8)
        for p in pts[::2]:
            if np.linalg.norm(p) < 1e-9:
                continue
            assert model.required_force(-p).force == pytest.approx(1.0, rel=1e-5)
