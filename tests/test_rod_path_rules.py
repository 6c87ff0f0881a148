"""Path following rules (issue 17): the answer does not depend on how densely the motion
is sampled (failures 1 and 2), a shape-guess restart is kept only when a continuation
confirms it, and gravity-loaded free ends are not flagged (failure 8)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solver.rod import PathOptions, RodProperties, solve_path
from solver.rod.geometry import expm

ZERO_G = (0.0, 0.0, 0.0)
I3 = np.eye(3)
# failure 1: straight rod twisted 90 deg at end B, then end B moved to (0.15, 0, 0.4) m
TWISTED = RodProperties(EA=1.2e7, EI1=1.0, EI2=3.0, GJ=0.7, rho_L=0.0, length=0.5)
R_B = expm(np.array([0.0, 0.0, np.pi / 2]))
END = np.array([0.15, 0.0, 0.4])


def twisted_path(k: int):
    """Waypoint 0 straight and twisted; then ``k`` waypoints along the straight motion."""
    a = [(np.zeros(3), I3)] * (k + 1)
    start = np.array([0.0, 0.0, TWISTED.length])
    b = [(start, R_B)] + [(start + w * (END - start), R_B) for w in np.linspace(0, 1, k + 1)[1:]]
    return a, b


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def test_large_step_follows_the_motion_like_a_fine_path():
    a, b = twisted_path(1)
    coarse = solve_path(TWISTED, 60, a, b, gravity=ZERO_G)[-1]
    a, b = twisted_path(40)
    fine = solve_path(TWISTED, 60, a, b, gravity=ZERO_G)[-1]
    assert coarse.status == "ok" and fine.status == "ok"
    # the branch of the fine paths: T_A = (-6.69, -7.81, 4.46) N*m, 15.42 J
    assert fine.wrench_a[3:] == pytest.approx([-6.69, -7.81, 4.46], abs=0.02)
    assert fine.energy == pytest.approx(15.42, abs=0.02)
    assert rel(coarse.wrench_a, fine.wrench_a) < 1e-6
    assert coarse.energy == pytest.approx(fine.energy, rel=1e-8)


def test_restart_from_a_guess_is_confirmed_by_continuation():
    """Predictor budget 0: every sub-step that approaches the ends tries the strain-free
    guess first; it is kept only where the forward continuation reaches the same state,
    so the result is the fine path's."""
    a, b = twisted_path(1)
    forced = solve_path(TWISTED, 60, a, b, gravity=ZERO_G,
                        options=PathOptions(predictor_iterations=0))[-1]
    a, b = twisted_path(40)
    fine = solve_path(TWISTED, 60, a, b, gravity=ZERO_G)[-1]
    assert forced.converged
    assert "restart not confirmed" not in forced.status
    assert rel(forced.wrench_a, fine.wrench_a) < 1e-6


@pytest.mark.slow
def test_large_step_at_800_elements():
    """The issue's case: 2 waypoints at 800 elements ended on another branch (T_A =
    (3.60, 11.08, 6.28) N*m, 17.72 J) unflagged; now the fine paths' branch."""
    a, b = twisted_path(1)
    coarse = solve_path(TWISTED, 800, a, b, gravity=ZERO_G)[-1]
    assert coarse.status == "ok"
    assert coarse.wrench_a[3:] == pytest.approx([-6.694, -7.808, 4.461], abs=2e-3)
    assert coarse.energy == pytest.approx(15.4166, abs=1e-3)


def _random_motion(seed: int):
    rng = np.random.default_rng(seed)
    ra = Rotation.from_rotvec(rng.normal(scale=0.25, size=3)).as_matrix()
    rb = Rotation.from_rotvec(rng.normal(scale=0.25, size=3)).as_matrix()
    pb = np.array([rng.normal(scale=0.02), rng.normal(scale=0.02), 0.3 * (1 - rng.uniform(0.04,
                                                                                            0.12))])
    return ra, rb, pb


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_sampling_density_does_not_change_the_answer_with_gravity(seed):
    """Failure 2: a large 3-D motion with gravity given as 2 waypoints ends where the same
    motion sampled at 41 waypoints does (or says it cannot tell)."""
    props = RodProperties(EA=5e6, EI1=0.5, EI2=0.7, GJ=0.35, rho_L=0.62, length=0.3)
    ra, rb, pb = _random_motion(seed)
    a0, b0 = (np.zeros(3), I3), (np.array([0.0, 0.0, 0.3]), I3)
    ts = np.linspace(0.0, 1.0, 41)
    rva, rvb = Rotation.from_matrix(ra).as_rotvec(), Rotation.from_matrix(rb).as_rotvec()
    fine_a = [(np.zeros(3), expm(t * rva)) for t in ts]
    fine_b = [(b0[0] + t * (pb - b0[0]), expm(t * rvb)) for t in ts]
    g = (0.0, 0.0, -9.81)
    fine = solve_path(props, 30, fine_a, fine_b, gravity=g)[-1]
    coarse = solve_path(props, 30, [a0, fine_a[-1]], [b0, fine_b[-1]], gravity=g)[-1]
    assert fine.converged
    if coarse.status == "ok" and fine.status == "ok":
        assert rel(coarse.wrench_a, fine.wrench_a) < 1e-6
        assert rel(coarse.wrench_b, fine.wrench_b) < 1e-6
    else:
        assert coarse.status != "ok" or fine.status != "ok"


def test_gravity_cantilever_not_flagged_as_snap_through():
    """Failure 8: a free-end cantilever under its own weight was flagged snap_through with
    "energy change -0 J" (the start state is straight, not loaded)."""
    props = RodProperties(EA=1e7, EI1=1.0, EI2=1.0, GJ=0.7, rho_L=0.5, length=1.0)
    horizontal = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # d3 = +y
    sols = solve_path(props, 40, [(np.zeros(3), horizontal)] * 3, None)
    for s in sols:
        assert s.converged and s.stable
        assert not s.snap_through and s.warnings == [] and s.status == "ok"
        # the whole weight and its moment are carried by clamp A
        assert s.wrench_a[2] == pytest.approx(-props.rho_L * 9.81 * props.length, rel=1e-9)
    # heavy: the tip sags well below the clamp (a large shape change from the start)
    assert sols[0].centerline[-1, 2] < -0.2
