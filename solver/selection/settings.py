"""Inputs of the gripper selection (SPEC 7.2), as plain picklable data.

Built from a scenario's ``[selection]`` table and its plug / surface-pair keys with
:func:`settings_from_scenario`, or directly (tests, scripts, wrench-table studies).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from solver.errors import InputError


@dataclass(frozen=True)
class PlugLoads:
    """Per plug: mass (kg), centre of mass (m, EC frame; None = the mesh's centroid),
    permissible pressure of the plug material (Pa; None = no limit)."""

    mass: float | None = None
    center_of_mass: tuple[float, float, float] | None = None
    permissible_pressure: float | None = None


@dataclass(frozen=True)
class PairGeometry:
    """Per surface pair: the approach direction (EC frame, unit, ⟂ grasp axis; None = the
    SPEC 7.2 default) and the finger length (m, jaw guide to grasp centre)."""

    finger_length: float
    approach: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class SelectionSettings:
    """Everything the selection stage needs besides the study result and the catalogue.

    catalogue: ``"all"`` or a tuple of catalogue files. safety_factor S. friction_min:
    select at this Coulomb μ instead of the study's (None = the study's). robot_acceleration
    (m/s²; None = no inertia). gravity (m/s², world) for the weight. plugs: by plug name;
    pairs: by (plug name, pair name). ``source`` says where the settings came from
    (``file`` and key paths are used in error messages).
    """

    safety_factor: float = 2.0
    catalogue: str | tuple[Path, ...] = "all"
    friction_min: float | None = None
    robot_acceleration: float | None = None
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    plugs: dict[str, PlugLoads] = field(default_factory=dict)
    pairs: dict[tuple[str, str], PairGeometry] = field(default_factory=dict)
    file: Path | None = None
    field_paths: dict[tuple[str, str], str] = field(default_factory=dict, compare=False)

    def plug(self, name: str) -> PlugLoads:
        return self.plugs.get(name, PlugLoads())

    def pair_field(self, plug: str, pair: str) -> str:
        """Key path of a pair's selection keys, for messages."""
        return self.field_paths.get((plug, pair), f"plugs[{plug}].surface_pairs[{pair}]")


def settings_from_scenario(sc) -> SelectionSettings | None:
    """The selection settings of a scenario, None when it has no ``[selection]`` table.

    Every surface pair of a plug used by a cable needs a ``finger_length``.
    """
    sel = getattr(sc, "selection", None)
    if sel is None:
        return None
    used = {n for c in sc.cables for n in (c.plug_a, c.plug_b) if n is not None}
    plugs: dict[str, PlugLoads] = {}
    pairs: dict[tuple[str, str], PairGeometry] = {}
    paths: dict[tuple[str, str], str] = {}
    for i, p in enumerate(sc.plugs):
        plugs[p.name] = PlugLoads(getattr(p, "mass", None), getattr(p, "center_of_mass", None),
                                  getattr(p, "permissible_pressure", None))
        for j, sp in enumerate(p.surface_pairs):
            where = f"plugs[{i}].surface_pairs[{j}]"
            paths[(p.name, sp.name)] = where
            length = getattr(sp, "finger_length", None)
            if length is None:
                if p.name in used:
                    raise InputError("missing finger_length: [selection] needs it for every "
                                     "surface pair (finger check and jaw-guide moments)",
                                     file=sc.path, field=f"{where}.finger_length")
                continue
            pairs[(p.name, sp.name)] = PairGeometry(length, getattr(sp, "approach", None))
    sf = sel.safety_factor if sel.safety_factor is not None else sc.settings.safety_factor
    if sel.friction_min is not None and sel.friction_min > sc.settings.friction:
        raise InputError(f"{sel.friction_min:g} is above settings.friction = "
                         f"{sc.settings.friction:g}: a lower bound must not exceed the "
                         "friction of the study", file=sc.path, field="selection.friction_min")
    out = SelectionSettings(
        safety_factor=sf, catalogue=sel.catalogue, friction_min=sel.friction_min,
        robot_acceleration=sel.robot_acceleration, gravity=tuple(sc.settings.gravity),
        plugs=plugs, pairs=pairs, file=sc.path, field_paths=paths)
    return out
