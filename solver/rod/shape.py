"""Geometric initial guess fitting the clamps without axial strain.

A step that starts from an (almost) straight rod and moves the ends towards each other is
predicted badly by the tangent predictor: to first order the bending deflection does not
shorten the rod, so the whole end approach goes into axial strain (a force of
``EA * dL / L``, far beyond the buckling load) and Newton has to find the bent state from
a nearly singular one. :func:`hermite_frames` instead builds a state that already fits the
new clamps at the cable length: the cubic Hermite centre line between the clamp points
with the clamp tangents d3 (end derivatives = chord length) plus the bump
``16 u^2 (1-u)^2`` (zero value and slope at both ends, like the clamped-clamped buckling
mode) towards the side the tangents point to, its amplitude chosen such that the curve
has arc length L (if the tangents alone already give that length: no bump, shorter end
derivatives), sampled at equal arc length; frames by parallel transport along it from
clamp A plus a twist growing linearly in s that matches clamp B's frame (the number of
full turns taken from the previous state).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import EYE3, hat, logm

_SAMPLES_PER_ELEMENT = 8


@dataclass
class _Basis:
    """The parts of the Hermite curve's derivative d/du at the parameters ``u`` (k,) that
    do not change while :func:`hermite_frames` searches the end derivative or the bump,
    components first (inner loops over the samples): ``(6u^2 - 6u)(p_a - p_b)`` (3, k) and
    the (k,) weights of ``m t_a``, ``m t_b`` and the bump, with ``u``'s steps for the arc
    length."""

    u: np.ndarray
    chord_part: np.ndarray
    w_a: np.ndarray
    w_b: np.ndarray
    w_bump: np.ndarray
    du: np.ndarray

    @classmethod
    def at(cls, p_a: np.ndarray, p_b: np.ndarray, u: np.ndarray) -> _Basis:
        u2 = u * u
        return cls(u, (p_a - p_b)[:, None] * (6 * u2 - 6 * u), 3 * u2 - 4 * u + 1,
                   3 * u2 - 2 * u, 32.0 * u * (1.0 - u) * (1.0 - 2.0 * u), np.diff(u))

    def derivative(self, t_a: np.ndarray, t_b: np.ndarray, m: float, bump: np.ndarray
                   ) -> np.ndarray:
        """Derivative d/du (k, 3) of the cubic Hermite curve with end derivatives ``m t``
        plus the bump ``16 u^2 (1-u)^2 bump`` (zero value and slope at both ends)."""
        return np.ascontiguousarray(self._derivative(t_a, t_b, m, bump).T)

    def _derivative(self, t_a: np.ndarray, t_b: np.ndarray, m: float, bump: np.ndarray
                    ) -> np.ndarray:
        return (self.chord_part + t_a[:, None] * (self.w_a * m)
                + t_b[:, None] * (self.w_b * m) + bump[:, None] * self.w_bump)

    def arc_length(self, t_a: np.ndarray, t_b: np.ndarray, m: float, bump: np.ndarray
                   ) -> np.ndarray:
        """Cumulative arc length at ``u`` (trapezoid rule on the speed)."""
        d = self._derivative(t_a, t_b, m, bump)
        # |d| summed in the order of np.linalg.norm(axis=1) on (k, 3), as before
        speed = np.sqrt((d[0] * d[0] + d[1] * d[1]) + d[2] * d[2])
        out = np.zeros(self.u.size)
        out[1:] = np.cumsum(0.5 * (speed[1:] + speed[:-1]) * self.du)
        return out


def _bisect(f, lo: float, hi: float, tol: float) -> float:
    """Root of the increasing function ``f`` in [lo, hi] (f(lo) < 0 <= f(hi))."""
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if f(mid) < 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo < tol:
            break
    return 0.5 * (lo + hi)


def _min_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotations (k,3,3) taking unit vectors ``a`` to ``b`` about ``a x b`` (parallel
    transport of a frame between two tangents)."""
    v = np.cross(a, b)
    c = np.sum(a * b, axis=-1)
    vv = hat(v)
    k = 1.0 / (1.0 + np.maximum(c, -1.0 + 1e-12))
    return EYE3 + vv + k[:, None, None] * (vv @ vv)


def hermite_frames(n: int, length: float, p_a: np.ndarray, r_a: np.ndarray,
                   p_b: np.ndarray, r_b: np.ndarray, twist_hint: float = 0.0, soft_axis: int = 0
                   ) -> np.ndarray | None:
    """Node frames (n+1,3,3) of the strain-free guess, or None when the clamp points are at
    least ``length`` apart (nothing to absorb by bending) or no such curve of that length
    is found.

    Also None when the clamp points coincide (no chord).
    ``twist_hint``: total twist angle (rad) of the previous state; the guess takes the
    twist angle matching clamp B's frame that is closest to it. ``soft_axis``: 0 if the
    rod bends most easily about d1 (EI1 <= EI2), else 1; for parallel clamp tangents the
    middle is lifted perpendicular to it.
    """
    p_a = np.asarray(p_a, dtype=float)
    p_b = np.asarray(p_b, dtype=float)
    t_a = r_a[:, 2]
    t_b = r_b[:, 2]
    chord = p_b - p_a
    dist = float(np.linalg.norm(chord))
    if dist >= length * (1.0 - 1e-9) or dist <= 1e-9 * length:
        return None   # nothing to absorb by bending, or no chord to build the curve on
    u = np.linspace(0.0, 1.0, _SAMPLES_PER_ELEMENT * n + 1)
    basis = _Basis.at(p_a, p_b, u)
    zero = np.zeros(3)

    def excess(m: float, bump: np.ndarray) -> float:
        return float(basis.arc_length(t_a, t_b, m, bump)[-1]) - length

    tol = 1e-11 * length
    if excess(dist, zero) >= 0.0:
        # the clamp tangents alone give enough length: shorten the end derivatives
        m = _bisect(lambda mm: excess(mm, zero), 0.0, dist, tol)
        bump = zero
    else:
        # lift the middle (shape of the clamped-clamped buckling mode) towards the side the
        # clamp tangents point to, else along the soft bending direction
        m = dist
        side = t_a - t_b
        side = side - (side @ chord) * chord / dist**2
        if float(np.linalg.norm(side)) < 1e-6:
            side = r_a[:, 1] if soft_axis == 0 else r_a[:, 0]
            side = side - (side @ chord) * chord / dist**2
            if float(np.linalg.norm(side)) < 1e-6:
                return None
        side = side / np.linalg.norm(side)
        hi = length
        while excess(m, hi * side) < 0.0:
            hi *= 2.0
            if hi > 1e3 * length:
                return None
        amp = _bisect(lambda a: excess(m, a * side), 0.0, hi, tol)
        bump = amp * side
    s = basis.arc_length(t_a, t_b, m, bump)
    s_nodes = np.linspace(0.0, s[-1], n + 1)
    u_nodes = np.interp(s_nodes, s, u)
    u_nodes[0], u_nodes[-1] = 0.0, 1.0
    der = _Basis.at(p_a, p_b, u_nodes).derivative(t_a, t_b, m, bump)
    speed = np.linalg.norm(der, axis=1, keepdims=True)
    if float(speed.min()) <= 1e-9 * length:
        return None
    tan = der / speed
    tan[0], tan[-1] = t_a, t_b
    steps = _min_rotation(tan[:-1], tan[1:])
    frames = np.empty((n + 1, 3, 3))
    frames[0] = r_a
    for i in range(n):
        frames[i + 1] = steps[i] @ frames[i]
    # twist about the end tangent that takes the transported frame onto clamp B's frame
    q = frames[-1].T @ r_b
    psi = float(np.arctan2(q[1, 0], q[0, 0]))
    psi += 2.0 * np.pi * np.round((twist_hint - psi) / (2.0 * np.pi))
    ang = psi * s_nodes / s_nodes[-1]
    c, sn = np.cos(ang), np.sin(ang)
    rz = np.zeros((n + 1, 3, 3))
    rz[:, 0, 0] = c
    rz[:, 0, 1] = -sn
    rz[:, 1, 0] = sn
    rz[:, 1, 1] = c
    rz[:, 2, 2] = 1.0
    frames = frames @ rz
    frames[-1] = r_b
    return frames


def total_twist(frames: np.ndarray) -> float:
    """Sum of the element twist angles (rad) of a frame sequence."""
    phi = logm(np.einsum("eji,ejk->eik", frames[:-1], frames[1:]))
    return float(phi[:, 2].sum())
