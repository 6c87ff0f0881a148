"""Gripper selection (SPEC 7, issue 12): issue 12's flat-jaw case with exact values."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from selection_cases import flat_jaw_files

from solver.frames import Pose
from solver.scenario import load_scenario
from solver.selection import (
    SELECTION_CSV_HEADER,
    PlugLoads,
    select,
    selection_csv_text,
    settings_from_scenario,
)
from solver.selection.loads import acceleration_directions, weight_wrench
from solver.study import run_study

REL = 1e-6
PLUG = ('permissible_pressure = "0.9 MPa"\nmass = "0.2 kg"\n'
        'center_of_mass = ["0 mm", "0 mm", "0 mm"]')


@pytest.fixture(scope="module")
def flat(tmp_path_factory):
    path = flat_jaw_files(tmp_path_factory.mktemp("flat"), plug_keys=PLUG)
    sc = load_scenario(path)
    return sc, run_study(sc)


@pytest.fixture(scope="module")
def flat_selection(flat):
    sc, res = flat
    return select(res, settings_from_scenario(sc))


def _row(sel, model):
    return next(c for c in sel.candidates if c.model == model)


def test_flat_jaw_required_force_and_jaw_guide_loads(flat_selection):
    ps = flat_selection.pairs[0]
    assert ps.labels == ["1", "2", "3", "4*"]
    assert ps.required_force == pytest.approx(30.0, rel=REL)
    assert all(f == pytest.approx(30.0, rel=REL) for f in ps.forces)
    for row in ps.guide:                       # every waypoint, both jaws: G frame
        for fz, mx, my, mz in row:
            assert abs(mx) == pytest.approx(0.75, rel=REL)
            assert abs(fz) < 1e-9 and abs(my) < 1e-9 and abs(mz) < 1e-9
    assert ps.guide_max["Mx"] == pytest.approx(0.75, rel=REL)
    assert ps.pressure_per_newton == pytest.approx(1 / 200e-6, rel=1e-9)   # 200 mm² per jaw
    c = _row(flat_selection, "GOOD")
    assert c.design_force == pytest.approx(60.0, rel=REL)
    assert c.permissible_force == pytest.approx(180.0, rel=1e-9)


def test_each_jaw_carries_half_the_load_by_friction(flat):
    from solver.selection.equilibrium import ExactEquilibrium

    _, res = flat
    model = res.pair_models[("box", "SP1")] if ("box", "SP1") in res.pair_models else \
        next(iter(res.pair_models.values()))
    eq = ExactEquilibrium.of_model(model).solve(np.array([0, 30.0, 0, 0, 0, 0]))
    assert eq.force == pytest.approx(30.0, rel=REL)
    for jaw in eq.jaw_wrenches:               # contact wrench on the plug, EC frame
        assert jaw[1] == pytest.approx(-15.0, rel=REL)        # friction opposes F_y
        assert abs(jaw[0]) == pytest.approx(30.0, rel=REL)    # the grip force itself


def test_every_model_fails_its_one_check_and_the_passing_one_is_recommended(flat_selection):
    sel = flat_selection
    expect = {"WEAK": "grip (S·F*) 60 N > 50 N", "SHORT": "finger length 50 mm > 40 mm",
              "SOFTGUIDE": "Mx 0.75 N*m > 0.5 N*m", "CRUSHER": "pressure 1 MPa > 0.9 MPa"}
    for model, text in expect.items():
        c = _row(sel, model)
        assert not c.passes and c.limiting == text and not c.recommended
    good, heavy = _row(sel, "GOOD"), _row(sel, "HEAVY")
    assert good.passes and heavy.passes
    assert good.recommended and not heavy.recommended          # the lighter passing one
    assert good.limiting == "smallest margin: Mx 25 %"
    (rec,) = sel.recommendations
    assert rec.candidate is good
    line = rec.line(2.0)
    assert line.startswith("Buy Test GOOD (T-5) for cable X, gripper a, surface pair SP1: "
                           "needs 30.0 N per jaw (×2 = 60.0 N), has 100.0 N; limiting margin: "
                           "Mx 25 %")
    # holds while 30 N / (2μ) ≤ 100 N: μ ≥ 0.15, found to +0.005
    assert 0.15 <= rec.friction_threshold <= 0.155


def test_selection_csv_header_and_rows(flat_selection):
    lines = selection_csv_text(flat_selection).splitlines()
    assert lines[0] == ",".join(SELECTION_CSV_HEADER)
    assert lines[0] == ("cable,gripper,surface_pair,model,part_number,required_force_N,"
                        "design_force_N,grip_force_N,permissible_force_N,Fz_N,Mx_Nm,My_Nm,"
                        "Mz_Nm,passes,limiting,recommended")
    assert len(lines) == 1 + 6
    good = next(line for line in lines if ",Test GOOD," in line).split(",")
    assert good[5:9] == ["30", "60", "100", "180"]
    assert good[-3:] == ["yes", "smallest margin: Mx 25 %", "yes"]


def test_robot_acceleration_worst_direction(flat):
    """0.2 kg × 50 m/s² = 10 N at the origin. Along +y it adds to F_y = 30 N: 40 N / (2μ)
    = 40 N (issue 12's figure). The worst sampled direction is however the cube edge
    (±1, 1, 0)/√2: its grasp-axis part unloads one jaw while the torque balance about z
    still makes each jaw carry half the friction, so f = 30 + 10·sin45° + 10·cos45°
    = 30 + 10·√2 N."""
    sc, res = flat
    st = dataclasses.replace(settings_from_scenario(sc), robot_acceleration=50.0)
    from solver.selection.equilibrium import ExactEquilibrium
    from solver.selection.loads import inertia_wrenches

    model = next(iter(res.pair_models.values()))
    eq = ExactEquilibrium.of_model(model)
    along_y = inertia_wrenches(0.2, 50.0, [0, 0, 0], np.array([[0, 1.0, 0]]))[0]
    assert eq.solve(np.array([0, 30.0, 0, 0, 0, 0]) + along_y).force == pytest.approx(
        40.0, rel=REL)
    sel = select(res, st)
    ps = sel.pairs[0]
    assert ps.required_force == pytest.approx(30 + 10 * math.sqrt(2), rel=REL)
    d = np.asarray(ps.governing_direction)
    assert abs(d[0]) == pytest.approx(math.sqrt(0.5), abs=1e-12)
    assert d[1] == pytest.approx(math.sqrt(0.5), abs=1e-12) and d[2] == 0
    assert len(acceleration_directions()) >= 126
    # the bound that skips directions changes nothing: compare with every direction
    brute = max(eq.force(np.array([0, 30.0, 0, 0, 0, 0]) + v)[0]
                for v in inertia_wrenches(0.2, 50.0, [0, 0, 0], acceleration_directions()))
    assert ps.required_force == pytest.approx(brute, rel=1e-5)   # dual solver tolerance


def test_friction_min_selects_at_the_lower_bound(flat):
    sc, res = flat
    st = dataclasses.replace(settings_from_scenario(sc), friction_min=0.25)
    sel = select(res, st)
    ps = sel.pairs[0]
    assert ps.friction == 0.25
    assert ps.required_force == pytest.approx(60.0, rel=REL)         # 30 N / (2 · 0.25)
    # the study's own curve stays at settings.friction
    assert res.cables[0].grippers["a"].pairs[0].forces[0] == pytest.approx(30.0, rel=REL)
    assert _row(sel, "GOOD").limiting == "grip (S·F*) 120 N > 100 N"
    assert _row(sel, "HEAVY").recommended


def test_weight_in_the_ec_frame_sign_and_lever():
    # EC frame turned −90° about world x: EC +y points down (world −z)
    pose = Pose.from_rpy([0.3, 0.1, 0.2], [-math.pi / 2, 0, 0])
    w = weight_wrench(2.0, [0.0, 0.0, -0.02], [0, 0, -9.81], pose)
    assert np.allclose(w[:3], [0, 2 * 9.81, 0], atol=1e-12)        # pulls along EC +y
    # lever: r × F = (0, 0, −0.02) × (0, 19.62, 0) = (+0.3924, 0, 0)
    assert np.allclose(w[3:], [0.02 * 2 * 9.81, 0, 0], atol=1e-12)


def test_weight_added_per_waypoint_pose(flat):
    sc, res = flat
    cab = res.cables[0]
    # give the wrench-table study known plug poses: EC +y down at every waypoint
    pose = Pose.from_rpy([0, 0, 0], [-math.pi / 2, 0, 0])
    known = dataclasses.replace(cab, poses_ec={"a": [pose] * cab.n_waypoints})
    res2 = dataclasses.replace(res, cables=[known])
    st = settings_from_scenario(sc)
    plugs = {"box": PlugLoads(1.0, (0.0, 0.0, 0.0), None)}
    st = dataclasses.replace(st, gravity=(0.0, 0.0, -10.0), plugs=plugs)
    ps = select(res2, st).pairs[0]
    # 30 N + 1 kg · 10 m/s² along EC +y: 40 N / (2 · 0.5)
    assert ps.required_force == pytest.approx(40.0, rel=REL)
    # and upside down (EC +y up) the weight relieves the cable load: 20 N
    up = dataclasses.replace(cab, poses_ec={"a": [Pose.from_rpy([0, 0, 0],
                                                                [math.pi / 2, 0, 0])] * 3})
    ps_up = select(dataclasses.replace(res, cables=[up]), st).pairs[0]
    assert ps_up.required_force == pytest.approx(20.0, rel=REL)


def test_waypoint_outside_validity_is_never_recommended(flat):
    import copy

    sc, res = flat
    bad = copy.deepcopy(res)
    bad.cables[0].grippers["a"].pairs[0].status[1] = "overstretched"
    sel = select(bad, settings_from_scenario(sc))
    assert not any(c.passes or c.recommended for c in sel.candidates)
    assert all(c.limiting == "not valid: WP 2: overstretched" for c in sel.candidates)
    (rec,) = sel.recommendations
    assert rec.candidate is None
    assert "WP 2: overstretched" in rec.line(2.0)
    assert rec.line(2.0).startswith("No catalogue model for cable X, gripper a: ")
