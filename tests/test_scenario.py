import math
import re
from pathlib import Path

import pytest

from solver.errors import InputError
from solver.scenario import load_scenario, save_scenario


def edit(path: Path, old: str, new: str) -> Path:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))
    return path


def test_loads_every_feature(scenario_dir):
    sc = load_scenario(scenario_dir / "study.toml")
    assert sc.name == "test study"
    assert sc.settings.gravity == (0.0, 0.0, 0.0)
    assert sc.settings.elements == 40
    plug = sc.plugs[0]
    assert plug.mesh == (scenario_dir / "plug.stl").resolve()
    assert plug.mesh_scale == pytest.approx(1e-3)
    assert plug.cci.position[2] == pytest.approx(-0.05)
    assert plug.cci.rpy[0] == pytest.approx(math.pi)
    sp1, sp2 = plug.surface_pairs
    assert sp1.jaw_a.name == "sp1_a.stl" and sp2.jaw_a_faces == (1, 5)
    assert sp2.grasp_axis == (0.0, 1.0, 0.0)
    c1, c2, c3 = sc.cables
    assert c1.parameters["EA"] == pytest.approx(5e6) and c1.trajectory_kind == "automatic"
    assert c1.end_a.removal_height == pytest.approx(0.06)
    assert c1.end_b.removal_height == pytest.approx(0.06)  # default
    assert c1.delays[0].delay == pytest.approx(0.08) and c1.delays[0].gripper == "a"
    assert c2.parameters["EI2"] == pytest.approx(0.6) and c2.type is None
    assert c2.trajectory_kind == "explicit waypoints" and len(c2.waypoints) == 2
    assert c2.length == pytest.approx(0.3)
    assert c3.parameters["GJ"] == pytest.approx(0.2)  # inline override of the type
    assert c3.parameters["EA"] == pytest.approx(3e6)
    assert c3.trajectory_kind == "wrench table"


def test_round_trip_gives_equal_object(scenario_dir, tmp_path):
    sc = load_scenario(scenario_dir / "study.toml")
    out = scenario_dir / "sub" / "copy.toml"
    save_scenario(sc, out)
    again = load_scenario(out)
    assert again == sc
    # a second save is a fixed point, byte for byte
    save_scenario(again, out)
    first = out.read_text()
    save_scenario(load_scenario(out), out)
    assert out.read_text() == first
    assert (out.parent / "copy.toml.bak").exists()


def test_save_keeps_backup_and_is_atomic(scenario_dir):
    sc = load_scenario(scenario_dir / "study.toml")
    target = scenario_dir / "study.toml"
    original = target.read_text()
    save_scenario(sc, target)
    assert (scenario_dir / "study.toml.bak").read_text() == original
    assert not list(scenario_dir.glob(".study.toml.*.tmp"))


def one_line_error(path: Path, names: Path | None = None) -> str:
    """The one-line message of loading ``path``; it names ``names`` (default: path)."""
    with pytest.raises(InputError) as e:
        load_scenario(path)
    msg = str(e.value)
    assert "\n" not in msg
    assert str((names or path).resolve()) in msg
    return msg


def test_wrong_unit(scenario_dir):
    p = edit(scenario_dir / "study.toml", 'EI1 = "0.4 N*m^2"', 'EI1 = "3 N"')
    msg = one_line_error(p)
    assert "cables[1].EI1" in msg and "'3 N'" in msg and "bending stiffness" in msg


def test_missing_file(scenario_dir):
    p = edit(scenario_dir / "study.toml", 'jaw_b = "sp1_b.stl"', 'jaw_b = "nope.stl"')
    msg = one_line_error(p)
    assert "plugs[0].surface_pairs[0].jaw_b" in msg and "not found" in msg


def test_unknown_key_did_you_mean(scenario_dir):
    p = edit(scenario_dir / "study.toml", "friction = 0.5", "fricton = 0.5")
    msg = one_line_error(p)
    assert "settings.fricton" in msg and "did you mean 'friction'" in msg


def test_toml_syntax_error_gives_line(scenario_dir):
    p = edit(scenario_dir / "study.toml", 'name = "test study"', 'name = "test study')
    msg = one_line_error(p)
    assert re.search(r"line 2\b", msg), msg


@pytest.mark.parametrize("old,new,field", [
    ('type = "HV-50-Cu"', 'type = "HV-50-Cux"', "cables[0].type"),
    ('plug_a = "box plug"', 'plug_a = "box plag"', "cables[0].plug_a"),
    ('to_waypoint = 12', 'to_waypoint = 3', "cables[0].delays[0].to_waypoint"),
    ('to_waypoint = 12', 'to_waypoint = 16', "cables[0].delays[0].to_waypoint"),
    ('gripper = "a"', 'gripper = "c"', "cables[0].delays[0].gripper"),
    ('rpy = ["0 deg", "90 deg", "0 deg"]', 'rpy = [0, 90, 0]', "cables[0].end_a.supply.rpy[0]"),
    ('pressure = "uniform"', 'pressure = "hertzian"', "settings.pressure"),
    ('waypoints = 15', 'waypoints = 1', "settings.waypoints"),
    ('length = "0.30 m"', 'length = "-0.3 m"', "cables[0].length"),
    ('mesh_unit = "mm"', 'mesh_unit = "kg"', "plugs[0].mesh_unit"),
    ('grasp_axis = [0, 2, 0]', 'grasp_axis = [0, 0, 0]', "plugs[0].surface_pairs[1].grasp_axis"),
    ('jaw_a_faces = [1, 5]', 'jaw_a_faces = [1, -1]', "plugs[0].surface_pairs[1].jaw_a_faces"),
])
def test_field_errors(scenario_dir, old, new, field):
    msg = one_line_error(edit(scenario_dir / "study.toml", old, new))
    assert field in msg, msg


def test_wrench_table_header_checked(scenario_dir):
    (scenario_dir / "wrenches.csv").write_text("wp,gripper,Fx,Fy,Fz,Tx,Ty,Tz\n1,a,0,0,0,0,0,0\n")
    msg = one_line_error(scenario_dir / "study.toml", scenario_dir / "wrenches.csv")
    assert "cables[2].wrench_table" in msg and "header" in msg


def test_wrench_table_bad_value(scenario_dir):
    (scenario_dir / "wrenches.csv").write_text(
        "waypoint,gripper,Fx_N,Fy_N,Fz_N,Tx_Nm,Ty_Nm,Tz_Nm\n1,a,0,0,x,0,0,0\n")
    with pytest.raises(InputError, match="line 2"):
        load_scenario(scenario_dir / "study.toml")


def test_trajectory_given_twice(scenario_dir):
    p = edit(scenario_dir / "study.toml", 'wrench_table = "wrenches.csv"',
             'wrench_table = "wrenches.csv"\n[cables.end_a]\nsupply = { position = [0,0,0] }\n'
             'mating = { position = [0,0,0] }')
    msg = one_line_error(p)
    assert "cables[2]" in msg and "exactly one way" in msg


def test_wrench_table_encoding_and_bom(scenario_dir):
    table = scenario_dir / "wrenches.csv"
    text = table.read_text()
    table.write_bytes(b"\xef\xbb\xbf" + text.encode())  # Excel's "CSV UTF-8" adds a BOM
    load_scenario(scenario_dir / "study.toml")
    table.write_bytes(text.encode().replace(b"0,0,0,0,0,0", b"0,0,0,0,0,\xff", 1))
    msg = one_line_error(scenario_dir / "study.toml", table)
    assert "UTF-8" in msg


def test_wrench_table_needs_rows_for_each_plugged_end(scenario_dir):
    (scenario_dir / "wrenches.csv").write_text(
        "waypoint,gripper,Fx_N,Fy_N,Fz_N,Tx_Nm,Ty_Nm,Tz_Nm\n1,b,0,0,0,0,0,0\n")
    msg = one_line_error(scenario_dir / "study.toml", scenario_dir / "wrenches.csv")
    assert "no rows for gripper a" in msg


def test_control_characters_in_names_refused(scenario_dir):
    p = edit(scenario_dir / "study.toml", 'name = "cable 2"', 'name = "cable\\u0001 2"')
    assert "cables[1].name" in one_line_error(p)


SELECTION_KEYS = '''
[selection]
catalogue = ["cat.toml"]
safety_factor = 2.5
friction_min = 0.3
robot_acceleration = "5 m/s^2"
'''


def _with_selection_keys(scenario_dir: Path) -> Path:
    (scenario_dir / "cat.toml").write_text('schema = "cablegrasp.grippers/1"\n')
    p = edit(scenario_dir / "study.toml", 'mesh_unit = "mm"\n',
             'mesh_unit = "mm"\nmass = "0.12 kg"\ncenter_of_mass = ["0 mm", "0 mm", "-20 mm"]\n'
             'permissible_pressure = "20 MPa"\n')
    edit(p, 'jaw_b = "sp1_b.stl"\n', 'jaw_b = "sp1_b.stl"\ngrasp_axis = [1, 0, 0]\n'
         'approach = [0, 0, 2]\nfinger_length = "50 mm"\n')
    p.write_text(p.read_text() + SELECTION_KEYS)
    return p


def test_selection_keys_load_and_round_trip(scenario_dir):
    p = _with_selection_keys(scenario_dir)
    sc = load_scenario(p)
    sel = sc.selection
    assert sel.catalogue == ((scenario_dir / "cat.toml").resolve(),)
    assert (sel.safety_factor, sel.friction_min) == (2.5, 0.3)
    assert sel.robot_acceleration == pytest.approx(5.0)
    plug = sc.plugs[0]
    assert plug.mass == pytest.approx(0.12)
    assert plug.center_of_mass == pytest.approx((0.0, 0.0, -0.02))
    assert plug.permissible_pressure == pytest.approx(20e6)
    sp1 = plug.surface_pairs[0]
    assert sp1.approach == (0.0, 0.0, 1.0)  # normalised
    assert sp1.finger_length == pytest.approx(0.05)
    assert plug.surface_pairs[1].approach is None and plug.surface_pairs[1].finger_length is None
    out = scenario_dir / "sub" / "copy.toml"
    save_scenario(sc, out)
    assert load_scenario(out) == sc
    assert "../cat.toml" in out.read_text()


def test_selection_absent_is_none_and_all_is_default(scenario_dir):
    assert load_scenario(scenario_dir / "study.toml").selection is None
    p = scenario_dir / "study.toml"
    p.write_text(p.read_text() + '\n[selection]\nsafety_factor = 3\n')
    sc = load_scenario(p)
    assert sc.selection.catalogue == "all" and sc.selection.friction_min is None


@pytest.mark.parametrize("old,new,field,reason", [
    ("approach = [0, 0, 2]", "approach = [0.05, 0, 1]", "surface_pairs[0].approach",
     "off perpendicular"),
    ("approach = [0, 0, 2]", "approach = [0, 0, 0]", "surface_pairs[0].approach", "zero length"),
    ('finger_length = "50 mm"', 'finger_length = "0 mm"', "surface_pairs[0].finger_length",
     "outside the physical range"),
    ('finger_length = "50 mm"', 'finger_length = "50 N"', "surface_pairs[0].finger_length",
     "expected a length"),
    ('mass = "0.12 kg"', 'mass = "-1 kg"', "plugs[0].mass", "outside"),
    ('mass = "0.12 kg"', 'mass = "1 m"', "plugs[0].mass", "expected a mass"),
    ('permissible_pressure = "20 MPa"', 'permissible_pressure = "20 N"',
     "plugs[0].permissible_pressure", "expected a pressure"),
    ('center_of_mass = ["0 mm", "0 mm", "-20 mm"]', 'center_of_mass = [0, 0]',
     "plugs[0].center_of_mass", "expected 3 values"),
    ('catalogue = ["cat.toml"]', 'catalogue = ["nope.toml"]', "selection.catalogue[0]",
     "not found"),
    ('catalogue = ["cat.toml"]', 'catalogue = "some"', "selection.catalogue",
     "unsupported file type"),
    ('catalogue = ["cat.toml"]', 'catalogue = []', "selection.catalogue", "expected"),
    ("friction_min = 0.3", "friction_min = 1e300", "selection.friction_min", "outside"),
    ("safety_factor = 2.5", "safety_factor = 0.5", "selection.safety_factor", "outside"),
    ('robot_acceleration = "5 m/s^2"', 'robot_acceleration = "5 m/s"',
     "selection.robot_acceleration", "expected an acceleration"),
])
def test_selection_key_errors(scenario_dir, old, new, field, reason):
    p = edit(_with_selection_keys(scenario_dir), old, new)
    msg = one_line_error(p)
    assert field in msg and reason in msg, msg


def test_parsing_reads_no_mesh_and_default_cci_is_resolved_later(scenario_dir):
    from solver.validation import resolve_mesh_defaults

    p = edit(scenario_dir / "study.toml",
             'cci = { position = ["0 mm", "0 mm", "-50 mm"], rpy = ["180 deg", "0 deg", '
             '"0 deg"] }\n', "")
    (scenario_dir / "plug.stl").write_bytes(b"not a mesh at all")
    sc = load_scenario(p)  # the broken mesh is not read while parsing
    assert sc.plugs[0].cci is None
    with pytest.raises(InputError, match="not been resolved"):
        sc.plugs[0].cci_pose()
    with pytest.raises(InputError) as e:
        resolve_mesh_defaults(sc)
    assert "plugs[0].mesh" in str(e.value)
    from conftest import write_box_stl

    write_box_stl(scenario_dir / "plug.stl")
    resolved = resolve_mesh_defaults(sc)
    assert resolved.plugs[0].cci_pose().position[2] == pytest.approx(-0.05)
    assert resolved.plugs[0].cci.rpy[0] == pytest.approx(math.pi)
    assert resolve_mesh_defaults(resolved) is resolved
    save_scenario(sc, scenario_dir / "copy.toml")  # the default stays a default
    assert load_scenario(scenario_dir / "copy.toml") == sc


def test_import_of_scenario_loads_no_contact_module():
    import subprocess
    import sys

    code = ("import sys, solver.scenario as s; s.load_scenario; "
            "print([m for m in sys.modules if m.startswith(('solver.contact', 'trimesh'))])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def test_save_keeps_comments_key_order_and_mode_and_cleans_orphans(scenario_dir):
    import dataclasses
    import os
    import time

    target = scenario_dir / "study.toml"
    text = target.read_text().replace("friction = 0.5", "friction = 0.5  # measured 2026-11")
    target.write_text("# my study, do not lose this\n" + text)
    os.chmod(target, 0o664)
    orphan = scenario_dir / ".study.toml.abc123.tmp"
    orphan.write_text("left by a killed save")
    old = time.time() - 3600
    os.utime(orphan, (old, old))
    sc = load_scenario(target)
    changed = dataclasses.replace(sc, settings=dataclasses.replace(sc.settings, friction=0.3))
    save_scenario(changed, target)
    saved = target.read_text()
    assert saved.startswith("# my study, do not lose this\n")
    assert "# measured 2026-11" in saved and "friction = 0.3" in saved
    assert saved.index("[settings]") < saved.index("[[plugs]]") < saved.index("[[cables]]")
    assert 'length = "0.30 m"' in saved  # an unchanged value keeps the user's spelling
    assert load_scenario(target) == changed
    assert os.stat(target).st_mode & 0o777 == 0o664
    assert not orphan.exists()
    assert not list(scenario_dir.glob(".study.toml.*.tmp"))


def test_every_physical_range_is_documented():
    from solver.scenario import limits

    doc = (Path(__file__).resolve().parent.parent / "docs" / "scenario_format.md").read_text()
    missing = [name for name, v in vars(limits).items()
               if isinstance(v, limits.Limit) and f"| {v.describe()} |" not in doc]
    assert not missing, missing


def test_named_choices_agree_with_their_implementations():
    """The lists the reader offers (solver/formats.py) are the ones the modules implement."""
    from solver import formats
    from solver.contact import mesh, pressure
    from solver.contact.pair import METHODS

    assert tuple(mesh.MESH_SUFFIXES) == formats.MESH_SUFFIXES
    assert tuple(mesh.STEP_SUFFIXES) == formats.STEP_SUFFIXES
    assert tuple(pressure.PRESSURE_MODELS) == formats.PRESSURE_MODELS
    assert set(formats.CONTACT_METHODS) <= set(METHODS)
