"""A tiny scenario for the sweep tests (no tests here): one cable, 4 waypoints, 24 rod
elements, a box plug with one planar surface pair — about a second per variant. The
cable starts straight and stress-free (CCIs 0.30 m apart) and is bent into a U, like
cable 1 of the battery-modules sample."""

from __future__ import annotations

import textwrap
from pathlib import Path

from conftest import BOX_PLUG_TOML, write_box_plug

TINY_SCENARIO = """\
    schema = "cablegrasp.scenario/1"
    name = "tiny"

    [settings]
    waypoints = 4
    elements = 24
    gravity = ["0 m/s^2", "0 m/s^2", "0 m/s^2"]
    friction = 0.5

""" + BOX_PLUG_TOML + """
    [[cables]]
    name = "cable 1"
    type = "HV-50-Cu"
    length = "0.30 m"
    plug_a = "box plug"
    plug_b = "box plug"

    [cables.end_a]
    supply = { position = ["0.10 m", "0 m", "0.02 m"], rpy = ["180 deg", "90 deg", "0 deg"] }
    mating = { position = ["0.15 m", "0.1 m", "0.15 m"], rpy = ["180 deg", "0 deg", "0 deg"] }

    [cables.end_b]
    supply = { position = ["0.50 m", "0 m", "0.02 m"], rpy = ["0 deg", "90 deg", "0 deg"] }
    mating = { position = ["0.30 m", "0.1 m", "0.15 m"], rpy = ["180 deg", "0 deg", "180 deg"] }

"""

TINY_SWEEP = """\
    schema = "cablegrasp.sweep/1"
    name = "tiny sweep"
    scenario = "study.toml"

    [[vary]]
    key = "settings.friction"
    values = [0.3, 0.6]

    [[vary]]
    key = "cables.EI1"
    range = ["0.15 N*m^2", "0.5 N*m^2"]
    count = 2
    with = ["cables.EI2"]
"""


def write_tiny(folder: Path, sweep: str = TINY_SWEEP) -> Path:
    """The tiny scenario (study.toml + meshes) and a sweep file; returns the sweep path."""
    write_box_plug(folder)
    (folder / "study.toml").write_text(textwrap.dedent(TINY_SCENARIO))
    path = folder / "sweep.toml"
    path.write_text(textwrap.dedent(sweep))
    return path
