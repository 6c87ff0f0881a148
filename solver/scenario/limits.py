"""The physical range of every scenario value (SI), refused outside it by the reader.

A value outside its range is not a plausible gripper study: it would give ``nan`` or
``inf`` everywhere, or work and memory no machine has. The ranges are wide on purpose
(a factor of 100 or more beyond anything a connector plug and its cable need); each is
defined once here, and ``docs/scenario_format.md`` lists them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from solver.units import format_quantity


@dataclass(frozen=True)
class Limit:
    """A closed range ``[lo, hi]`` of an SI value (``lo_open``: ``lo`` itself excluded).

    ``unit`` is the unit the range is shown in (empty: a plain number or count).
    """

    lo: float
    hi: float
    unit: str = ""
    lo_open: bool = False

    def violation(self, value: float) -> str | None:
        """Why ``value`` is outside the range, or None when it is inside."""
        low_bad = value <= self.lo if self.lo_open else value < self.lo
        if math.isfinite(value) and not low_bad and value <= self.hi:
            return None
        return f"{_show(value, self.unit)} is outside the physical range {self.describe()}"

    def describe(self) -> str:
        lo = "> " if self.lo_open else ""
        return f"{lo}{_show(self.lo, self.unit)} … {_show(self.hi, self.unit)}"


def _show(value: float, unit: str) -> str:
    if not unit:
        return f"{value:g}"
    if not math.isfinite(value):
        return f"{value} (SI)"
    return format_quantity(value, unit, digits=4, exact=False)


# Settings
WAYPOINTS = Limit(2, 10_000)
ELEMENTS = Limit(2, 5_000)
FRICTION = Limit(0.0, 10.0)
SAFETY_FACTOR = Limit(1.0, 100.0)
ELEMENT_SIZE = Limit(0.05e-3, 1.0, "mm")
TWISTS = Limit(50, 20_000)
LS_VERTICES = Limit(12, 2_000)
GRAVITY = Limit(-1000.0, 1000.0, "m/s^2")  # each component
FORCE_COMPONENT = Limit(-1e5, 1e5, "N")  # mating wrench and wrench tables
TORQUE_COMPONENT = Limit(-1e4, 1e4, "N*m")
SPEED = Limit(0.0, 10.0, "m/s", lo_open=True)
ROTATION_SPEED = Limit(0.0, 100.0, "rad/s", lo_open=True)

# Geometry and poses
POSITION = Limit(-100.0, 100.0, "m")  # each coordinate, world or EC
MESH_SCALE = Limit(1e-9, 1e3, "m")  # what one mesh unit is
APPROACH_DISTANCE = Limit(0.0, 10.0, "mm")  # removal height, pre-pose distance
QUAT_NORM_TOLERANCE = 1e-6  # |q| − 1 beyond this is warned about (then normalised)

MAX_FACE_INDEX = 10**9  # jaw_*_faces entries; the mesh itself bounds them further

# Cables
CABLE_LENGTH = Limit(1e-3, 100.0, "m")
AXIAL_STIFFNESS = Limit(0.0, 1e10, "N", lo_open=True)  # EA
BENDING_STIFFNESS = Limit(0.0, 1e6, "N*m^2", lo_open=True)  # EI1, EI2, GJ
LINE_DENSITY = Limit(0.0, 100.0, "kg/m", lo_open=True)  # rho_L
DELAY = Limit(0.0, 600.0, "s")
WRENCH_TABLE_ROWS = 2 * WAYPOINTS.hi  # one row per waypoint and gripper

# Selection (SPEC 7.2)
PLUG_MASS = Limit(0.0, 100.0, "kg", lo_open=True)
PERMISSIBLE_PRESSURE = Limit(0.0, 1e11, "MPa", lo_open=True)
ROBOT_ACCELERATION = Limit(0.0, 1000.0, "m/s^2")
FINGER_LENGTH = Limit(0.0, 10.0, "mm", lo_open=True)
APPROACH_TOLERANCE_DEG = 1.0  # approach ⟂ grasp axis within this angle
ANGLE = Limit(-100.0, 100.0, "deg")  # rpy components (rad): about 16 turns
QUATERNION = Limit(-1e3, 1e3)  # components before normalising
DIRECTION = Limit(-1e6, 1e6)  # grasp axis / approach components before normalising
