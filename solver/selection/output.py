"""``selection.csv`` (SPEC 7.5) and the selection part of ``results.json``."""

from __future__ import annotations

import csv
import io

from solver.formats import csv_number as _fmt
from solver.formats import json_number as _num

SELECTION_CSV_HEADER = ["cable", "gripper", "surface_pair", "model", "part_number",
                        "required_force_N", "design_force_N", "grip_force_N",
                        "permissible_force_N", "Fz_N", "Mx_Nm", "My_Nm", "Mz_Nm", "passes",
                        "limiting", "recommended"]


def selection_rows(sel) -> list[list[str]]:
    rows = []
    for c in sel.candidates:
        g = c.guide_max
        rows.append([c.cable, c.gripper, c.surface_pair, f"{c.vendor} {c.model}",
                     c.part_number, _fmt(c.required_force), _fmt(c.design_force),
                     _fmt(c.grip_force), _fmt(c.permissible_force), _fmt(g["Fz"]),
                     _fmt(g["Mx"]), _fmt(g["My"]), _fmt(g["Mz"]),
                     "yes" if c.passes else "no", c.limiting,
                     "yes" if c.recommended else "no"])
    return rows


def selection_csv_text(sel) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SELECTION_CSV_HEADER)
    w.writerows(selection_rows(sel))
    return buf.getvalue()


def selection_dict(sel) -> dict:
    """JSON-ready: settings, recommendations, candidates and the loads per pair."""
    s = sel.settings
    return {
        "settings": {"safety_factor": s.safety_factor, "friction_min": s.friction_min,
                     "robot_acceleration_m_s2": s.robot_acceleration,
                     "gravity_m_s2": list(s.gravity),
                     "catalogue": s.catalogue if isinstance(s.catalogue, str)
                     else [str(p) for p in s.catalogue]},
        "catalogue_files": sel.catalogue_files,
        "illustrative_catalogue": sel.illustrative,
        "recommendations": [
            {"cable": r.cable, "gripper": r.gripper, "line": r.line(s.safety_factor),
             "model": None if r.candidate is None else
             f"{r.candidate.vendor} {r.candidate.model}",
             "part_number": None if r.candidate is None else r.candidate.part_number,
             "surface_pair": None if r.candidate is None else r.candidate.surface_pair,
             "friction_threshold": r.friction_threshold, "reason": r.reason}
            for r in sel.recommendations],
        "candidates": [dict(zip(SELECTION_CSV_HEADER, row, strict=True))
                       for row in selection_rows(sel)],
        "pairs": [{"cable": p.cable, "gripper": p.gripper, "surface_pair": p.surface_pair,
                   "friction": p.friction, "finger_length_m": p.finger_length,
                   "approach_ec": list(p.approach), "waypoints": p.labels,
                   "required_force_N": [_num(v) for v in p.forces],
                   "governing_waypoint": p.governing,
                   "governing_direction_ec": p.governing_direction,
                   "directions_ec": p.directions,
                   "jaw_guide_loads_G": {"columns": ["Fz_N", "Mx_Nm", "My_Nm", "Mz_Nm"],
                                         "per_waypoint_per_jaw": [
                                             [[_num(v) for v in jaw] for jaw in row]
                                             for row in p.guide]},
                   "pressure_Pa_per_N": p.pressure_per_newton,
                   "not_valid": p.invalid}
                  for p in sel.pairs],
        "solves": sel.solves,
    }
