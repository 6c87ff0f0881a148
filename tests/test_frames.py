import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from solver.frames import Pose, slerp_rotation, transport_twist, transport_wrench

finite = st.floats(min_value=-10, max_value=10, allow_nan=False)
vec3 = st.tuples(finite, finite, finite)
vec6 = st.tuples(*[finite] * 6)
quat = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 4).filter(
    lambda q: np.linalg.norm(q) > 0.1)


def pose_from(p, q) -> Pose:
    return Pose.from_quat_wxyz(p, q)


def test_rpy_convention_is_extrinsic_xyz():
    roll, pitch, yaw = 0.3, -0.4, 1.1
    P = Pose.from_rpy([0, 0, 0], [roll, pitch, yaw])
    Rx = Rotation.from_rotvec([roll, 0, 0]).as_matrix()
    Ry = Rotation.from_rotvec([0, pitch, 0]).as_matrix()
    Rz = Rotation.from_rotvec([0, 0, yaw]).as_matrix()
    np.testing.assert_allclose(P.rotation, Rz @ Ry @ Rx, atol=1e-14)
    np.testing.assert_allclose(P.rpy(), [roll, pitch, yaw], atol=1e-12)


def test_quat_wxyz_order():
    P = Pose.from_quat_wxyz([0, 0, 0], [np.cos(0.25), 0, 0, np.sin(0.25)])  # 0.5 rad about z
    np.testing.assert_allclose(P.rotation, Pose.rot_z(0.5).rotation, atol=1e-14)
    np.testing.assert_allclose(P.quat_wxyz(), [np.cos(0.25), 0, 0, np.sin(0.25)], atol=1e-14)


def test_spec_formula_by_hand():
    # B rotated 90° about z and shifted by p: a force along x_B is along y_A.
    P = Pose(Pose.rot_z(np.pi / 2).rotation, [1.0, 0.0, 0.0])
    w = transport_wrench(P, [1.0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(w, [0, 1, 0, 0, 0, 1], atol=1e-14)  # T = p × F = x × y = z


@given(vec3, quat, vec6)
def test_transport_there_and_back_is_identity(p, q, w):
    P = pose_from(p, q)
    back = transport_wrench(P.inverse(), transport_wrench(P, w))
    np.testing.assert_allclose(back, w, atol=1e-9)


@given(vec3, quat, vec3, quat, vec6)
@settings(max_examples=50)
def test_transport_composes(p1, q1, p2, q2, w):
    A, B = pose_from(p1, q1), pose_from(p2, q2)
    np.testing.assert_allclose(transport_wrench(A @ B, w),
                               transport_wrench(A, transport_wrench(B, w)), atol=1e-8)


@given(vec3, quat, vec6, vec6)
def test_power_is_frame_invariant(p, q, w, t):
    P = pose_from(p, q)
    power_b = np.dot(w, t)
    power_a = np.dot(transport_wrench(P, w), transport_twist(P, t))
    assert abs(power_a - power_b) <= 1e-9 * (1 + np.abs(w).sum() * np.abs(t).sum() * 20)


@given(vec3, quat)
def test_inverse(p, q):
    P = pose_from(p, q)
    assert (P @ P.inverse()).is_close(Pose.identity(), atol=1e-12)
    pts = np.random.default_rng(0).normal(size=(5, 3))
    np.testing.assert_allclose(P.inverse().apply(P.apply(pts)), pts, atol=1e-9)


def test_slerp_constant_rate():
    Ra, Rb = Pose.rot_x(0.2).rotation, Pose.from_rpy([0, 0, 0], [1.0, -0.5, 2.0]).rotation
    Rs = slerp_rotation(Ra, Rb, np.linspace(0, 1, 5))
    np.testing.assert_allclose(Rs[0], Ra, atol=1e-12)
    np.testing.assert_allclose(Rs[-1], Rb, atol=1e-12)
    steps = [Rotation.from_matrix(Rs[i].T @ Rs[i + 1]).magnitude() for i in range(4)]
    np.testing.assert_allclose(steps, steps[0], rtol=1e-9)


def test_skew_is_the_cross_product_for_single_and_batched_vectors():
    import numpy as np

    from solver.frames import skew

    rng = np.random.default_rng(3)
    v, a = rng.normal(size=3), rng.normal(size=3)
    assert np.allclose(skew(v) @ a, np.cross(v, a))
    V, A = rng.normal(size=(4, 5, 3)), rng.normal(size=(4, 5, 3))
    S = skew(V)
    assert S.shape == (4, 5, 3, 3)
    assert np.allclose(np.einsum("...ij,...j->...i", S, A), np.cross(V, A))
    assert np.allclose(S, -np.swapaxes(S, -1, -2))


def test_rot_x_pi_constant_is_bit_identical_to_scipy():
    from solver.frames import ROT_X_PI

    assert np.array_equal(ROT_X_PI.rotation, Pose.rot_x(math.pi).rotation)
    assert np.array_equal(ROT_X_PI.position, np.zeros(3))


def _scipy_quat_pose(q):
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return Rotation.from_quat([x, y, z, w]).as_matrix()


def test_rpy_and_quaternion_poses_are_scipys_matrices():
    """Pose.from_rpy / from_quat_wxyz do SciPy's arithmetic without importing it (a run
    whose contact models are cached loads no scipy.spatial): the same matrices, bit for bit
    with SciPy 1.17 (asserted to 2 ulps of 1, so that another SciPy's rounding passes), on
    random angles and quaternions, on the right angles scenarios use, and on the samples'
    poses; each is a rotation (orthonormal, det +1) to round-off."""
    rng = np.random.default_rng(7)
    quarter = [0.0, math.pi / 2, -math.pi / 2, math.pi, math.pi / 4, math.radians(30)]
    angles = np.concatenate([rng.uniform(-7, 7, (3000, 3)), rng.choice(quarter, (500, 3))])
    for a in angles:
        R = Pose.from_rpy([0, 0, 0], a).rotation
        assert np.max(np.abs(R - Rotation.from_euler("xyz", a).as_matrix())) <= 4.5e-16
    worst = 0.0
    for q in rng.normal(size=(3000, 4)):
        R = Pose.from_quat_wxyz([0, 0, 0], q).rotation
        worst = max(worst, float(np.max(np.abs(R - _scipy_quat_pose(q)))))
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-15) and np.linalg.det(R) > 0
    assert worst <= 4.5e-16
    from pathlib import Path

    from solver.errors import InputError
    from solver.scenario import load_scenario

    specs = []
    for toml in sorted(Path(__file__).parent.parent.glob("samples/*/*.toml")):
        try:
            specs += _pose_specs(load_scenario(toml))
        except InputError:  # the sweep spec is not a scenario
            continue
    assert len(specs) > 20
    for spec in specs:
        want = (_scipy_quat_pose(spec.quat_wxyz) if spec.quat_wxyz is not None
                else Rotation.from_euler("xyz", spec.rpy or (0, 0, 0)).as_matrix())
        assert np.array_equal(spec.pose().rotation, want)


def _pose_specs(obj) -> list:
    """Every PoseSpec in a scenario's dataclass tree."""
    import dataclasses

    from solver.scenario.model import PoseSpec

    if isinstance(obj, PoseSpec):
        return [obj]
    if dataclasses.is_dataclass(obj):
        return [s for f in dataclasses.fields(obj) for s in _pose_specs(getattr(obj, f.name))]
    if isinstance(obj, tuple | list):
        return [s for x in obj for s in _pose_specs(x)]
    if isinstance(obj, dict):
        return [s for x in obj.values() for s in _pose_specs(x)]
    return []


def _rotvec_cases(rng) -> np.ndarray:
    """Rotation vectors where the conversions branch or lose digits: general, below the
    Taylor threshold (1e-3 rad), close to π, about one axis, and zero."""
    unit = rng.normal(size=(1200, 3))
    unit /= np.linalg.norm(unit, axis=1)[:, None]
    angles = np.concatenate([rng.uniform(0, math.pi, 300), rng.uniform(0, 2e-3, 300),
                             math.pi - rng.uniform(0, 1e-3, 300), rng.uniform(-7, 7, 300)])
    vecs = unit * angles[:, None]
    vecs[900:] = 0.0
    vecs[900:, 0] = angles[900:]  # about x only
    return np.vstack([vecs, np.zeros((1, 3))])


def test_rotation_vector_conversions_are_scipys():
    """frames.matrices_of / rotvec_of / quat_of_matrix, which the trajectories use instead of
    SciPy's Rotation (a run whose contact models are cached imports no scipy.spatial), give
    SciPy's results: bit for bit with SciPy 1.17, asserted to a few ulps so that another
    SciPy's rounding passes; rotation vectors within 1e-3 rad of π, whose axis is
    ill-conditioned, are compared as rotations."""
    from solver.frames import matrices_of, quat_of_matrix, rotvec_of

    rng = np.random.default_rng(11)
    vecs = _rotvec_cases(rng)
    mats = matrices_of(vecs)
    assert mats.shape == (len(vecs), 3, 3)
    assert np.max(np.abs(mats - Rotation.from_rotvec(vecs).as_matrix())) <= 4.5e-16
    turn = Rotation.from_rotvec(rng.normal(size=(len(vecs), 3))).as_matrix()
    worst_vec = worst_quat = 0.0
    for R in np.concatenate([mats, turn @ mats]):
        want = Rotation.from_matrix(R)
        got = rotvec_of(R)
        if np.linalg.norm(got) < math.pi - 1e-3:
            worst_vec = max(worst_vec, float(np.max(np.abs(got - want.as_rotvec()))))
        np.testing.assert_allclose(matrices_of(got)[0], R, atol=2e-15)
        worst_quat = max(worst_quat, float(np.max(np.abs(np.array(quat_of_matrix(R))
                                                         - want.as_quat()))))
    assert worst_vec <= 2e-15 and worst_quat <= 4.5e-16


def test_rotation_of_a_matrix_that_is_not_quite_orthonormal_and_of_a_reflection():
    from solver.frames import rotvec_of

    R = Rotation.from_rotvec([0.3, -0.2, 0.9]).as_matrix()
    bent = R + 1e-9 * np.arange(9.0).reshape(3, 3)  # orthonormalised first, as SciPy does
    np.testing.assert_allclose(rotvec_of(bent), Rotation.from_matrix(bent).as_rotvec(),
                               atol=1e-15)
    with pytest.raises(ValueError, match="determinant"):
        rotvec_of(np.diag([1.0, 1.0, -1.0]))
