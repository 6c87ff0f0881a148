"""Gripper catalogue (SPEC 7.1): parallel two-jaw grippers, one TOML file per vendor/family.

Searched like the cable library (a later directory overrides a model of the same vendor
and name in an earlier one): the shipped ``resources/grippers``,
``~/.config/cablegrasp/grippers`` and every directory in ``$CABLEGRASP_GRIPPERS``
(``os.pathsep``-separated). Values are SI floats (N per jaw, m, N·m, kg); every value
keeps the source it came from (the file's ``source``, a model's, or the value's own).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from solver.errors import InputError
from solver.library import RESOURCES  # the shipped data: checkout, wheel or bundle
from solver.tomlfile import read_toml
from solver.units import FORCE, LENGTH, MASS, TORQUE, Dimension, format_quantity, parse_quantity

GRIPPER_SCHEMA = "cablegrasp.grippers/1"
ILLUSTRATIVE = "illustrative"

#: The values every model must give, with their dimensions.
REQUIRED: dict[str, Dimension] = {
    "grip_force": FORCE,
    "max_finger_length": LENGTH,
    "Fz_max": FORCE,
    "Mx_max": TORQUE,
    "My_max": TORQUE,
    "Mz_max": TORQUE,
    "mass": MASS,
}
MODEL_KEYS = {"model", "part_number", "source", "grip_force_curve", "note", *REQUIRED}
FILE_KEYS = {"schema", "vendor", "source", "description", "models"}


@dataclass(frozen=True)
class GripperModel:
    """One catalogue model; forces per jaw (N), lengths m, moments N·m, mass kg."""

    vendor: str
    model: str
    part_number: str
    grip_force: float            # per jaw, closing, at the reference finger length
    max_finger_length: float
    Fz_max: float
    Mx_max: float
    My_max: float
    Mz_max: float
    mass: float
    grip_force_curve: tuple[tuple[float, float], ...] = ()   # (finger length, grip force)
    sources: dict[str, str] = field(default_factory=dict, compare=False)
    file: Path | None = field(default=None, compare=False)

    @property
    def label(self) -> str:
        return f"{self.vendor} {self.model}"

    def grip_force_at(self, finger_length: float) -> float:
        """Grip force per jaw (N) at ``finger_length`` (m): the curve, linear in between
        and held at its end values outside it; without a curve the catalogue value."""
        if not self.grip_force_curve:
            return self.grip_force
        lengths, forces = zip(*self.grip_force_curve, strict=True)
        return float(np.interp(finger_length, lengths, forces))

    @property
    def illustrative(self) -> bool:
        return any(s == ILLUSTRATIVE for s in self.sources.values())


def default_dirs() -> list[Path]:
    dirs = [RESOURCES / "grippers", Path.home() / ".config" / "cablegrasp" / "grippers"]
    extra = os.environ.get("CABLEGRASP_GRIPPERS", "")
    dirs += [Path(p) for p in extra.split(os.pathsep) if p]
    return dirs


def _source(entry: dict, default: str, path: Path, where: str) -> str:
    src = entry.get("source", default)
    if not isinstance(src, str) or not src.strip():
        raise InputError(f"source must be a non-empty text (a datasheet reference or "
                         f"\"{ILLUSTRATIVE}\"), got {src!r}", file=path, field=f"{where}.source")
    return src.strip()


def _value(entry, key: str, dim: Dimension, path: Path, where: str, default_src: str
           ) -> tuple[float, str]:
    """A value given as ``"80 N"`` or ``{ value = "80 N", source = "…" }``."""
    field_ = f"{where}.{key}"
    src = default_src
    if isinstance(entry, dict):
        unknown = set(entry) - {"value", "source"}
        if unknown:
            raise InputError(f"unknown key {sorted(unknown)[0]!r}; allowed: value, source",
                             file=path, field=field_)
        if "value" not in entry:
            raise InputError("missing value", file=path, field=f"{field_}.value")
        src = _source(entry, default_src, path, field_)
        entry = entry["value"]
    v = parse_quantity(entry, dim, field=field_, file=str(path))
    if not (v > 0 and math.isfinite(v)):
        raise InputError(f"must be positive, got {entry!r}", file=path, field=field_)
    return v, src


def _curve(raw, path: Path, where: str) -> tuple[tuple[float, float], ...]:
    field_ = f"{where}.grip_force_curve"
    if not isinstance(raw, list) or len(raw) < 2:
        raise InputError("expected at least two [finger length, grip force] pairs",
                         file=path, field=field_)
    pts = []
    for i, pair in enumerate(raw):
        if not isinstance(pair, list) or len(pair) != 2:
            raise InputError("expected a [finger length, grip force] pair", file=path,
                             field=f"{field_}[{i}]")
        length = parse_quantity(pair[0], LENGTH, field=f"{field_}[{i}][0]", file=str(path))
        force = parse_quantity(pair[1], FORCE, field=f"{field_}[{i}][1]", file=str(path))
        if length < 0 or force < 0:
            raise InputError("finger length and grip force must not be negative", file=path,
                             field=f"{field_}[{i}]")
        if pts and length <= pts[-1][0]:
            raise InputError("finger lengths must increase along the curve", file=path,
                             field=f"{field_}[{i}][0]")
        pts.append((length, force))
    return tuple(pts)


def load_gripper_file(path: str | Path) -> list[GripperModel]:
    """Read one catalogue file; errors name the file, the key path and the reason."""
    path = Path(path)
    data = read_toml(path, "gripper catalogue file")
    unknown = set(data) - FILE_KEYS
    if unknown:
        raise InputError(f"unknown key {sorted(unknown)[0]!r}; allowed: "
                         f"{', '.join(sorted(FILE_KEYS))}", file=path, field=sorted(unknown)[0])
    if data.get("schema") != GRIPPER_SCHEMA:
        raise InputError(f"expected schema = \"{GRIPPER_SCHEMA}\", got {data.get('schema')!r}",
                         file=path, field="schema")
    vendor = data.get("vendor")
    if not isinstance(vendor, str) or not vendor.strip():
        raise InputError("missing or empty vendor", file=path, field="vendor")
    file_src = _source(data, "", path, "") if "source" in data else ""
    models = data.get("models")
    if not isinstance(models, list) or not models or not all(isinstance(m, dict)
                                                             for m in models):
        raise InputError("expected at least one [[models]] table", file=path, field="models")
    out: list[GripperModel] = []
    for i, m in enumerate(models):
        where = f"models[{i}]"
        bad = set(m) - MODEL_KEYS
        if bad:
            raise InputError(f"unknown key {sorted(bad)[0]!r}; allowed: "
                             f"{', '.join(sorted(MODEL_KEYS))}", file=path,
                             field=f"{where}.{sorted(bad)[0]}")
        name = m.get("model")
        if not isinstance(name, str) or not name.strip():
            raise InputError("missing or empty model name", file=path, field=f"{where}.model")
        part = m.get("part_number", "")
        if not isinstance(part, str):
            raise InputError(f"expected a text, got {part!r}", file=path,
                             field=f"{where}.part_number")
        model_src = _source(m, file_src, path, where) if "source" in m else file_src
        if not model_src:
            raise InputError(f"no source: give source = \"{ILLUSTRATIVE}\" or a datasheet "
                             "reference (file, model or value)", file=path,
                             field=f"{where}.source")
        values: dict[str, float] = {}
        sources: dict[str, str] = {}
        for key, dim in REQUIRED.items():
            if key not in m:
                raise InputError("missing required key", file=path, field=f"{where}.{key}")
            values[key], sources[key] = _value(m[key], key, dim, path, where, model_src)
        curve = _curve(m["grip_force_curve"], path, where) if "grip_force_curve" in m else ()
        if curve:
            sources["grip_force_curve"] = model_src
        out.append(GripperModel(vendor.strip(), name.strip(), part.strip(),
                                grip_force_curve=curve, sources=sources, file=path.resolve(),
                                **values))
    names = [m.model for m in out]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise InputError(f"duplicate model name {n!r}", file=path, field=f"models[{i}].model")
    return out


class Catalogue:
    """The gripper models of a set of files or search directories."""

    def __init__(self, models: list[GripperModel], files: list[Path]):
        self.models = list(models)
        self.files = list(files)

    @classmethod
    def from_dirs(cls, dirs: list[Path] | None = None) -> Catalogue:
        """Every ``*.toml`` in the search directories; later ones override (vendor, model)."""
        found: dict[tuple[str, str], GripperModel] = {}
        files = []
        for d in default_dirs() if dirs is None else dirs:
            if Path(d).is_dir():
                for p in sorted(Path(d).glob("*.toml")):
                    files.append(p.resolve())
                    for m in load_gripper_file(p):
                        found[(m.vendor, m.model)] = m
        return cls(list(found.values()), files)

    @classmethod
    def from_files(cls, files: list[Path]) -> Catalogue:
        models: list[GripperModel] = []
        for f in files:
            models += load_gripper_file(f)
        return cls(models, [Path(f).resolve() for f in files])

    @classmethod
    def from_choice(cls, choice, *, file: Path | None = None,
                    field: str = "selection.catalogue") -> Catalogue:
        """``"all"`` (the search directories) or one file / a list of files (paths)."""
        if choice is None or choice == "all":
            cat = cls.from_dirs()
            where = ", ".join(str(d) for d in default_dirs())
        else:
            paths = [Path(choice)] if isinstance(choice, str | Path) else [Path(c) for c in choice]
            for p in paths:
                if not p.is_file():
                    raise InputError(f"gripper catalogue file not found: {p}", file=file,
                                     field=field)
            cat = cls.from_files(paths)
            where = ", ".join(str(p) for p in paths)
        if not cat.models:
            raise InputError(f"the gripper catalogue is empty (looked in {where})", file=file,
                             field=field)
        return cat

    @property
    def illustrative(self) -> bool:
        return any(m.illustrative for m in self.models)

    def __len__(self) -> int:
        return len(self.models)


def display(value: float, unit: str, digits: int = 3) -> str:
    """``value`` (SI) in ``unit`` for messages, e.g. ``0.75 N*m``."""
    if unit in ("N", "N*m", "kg", ""):
        return f"{value:.{digits}g} {unit}".strip()
    return format_quantity(value, unit, digits, exact=False)
