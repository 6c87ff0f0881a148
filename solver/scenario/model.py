"""The scenario data model (SPEC section 5): frozen dataclasses holding SI floats.

Paths are absolute (resolved relative to the scenario file by the reader). Reading is in
`solver.scenario.read`, writing in `solver.scenario.write`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from solver.errors import InputError
from solver.formats import ALL_MESH_SUFFIXES
from solver.frames import Pose
from solver.trajectory import Delay, EndMotion, MotionSettings, TrajectoryPlan
from solver.units import LENGTH, parse_quantity

SCHEMA = "cablegrasp.scenario/1"
MESH_SUFFIXES = ALL_MESH_SUFFIXES  # every mesh file a scenario may name
#: ``end_b = "free"``: the cable's end B hangs free (one-sided grasp, docs/scenario_format.md)
FREE_END = "free"


@dataclass(frozen=True)
class PoseSpec:
    """A pose as written in a file: position (m) and rpy (rad) or quat_wxyz."""

    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] | None = (0.0, 0.0, 0.0)
    quat_wxyz: tuple[float, float, float, float] | None = None

    def pose(self) -> Pose:
        if self.quat_wxyz is not None:
            return Pose.from_quat_wxyz(self.position, self.quat_wxyz)
        return Pose.from_rpy(self.position, self.rpy or (0.0, 0.0, 0.0))

    @staticmethod
    def from_pose(pose: Pose) -> PoseSpec:
        return PoseSpec(tuple(float(v) for v in pose.position),
                        tuple(float(v) for v in pose.rpy()))


@dataclass(frozen=True)
class Motion:
    """Nominal speeds of the automatic trajectories (SI)."""

    removal_speed: float = MotionSettings.removal_speed
    transfer_speed: float = MotionSettings.transfer_speed
    rotation_speed: float = MotionSettings.rotation_speed
    mating_speed: float = MotionSettings.mating_speed

    def settings(self) -> MotionSettings:
        return MotionSettings(self.removal_speed, self.transfer_speed, self.rotation_speed,
                              self.mating_speed)


@dataclass(frozen=True)
class Settings:
    waypoints: int = 15
    elements: int = 100
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    friction: float = 0.5
    pressure: str = "uniform"
    mating_wrench: tuple[float, ...] = (0.0, 0.0, -75.0, 0.0, 0.0, 0.0)
    contact_method: str = "exact"
    safety_factor: float = 2.0
    element_size: float | None = None  # m, refine jaw patches to this edge length
    twists: int = 600  # unit twists sampled per jaw for the 6DLS fit
    ls_vertices: int = 728  # vertices per 6DLS ellipsoid: the paper's 728 (LP); hull wants ≤ 40
    motion: Motion = field(default_factory=Motion)
    #: re-solve every rod at 2× elements and 2× sub-steps and flag waypoints whose wrench
    #: changes by more than 1 % (solver.verify)
    verify: bool = False


@dataclass(frozen=True)
class SurfacePair:
    name: str
    jaw_a: Path | None = None
    jaw_b: Path | None = None
    jaw_a_faces: tuple[int, ...] | None = None
    jaw_b_faces: tuple[int, ...] | None = None
    grasp_axis: tuple[float, float, float] | None = None  # EC frame, unit
    approach: tuple[float, float, float] | None = None  # EC frame, unit (SPEC 7.2)
    finger_length: float | None = None  # m, jaw guide to grasp centre along −approach
    friction: tuple[float, float] | None = None  # μ of jaw A, jaw B; None: settings.friction


@dataclass(frozen=True)
class Plug:
    name: str
    mesh: Path
    mesh_unit: str = "m"
    #: CCI frame in the EC frame; None: the SPEC default (on the plug axis at the mesh's
    #: back face, +z away from the plug), which needs the mesh: see `default_cci`.
    cci: PoseSpec | None = None
    surface_pairs: tuple[SurfacePair, ...] = ()
    mass: float | None = None  # kg (SPEC 7.2)
    center_of_mass: tuple[float, float, float] | None = None  # m, EC; None: mesh centroid
    permissible_pressure: float | None = None  # Pa, the plug material's limit

    @property
    def mesh_scale(self) -> float:
        return parse_quantity(f"1 {self.mesh_unit}", LENGTH)

    def cci_pose(self) -> Pose:
        """CCI frame in the EC frame.

        A plug without an explicit ``cci`` must first be resolved by
        ``solver.validation.resolve_mesh_defaults`` (``solver.study.prepare`` and
        ``python -m solver check`` do): the scenario layer reads no meshes.
        """
        if self.cci is None:
            raise InputError("the default CCI comes from the plug mesh's back face and has "
                             "not been resolved (solver.validation.resolve_mesh_defaults)",
                             field=f"plug {self.name!r}.cci")
        return self.cci.pose()


def default_cci(back_face_z: float) -> PoseSpec:
    """The SPEC section 3 default CCI in the EC frame, given the mesh's lowest z (m)."""
    return PoseSpec((0.0, 0.0, float(back_face_z)), (math.pi, 0.0, 0.0), None)


@dataclass(frozen=True)
class EndSpec:
    """Automatic-trajectory input of one cable end: EC poses in world (SPEC section 4)."""

    supply: PoseSpec
    mating: PoseSpec
    removal_height: float = 0.06
    pre_pose_distance: float = 0.03

    def motion(self) -> EndMotion:
        return EndMotion(self.supply.pose(), self.mating.pose(), self.removal_height,
                         self.pre_pose_distance)


@dataclass(frozen=True)
class ExplicitWaypoint:
    """World EC poses of both ends at one waypoint; ``end_b`` None when end B is free."""

    end_a: PoseSpec
    end_b: PoseSpec | None


@dataclass(frozen=True)
class Cable:
    name: str
    length: float
    type: str | None = None
    overrides: tuple[tuple[str, float], ...] = ()  # inline EA/EI1/... replacing the type's
    plug_a: str | None = None
    plug_b: str | None = None
    end_a: EndSpec | None = None
    end_b: EndSpec | None = None
    delays: tuple[Delay, ...] = ()
    waypoints: tuple[ExplicitWaypoint, ...] = ()
    wrench_table: Path | None = None
    trajectory: TrajectoryPlan = TrajectoryPlan()  # [cables.trajectory], docs/trajectories.md
    parameters: dict[str, float] = field(default_factory=dict, compare=False)
    #: ``end_b = "free"``: end B hangs free (no gripper b, no plug b); gripper a carries
    #: the cable's weight and leverage
    free_end_b: bool = False

    @property
    def grippers(self) -> tuple[str, ...]:
        """The grippers holding this cable: ``("a", "b")``, or ``("a",)`` with end B free."""
        return ("a",) if self.free_end_b else ("a", "b")

    @property
    def trajectory_kind(self) -> str:
        if self.wrench_table is not None:
            return "wrench table"
        if self.waypoints:
            return "explicit waypoints"
        return "automatic"


@dataclass(frozen=True)
class SceneObject:
    name: str
    mesh: Path
    mesh_unit: str = "m"
    color: str | None = None


@dataclass(frozen=True)
class Selection:
    """The ``[selection]`` table (SPEC 7.2): how grippers are chosen from catalogues."""

    catalogue: str | tuple[Path, ...] = "all"  # "all" (shipped) or absolute file paths
    safety_factor: float | None = None  # replaces settings.safety_factor when given
    friction_min: float | None = None  # select at this friction (SPEC 7.3)
    robot_acceleration: float | None = None  # m/s^2, plug inertia in the worst direction


@dataclass(frozen=True)
class Scenario:
    name: str
    settings: Settings = Settings()
    plugs: tuple[Plug, ...] = ()
    cables: tuple[Cable, ...] = ()
    scene: tuple[SceneObject, ...] = ()
    selection: Selection | None = None  # None: no [selection] table
    path: Path | None = field(default=None, compare=False)
    #: Reader warnings (allowed but worth a look), each "key.path: text".
    warnings: tuple[str, ...] = field(default=(), compare=False)

    def plug(self, name: str | None) -> Plug | None:
        if name is None:
            return None
        for p in self.plugs:
            if p.name == name:
                return p
        raise KeyError(name)

