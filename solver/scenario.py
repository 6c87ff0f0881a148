"""The study description (SPEC section 5): load, validate and save scenario TOML files.

All quantities are held as SI floats; paths are absolute (resolved relative to the
scenario file on load, written relative to it on save). Every error is an `InputError`
naming the file, the key path (``cables[1].EI1``) and the reason.
"""

from __future__ import annotations

import csv
import difflib
import os
import tempfile
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from solver.errors import InputError
from solver.frames import Pose
from solver.library import DISPLAY_UNITS, PARAMETERS, CableLibrary, default_library
from solver.trajectory import Delay, EndMotion, MotionSettings
from solver.units import (
    ACCELERATION,
    ANGLE,
    ANGULAR_VELOCITY,
    DIMENSIONLESS,
    FORCE,
    LENGTH,
    TIME,
    TORQUE,
    VELOCITY,
    Dimension,
    format_quantity,
    parse_quantity,
    parse_vector,
)

SCHEMA = "cablegrasp.scenario/1"
PRESSURE_MODELS = ("uniform", "hertz")
CONTACT_METHODS = ("exact", "lp", "socp", "hull")
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".step", ".stp")
WRENCH_TABLE_HEADER = ["waypoint", "gripper", "Fx_N", "Fy_N", "Fz_N", "Tx_Nm", "Ty_Nm", "Tz_Nm"]


# --------------------------------------------------------------------------------------
# Data
# --------------------------------------------------------------------------------------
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
    ls_vertices: int = 40  # vertices per 6DLS ellipsoid (hull / LP methods)
    motion: Motion = field(default_factory=Motion)


@dataclass(frozen=True)
class SurfacePair:
    name: str
    jaw_a: Path | None = None
    jaw_b: Path | None = None
    jaw_a_faces: tuple[int, ...] | None = None
    jaw_b_faces: tuple[int, ...] | None = None
    grasp_axis: tuple[float, float, float] | None = None  # EC frame, unit


@dataclass(frozen=True)
class Plug:
    name: str
    mesh: Path
    mesh_unit: str = "m"
    cci: PoseSpec = PoseSpec()
    surface_pairs: tuple[SurfacePair, ...] = ()

    @property
    def mesh_scale(self) -> float:
        return parse_quantity(f"1 {self.mesh_unit}", LENGTH)

    def cci_pose(self) -> Pose:
        """CCI frame in the EC frame."""
        return self.cci.pose()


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
    end_a: PoseSpec
    end_b: PoseSpec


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
    parameters: dict[str, float] = field(default_factory=dict, compare=False)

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
class Scenario:
    name: str
    settings: Settings = Settings()
    plugs: tuple[Plug, ...] = ()
    cables: tuple[Cable, ...] = ()
    scene: tuple[SceneObject, ...] = ()
    path: Path | None = field(default=None, compare=False)

    def plug(self, name: str | None) -> Plug | None:
        if name is None:
            return None
        for p in self.plugs:
            if p.name == name:
                return p
        raise KeyError(name)


# --------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------
class _Reader:
    """Walks a TOML table, tracking the key path and refusing unknown keys."""

    def __init__(self, file: Path, base: Path):
        self.file = file
        self.base = base

    def err(self, field_: str, reason: str) -> InputError:
        return InputError(reason, file=self.file, field=field_)

    def table(self, data: Any, path: str, allowed: set[str], required: set[str] = frozenset()
              ) -> dict:
        if not isinstance(data, dict):
            raise self.err(path, f"expected a table, got {type(data).__name__}")
        for key in data:
            if key not in allowed:
                hint = difflib.get_close_matches(key, sorted(allowed), n=1, cutoff=0.5)
                reason = f"unknown key {key!r}"
                reason += f"; did you mean {hint[0]!r}?" if hint else (
                    f"; allowed keys: {', '.join(sorted(allowed))}")
                raise self.err(_join(path, key), reason)
        for key in sorted(required):
            if key not in data:
                raise self.err(_join(path, key), "missing required key")
        return data

    def qty(self, data: dict, key: str, path: str, dim: Dimension, default=None, *,
            require_unit: bool = False, positive: bool = False, nonneg: bool = False):
        if key not in data:
            return default
        p = _join(path, key)
        v = parse_quantity(data[key], dim, field=p, file=str(self.file),
                           require_unit=require_unit)
        if positive and v <= 0:
            raise self.err(p, f"must be positive, got {data[key]!r}")
        if nonneg and v < 0:
            raise self.err(p, f"must not be negative, got {data[key]!r}")
        return v

    def vec(self, data: dict, key: str, path: str, dim: Dimension, n: int, default=None, *,
            require_unit: bool = False):
        if key not in data:
            return default
        return parse_vector(data[key], dim, n, field=_join(path, key), file=str(self.file),
                            require_unit=require_unit)

    def string(self, data: dict, key: str, path: str, default=None, choices=None):
        if key not in data:
            return default
        v = data[key]
        if not isinstance(v, str):
            raise self.err(_join(path, key), f"expected a string, got {v!r}")
        bad = [c for c in v if ord(c) < 32 and c not in "\t"]
        if bad:
            raise self.err(_join(path, key), f"contains the control character {bad[0]!r}")
        if choices is not None and v not in choices:
            hint = difflib.get_close_matches(v, choices, n=1)
            raise self.err(_join(path, key), f"{v!r} is not one of {', '.join(choices)}"
                           + (f"; did you mean {hint[0]!r}?" if hint else ""))
        return v

    def integer(self, data: dict, key: str, path: str, default=None, minimum=None):
        if key not in data:
            return default
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.err(_join(path, key), f"expected an integer, got {v!r}")
        if minimum is not None and v < minimum:
            raise self.err(_join(path, key), f"must be at least {minimum}, got {v}")
        return v

    def file_path(self, data: dict, key: str, path: str, suffixes=None) -> Path | None:
        if key not in data:
            return None
        v = data[key]
        if not isinstance(v, str) or not v.strip():
            raise self.err(_join(path, key), f"expected a file path, got {v!r}")
        p = (self.base / v).resolve()
        if suffixes and p.suffix.lower() not in suffixes:
            raise self.err(_join(path, key), f"{v!r}: unsupported file type {p.suffix!r} "
                           f"(expected one of {', '.join(suffixes)})")
        if not p.is_file():
            raise self.err(_join(path, key), f"file not found: {v!r} (looked for {p})")
        return p

    def pose(self, data: Any, path: str) -> PoseSpec:
        d = self.table(data, path, {"position", "rpy", "quat_wxyz"}, {"position"})
        pos = self.vec(d, "position", path, LENGTH, 3)
        if "rpy" in d and "quat_wxyz" in d:
            raise self.err(path, "give either rpy or quat_wxyz, not both")
        if "quat_wxyz" in d:
            q = self.vec(d, "quat_wxyz", path, DIMENSIONLESS, 4)
            if np.linalg.norm(q) < 1e-12:
                raise self.err(_join(path, "quat_wxyz"), "quaternion has zero length")
            return PoseSpec(pos, None, q)
        rpy = self.vec(d, "rpy", path, ANGLE, 3, default=(0.0, 0.0, 0.0), require_unit=True)
        return PoseSpec(pos, rpy, None)


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def load_scenario(path: str | Path, library: CableLibrary | None = None) -> Scenario:
    """Load and validate a scenario TOML file."""
    file = Path(path).resolve()
    try:
        text = file.read_bytes()
    except FileNotFoundError:
        raise InputError("scenario file not found", file=file) from None
    except OSError as exc:
        raise InputError(f"cannot read the file: {exc.strerror}", file=file) from None
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text ({exc.reason} at byte {exc.start})",
                         file=file) from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"TOML syntax error: {exc}", file=file) from None
    return scenario_from_dict(data, file, library)


def scenario_from_dict(data: dict, file: Path, library: CableLibrary | None = None
                       ) -> Scenario:
    r = _Reader(file, file.parent)
    lib = library or default_library()
    r.table(data, "", {"schema", "name", "settings", "plugs", "cables", "scene"},
            {"schema", "name", "cables"})
    if data["schema"] != SCHEMA:
        raise r.err("schema", f"expected {SCHEMA!r}, got {data['schema']!r}")
    name = r.string(data, "name", "")
    settings = _read_settings(r, data.get("settings", {}))
    plugs = tuple(_read_plug(r, p, f"plugs[{i}]")
                  for i, p in enumerate(_array(r, data, "plugs", "")))
    names = [p.name for p in plugs]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise r.err(f"plugs[{i}].name", f"duplicate plug name {n!r}")
    cables = tuple(_read_cable(r, c, f"cables[{i}]", plugs, lib, settings)
                   for i, c in enumerate(_array(r, data, "cables", "")))
    if not cables:
        raise r.err("cables", "a scenario needs at least one cable")
    cnames = [c.name for c in cables]
    for i, n in enumerate(cnames):
        if cnames.index(n) != i:
            raise r.err(f"cables[{i}].name", f"duplicate cable name {n!r}")
    scene = tuple(_read_scene(r, s, f"scene[{i}]")
                  for i, s in enumerate(_array(r, data, "scene", "")))
    return Scenario(name=name, settings=settings, plugs=plugs, cables=cables, scene=scene,
                    path=file)


def _array(r: _Reader, data: dict, key: str, path: str) -> list:
    v = data.get(key, [])
    if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
        raise r.err(_join(path, key), f"expected an array of tables ([[{key}]])")
    return v


def _read_settings(r: _Reader, data: Any) -> Settings:
    p = "settings"
    keys = {"waypoints", "elements", "gravity", "friction", "pressure", "mating_wrench",
            "contact_method", "safety_factor", "element_size", "twists", "ls_vertices",
            "motion"}
    d = r.table(data, p, keys)
    s = Settings()
    mw = s.mating_wrench
    if "mating_wrench" in d:
        raw = d["mating_wrench"]
        if not isinstance(raw, list) or len(raw) != 6:
            raise r.err(f"{p}.mating_wrench", "expected 6 values [Fx, Fy, Fz, Tx, Ty, Tz]")
        mw = tuple(parse_quantity(v, FORCE if i < 3 else TORQUE, field=f"{p}.mating_wrench[{i}]",
                                  file=str(r.file)) for i, v in enumerate(raw))
    motion = Motion()
    if "motion" in d:
        m = r.table(d["motion"], f"{p}.motion", {"removal_speed", "transfer_speed",
                                                 "rotation_speed", "mating_speed"})
        mp = f"{p}.motion"
        motion = Motion(
            r.qty(m, "removal_speed", mp, VELOCITY, motion.removal_speed, positive=True),
            r.qty(m, "transfer_speed", mp, VELOCITY, motion.transfer_speed, positive=True),
            r.qty(m, "rotation_speed", mp, ANGULAR_VELOCITY, motion.rotation_speed,
                  positive=True, require_unit=True),
            r.qty(m, "mating_speed", mp, VELOCITY, motion.mating_speed, positive=True))
    friction = r.qty(d, "friction", p, DIMENSIONLESS, s.friction, nonneg=True)
    return Settings(
        waypoints=r.integer(d, "waypoints", p, s.waypoints, minimum=2),
        elements=r.integer(d, "elements", p, s.elements, minimum=2),
        gravity=r.vec(d, "gravity", p, ACCELERATION, 3, s.gravity),
        friction=friction,
        pressure=r.string(d, "pressure", p, s.pressure, PRESSURE_MODELS),
        mating_wrench=mw,
        contact_method=r.string(d, "contact_method", p, s.contact_method, CONTACT_METHODS),
        safety_factor=r.qty(d, "safety_factor", p, DIMENSIONLESS, s.safety_factor,
                            positive=True),
        element_size=r.qty(d, "element_size", p, LENGTH, None, positive=True),
        twists=r.integer(d, "twists", p, s.twists, minimum=50),
        ls_vertices=r.integer(d, "ls_vertices", p, s.ls_vertices, minimum=12),
        motion=motion)


def _read_plug(r: _Reader, data: dict, p: str) -> Plug:
    d = r.table(data, p, {"name", "mesh", "mesh_unit", "cci", "surface_pairs"},
                {"name", "mesh"})
    name = r.string(d, "name", p)
    unit = r.string(d, "mesh_unit", p, "m")
    try:
        scale = parse_quantity(f"1 {unit}", LENGTH)
    except InputError:
        raise r.err(f"{p}.mesh_unit", f"{unit!r} is not a length unit") from None
    if scale <= 0:
        raise r.err(f"{p}.mesh_unit", f"{unit!r} is not a length unit")
    mesh = r.file_path(d, "mesh", p, MESH_SUFFIXES)
    cci = r.pose(d["cci"], f"{p}.cci") if "cci" in d else None
    if cci is None:
        cci = _default_cci(r, mesh, scale, f"{p}.mesh")
    pairs = []
    for i, sp in enumerate(_array(r, d, "surface_pairs", p)):
        pairs.append(_read_pair(r, sp, f"{p}.surface_pairs[{i}]"))
    names = [sp.name for sp in pairs]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise r.err(f"{p}.surface_pairs[{i}].name", f"duplicate surface pair name {n!r}")
    return Plug(name, mesh, unit, cci, tuple(pairs))


def _default_cci(r: _Reader, mesh: Path, scale: float, field_: str) -> PoseSpec:
    """Default CCI (SPEC section 3): on the plug axis at the back face, +z away from the plug."""
    from solver.contact.mesh import load_mesh  # heavy import, needed only here

    try:
        zmin = float(load_mesh(mesh, scale, field=field_).bounds[0][2])
    except InputError as exc:
        raise exc.with_context(file=r.file, field=field_) from None
    return PoseSpec((0.0, 0.0, zmin), (np.pi, 0.0, 0.0), None)


def _read_pair(r: _Reader, data: dict, p: str) -> SurfacePair:
    d = r.table(data, p, {"name", "jaw_a", "jaw_b", "jaw_a_faces", "jaw_b_faces",
                          "grasp_axis"}, {"name"})
    jaws = {}
    for jaw in ("jaw_a", "jaw_b"):
        has_file, has_faces = jaw in d, f"{jaw}_faces" in d
        if has_file == has_faces:
            raise r.err(f"{p}.{jaw}", f"give exactly one of {jaw} (a patch file) or "
                        f"{jaw}_faces (face indices)")
        if has_faces:
            faces = d[f"{jaw}_faces"]
            if (not isinstance(faces, list) or not faces
                    or not all(isinstance(f, int) and not isinstance(f, bool) and f >= 0
                               for f in faces)):
                raise r.err(f"{p}.{jaw}_faces", "expected a non-empty list of face indices "
                            "(integers ≥ 0)")
            jaws[f"{jaw}_faces"] = tuple(faces)
        else:
            jaws[jaw] = r.file_path(d, jaw, p, MESH_SUFFIXES)
    axis = None
    if "grasp_axis" in d:
        a = np.array(parse_vector(d["grasp_axis"], DIMENSIONLESS, 3,
                                  field=f"{p}.grasp_axis", file=str(r.file)))
        n = np.linalg.norm(a)
        if n < 1e-12:
            raise r.err(f"{p}.grasp_axis", "the grasp axis has zero length")
        axis = tuple(float(v) for v in a / n)
    return SurfacePair(name=r.string(d, "name", p), grasp_axis=axis, **jaws)


def _read_end(r: _Reader, data: Any, p: str) -> EndSpec:
    d = r.table(data, p, {"supply", "mating", "removal_height", "pre_pose_distance"},
                {"supply", "mating"})
    e = EndSpec(PoseSpec(), PoseSpec())
    return EndSpec(r.pose(d["supply"], f"{p}.supply"), r.pose(d["mating"], f"{p}.mating"),
                   r.qty(d, "removal_height", p, LENGTH, e.removal_height, nonneg=True),
                   r.qty(d, "pre_pose_distance", p, LENGTH, e.pre_pose_distance, nonneg=True))


def _read_cable(r: _Reader, data: dict, p: str, plugs: tuple[Plug, ...], lib: CableLibrary,
                settings: Settings) -> Cable:
    keys = {"name", "type", "length", "plug_a", "plug_b", "end_a", "end_b", "delays",
            "waypoints", "wrench_table", *PARAMETERS}
    d = r.table(data, p, keys, {"name", "length"})
    name = r.string(d, "name", p)
    length = r.qty(d, "length", p, LENGTH, positive=True)
    ctype = r.string(d, "type", p)
    params: dict[str, float] = {}
    if ctype is not None:
        if ctype not in lib:
            hint = difflib.get_close_matches(ctype, lib.names(), n=1, cutoff=0.4)
            raise r.err(f"{p}.type", f"unknown cable type {ctype!r}"
                        + (f"; did you mean {hint[0]!r}?" if hint else
                           f"; library has: {', '.join(lib.names())}"))
        params = lib.get(ctype).parameters()
    overrides = []
    for key, dim in PARAMETERS.items():
        if key in d:
            v = r.qty(d, key, p, dim, positive=True)
            params[key] = v
            overrides.append((key, v))
    missing = [k for k in PARAMETERS if k not in params]
    if missing:
        raise r.err(f"{p}.{missing[0]}", "missing cable parameter (give a library type or "
                    f"inline values for {', '.join(missing)})")
    plug_names = [pl.name for pl in plugs]
    for key in ("plug_a", "plug_b"):
        v = r.string(d, key, p)
        if v is not None and v not in plug_names:
            hint = difflib.get_close_matches(v, plug_names, n=1)
            raise r.err(f"{p}.{key}", f"no plug named {v!r}"
                        + (f"; did you mean {hint[0]!r}?" if hint else ""))
    kinds = [k for k in ("end_a", "waypoints", "wrench_table") if k in d]
    if "end_b" in d and "end_a" not in d:
        kinds.append("end_b")
    if len(kinds) != 1 or (kinds == ["end_a"] and "end_b" not in d):
        raise r.err(p, "give the trajectory exactly one way: end_a + end_b (automatic), "
                    "[[waypoints]] (explicit) or wrench_table (measured wrenches)"
                    + (f"; found {', '.join(kinds)}" if kinds else ""))
    end_a = end_b = None
    waypoints: tuple[ExplicitWaypoint, ...] = ()
    table = None
    if "end_a" in d:
        end_a = _read_end(r, d["end_a"], f"{p}.end_a")
        end_b = _read_end(r, d["end_b"], f"{p}.end_b")
    elif "waypoints" in d:
        wps = []
        for i, w in enumerate(_array(r, d, "waypoints", p)):
            wp = f"{p}.waypoints[{i}]"
            w = r.table(w, wp, {"end_a", "end_b"}, {"end_a", "end_b"})
            wps.append(ExplicitWaypoint(r.pose(w["end_a"], f"{wp}.end_a"),
                                        r.pose(w["end_b"], f"{wp}.end_b")))
        if len(wps) < 1:
            raise r.err(f"{p}.waypoints", "needs at least one waypoint")
        waypoints = tuple(wps)
    else:
        table = r.file_path(d, "wrench_table", p, (".csv",))
        rows = read_wrench_table(table, field=f"{p}.wrench_table")
        for g, key in (("a", "plug_a"), ("b", "plug_b")):
            if d.get(key) is not None and not any(k[1] == g for k in rows):
                raise InputError(f"no rows for gripper {g}, whose end has plug "
                                 f"{d[key]!r} ({p}.{key})", file=table,
                                 field=f"{p}.wrench_table")
    delays = []
    for i, dl in enumerate(_array(r, d, "delays", p)):
        dp = f"{p}.delays[{i}]"
        dd = r.table(dl, dp, {"gripper", "from_waypoint", "to_waypoint", "delay"},
                     {"gripper", "from_waypoint", "to_waypoint", "delay"})
        if end_a is None:
            raise r.err(dp, "delays adapt automatic trajectories; this cable has none")
        delay = Delay(r.string(dd, "gripper", dp, choices=("a", "b")),
                      r.integer(dd, "from_waypoint", dp, minimum=1),
                      r.integer(dd, "to_waypoint", dp, minimum=1),
                      r.qty(dd, "delay", dp, TIME, nonneg=True))
        if delay.to_waypoint < delay.from_waypoint:
            raise r.err(f"{dp}.to_waypoint", f"to_waypoint ({delay.to_waypoint}) is before "
                        f"from_waypoint ({delay.from_waypoint})")
        if delay.to_waypoint > settings.waypoints:
            raise r.err(f"{dp}.to_waypoint", f"waypoint {delay.to_waypoint} is beyond the "
                        f"last waypoint ({settings.waypoints})")
        delays.append(delay)
    return Cable(name=name, length=length, type=ctype, overrides=tuple(overrides),
                 plug_a=d.get("plug_a"), plug_b=d.get("plug_b"), end_a=end_a, end_b=end_b,
                 delays=tuple(delays), waypoints=waypoints, wrench_table=table,
                 parameters=params)


def _read_scene(r: _Reader, data: dict, p: str) -> SceneObject:
    d = r.table(data, p, {"name", "mesh", "mesh_unit", "color"}, {"name", "mesh"})
    unit = r.string(d, "mesh_unit", p, "m")
    try:
        parse_quantity(f"1 {unit}", LENGTH)
    except InputError:
        raise r.err(f"{p}.mesh_unit", f"{unit!r} is not a length unit") from None
    return SceneObject(r.string(d, "name", p), r.file_path(d, "mesh", p, MESH_SUFFIXES), unit,
                       r.string(d, "color", p))


def read_wrench_table(path: Path, field: str = "wrench_table"
                      ) -> dict[tuple[int, str], np.ndarray]:
    """Read a cable-wrench CSV (SPEC section 5): {(waypoint, gripper): wrench in CCI frame}."""
    out: dict[tuple[int, str], np.ndarray] = {}
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:  # -sig: Excel's BOM
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise InputError(f"cannot read the wrench table: {exc.strerror}", file=path,
                         field=field) from None
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text ({exc.reason} at byte {exc.start}); save the table "
                         "as CSV UTF-8", file=path, field=field) from None
    except csv.Error as exc:
        raise InputError(f"not a readable CSV file: {exc}", file=path, field=field) from None
    if not rows or [h.strip() for h in rows[0]] != WRENCH_TABLE_HEADER:
        raise InputError(f"the header must be exactly {','.join(WRENCH_TABLE_HEADER)}",
                         file=path, field=f"{field} line 1")
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        where = f"{field} line {lineno}"
        if len(row) != len(WRENCH_TABLE_HEADER):
            raise InputError(f"expected {len(WRENCH_TABLE_HEADER)} columns, got {len(row)}",
                             file=path, field=where)
        try:
            wp = int(row[0])
        except ValueError:
            raise InputError(f"waypoint {row[0]!r} is not an integer", file=path,
                             field=where) from None
        if wp < 1:
            raise InputError(f"waypoint must be ≥ 1, got {wp}", file=path, field=where)
        gripper = row[1].strip()
        if gripper not in ("a", "b"):
            raise InputError(f"gripper must be 'a' or 'b', got {gripper!r}", file=path,
                             field=where)
        try:
            w = np.array([float(c) for c in row[2:]])
        except ValueError:
            raise InputError("wrench values must be numbers (N, N·m)", file=path,
                             field=where) from None
        if not np.all(np.isfinite(w)):
            raise InputError("wrench values must be finite", file=path, field=where)
        if (wp, gripper) in out:
            raise InputError(f"duplicate row for waypoint {wp}, gripper {gripper}", file=path,
                             field=where)
        out[(wp, gripper)] = w
    if not out:
        raise InputError("the wrench table has no rows", file=path, field=field)
    wps = sorted({k[0] for k in out})
    if wps != list(range(1, wps[-1] + 1)):
        raise InputError(f"waypoints must run 1…N without gaps, got {wps}", file=path,
                         field=field)
    grippers = {k[1] for k in out}
    for g in grippers:
        for wp in wps:
            if (wp, g) not in out:
                raise InputError(f"gripper {g} has no row for waypoint {wp}", file=path,
                                 field=field)
    return out


# --------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------
def scenario_to_dict(sc: Scenario, base: Path) -> dict:
    """The TOML document of a scenario, paths relative to ``base`` (the file's folder)."""
    s = sc.settings
    d = Settings()
    settings: dict[str, Any] = {
        "waypoints": s.waypoints, "elements": s.elements,
        "gravity": [format_quantity(v, "m/s^2") for v in s.gravity],
        "friction": s.friction, "pressure": s.pressure,
        "mating_wrench": [format_quantity(v, "N") for v in s.mating_wrench[:3]]
        + [format_quantity(v, "N*m") for v in s.mating_wrench[3:]],
        "contact_method": s.contact_method, "safety_factor": s.safety_factor,
        "twists": s.twists, "ls_vertices": s.ls_vertices,
    }
    if s.element_size is not None:
        settings["element_size"] = format_quantity(s.element_size, "mm")
    if s.motion != d.motion:
        m = s.motion
        settings["motion"] = {
            "removal_speed": format_quantity(m.removal_speed, "m/s"),
            "transfer_speed": format_quantity(m.transfer_speed, "m/s"),
            "rotation_speed": format_quantity(m.rotation_speed, "deg/s"),
            "mating_speed": format_quantity(m.mating_speed, "m/s"),
        }
    out: dict[str, Any] = {"schema": SCHEMA, "name": sc.name, "settings": settings}
    if sc.plugs:
        out["plugs"] = [_plug_dict(p, base) for p in sc.plugs]
    out["cables"] = [_cable_dict(c, base) for c in sc.cables]
    if sc.scene:
        out["scene"] = [{k: v for k, v in (("name", o.name), ("mesh", _rel(o.mesh, base)),
                                           ("mesh_unit", o.mesh_unit), ("color", o.color))
                         if v is not None} for o in sc.scene]
    return out


def _rel(path: Path, base: Path) -> str:
    return Path(os.path.relpath(path, base)).as_posix()


def _pose_dict(ps: PoseSpec) -> dict:
    d: dict[str, Any] = {"position": [format_quantity(v, "m") for v in ps.position]}
    if ps.quat_wxyz is not None:
        d["quat_wxyz"] = [float(v) for v in ps.quat_wxyz]
    else:
        d["rpy"] = [format_quantity(v, "deg") for v in (ps.rpy or (0.0, 0.0, 0.0))]
    return d


def _plug_dict(p: Plug, base: Path) -> dict:
    d: dict[str, Any] = {"name": p.name, "mesh": _rel(p.mesh, base), "mesh_unit": p.mesh_unit,
                         "cci": _pose_dict(p.cci)}
    pairs = []
    for sp in p.surface_pairs:
        e: dict[str, Any] = {"name": sp.name}
        for jaw in ("jaw_a", "jaw_b"):
            if getattr(sp, jaw) is not None:
                e[jaw] = _rel(getattr(sp, jaw), base)
            else:
                e[f"{jaw}_faces"] = list(getattr(sp, f"{jaw}_faces"))
        if sp.grasp_axis is not None:
            e["grasp_axis"] = list(sp.grasp_axis)
        pairs.append(e)
    if pairs:
        d["surface_pairs"] = pairs
    return d


def _cable_dict(c: Cable, base: Path) -> dict:
    d: dict[str, Any] = {"name": c.name}
    if c.type is not None:
        d["type"] = c.type
    for key, v in c.overrides:
        d[key] = format_quantity(v, DISPLAY_UNITS[key])
    d["length"] = format_quantity(c.length, "m")
    for key in ("plug_a", "plug_b"):
        if getattr(c, key) is not None:
            d[key] = getattr(c, key)
    for key in ("end_a", "end_b"):
        e: EndSpec | None = getattr(c, key)
        if e is not None:
            d[key] = {"supply": _pose_dict(e.supply), "mating": _pose_dict(e.mating),
                      "removal_height": format_quantity(e.removal_height, "mm"),
                      "pre_pose_distance": format_quantity(e.pre_pose_distance, "mm")}
    if c.waypoints:
        d["waypoints"] = [{"end_a": _pose_dict(w.end_a), "end_b": _pose_dict(w.end_b)}
                          for w in c.waypoints]
    if c.wrench_table is not None:
        d["wrench_table"] = _rel(c.wrench_table, base)
    if c.delays:
        d["delays"] = [{"gripper": dl.gripper, "from_waypoint": dl.from_waypoint,
                        "to_waypoint": dl.to_waypoint, "delay": format_quantity(dl.delay, "s")}
                       for dl in c.delays]
    return d


def dumps_scenario(sc: Scenario, base: Path) -> str:
    return tomli_w.dumps(scenario_to_dict(sc, base))


def save_scenario(sc: Scenario, path: str | Path, *, backup: bool = True) -> Path:
    """Write the scenario atomically; keep the previous file as ``<name>.toml.bak``.

    Returns the path written. The document is built completely before anything on disk
    is touched, so a failure never leaves a half-written or lost file.
    """
    target = Path(path).resolve()
    text = dumps_scenario(sc, target.parent)
    atomic_write(target, text.encode("utf-8"), backup=backup)
    return target


def atomic_write(target: Path, data: bytes, *, backup: bool = False) -> None:
    """Write ``data`` to ``target`` via a temporary file in the same folder + rename."""
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        if backup and target.exists():
            bak = target.with_name(target.name + ".bak")
            _copy(target, bak)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _copy(src: Path, dst: Path) -> None:
    data = src.read_bytes()
    fd, tmp = tempfile.mkstemp(prefix=f".{dst.name}.", suffix=".tmp", dir=dst.parent)
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
    os.replace(tmp, dst)


