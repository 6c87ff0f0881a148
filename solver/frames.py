"""Rigid poses and wrench transport (SPEC section 3), with SciPy's `Rotation` where needed.

A `Pose` maps coordinates of a child frame B into a parent frame A:
``x_A = R @ x_B + p``. Wrenches are ``[Fx, Fy, Fz, Tx, Ty, Tz]`` (N, N·m), the torque
about the frame's origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from solver.errors import InputError


def scipy_rotation():
    """SciPy's ``Rotation`` class, imported on first use: it loads scipy.spatial, .sparse and
    .linalg (~0.5 s), which importing the scenario model (the desktop's first window)
    does not need."""
    from scipy.spatial.transform import Rotation

    return Rotation


# Poses of a scenario (rpy, quaternions) and the rotations of the trajectories are computed
# without SciPy, whose import (~0.5-0.8 s of CPU: scipy.spatial, .sparse, .linalg) would
# otherwise be a run's only reason to load it when its contact models come from the disk
# cache. The arithmetic is SciPy's ``Rotation`` (1.17: elementary quaternions, composed,
# the matrix of a quaternion; Markley's quaternion of a matrix; the rotation vector of a
# quaternion and back, with their Taylor series below 1e-3 rad) operation for operation,
# with libm's sin/cos as its Cython code calls them, so the results are the ones it gives,
# bit for bit (tests/test_frames.py compares them).
def _elementary_quat(axis: int, angle: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by ``angle`` (rad) about basis axis ``axis``."""
    q = [0.0, 0.0, 0.0, math.cos(angle / 2)]
    q[axis] = math.sin(angle / 2)
    return q[0], q[1], q[2], q[3]


def _compose_quat(p, q) -> tuple[float, float, float, float]:
    """The quaternion product p·q (x, y, z, w): first q, then p."""
    c0 = p[1] * q[2] - p[2] * q[1]
    c1 = p[2] * q[0] - p[0] * q[2]
    c2 = p[0] * q[1] - p[1] * q[0]
    return (p[3] * q[0] + q[3] * p[0] + c0, p[3] * q[1] + q[3] * p[1] + c1,
            p[3] * q[2] + q[3] * p[2] + c2,
            p[3] * q[3] - (p[0] * q[0] + p[1] * q[1] + p[2] * q[2]))


def _quat_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix (3×3) of the unit quaternion (x, y, z, w)."""
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array([[x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
                     [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
                     [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2]])


def quat_of_matrix(matrix) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix (3×3, det > 0), as SciPy's
    ``Rotation.from_matrix``: a matrix that is not orthonormal to 1e-12 is first replaced by
    the nearest orthonormal one (SVD), then Markley's formula on the largest of the
    diagonal and the trace."""
    m = np.asarray(matrix, dtype=float).reshape(3, 3)
    if np.linalg.det(m) <= 0.0:
        raise ValueError(f"not a rotation (determinant ≤ 0): {m.tolist()}")
    if not np.isclose(m @ m.T, np.eye(3), atol=1e-12).all():
        u, _, vt = np.linalg.svd(m)
        m = u @ vt
    r = m.tolist()
    trace = r[0][0] + r[1][1] + r[2][2]
    decision = (r[0][0], r[1][1], r[2][2], trace)
    choice = max(range(4), key=lambda i: (decision[i], -i))  # the first largest
    if choice == 3:
        q = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1], 1 + trace]
    else:
        i = choice
        j, k = (i + 1) % 3, (i + 2) % 3
        q = [0.0, 0.0, 0.0, r[k][j] - r[j][k]]
        q[i] = 1 - trace + 2 * r[i][i]
        q[j] = r[j][i] + r[i][j]
        q[k] = r[k][i] + r[i][k]
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm


def rotvec_of(matrix) -> np.ndarray:
    """Rotation vector (3,), rad: axis × angle with the angle in [0, π], of a rotation
    matrix (SciPy's ``Rotation.from_matrix(matrix).as_rotvec()``)."""
    x, y, z, w = quat_of_matrix(matrix)
    if w < 0:
        x, y, z, w = -x, -y, -z, -w
    angle = 2 * math.atan2(math.sqrt(x * x + y * y + z * z), w)
    if angle <= 1e-3:  # angle / sin(angle / 2), its Taylor series near 0
        a2 = angle * angle
        scale = 2 + a2 / 12 + 7 * a2 * a2 / 2880
    else:
        scale = angle / math.sin(angle / 2)
    return np.array([scale * x, scale * y, scale * z])


def matrices_of(rotvecs) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of rotation vectors (n, 3), rad (SciPy's
    ``Rotation.from_rotvec(rotvecs).as_matrix()``)."""
    out = []
    for rx, ry, rz in np.asarray(rotvecs, dtype=float).reshape(-1, 3).tolist():
        angle = math.sqrt(rx * rx + ry * ry + rz * rz)
        if angle <= 1e-3:  # sin(angle / 2) / angle, its Taylor series near 0
            a2 = angle * angle
            scale = 0.5 - a2 / 48 + a2 * a2 / 3840
        else:
            scale = math.sin(angle / 2) / angle
        out.append(_quat_matrix(scale * rx, scale * ry, scale * rz, math.cos(angle / 2)))
    return np.array(out).reshape(-1, 3, 3)


@dataclass(frozen=True, eq=False)
class Pose:
    """Rotation ``R`` (3×3, orthonormal, det +1) and origin ``p`` (m) of a frame in its parent."""

    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        R = np.array(self.rotation, dtype=float).reshape(3, 3)
        p = np.array(self.position, dtype=float).reshape(3)
        R.setflags(write=False)
        p.setflags(write=False)
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "position", p)

    # --- construction -------------------------------------------------------------------
    @staticmethod
    def identity() -> Pose:
        return Pose()

    @staticmethod
    def from_rpy(position, rpy) -> Pose:
        """R = Rz(yaw)·Ry(pitch)·Rx(roll) (extrinsic xyz), angles in rad."""
        roll, pitch, yaw = (float(a) for a in np.asarray(rpy, float).reshape(3))
        q = _elementary_quat(0, roll)
        q = _compose_quat(_elementary_quat(1, pitch), q)
        q = _compose_quat(_elementary_quat(2, yaw), q)
        return Pose(_quat_matrix(*q), position)

    @staticmethod
    def from_quat_wxyz(position, quat_wxyz) -> Pose:
        q = np.asarray(quat_wxyz, dtype=float)
        norm = np.linalg.norm(q)
        if not np.isfinite(norm) or norm < 1e-12:
            raise InputError(f"quaternion {list(q)} has zero length")
        w, x, y, z = (float(c) for c in q / norm)
        again = math.sqrt(x * x + y * y + z * z + w * w)  # as SciPy's from_quat normalises
        return Pose(_quat_matrix(x / again, y / again, z / again, w / again), position)

    @staticmethod
    def translation(x: float, y: float, z: float) -> Pose:
        return Pose(np.eye(3), (x, y, z))

    @staticmethod
    def rot_x(angle: float) -> Pose:
        return Pose(matrices_of([angle, 0.0, 0.0])[0])

    @staticmethod
    def rot_y(angle: float) -> Pose:
        return Pose(matrices_of([0.0, angle, 0.0])[0])

    @staticmethod
    def rot_z(angle: float) -> Pose:
        return Pose(matrices_of([0.0, 0.0, angle])[0])

    # --- algebra ------------------------------------------------------------------------
    def __matmul__(self, other: Pose) -> Pose:
        """Composition: (A←B) @ (B←C) = (A←C)."""
        return Pose(self.rotation @ other.rotation,
                    self.rotation @ other.position + self.position)

    def inverse(self) -> Pose:
        Rt = self.rotation.T
        return Pose(Rt, -Rt @ self.position)

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Map points (…, 3) from the child frame into the parent frame."""
        return np.asarray(points, float) @ self.rotation.T + self.position

    def rpy(self) -> np.ndarray:
        return scipy_rotation().from_matrix(self.rotation).as_euler("xyz")

    def quat_wxyz(self) -> np.ndarray:
        x, y, z, w = quat_of_matrix(self.rotation)
        return np.array([w, x, y, z])

    def is_close(self, other: Pose, atol: float = 1e-9) -> bool:
        return bool(np.allclose(self.rotation, other.rotation, atol=atol)
                    and np.allclose(self.position, other.position, atol=atol))

    def __repr__(self) -> str:
        deg = np.degrees(self.rpy()).round(6).tolist()
        return f"Pose(position={self.position.round(9).tolist()}, rpy_deg={deg})"


#: Rotation by π about x (exactly what ``Pose.rot_x(math.pi)`` gives, written out so that
#: importing a module that uses it does not load SciPy): turns a CCI frame's +z around.
ROT_X_PI = Pose(np.array([[1.0, 0.0, 0.0],
                          [0.0, -1.0, -math.sin(math.pi)],
                          [0.0, math.sin(math.pi), -1.0]]))


def skew(v) -> np.ndarray:
    """Cross-product matrices: ``skew(v) @ a == np.cross(v, a)`` for ``v`` of shape (..., 3),
    giving (..., 3, 3). The one copy every module uses (rod, contact, trajectory)."""
    v = np.asarray(v, dtype=float)
    if v.shape[-1:] != (3,):
        raise ValueError(f"skew needs vectors of length 3, got shape {v.shape}")
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def transport_wrench(pose_b_in_a: Pose, wrench_b) -> np.ndarray:
    """Move a wrench given in frame B into frame A (B has rotation R, origin p in A).

    F_A = R·F_B,  T_A = R·T_B + p × F_A.  Works on (6,) or (k, 6) arrays.
    """
    w = np.asarray(wrench_b, dtype=float)
    R, p = pose_b_in_a.rotation, pose_b_in_a.position
    F = w[..., :3] @ R.T
    T = w[..., 3:] @ R.T + np.cross(p, F)
    return np.concatenate([F, T], axis=-1)


def transport_twist(pose_b_in_a: Pose, twist_b) -> np.ndarray:
    """Move a twist ``[v, ω]`` (velocity of the origin, angular velocity) from B into A."""
    t = np.asarray(twist_b, dtype=float)
    R, p = pose_b_in_a.rotation, pose_b_in_a.position
    omega = t[..., 3:] @ R.T
    v = t[..., :3] @ R.T + np.cross(p, omega)
    return np.concatenate([v, omega], axis=-1)


def slerp_rotation(Ra: np.ndarray, Rb: np.ndarray, s: float | np.ndarray) -> np.ndarray:
    """Rotation at fraction ``s`` of the shortest arc from ``Ra`` to ``Rb`` (constant rate)."""
    rel = rotvec_of(Ra.T @ Rb)
    s_arr = np.atleast_1d(np.asarray(s, dtype=float))
    out = Ra @ matrices_of(s_arr[:, None] * rel)
    return out[0] if np.ndim(s) == 0 else out
