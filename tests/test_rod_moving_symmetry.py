"""The symmetry rule with clamps that move (solver/rod/symmetry.py, docs/rod.md
"Bifurcations"): a reflection symmetry moves with clamp A, so the previous state is
tested against the mirror plane of the previous clamps and the result against that of the
new ones.

Case: cable 2 of the reference study (samples/battery_modules/battery_modules_cu.toml,
isotropic HV-50-Cu, L = 0.45 m), waypoints 4-6. From WP 4 (straight, end distance L) to
WP 5 the clamps rise and move sideways (+y) while the ends approach to 0.960 L and tilt
up by 5.3 deg: the rod arches up in the x-z plane, the plane of both clamp tangents. The
problem is symmetric under the reflection y -> -y about that plane at every waypoint. The
planar state never loses stability on the way: followed in 31 steps, the lowest
eigenvalue of the reduced Hessian (out-of-plane mode) has its minimum 0.0375 x
mode_stiffness at t ~ 1e-3 of the interval, where the straight rod buckles in the plane
(measured 3.749e-2, 3.756e-2, 3.758e-2, 3.758e-2, 3.758e-2 at N = 25, 50, 100, 200, 400).
No branch is chosen: "ok" at every N. Before, the previous state (in the plane y = -0.2 m
of WP 4) was tested against the plane of WP 5's clamps (y = -0.176 m), so the problem
counted as one without a reflection, and then an escape step along a zero-slope mode
inside Newton from the strain-free guess (at N = 26, 27, 33, 58-69, 71, 87-124, 152 of
N = 20-160) flagged "bifurcation at WP 5", and the selection sample recommended no
gripper for that reference cable.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from solver.rod import RodProperties, solve_path
from solver.rod.model import Discretization
from solver.rod.newton import SolverOptions, element_hessians, mode_stiffness
from solver.rod.path import _interp
from solver.rod.problem import Clamps, Problem, RodState
from solver.rod.stability import condense, condensed_lowest_eigenvalue
from solver.rod.symmetry import BROKEN, KEPT, rule_image

SAMPLE = (Path(__file__).resolve().parents[1] / "samples" / "battery_modules"
          / "battery_modules_cu.toml")


@pytest.fixture(scope="module")
def cable_2():
    """Rod properties, clamp poses of WP 4-6 and gravity of the reference cable 2, built as
    the study builds them."""
    from solver.scenario import load_scenario
    from solver.study import cable_trajectory, clamp_poses

    sc = load_scenario(SAMPLE)
    cab = next(c for c in sc.cables if c.name == "cable 2")
    _, poses = cable_trajectory(sc, cab)
    ca, cb = clamp_poses(sc, cab, poses)
    p = cab.parameters
    props = RodProperties(EA=p["EA"], EI1=p["EI1"], EI2=p["EI2"], GJ=p["GJ"],
                          rho_L=p["rho_L"], length=cab.length)
    assert props.EI1 == props.EI2                        # isotropic: the reported case
    return props, ca[3:6], cb[3:6], np.asarray(sc.settings.gravity, dtype=float)


def test_cable_2_verdict_does_not_depend_on_the_element_count(cable_2):
    props, ca, cb, g = cable_2
    L = props.length
    force = {}
    for n in (25, 50, 100, 200):
        sols = solve_path(props, n, ca, cb, gravity=g)
        assert [s.status for s in sols] == ["ok"] * 3, n
        # the arch stays in the plane of the clamp tangents (the symmetric state)
        for s, (p_a, _) in zip(sols, ca, strict=True):
            assert np.abs(s.centerline[:, 1] - p_a[1]).max() < 1e-9 * L
        force[n] = sols[1].wrench_a[:3]
    # the same branch at every N: WP 5's force converges at second order
    # (|F| = 84.51 N; differences to N = 200: 0.44, 0.105, 0.021 N)
    d = {n: float(np.linalg.norm(force[n] - force[200])) for n in (25, 50, 100)}
    assert d[100] < 1e-3 * np.linalg.norm(force[200])
    assert 3.0 < d[25] / d[50] < 5.0


def test_cable_2_planar_state_stays_stable_from_wp_4_to_5(cable_2):
    """The physics behind "ok": along the interval (positions linear, rotations slerp, as
    the path follows it) the followed state is stable throughout: the lowest eigenvalue of
    the reduced Hessian never crosses zero."""
    props, ca, cb, g = cable_2
    (a0, a1), (b0, b1) = ca[:2], cb[:2]
    ts = np.concatenate([[0.0], np.geomspace(1e-4, 1.0, 30)])
    pa = [_interp(*a0, *a1, t) for t in ts]
    pb = [_interp(*b0, *b1, t) for t in ts]
    for n in (25, 50):
        sols = solve_path(props, n, pa, pb, gravity=g)
        assert all(s.status == "ok" for s in sols)
        disc = Discretization.build(props, n)
        loads = disc.node_loads(g)
        lam = []
        for s, a, b in zip(sols[1:], pa[1:], pb[1:], strict=True):
            prob = Problem(disc, Clamps(a[0], a[1], b[0], b[1]), loads)
            ev = prob.evaluate(s.node_frames.copy(), None)
            h9 = element_hessians(disc, s.node_frames, ev.x, ev.et, SolverOptions())
            lam.append(condensed_lowest_eigenvalue(condense(h9, False)))
        low = np.array(lam) / mode_stiffness(disc)
        # measured minimum 0.0375 (both N) at t ~ 1e-3, where the straight rod buckles in
        # the plane of the clamp tangents (an imperfect bifurcation: the tilt decides)
        assert low.min() == pytest.approx(0.0375, abs=3e-3)
        assert 3e-4 < ts[1:][int(np.argmin(low))] < 3e-3


def test_rule_image_against_the_plane_of_each_states_own_clamps():
    """A symmetric state and the result of a step whose clamps moved along the mirror
    normal: kept if the result is the symmetric state moved with them; the side of a
    broken one is where its mid-span lies relative to the new plane, not the direction
    of its displacement (which contains the clamps' motion)."""
    props = RodProperties(EA=1e6, EI1=1.0, EI2=3.0, GJ=0.7, rho_L=0.0, length=0.5)
    L, n, eye = props.length, 20, np.eye(3)
    # buckled column between clamps on z; EI1 < EI2: it buckles towards +d2 = +y
    sol = solve_path(props, n, [(np.zeros(3), eye)] * 2,
                     [(np.array([0.0, 0.0, L]), eye), (np.array([0.0, 0.0, 0.9 * L]), eye)],
                     gravity=np.zeros(3))[-1]
    old = Clamps(np.zeros(3), eye, np.array([0.0, 0.0, 0.9 * L]), eye)
    before = RodState(np.repeat(eye[None], n + 1, axis=0),
                      np.linspace(0.0, 0.9 * L, n + 1)[:, None] * np.array([0.0, 0.0, 1.0]))
    loads = np.zeros((n + 1, 3))
    amp = float(sol.centerline[n // 2, 1])
    assert amp > 0.05 * L
    move = np.array([0.0, -4.0 * amp, 0.0])        # along -d2, farther than the buckle
    new = Clamps(old.p_a + move, eye, old.p_b + move, eye)
    # the symmetric state moved with the clamps keeps the reflection (before: "no
    # reflection", the previous state tested against the new plane)
    moved = RodState(before.frames, before.positions + move)
    assert rule_image(before, new, loads, moved, L, old) == (None, KEPT)
    # the buckled state moved with them lies on the rule's side (+y of the new plane)
    # although its mid-span moved towards -y
    up = RodState(sol.node_frames, sol.centerline + move)
    assert rule_image(before, new, loads, up, L, old) == (None, BROKEN)
    # its mirror image is mapped onto it
    flip = np.array([1.0, -1.0, 1.0])
    frames = sol.node_frames * flip[None, :, None]
    frames[:, :, 1] *= -1.0
    down = RodState(frames, sol.centerline * flip + move)
    image, verdict = rule_image(before, new, loads, down, L, old)
    assert verdict == BROKEN
    assert np.abs(image.positions - up.positions).max() < 1e-12
    assert np.abs(image.frames - up.frames).max() < 1e-12
    # previous clamps without the y-reflection (end B off the plane): only the x-reflection
    # holds over the step, and the result keeps it
    aside = Clamps(old.p_a, eye, old.p_b + np.array([0.0, 0.01, 0.0]), eye)
    assert rule_image(before, new, loads, up, L, aside) == (None, KEPT)
