"""Leaving a straight rod while the ends approach: strain-free guess and path continuity."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solver.rod import PathOptions, RodProperties, solve_path
from solver.rod import energy as en
from solver.rod.model import Discretization
from solver.rod.shape import hermite_frames, total_twist

I3 = np.eye(3)
ZERO_G = (0.0, 0.0, 0.0)
CU = RodProperties(EA=5e6, EI1=0.5, EI2=0.5, GJ=0.35, rho_L=0.62, length=0.3)


def ry(deg: float) -> np.ndarray:
    return Rotation.from_rotvec([0.0, np.radians(deg), 0.0]).as_matrix()


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def test_straight_rod_clamps_rotated_inwards_while_ends_approach():
    """Like WP 4 -> 5 of the battery-module study: few iterations, same answer as the slow
    continuation (no strain-free guess)."""
    L = CU.length
    a = [(np.zeros(3), I3), (np.zeros(3), ry(10.0))]
    b = [(np.array([0.0, 0.0, L]), I3), (np.array([0.0, 0.0, 0.95 * L]), ry(-10.0))]
    fast = solve_path(CU, 60, a, b, gravity=ZERO_G)
    slow = solve_path(CU, 60, a, b, gravity=ZERO_G, options=PathOptions(shape_guess=False))
    assert all(s.converged and s.stable for s in fast + slow)
    assert fast[1].iterations <= 40
    # the case this is about: the plain continuation took 201 iterations (> 2 x the
    # guess's 38) until the closure correction of trial steps (problem.closure_correction)
    # removed its crawl; now both are fast
    assert slow[1].iterations <= 40
    assert rel(fast[1].wrench_a, slow[1].wrench_a) < 1e-6
    assert rel(fast[1].wrench_b, slow[1].wrench_b) < 1e-6
    assert fast[1].energy == pytest.approx(slow[1].energy, rel=1e-8)
    assert np.abs(fast[1].centerline - slow[1].centerline).max() < 1e-6 * L
    assert fast[1].centerline[:, 0].max() > 0.05 * L            # arch towards +x


def test_hermite_frames_fit_the_clamps_without_strain():
    disc = Discretization.build(CU, 80)
    L = CU.length
    ra, rb = ry(20.0), ry(-35.0) @ Rotation.from_rotvec([0.0, 0.0, 0.4]).as_matrix()
    pa, pb = np.zeros(3), np.array([0.01, 0.02, 0.8 * L])
    fr = hermite_frames(disc.n, L, pa, ra, pb, rb, twist_hint=0.0)
    assert fr is not None
    assert np.abs(np.einsum("nji,njk->nik", fr, fr) - I3).max() < 1e-12
    assert np.allclose(fr[0], ra) and np.allclose(fr[-1], rb)
    # the centre line integrated from clamp A without axial force nearly closes at clamp B
    ct = en.chord_terms(disc, fr, disc.node_loads(np.zeros(3)))
    x, _, _ = en.positions_from_chords(disc, ct, pa, np.zeros(3))
    assert np.linalg.norm(x[-1] - pb) < 1e-3 * L
    assert abs(total_twist(fr)) < np.pi
    # a full extra turn of the previous state is kept
    fr2 = hermite_frames(disc.n, L, pa, ra, pb, rb, twist_hint=total_twist(fr) + 2 * np.pi)
    assert total_twist(fr2) - total_twist(fr) == pytest.approx(2 * np.pi, abs=0.01)
    assert hermite_frames(disc.n, L, pa, ra, np.array([0.0, 0.0, L]), rb) is None


def test_guess_not_connected_to_the_path_is_rejected():
    """A column buckled towards -y (by the path history) is compressed further with parallel
    clamps. The strain-free guess lifts towards +y (the soft direction); forced at every
    step (predictor budget 0) its mirrored state is not connected to the previous one and
    is rejected, so the continuation result is kept."""
    props = RodProperties(EA=1e6, EI1=0.5, EI2=0.8, GJ=0.35, rho_L=0.0, length=0.3)
    L = props.length
    rx = Rotation.from_rotvec([np.radians(8.0), 0.0, 0.0]).as_matrix()   # d3 towards -y
    a = [(np.zeros(3), I3), (np.zeros(3), rx), (np.zeros(3), I3), (np.zeros(3), I3)]
    b = [(np.array([0.0, 0.0, L]), I3), (np.array([0.0, 0.0, 0.96 * L]), rx.T),
         (np.array([0.0, 0.0, 0.94 * L]), I3), (np.array([0.0, 0.0, 0.9 * L]), I3)]
    forced = PathOptions(predictor_iterations=0)
    got = solve_path(props, 40, a, b, gravity=ZERO_G, options=forced)
    ref = solve_path(props, 40, a, b, gravity=ZERO_G, options=PathOptions(shape_guess=False))
    assert all(s.converged and s.stable for s in got + ref)
    for g, r in zip(got, ref, strict=True):
        assert np.abs(g.centerline - r.centerline).max() < 1e-6 * L
    assert got[-1].centerline[:, 1].min() < -0.05 * L            # still buckled towards -y
    assert rel(got[-1].wrench_a, ref[-1].wrench_a) < 1e-6


def test_battery_module_transfer_step_is_fast():
    """Shape of cable 1 of the battery-module study around WP 4 -> 5 (straight, then the
    ends approach by 5.4 % while both clamps turn 5.5 deg inwards)."""
    L = CU.length
    a = [(np.zeros(3), I3), (np.zeros(3), ry(5.54))]
    b = [(np.array([0.0, 0.0, L]), I3), (np.array([0.0, 0.0, 0.9465 * L]), ry(-5.54))]
    sols = solve_path(CU, 100, a, b, gravity=ZERO_G)
    assert sols[1].converged and sols[1].stable
    assert sols[1].iterations <= 30


def test_branch_left_from_straight_matches_a_refined_path():
    """Random 3D clamp motion from the straight rod: the old coarse continuation landed on
    another branch (energy 1.81 J instead of 1.25 J, unflagged); the result with the
    strain-free guess equals a path refined geometrically from t = 1e-5."""
    props = RodProperties(EA=5e6, EI1=0.5, EI2=0.7, GJ=0.35, rho_L=0.62, length=0.3)
    L = props.length
    ra = Rotation.from_rotvec([0.08429396311501831, 0.12570551455204876,
                               -0.09199876900106617]).as_matrix()
    rb = Rotation.from_rotvec([-0.00640368493734293, 0.00486932830699988,
                               0.14870810223007833]).as_matrix()
    pb = np.array([0.00710558091369782, -0.01219277544010459, 0.29257608260708556])
    a0, b0 = (np.zeros(3), I3), (np.array([0.0, 0.0, L]), I3)
    got = solve_path(props, 40, [a0, (np.zeros(3), ra)], [b0, (pb, rb)], gravity=ZERO_G)[-1]
    ts = np.concatenate([[0.0], np.geomspace(1e-5, 1.0, 30)])
    fine_a = [(np.zeros(3), Rotation.from_rotvec(t * Rotation.from_matrix(ra).as_rotvec())
               .as_matrix()) for t in ts]
    fine_b = [(b0[0] + t * (pb - b0[0]), Rotation.from_rotvec(
        t * Rotation.from_matrix(rb).as_rotvec()).as_matrix()) for t in ts]
    ref = solve_path(props, 40, fine_a, fine_b, gravity=ZERO_G,
                     options=PathOptions(shape_guess=False))[-1]
    assert got.converged and ref.converged
    assert got.iterations <= 40
    assert got.energy == pytest.approx(ref.energy, rel=1e-8)
    assert rel(got.wrench_a, ref.wrench_a) < 1e-6
    assert np.abs(got.centerline - ref.centerline).max() < 1e-6 * L
