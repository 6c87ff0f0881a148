"""The "Before / after" sheet of the optimiser (an openpyxl workbook in, the sheet added).

Per cable: the parameters found; per cable, gripper and surface pair the peak over
WPs 1…N before and after, the WP N and N+1* (floor) forces after and the peak as a
multiple of the floor; per cable and gripper a table of both curves per pair over the
waypoints and a native Excel line chart of it. Forces in N, from the scenario's
contact method (not the search's).
"""

from __future__ import annotations

import math

from openpyxl.chart import LineChart, Reference
from openpyxl.styles import Font

SHEET = "Before - after"
"""Sheet name ("/" is not allowed in Excel sheet names)."""


def _num(v: float):
    return v if math.isfinite(v) else ("inf" if v > 0 else "n/a")


def add_before_after_sheet(wb, outcome) -> None:
    """Add the sheet to ``wb`` for an `solver.optimize.command.OptimizeResult`."""
    ws = wb.create_sheet(SHEET)
    bold = Font(bold=True)
    ws.append(["Trajectory optimisation: required grasp force before and after"])
    ws["A1"].font = bold
    ws.append([f"objective {outcome.options.objective}; duration ≤ "
               f"{outcome.options.max_duration:g} × original; {outcome.evaluations} "
               f"candidate evaluations; {outcome.wall_s:.1f} s"])
    ws.append([])
    ws.append(["cable", "kind", "parameter", "value"])
    for c in ws[ws.max_row]:
        c.font = bold
    for name, rows in outcome.parameters().items():
        for key, value in rows:
            ws.append([name, outcome.kind(name), key, value])
    ws.append([])
    head = ["cable", "gripper", "surface pair", "peak before [N]", "peak after [N]",
            "WP N after [N]", "N+1* after [N]", "after / N+1*", "status"]
    ws.append(head)
    for c in ws[ws.max_row]:
        c.font = bold
    for r in outcome.pair_rows():
        ws.append([r.cable, r.gripper, r.surface_pair, _num(r.before), _num(r.after),
                   _num(r.at_n), _num(r.floor), _num(r.multiple), r.status])
    for cab_b, cab_a in zip(outcome.before.cables, outcome.after.cables, strict=True):
        for g, gr_a in cab_a.grippers.items():
            if not gr_a.pairs:
                continue
            gr_b = cab_b.grippers[g]
            ws.append([])
            ws.append([f"{cab_a.name}, gripper {g}: required force [N] per waypoint"])
            ws[ws.max_row][0].font = bold
            names = [p.surface_pair for p in gr_a.pairs]
            ws.append(["waypoint"] + [f"{n} before" for n in names]
                      + [f"{n} after" for n in names])
            top = ws.max_row
            for k, label in enumerate(cab_a.labels()):
                ws.append([label] + [_num(float(gr_b.pair(n).forces[k])) for n in names]
                          + [_num(float(p.forces[k])) for p in gr_a.pairs])
            chart = LineChart()
            chart.title = f"{cab_a.name}, gripper {g}"
            chart.y_axis.title = "required grasp force [N]"
            chart.x_axis.title = "waypoint"
            chart.add_data(Reference(ws, min_col=2, max_col=1 + 2 * len(names), min_row=top,
                                     max_row=ws.max_row), titles_from_data=True)
            chart.set_categories(Reference(ws, min_col=1, min_row=top + 1, max_row=ws.max_row))
            chart.height, chart.width = 7.5, 16
            ws.add_chart(chart, f"L{top}")
    ws.column_dimensions["A"].width = 16
