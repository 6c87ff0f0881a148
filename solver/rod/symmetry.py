"""The symmetry rule applied to the equilibrium reached (docs/rod.md, "Bifurcations").

Where the followed state is symmetric under a reflection and loses stability, the
equilibrium Newton reaches and its mirror image are equally valid. The escape step picks a
side (:func:`steps._oriented`), but from a state far past the bifurcation (a large sub-step,
many unstable modes) the descent can wander and end on either image, so the side would
depend on the element count and the waypoint spacing. :func:`rule_image` therefore applies
the rule to the result: of the two images it returns the one whose mid-span node is
displaced (from the symmetric state) towards ``+n``, with ``n`` = d1 of clamp A if the
reflection across the plane through clamp A normal to d1 is a symmetry that the result
breaks, else the same with d2.

Reflection ``M = I - 2 n n^T`` across the plane through clamp A's point with normal
``n = d_k`` of clamp A: positions ``x -> p_A + M (x - p_A)``, frames ``R -> M R D_k``
(``D_k`` flips material axis ``k``, keeping the triad right-handed and clamp A fixed). The
relative rotations become ``phi -> -D_k phi`` and the strains likewise, so the energy of a
rod with diagonal stiffnesses is unchanged: a mirrored equilibrium is an equilibrium of the
mirrored clamps and loads.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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


def _close(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    return float(np.abs(a - b).max()) <= tol


def _invariant_problem(mirror: Mirror, clamps: Clamps, loads: np.ndarray, length: float
                       ) -> bool:
    """Clamps and loads mapped onto themselves."""
    tol = SYMMETRIC_TOL * length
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
               length: float) -> tuple[RodState | None, str]:
    """Apply the symmetry rule to ``after``, reached from ``before`` for ``clamps`` and
    ``loads``.

    Returns (the mirror image of ``after`` if the rule picks it, else None; verdict):
    :data:`BROKEN` if ``after`` breaks a reflection symmetry of ``before`` and the
    problem (the rule chose the side), :data:`KEPT` if ``before`` has such symmetries and
    ``after`` keeps them all (no branch was chosen: e.g. Newton passed a symmetric saddle
    and came back to the symmetric state), :data:`NO_REFLECTION` if there is none (e.g. a
    twisted straight rod: the escape's orientation rule stands alone)."""
    mid = before.positions.shape[0] // 2
    verdict = NO_REFLECTION
    for axis in (0, 1):
        normal = clamps.r_a[:, axis]
        mirror = Mirror(np.asarray(clamps.p_a, dtype=float), normal, axis)
        if not _invariant_problem(mirror, clamps, loads, length):
            continue
        if not _invariant_state(mirror, before, length, SYMMETRIC_TOL):
            continue
        if _invariant_state(mirror, after, length, BROKEN_TOL):
            verdict = KEPT     # this reflection is not broken: the next axis decides
            continue
        shift = float((after.positions[mid] - before.positions[mid]) @ normal)
        if shift >= 0.0:
            return None, BROKEN
        return (RodState(mirror.frames(after.frames), mirror.positions(after.positions)),
                BROKEN)
    return None, verdict
