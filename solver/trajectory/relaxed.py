"""The cable's force-free shape for a given relative rotation of its clamps.

Frames (SPEC section 3): the rod's material frame at s = 0 is end A's CCI frame
C_A = EC_A · CCI_A; at s = L it is C_B = EC_B · CCI_B · Rot_x(π). Both have d3 along
the cable, from end A towards end B. Q = C_Aᵀ C_B is the clamps' relative rotation.

**Force-free shape used here**: the rod with a *uniform* strain (curvature and twist
constant along the arc length, material components u = φ / L, φ the rotation vector of
Q). For a pure bend (φ ⟂ d3) this is the circular arc — exactly force- and torque-free
apart from the constant bending moment, the shape a stress-free cable takes between two
clamps at that relative rotation. With a twist component (φ · d3 ≠ 0) it is a helix,
which is exactly force-free only when GJ = EI (otherwise an approximation that the rod
model corrects). End B's clamp then sits, in C_A components, at

    r(φ) = L · V(φ) · e3,   V(φ) = I + (1 − cos θ)/θ² [φ]× + (θ − sin θ)/θ³ [φ]×²,

θ = |φ| (the translation part of the SE(3) exponential). Its length is the chord of
the force-free arc, L · sin(θ/2)/(θ/2) for a pure bend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.frames import Pose, rotvec_of, skew

_E3 = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class CableGeometry:
    """What the relaxed generator needs of a cable: its length (m) and each end's CCI
    pose in that plug's EC frame (identity for an end without a plug)."""

    length: float
    cci_a: Pose = Pose.identity()
    cci_b: Pose = Pose.identity()


def force_free_offset(phi: np.ndarray, length: float) -> np.ndarray:
    """Position (m) of end B's clamp in C_A components on the uniform-strain shape.

    phi: (n, 3) or (3,) rotation vectors (rad) of the relative rotation Q, any angle
    (unwrapped values beyond π are allowed and bend the other way round).
    """
    p = np.atleast_2d(np.asarray(phi, dtype=float))
    th = np.linalg.norm(p, axis=1)
    small = th < 1e-4
    ts = np.where(small, 1.0, th)
    a = np.where(small, 0.5 - th ** 2 / 24.0, (1.0 - np.cos(ts)) / ts ** 2)
    b = np.where(small, 1.0 / 6.0 - th ** 2 / 120.0, (ts - np.sin(ts)) / ts ** 3)
    H = skew(p)
    V = np.eye(3) + a[:, None, None] * H + b[:, None, None] * (H @ H)
    out = length * (V @ _E3)
    return out[0] if np.ndim(phi) == 1 else out


def continuous_rotvecs(R: np.ndarray) -> np.ndarray:
    """Rotation vectors of the (n, 3, 3) rotations, continuous along the sequence.

    :func:`~solver.frames.rotvec_of` returns the principal vector (|φ| ≤ π), which flips
    its axis when the angle passes π; of the two equivalent vectors φ and φ − 2π φ/|φ|
    the one closer to the previous entry is kept (the first entry is principal).
    """
    phi = np.array([rotvec_of(r) for r in R]).reshape(-1, 3)
    out = phi.copy()
    for k in range(1, len(phi)):
        th = np.linalg.norm(phi[k])
        if th < 1e-12:
            continue
        alt = phi[k] - 2.0 * math.pi * phi[k] / th
        if np.linalg.norm(alt - out[k - 1]) < np.linalg.norm(phi[k] - out[k - 1]):
            out[k] = alt
    return out
