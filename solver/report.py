"""The Excel report (openpyxl): summary for purchasing, inputs, one sheet per cable with
native line charts, assumptions, provenance.

Text that comes from user input is always written as text, never as a formula.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
from openpyxl import Workbook
from openpyxl.cell.cell import ILLEGAL_CHARACTERS_RE
from openpyxl.chart import LineChart, Reference
from openpyxl.chart.axis import ChartLines
from openpyxl.styles import Alignment, Font, PatternFill
from openpyxl.utils import get_column_letter

from solver.governing import pair_summaries
from solver.library import DISPLAY_UNITS, PARAMETERS, default_library
from solver.results_io import provenance
from solver.study import StudyResult
from solver.units import format_quantity

HEAD = Font(bold=True, color="FFFFFF")
HEAD_FILL = PatternFill("solid", fgColor="2F5597")
TITLE = Font(bold=True, size=14)
BEST_FILL = PatternFill("solid", fgColor="E2EFDA")
CANNOT = "cannot hold"
NA = "n/a"


def _text(ws, row: int, col: int, value):
    """Write a cell; strings are always text (a leading = + - @ never becomes a formula)."""
    cell = ws.cell(row=row, column=col)
    if isinstance(value, str):
        value = ILLEGAL_CHARACTERS_RE.sub("", value)  # control characters break the file
        cell.value = value
        cell.data_type = "s"
        if value[:1] in ("=", "+", "-", "@"):
            cell.quotePrefix = True
    elif isinstance(value, float) and not math.isfinite(value):
        cell.value = CANNOT if math.isinf(value) else NA
        cell.data_type = "s"
    else:
        cell.value = value
    return cell


def _row(ws, row: int, values, *, head: bool = False, fmt: str | None = None):
    for j, v in enumerate(values, start=1):
        c = _text(ws, row, j, v)
        if head:
            c.font, c.fill = HEAD, HEAD_FILL
            c.alignment = Alignment(wrap_text=True, vertical="center")
        elif fmt and isinstance(v, float | int) and not isinstance(v, bool):
            c.number_format = fmt


def _widths(ws, widths: dict[int, float]):
    for col, w in widths.items():
        ws.column_dimensions[get_column_letter(col)].width = w


def _sheet_name(name: str, used: set[str]) -> str:
    base = re.sub(r"[\[\]:*?/\\']", "_", name).strip() or "cable"
    if base.lower() == "history":  # reserved by Excel
        base = f"{base} (cable)"
    base = base[:28]
    cand, k = base, 2
    while cand.lower() in used:
        cand = f"{base[:25]} ({k})"
        k += 1
    used.add(cand.lower())
    return cand


def _print_setup(ws) -> None:
    """Landscape, one page wide: readable on paper and in PDF exports."""
    ws.page_setup.orientation = "landscape"
    ws.page_setup.paperSize = ws.PAPERSIZE_A4
    ws.sheet_properties.pageSetUpPr.fitToPage = True
    ws.page_setup.fitToWidth = 1
    ws.page_setup.fitToHeight = 0


def write_report(res: StudyResult, path: Path) -> None:
    wb = Workbook()
    _summary_sheet(wb.active, res)
    _inputs_sheet(wb.create_sheet("Inputs"), res)
    used = {"summary", "inputs", "assumptions", "provenance"}
    for cab in res.cables:
        _cable_sheet(wb.create_sheet(_sheet_name(cab.name, used)), cab, res)
    _assumptions_sheet(wb.create_sheet("Assumptions"), res)
    _provenance_sheet(wb.create_sheet("Provenance"), res)
    for ws in wb.worksheets:
        _print_setup(ws)
    wb.save(path)


def _summary_sheet(ws, res: StudyResult) -> None:
    ws.title = "Summary"
    sc = res.scenario
    sf = sc.settings.safety_factor
    _text(ws, 1, 1, "CableGrasp — required grasp force").font = TITLE
    _text(ws, 2, 1, "Study")
    _text(ws, 2, 2, sc.name)
    _text(ws, 3, 1, "Contact model")
    _text(ws, 3, 2, f"{res.method} (element-level Coulomb friction)" if res.method == "exact"
          else f"{res.method} (6-D limit surface)")
    _text(ws, 4, 1, "Safety factor")
    _text(ws, 4, 2, sf)
    _text(ws, 5, 1, "Grasp force = the force EACH jaw of the two-jaw gripper exerts on the plug "
          "along the grasp axis. 'cannot hold' = no grasp force suffices.")
    head = ["Cable", "Gripper", "Surface pair", "Governing load case (WP)",
            "Required force [N]", f"With safety factor {sf:g} [N]", "Mating only [N]",
            "Recommended"]
    _row(ws, 7, head, head=True)
    r = 8
    for s in pair_summaries(res):
        if s.unavailable:
            missing = f"n/a: {s.unavailable} waypoint(s) without a cable wrench"
            vals = [s.cable, s.gripper, s.surface_pair, missing, NA, NA, s.mating_only, ""]
        else:
            vals = [s.cable, s.gripper, s.surface_pair, s.at, s.max_force,
                    s.max_force * sf if np.isfinite(s.max_force) else s.max_force,
                    s.mating_only, "yes" if s.recommended else ""]
        _row(ws, r, vals, fmt="0.0")
        if s.recommended:
            for j in range(1, len(vals) + 1):
                ws.cell(row=r, column=j).fill = BEST_FILL
        r += 1
    for cab in res.cables:
        for g, gr in cab.grippers.items():
            if gr.plug is None:
                _row(ws, r, [cab.name, g, "-", "no plug at this end: cable wrench only"])
                r += 1
            elif not gr.pairs:
                _row(ws, r, [cab.name, g, "-", f"plug {gr.plug} has no surface pairs: cable "
                             "wrench only"])
                r += 1
    _widths(ws, {1: 18, 2: 9, 3: 13, 4: 16, 5: 14, 6: 16, 7: 13, 8: 13})
    ws.row_dimensions[7].height = 45
    ws.freeze_panes = "A8"


def _inputs_sheet(ws, res: StudyResult) -> None:
    sc = res.scenario
    s = sc.settings
    lib = default_library()
    _row(ws, 1, ["Parameter", "Value", "Unit", "Source"], head=True)
    rows: list[list] = [
        ["settings.waypoints", s.waypoints, "-", "scenario"],
        ["settings.elements (rod elements per cable)", s.elements, "-", "scenario"],
        ["settings.friction (Coulomb μ)", s.friction, "-", "scenario"],
        ["settings.pressure", s.pressure, "-", "scenario"],
        ["settings.contact_method", s.contact_method, "-", "scenario"],
        ["settings.safety_factor", s.safety_factor, "-", "scenario"],
    ]
    for i, a in enumerate("xyz"):
        rows.append([f"settings.gravity.{a}", s.gravity[i], "m/s²", "scenario"])
    for i, a in enumerate(["Fx", "Fy", "Fz", "Tx", "Ty", "Tz"]):
        rows.append([f"settings.mating_wrench.{a} (EC frame)", s.mating_wrench[i],
                     "N" if i < 3 else "N·m", "scenario"])
    m = s.motion
    rows += [["settings.motion.removal_speed", m.removal_speed, "m/s", "scenario/default"],
             ["settings.motion.transfer_speed", m.transfer_speed, "m/s", "scenario/default"],
             ["settings.motion.rotation_speed", math.degrees(m.rotation_speed), "deg/s",
              "scenario/default"],
             ["settings.motion.mating_speed", m.mating_speed, "m/s", "scenario/default"]]
    for p in sc.plugs:
        rows.append([f"plug {p.name}: mesh", p.mesh.name, p.mesh_unit, "scenario"])
        rows.append([f"plug {p.name}: CCI position in EC",
                     ", ".join(format_quantity(v, "mm", 5, exact=False)
                               for v in p.cci.position), "",
                     "scenario"])
        for sp in p.surface_pairs:
            ja = sp.jaw_a.name if sp.jaw_a else f"{len(sp.jaw_a_faces)} faces"
            jb = sp.jaw_b.name if sp.jaw_b else f"{len(sp.jaw_b_faces)} faces"
            rows.append([f"plug {p.name}: surface pair {sp.name}", f"jaw a {ja}; jaw b {jb}",
                         "", "scenario"])
    for c in sc.cables:
        over = dict(c.overrides)
        rows.append([f"{c.name}: type", c.type or "inline", "-", "scenario"])
        rows.append([f"{c.name}: length", c.length, "m", "scenario"])
        for key in PARAMETERS:
            unit = DISPLAY_UNITS[key]
            val = float(format_quantity(c.parameters[key], unit, 9).split()[0])
            if key in over or c.type is None:
                src = "scenario (inline value)"
            else:
                ps = lib.get(c.type).sources.get(key)
                note = f" — {ps.note}" if ps and ps.note else ""
                src = f"library {c.type}: {ps.source}{note}"
            rows.append([f"{c.name}: {key}", val, unit.replace("^2", "²").replace(
                "*", "·"), src])
        rows.append([f"{c.name}: trajectory", c.trajectory_kind, "", "scenario"])
        for dl in c.delays:
            rows.append([f"{c.name}: delay gripper {dl.gripper}, WP {dl.from_waypoint}–"
                         f"{dl.to_waypoint}", dl.delay, "s", "scenario"])
    for i, row in enumerate(rows, start=2):
        _row(ws, i, row, fmt="0.######")
        for col in (1, 2, 3):
            ws.cell(row=i, column=col).alignment = Alignment(vertical="top")
        ws.cell(row=i, column=4).alignment = Alignment(wrap_text=True, vertical="top")
        if len(str(row[3])) > 70:
            ws.row_dimensions[i].height = 15 * (1 + len(str(row[3])) // 70)
    _widths(ws, {1: 44, 2: 22, 3: 9, 4: 75})
    ws.freeze_panes = "A2"


def _cable_sheet(ws, cab, res: StudyResult) -> None:
    _text(ws, 1, 1, cab.name).font = TITLE
    labels = cab.labels()
    n = cab.n_waypoints
    r = 3
    chart_row = 3
    for g, gr in cab.grippers.items():
        _text(ws, r, 1, f"Gripper {g} (plug {gr.plug or '-'}) — cable wrench on the plug in the "
              "CCI frame; required force of each jaw").font = Font(bold=True)
        r += 1
        pairs = [pf.surface_pair for pf in gr.pairs]
        head = ["WP", "time [s]", "Fx [N]", "Fy [N]", "Fz [N]", "Tx [N·m]", "Ty [N·m]",
                "Tz [N·m]"] + [f"{p} [N]" for p in pairs]
        _row(ws, r, head, head=True)
        first = r + 1
        count = n + 1 if gr.pairs else n
        for k in range(count):
            if k < n:
                w = gr.wrench_cci[k]
            else:
                w = gr.wrench_cci[n - 1] + gr.mating_cci
            t = "" if cab.times is None else float(cab.times[min(k, n - 1)])
            vals = [labels[k], t, *[float(x) for x in w]]
            vals += [float(pf.forces[k]) for pf in gr.pairs]
            _row(ws, first + k, vals, fmt="0.000")
            for j in range(len(gr.pairs)):
                ws.cell(row=first + k, column=9 + j).number_format = "0.0"
        last = first + count - 1
        r = last + 1
        if gr.pairs:
            _row(ws, r, ["mating only", "", *[float(x) for x in gr.mating_cci],
                         *[float(pf.mating_only) for pf in gr.pairs]], fmt="0.000")
            r += 1
            ch = LineChart()
            ch.title = f"{cab.name}, gripper {g}"
            ch.y_axis.title = "required force per jaw [N]"
            ch.x_axis.title = f"waypoint ({labels[-1]} = mounted + mating force)"
            ch.height, ch.width = 8, 17
            ch.y_axis.number_format = "0"
            ch.y_axis.majorGridlines = ChartLines()
            # Chart straight from the table: 'cannot hold' / 'n/a' cells are gaps.
            data = Reference(ws, min_col=9, max_col=8 + len(gr.pairs), min_row=first - 1,
                             max_row=last)
            cats = Reference(ws, min_col=1, min_row=first, max_row=last)
            ch.add_data(data, titles_from_data=True)
            ch.set_categories(cats)
            ch.x_axis.delete = False
            ch.y_axis.delete = False
            for s in ch.series:
                s.smooth = False
                s.marker.symbol = "circle"
                s.marker.size = 5
            ws.add_chart(ch, f"{get_column_letter(10 + len(pairs))}{chart_row}")
            chart_row += 16
        r += 2
    _widths(ws, {1: 12, 2: 9, **{c: 10 for c in range(3, 14)}})


def _assumptions_sheet(ws, res: StudyResult) -> None:
    s = res.scenario.settings
    lines = [
        ("Cable mechanics", "Quasi-static geometrically exact rod (discrete Kirchhoff/Cosserat "
         "rod with extension, bending about d1/d2 and torsion), both ends clamped at the "
         "cable–connector interfaces, solved by Newton with continuation along the "
         f"trajectory; {s.elements} elements per cable. Dynamics (inertia) are neglected."),
        ("Gravity", ", ".join(f"{g:g}" for g in s.gravity) + " m/s² (world frame, z up)"),
        ("Contact model", "Exact element-level Coulomb model: one friction cone per jaw "
         "triangle (tangential friction ≤ μ·pressure·area), pressure normalised so each jaw's "
         "resultant along the grasp axis equals the grasp force; each jaw may unload (normal "
         "scale in [0, f]) but not exceed f." if res.method == "exact" else
         f"6-D limit surface (Xu et al.) fitted by an ellipsoid, method {res.method}."),
        ("6DLS companion", "results.json also reports the paper's 6DLS route (ellipsoid → "
         "vertices → LP, identical to the hull) and its deviation from the selected method."),
        ("Friction", f"Coulomb μ = {s.friction:g} between jaw and plug."),
        ("Pressure distribution", f"{s.pressure}"),
        ("Mating", "The socket's wrench on the plug (EC frame) is added to the cable wrench "
         "of the last waypoint (row N+1*); 'mating only' is the force for that wrench alone."),
        ("Wrench convention", "[Fx, Fy, Fz, Tx, Ty, Tz] exerted ON the plug by the cable "
         "(or socket), N and N·m, torque about the frame origin. CCI frame: origin where the "
         "cable leaves the plug, +z along the cable away from the plug. EC frame: origin at "
         "the centre of the mating face, +z the insertion direction."),
        ("Required force", "Smallest grasp force f ≥ 0 for which contact wrenches of both "
         "jaws balance the external wrench; 'cannot hold' when none exists."),
        ("Safety factor", f"{s.safety_factor:g}: applied to the required force in the summary; "
         "it covers model and parameter uncertainty (cable stiffness values are estimates "
         "unless the inputs sheet says 'measured')."),
    ]
    _row(ws, 1, ["Topic", "Assumption"], head=True)
    for i, (a, b) in enumerate(lines, start=2):
        _text(ws, i, 1, a).font = Font(bold=True)
        c = _text(ws, i, 2, b)
        c.alignment = Alignment(wrap_text=True, vertical="top")
        ws.row_dimensions[i].height = 15 * (1 + len(b) // 95)
    _widths(ws, {1: 22, 2: 100})


def _provenance_sheet(ws, res: StudyResult) -> None:
    p = provenance(res)
    _row(ws, 1, ["Item", "Value"], head=True)
    rows = [("program", p["program"]), ("version", p["version"]), ("date (UTC)", p["date"]),
            ("python", p["python"]), ("numpy", p["numpy"]), ("scipy", p["scipy"]),
            ("trimesh", p["trimesh"]),
            ("total solve time [s]", round(res.timings.get("total_s", float("nan")), 3))]
    rows += [(f"SHA-256 {Path(f).name}", h) for f, h in p["sha256"].items()]
    for i, (a, b) in enumerate(rows, start=2):
        _text(ws, i, 1, a)
        _text(ws, i, 2, b)
    _widths(ws, {1: 36, 2: 70})
