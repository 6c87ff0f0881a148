"""Few waypoints: one long interval (straight -> strongly bent, large clamp rotations) is
followed by the adaptive sub-steps to the same equilibrium as a finely sampled path."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solver.rod.geometry import expm
from solver.rod.model import RodProperties
from solver.rod.path import solve_path

L = 0.5
PROPS = RodProperties(EA=1e7, EI1=1.0, EI2=1.0, GJ=0.77, rho_L=0.3, length=L)
N = 40


def _path(k: int, p_end, rotvec_end):
    """k + 1 waypoints: end A fixed at the origin (d3 = +z); end B from the straight
    position (0, 0, L) linearly to ``p_end``, its rotation from identity to
    expm(rotvec_end) along the geodesic."""
    a = [(np.zeros(3), np.eye(3)) for _ in range(k + 1)]
    b = []
    for i in range(k + 1):
        w = i / k
        b.append(((1 - w) * np.array([0.0, 0.0, L]) + w * np.asarray(p_end, dtype=float),
                  expm(w * np.asarray(rotvec_end, dtype=float))))
    return a, b


CASES = {
    # U-bend: end B swung to the 180 deg position, end distance 0.2 m
    "ubend": ([0.2, 0.0, 0.0], [0.0, np.pi, 0.0]),
    # 3D: 90 deg about y, then 90 deg about z (like cable 3 of the battery-module study)
    "ubend_3d": ([0.2, -0.1, 0.15],
                 Rotation.from_euler("yz", [90, -90], degrees=True).as_rotvec()),
}


@pytest.mark.parametrize("gravity", [0.0, -9.81])
@pytest.mark.parametrize("case", sorted(CASES))
def test_two_waypoints_match_fine_path(case, gravity):
    p_end, rv_end = CASES[case]
    g = (0.0, 0.0, gravity)
    coarse = solve_path(PROPS, N, *_path(1, p_end, rv_end), gravity=g)   # 2 waypoints
    fine = solve_path(PROPS, N, *_path(19, p_end, rv_end), gravity=g)    # 20 waypoints
    assert len(coarse) == 2 and len(fine) == 20
    for sol in (coarse[-1], fine[-1]):
        assert sol.converged, sol.reason
        assert sol.stable and not sol.snap_through and not sol.overstretch
    wc = np.concatenate([coarse[-1].wrench_a, coarse[-1].wrench_b])
    wf = np.concatenate([fine[-1].wrench_a, fine[-1].wrench_b])
    assert np.abs(wc - wf).max() <= 1e-6 * np.abs(wf).max()
    dev = np.abs(coarse[-1].centerline - fine[-1].centerline).max()
    assert dev <= 1e-6 * L
