"""Writing scenarios as TOML (SPEC section 5), paths relative to the file, atomically."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import tomli_w

from solver.library import DISPLAY_UNITS
from solver.scenario.model import (
    SCHEMA,
    Cable,
    EndSpec,
    Plug,
    PoseSpec,
    Scenario,
    Selection,
    Settings,
)
from solver.trajectory import TrajectoryPlan
from solver.units import format_quantity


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
    if sc.selection is not None:
        out["selection"] = _selection_dict(sc.selection, base)
    if sc.scene:
        out["scene"] = [{k: v for k, v in (("name", o.name), ("mesh", _rel(o.mesh, base)),
                                           ("mesh_unit", o.mesh_unit), ("color", o.color))
                         if v is not None} for o in sc.scene]
    return out


def _selection_dict(sel: Selection, base: Path) -> dict:
    d: dict[str, Any] = {"catalogue": sel.catalogue if isinstance(sel.catalogue, str)
                         else [_rel(f, base) for f in sel.catalogue]}
    if sel.safety_factor is not None:
        d["safety_factor"] = sel.safety_factor
    if sel.friction_min is not None:
        d["friction_min"] = sel.friction_min
    if sel.robot_acceleration is not None:
        d["robot_acceleration"] = format_quantity(sel.robot_acceleration, "m/s^2")
    return d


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
    d: dict[str, Any] = {"name": p.name, "mesh": _rel(p.mesh, base), "mesh_unit": p.mesh_unit}
    if p.cci is not None:  # None: the default from the mesh, which needs no key
        d["cci"] = _pose_dict(p.cci)
    if p.mass is not None:
        d["mass"] = format_quantity(p.mass, "kg")
    if p.center_of_mass is not None:
        d["center_of_mass"] = [format_quantity(v, "mm") for v in p.center_of_mass]
    if p.permissible_pressure is not None:
        d["permissible_pressure"] = format_quantity(p.permissible_pressure, "MPa")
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
        if sp.approach is not None:
            e["approach"] = list(sp.approach)
        if sp.finger_length is not None:
            e["finger_length"] = format_quantity(sp.finger_length, "mm")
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
    if not c.trajectory.is_default:
        d["trajectory"] = _trajectory_dict(c.trajectory)
    return d


def _trajectory_dict(t: TrajectoryPlan) -> dict:
    """``[cables.trajectory]``: every option of a non-default plan, floats exact."""
    d: dict[str, Any] = {"kind": t.kind, "transfer_time_scale": t.transfer_time_scale,
                         "relax_exponent": t.relax_exponent}
    for key, e in (("end_a", t.end_a), ("end_b", t.end_b)):
        d[key] = {"via_height": format_quantity(e.via_height, "mm"),
                  "via_lateral": format_quantity(e.via_lateral, "mm"),
                  "rotation_start": e.rotation_start, "rotation_end": e.rotation_end}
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


