"""Bifurcations on the path (issue 17, failures 3 and 5): where the followed branch loses
stability at a symmetric state, the branch is chosen by the documented symmetry rule
(docs/rod.md) and the waypoint says so; where the motion itself selects the branch
(an imperfect path) the waypoint is "ok"."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solver.rod import RodProperties, solve_path
from tests.test_rod_elastica import clamped

ZERO_G = (0.0, 0.0, 0.0)
I3 = np.eye(3)
L = 0.5
# soft bending about d1 (EI1 < EI2): a compressed column buckles along +-d2 (world y)
COLUMN = RodProperties(EA=1e6, EI1=1.0, EI2=3.0, GJ=0.7, rho_L=0.0, length=L)
SYMMETRY = "branch chosen by the symmetry rule"


def column(props: RodProperties, n: int, distances: list[float]):
    """Clamp A fixed at the origin, clamp B on the axis at ``distances`` (of L), both
    frames the identity: a perfectly straight, symmetric column compressed."""
    a = [(np.zeros(3), I3)] * len(distances)
    b = [(np.array([0.0, 0.0, d * L]), I3) for d in distances]
    return solve_path(props, n, a, b, gravity=ZERO_G)


def test_euler_column_bifurcation_flagged_with_the_symmetry_rule():
    sols = column(COLUMN, 30, [1.0, 0.95, 0.9])
    assert all(s.converged and s.stable for s in sols)
    assert sols[0].status == "ok"
    assert sols[1].status.startswith("bifurcation at WP 2: " + SYMMETRY)
    assert sols[2].status == "ok"                 # followed on the chosen branch
    mid = sols[2].centerline[15]
    assert mid[1] > 0.05 * L                      # the rule: mid-span towards +d2 (d1: 0)
    assert abs(mid[0]) < 1e-9
    # the post-buckled force against an independent elastica solution (planar, EI1)
    ref = clamped(COLUMN.EI1, L, (0.9 * L, 0.0, 0.0), 0.0,
                  lambda s: 2 * np.sqrt(0.1) * L * np.sin(2 * np.pi * s / L),
                  guess_force=(-40.0 / L**2, 0.0))
    f_ref = float(np.linalg.norm(ref["force"]))
    assert f_ref > 4 * np.pi**2 * COLUMN.EI1 / L**2
    assert np.linalg.norm(sols[2].wrench_a[:3]) == pytest.approx(f_ref, rel=5e-3)


@pytest.mark.parametrize("n, distances", [(20, [1.0, 0.9]), (40, [1.0, 0.97, 0.93, 0.9])])
def test_branch_choice_independent_of_elements_and_waypoints(n, distances):
    sols = column(COLUMN, n, distances)
    assert all(s.converged for s in sols)
    assert any(SYMMETRY in s.status for s in sols)
    assert sols[-1].centerline[n // 2, 1] > 0.05 * L


def test_imperfect_path_is_chosen_by_the_motion_and_not_flagged():
    """Clamps turned 5 deg inwards about x (the soft bending axis d1) before the ends
    approach: the motion selects the side (+y), the arch stays in its plane (stiffer out
    of it), nothing is ambiguous."""
    rx = Rotation.from_rotvec([np.radians(-5.0), 0.0, 0.0]).as_matrix()   # d3 towards +y
    a = [(np.zeros(3), I3), (np.zeros(3), rx)]
    b = [(np.array([0.0, 0.0, L]), I3), (np.array([0.0, 0.0, 0.95 * L]), rx.T)]
    sols = solve_path(COLUMN, 30, a, b, gravity=ZERO_G)
    assert [s.status for s in sols] == ["ok", "ok"]
    assert sols[1].centerline[15, 1] > 0.02 * L
    assert np.abs(sols[1].centerline[:, 0]).max() < 1e-9


def test_stiff_plane_tilt_buckles_sideways_by_the_symmetry_rule():
    """Clamps turned 5 deg inwards about y: the rod is bent about its STIFF axis d2
    (EI2 = 3 EI1), and with the ends at 0.95 L that planar (x-z) arch is unstable
    (reduced Hessian eigenvalue < 0); the stable state buckles sideways, to +-y with equal
    energy: a symmetric bifurcation, marked, the side the rule's (+d2 = +y). This test
    used to assert "ok" for this case (its planar premise was wrong: the state it got was
    already out of plane, mid-span y = +0.068 m, unflagged)."""
    ry = Rotation.from_rotvec([0.0, np.radians(5.0), 0.0]).as_matrix()
    a = [(np.zeros(3), I3), (np.zeros(3), ry)]
    b = [(np.array([0.0, 0.0, L]), I3), (np.array([0.0, 0.0, 0.95 * L]), ry.T)]
    sols = solve_path(COLUMN, 30, a, b, gravity=ZERO_G)
    assert sols[0].status == "ok"
    assert sols[1].status.startswith("bifurcation at WP 2: " + SYMMETRY)
    assert sols[1].converged and sols[1].stable
    mid = sols[1].centerline[15]
    assert mid[0] > 0.01 * L and mid[1] > 0.1 * L               # +x (the tilt), +y (rule)
    # its mirror image in y is an equilibrium of the same clamps with the same energy
    # (the other, equally valid branch)
    from solver.rod import solve_static
    from solver.rod.statics import RodState
    flip = np.array([1.0, -1.0, 1.0])
    frames = sols[1].node_frames * flip[None, :, None]
    frames[:, :, 1] *= -1.0                     # reflection y -> -y, flip d2
    res = solve_static(COLUMN, 30, a[1], b[1], gravity=ZERO_G,
                       initial_state=RodState(frames, sols[1].centerline * flip))
    assert res.converged and res.iterations <= 2
    assert res.energy == pytest.approx(sols[1].energy, rel=1e-9)


def test_stiff_compression_out_of_plane_transition_flagged():
    """Failure 5 (EA = 1e7, EI1 = EI2): the planar buckled column leaves its plane between
    D/L = 0.5 and 0.3; that second bifurcation is marked too, not followed silently."""
    props = RodProperties(EA=1e7, EI1=1.0, EI2=1.0, GJ=0.7, rho_L=0.0, length=L)
    sols = column(props, 20, [1.0, 0.9, 0.5, 0.3])
    assert all(s.converged and s.stable for s in sols)
    assert SYMMETRY in sols[1].status and "WP 2" in sols[1].status
    assert sols[2].status == "ok"
    assert "bifurcation at WP 4" in sols[3].status


def test_coincident_clamps_no_runtime_warning():
    """D = 0 (both clamp points coincide): no divide-by-zero in the strain-free guess; the
    waypoint is either solved or reported as not converged with NaN numbers."""
    props = RodProperties(EA=1e7, EI1=1.0, EI2=1.0, GJ=0.7, rho_L=0.0, length=L)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        sols = column(props, 12, [1.0, 0.0])
    last = sols[-1]
    if last.converged:
        assert np.isfinite(last.wrench_a).all()
    else:
        assert last.status.startswith("not converged: ")
        assert np.isnan(last.wrench_a).all()
