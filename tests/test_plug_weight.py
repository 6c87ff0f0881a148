"""The plug's own weight in the study's required-force curves (SPEC 7.3 a).

Issue 12's flat jaws (x = ±5 mm, μ = 0.5, grasp axis x, CoM at the EC origin) held still
in three orientations (one explicit-waypoint cable each) by a straight, nearly weightless
cable (ρ_L = 1e-6 kg/m), so the cable wrench is ~1e-6 N and the plug's weight is the
load: 1 kg under g = 10 m/s² along world −y is a 10 N force in the jaws' plane while EC x
stays horizontal, and the two jaws' friction 2 · μ · F must carry it: F = 10 N exactly
(a flat Coulomb contact).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.scenario import load_scenario
from solver.selection import select, settings_from_scenario
from solver.study import run_study
from tests.selection_cases import flat_jaw_files

#: EC orientations along the path (rpy, deg): EC x stays horizontal, the weight turns in
#: the jaws' plane from EC −y to EC +z.
TURNS = (0.0, 45.0, 90.0)


def _scenario(folder, mass: str | None, gravity="0 m/s^2", com=None):
    keys = "" if mass is None else f'mass = "{mass}"'
    if com is not None:
        keys += "\ncenter_of_mass = [" + ", ".join(f'"{c} mm"' for c in com) + "]"
    path = flat_jaw_files(folder, plug_keys=keys)
    text = path.read_text()
    text = text.replace('gravity = ["0 m/s^2", "0 m/s^2", "0 m/s^2"]',
                        f'gravity = ["0 m/s^2", "{gravity}", "0 m/s^2"]\nelements = 10')
    head, _ = text.split("[[cables]]")
    text = head
    for roll in TURNS:
        # one cable per orientation, held still over 2 waypoints: the rod leaves plug a
        # along CCI (= EC) +z; end B (no plug: its CCI = EC, +z pointing back into the
        # cable) 0.3 m further on, turned 180° about x
        r = math.radians(roll)
        tip = [0.0, -0.3 * math.sin(r), 0.3 * math.cos(r)]
        text += f"""
[[cables]]
name = "X{roll:g}"
EA = "1 MN"
EI1 = "0.5 N*m^2"
EI2 = "0.5 N*m^2"
GJ = "0.35 N*m^2"
rho_L = "1e-6 kg/m"
length = "0.3 m"
plug_a = "box"
""" + 2 * ("\n[[cables.waypoints]]\n"
           f'end_a = {{ position = [0, 0, 0], rpy = ["{roll} deg", "0 deg", "0 deg"] }}\n'
           f"end_b = {{ position = [{tip[0]!r}, {tip[1]!r}, {tip[2]!r}], "
           f'rpy = ["{roll + 180} deg", "0 deg", "0 deg"] }}\n')
    path.write_text(text)
    return load_scenario(path)


@pytest.fixture(scope="module")
def weighed(tmp_path_factory):
    sc = _scenario(tmp_path_factory.mktemp("w"), "1 kg", gravity="-10 m/s^2")
    return sc, run_study(sc)


def test_weight_is_in_the_curves(weighed):
    _, res = weighed
    for cab, roll in zip(res.cables, TURNS, strict=True):
        gr = cab.grippers["a"]
        assert cab.status == ["ok", "ok"]
        assert np.abs(gr.wrench_ec).max() < 1e-4               # the cable barely pulls
        forces = gr.pair("SP1").forces                          # WP 1, 2 and N+1*
        assert forces == pytest.approx([10.0] * 3, rel=1e-5), roll
        # the weight in the EC frame: world −y turned by the EC roll about x
        r = math.radians(roll)
        assert gr.weight_ec == pytest.approx(
            np.array([[0, -10 * math.cos(r), 10 * math.sin(r), 0, 0, 0]] * 2), abs=1e-9)


def test_no_weight_without_mass_or_gravity(tmp_path):
    for mass, g in ((None, "-10 m/s^2"), ("1 kg", "0 m/s^2")):
        res = run_study(_scenario(tmp_path / f"{mass}{g}".replace(" ", ""), mass, g))
        for cab in res.cables:
            gr = cab.grippers["a"]
            assert gr.weight_ec is None
            assert max(gr.pair("SP1").forces) < 1e-3


def test_lever_of_the_centre_of_mass(tmp_path):
    """CoM 20 mm along EC +z: the 10 N weight also twists the plug about EC x by 0.2 N·m
    at the first waypoint (r × F = (0, 0, 0.02) × (0, −10, 0))."""
    sc = _scenario(tmp_path, "1 kg", "-10 m/s^2", com=(0, 0, 20))
    gr = run_study(sc).cables[0].grippers["a"]
    assert gr.weight_ec[0] == pytest.approx([0, -10, 0, 0.2, 0, 0], abs=1e-9)
    assert gr.pair("SP1").forces[0] > 10.0 * (1 + 1e-3)   # the torque needs more squeeze


def test_default_centre_of_mass_is_the_mesh_centre(tmp_path):
    """Without center_of_mass the study takes the closed box's volume centre: the origin."""
    res = run_study(_scenario(tmp_path, "1 kg", "-10 m/s^2"))
    assert res.scenario.plugs[0].center_of_mass == pytest.approx((0, 0, 0), abs=1e-12)


def test_selection_counts_the_weight_once(weighed):
    sc, res = weighed
    for ps in select(res, settings_from_scenario(sc)).pairs:
        assert ps.required_force == pytest.approx(10.0, rel=1e-5)


def test_outputs_say_the_weight_is_in(weighed, tmp_path):
    import json

    import openpyxl

    from solver.report import write_report
    from solver.results_io import results_json

    _, res = weighed
    doc = json.loads(results_json(res))
    entry = doc["cables"][0]["grippers"]["a"]
    assert entry["plug_weight_ec"][0][:3] == pytest.approx([0, -10, 0], abs=1e-9)
    write_report(res, tmp_path / "r.xlsx")
    ws = openpyxl.load_workbook(tmp_path / "r.xlsx")["Inputs"]
    rows = {r[0]: r for r in ws.iter_rows(values_only=True)}
    assert rows["plug box: mass"][1:3] == (1.0, "kg")
    assert "IN the required forces" in rows["plug box: mass"][3]
