"""Rod model: the ``snap_through`` flag on a genuinely snapping buckled arch, and not on a
smooth path of the same size."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from solver.rod import RodProperties, solve_path

ZERO_G = (0.0, 0.0, 0.0)
L = 0.5
# in-plane bending (about d1 = x, deflection along y) EI = 1; out of plane stiffer so that
# the arch snaps through in its plane instead of swinging round the chord
ARCH = RodProperties(EA=1e6, EI1=1.0, EI2=3.0, GJ=0.7, rho_L=0.0, length=L)
N = 40
TILT = 3.0          # deg: clamp tangents tilted towards +y, the arch bulges to +y
END_B = np.array([0.0, 0.0, 0.9 * L])


def rx(deg: float) -> np.ndarray:
    return Rotation.from_rotvec([np.radians(deg), 0.0, 0.0]).as_matrix()


def arch_path(angles_b: list[float]) -> list:
    """Waypoint 0: arch buckled by end approach (end distance 0.9 L); then clamp B rotated
    about x (the arch's normal axis) to ``angles_b`` (deg), clamp A fixed."""
    n = len(angles_b) + 1
    a = [(np.zeros(3), rx(-TILT))] * n
    b = [(END_B, rx(TILT))] + [(END_B, rx(g)) for g in angles_b]
    return solve_path(ARCH, N, a, b, gravity=ZERO_G)


def mid_y(sol) -> float:
    return float(sol.centerline[N // 2, 1])


def assert_global_equilibrium(sol) -> None:
    pa, pb = sol.centerline[0], sol.centerline[-1]
    f_sum = sol.wrench_a[:3] + sol.wrench_b[:3]
    m_sum = (sol.wrench_a[3:] + np.cross(pa, sol.wrench_a[:3]) + sol.wrench_b[3:]
             + np.cross(pb, sol.wrench_b[:3]))
    f_scale = np.linalg.norm(sol.wrench_a[:3])
    assert f_scale > ARCH.EI1 / L**2                         # loaded, not a trivial zero
    assert np.linalg.norm(f_sum) < 1e-8 * f_scale
    assert np.linalg.norm(m_sum) < 1e-8 * f_scale * L


def test_buckled_arch_snaps_through_under_end_rotation():
    # rotating clamp B's tangent towards +y pushes the arch down near B; between -30 and
    # -40 deg it can no longer stay on the +y side and jumps through to -y
    angles = [-3.0, -10.0, -20.0, -30.0, -40.0, -50.0]
    sols = arch_path(angles)
    assert all(s.converged and s.stable for s in sols)
    ys = [mid_y(s) for s in sols]
    jump = 5                                             # waypoint at -40 deg
    assert all(y > 0.05 * L for y in ys[:jump])          # bulging to +y before
    assert all(y < -0.05 * L for y in ys[jump:])         # ... and to -y after the jump
    # the arch stays in its plane
    assert max(np.abs(s.centerline[:, 0]).max() for s in sols) < 1e-8
    assert [s.snap_through for s in sols] == [False] * jump + [True, False]
    assert any("snap-through" in w for w in sols[jump].warnings)
    assert not any("snap-through" in w for s in sols[:jump] for w in s.warnings)
    # post-snap state: converged, stable, wrenches in global equilibrium
    post = sols[jump]
    assert post.residual < 1e-6
    for s in sols[jump:]:
        assert_global_equilibrium(s)
    # the snapped state is the one a fresh solve finds on the -y side: its mirror image in
    # y of the +y arch with mirrored clamps (rotation angles negated)
    mirror = solve_path(ARCH, N, [(np.zeros(3), rx(TILT))], [(END_B, rx(40.0))],
                        gravity=ZERO_G)[0]
    assert mirror.converged and mirror.stable and mid_y(mirror) > 0.0
    flip = post.centerline * np.array([1.0, -1.0, 1.0])
    assert np.abs(flip - mirror.centerline).max() < 1e-6 * L


def test_smooth_rotation_does_not_flag_snap():
    # rotating clamp B the other way by the same amount keeps the arch on the +y side
    angles = [13.0, 23.0, 33.0, 43.0, 53.0, 63.0]
    sols = arch_path(angles)
    assert all(s.converged and s.stable for s in sols)
    assert all(mid_y(s) > 0.05 * L for s in sols)
    assert not any(s.snap_through for s in sols)
    assert not any("snap-through" in w for s in sols for w in s.warnings)
    for s in sols:
        assert_global_equilibrium(s)
