"""Symmetric arch, EI1 = EI2, under end rotation (issue 17, failure 4; every waypoint from
-3 to -50 deg was NaN).

The arch of tests/test_rod_snap_through.py (clamps tilted 3 deg towards +y, end distance
0.9 L, bulging to +y) with an isotropic section: rotating clamp B about x turns its tangent
towards +y. At -2.88 deg the planar +y arch loses stability against swinging about its
chord (out of its plane, +-x: a symmetric bifurcation); at -3 deg (both tangents parallel)
the stable state is swung by 90 deg, its mid-span on the x axis; by -3.12 deg it has swung
over to the planar arch bulging to -y, the unique state from there on (both swing
directions end there). Both swing directions are equally valid: the symmetry rule picks
the side (+d1 of clamp A = +x) and waypoint 2 says so.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solver.rod import RodProperties, solve_path

ZERO_G = (0.0, 0.0, 0.0)
L = 0.5
ISO = RodProperties(EA=1e6, EI1=1.0, EI2=1.0, GJ=0.7, rho_L=0.0, length=L)
N = 40
TILT = 3.0
END_B = np.array([0.0, 0.0, 0.9 * L])
FLIP_Y = np.array([1.0, -1.0, 1.0])


def rx(deg: float) -> np.ndarray:
    return Rotation.from_rotvec([np.radians(deg), 0.0, 0.0]).as_matrix()


def test_isotropic_arch_swings_over_by_the_symmetry_rule():
    angles = [TILT, -3.0, -10.0, -20.0]
    sols = solve_path(ISO, N, [(np.zeros(3), rx(-TILT))] * len(angles),
                      [(END_B, rx(g)) for g in angles], gravity=ZERO_G)
    assert all(s.converged and s.stable for s in sols), [s.status for s in sols]
    mid = [s.centerline[N // 2] for s in sols]
    # WP 1: the planar arch bulging to +y, chosen by the tilt (no flag)
    assert sols[0].status == "ok"
    assert mid[0][1] > 0.09 and abs(mid[0][0]) < 1e-9
    # WP 2 (-3 deg, tangents parallel): swung by 90 deg to the rule's side (+x = +d1 of
    # clamp A); the clamps are symmetric under the half turn about the x axis through the
    # mid-span, so its mid-span node lies exactly on that axis
    assert sols[1].status.startswith("bifurcation at WP 2: branch chosen by the symmetry rule")
    assert mid[1][0] == pytest.approx(0.09697, abs=1e-4)
    assert abs(mid[1][1]) < 1e-9 and mid[1][2] == pytest.approx(0.45 * L, abs=1e-12)
    assert sols[1].wrench_a[2] == pytest.approx(-166.397, abs=2e-3)
    assert sols[1].energy < 8.1115          # below the (unstable) planar arch's 8.1115 J
    # WP 3, 4: over on the -y side; unique there, so "ok". The value reached by
    # another route: F_z = -156.0 N at -10 deg
    assert [s.status for s in sols[2:]] == ["ok", "ok"]
    assert mid[2][1] < -0.09 and mid[3][1] < -0.09
    assert sols[2].wrench_a[2] == pytest.approx(-156.154, abs=2e-3)
    assert sols[3].wrench_a[2] == pytest.approx(-140.373, abs=2e-3)
    # independent route: a fresh solve (from the straight rod, no bifurcation on the way)
    # of the mirror-image clamps (reflection y -> -y) gives the mirror image of WP 3
    fresh = solve_path(ISO, N, [(np.zeros(3), rx(TILT))], [(END_B, rx(10.0))],
                       gravity=ZERO_G)[0]
    assert fresh.converged and fresh.stable and fresh.centerline[N // 2, 1] > 0.09
    assert np.abs(fresh.centerline * FLIP_Y - sols[2].centerline).max() < 1e-7 * L
    assert fresh.energy == pytest.approx(sols[2].energy, rel=1e-9)
    # forces mirror in y; torques (axial vectors) mirror as -M
    assert np.abs(fresh.wrench_a[:3] * FLIP_Y - sols[2].wrench_a[:3]).max() < 1e-6
    assert np.abs(-fresh.wrench_a[3:] * FLIP_Y - sols[2].wrench_a[3:]).max() < 1e-6
