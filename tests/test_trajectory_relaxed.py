"""The relaxed generator and the trajectory plan options (solver.trajectory, issue 14)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solver.errors import InputError
from solver.frames import ROT_X_PI, Pose
from solver.trajectory import (
    CableGeometry,
    EndMotion,
    EndPlan,
    MotionSettings,
    TrajectoryPlan,
    automatic_trajectory,
    force_free_offset,
    phase_durations,
    straight_trajectory,
)
from solver.trajectory.generate import TransferPath
from solver.trajectory.relaxed import continuous_rotvecs

CCI = Pose.from_rpy([0.0, 0.0, -0.06], [math.pi, 0.0, 0.0])
LENGTH = 0.3


@pytest.fixture
def cable1():
    """Cable 1 of the battery-modules sample: straight, stress-free supply; 180° bend."""
    a = EndMotion(Pose.from_rpy([0.015, -0.12, 0.14], [math.pi, math.pi / 2, 0.0]),
                  Pose.from_rpy([0.15, 0.08, 0.18], [math.pi, 0.0, 0.0]), 0.05, 0.03)
    b = EndMotion(Pose.from_rpy([0.435, -0.12, 0.14], [0.0, math.pi / 2, 0.0]),
                  Pose.from_rpy([0.3, 0.08, 0.18], [math.pi, 0.0, math.pi]), 0.05, 0.03)
    return a, b, CableGeometry(LENGTH, CCI, CCI)


MOTION = MotionSettings(0.05, 0.1, 1.5, 0.05)


def _clamps(poses_a, poses_b):
    return ([p @ CCI for p in poses_a], [p @ CCI @ ROT_X_PI for p in poses_b])


def test_force_free_offset_is_the_arc():
    L = 0.4
    assert np.allclose(force_free_offset(np.zeros(3), L), [0, 0, L])
    for th in (1e-6, 0.3, math.pi / 2, math.pi, 1.5 * math.pi):
        r = force_free_offset(np.array([0.0, th, 0.0]), L)  # bend about d2
        # circular arc of length L turning by th in the d3-d1 plane: radius L / th
        R = L / th
        assert np.allclose(r, [R * (1 - math.cos(th)), 0.0, R * math.sin(th)], atol=1e-10)
        assert np.linalg.norm(r) == pytest.approx(L * math.sin(th / 2) / (th / 2), rel=1e-9)
    # pure twist: the rod stays straight
    assert np.allclose(force_free_offset(np.array([0.0, 0.0, 1.0]), L), [0, 0, L])


def test_continuous_rotvecs_through_pi():
    angles = np.linspace(0.0, 1.2 * math.pi, 61)
    R = np.array([Pose.rot_y(t).rotation for t in angles])
    phi = continuous_rotvecs(R)
    assert np.allclose(phi[:, 1], angles, atol=1e-9)


def test_default_plan_is_the_paper_code(cable1):
    a, b, geo = cable1
    ref = straight_trajectory(a, b, 15, MOTION)
    for plan in (None, TrajectoryPlan()):
        tr = automatic_trajectory(a, b, 15, MOTION, plan=plan, geometry=geo)
        assert np.array_equal(tr.times, ref.times)
        for p, q in zip(tr.poses_a + tr.poses_b, ref.poses_a + ref.poses_b, strict=True):
            assert np.array_equal(p.position, q.position)
            assert np.array_equal(p.rotation, q.rotation)


@pytest.mark.parametrize("plan", [
    TrajectoryPlan("relaxed"),
    TrajectoryPlan("relaxed", 1.2, 1.0, EndPlan(0.02, -0.01, 0.1, 0.8), EndPlan(0.02, -0.01)),
    TrajectoryPlan("straight", 1.0, 3.0, EndPlan(0.03, 0.01, 0.2, 0.9),
                   EndPlan(0.0, 0.0, 0.0, 0.7)),
])
def test_marks_and_phase_timing(cable1, plan):
    """Supply at WP 1, mating at WP N, removal and mating phases as in the paper, the
    pre-pose at the end of the transfer, both plugs synchronised."""
    a, b, geo = cable1
    ref = phase_durations(a, b, MOTION)
    tr = automatic_trajectory(a, b, 15, MOTION, plan=plan, geometry=geo)
    assert tr.poses_a[0].is_close(a.supply, 1e-12) and tr.poses_b[0].is_close(b.supply, 1e-12)
    assert tr.poses_a[-1].is_close(a.mating, 1e-12) and tr.poses_b[-1].is_close(b.mating, 1e-12)
    assert tr.phase_times[0] == ref[0] and tr.phase_times[2] == ref[2]
    assert tr.phase_times[1] >= ref[1] * plan.transfer_time_scale * (1 - 1e-9)
    assert np.allclose(np.diff(tr.times), tr.duration / 14)
    assert np.array_equal(tr.taus_a, tr.taus_b) and tr.phases_a == tr.phases_b
    path = TransferPath(a, b, plan, geo)
    marks = np.cumsum((0.0,) + tr.phase_times)
    for g, end in (("a", a), ("b", b)):
        got = path.poses(g, tr.phase_times, marks)
        for pose, want in zip(got, (end.supply, end.removal_end, end.pre_pose, end.mating),
                              strict=True):
            assert pose.is_close(want, 1e-12)


def test_speeds_stay_nominal(cable1):
    """No plug moves faster than the nominal transfer speed or turns faster than the
    nominal rotation speed (sampled densely)."""
    a, b, geo = cable1
    for plan in (TrajectoryPlan("relaxed", relax_exponent=5.0),
                 TrajectoryPlan("straight", end_a=EndPlan(0.05, 0.02, 0.3, 0.6))):
        tr = automatic_trajectory(a, b, 2001, MOTION, plan=plan, geometry=geo)
        dt = tr.times[1] - tr.times[0]
        for poses in (tr.poses_a, tr.poses_b):
            steps = list(zip(poses[:-1], poses[1:], strict=True))
            v = [np.linalg.norm(q.position - p.position) / dt for p, q in steps]
            w = [Rotation.from_matrix(p.rotation.T @ q.rotation).magnitude() / dt
                 for p, q in steps]
            assert max(v) <= MOTION.transfer_speed * 1.01
            assert max(w) <= MOTION.rotation_speed * 1.01


def test_relaxed_keeps_the_force_free_chord(cable1):
    """With a stress-free supply the clamps' relative position is the force-free one, up
    to the pre-pose deviation blended in as s**k (small early in the transfer)."""
    a, b, geo = cable1
    k = 6.0
    path = TransferPath(a, b, TrajectoryPlan("relaxed", relax_exponent=k), geo)
    s = np.linspace(0.0, 1.0, 41)
    pa, ra = path.at(s)["a"]
    pb, rb = path.at(s)["b"]
    ca, cb = _clamps([Pose(r, p) for r, p in zip(ra, pa, strict=True)],
                     [Pose(r, p) for r, p in zip(rb, pb, strict=True)])
    Q = np.array([x.rotation.T @ y.rotation for x, y in zip(ca, cb, strict=True)])
    free = force_free_offset(continuous_rotvecs(Q), LENGTH)
    rel = np.array([x.rotation.T @ (y.position - x.position) for x, y in zip(ca, cb, strict=True)])
    dev_end = np.linalg.norm(rel[-1] - free[-1])
    assert dev_end > 0.01  # the mounted state is not force-free (compressed cable)
    err = np.linalg.norm(rel - free, axis=1)
    assert np.allclose(err, s ** k * dev_end, atol=1e-9)
    # the pair's midpoint moves on the straight line between its transfer end points
    mid = 0.5 * np.array([x.position + y.position for x, y in zip(ca, cb, strict=True)])
    line = mid[0] + s[:, None] * (mid[-1] - mid[0])
    assert np.allclose(mid, line, atol=1e-12)
    # the straight line compresses the cable mid-transfer; the relaxed one keeps the chord
    st = straight_trajectory(a, b, 41, MOTION)
    sa, sb = _clamps(st.poses_a, st.poses_b)
    d_straight = [np.linalg.norm(y.position - x.position) for x, y in zip(sa, sb, strict=True)]
    d_relaxed = np.linalg.norm(rel, axis=1)
    assert d_relaxed[20] > d_straight[20] + 0.02


def test_via_and_rotation_schedule(cable1):
    a, b, geo = cable1
    plan = TrajectoryPlan("straight", end_a=EndPlan(0.04, 0.01, 0.25, 0.75))
    path = TransferPath(a, b, plan, geo)
    pos, rot = path.at(np.array([0.0, 0.2, 0.5, 0.8, 1.0]))["a"]
    line = a.removal_end.position + 0.5 * (a.pre_pose.position - a.removal_end.position)
    want = line + 0.04 * np.array([0, 0, 1.0]) + 0.01 * path.lateral
    assert np.allclose(pos[2], want)
    assert abs(path.lateral[2]) < 1e-12 and np.linalg.norm(path.lateral) == pytest.approx(1)
    assert np.allclose(rot[1], a.supply.rotation) and np.allclose(rot[3], a.mating.rotation)
    half = Pose(a.supply.rotation.T @ rot[2]).rpy()
    assert np.linalg.norm(half) > 0  # turning in the middle of its window


@pytest.mark.parametrize("plan, field", [
    (TrajectoryPlan("curvy"), "kind"),
    (TrajectoryPlan("relaxed", transfer_time_scale=0.9), "transfer_time_scale"),
    (TrajectoryPlan("relaxed", relax_exponent=0.0), "relax_exponent"),
    (TrajectoryPlan(end_b=EndPlan(rotation_start=0.6, rotation_end=0.5)), "end_b.rotation_end"),
    (TrajectoryPlan(end_a=EndPlan(via_height=math.nan)), "end_a.via_height"),
])
def test_plan_validation(cable1, plan, field):
    a, b, geo = cable1
    with pytest.raises(InputError) as exc:
        automatic_trajectory(a, b, 15, MOTION, plan=plan, geometry=geo)
    assert exc.value.field == field


def test_relaxed_needs_the_geometry(cable1):
    a, b, _ = cable1
    with pytest.raises(InputError) as exc:
        automatic_trajectory(a, b, 15, MOTION, plan=TrajectoryPlan("relaxed"))
    assert exc.value.field == "kind"
