import math

import numpy as np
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
