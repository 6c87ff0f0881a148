"""The study description (SPEC section 5): data model, TOML reading and writing.

All quantities are held as SI floats; paths are absolute (resolved relative to the
scenario file on load, written relative to it on save). Every error is an `InputError`
naming the file, the key path (``cables[1].EI1``) and the reason.

Modules: `model` (dataclasses), `fields` (key-path checks shared by all keys), `read`
(TOML in), `write` (TOML out, atomic saves), `wrench_table` (measured cable wrenches),
`portable` (paths relative to the scenario's folder, for results that leave the process).
"""

from solver.formats import CONTACT_METHODS, PRESSURE_MODELS
from solver.scenario.model import (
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
    default_cci,
)
from solver.scenario.portable import rebased, relative_paths
from solver.scenario.read import check_approach, load_scenario, scenario_from_dict
from solver.scenario.wrench_table import WRENCH_TABLE_HEADER, read_wrench_table
from solver.scenario.write import atomic_write, dumps_scenario, save_scenario, scenario_to_dict

__all__ = [
    "CONTACT_METHODS", "MESH_SUFFIXES", "PRESSURE_MODELS", "SCHEMA", "WRENCH_TABLE_HEADER",
    "Cable", "EndSpec", "ExplicitWaypoint", "Motion", "Plug", "PoseSpec", "Scenario",
    "SceneObject", "Selection", "Settings", "SurfacePair", "atomic_write", "check_approach",
    "dumps_scenario", "load_scenario", "read_wrench_table", "rebased", "relative_paths",
    "save_scenario", "scenario_from_dict", "scenario_to_dict", "default_cci",
]
