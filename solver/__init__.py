"""CableGrasp solver: rod FE cable mechanics, 6DLS / exact contact model, grasp forces.

Headless: this package never imports Qt. The public entry points (``from solver import
load_scenario, run_study``) are resolved on first use, so ``import solver`` stays light
(``python -m solver check`` loads no numerical code it does not need). See docs/api.md.
"""

from __future__ import annotations

import importlib

from solver.errors import CableGraspError, Cancelled, InputError, SolveError

__version__ = "0.1.0"

#: public name → module that defines it
_LAZY = {
    "load_scenario": "solver.scenario",
    "save_scenario": "solver.scenario",
    "Scenario": "solver.scenario",
    "prepare": "solver.study",
    "solve_cable": "solver.study",
    "run_study": "solver.study",
    "Prepared": "solver.study",
    "StudyResult": "solver.study",
    "CableResult": "solver.study",
    "GripperResult": "solver.study",
    "PairForces": "solver.study",
    "pair_summaries": "solver.governing",
    "csv_text": "solver.results_io",
    "results_json": "solver.results_io",
}

__all__ = ["__version__", "CableGraspError", "Cancelled", "InputError", "SolveError",
           *_LAZY]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'solver' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
