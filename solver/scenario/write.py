"""Writing scenarios as TOML (SPEC section 5), paths relative to the file, atomically."""

from __future__ import annotations

import glob
import os
import stat
import tempfile
import time
import tomllib
from collections.abc import MutableMapping
from pathlib import Path
from typing import Any

import tomli_w
import tomlkit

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
from solver.units import format_quantity, same_quantity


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
        if sp.friction is not None:
            e["friction"] = sp.friction[0] if sp.friction[0] == sp.friction[1] \
                else list(sp.friction)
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

    Where the file exists, its comments, key order and the spelling of unchanged values
    are kept (the new values are merged into the user's document). Returns the path
    written. The document is built completely before anything on disk is touched, so a
    failure never leaves a half-written or lost file.
    """
    target = Path(path).resolve()
    text = merged_text(target, scenario_to_dict(sc, target.parent))
    atomic_write(target, text.encode("utf-8"), backup=backup)
    return target


def merged_text(target: Path, new: dict) -> str:
    """``new`` as TOML, merged into the document at ``target`` when there is one.

    Falls back to a fresh document when the old one cannot be read or when the merge
    would not read back as exactly ``new``.
    """
    try:
        doc = tomlkit.parse(target.read_text(encoding="utf-8-sig"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return tomli_w.dumps(new)  # tomlkit's ParseError is a ValueError
    _merge(doc, new)
    text = tomlkit.dumps(doc)
    try:
        same = _equal(tomllib.loads(text), new)
    except (tomllib.TOMLDecodeError, RecursionError):
        same = False
    return text if same else tomli_w.dumps(new)


def _equal(a: Any, b: Any) -> bool:
    """TOML values equal, quantities compared by their SI value ("0.30 m" == "0.3 m")."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, str) and isinstance(b, str) and a != b:
        return same_quantity(a, b)
    return type(a) is type(b) and a == b


def _merge(old: MutableMapping, new: dict) -> None:
    """Make ``old`` (a tomlkit table) equal ``new``, touching only what differs."""
    for key in [k for k in old if k not in new]:
        del old[key]
    for key, value in new.items():
        if key in old:
            cur = old[key]
            if isinstance(value, dict) and isinstance(cur, MutableMapping):
                _merge(cur, value)
                continue
            if (isinstance(value, list) and isinstance(cur, list) and len(cur) == len(value)
                    and all(isinstance(v, dict) for v in value)
                    and all(isinstance(c, MutableMapping) for c in cur) and value):
                for c, v in zip(cur, value, strict=True):
                    _merge(c, v)
                continue
            plain = cur.unwrap() if hasattr(cur, "unwrap") else cur
            if _equal(plain, value):
                continue  # unchanged: keep the user's spelling and comments
        old[key] = value


ORPHAN_AGE_S = 60.0  # temporary files older than this belong to no running save


def atomic_write(target: Path, data: bytes, *, backup: bool = False) -> None:
    """Write ``data`` to ``target`` via a temporary file in the same folder + rename.

    The file keeps its permission bits (a new file gets the umask's); temporary files of
    earlier saves that were killed are removed.
    """
    target.parent.mkdir(parents=True, exist_ok=True)
    _remove_orphans(target)
    mode = _mode_for(target)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fchmod(fh.fileno(), mode)
            os.fsync(fh.fileno())
        if backup and target.exists():
            bak = target.with_name(target.name + ".bak")
            _copy(target, bak, mode)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _mode_for(target: Path) -> int:
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _remove_orphans(target: Path) -> None:
    now = time.time()
    for name in (target.name, target.name + ".bak"):
        for p in target.parent.glob(f".{glob.escape(name)}.*.tmp"):
            try:
                if now - p.stat().st_mtime > ORPHAN_AGE_S:
                    p.unlink()
            except OSError:
                pass


def _copy(src: Path, dst: Path, mode: int) -> None:
    data = src.read_bytes()
    fd, tmp = tempfile.mkstemp(prefix=f".{dst.name}.", suffix=".tmp", dir=dst.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            os.fchmod(fh.fileno(), mode)
        os.replace(tmp, dst)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
