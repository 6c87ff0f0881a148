"""Gripper selection for purchasing (SPEC 7): loads of the plug, checks of catalogue
models, the recommendation per gripper end, and ``selection.csv``.

    settings = settings_from_scenario(scenario)        # or SelectionSettings(...)
    sel = select(study_result, settings, catalogue)     # -> SelectionResult
    selection_csv_text(sel); sel.lines()
"""

from solver.selection.output import SELECTION_CSV_HEADER, selection_csv_text, selection_dict
from solver.selection.select import (
    Candidate,
    PairSelection,
    Recommendation,
    SelectionResult,
    select,
)
from solver.selection.settings import (
    PairGeometry,
    PlugLoads,
    SelectionSettings,
    settings_from_scenario,
)

__all__ = ["select", "SelectionResult", "Candidate", "PairSelection", "Recommendation",
           "SelectionSettings", "PlugLoads", "PairGeometry", "settings_from_scenario",
           "SELECTION_CSV_HEADER", "selection_csv_text", "selection_dict"]
