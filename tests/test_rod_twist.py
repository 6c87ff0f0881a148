"""720 deg twist on a taut rod with GJ = EI (issue 17, failure 6; was NaN from 645 deg):
every waypoint solved; the Greenhill bifurcation of the straight twisted rod (isotropic,
so the buckled helix can start in any direction) is marked with the symmetry rule."""

from __future__ import annotations

import numpy as np
import pytest

from solver.rod import RodProperties, solve_path
from solver.rod.geometry import expm

L = 0.5
TAUT = RodProperties(EA=1e7, EI1=1.0, EI2=1.0, GJ=1.0, rho_L=0.0, length=L)
# Greenhill: a clamped straight rod under twisting moment M buckles at M L / EI = 8.99
GREENHILL = 8.99 * TAUT.EI1 / L


def test_720_degree_twist_of_a_taut_rod():
    angles = np.radians(np.arange(0.0, 721.0, 45.0))
    a = [(np.zeros(3), np.eye(3))] * len(angles)
    b = [(np.array([0.0, 0.0, L]), expm(np.array([0.0, 0.0, g]))) for g in angles]
    sols = solve_path(TAUT, 40, a, b, gravity=(0.0, 0.0, 0.0))
    assert all(s.converged and s.stable for s in sols)
    torque = np.array([s.wrench_a[5] for s in sols])        # twisting moment on clamp A
    exact = TAUT.GJ * angles / L
    straight = exact < GREENHILL
    # straight and twisted below the Greenhill moment: M = GJ phi / L, no bending
    assert np.abs(torque[straight] - exact[straight]).max() < 1e-8 * exact.max()
    bent = [np.abs(s.centerline[:, :2]).max() for s, ok in zip(sols, straight, strict=True) if ok]
    assert max(bent) < 1e-9
    first = int(np.argmin(straight))                        # first waypoint beyond it
    assert "bifurcation at WP" in sols[first].status
    assert "symmetry rule" in sols[first].status
    # beyond: the taut rod bends into a small helix; the moment stays GJ phi / L closely
    # and the end distance is held, so the rod is stretched (tension)
    assert torque[-1] == pytest.approx(exact[-1], rel=2e-3)
    assert 0.0 < np.abs(sols[-1].centerline[:, :2]).max() < 0.01 * L
    assert sols[-1].wrench_a[2] > 10.0                       # pulled towards B: tension
