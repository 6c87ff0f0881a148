"""Writing scenarios as TOML (SPEC section 5), paths relative to the file, atomically.

Quantities are written as the shortest decimal that reads back to the very same float
(:func:`quantity_text`), in the unit among a few natural ones for the dimension that needs
the fewest digits — so "350 mm" typed into a metre field is saved as ``"350 mm"``, not
``"0.35000000000000003 m"`` — and, for a value that changed in an existing file, in the
unit the file already used when that is as short. Long integer arrays (face indices) are
written compactly, many per line (:data:`ARRAY_WIDTH`).
"""

from __future__ import annotations

import glob
import math
import os
import re
import stat
import tempfile
import time
import tomllib
from collections.abc import Mapping, MutableMapping
from functools import lru_cache
from pathlib import Path
from typing import Any

import tomli_w
import tomlkit

from solver.errors import InputError
from solver.library import DISPLAY_UNITS
from solver.scenario.model import (
    FREE_END,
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
from solver.units import (
    ACCELERATION,
    ANGLE,
    ANGULAR_VELOCITY,
    BENDING_STIFFNESS,
    FORCE,
    LENGTH,
    LINEAR_DENSITY,
    MASS,
    PRESSURE,
    TIME,
    TORQUE,
    VELOCITY,
    Dimension,
    format_quantity,
    parse_quantity,
    same_quantity,
)

#: Per unit the writer formats in (the display unit, first), its dimension and the units a
#: value may be written in instead when that needs fewer significant digits (in this
#: order of preference on a tie). Only units a metric user types; never inches.
UNIT_CHOICES: dict[str, tuple[Dimension, tuple[str, ...]]] = {
    "m": (LENGTH, ("m", "mm", "cm")),
    "mm": (LENGTH, ("mm", "m", "cm", "um")),
    "m/s": (VELOCITY, ("m/s", "mm/s")),
    "deg/s": (ANGULAR_VELOCITY, ("deg/s", "rad/s")),
    "deg": (ANGLE, ("deg", "rad")),
    "N": (FORCE, ("N", "kN", "mN")),
    "MN": (FORCE, ("MN", "kN", "N")),
    "N*m": (TORQUE, ("N*m", "N*mm")),
    "N*m^2": (BENDING_STIFFNESS, ("N*m^2", "N*mm^2")),
    "kg/m": (LINEAR_DENSITY, ("kg/m", "g/m")),
    "kg": (MASS, ("kg", "g")),
    "MPa": (PRESSURE, ("MPa", "kPa", "Pa", "GPa")),
    "s": (TIME, ("s", "ms")),
    "m/s^2": (ACCELERATION, ("m/s^2", "mm/s^2")),
}
ARRAY_WIDTH = 88  # characters per line of a long integer array (face indices)
_QUANTITY = re.compile(r"\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*(\S.*?)\s*")


def _significant(number: str) -> int:
    """Significant digits of a decimal text ("350" → 2, "0.001" → 1, "1.25e-05" → 3)."""
    return len(number.split("e")[0].lstrip("-").replace(".", "").strip("0")) or 1


@lru_cache(maxsize=4096)
def _unit_factor(unit: str, si_unit: str) -> float:
    return parse_quantity(f"1 {unit}", Dimension("", si_unit)) if si_unit else 1.0


def _shortest_in(value_si: float, unit: str, dim: Dimension, limit: int) -> str | None:
    """The decimal text (no unit) with the fewest significant digits (≤ ``limit``) whose
    value times the unit's SI factor is exactly ``value_si`` (what pint's conversion
    computes; the caller confirms the winner through the reader's parser), or None."""
    factor = _unit_factor(unit, dim.si_unit)
    mag = value_si / factor
    for digits in range(1, limit + 1):
        x = float(f"{mag:.{digits - 1}e}")
        if x * factor == value_si:
            return repr(x).removesuffix(".0")
    return None


@lru_cache(maxsize=8192)
def quantity_text(value_si: float, unit: str, prefer: str | None = None) -> str:
    """``value_si`` (SI) as a quantity text that reads back to the very same float.

    Among ``prefer`` (e.g. the unit an existing file used), ``unit`` and its alternatives
    in :data:`UNIT_CHOICES`, the one needing the fewest significant digits wins (ties: in
    that order); within a unit, the shortest decimal. Every text is confirmed through
    the scenario reader's own parser; where none reads back exactly,
    :func:`solver.units.format_quantity` (neighbouring floats, then SI) is used.
    """
    value_si = float(value_si)
    dim, choices = UNIT_CHOICES[unit]
    if prefer is not None and prefer not in choices:
        try:
            _unit_factor(prefer, dim.si_unit)
            choices = (prefer, *choices)
        except InputError:  # not a unit of this dimension: ignore the hint
            pass
    elif prefer is not None:
        choices = (prefer, *(u for u in choices if u != prefer))
    if value_si == 0.0:
        return f"0 {choices[0]}"
    if math.isfinite(value_si):
        found = []
        for order, u in enumerate(choices):
            text = _shortest_in(value_si, u, dim, 17)
            if text is not None:
                found.append((_significant(text), order, f"{text} {u}"))
        for *_, text in sorted(found):
            if parse_quantity(text, dim) == value_si:
                return text
    return format_quantity(value_si, unit)


def unit_of(text: str) -> str | None:
    """The unit of a quantity text as typed ("350 mm" → "mm"), None for a bare number or
    a text that is not one number and a unit."""
    m = _QUANTITY.fullmatch(text)
    return m.group(1) if m else None


class Typed(str):
    """A quantity text in the unit the user typed (kept as is when merged into a file)."""

    __slots__ = ()


def _respell(new: str, unit: str | None) -> str:
    """The quantity text ``new`` again, in ``unit`` when that is as short (else as
    short as possible): the unit the user typed or the file used. ``new`` unchanged
    where it is not one of the writer's texts."""
    m_new = _QUANTITY.fullmatch(new)
    if unit is None or not m_new or m_new.group(1) not in _DIMENSION_OF:
        return new
    dim = _DIMENSION_OF[m_new.group(1)]
    try:
        value = parse_quantity(new, dim)
    except InputError:  # not one of ours: keep it
        return new
    display = next(k for k, (d, _) in UNIT_CHOICES.items() if d == dim)
    return quantity_text(value, display, unit)


def _apply_units(obj: Any, units: Mapping[str, str], path: str = "") -> Any:
    """``obj`` (a TOML document as dicts) with the quantities at the key paths of
    ``units`` ("cables[0].length", "settings.motion.transfer_speed", "settings.gravity[2]";
    a vector's own path covers its components) respelled in those units, marked :class:`Typed`."""
    if isinstance(obj, dict):
        return {k: _apply_units(v, units, f"{path}.{k}" if path else k)
                for k, v in obj.items()}
    if isinstance(obj, list) and obj and all(isinstance(v, dict) for v in obj):
        return [_apply_units(v, units, f"{path}[{i}]") for i, v in enumerate(obj)]
    if isinstance(obj, list) and all(isinstance(v, str) for v in obj):
        out = []
        for i, v in enumerate(obj):  # a component's own unit, else the vector's
            unit = units.get(f"{path}[{i}]", units.get(path))
            out.append(v if unit is None else Typed(_respell(v, unit)))
        return out
    unit = units.get(path)
    if isinstance(obj, str) and unit is not None:
        return Typed(_respell(obj, unit))
    return obj


_DIMENSION_OF = {u: dim for dim, units in UNIT_CHOICES.values() for u in units}


def scenario_to_dict(sc: Scenario, base: Path, units: Mapping[str, str] | None = None
                     ) -> dict:
    """The TOML document of a scenario, paths relative to ``base`` (the file's folder).

    ``units``: the unit the user typed per key path (see :func:`_apply_units`); those
    quantities are written in it where that is as short as any other unit.
    """
    out = _scenario_dict(sc, base)
    return _apply_units(out, units) if units else out


def _scenario_dict(sc: Scenario, base: Path) -> dict:
    s = sc.settings
    d = Settings()
    settings: dict[str, Any] = {
        "waypoints": s.waypoints, "elements": s.elements,
        "gravity": [quantity_text(v, "m/s^2") for v in s.gravity],
        "friction": s.friction, "pressure": s.pressure,
        "mating_wrench": [quantity_text(v, "N") for v in s.mating_wrench[:3]]
        + [quantity_text(v, "N*m") for v in s.mating_wrench[3:]],
        "contact_method": s.contact_method, "safety_factor": s.safety_factor,
        "twists": s.twists, "ls_vertices": s.ls_vertices,
    }
    if s.verify:
        settings["verify"] = True
    if s.element_size is not None:
        settings["element_size"] = quantity_text(s.element_size, "mm")
    if s.motion != d.motion:
        m = s.motion
        settings["motion"] = {
            "removal_speed": quantity_text(m.removal_speed, "m/s"),
            "transfer_speed": quantity_text(m.transfer_speed, "m/s"),
            "rotation_speed": quantity_text(m.rotation_speed, "deg/s"),
            "mating_speed": quantity_text(m.mating_speed, "m/s"),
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
        d["robot_acceleration"] = quantity_text(sel.robot_acceleration, "m/s^2")
    return d


def _rel(path: Path, base: Path) -> str:
    return Path(os.path.relpath(path, base)).as_posix()


def _pose_dict(ps: PoseSpec) -> dict:
    d: dict[str, Any] = {"position": [quantity_text(v, "m") for v in ps.position]}
    if ps.quat_wxyz is not None:
        d["quat_wxyz"] = [float(v) for v in ps.quat_wxyz]
    else:
        d["rpy"] = [quantity_text(v, "deg") for v in (ps.rpy or (0.0, 0.0, 0.0))]
    return d


def _plug_dict(p: Plug, base: Path) -> dict:
    d: dict[str, Any] = {"name": p.name, "mesh": _rel(p.mesh, base), "mesh_unit": p.mesh_unit}
    if p.cci is not None:  # None: the default from the mesh, which needs no key
        d["cci"] = _pose_dict(p.cci)
    if p.mass is not None:
        d["mass"] = quantity_text(p.mass, "kg")
    if p.center_of_mass is not None:
        d["center_of_mass"] = [quantity_text(v, "mm") for v in p.center_of_mass]
    if p.permissible_pressure is not None:
        d["permissible_pressure"] = quantity_text(p.permissible_pressure, "MPa")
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
            e["finger_length"] = quantity_text(sp.finger_length, "mm")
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
        d[key] = quantity_text(v, DISPLAY_UNITS[key])
    d["length"] = quantity_text(c.length, "m")
    for key in ("plug_a", "plug_b"):
        if getattr(c, key) is not None:
            d[key] = getattr(c, key)
    for key in ("end_a", "end_b"):
        e: EndSpec | None = getattr(c, key)
        if e is not None:
            d[key] = {"supply": _pose_dict(e.supply), "mating": _pose_dict(e.mating),
                      "removal_height": quantity_text(e.removal_height, "mm"),
                      "pre_pose_distance": quantity_text(e.pre_pose_distance, "mm")}
    if c.free_end_b:
        d["end_b"] = FREE_END
    if c.waypoints:
        d["waypoints"] = [{k: _pose_dict(getattr(w, k)) for k in ("end_a", "end_b")
                           if getattr(w, k) is not None} for w in c.waypoints]
    if c.wrench_table is not None:
        d["wrench_table"] = _rel(c.wrench_table, base)
    if c.delays:
        d["delays"] = [{"gripper": dl.gripper, "from_waypoint": dl.from_waypoint,
                        "to_waypoint": dl.to_waypoint, "delay": quantity_text(dl.delay, "s")}
                       for dl in c.delays]
    if not c.trajectory.is_default:
        d["trajectory"] = _trajectory_dict(c.trajectory)
    return d


def _trajectory_dict(t: TrajectoryPlan) -> dict:
    """``[cables.trajectory]``: every option of a non-default plan, floats exact."""
    d: dict[str, Any] = {"kind": t.kind, "transfer_time_scale": t.transfer_time_scale,
                         "relax_exponent": t.relax_exponent}
    for key, e in (("end_a", t.end_a), ("end_b", t.end_b)):
        d[key] = {"via_height": quantity_text(e.via_height, "mm"),
                  "via_lateral": quantity_text(e.via_lateral, "mm"),
                  "rotation_start": e.rotation_start, "rotation_end": e.rotation_end}
    return d


def dumps_scenario(sc: Scenario, base: Path, units: Mapping[str, str] | None = None) -> str:
    """The scenario as TOML text (a fresh document), paths relative to ``base``;
    ``units`` as in :func:`scenario_to_dict`."""
    return document_text(scenario_to_dict(sc, base, units))


def document_text(new: dict) -> str:
    """``new`` as a fresh TOML document: arrays of numbers or texts on one line when they
    fit in :data:`ARRAY_WIDTH`, long ones (face indices) wrapped compactly.

    tomli_w writes the document (fast: autosave runs it in the GUI thread), one array
    element per line; those arrays are then joined. Checked to read back as exactly
    ``new``; tomli_w's plain form where it would not.
    """
    plain = tomli_w.dumps(new)
    text = _ARRAY.sub(_join_array, plain)
    try:
        same = _equal(tomllib.loads(text), new)
    except (tomllib.TOMLDecodeError, RecursionError):
        same = False
    return text if same else plain


#: An array of scalars as tomli_w writes it: ``key = [`` then one ``    item,`` per line
#: (strings on one line, escaped), then ``]``.
_ARRAY = re.compile(r"^(?P<head>[^\n]* = )\[\n(?P<body>(?:    [^\n]*,\n)+)\]$", re.M)


def _join_array(m: re.Match) -> str:
    items = [ln[4:-1] for ln in m.group("body").splitlines()]
    one = f"{m.group('head')}[{', '.join(items)}]"
    if len(one) <= ARRAY_WIDTH or any(not _SCALAR_INT.fullmatch(i) for i in items):
        return one
    return m.group("head") + _wrapped(items)


_SCALAR_INT = re.compile(r"-?\d+")


def _wrapped(items: list[str]) -> str:
    """``[`` + the items, as many per line as fit in :data:`ARRAY_WIDTH`, + ``]``."""
    lines, line = [], "   "
    for word in items:
        word = f" {word},"
        if len(line) + len(word) > ARRAY_WIDTH:
            lines.append(line)
            line = "   "
        line += word
    lines.append(line)
    return "[\n" + "\n".join(lines) + "\n]"


def save_scenario(sc: Scenario, path: str | Path, *, backup: bool = True,
                  units: Mapping[str, str] | None = None) -> Path:
    """Write the scenario atomically; keep the previous file as ``<name>.toml.bak``.

    Where the file exists, its comments, key order and the spelling of unchanged values
    are kept (the new values are merged into the user's document). Returns the path
    written. The document is built completely before anything on disk is touched, so a
    failure never leaves a half-written or lost file. ``units``: the unit the user typed
    per key path (:func:`scenario_to_dict`); a changed value without one is written in
    the unit the file used for it, where that is as short.
    """
    target = Path(path).resolve()
    text = merged_text(target, scenario_to_dict(sc, target.parent, units))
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
        return document_text(new)  # tomlkit's ParseError is a ValueError
    try:
        _merge(doc, new)
        text = tomlkit.dumps(doc)
        same = _equal(tomllib.loads(text), new)
    except (tomllib.TOMLDecodeError, RecursionError, ValueError, TypeError):
        same = False  # a structure the merge cannot express in the user's document
    return text if same else document_text(new)


def _equal(a: Any, b: Any) -> bool:
    """TOML values equal, quantities compared by their SI value ("0.30 m" == "0.3 m")."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, str) and isinstance(b, str):  # also Typed
        return a == b or same_quantity(a, b)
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
            value = _in_old_units(value, plain)
        old[key] = _item(value)


def _in_old_units(value: Any, old: Any) -> Any:
    """A changed quantity (or vector of them) in the units the file used before."""
    if isinstance(value, str) and isinstance(old, str) and not isinstance(value, Typed):
        return _respell(value, unit_of(old))
    if (isinstance(value, list) and isinstance(old, list) and len(value) == len(old)
            and all(isinstance(v, str) for v in value)):
        return [_respell(v, unit_of(o)) if isinstance(o, str) and not isinstance(v, Typed)
                else v for v, o in zip(value, old, strict=True)]
    return value


def _item(value: Any) -> Any:
    """A new value as a tomlkit item: tables and arrays of tables built key by key (so
    their own long integer arrays are compact too), long integer arrays wrapped."""
    if isinstance(value, dict):
        table = tomlkit.table()
        for k, v in value.items():
            table[k] = _item(v)
        return table
    if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        aot = tomlkit.aot()
        for v in value:
            aot.append(_item(v))
        return aot
    if (isinstance(value, list) and value
            and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
            and len(", ".join(map(str, value))) > ARRAY_WIDTH - 20):
        return compact_int_array(value)
    return value


def compact_int_array(values: list[int]) -> Any:
    """A tomlkit array of integers, as many per line as fit in :data:`ARRAY_WIDTH`::

        jaw_a_faces = [
            0, 1, 2, 3, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32,
            33, 34,
        ]
    """
    return tomlkit.parse("a = " + _wrapped([str(int(v)) for v in values]) + "\n")["a"]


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
