"""Reading scenario TOML files (SPEC section 5) into the data model, with key-path errors.

One ``_read_x`` function per table; each refuses unknown keys and names the key path of
every error (``cables[1].end_a.supply.rpy``).
"""

from __future__ import annotations

import difflib
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from solver.errors import InputError
from solver.library import PARAMETERS, CableLibrary, default_library
from solver.scenario.fields import TableReader, array
from solver.scenario.model import (
    CONTACT_METHODS,
    MESH_SUFFIXES,
    PRESSURE_MODELS,
    SCHEMA,
    Cable,
    EndSpec,
    ExplicitWaypoint,
    Motion,
    Plug,
    PoseSpec,
    Scenario,
    SceneObject,
    Settings,
    SurfacePair,
)
from solver.scenario.wrench_table import read_wrench_table
from solver.trajectory import Delay
from solver.units import (
    ACCELERATION,
    ANGULAR_VELOCITY,
    DIMENSIONLESS,
    FORCE,
    LENGTH,
    TIME,
    TORQUE,
    VELOCITY,
    parse_quantity,
    parse_vector,
)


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
    r = TableReader(file, file.parent)
    lib = library or default_library()
    r.table(data, "", {"schema", "name", "settings", "plugs", "cables", "scene"},
            {"schema", "name", "cables"})
    if data["schema"] != SCHEMA:
        raise r.err("schema", f"expected {SCHEMA!r}, got {data['schema']!r}")
    name = r.string(data, "name", "")
    settings = _read_settings(r, data.get("settings", {}))
    plugs = tuple(_read_plug(r, p, f"plugs[{i}]")
                  for i, p in enumerate(array(r, data, "plugs", "")))
    names = [p.name for p in plugs]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise r.err(f"plugs[{i}].name", f"duplicate plug name {n!r}")
    cables = tuple(_read_cable(r, c, f"cables[{i}]", plugs, lib, settings)
                   for i, c in enumerate(array(r, data, "cables", "")))
    if not cables:
        raise r.err("cables", "a scenario needs at least one cable")
    cnames = [c.name for c in cables]
    for i, n in enumerate(cnames):
        if cnames.index(n) != i:
            raise r.err(f"cables[{i}].name", f"duplicate cable name {n!r}")
    scene = tuple(_read_scene(r, s, f"scene[{i}]")
                  for i, s in enumerate(array(r, data, "scene", "")))
    return Scenario(name=name, settings=settings, plugs=plugs, cables=cables, scene=scene,
                    path=file)



def _read_settings(r: TableReader, data: Any) -> Settings:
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


def _read_plug(r: TableReader, data: dict, p: str) -> Plug:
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
    for i, sp in enumerate(array(r, d, "surface_pairs", p)):
        pairs.append(_read_pair(r, sp, f"{p}.surface_pairs[{i}]"))
    names = [sp.name for sp in pairs]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise r.err(f"{p}.surface_pairs[{i}].name", f"duplicate surface pair name {n!r}")
    return Plug(name, mesh, unit, cci, tuple(pairs))


def _default_cci(r: TableReader, mesh: Path, scale: float, field_: str) -> PoseSpec:
    """Default CCI (SPEC section 3): on the plug axis at the back face, +z away from the plug."""
    from solver.contact.mesh import load_mesh  # heavy import, needed only here

    try:
        zmin = float(load_mesh(mesh, scale, field=field_).bounds[0][2])
    except InputError as exc:
        raise exc.with_context(file=r.file, field=field_) from None
    return PoseSpec((0.0, 0.0, zmin), (np.pi, 0.0, 0.0), None)


def _read_pair(r: TableReader, data: dict, p: str) -> SurfacePair:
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


def _read_end(r: TableReader, data: Any, p: str) -> EndSpec:
    d = r.table(data, p, {"supply", "mating", "removal_height", "pre_pose_distance"},
                {"supply", "mating"})
    e = EndSpec(PoseSpec(), PoseSpec())
    return EndSpec(r.pose(d["supply"], f"{p}.supply"), r.pose(d["mating"], f"{p}.mating"),
                   r.qty(d, "removal_height", p, LENGTH, e.removal_height, nonneg=True),
                   r.qty(d, "pre_pose_distance", p, LENGTH, e.pre_pose_distance, nonneg=True))


def _read_cable(r: TableReader, data: dict, p: str, plugs: tuple[Plug, ...], lib: CableLibrary,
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
        for i, w in enumerate(array(r, d, "waypoints", p)):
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
    for i, dl in enumerate(array(r, d, "delays", p)):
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


def _read_scene(r: TableReader, data: dict, p: str) -> SceneObject:
    d = r.table(data, p, {"name", "mesh", "mesh_unit", "color"}, {"name", "mesh"})
    unit = r.string(d, "mesh_unit", p, "m")
    try:
        parse_quantity(f"1 {unit}", LENGTH)
    except InputError:
        raise r.err(f"{p}.mesh_unit", f"{unit!r} is not a length unit") from None
    return SceneObject(r.string(d, "name", p), r.file_path(d, "mesh", p, MESH_SUFFIXES), unit,
                       r.string(d, "color", p))

