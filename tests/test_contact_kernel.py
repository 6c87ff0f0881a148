"""Compiled exact solver: against clarabel on the broad case set, bounds, warm batches."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.contact import cases, shapes
from solver.contact.exact import ConicExactSolver, DualExactSolver, characteristic_length
from solver.contact.pair import SurfacePairModel, build_jaws

PER_CASE = 7          # 10 geometries x 3 friction values x 7 loads = 210 wrenches


@pytest.fixture(scope="module")
def comparisons():
    """(case name, compiled solution, clarabel force) for every load of every case."""
    out = []
    for k, case in enumerate(cases.cases()):
        length = characteristic_length(case.jaws)
        dual = DualExactSolver(case.jaws, length)
        conic = ConicExactSolver(case.jaws, length, tol=1e-12)
        for w in cases.loads(PER_CASE, seed=k):
            out.append((case.name, w, dual.solve(-w), conic.solve(-w)))
    return out


def test_compiled_equals_clarabel_and_never_below(comparisons):
    assert len(comparisons) >= 200
    checked = 0
    for name, w, sol, ref in comparisons:
        if not np.isfinite(ref.force):
            assert not sol.certified or not np.isfinite(sol.force), (name, w)
            continue
        if not sol.certified:            # the pair model hands these to clarabel
            continue
        rel = sol.force / ref.force - 1
        assert abs(rel) <= 1e-6, (name, w, sol.force, ref.force)
        assert rel >= -1e-9, (name, w, sol.force, ref.force)
        checked += 1
    assert checked >= 0.95 * len(comparisons)


def test_jaw_wrenches_balance_the_load(comparisons):
    for name, w, sol, _ref in comparisons:
        if not sol.certified:
            continue
        # the jaws' wrenches are of the order of the grasp force: balance to rounding level
        resid = sol.jaw_wrenches.sum(axis=0) + w
        assert np.abs(resid[:3]).max() <= 1e-8 * sol.force, (name, w, resid)
        assert np.abs(resid[3:]).max() <= 1e-8 * sol.force * 0.05, (name, w, resid)
        # each jaw's normal scale lies in [0, f]
        assert np.all(sol.jaw_forces >= -1e-9 * sol.force), (name, sol.jaw_forces)
        assert np.all(sol.jaw_forces <= sol.force * (1 + 1e-9)), (name, sol.jaw_forces)


def test_bracket_is_certified_and_safe():
    model = SurfacePairModel.build(*shapes.cylinder_pair(), 0.5, n_vertices=16, n_twists=300)
    dual = model._get("dual")
    for w in cases.loads(20, seed=3):
        sol = dual.solve(-w)
        assert sol.certified
        f_low = sol.force * (1 - sol.gap)
        # the returned value is the upper end of the bracket [1/H(u), 1/nu]
        assert sol.force >= f_low
        # the lower bound is rigorous: 1/H(u) at the returned dual direction
        u = sol.dual / (sol.dual @ _unit(-w, model.length))
        h = sum(max(v, 0.0) for v in (j.support(_phys(u, model.length))[0] for j in model.jaws))
        assert sol.force >= np.linalg.norm(_scaled(-w, model.length)) / h * (1 - 1e-12)


def test_warm_batch_equals_cold_solves_and_numpy_reference():
    model = SurfacePairModel.build(*shapes.cylinder_pair(), 0.5, n_vertices=16, n_twists=300)
    dual = model._get("dual")
    t = np.linspace(0, 1, 12)[:, None]
    traj = np.hstack([20 * np.sin(3 * t), 10 * np.cos(2 * t), -30 - 40 * t,
                      0.1 * np.sin(t), 0.05 * t, 0.2 * np.cos(4 * t)])
    warm = dual.solve_batch(-traj)
    cold = [dual.solve(-w) for w in traj]
    ref = [dual.solve_numpy(-w) for w in traj[:4]]
    assert all(s.certified for s in warm + cold)
    np.testing.assert_allclose([s.force for s in warm], [s.force for s in cold], rtol=1e-9)
    np.testing.assert_allclose([s.force for s in warm[:4]], [s.force for s in ref], rtol=3e-6)
    # warm starts save most of the iterations of a cold start from x̂ along a trajectory
    from_x = DualExactSolver(model.jaws, model.length, coarse_elements=0)
    cold_x = [from_x.solve(-w) for w in traj]
    assert all(s.coarse_iterations == 0 for s in cold_x)
    assert np.mean([s.iterations for s in warm[1:]]) < 0.6 * np.mean(
        [s.iterations for s in cold_x[1:]])


def test_cold_solves_start_from_the_coarse_model():
    """A cold solve first minimises the dual on the coarse model (120 merged elements per
    jaw here): the full model then needs a few active-set Newton steps instead of the
    12-14 of the continuation from x̂, and the answer is the same to rounding level (both
    are certified optima of the same problem)."""
    n_theta, n_len = 23, 44                                   # 2 024 elements per jaw
    model = SurfacePairModel.build(*shapes.cylinder_pair(n_theta=n_theta, n_len=n_len), 0.5,
                                   max_edge=None, n_vertices=16, n_twists=50)
    dual = model._get("dual")
    from_x = DualExactSolver(model.jaws, model.length, coarse_elements=0)
    assert dual.coarse().ma >= 75 and dual.coarse().size - dual.coarse().ma >= 75
    assert from_x.coarse().size == 0
    new, old = [], []
    for w in cases.loads(12, seed=5):
        new.append(dual.solve(-w))
        old.append(from_x.solve(-w))
        assert new[-1].certified and old[-1].certified
        assert new[-1].force == pytest.approx(old[-1].force, rel=1e-9)
        assert new[-1].coarse_iterations > 0 and old[-1].coarse_iterations == 0
    assert np.median([s.iterations for s in new]) <= 5
    assert np.median([s.iterations for s in old]) >= 10


def test_per_jaw_friction():
    # torsion about the grasp axis is carried by both jaws' friction: f ∝ 1 / (μ_A + μ_B)
    pa, pb = shapes.flat_pair()
    w = [0, 0, 0, 0.5, 0, 0]
    both = SurfacePairModel.build(pa, pb, 0.5, n_vertices=16, n_twists=300)
    f_both = both.required_force(w).force
    for mu_b in (0.0, 0.25):
        mixed = SurfacePairModel.build(pa, pb, 0.5, mu_b=mu_b, n_vertices=16, n_twists=300)
        expected = f_both * 1.0 / (0.5 + mu_b)
        assert mixed.required_force(w).force == pytest.approx(expected, rel=1e-8)
        assert mixed.required_force(w, "exact-conic").force == pytest.approx(expected,
                                                                             rel=1e-6)
        assert mixed.summary()["mu_b"] == mu_b
        assert mixed.jaws[1].mu == mu_b


def _scaled(w, length):
    w = np.array(w, float)
    w[3:] /= length
    return w


def _unit(w, length):
    s = _scaled(w, length)
    return s / np.linalg.norm(s)


def _phys(u, length):
    """Scaled dual direction → the direction pairing with physical [F, T]."""
    u = np.array(u, float)
    u[3:] /= length
    return u[None]


def _friction_wrenches_numpy(jaw, twists, step):
    """The numpy formula the compiled 6DLS sampling replaced (solver/contact/_jaw_kernel),
    ``step`` twists at a time."""
    jac = jaw.point_velocity_map()
    out = []
    for s in range(0, len(twists), step):
        vel = (twists[s:s + step] @ jac).reshape(-1, jaw.m, 3)
        n = jaw.n[None]
        vt = vel - (vel * n).sum(axis=2)[..., None] * n
        nrm = np.sqrt((vt * vt).sum(axis=2))
        tiny = 1e-14 * (1.0 + nrm.max())
        scale = np.where(nrm > tiny, jaw.mu * jaw.c / np.maximum(nrm, tiny), 0.0)
        out.append(-(vt * scale[..., None]).reshape(len(vel), -1) @ jac.T)
    return np.concatenate(out)


def _slip_support_numpy(jaw, twists):
    vel = (twists @ jaw.point_velocity_map()).reshape(len(twists), jaw.m, 3)
    vn = (vel * jaw.n[None]).sum(axis=2)
    return jaw.mu * np.sqrt(np.clip((vel * vel).sum(axis=2) - vn**2, 0.0, None)) @ jaw.c


def test_compiled_6dls_sampling_is_bit_identical_to_numpy():
    """The compiled element loops of the 6DLS fit give the very bits of the numpy formulas
    (same operations in the same order), on curved and flat jaws, both pressure models,
    with a zero twist (no slip anywhere) and pure axis twists among the samples."""
    from solver.contact.limit_surface import sample_twists
    from solver.contact.pair import build_jaws

    jaws = []
    for pa, pb in (shapes.cylinder_pair()[:2], shapes.flat_pair()[:2],
                   shapes.v_groove_pair()[:2]):
        for pressure in ("uniform", "hertz"):
            jaws += build_jaws(pa, pb, 0.4, pressure)[1:]
    for k, jaw in enumerate(jaws):
        tw = np.concatenate([sample_twists(jaw, 300, k), np.zeros((1, 6)), np.eye(6)])
        assert np.array_equal(jaw.friction_wrenches(tw),
                              _friction_wrenches_numpy(jaw, tw, len(tw)))
        assert np.array_equal(jaw.friction_wrenches(tw, chunk=40 * jaw.m),
                              _friction_wrenches_numpy(jaw, tw, 40))
        assert np.array_equal(jaw.slip_support(tw), _slip_support_numpy(jaw, tw))


@pytest.mark.parametrize("along_axis", [0.0, 1e-5])
def test_flat_parallel_jaws_take_the_warm_start_directly(along_axis):
    """Two parallel flat jaws, both at the full force: their dual objective is linear along
    a direction of the constraint plane (the translation along the jaw normal, beside u
    itself). With no load along the grasp axis (a planar load) the dual optima form a
    segment and the active-set Newton's matrix is singular; with a small load along it
    the optimum is the segment's end, one jaw at its kink. Either way the active-set
    Newton converges from the previous waypoint's optimum (it used to fail there, and
    every warm start fell back to the smoothing continuation), and the answers are
    clarabel's."""
    from solver.contact import _exact_kernel as kernel
    from solver.contact.bench import _study_batch
    from solver.contact.conic import scaled

    _, ja, jb = build_jaws(*shapes.flat_pair(b=0.016, na=10, nb=8), 0.5, "uniform")
    dual = DualExactSolver((ja, jb))
    conic = ConicExactSolver((ja, jb), dual.length, tol=1e-12)
    ext = _study_batch(0)[4:-2]                      # the waypoints: no load along x
    ext[:, 0] = along_axis * np.linalg.norm(ext[:, :3], axis=1)
    sols = dual.solve_batch(-ext)
    assert all(s.certified for s in sols)
    for s, w in zip(sols, ext, strict=True):
        rel = s.force / conic.solve(-w).force - 1
        assert -1e-9 <= rel <= 1e-8, (w, s.force, rel)
    xs = scaled(-ext, dual.length)
    unit = xs / np.linalg.norm(xs, axis=1)[:, None]
    work = kernel.workspace(dual.m)
    accepted = 0
    for k in range(1, len(ext)):
        prev = sols[k - 1]
        zb = np.empty((6, 5))
        kernel._complement_basis(unit[k], zb)
        u0 = prev.dual / (prev.dual @ unit[k])
        out_u, out_jw, info = np.zeros(6), np.zeros((2, 6)), np.zeros(8)
        accepted += kernel._polish(unit[k], zb, u0, prev.jaw_forces / prev.force,
                                   dual._params[kernel.P_DELTA_POLISH], dual._params,
                                   dual.normals, dual._kb, dual.muc, dual.ma, work[1],
                                   out_u, out_jw, info)
    assert accepted == len(ext) - 1


def test_batch_rows_zero_finite_and_cannot_hold():
    """One batch with a zero wrench, a holdable one and one frictionless jaws cannot hold:
    the rows come back as a certified zero, the single solve's answer and an uncertified
    infinite force (the caller's conic fallback then decides)."""
    _, ja, jb = build_jaws(*shapes.flat_pair(na=6, nb=4), 0.0, "uniform")
    dual = DualExactSolver((ja, jb))
    squeeze = np.array([-30.0, 0.0, 0.0, 0.0, 0.0, 0.0])      # along the grasp axis
    lateral = np.array([0.0, 0.0, 20.0, 0.0, 0.0, 0.0])       # needs friction
    zero, held, slips = dual.solve_batch(np.stack([np.zeros(6), squeeze, lateral]))
    assert zero.status == "zero wrench" and zero.force == 0.0 and zero.certified
    alone = dual.solve(squeeze)
    assert held.certified and held.force == pytest.approx(alone.force, rel=1e-12)
    np.testing.assert_allclose(held.jaw_wrenches.sum(axis=0), squeeze, atol=1e-9)
    assert math.isinf(slips.force) and not slips.certified
