"""Reading scenario TOML files (SPEC section 5) into the data model, with key-path errors.

One ``_read_x`` function per table; each refuses unknown keys and names the key path of
every error (``cables[1].end_a.supply.rpy``).
"""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import Any

import numpy as np

from solver.errors import InputError
from solver.formats import CONTACT_METHODS, PRESSURE_MODELS
from solver.library import PARAMETERS, CableLibrary, default_library
from solver.scenario import limits
from solver.scenario.fields import TableReader, _short, array
from solver.scenario.model import (
    FREE_END,
    MESH_SUFFIXES,
    SCHEMA,
    Cable,
    EndSpec,
    ExplicitWaypoint,
    Motion,
    Plug,
    PoseSpec,
    Scenario,
    SceneObject,
    Selection,
    Settings,
    SurfacePair,
)
from solver.scenario.wrench_table import read_wrench_table
from solver.tomlfile import read_toml
from solver.trajectory import KINDS, Delay, EndPlan, TrajectoryPlan
from solver.units import (
    ACCELERATION,
    ANGULAR_VELOCITY,
    DIMENSIONLESS,
    FORCE,
    LENGTH,
    MASS,
    PRESSURE,
    TIME,
    TORQUE,
    VELOCITY,
    parse_quantity,
)

MAX_FILE_BYTES = 50_000_000  # a scenario is text a person writes; tables go in CSV files
#: The physical range of each cable parameter (SPEC section 6).
PARAMETER_LIMITS = {"EA": limits.AXIAL_STIFFNESS, "EI1": limits.BENDING_STIFFNESS,
                    "EI2": limits.BENDING_STIFFNESS, "GJ": limits.BENDING_STIFFNESS,
                    "rho_L": limits.LINE_DENSITY}


def load_scenario(path: str | Path, library: CableLibrary | None = None) -> Scenario:
    """Load and validate a scenario TOML file (no mesh is read: see `Plug.cci`)."""
    file = _scenario_file(path)
    data = read_toml(file, "scenario file", MAX_FILE_BYTES,
                     " (put wrenches in a wrench_table CSV)")
    return scenario_from_dict(data, file, library)


def _scenario_file(path: str | Path) -> Path:
    """The absolute path of a scenario file, refusing what no file system can open."""
    text = str(path)
    if not text.strip():
        raise InputError("empty scenario path", file=repr(text))
    if "\0" in text:
        raise InputError("the path contains a null byte", file=repr(text))
    try:
        return Path(path).resolve()
    except (OSError, RuntimeError) as exc:  # RuntimeError: a symlink loop
        raise InputError(f"cannot open the file: {getattr(exc, 'strerror', None) or exc}",
                         file=text) from None


def scenario_from_dict(data: dict, file: Path, library: CableLibrary | None = None
                       ) -> Scenario:
    r = TableReader(file, file.parent)
    lib = library or default_library()
    r.table(data, "", {"schema", "name", "settings", "plugs", "cables", "scene",
                       "selection"}, {"schema", "name", "cables"})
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
    selection = _read_selection(r, data["selection"]) if "selection" in data else None
    return Scenario(name=name, settings=settings, plugs=plugs, cables=cables, scene=scene,
                    selection=selection, path=file, warnings=tuple(r.warnings))


def _read_selection(r: TableReader, data: Any) -> Selection:
    p = "selection"
    d = r.table(data, p, {"catalogue", "safety_factor", "friction_min", "robot_acceleration"})
    catalogue: str | tuple[Path, ...] = "all"
    raw = d.get("catalogue", "all")
    if raw != "all":
        files = [raw] if isinstance(raw, str) else raw
        if not isinstance(files, list) or not files:
            raise r.err(f"{p}.catalogue", "expected \"all\", a catalogue file or a list of "
                        f"files, got {_short(raw)}")
        where = [f"{p}.catalogue"] if isinstance(raw, str) else [
            f"{p}.catalogue[{i}]" for i in range(len(files))]
        catalogue = tuple(r.path_value(f, w, (".toml",)) for f, w in zip(files, where,
                                                                          strict=True))
    return Selection(
        catalogue=catalogue,
        safety_factor=r.qty(d, "safety_factor", p, DIMENSIONLESS, limit=limits.SAFETY_FACTOR),
        friction_min=r.qty(d, "friction_min", p, DIMENSIONLESS, limit=limits.FRICTION),
        robot_acceleration=r.qty(d, "robot_acceleration", p, ACCELERATION,
                                 limit=limits.ROBOT_ACCELERATION))



def _read_settings(r: TableReader, data: Any) -> Settings:
    p = "settings"
    keys = {"waypoints", "elements", "gravity", "friction", "pressure", "mating_wrench",
            "contact_method", "safety_factor", "element_size", "twists", "ls_vertices",
            "motion", "verify"}
    d = r.table(data, p, keys)
    s = Settings()
    mw = s.mating_wrench
    if "mating_wrench" in d:
        raw = d["mating_wrench"]
        if not isinstance(raw, list) or len(raw) != 6:
            raise r.err(f"{p}.mating_wrench", "expected 6 values [Fx, Fy, Fz, Tx, Ty, Tz]")
        mw = tuple(r.bounded(parse_quantity(v, FORCE if i < 3 else TORQUE,
                                            field=f"{p}.mating_wrench[{i}]", file=str(r.file)),
                             f"{p}.mating_wrench[{i}]",
                             limits.FORCE_COMPONENT if i < 3 else limits.TORQUE_COMPONENT)
                   for i, v in enumerate(raw))
    motion = Motion()
    if "motion" in d:
        m = r.table(d["motion"], f"{p}.motion", {"removal_speed", "transfer_speed",
                                                 "rotation_speed", "mating_speed"})
        mp = f"{p}.motion"
        motion = Motion(
            r.qty(m, "removal_speed", mp, VELOCITY, motion.removal_speed, positive=True,
                  limit=limits.SPEED),
            r.qty(m, "transfer_speed", mp, VELOCITY, motion.transfer_speed, positive=True,
                  limit=limits.SPEED),
            r.qty(m, "rotation_speed", mp, ANGULAR_VELOCITY, motion.rotation_speed,
                  positive=True, require_unit=True, limit=limits.ROTATION_SPEED),
            r.qty(m, "mating_speed", mp, VELOCITY, motion.mating_speed, positive=True,
                  limit=limits.SPEED))
    friction = r.qty(d, "friction", p, DIMENSIONLESS, s.friction, nonneg=True,
                     limit=limits.FRICTION)
    return Settings(
        waypoints=r.integer(d, "waypoints", p, s.waypoints, minimum=2, limit=limits.WAYPOINTS),
        elements=r.integer(d, "elements", p, s.elements, minimum=2, limit=limits.ELEMENTS),
        gravity=r.vec(d, "gravity", p, ACCELERATION, 3, s.gravity, limit=limits.GRAVITY),
        friction=friction,
        pressure=r.string(d, "pressure", p, s.pressure, PRESSURE_MODELS),
        mating_wrench=mw,
        contact_method=r.string(d, "contact_method", p, s.contact_method, CONTACT_METHODS),
        safety_factor=r.qty(d, "safety_factor", p, DIMENSIONLESS, s.safety_factor,
                            positive=True, limit=limits.SAFETY_FACTOR),
        element_size=r.qty(d, "element_size", p, LENGTH, None, positive=True,
                           limit=limits.ELEMENT_SIZE),
        twists=r.integer(d, "twists", p, s.twists, minimum=50, limit=limits.TWISTS),
        ls_vertices=r.integer(d, "ls_vertices", p, s.ls_vertices, minimum=12,
                              limit=limits.LS_VERTICES),
        motion=motion,
        verify=r.boolean(d, "verify", p, s.verify))


def _read_plug(r: TableReader, data: dict, p: str) -> Plug:
    d = r.table(data, p, {"name", "mesh", "mesh_unit", "cci", "surface_pairs", "mass",
                          "center_of_mass", "permissible_pressure"}, {"name", "mesh"})
    name = r.string(d, "name", p)
    unit = _mesh_unit(r, d, p)
    mesh = r.file_path(d, "mesh", p, MESH_SUFFIXES)
    cci = r.pose(d["cci"], f"{p}.cci") if "cci" in d else None  # None: from the mesh, later
    pairs = []
    for i, sp in enumerate(array(r, d, "surface_pairs", p)):
        pairs.append(_read_pair(r, sp, f"{p}.surface_pairs[{i}]"))
    names = [sp.name for sp in pairs]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise r.err(f"{p}.surface_pairs[{i}].name", f"duplicate surface pair name {n!r}")
    return Plug(name, mesh, unit, cci, tuple(pairs),
                mass=r.qty(d, "mass", p, MASS, limit=limits.PLUG_MASS),
                center_of_mass=r.vec(d, "center_of_mass", p, LENGTH, 3,
                                     limit=limits.POSITION),
                permissible_pressure=r.qty(d, "permissible_pressure", p, PRESSURE,
                                           limit=limits.PERMISSIBLE_PRESSURE))


def _mesh_unit(r: TableReader, d: dict, p: str) -> str:
    """The length unit of a mesh's coordinates (an empty text is refused, not taken as m)."""
    unit = r.string(d, "mesh_unit", p, "m")
    if not unit.strip():
        raise r.err(f"{p}.mesh_unit", "empty unit; give the unit the mesh is drawn in "
                    "(e.g. \"mm\" or \"m\")")
    try:
        scale = parse_quantity(f"1 {unit}", LENGTH)
    except InputError:
        raise r.err(f"{p}.mesh_unit", f"{unit!r} is not a length unit") from None
    why = limits.MESH_SCALE.violation(scale)
    if why:
        raise r.err(f"{p}.mesh_unit", f"{unit!r} is not a length unit for a mesh ({why})")
    return unit


def _read_pair(r: TableReader, data: dict, p: str) -> SurfacePair:
    d = r.table(data, p, {"name", "jaw_a", "jaw_b", "jaw_a_faces", "jaw_b_faces",
                          "grasp_axis", "approach", "finger_length", "friction"}, {"name"})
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
            if max(faces) > limits.MAX_FACE_INDEX:
                raise r.err(f"{p}.{jaw}_faces", f"face index {max(faces)} is beyond any mesh "
                            f"(at most {limits.MAX_FACE_INDEX})")
            jaws[f"{jaw}_faces"] = tuple(faces)
        else:
            jaws[jaw] = r.file_path(d, jaw, p, MESH_SUFFIXES)
    axis = _unit_vector(r, d, "grasp_axis", p)
    approach = _unit_vector(r, d, "approach", p)
    if approach is not None and axis is not None:
        try:
            check_approach(approach, axis, field=f"{p}.approach")
        except InputError as exc:
            raise exc.with_context(file=r.file) from None
    return SurfacePair(name=r.string(d, "name", p), grasp_axis=axis, approach=approach,
                       finger_length=r.qty(d, "finger_length", p, LENGTH,
                                           limit=limits.FINGER_LENGTH),
                       friction=_pair_friction(r, d, p), **jaws)


def _pair_friction(r: TableReader, d: dict, p: str) -> tuple[float, float] | None:
    """A pair's own Coulomb coefficient: one number for both jaws, or [jaw A, jaw B]."""
    if "friction" not in d:
        return None
    if isinstance(d["friction"], list):
        mu = r.vec(d, "friction", p, DIMENSIONLESS, 2, limit=limits.FRICTION)
    else:
        mu = (r.qty(d, "friction", p, DIMENSIONLESS, limit=limits.FRICTION),) * 2
    return (float(mu[0]), float(mu[1]))


def _unit_vector(r: TableReader, d: dict, key: str, p: str
                 ) -> tuple[float, float, float] | None:
    """An EC direction, normalised; a zero or huge vector is refused."""
    if key not in d:
        return None
    a = np.array(r.vec(d, key, p, DIMENSIONLESS, 3, limit=limits.DIRECTION))
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise r.err(f"{p}.{key}", f"the {key.replace('_', ' ')} has zero length")
    return tuple(float(v) for v in a / n)


def check_approach(approach, grasp_axis, *, field: str) -> None:
    """Refuse an ``approach`` not perpendicular to ``grasp_axis`` within ±1° (SPEC 7.2).

    Both are EC unit vectors. Called by the reader when the axis is explicit, and by
    whoever derives the axis from the patches otherwise.
    """
    cos = abs(float(np.dot(approach, grasp_axis)))
    angle = 90.0 - float(np.degrees(np.arccos(min(cos, 1.0))))
    if angle > limits.APPROACH_TOLERANCE_DEG:
        raise InputError(f"approach is {angle:.3g}° off perpendicular to the grasp axis "
                         f"(allowed ±{limits.APPROACH_TOLERANCE_DEG:g}°)", field=field)


def _read_end(r: TableReader, data: Any, p: str) -> EndSpec:
    d = r.table(data, p, {"supply", "mating", "removal_height", "pre_pose_distance"},
                {"supply", "mating"})
    e = EndSpec(PoseSpec(), PoseSpec())
    return EndSpec(r.pose(d["supply"], f"{p}.supply"), r.pose(d["mating"], f"{p}.mating"),
                   r.qty(d, "removal_height", p, LENGTH, e.removal_height, nonneg=True,
                         limit=limits.APPROACH_DISTANCE),
                   r.qty(d, "pre_pose_distance", p, LENGTH, e.pre_pose_distance, nonneg=True,
                         limit=limits.APPROACH_DISTANCE))


def _read_cable(r: TableReader, data: dict, p: str, plugs: tuple[Plug, ...], lib: CableLibrary,
                settings: Settings) -> Cable:
    keys = {"name", "type", "length", "plug_a", "plug_b", "end_a", "end_b", "delays",
            "waypoints", "wrench_table", "trajectory", *PARAMETERS}
    d = r.table(data, p, keys, {"name", "length"})
    name = r.string(d, "name", p)
    length = r.qty(d, "length", p, LENGTH, positive=True, limit=limits.CABLE_LENGTH)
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
            v = r.qty(d, key, p, dim, positive=True, limit=PARAMETER_LIMITS[key])
            params[key] = v
            overrides.append((key, v))
        elif key in params:
            why = PARAMETER_LIMITS[key].violation(params[key])
            if why:
                raise r.err(f"{p}.type", f"library type {ctype!r}: {key} {why}")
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
    free_b = _free_end_b(r, d, p)
    if free_b and d.get("plug_b") is not None:
        # plug B dangles on the free end: a dead load on the rod (its weight at its centre
        # of mass), so it needs a mass; no gripper holds it (its surface pairs are unused)
        i_b = plug_names.index(d["plug_b"])
        if not plugs[i_b].mass:
            raise r.err(f"{p}.plug_b", f'end B is free ({p}.end_b = "free"), so plug '
                        f"{d['plug_b']!r} hangs on it as a dead weight, which needs its mass: "
                        f"give plugs[{i_b}].mass (and optionally center_of_mass, EC frame; "
                        "default the mesh's) or remove plug_b")
    if free_b and not any(abs(g) > 0.0 for g in settings.gravity):
        r.warn(f"{p}.end_b", "end B is free and settings.gravity is zero: the cable exerts "
               "no wrench on plug a (only the mating wrench loads it)")
    clamped_b = "end_b" in d and not free_b
    if clamped_b and "end_a" not in d:
        raise r.err(f"{p}.end_b", "end_b needs end_a: an automatic trajectory gives both "
                    "ends ([cables.end_a] and [cables.end_b])")
    kinds = [k for k in ("end_a", "waypoints", "wrench_table") if k in d]
    if len(kinds) != 1 or (kinds == ["end_a"] and not clamped_b and not free_b):
        raise r.err(p, "give the trajectory exactly one way: end_a + end_b (automatic; "
                    'end_b = "free" for a free end B), [[waypoints]] (explicit) or '
                    "wrench_table (measured wrenches)"
                    + (f"; found {', '.join(kinds)}" if kinds else ""))
    end_a = end_b = None
    waypoints: tuple[ExplicitWaypoint, ...] = ()
    table = None
    if "end_a" in d:
        end_a = _read_end(r, d["end_a"], f"{p}.end_a")
        end_b = None if free_b else _read_end(r, d["end_b"], f"{p}.end_b")
    elif "waypoints" in d:
        wps = []
        for i, w in enumerate(array(r, d, "waypoints", p)):
            wp = f"{p}.waypoints[{i}]"
            w = r.table(w, wp, {"end_a", "end_b"}, {"end_a"} if free_b else {"end_a", "end_b"})
            if free_b and "end_b" in w:
                raise r.err(f"{wp}.end_b", f'end B is free ({p}.end_b = "free"): a waypoint '
                            "gives only end_a")
            wps.append(ExplicitWaypoint(r.pose(w["end_a"], f"{wp}.end_a"),
                                        None if free_b else r.pose(w["end_b"], f"{wp}.end_b")))
        if len(wps) < 1:
            raise r.err(f"{p}.waypoints", "needs at least one waypoint")
        if len(wps) > limits.WAYPOINTS.hi:
            raise r.err(f"{p}.waypoints", f"{len(wps)} waypoints; at most "
                        f"{limits.WAYPOINTS.hi:g}")
        waypoints = tuple(wps)
    else:
        table = r.file_path(d, "wrench_table", p, (".csv",))
        rows = read_wrench_table(table, field=f"{p}.wrench_table")
        if free_b and d.get("plug_b") is not None:
            raise r.err(f"{p}.plug_b", f'end B is free ({p}.end_b = "free") and the wrenches '
                        "are measured (wrench_table): a plug dangling on end B is already in "
                        "gripper a's measured rows; remove plug_b")
        for g, key in (("a", "plug_a"), ("b", "plug_b")):
            if d.get(key) is not None and not any(k[1] == g for k in rows):
                raise InputError(f"no rows for gripper {g}, whose end has plug "
                                 f"{d[key]!r} ({p}.{key})", file=table,
                                 field=f"{p}.wrench_table")
        if free_b and any(k[1] == "b" for k in rows):
            raise InputError(f'rows for gripper b, but end B is free ({p}.end_b = "free")',
                             file=table, field=f"{p}.wrench_table")
    if "delays" in d and end_a is None:
        raise r.err(f"{p}.delays", "delays adapt automatic trajectories; this cable has none")
    delays = _read_delays(r, d, p, settings)
    for i, dl in enumerate(delays):
        if free_b and dl.gripper == "b":
            raise r.err(f"{p}.delays[{i}].gripper", f'end B is free ({p}.end_b = "free"): '
                        "there is no gripper b to delay")
    if free_b and "trajectory" in d:
        raise r.err(f"{p}.trajectory", f'end B is free ({p}.end_b = "free"): the trajectory '
                    "options shape the transfer of two plugs; a single plug follows the "
                    "paper's straight automatic trajectory")
    return Cable(name=name, length=length, type=ctype, overrides=tuple(overrides),
                 plug_a=d.get("plug_a"), plug_b=d.get("plug_b"), end_a=end_a, end_b=end_b,
                 delays=delays, waypoints=waypoints, wrench_table=table,
                 trajectory=_read_trajectory(r, d, p, end_a is not None),
                 parameters=params, free_end_b=free_b)


def _free_end_b(r: TableReader, d: dict, p: str) -> bool:
    """``end_b = "free"`` (one-sided grasp); any other text there, or a free end A, is
    refused by name."""
    for key in ("end_a", "end_b"):
        v = d.get(key)
        if isinstance(v, dict) or v is None:
            continue
        if key == "end_a" and v == FREE_END:
            raise r.err(f"{p}.end_a", 'only end B can be free (the rod is clamped at end A, '
                        's = 0): swap the ends, end_a = the carried end, end_b = "free"')
        if key == "end_b" and v == FREE_END:
            return True
        alt = ' or "free"' if key == "end_b" else ""
        raise r.err(f"{p}.{key}", f"expected a table (supply, mating){alt}, got {_short(v)}")
    return False


def _read_trajectory(r: TableReader, d: dict, p: str, automatic: bool) -> TrajectoryPlan:
    """``[cables.trajectory]``: options of the automatic trajectory (docs/trajectories.md)."""
    if "trajectory" not in d:
        return TrajectoryPlan()
    tp = f"{p}.trajectory"
    if not automatic:
        raise r.err(tp, "trajectory options adapt automatic trajectories; this cable has none")
    t = r.table(d["trajectory"], tp, {"kind", "transfer_time_scale", "relax_exponent",
                                      "end_a", "end_b"})
    dflt, e0 = TrajectoryPlan(), EndPlan()
    ends = []
    for key in ("end_a", "end_b"):
        ep = f"{tp}.{key}"
        e = r.table(t.get(key, {}), ep, {"via_height", "via_lateral", "rotation_start",
                                         "rotation_end"})
        ends.append(EndPlan(*(r.qty(e, k, ep, dim, getattr(e0, k)) for k, dim in (
            ("via_height", LENGTH), ("via_lateral", LENGTH),
            ("rotation_start", DIMENSIONLESS), ("rotation_end", DIMENSIONLESS)))))
    plan = TrajectoryPlan(r.string(t, "kind", tp, dflt.kind, choices=KINDS),
                          r.qty(t, "transfer_time_scale", tp, DIMENSIONLESS,
                                dflt.transfer_time_scale),
                          r.qty(t, "relax_exponent", tp, DIMENSIONLESS, dflt.relax_exponent),
                          *ends)
    try:
        plan.check()
    except InputError as exc:
        raise r.err(f"{tp}.{exc.field}", exc.reason) from None
    return plan


def _read_delays(r: TableReader, d: dict, p: str, settings: Settings) -> tuple[Delay, ...]:
    """``[[cables.delays]]``: within 1…waypoints, and one gripper's ranges never overlap."""
    delays: list[Delay] = []
    for i, dl in enumerate(array(r, d, "delays", p)):
        dp = f"{p}.delays[{i}]"
        dd = r.table(dl, dp, {"gripper", "from_waypoint", "to_waypoint", "delay"},
                     {"gripper", "from_waypoint", "to_waypoint", "delay"})
        delay = Delay(r.string(dd, "gripper", dp, choices=("a", "b")),
                      r.integer(dd, "from_waypoint", dp, minimum=1),
                      r.integer(dd, "to_waypoint", dp, minimum=1),
                      r.qty(dd, "delay", dp, TIME, nonneg=True, limit=limits.DELAY))
        if delay.to_waypoint < delay.from_waypoint:
            raise r.err(f"{dp}.to_waypoint", f"to_waypoint ({delay.to_waypoint}) is before "
                        f"from_waypoint ({delay.from_waypoint})")
        if delay.to_waypoint > settings.waypoints:
            raise r.err(f"{dp}.to_waypoint", f"waypoint {delay.to_waypoint} is beyond the "
                        f"last waypoint ({settings.waypoints})")
        for j, other in enumerate(delays):
            if (other.gripper == delay.gripper and delay.from_waypoint <= other.to_waypoint
                    and other.from_waypoint <= delay.to_waypoint):
                raise r.err(f"{dp}.from_waypoint", f"cable {d.get('name')!r}: waypoints "
                            f"{delay.from_waypoint}–{delay.to_waypoint} of gripper "
                            f"{delay.gripper!r} overlap {p}.delays[{j}] "
                            f"({other.from_waypoint}–{other.to_waypoint})")
        delays.append(delay)
    return tuple(delays)


def _read_scene(r: TableReader, data: dict, p: str) -> SceneObject:
    d = r.table(data, p, {"name", "mesh", "mesh_unit", "color"}, {"name", "mesh"})
    unit = _mesh_unit(r, d, p)
    return SceneObject(r.string(d, "name", p), r.file_path(d, "mesh", p, MESH_SUFFIXES), unit,
                       r.string(d, "color", p))

