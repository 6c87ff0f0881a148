"""A small scene for the trajectory and optimiser tests: one stiff cable on box plugs.

The geometry follows cable 1 of the battery-modules sample (a 180° bend into two
downward sockets, mounted closer than the force-free arc's chord), with a box plug,
one planar surface pair, 8 waypoints, 16 rod elements and a coarse 6DLS (LP route), so
that a candidate evaluation takes a fraction of a second.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

from tests.conftest import BOX_PLUG_TOML, write_box_plug

SCENE = """\
    schema = "cablegrasp.scenario/1"
    name = "small optimiser scene"

    [settings]
    waypoints = 8
    elements = 16
    gravity = ["0 m/s^2", "0 m/s^2", "0 m/s^2"]
    friction = 0.5
    pressure = "uniform"
    mating_wrench = ["0 N", "0 N", "-75 N", "0 N*m", "0 N*m", "0 N*m"]
    contact_method = "lp"
    twists = 100
    ls_vertices = 16
    element_size = "10 mm"

    [settings.motion]
    removal_speed = "50 mm/s"
    transfer_speed = "100 mm/s"
    rotation_speed = "1.5 rad/s"
    mating_speed = "50 mm/s"

""" + BOX_PLUG_TOML + """
    [[cables]]
    name = "cable 1"
    type = "HV-50-Cu"
    length = "0.32 m"
    plug_a = "box plug"
    plug_b = "box plug"

    [cables.end_a]
    supply = { position = ["0.015 m", "-0.12 m", "0.14 m"], rpy = ["180 deg", "90 deg", "0 deg"] }
    mating = { position = ["0.15 m", "0.08 m", "0.18 m"], rpy = ["180 deg", "0 deg", "0 deg"] }
    removal_height = "50 mm"
    pre_pose_distance = "30 mm"

    [cables.end_b]
    supply = { position = ["0.435 m", "-0.12 m", "0.14 m"], rpy = ["0 deg", "90 deg", "0 deg"] }
    mating = { position = ["0.3 m", "0.08 m", "0.18 m"], rpy = ["180 deg", "0 deg", "180 deg"] }
    removal_height = "50 mm"
    pre_pose_distance = "30 mm"
"""


def write_scene(folder: Path, extra: str = "") -> Path:
    """Write the scene (plug mesh, patches, scenario) into ``folder``; returns the TOML."""
    write_box_plug(folder)
    path = folder / "scene.toml"
    path.write_text(textwrap.dedent(SCENE) + textwrap.dedent(extra))
    return path
