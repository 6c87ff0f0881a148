"""Automatic trajectories (SPEC section 4) and the battery-modules reference scene."""

from __future__ import annotations

import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solver.errors import InputError
from solver.frames import Pose
from solver.trajectory import (
    Delay,
    EndMotion,
    MotionSettings,
    automatic_trajectory,
    gripper_times,
    phase_durations,
    pose_at,
    poses_at,
)
from solver.units import (
    ACCELERATION,
    ANGLE,
    ANGULAR_VELOCITY,
    FORCE,
    LENGTH,
    TIME,
    VELOCITY,
    parse_quantity,
)

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "samples" / "battery_modules"
DEG = math.pi / 180


def rot_angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    return float(np.linalg.norm(Rotation.from_matrix(Ra.T @ Rb).as_rotvec()))


@pytest.fixture
def ends() -> tuple[EndMotion, EndMotion]:
    """A cable lying along world x in a tray, mounted into two downward sockets."""
    a = EndMotion(Pose.from_rpy([0.0, 0.0, 0.1], [math.pi, math.pi / 2, 0.0]),
                  Pose.from_rpy([0.2, 0.3, 0.2], [math.pi, 0.0, 0.0]), 0.06, 0.03)
    b = EndMotion(Pose.from_rpy([0.5, 0.0, 0.1], [0.0, math.pi / 2, 0.0]),
                  Pose.from_rpy([0.4, 0.35, 0.25], [0.0, math.pi, 0.0]), 0.06, 0.04)
    return a, b


def test_endpoints_are_supply_and_mating(ends):
    a, b = ends
    tr = automatic_trajectory(a, b)
    assert len(tr.times) == len(tr.poses_a) == len(tr.poses_b) == 15
    assert tr.poses_a[0].is_close(a.supply) and tr.poses_b[0].is_close(b.supply)
    assert tr.poses_a[-1].is_close(a.mating) and tr.poses_b[-1].is_close(b.mating)
    assert tr.phases_a[0] == "removal" and tr.phases_a[-1] == "mating"


def test_constant_time_rate(ends):
    tr = automatic_trajectory(*ends, n_waypoints=9)
    assert tr.times[0] == 0.0
    assert tr.times[-1] == pytest.approx(sum(tr.phase_times))
    assert np.allclose(np.diff(tr.times), tr.times[-1] / 8)


def test_phase_durations_are_the_longer_of_both(ends):
    a, b = ends
    s = MotionSettings()
    pt = phase_durations(a, b, s)
    da, db = a.nominal_durations(s), b.nominal_durations(s)
    assert pt == tuple(max(x, y) for x, y in zip(da, db, strict=True))
    assert pt[0] == pytest.approx(0.06 / s.removal_speed)
    assert pt[2] == pytest.approx(0.04 / s.mating_speed)
    dist = np.linalg.norm(a.pre_pose.position - a.removal_end.position)
    assert da[1] == pytest.approx(max(dist / s.transfer_speed, (math.pi / 2) / s.rotation_speed))


def test_transfer_limited_by_rotation_speed():
    a = EndMotion(Pose(), Pose.from_rpy([0, 0, 0.01], [0, 0, math.pi / 2]), 0.0, 0.0)
    pt = phase_durations(a, a, MotionSettings(rotation_speed=0.5))
    assert pt == pytest.approx((0.0, math.pi, 0.0))


def test_removal_is_purely_vertical(ends):
    a, b = ends
    pt = phase_durations(a, b)
    taus = np.linspace(0.0, pt[0], 11)
    for end in (a, b):
        for p in poses_at(end, pt, taus):
            assert np.allclose(p.position[:2], end.supply.position[:2], atol=1e-12)
            assert np.allclose(p.rotation, end.supply.rotation, atol=1e-12)
        zs = [p.position[2] for p in poses_at(end, pt, taus)]
        assert np.allclose(np.diff(zs), end.removal_height / 10)  # constant speed, both together


def test_pre_pose_reached_at_end_of_transfer(ends):
    a, b = ends
    pt = phase_durations(a, b)
    for end in (a, b):
        pre = pose_at(end, pt, pt[0] + pt[1])
        assert pre.is_close(end.pre_pose)
        assert np.allclose(pre.position,
                           end.mating.position - end.pre_pose_distance * end.mating.rotation[:, 2])
        assert np.allclose(pre.rotation, end.mating.rotation)
        assert pose_at(end, pt, pt[0]).is_close(end.removal_end)


def test_transfer_is_straight_with_constant_rotation_rate(ends):
    a, b = ends
    pt = phase_durations(a, b)
    taus = pt[0] + np.linspace(0.0, pt[1], 13)
    for end in (a, b):
        poses = poses_at(end, pt, taus)
        pairs = list(zip(poses[:-1], poses[1:], strict=True))
        steps = [rot_angle(p.rotation, q.rotation) for p, q in pairs]
        assert np.allclose(steps, end.transfer_angle() / 12, atol=1e-9)
        pos = np.array([p.position for p in poses])
        d = np.diff(pos, axis=0)
        assert np.allclose(d, d[0], atol=1e-12)  # straight line at constant velocity
        # one fixed rotation axis: the relative rotation of each step is the same
        rel = [Rotation.from_matrix(p.rotation.T @ q.rotation).as_rotvec()
               for p, q in pairs]
        assert np.allclose(rel, rel[0], atol=1e-9)


def test_mating_is_along_insertion(ends):
    a, b = ends
    pt = phase_durations(a, b)
    taus = pt[0] + pt[1] + np.linspace(0.0, pt[2], 7)
    for end in (a, b):
        poses = poses_at(end, pt, taus)
        ez = end.mating.rotation[:, 2]
        for p in poses:
            off = end.mating.position - p.position
            assert np.allclose(off - np.dot(off, ez) * ez, 0.0, atol=1e-12)
            assert np.dot(off, ez) >= -1e-12
            assert np.allclose(p.rotation, end.mating.rotation)


def test_phases_synchronised(ends):
    """Both plugs start and finish each phase at the same moment (the slower one paced)."""
    a, b = ends
    pt = phase_durations(a, b)
    bounds = np.cumsum((0.0,) + pt)
    for end in (a, b):
        marks = [end.supply, end.removal_end, end.pre_pose, end.mating]
        for t, mark in zip(bounds, marks, strict=True):
            assert pose_at(end, pt, t).is_close(mark)
    # the mating of a (shorter way) is paced to that of b: its speed is lower than nominal
    s = MotionSettings()
    v_a = a.pre_pose_distance / pt[2]
    assert v_a < s.mating_speed and b.pre_pose_distance / pt[2] == pytest.approx(s.mating_speed)
    tr = automatic_trajectory(a, b, n_waypoints=31)
    assert tr.phases_a == tr.phases_b


def test_delay_semantics(ends):
    a, b = ends
    ref = automatic_trajectory(a, b)
    d = Delay("a", 5, 12, 0.8)
    tr = automatic_trajectory(a, b, delays=[d])
    assert np.array_equal(tr.times, ref.times)
    for k in range(15):
        assert tr.poses_b[k].is_close(ref.poses_b[k])
        if 5 <= k + 1 <= 12:
            want = pose_at(a, ref.phase_times, max(ref.times[k] - 0.8, 0.0))
            assert tr.poses_a[k].is_close(want)
            assert tr.taus_a[k] == pytest.approx(max(ref.times[k] - 0.8, 0.0))
            assert not tr.poses_a[k].is_close(ref.poses_a[k])
        else:
            assert tr.poses_a[k].is_close(ref.poses_a[k])
    # a delay larger than the elapsed time holds the gripper at its supply
    tr = automatic_trajectory(a, b, delays=[Delay("b", 1, 3, 100.0)])
    assert all(p.is_close(b.supply) for p in tr.poses_b[:3])
    assert tr.poses_b[3].is_close(ref.poses_b[3])


def test_gripper_times():
    t = np.linspace(0.0, 1.4, 15)
    tau = gripper_times(t, [Delay("a", 2, 3, 0.05), Delay("a", 5, 5, 1.0), Delay("b", 1, 15, 9)],
                        "a")
    assert np.allclose(tau, [0, 0.05, 0.15, 0.3, 0.0] + list(t[5:]))


def test_zero_length_phases():
    p = Pose.from_rpy([0.1, 0.2, 0.3], [0.1, 0.2, 0.3])
    e = EndMotion(p, p, 0.0, 0.0)
    tr = automatic_trajectory(e, e, n_waypoints=3)
    assert tr.phase_times == (0.0, 0.0, 0.0)
    assert all(q.is_close(p) for q in tr.poses_a + tr.poses_b)


@pytest.mark.parametrize("kwargs, field", [
    ({"n_waypoints": 1}, "n_waypoints"),
    ({"delays": [Delay("c", 1, 2, 0.1)]}, "delays[0].gripper"),
    ({"delays": [Delay("a", 1, 2, 0.1), Delay("a", 0, 2, 0.1)]}, "delays[1].from_waypoint"),
    ({"delays": [Delay("a", 3, 16, 0.1)]}, "delays[0].to_waypoint"),
    ({"delays": [Delay("a", 5, 4, 0.1)]}, "delays[0].to_waypoint"),
    ({"delays": [Delay("b", 5, 6, -0.1)]}, "delays[0].delay"),
    ({"delays": [Delay("b", 5, 6, 0.1), Delay("b", 6, 8, 0.1)]}, "delays[1].from_waypoint"),
    ({"settings": MotionSettings(transfer_speed=0.0)}, "motion.transfer_speed"),
    ({"settings": MotionSettings(rotation_speed=-1.0)}, "motion.rotation_speed"),
])
def test_validation(ends, kwargs, field):
    with pytest.raises(InputError) as exc:
        automatic_trajectory(*ends, **kwargs)
    assert exc.value.field == field


def test_validation_of_ends(ends):
    a, b = ends
    bad = EndMotion(a.supply, a.mating, -0.01, 0.03)
    with pytest.raises(InputError) as exc:
        automatic_trajectory(a, bad)
    assert exc.value.field == "end_b.removal_height"
    bad = EndMotion(a.supply, a.mating, 0.01, float("nan"))
    with pytest.raises(InputError) as exc:
        automatic_trajectory(bad, b)
    assert exc.value.field == "end_a.pre_pose_distance"
    assert exc.value.with_context(prefix="cables[0]").field == "cables[0].end_a.pre_pose_distance"


# --------------------------------------------------------------------------------------
# The battery-modules reference scene (samples/battery_modules)
# --------------------------------------------------------------------------------------
def _pose(d: dict) -> Pose:
    pos = [parse_quantity(v, LENGTH) for v in d["position"]]
    rpy = [parse_quantity(v, ANGLE, require_unit=True) for v in d["rpy"]]
    return Pose.from_rpy(pos, rpy)


def _end(d: dict) -> EndMotion:
    return EndMotion(_pose(d["supply"]), _pose(d["mating"]),
                     parse_quantity(d["removal_height"], LENGTH),
                     parse_quantity(d["pre_pose_distance"], LENGTH))


def _load(name: str) -> dict:
    with open(SAMPLE / name, "rb") as fh:
        return tomllib.load(fh)


def _motion(data: dict) -> MotionSettings:
    m = data["settings"]["motion"]
    return MotionSettings(parse_quantity(m["removal_speed"], VELOCITY),
                          parse_quantity(m["transfer_speed"], VELOCITY),
                          parse_quantity(m["rotation_speed"], ANGULAR_VELOCITY),
                          parse_quantity(m["mating_speed"], VELOCITY))


def _cci(data: dict) -> Pose:
    return _pose(data["plugs"][0]["cci"])


def _trajectories(name: str, dense: bool = False):
    data = _load(name)
    settings = _motion(data)
    cci = _cci(data)
    n = data["settings"]["waypoints"]
    for c in data["cables"]:
        a, b = _end(c["end_a"]), _end(c["end_b"])
        delays = [Delay(d["gripper"], d["from_waypoint"], d["to_waypoint"],
                        parse_quantity(d["delay"], TIME)) for d in c.get("delays", [])]
        length = parse_quantity(c["length"], LENGTH)
        tr = automatic_trajectory(a, b, n_waypoints=(8 * (n - 1) + 1) if dense else n,
                                  settings=settings, delays=[] if dense else delays)
        yield c, a, b, tr, cci, length


SCENARIOS = ["battery_modules_cu.toml", "battery_modules_al.toml",
             "battery_modules_adapted.toml"]


@pytest.mark.parametrize("name", SCENARIOS)
def test_sample_scenario_contract(name):
    data = _load(name)
    assert data["schema"] == "cablegrasp.scenario/1"
    s = data["settings"]
    assert s["waypoints"] == 15 and s["elements"] == 100 and s["friction"] == 0.5
    assert s["pressure"] == "uniform"
    assert [parse_quantity(v, ACCELERATION) for v in s["gravity"]] == [0.0, 0.0, 0.0]
    assert [parse_quantity(v, FORCE) for v in s["mating_wrench"][:3]] == [0.0, 0.0, -75.0]
    plug = data["plugs"][0]
    assert [sp["name"] for sp in plug["surface_pairs"]] == ["SP1", "SP2", "SP3", "SP4"]
    base = SAMPLE
    files = [plug["mesh"]] + [sp[k] for sp in plug["surface_pairs"] for k in ("jaw_a", "jaw_b")]
    files += [o["mesh"] for o in data["scene"]]
    for f in files:
        assert (base / f).is_file(), f
    types = {c["type"] for c in data["cables"]}
    assert types == ({"HV-50-Al"} if "_al" in name else {"HV-50-Cu"})
    for t in types:
        assert (ROOT / "resources" / "cables" / f"{t}.toml").is_file()
    assert [c["name"] for c in data["cables"]] == ["cable 1", "cable 2", "cable 3"]


@pytest.mark.parametrize("name", SCENARIOS)
def test_sample_supply_is_straight_and_stress_free(name):
    for _c, a, b, _tr, cci, length in _trajectories(name):
        cci_a = a.supply @ cci
        cci_b = b.supply @ cci
        want = cci_a @ Pose.translation(0, 0, length) @ Pose.rot_x(math.pi)
        assert cci_b.is_close(want, atol=1e-9)


@pytest.mark.parametrize("name", SCENARIOS)
def test_sample_never_overstretched(name):
    """The CCI-to-CCI distance never exceeds the cable length, waypoints and in between."""
    for dense in (False, True):
        for c, _a, _b, tr, cci, length in _trajectories(name, dense=dense):
            d = np.array([np.linalg.norm((pa @ cci).position - (pb @ cci).position)
                          for pa, pb in zip(tr.poses_a, tr.poses_b, strict=True)])
            assert np.all(d <= length * (1 + 1e-9)), (c["name"], d.max(), length)
            moved = np.array([pa != "removal" or pb != "removal"
                              for pa, pb in zip(tr.phases_a, tr.phases_b, strict=True)])
            assert np.all(d[moved] < length - 1e-4), (c["name"], d[moved].max())
            assert d[-1] < 0.8 * length  # mounted: comfortably shorter than the cable


def test_sample_first_four_waypoints_are_removal():
    """WPs 1-4 lie in the purely vertical removal (stress-free), deformation starts at WP 5."""
    for name in SCENARIOS:
        for c, a, b, tr, _cci, _length in _trajectories(name):
            assert a.removal_height == b.removal_height, c["name"]
            assert tr.phases_a[:4] == ("removal",) * 4, c["name"]
            assert tr.phases_b[:4] == ("removal",) * 4, c["name"]
            if "delays" not in c:
                assert tr.phases_a[4] == "transfer" and tr.phases_b[4] == "transfer"
            for k in range(4):  # the cable moves as a rigid body: both plugs lifted equally
                assert np.allclose(tr.poses_a[k].position - a.supply.position,
                                   tr.poses_b[k].position - b.supply.position)
            assert tr.phases_a[-1] == tr.phases_b[-1] == "mating"


def test_sample_mounted_geometry():
    """Cables 1 and 2: 180° bend about world y, cable 1 tighter; cable 3: two axes."""
    cables = list(_trajectories("battery_modules_cu.toml"))
    down = np.array([0.0, 0.0, -1.0])
    (c1, a1, b1, *_r1, l1), (c2, a2, b2, *_r2, l2), (c3, a3, b3, *_r3, l3) = cables
    for a, b in ((a1, b1), (a2, b2)):
        assert np.allclose(a.mating.rotation[:, 2], down) and np.allclose(
            b.mating.rotation[:, 2], down)
        assert a.mating.position[1] == pytest.approx(b.mating.position[1])
        assert a.mating.position[2] == pytest.approx(b.mating.position[2])
    span1 = b1.mating.position[0] - a1.mating.position[0]
    span2 = b2.mating.position[0] - a2.mating.position[0]
    assert l1 < l2 and span1 < span2
    assert span1 / 2 >= 5 * 0.014 and span2 / 2 >= 5 * 0.014  # realistic bend radii
    # cable 3: end A inserted downward, end B horizontally (second bend about world z)
    assert np.allclose(a3.mating.rotation[:, 2], down)
    assert abs(b3.mating.rotation[2, 2]) < 1e-12


def test_adapted_delays():
    data = _load("battery_modules_adapted.toml")
    d = data["cables"][0]["delays"][0]
    assert (d["gripper"], d["from_waypoint"], d["to_waypoint"]) == ("a", 5, 12)
    assert parse_quantity(d["delay"], TIME) == pytest.approx(1.0)
    ref = list(_trajectories("battery_modules_cu.toml"))
    new = list(_trajectories("battery_modules_adapted.toml"))
    tr0, tr1 = ref[0][3], new[0][3]
    for k in range(15):
        same = not (5 <= k + 1 <= 12)
        assert tr1.poses_a[k].is_close(tr0.poses_a[k]) == same
        assert tr1.poses_b[k].is_close(tr0.poses_b[k])


def test_make_scene_reproduces_the_committed_files(tmp_path):
    out = tmp_path / "bm"
    subprocess.run([sys.executable, str(SAMPLE / "make_scene.py"), str(out)], check=True,
                   cwd=ROOT)
    for name in SCENARIOS:
        assert (out / name).read_text() == (SAMPLE / name).read_text(), name
    for stl in (SAMPLE / "scene").glob("*.stl"):
        assert (out / "scene" / stl.name).read_bytes() == stl.read_bytes(), stl.name
