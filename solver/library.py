"""Cable library: one TOML file per cable type, each value with unit and source.

Searched in order (a later directory overrides an earlier one of the same type name):
the shipped ``resources/cables`` (:data:`RESOURCES`), ``~/.config/cablegrasp/cables`` and
every directory in the ``CABLEGRASP_CABLES`` environment variable (``os.pathsep``-separated).
"""

from __future__ import annotations

import importlib.resources
import os
from dataclasses import dataclass, field
from pathlib import Path

from solver.errors import InputError
from solver.tomlfile import read_toml
from solver.units import (
    AREA,
    BENDING_STIFFNESS,
    FORCE,
    LENGTH,
    LINEAR_DENSITY,
    Dimension,
    parse_quantity,
)


def _resources() -> Path:
    """The shipped data folder: ``solver/resources`` inside an installed package (package
    data, found through importlib.resources), else ``resources/`` beside the ``solver``
    package (a source checkout, the frozen desktop bundle). ``SAMPLES`` lies beside it."""
    installed = importlib.resources.files("solver") / "resources"
    if isinstance(installed, Path) and installed.is_dir():
        return installed
    return Path(__file__).resolve().parent.parent / "resources"


RESOURCES = _resources()
SAMPLES = RESOURCES.parent / "samples"
CABLE_SCHEMA = "cablegrasp.cable/1"
VALID_SOURCES = ("measured", "datasheet", "estimate")

#: The effective rod parameters of a cable (SPEC / paper table 1) and their dimensions.
PARAMETERS: dict[str, Dimension] = {
    "EA": FORCE,
    "EI1": BENDING_STIFFNESS,
    "EI2": BENDING_STIFFNESS,
    "GJ": BENDING_STIFFNESS,
    "rho_L": LINEAR_DENSITY,
}
#: Display units used when writing these parameters.
DISPLAY_UNITS = {"EA": "MN", "EI1": "N*m^2", "EI2": "N*m^2", "GJ": "N*m^2", "rho_L": "kg/m"}


@dataclass(frozen=True)
class ParameterSource:
    """Where a library value comes from."""

    source: str  # measured | datasheet | estimate
    reference: str = ""
    note: str = ""


@dataclass(frozen=True)
class CableType:
    """A cable type of the library; stiffnesses in SI (N, N·m², kg/m)."""

    name: str
    EA: float
    EI1: float
    EI2: float
    GJ: float
    rho_L: float
    description: str = ""
    outer_diameter: float | None = None  # m
    conductor_cross_section: float | None = None  # m²
    sources: dict[str, ParameterSource] = field(default_factory=dict, compare=False)
    path: Path | None = field(default=None, compare=False)

    def parameters(self) -> dict[str, float]:
        return {k: getattr(self, k) for k in PARAMETERS}


def default_dirs() -> list[Path]:
    dirs = [RESOURCES / "cables", Path.home() / ".config" / "cablegrasp" / "cables"]
    extra = os.environ.get("CABLEGRASP_CABLES", "")
    dirs += [Path(p) for p in extra.split(os.pathsep) if p]
    return dirs


def load_cable_file(path: Path) -> CableType:
    """Read one cable-type file; errors name the file and the key."""
    data = read_toml(path, "cable type file")
    if data.get("schema") != CABLE_SCHEMA:
        raise InputError(f"expected schema = \"{CABLE_SCHEMA}\", got {data.get('schema')!r}",
                         file=path, field="schema")
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise InputError("missing or empty cable type name", file=path, field="name")
    values: dict[str, float] = {}
    sources: dict[str, ParameterSource] = {}
    for key, dim in PARAMETERS.items():
        entry = data.get(key)
        if entry is None:
            raise InputError(f"missing parameter {key}", file=path, field=key)
        if isinstance(entry, dict):
            raw = entry.get("value")
            src = entry.get("source", "")
            if src not in VALID_SOURCES:
                raise InputError(f"source must be one of {', '.join(VALID_SOURCES)}, got "
                                 f"{src!r}", file=path, field=f"{key}.source")
            sources[key] = ParameterSource(src, str(entry.get("reference", "")),
                                           str(entry.get("note", "")))
        else:
            raw = entry
            sources[key] = ParameterSource("estimate", "", "no source given")
        value = parse_quantity(raw, dim, field=f"{key}.value" if isinstance(entry, dict)
                               else key, file=str(path))
        if value <= 0:
            raise InputError(f"{key} must be positive, got {raw!r}", file=path, field=key)
        values[key] = value
    od = data.get("outer_diameter")
    cs = data.get("conductor_cross_section")
    return CableType(
        name=name.strip(), description=str(data.get("description", "")),
        outer_diameter=parse_quantity(od, LENGTH, field="outer_diameter", file=str(path))
        if od is not None else None,
        conductor_cross_section=parse_quantity(cs, AREA, field="conductor_cross_section",
                                               file=str(path)) if cs is not None else None,
        sources=sources, path=path, **values)


class CableLibrary:
    """All cable types found in the search directories, by name."""

    def __init__(self, dirs: list[Path] | None = None):
        self.dirs = default_dirs() if dirs is None else list(dirs)
        self.types: dict[str, CableType] = {}
        for d in self.dirs:
            if d.is_dir():
                for p in sorted(d.glob("*.toml")):
                    cable = load_cable_file(p)
                    self.types[cable.name] = cable

    def names(self) -> list[str]:
        return sorted(self.types)

    def get(self, name: str) -> CableType:
        try:
            return self.types[name]
        except KeyError:
            raise KeyError(name) from None

    def __contains__(self, name: str) -> bool:
        return name in self.types


_default: CableLibrary | None = None


def default_library() -> CableLibrary:
    """The library of the default search directories (read once per process)."""
    global _default
    if _default is None:
        _default = CableLibrary()
    return _default
