"""The symmetry rule applied to the equilibrium reached (docs/rod.md, "Bifurcations").

Where the followed state is symmetric under a reflection and loses stability, the
equilibrium Newton reaches and its mirror image are equally valid. The escape step picks a
side (:func:`steps._oriented`), but from a state far past the bifurcation (a large sub-step,
many unstable modes) the descent can wander and end on either image, so the side would
depend on the element count and the waypoint spacing. :func:`rule_image` therefore applies
the rule to the result: of the two images it returns the one whose mid-span node lies on
the ``+n`` side of the mirror plane (where the symmetric state lies), with ``n`` = d1 of
clamp A if the reflection across the plane through clamp A normal to d1 is a symmetry
that the result breaks, else the same with d2.

The mirror plane moves with clamp A: over a sub-step whose clamps translate or turn, the
previous state is tested against the plane of the previous clamps and the result against
that of the new clamps. (Testing the previous state against the new plane took a planar
arch whose clamps moved along the plane's normal for a state without any reflection
symmetry; a Newton-internal event, whether an escape step happened to run along a
zero-slope mode, then decided the flag, at some element counts only: cable 2 of the
reference study, docs/rod.md "Bifurcations".)

Reflection ``M = I - 2 n n^T`` across the plane through clamp A's point with normal
``n = d_k`` of clamp A: positions ``x -> p_A + M (x - p_A)``, frames ``R -> M R D_k``
(``D_k`` flips material axis ``k``, keeping the triad right-handed and clamp A fixed). The
relative rotations become ``phi -> -D_k phi`` and the strains likewise, so the energy of a
rod with diagonal stiffnesses is unchanged: a mirrored equilibrium is an equilibrium of the
mirrored clamps and loads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .model import Discretization
from .problem import Clamps, RodState

#: positions (of L) / frames within which a state counts as mirror-symmetric
SYMMETRIC_TOL = 1e-9
#: mirror-image distance (of L) above which a state breaks the symmetry
BROKEN_TOL = 1e-6


@dataclass(frozen=True)
class Mirror:
    """Reflection across the plane through ``point`` normal to d_``axis`` of clamp A."""

    point: np.ndarray
    normal: np.ndarray
    axis: int

    def positions(self, x: np.ndarray) -> np.ndarray:
        return x - 2.0 * np.outer((x - self.point) @ self.normal, self.normal)

    def frames(self, r: np.ndarray) -> np.ndarray:
        m = np.eye(3) - 2.0 * np.outer(self.normal, self.normal)
        out = m @ r
        out[..., :, self.axis] *= -1.0
        return out

    def vector(self, v: np.ndarray) -> np.ndarray:
        return v - 2.0 * (v @ self.normal) * self.normal

    def side(self, x: np.ndarray) -> float:
        """Signed distance (m) of the point ``x`` from the plane, positive on the side
        ``normal`` points to."""
        return float((x - self.point) @ self.normal)


def _close(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    return float(np.abs(a - b).max()) <= tol


def _invariant_problem(mirror: Mirror, clamps: Clamps, loads: np.ndarray, length: float
                       ) -> bool:
    """Clamps and loads mapped onto themselves (a tip body's offset too: the mirrored frame
    ``M R D_k`` carries it to ``M R D_k c``, the mirror of ``R c`` only if ``c_k = 0``)."""
    tol = SYMMETRIC_TOL * length
    if clamps.tip is not None and abs(float(clamps.tip.offset[mirror.axis])) > tol:
        return False
    if not _close(mirror.frames(clamps.r_a), clamps.r_a, SYMMETRIC_TOL):
        return False
    if clamps.p_b is not None:
        if not (_close(mirror.positions(clamps.p_b[None])[0], clamps.p_b, tol)
                and _close(mirror.frames(clamps.r_b), clamps.r_b, SYMMETRIC_TOL)):
            return False
    scale = max(float(np.abs(loads).max()), 1e-300)
    return _close(loads - 2.0 * np.outer(loads @ mirror.normal, mirror.normal), loads,
                  SYMMETRIC_TOL * scale)


def _invariant_state(mirror: Mirror, state: RodState, length: float, tol: float) -> bool:
    return (_close(mirror.positions(state.positions), state.positions, tol * length)
            and _close(mirror.frames(state.frames), state.frames, max(tol, SYMMETRIC_TOL)))


#: verdicts of :func:`rule_image`
BROKEN, KEPT, NO_REFLECTION = "broken", "kept", "no reflection"


def rule_image(before: RodState, clamps: Clamps, loads: np.ndarray, after: RodState,
               length: float, before_clamps: Clamps | None = None
               ) -> tuple[RodState | None, str]:
    """Apply the symmetry rule to ``after``, the equilibrium at ``clamps`` reached from
    ``before``, the equilibrium at ``before_clamps`` (default: ``clamps``), both under
    ``loads``.

    For each reflection (the plane through clamp A's point normal to its d1, then d2) that
    maps the problem onto itself at both clamp sets and ``before`` onto itself (in the
    plane of ``before_clamps``): if ``after`` breaks it (in the plane of ``clamps``), the
    rule picks the image whose mid-span node lies on the +d_k side of that plane (the node
    at a quarter span if the mid-span is in it). Returns (the mirror image of ``after`` if
    the rule picks it, else None; verdict): :data:`BROKEN` if ``after`` breaks such a
    reflection (the rule chose the side), :data:`KEPT` if there are such reflections and
    ``after`` keeps them all (no branch was chosen: e.g. Newton passed a symmetric saddle
    and came back to the symmetric state, or the clamps only moved the symmetric state),
    :data:`NO_REFLECTION` if there is none (e.g. a twisted straight rod: the escape's
    orientation rule stands alone)."""
    old = clamps if before_clamps is None else before_clamps
    mid = before.positions.shape[0] // 2
    verdict = NO_REFLECTION
    for axis in (0, 1):
        mirror = _mirror(clamps, axis)
        if not _invariant_problem(mirror, clamps, loads, length):
            continue
        old_mirror = mirror if old is clamps else _mirror(old, axis)
        if old is not clamps and not _invariant_problem(old_mirror, old, loads, length):
            continue
        if not _invariant_state(old_mirror, before, length, SYMMETRIC_TOL):
            continue
        if _invariant_state(mirror, after, length, BROKEN_TOL):
            verdict = KEPT     # this reflection is not broken: the next axis decides
            continue
        # the side: signed distance from the mirror plane (where the symmetric state lies;
        # not the displacement from ``before``, which contains the clamps' own motion)
        shift = mirror.side(after.positions[mid])
        if abs(shift) <= BROKEN_TOL * length:
            # the mid-span stays in the plane (e.g. a family turned to it, see canonical):
            # the node at a quarter span decides
            shift = mirror.side(after.positions[before.positions.shape[0] // 4])
        if shift >= 0.0:
            return None, BROKEN
        return (RodState(mirror.frames(after.frames), mirror.positions(after.positions)),
                BROKEN)
    return None, verdict


def _mirror(clamps: Clamps, axis: int) -> Mirror:
    """The reflection across the plane through clamp A's point normal to its d_``axis``."""
    return Mirror(np.asarray(clamps.p_a, dtype=float), clamps.r_a[:, axis], axis)


# --- the continuous symmetry: an isotropic rod between clamps on one axis -----------------

#: relative tolerance of the isotropy EI1 = EI2 and of the clamps / loads lying on the axis
AXIS_TOL = 1e-9


@dataclass(frozen=True)
class Axis:
    """Rotation symmetry of a problem: the axis through clamp A's point along its d3
    (world), ``frame`` = clamp A's rotation. Turning a state by an angle ``a`` about it,
    positions ``x -> p + Q (x - p)`` and frames ``R -> Q R Rz(-a)`` with
    ``Q = frame Rz(a) frame^T`` (``Rz(-a)`` turns the cross-section back about d3, which
    EI1 = EI2 and the equal shear stiffnesses make free), keeps both clamps and the energy:
    every bent equilibrium is one of a continuous family (a neutral mode)."""

    point: np.ndarray
    frame: np.ndarray

    @property
    def direction(self) -> np.ndarray:
        return self.frame[:, 2]

    def lateral(self, x: np.ndarray) -> np.ndarray:
        """Offsets (world, m) of the points ``x`` (k,3) from the axis."""
        rel = x - self.point
        return rel - np.outer(rel @ self.direction, self.direction)

    def world_rotation(self, angle: float) -> np.ndarray:
        return self.frame @ _rz(angle) @ self.frame.T

    def turn(self, state: RodState, angle: float) -> RodState:
        q = self.world_rotation(angle)
        return RodState(q @ state.frames @ _rz(-angle),
                        self.point + (state.positions - self.point) @ q.T)


def _rz(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_axis(ei1: float, ei2: float, clamps: Clamps, loads: np.ndarray, length: float
                  ) -> Axis | None:
    """The rotation symmetry of the problem, or None: an isotropic rod (EI1 = EI2), clamp B
    on clamp A's d3 axis with its frame turned about that axis only, loads along it."""
    if clamps.p_b is None or abs(ei1 - ei2) > AXIS_TOL * max(ei1, ei2):
        return None
    point = np.asarray(clamps.p_a, dtype=float)
    frame = np.asarray(clamps.r_a, dtype=float)
    e = frame[:, 2]
    # (the norms as np.linalg.norm computes them, without its overhead: this runs once
    # per Newton solve and path sub-step)
    tilt = clamps.r_b[:, 2] - e
    if math.sqrt(float(tilt.dot(tilt))) > AXIS_TOL:
        return None
    rel = clamps.p_b - point
    off = rel - float(rel @ e) * e
    if math.sqrt(float(off.dot(off))) > AXIS_TOL * length:
        return None
    axis = Axis(point, frame)
    scale = float(np.abs(loads).max())
    if scale > 0.0 and float(np.abs(loads - np.outer(loads @ e, e)).max()) > AXIS_TOL * scale:
        return None
    return axis


def canonical(axis: Axis, state: RodState, length: float
              ) -> tuple[RodState, np.ndarray] | None:
    """The representative of ``state``'s family (turned about ``axis``) whose mid-span node
    lies towards +d1 of clamp A (the node farthest from the axis if the mid-span is on it):
    the symmetry rule of docs/rod.md made exact for the continuous family. Only turned,
    never mirrored: the turn is a continuous motion (same twist, same branch), a mirror
    image is another branch (the opposite twist of a twisted rod) that only the rule at a
    symmetric bifurcation may pick (:func:`rule_image`). Returns (representative, Q) with Q
    the world rotation applied (positions ``p + Q (x - p)``, forces and torques ``Q v``),
    None if the centre line lies on the axis (no family: e.g. a straight, twisted rod)."""
    off = axis.lateral(state.positions)
    dist = np.linalg.norm(off, axis=1)
    if float(dist.max()) <= BROKEN_TOL * length:
        return None
    n = state.positions.shape[0] - 1
    ref = n // 2 if dist[n // 2] > BROKEN_TOL * length else int(np.argmax(dist))
    d1, d2 = axis.frame[:, 0], axis.frame[:, 1]
    angle = -float(np.arctan2(off[ref] @ d2, off[ref] @ d1))
    return axis.turn(state, angle), axis.world_rotation(angle)


def family_distance(axis: Axis, a: RodState, b: RodState, length: float) -> float:
    """Largest node distance (m) between the canonical representatives of two states of
    a problem with the rotation symmetry ``axis`` (their plain distance if either lies on
    the axis)."""
    ca, cb = canonical(axis, a, length), canonical(axis, b, length)
    if ca is None or cb is None:
        return float(np.abs(a.positions - b.positions).max())
    return float(np.abs(ca[0].positions - cb[0].positions).max())


@dataclass(frozen=True)
class Pin:
    """A spring ``k (c . dx_node)^2 / 2`` on one node's position increment (world, k in
    N/m), pinning the neutral mode of a rotation family (:func:`family_pin`)."""

    node: int
    direction: np.ndarray
    stiffness: float


#: ``axis`` argument of :func:`family_pin` / :func:`pin_family`: not known, find it
FIND_AXIS = "find"


def family_pin(disc: Discretization, clamps: Clamps, loads: np.ndarray,
               positions: np.ndarray, axis: Axis | None | str = FIND_AXIS) -> Pin | None:
    """Where the problem has the symmetry of :func:`rotation_axis` and the iterate
    ``positions`` (N+1,3) is off the axis, turning about the axis costs no energy: the
    Hessian is singular and its Cholesky decides by round-off (Newton then crawls through
    escape steps). The pin: a spring on the mid-span node's motion along that turn
    (direction c of the turn there, k = min(EI) / (L r^2), r the node's distance from the
    axis: the family's angle gets a bending-sized stiffness). It removes that mode from
    the Newton step and the stability test without touching the energy or the gradient
    (the family direction carries no gradient); a rank-one positive term lifts at most one
    eigenvalue, so a genuine instability besides the family still shows. None if there is
    no such family. ``axis``: :func:`rotation_axis` of the problem if already known (it
    depends on the clamps and loads only: a Newton solve finds it once)."""
    n = disc.n
    ei1, ei2, length = disc.props.EI1, disc.props.EI2, disc.props.length
    if isinstance(axis, str):
        axis = rotation_axis(ei1, ei2, clamps, loads, length)
    if axis is None or n < 2:
        return None
    mid = n // 2
    off = axis.lateral(positions[mid][None])[0]
    r = float(np.linalg.norm(off))
    if r <= BROKEN_TOL * length:
        return None
    return Pin(mid, np.cross(axis.direction, off) / r, min(ei1, ei2) / (length * r * r))


def pin_family(disc: Discretization, clamps: Clamps, loads: np.ndarray,
               positions: np.ndarray, band: np.ndarray,
               axis: Axis | None | str = FIND_AXIS) -> np.ndarray:
    """The free-dof Hessian ``band`` (node order ``[x_i, w_i]`` from node 1, lower band
    storage) with the :func:`family_pin` spring added to the pinned node's position
    dofs; ``band`` itself if there is no rotation family (``axis`` as there)."""
    pin = family_pin(disc, clamps, loads, positions, axis)
    if pin is None:
        return band
    c, k = pin.direction, pin.stiffness
    out = band.copy()
    j0 = 6 * (pin.node - 1)
    for a in range(3):
        for b in range(a, 3):
            out[b - a, j0 + a] += k * c[b] * c[a]
    return out
