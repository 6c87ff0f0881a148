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
from solver.rod.path import NEUTRAL_FLAG, RULE_SYMMETRY
from tests.test_rod_elastica import clamped

ZERO_G = (0.0, 0.0, 0.0)
I3 = np.eye(3)
L = 0.5
# soft bending about d1 (EI1 < EI2): a compressed column buckles along +-d2 (world y)
COLUMN = RodProperties(EA=1e6, EI1=1.0, EI2=3.0, GJ=0.7, rho_L=0.0, length=L)
SYMMETRY = "branch chosen by the symmetry rule"



def bifurcation(k: int) -> str:
    """Status of waypoint ``k`` (from 1) where the symmetry rule chose the branch, on a
    neutral family."""
    return f"bifurcation at WP {k}: branch chosen by {RULE_SYMMETRY}; {NEUTRAL_FLAG}"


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


def _ulps(value: float, k: int) -> float:
    """``value`` moved by ``k`` units in the last place."""
    for _ in range(abs(k)):
        value = float(np.nextafter(value, np.inf if k > 0 else -np.inf))
    return value


@pytest.mark.parametrize("ulps", [-1, 0, 1, 2])
def test_stiff_compression_out_of_plane_transition_flagged(ulps):
    """Failure 5 (EA = 1e7, EI1 = EI2): the planar buckled column leaves its plane between
    D/L = 0.5 and 0.3; that second bifurcation is marked too, not followed silently. The
    isotropic column between clamps on its axis is a neutral family (it can turn about
    the axis at no energy cost): every bent waypoint is flagged neutral and reported as
    the family's representative (mid-span towards +x = +d1 of clamp A), whatever the
    round-off: EA moved by a few ulps used to flip WP 4 between "bifurcation", "neutral"
    and "ok" (WP 3 used to read "ok")."""
    props = RodProperties(EA=_ulps(1e7, ulps), EI1=1.0, EI2=1.0, GJ=0.7, rho_L=0.0, length=L)
    sols = column(props, 20, [1.0, 0.9, 0.5, 0.3])
    assert all(s.converged and s.stable for s in sols)
    assert sols[0].status == "ok"
    assert sols[1].status == bifurcation(2)
    assert sols[2].status == NEUTRAL_FLAG
    assert sols[3].status == bifurcation(4)
    for sol in sols[1:3]:                 # planar: in the x-z plane, mid-span towards +x
        assert np.abs(sol.centerline[:, 1]).max() < 1e-9 * L
        assert sol.centerline[10, 0] > 0.05 * L
    # out of plane at WP 4: the side by the rule (quarter span towards +d2 = +y)
    assert sols[3].centerline[10, 0] > 0.05 * L and abs(sols[3].centerline[10, 1]) < 1e-9 * L
    assert sols[3].centerline[5, 1] > 0.01 * L


def test_stiff_column_ea_1e9_followed_fast_with_flags():
    """Failure 5 at EA = 1e9 (critical strain 1.6e-7: every sub-step of the end approach is
    far past the buckling load): followed over D/L = 1 ... 0.1, converged and stable, the
    two symmetric bifurcations (buckling at WP 2, leaving the plane at WP 5) flagged, every
    bent state flagged neutral (the family of turns about the axis). It took 802 Newton
    iterations at D/L = 0.9 and 458 s on the loaded machine; now ~30 iterations, ~10 s for
    the whole path (see docs/rod.md, case 5). The planar post-buckled force against the
    inextensible elastica (independent BVP solution) within the N = 20 discretisation error
    (measured 8.3e-3, 2.1e-3 at N = 40: second order) and against the same path at EA = 1e7
    within 2 P/EA (the extensibility and shear corrections, O(P/EA))."""
    props = RodProperties(EA=1e9, EI1=1.0, EI2=1.0, GJ=0.7, rho_L=0.0, length=L)
    distances = [1.0, 0.9, 0.7, 0.5, 0.4, 0.3, 0.2, 0.1]
    sols = column(props, 20, distances)
    assert all(s.converged and s.stable for s in sols)
    statuses = [s.status for s in sols]
    assert statuses[0] == "ok"
    assert statuses[1] == bifurcation(2)
    assert statuses[4] == bifurcation(5)
    assert [statuses[k] for k in (2, 3, 5, 6, 7)] == [NEUTRAL_FLAG] * 5
    assert sols[1].iterations < 100
    for sol in sols[1:4]:                 # planar, in the x-z plane
        assert np.abs(sol.centerline[:, 1]).max() < 1e-9 * L
    assert np.abs(sols[4].centerline[:, 1]).max() > 0.05 * L    # out of plane
    ref = clamped(1.0, L, (0.9 * L, 0.0, 0.0), 0.0,
                  lambda s: 2 * np.sqrt(0.1) * L * np.sin(2 * np.pi * s / L),
                  guess_force=(-40.0 / L**2, 0.0))
    force = float(np.linalg.norm(sols[1].wrench_a[:3]))
    assert force == pytest.approx(float(np.linalg.norm(ref["force"])), rel=1e-2)
    assert float(np.linalg.norm(sols[1].wrench_a[3:])) == pytest.approx(
        abs(ref["moment0"]), rel=1e-2)
    soft = column(RodProperties(EA=1e7, EI1=1.0, EI2=1.0, GJ=0.7, rho_L=0.0, length=L), 20,
                  distances[:2])[1]
    assert force == pytest.approx(float(np.linalg.norm(soft.wrench_a[:3])),
                                  rel=2.0 * force / 1e7)


def test_stiff_anisotropic_column_ea_1e9_converges_to_the_end():
    """Failure 5 with EI2 = 3 EI1 (no rotation family) at EA = 1e9: the column used to be
    NaN at D/L = 0.2 and 0.1 ("no equilibrium found", 46 s CPU for the path); now every
    waypoint converges (~8 s), planar (buckled along y, the soft direction) down to
    D/L = 0.3 with the force of the planar elastica (within the N = 20 discretisation
    error, measured 8.6e-3 at D/L = 0.5), out of plane at 0.2 with that bifurcation flagged.
    The same states are reached with 8 waypoints (0.9, 0.7, 0.5, 0.4, 0.3, 0.2, 0.1;
    measured identical to 4 digits)."""
    props = RodProperties(EA=1e9, EI1=1.0, EI2=3.0, GJ=0.7, rho_L=0.0, length=L)
    sols = column(props, 20, [1.0, 0.9, 0.5, 0.3, 0.2, 0.1])
    assert all(s.converged and s.stable for s in sols)
    assert [s.status for s in sols[2:4]] == ["ok", "ok"]
    assert sols[1].status.startswith("bifurcation at WP 2: " + SYMMETRY)
    assert sols[4].status.startswith("bifurcation at WP 5: " + SYMMETRY)
    for sol in sols[1:4]:
        assert np.abs(sol.centerline[:, 0]).max() < 1e-9 * L
        assert sol.centerline[10, 1] > 0.05 * L
    assert np.abs(sols[4].centerline[:, 0]).max() > 0.05 * L
    ref = clamped(1.0, L, (0.5 * L, 0.0, 0.0), 0.0,
                  lambda s: 2 * np.sqrt(0.5) * L * np.sin(2 * np.pi * s / L),
                  guess_force=(-40.0 / L**2, 0.0))
    assert float(np.linalg.norm(sols[2].wrench_a[:3])) == pytest.approx(
        float(np.linalg.norm(ref["force"])), rel=1e-2)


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
