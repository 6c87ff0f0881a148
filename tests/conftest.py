"""Shared fixtures: small scenario folders written into tmp_path."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def write_box_stl(path: Path, extents=(30.0, 20.0, 50.0), center_z=-25.0) -> Path:
    import trimesh

    box = trimesh.creation.box(extents=extents)
    box.apply_translation([0, 0, center_z])
    box.export(path)
    return path


def write_box_plug(folder: Path, patches: tuple[str, str] = ("sp1_a.stl", "sp1_b.stl")
                   ) -> Path:
    """The box plug ``plug.stl`` (30 × 20 × 50 mm, mm units) in ``folder`` and its +x and
    −x side faces as the jaw patch files ``patches``; returns the folder."""
    import trimesh

    folder.mkdir(parents=True, exist_ok=True)
    write_box_stl(folder / "plug.stl")
    box = trimesh.load(folder / "plug.stl")
    normals = box.face_normals
    box.submesh([normals[:, 0] > 0.99], append=True).export(folder / patches[0])
    box.submesh([normals[:, 0] < -0.99], append=True).export(folder / patches[1])
    return folder


#: The scenario block of :func:`write_box_plug`'s plug with its surface pair SP1 (indented
#: like the dedented scenario texts it is inserted into).
BOX_PLUG_TOML = """\
    [[plugs]]
    name = "box plug"
    mesh = "plug.stl"
    mesh_unit = "mm"
    cci = { position = ["0 mm", "0 mm", "-50 mm"], rpy = ["180 deg", "0 deg", "0 deg"] }

    [[plugs.surface_pairs]]
    name = "SP1"
    jaw_a = "sp1_a.stl"
    jaw_b = "sp1_b.stl"
"""


@pytest.fixture
def scenario_dir(tmp_path: Path) -> Path:
    """A folder with a box plug, two flat patch files, a wrench table and a scenario."""
    write_box_plug(tmp_path)
    (tmp_path / "wrenches.csv").write_text(
        "waypoint,gripper,Fx_N,Fy_N,Fz_N,Tx_Nm,Ty_Nm,Tz_Nm\n"
        "1,a,0,0,0,0,0,0\n1,b,0,0,0,0,0,0\n2,a,1,2,3,0.1,0.2,0.3\n2,b,-1,-2,-3,0,0,0\n")
    (tmp_path / "study.toml").write_text(textwrap.dedent(SCENARIO_TEXT))
    return tmp_path


SCENARIO_TEXT = """\
    schema = "cablegrasp.scenario/1"
    name = "test study"

    [settings]
    waypoints = 15
    elements = 40
    gravity = ["0 m/s^2", "0 m/s^2", "0 m/s^2"]
    friction = 0.5
    pressure = "uniform"
    mating_wrench = ["0 N", "0 N", "-75 N", "0 N*m", "0 N*m", "0 N*m"]

""" + BOX_PLUG_TOML + """
    [[plugs.surface_pairs]]
    name = "SP2"
    jaw_a_faces = [1, 5]
    jaw_b_faces = [7, 9]
    grasp_axis = [0, 2, 0]

    [[cables]]
    name = "cable 1"
    type = "HV-50-Cu"
    length = "0.30 m"
    plug_a = "box plug"
    plug_b = "box plug"

    [cables.end_a]
    supply = { position = ["0.10 m", "0 m", "0.02 m"], rpy = ["0 deg", "90 deg", "0 deg"] }
    mating = { position = ["0.40 m", "0.1 m", "0.15 m"], rpy = ["0 deg", "0 deg", "0 deg"] }
    removal_height = "60 mm"
    pre_pose_distance = "30 mm"

    [cables.end_b]
    supply = { position = ["0.50 m", "0 m", "0.02 m"], quat_wxyz = [0.7071067811865476, 0, -0.7071067811865476, 0] }
    mating = { position = ["0.60 m", "0.1 m", "0.15 m"], rpy = ["0 deg", "0 deg", "90 deg"] }

    [[cables.delays]]
    gripper = "a"
    from_waypoint = 5
    to_waypoint = 12
    delay = "0.08 s"

    [[cables]]
    name = "cable 2"
    EA = "3 MN"
    EI1 = "0.4 N*m^2"
    EI2 = "0.6 N*m^2"
    GJ = "0.3 N*m^2"
    rho_L = "0.3 kg/m"
    length = "300 mm"

    [[cables.waypoints]]
    end_a = { position = [0, 0, 0], rpy = ["0 deg", "0 deg", "0 deg"] }
    end_b = { position = [0, 0, 0.3], rpy = ["180 deg", "0 deg", "0 deg"] }

    [[cables.waypoints]]
    end_a = { position = [0, 0, 0], rpy = ["0 deg", "0 deg", "0 deg"] }
    end_b = { position = ["0 m", "0 m", "0.25 m"], rpy = ["180 deg", "0 deg", "0 deg"] }

    [[cables]]
    name = "measured"
    type = "HV-50-Al"
    GJ = "0.2 N*m^2"
    length = "0.4 m"
    plug_a = "box plug"
    wrench_table = "wrenches.csv"
"""
