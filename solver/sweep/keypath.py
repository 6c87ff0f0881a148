"""Key paths into a scenario's TOML document (SPEC 8.1) and setting a value there.

A key path is written as in the scenario file, segments joined by dots:

- ``settings.friction`` — a key of a table (added when the table lacks it: the scenario
  reader then decides whether it is a valid key, and suggests the nearest one if not);
- ``cables.EI1`` — an array of tables without a selector: every element (every cable);
- ``cables[cable 1].length`` — one element, by its ``name`` (or by 0-based index);
- ``settings.mating_wrench[2]`` — one element of a plain array;
- ``cables.end_a.mating.dz`` — a *pose offset* (sweep-only keys ``dx dy dz`` length,
  ``rx ry rz`` angle) added to the pose table it follows (``supply``, ``mating``,
  ``cci``, waypoint ends), expressed in that pose's own frame: the position moves by
  R·(dx, dy, dz), the orientation becomes R·Rx(rx)·Ry(ry)·Rz(rz) (in the order given).

`targets` resolves a path against the base document once (errors name the path and
suggest a close key); `set_value` writes one value into a copy of the document.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass

import numpy as np

from solver.units import ANGLE, DIMENSIONLESS, LENGTH, Dimension, parse_quantity, parse_vector

#: Sweep-only keys that add an offset to a pose, with their dimension.
POSE_OFFSETS: dict[str, Dimension] = {"dx": LENGTH, "dy": LENGTH, "dz": LENGTH,
                                      "rx": ANGLE, "ry": ANGLE, "rz": ANGLE}

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[([^\]]*)\])?")


class KeyPathError(ValueError):
    """A key path that does not resolve in the base scenario (message: the reason)."""


@dataclass(frozen=True)
class Segment:
    name: str
    selector: str | None = None  # the text between [ ], None without brackets

    def __str__(self) -> str:
        return self.name if self.selector is None else f"{self.name}[{self.selector}]"


@dataclass(frozen=True)
class Target:
    """One place a value goes: ``where`` = the address of the slot, as a tuple of
    dict keys / list indices from the document root, and the last key or index."""

    where: tuple
    key: str | int
    offset: str | None = None  # a POSE_OFFSETS name: ``where + (key,)`` is the pose table

    def label(self) -> str:
        parts = [*self.where, self.key] + ([self.offset] if self.offset else [])
        out = ""
        for p in parts:
            out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
        return out


def parse(path: str) -> tuple[Segment, ...]:
    """Split ``a.b[x].c`` into segments; raises KeyPathError on bad syntax."""
    if not isinstance(path, str) or not path.strip():
        raise KeyPathError("expected a key path such as 'settings.friction'")
    segs, pos = [], 0
    while True:
        m = _SEGMENT.match(path, pos)
        if m is None:
            raise KeyPathError(f"cannot read the key path {path!r} at character {pos + 1} "
                               "(segments are names, optionally with [name or index])")
        segs.append(Segment(m.group(1), m.group(2)))
        pos = m.end()
        if pos == len(path):
            return tuple(segs)
        if path[pos] != ".":
            raise KeyPathError(f"cannot read the key path {path!r} at character {pos + 1}")
        pos += 1


def _hint(word: str, choices) -> str:
    close = difflib.get_close_matches(word, sorted(map(str, choices)), n=1, cutoff=0.5)
    return f"; did you mean {close[0]!r}?" if close else ""


def targets(doc: dict, path: str) -> list[Target]:
    """Every slot ``path`` addresses in ``doc`` (at least one), or KeyPathError."""
    segs = parse(path)
    found = _resolve(doc, segs, (), broadcast=False)
    if not found:
        raise KeyPathError(f"{path!r} addresses nothing in the scenario")
    return found


def _resolve(node, segs: tuple[Segment, ...], where: tuple, *, broadcast: bool) -> list[Target]:
    seg, rest = segs[0], segs[1:]
    here = Target(where, seg.name).label()
    if not isinstance(node, dict):
        raise KeyPathError(f"{Target(where[:-1], where[-1]).label()} is not a table")
    if seg.name in POSE_OFFSETS and not rest and seg.selector is None:
        if "position" not in node:
            parent = Target(where[:-1], where[-1]).label() if where else "the scenario"
            raise KeyPathError(f"{seg.name!r} is a pose offset but {parent} is not a pose "
                               "(a table with position and rpy or quat_wxyz)")
        return [Target(where[:-1], where[-1], seg.name)]
    if seg.name not in node:
        if broadcast and rest:
            return []  # this element lacks the sub-table: the path applies to the others
        if seg.selector is not None or rest:
            if rest and seg.selector is None:  # a table the base omits (settings.motion)
                return _resolve({}, rest, (*where, seg.name), broadcast=broadcast)
            parent = Target(where[:-1], where[-1]).label() if where else "the scenario"
            raise KeyPathError(f"no key {seg.name!r} in {parent}" + _hint(seg.name, node))
        return [Target(where, seg.name)]  # a new key: the scenario reader validates it
    child = node[seg.name]
    if seg.selector is not None:
        if not isinstance(child, list):
            raise KeyPathError(f"{here} is not an array; [{seg.selector}] needs one")
        k = _select(child, seg.selector, here)
        if not rest:
            return [Target((*where, seg.name), k)]
        return _resolve(child[k], rest, (*where, seg.name, k), broadcast=broadcast)
    if not rest:
        return [Target(where, seg.name)]
    if isinstance(child, list) and child and all(isinstance(e, dict) for e in child):
        out = []
        for k, e in enumerate(child):
            out += _resolve(e, rest, (*where, seg.name, k), broadcast=True)
        if not out:
            raise KeyPathError(f"no element of {here} has {'.'.join(map(str, rest))}")
        return out
    return _resolve(child, rest, (*where, seg.name), broadcast=broadcast)


def _select(array: list, selector: str, here: str) -> int:
    names = [e.get("name") for e in array if isinstance(e, dict)]
    if selector in names:
        return names.index(selector)
    if re.fullmatch(r"\d+", selector.strip()):
        k = int(selector)
        if k < len(array):
            return k
        raise KeyPathError(f"{here}: index {k} is out of range ({len(array)} elements)")
    raise KeyPathError(f"no element named {selector!r} in {here.split('[')[0]}"
                       + (_hint(selector, [n for n in names if n]) or
                          f"; names: {', '.join(map(repr, names))}"))


def _slot(doc: dict, where: tuple):
    node = doc
    for k in where:
        if isinstance(node, dict) and k not in node:
            node[k] = {}
        node = node[k]
    return node


def set_value(doc: dict, target: Target, value) -> None:
    """Write ``value`` (a TOML value) at ``target`` in ``doc`` (modified in place)."""
    node = _slot(doc, target.where)
    if target.offset is None:
        node[target.key] = value
        return
    node[target.key] = offset_pose(node[target.key], target.offset, value,
                                   field=target.label())


def offset_pose(pose: dict, which: str, value, *, field: str) -> dict:
    """A pose table moved by one offset in its own frame (see the module docstring).

    A zero offset returns the table unchanged, so a variant at offset 0 is the base.
    """
    # here, not at the top: ``python -m solver check`` reaches this module (is it a sweep
    # file?) and would pay SciPy's spatial package (~0.5 s) for nothing
    from scipy.spatial.transform import Rotation

    dim = POSE_OFFSETS[which]
    amount = parse_quantity(value, dim, field=field, require_unit=dim is ANGLE)
    if amount == 0.0:
        return pose
    out = dict(pose)
    pos = np.array(parse_vector(pose["position"], LENGTH, 3, field=f"{field}.position"))
    if "quat_wxyz" in pose:
        w, x, y, z = parse_vector(pose["quat_wxyz"], DIMENSIONLESS, 4)
        rot = Rotation.from_quat([x, y, z, w])
    else:
        rot = Rotation.from_euler("xyz", parse_vector(pose.get("rpy", ["0 deg"] * 3), ANGLE, 3,
                                                      field=f"{field}.rpy",
                                                      require_unit=True))
    if dim is LENGTH:
        step = np.zeros(3)
        step["xyz".index(which[1])] = amount
        out["position"] = [f"{v!r} m" for v in (pos + rot.apply(step)).tolist()]
        return out
    axis = np.zeros(3)
    axis["xyz".index(which[1])] = amount
    rot = rot * Rotation.from_rotvec(axis)
    if "quat_wxyz" in pose:
        x, y, z, w = rot.as_quat().tolist()
        out["quat_wxyz"] = [w, x, y, z]
    else:
        out["rpy"] = [f"{v!r} deg" for v in rot.as_euler("xyz", degrees=True).tolist()]
    return out
