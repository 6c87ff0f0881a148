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
from solver.selection.select import cable_label
from solver.study import StudyResult
from solver.units import format_quantity

# style objects shared by all cells (openpyxl hashes each one assigned and looks it up in
# the workbook's lists; a new Alignment per cell cost ~50 µs, more than the lookup)
HEAD = Font(bold=True, color="FFFFFF")
HEAD_FILL = PatternFill("solid", fgColor="2F5597")
TITLE = Font(bold=True, size=14)
BEST_FILL = PatternFill("solid", fgColor="E2EFDA")
PASS_FILL = PatternFill("solid", fgColor="C6EFCE")
FAIL_FILL = PatternFill("solid", fgColor="FFC7CE")
BAD_FILL = PatternFill("solid", fgColor="FF8080")      # outside the model's validity
LOW_FILL = PatternFill("solid", fgColor="FFD966")      # 6DLS value below the exact one
BOLD = Font(bold=True)
WARN_FONT = Font(bold=True, color="C00000")             # the "illustrative catalogue" note
HEAD_ALIGN = Alignment(wrap_text=True, vertical="center")
TOP = Alignment(vertical="top")
WRAP_TOP = Alignment(wrap_text=True, vertical="top")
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


def _row(ws, row: int, values, *, head: bool = False, fmt: str | None = None) -> list:
    """Write ``values`` from column A on: a table head (white on blue, wrapped), or numbers
    (not bools) in number format ``fmt``; returns the cells."""
    cells = []
    for j, v in enumerate(values, start=1):
        c = _text(ws, row, j, v)
        if head:
            c.font, c.fill, c.alignment = HEAD, HEAD_FILL, HEAD_ALIGN
        elif fmt and isinstance(v, float | int) and not isinstance(v, bool):
            c.number_format = fmt
        cells.append(c)
    return cells


def _widths(ws, widths: dict[int, float]):
    for col, w in widths.items():
        ws.column_dimensions[get_column_letter(col)].width = w


def _sheet_name(name: str, used: set[str]) -> str:
    """A sheet name for cable ``name``: without the characters Excel refuses in sheet
    names or XML cannot hold (control characters: the file would not open), unique
    among ``used`` (lower case; the name is added)."""
    base = re.sub(r"[\[\]:*?/\\']", "_", ILLEGAL_CHARACTERS_RE.sub("", name)).strip() or "cable"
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


def write_report(res: StudyResult, path: Path, selection=None, prov: dict | None = None
                 ) -> None:
    """The report; with a ``selection`` (solver.selection.SelectionResult) page 1 opens with
    the purchasing recommendation per gripper end. ``prov``: the run's
    :func:`solver.results_io.provenance`, as in its results.json (computed here when None)."""
    wb = Workbook()
    _summary_sheet(wb.active, res, selection)
    _inputs_sheet(wb.create_sheet("Inputs"), res)
    used = {"summary", "inputs", "assumptions", "provenance", "selection loads"}
    for cab in res.cables:
        _cable_sheet(wb.create_sheet(_sheet_name(cab.name, used)), cab, res)
    if selection is not None:
        _selection_loads_sheet(wb.create_sheet("Selection loads"), selection)
    _assumptions_sheet(wb.create_sheet("Assumptions"), res)
    _provenance_sheet(wb.create_sheet("Provenance"), res,
                      provenance(res) if prov is None else prov)
    for ws in wb.worksheets:
        _print_setup(ws)
    wb.save(path)


def _fill_row(ws, r: int, ncols: int, fill) -> None:
    """Fill columns 1 … ``ncols`` of row ``r``."""
    for j in range(1, ncols + 1):
        ws.cell(row=r, column=j).fill = fill


def _summary_sheet(ws, res: StudyResult, selection=None) -> None:
    ws.title = "Summary"
    sc = res.scenario
    sf = sc.settings.safety_factor
    r = 1
    if selection is not None:
        r = _purchasing(ws, res, selection)
        sf_sel = selection.settings.safety_factor
        _text(ws, r, 1, "Required grasp force per surface pair (study at settings.friction "
              f"= {sc.settings.friction:g}, without the selection's plug loads)").font = BOLD
        r += 1
        if sf_sel != sf:
            sf = sf_sel
    _text(ws, r, 1, "CableGrasp — required grasp force").font = TITLE
    _text(ws, r + 1, 1, "Study")
    _text(ws, r + 1, 2, sc.name)
    _text(ws, r + 2, 1, "Contact model")
    _text(ws, r + 2, 2, f"{res.method} (element-level Coulomb friction)"
          if res.method == "exact" else f"{res.method} (6-D limit surface)")
    _text(ws, r + 3, 1, "Safety factor")
    _text(ws, r + 3, 2, sf)
    _text(ws, r + 4, 1, "Grasp force = the force EACH jaw of the two-jaw gripper exerts on the "
          "plug along the grasp axis. 'cannot hold' = no grasp force suffices. Red: the "
          "value rests on a waypoint outside the model's validity (reason given).")
    head = ["Cable", "Gripper", "Surface pair", "Governing load case (WP)",
            "Required force [N]", f"With safety factor {sf:g} [N]", "Mating only [N]",
            "Recommended", "Validity"]
    hr = r + 6
    _row(ws, hr, head, head=True)
    r = hr + 1
    for s in pair_summaries(res):
        status = getattr(s, "status", "ok")
        if status == "ok" and getattr(s, "invalid", ()):
            status = f"not valid at WP {', '.join(s.invalid)} (see the cable sheet)"
        if s.unavailable:
            missing = f"n/a: {s.unavailable} waypoint(s) without a cable wrench"
            vals = [s.cable, s.gripper, s.surface_pair, missing, NA, NA, s.mating_only, "",
                    status]
        else:
            vals = [s.cable, s.gripper, s.surface_pair, s.at, s.max_force,
                    s.max_force * sf if np.isfinite(s.max_force) else s.max_force,
                    s.mating_only, "yes" if s.recommended else "", status]
        _row(ws, r, vals, fmt="0.0")
        if s.recommended:
            _fill_row(ws, r, len(vals), BEST_FILL)
        if status != "ok":
            for j in (5, 6, 9):
                ws.cell(row=r, column=j).fill = BAD_FILL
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
    if selection is None:
        _widths(ws, {1: 18, 2: 9, 3: 13, 4: 16, 5: 14, 6: 16, 7: 13, 8: 13, 9: 13})
    else:
        _widths(ws, {1: 12, 2: 7, 3: 8, 4: 18, 5: 10, 6: 12, 7: 9, 8: 9, 9: 11, 10: 11,
                     11: 8, 12: 8, 13: 8, 14: 8, 15: 7, 16: 36, 17: 10})
    ws.row_dimensions[hr].height = 45


# ------------------------------------------------------------------ purchasing (SPEC 7)
SEL_HEAD = ["Cable", "Gripper", "Surface pair", "Model", "Part number", "Mass [kg]",
            "F* [N]", "S·F* [N]", "Grip force [N]", "Permissible (pressure) [N]",
            "Fz [N]", "Mx [N·m]", "My [N·m]", "Mz [N·m]", "Passes", "Limiting check",
            "Recommended"]


def _purchasing(ws, res: StudyResult, sel) -> int:
    """Recommendation lines, the candidate table and the selection inputs; returns the
    next free row."""
    _text(ws, 1, 1, "CableGrasp — gripper to buy").font = TITLE
    r = 2
    for rec in sel.recommendations:
        _line(ws, r, rec.line(sel.settings.safety_factor), BOLD,
              BEST_FILL if rec.candidate is not None else BAD_FILL)
        r += 1
    if sel.illustrative:
        _line(ws, r, "NOTE: the gripper catalogue holds ILLUSTRATIVE values (source = "
              "\"illustrative\"), not a vendor's datasheet: check the chosen model's values "
              "in its datasheet before ordering.", WARN_FONT)
        r += 1
    groups: dict[tuple[str, str, str], list[str]] = {}
    for p in sel.pairs:
        if p.invalid:
            groups.setdefault((p.cable, p.gripper, p.invalid[0]), []).append(p.surface_pair)
    for (cable, g, why), names in groups.items():
        _line(ws, r, f"Not valid, never recommended: {cable_label(cable)}, gripper {g}, "
              f"{', '.join(names)}: {why}", None, BAD_FILL)
        r += 1
    r += 1
    _text(ws, r, 1, "Candidates: every catalogue model on every surface pair (SPEC 7.4; "
          "green = passes every check, red = fails; the limiting check is the first failed "
          "one, or the smallest margin)").font = BOLD
    r += 1
    _row(ws, r, SEL_HEAD, head=True)
    ws.row_dimensions[r].height = 45
    r += 1
    for c in sel.candidates:
        g = c.guide_max
        vals = [c.cable, c.gripper, c.surface_pair, f"{c.vendor} {c.model}", c.part_number,
                c.mass, c.required_force, c.design_force, c.grip_force, c.permissible_force,
                g["Fz"], g["Mx"], g["My"], g["Mz"], "yes" if c.passes else "no", c.limiting,
                "yes" if c.recommended else ""]
        if math.isinf(c.permissible_force):
            vals[9] = "no limit"
        cells = _row(ws, r, vals, fmt="0.00")
        for cell in cells:
            cell.fill = PASS_FILL if c.passes else FAIL_FILL
            if c.recommended:
                cell.font = BOLD
        r += 1
    r += 1
    _text(ws, r, 1, "Selection inputs").font = BOLD
    r += 1
    _row(ws, r, ["Input", "Value", "Unit", "Source"], head=True)
    r += 1
    for row in _selection_inputs(res, sel):
        _row(ws, r, row, fmt="0.######")
        r += 1
    return r + 2


def _selection_loads_sheet(ws, sel) -> None:
    """Per (cable, gripper, pair): the loads the selection checked, with the governing
    waypoint and acceleration direction (SPEC 7.3) and the jaw-guide maxima (G frame)."""
    _text(ws, 1, 1, "Loads of the selection per surface pair").font = TITLE
    _text(ws, 2, 1, "F* = largest required force over waypoints 1…N and N+1* at the "
          "selection's friction, with the plug's weight and the worst inertia direction "
          "(EC frame). Jaw-guide loads: maxima over both jaws and all waypoints, gripper "
          "frame G (x = grasp axis, z = approach), at the jaw guide points.")
    head = ["Cable", "Gripper", "Surface pair", "μ", "Finger length [mm]", "Approach (EC)",
            "F* [N]", "Governing WP", "Governing acceleration direction (EC)", "|Fz| [N]",
            "|Mx| [N·m]", "|My| [N·m]", "|Mz| [N·m]", "Pressure per grip force [MPa/kN]",
            "Validity"]
    _row(ws, 4, head, head=True)
    ws.row_dimensions[4].height = 45
    for i, p in enumerate(sel.pairs, start=5):
        d = p.governing_direction
        vals = [p.cable, p.gripper, p.surface_pair, p.friction, p.finger_length * 1e3,
                ", ".join(f"{v:.3g}" for v in p.approach), p.required_force, p.governing,
                "-" if d is None else ", ".join(f"{v:+.3f}" for v in d),
                p.guide_max["Fz"], p.guide_max["Mx"], p.guide_max["My"], p.guide_max["Mz"],
                p.pressure_per_newton * 1e-3, "; ".join(p.invalid) if p.invalid else "ok"]
        _row(ws, i, vals, fmt="0.000")
        if p.invalid:
            ws.cell(row=i, column=len(vals)).fill = BAD_FILL
    _widths(ws, {1: 12, 2: 8, 3: 9, 4: 6, 5: 9, 6: 14, 7: 10, 8: 9, 9: 22, 10: 9, 11: 9,
                 12: 9, 13: 9, 14: 12, 15: 40})


def _line(ws, r: int, text: str, font=None, fill=None) -> None:
    """A sentence across the table's width (merged, wrapped)."""
    c = _text(ws, r, 1, text)
    ws.merge_cells(start_row=r, start_column=1, end_row=r, end_column=len(SEL_HEAD))
    c.alignment = WRAP_TOP
    if font is not None:
        c.font = font
    if fill is not None:
        c.fill = fill
    ws.row_dimensions[r].height = 15 * (1 + len(text) // 170)


def _selection_inputs(res: StudyResult, sel) -> list[list]:
    s = sel.settings
    sc = res.scenario
    given = getattr(sc, "selection", None)
    sf_src = ("scenario [selection].safety_factor" if given is not None
              and given.safety_factor is not None else "scenario settings.safety_factor")
    rows: list[list] = [["safety factor S", s.safety_factor, "-", sf_src]]
    mu = sel.pairs[0].friction if sel.pairs else sc.settings.friction
    rows.append(["friction used for the selection", mu, "-",
                 "scenario [selection].friction_min" if s.friction_min is not None
                 else "scenario settings.friction"])
    rows.append(["robot acceleration (plug inertia, worst of 126 directions)",
                 s.robot_acceleration if s.robot_acceleration else "none", "m/s²",
                 "scenario [selection].robot_acceleration" if s.robot_acceleration
                 else "not given"])
    rows.append(["gravity (plug weight)", ", ".join(f"{v:g}" for v in s.gravity), "m/s²",
                 "scenario settings.gravity"])
    for f in sel.catalogue_files:
        rows.append(["gripper catalogue file", Path(f).name, "",
                     "illustrative values" if sel.illustrative else "vendor datasheets "
                     "(see the file's source per value)"])
    for name, pl in s.plugs.items():
        rows.append([f"plug {name}: mass", pl.mass if pl.mass else "not given", "kg",
                     "scenario" if pl.mass else "-"])
        com = ("mesh centroid" if pl.center_of_mass is None
               else ", ".join(f"{1e3 * v:g}" for v in pl.center_of_mass))
        rows.append([f"plug {name}: centre of mass (EC)", com, "mm",
                     "scenario" if pl.center_of_mass is not None else "default"])
        pp = pl.permissible_pressure
        rows.append([f"plug {name}: permissible pressure", pp * 1e-6 if pp else "no limit",
                     "MPa", "scenario" if pp else "not given"])
    seen = set()
    for p in sel.pairs:
        key = (p.plug, p.surface_pair)
        if key in seen:
            continue
        seen.add(key)
        geom = s.pairs.get(key)
        rows.append([f"{p.plug} {p.surface_pair}: finger length", p.finger_length * 1e3, "mm",
                     "scenario"])
        rows.append([f"{p.plug} {p.surface_pair}: approach (EC)",
                     ", ".join(f"{v:.3g}" for v in p.approach), "-",
                     "scenario" if geom is not None and geom.approach is not None
                     else "default z_EC × x_G"])
    return rows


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
        ["settings.verify (discretisation check, 2× elements and sub-steps)",
         "yes" if s.verify else "no", "-", "scenario"],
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
        if p.mass:
            held = any(gr.plug == p.name and gr.weight_ec is not None
                       for cab in res.cables for gr in cab.grippers.values()) or any(
                cab.hanging_plug == p.name and any(s.gravity) for cab in res.cables)
            rows.append([f"plug {p.name}: mass", p.mass, "kg",
                         "scenario; its weight is IN the required forces" if held else
                         "scenario; weight not in the required forces (no gravity or no "
                         "plug pose)"])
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
        if c.free_end_b:
            rows.append([f"{c.name}: end b", "free (hangs from end a, no gripper b)"
                         + (f"; carries plug {c.plug_b}: its weight hangs on the cable end "
                            "and is IN gripper a's cable wrench" if c.plug_b else ""), "",
                         "scenario"])
        for dl in c.delays:
            rows.append([f"{c.name}: delay gripper {dl.gripper}, WP {dl.from_waypoint}–"
                         f"{dl.to_waypoint}", dl.delay, "s", "scenario"])
    for i, row in enumerate(rows, start=2):
        _row(ws, i, row, fmt="0.######")
        for col in (1, 2, 3):
            ws.cell(row=i, column=col).alignment = TOP
        ws.cell(row=i, column=4).alignment = WRAP_TOP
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
              "CCI frame; required force of each jaw").font = BOLD
        r += 1
        pairs = [pf.surface_pair for pf in gr.pairs]
        head = ["WP", "time [s]", "Fx [N]", "Fy [N]", "Fz [N]", "Tx [N·m]", "Ty [N·m]",
                "Tz [N·m]"] + [f"{p} [N]" for p in pairs]
        head += [f"{p} 6DLS [N]" for p in pairs] + ["validity"]
        _row(ws, r, head, head=True)
        first = r + 1
        count = n + 1 if gr.pairs else n
        npair = len(gr.pairs)
        for k in range(count):
            if k < n:
                w = gr.wrench_cci[k]
            else:
                w = gr.wrench_cci[n - 1] + gr.mating_cci
            t = "" if cab.times is None else float(cab.times[min(k, n - 1)])
            vals = [labels[k], t, *[float(x) for x in w]]
            vals += [float(pf.forces[k]) for pf in gr.pairs]
            vals += [float(pf.forces_6dls[k]) for pf in gr.pairs]
            reasons = _row_reasons(cab, gr, k)
            vals.append("; ".join(reasons) if reasons else "ok")
            cells = _row(ws, first + k, vals, fmt="0.000")
            for j, pf in enumerate(gr.pairs):
                cell = cells[8 + j]
                cell.number_format = "0.0"
                low = cells[8 + npair + j]
                low.number_format = "0.0"
                if _below_exact(pf, k):
                    low.fill = LOW_FILL
                    low.value = f"▼ {pf.forces_6dls[k]:.1f}"
                    low.data_type = "s"
                st = pf.status[k] if k < len(getattr(pf, "status", []) or []) else "ok"
                if st != "ok":
                    cell.fill = BAD_FILL
            if reasons:  # the validity column (after Tz when the gripper has no pairs)
                cells[8 + 2 * npair].fill = BAD_FILL
        last = first + count - 1
        r = last + 1
        if gr.pairs:
            _row(ws, r, ["mating only", "", *[float(x) for x in gr.mating_cci],
                         *[float(pf.mating_only) for pf in gr.pairs]], fmt="0.000")
            r += 1
            ch = LineChart()
            ch.title = ILLEGAL_CHARACTERS_RE.sub("", f"{cab.name}, gripper {g}")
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
            ws.add_chart(ch, f"{get_column_letter(11 + 2 * len(pairs))}{chart_row}")
            chart_row += 16
        r += 2
    _text(ws, 2, 1, "Red: outside the model's validity (reason in 'validity'). ▼ on yellow: the "
          "paper's 6DLS route gives less than the exact model there (it would under-size "
          "the gripper); the exact value is the one to use.")
    _widths(ws, {1: 12, 2: 9, **{c: 10 for c in range(3, 22)}})


def _row_reasons(cab, gr, k: int) -> list[str]:
    """Distinct reasons why evaluation k (0-based: WPs, then N+1*) is outside the model's
    validity, over the surface pairs (or the cable's own status)."""
    out: list[str] = []
    for pf in gr.pairs:
        st = pf.status[k] if k < len(getattr(pf, "status", []) or []) else "ok"
        if st != "ok" and st not in out:
            out.append(st)
    if not gr.pairs and getattr(cab, "status", None):
        st = cab.status[min(k, cab.n_waypoints - 1)]
        if st != "ok":
            out.append(st)
    return out


def _below_exact(pf, k: int) -> bool:
    """The 6DLS value of evaluation k lies below the exact model's (it would under-size)."""
    flag = getattr(pf, "below_exact", None)
    if flag is not None:
        return bool(flag[k])
    a, b = float(pf.forces_6dls[k]), float(pf.forces[k])
    return math.isfinite(b) and not math.isnan(a) and a < b * (1 - 1e-6)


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
        _text(ws, i, 1, a).font = BOLD
        c = _text(ws, i, 2, b)
        c.alignment = WRAP_TOP
        ws.row_dimensions[i].height = 15 * (1 + len(b) // 95)
    _widths(ws, {1: 22, 2: 100})


def _provenance_sheet(ws, res: StudyResult, p: dict) -> None:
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
