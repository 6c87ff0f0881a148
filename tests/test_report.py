"""The Excel report's content: styles of the marked rows, values, layout, print setup, charts.

:func:`workbook_dump` is a canonical, JSON-able description of a saved workbook (read back
with openpyxl plus raw parts of the zip: charts, drawings, style lists); the tests check
properties that :mod:`solver.report` defines, so that a change of how the report is written
(e.g. for speed) cannot change what it holds unnoticed.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import zipfile
from pathlib import Path

import pytest
from openpyxl import load_workbook
from openpyxl.utils import get_column_letter
from openpyxl.xml.functions import tostring

from solver import report
from solver.report import (
    BAD_FILL,
    BEST_FILL,
    BOLD,
    FAIL_FILL,
    HEAD,
    HEAD_ALIGN,
    HEAD_FILL,
    LOW_FILL,
    PASS_FILL,
    SEL_HEAD,
    WARN_FONT,
    WRAP_TOP,
)

#: Cell style parts compared (openpyxl attribute names).
STYLE_PARTS = ("font", "fill", "alignment", "border", "protection")


def _xml(obj) -> str | None:
    """An openpyxl style object as its XML (a canonical, comparable text)."""
    return None if obj is None else tostring(obj.to_tree()).decode()


def _cell(c) -> dict:
    """One cell: value (floats exactly, via repr), type, number format and style parts."""
    v = c.value
    return {"value": repr(v) if isinstance(v, float) else v, "type": c.data_type,
            "number_format": c.number_format, "quote_prefix": bool(c.quotePrefix),
            **{p: _xml(getattr(c, p)) for p in STYLE_PARTS}}


def _sheet(ws) -> dict:
    """One worksheet: every stored cell, merged ranges, dimensions, panes, print setup."""
    ps = ws.page_setup
    return {
        "title": ws.title,
        "cells": {c.coordinate: _cell(c) for row in ws.iter_rows() for c in row
                  if c.has_style or c.value is not None},
        "merged": sorted(str(r) for r in ws.merged_cells.ranges),
        "columns": {k: [d.width, d.customWidth, d.min, d.max]
                    for k, d in sorted(ws.column_dimensions.items())},
        "rows": {k: [d.height, d.customHeight] for k, d in sorted(ws.row_dimensions.items())
                 if d.height is not None},
        "freeze_panes": ws.freeze_panes,
        "page_setup": [ps.orientation, ps.paperSize, ps.fitToWidth, ps.fitToHeight,
                       ws.sheet_properties.pageSetUpPr.fitToPage],
        "print_options": _xml(ws.print_options),
        "margins": _xml(ws.page_margins),
        "charts": len(ws._charts),
    }


#: Zip parts kept raw: charts, drawings (anchors), which sheet holds which drawing, and the
#: style lists (their order: the cells' style indices point into them).
RAW_PARTS = re.compile(r"xl/(charts/|drawings/|worksheets/_rels/|styles\.xml)")


def workbook_dump(path: Path) -> dict:
    """A canonical description of the saved workbook ``path``: per sheet (in order) its
    cells, merged ranges, column widths, row heights, panes and print setup (read with
    :func:`openpyxl.load_workbook`), and the raw XML of the :data:`RAW_PARTS`."""
    wb = load_workbook(path)
    with zipfile.ZipFile(path) as z:
        raw = {n: z.read(n).decode() for n in sorted(z.namelist()) if RAW_PARTS.match(n)}
    return {"sheets": [_sheet(ws) for ws in wb.worksheets], "raw": raw}


# ------------------------------------------------------------------ the case
#: A second surface pair on the same jaws as SP1 of :func:`selection_cases.flat_jaw_files`
#: (inserted after SP1's keys): two series per chart, two force columns per table.
TWO_PAIRS = """approach = [0, 0, 1]
finger_length = "50 mm"

[[plugs.surface_pairs]]
name = "SP2"
jaw_a = "jaw_a.stl"
jaw_b = "jaw_b.stl"
grasp_axis = [1, 0, 0]
approach = [0, 0, 1]
finger_length = "50 mm"
"""

#: The study's name as given (a leading "=" and a control character) and as the report
#: must hold it: text, the control character removed.
NAME, NAME_IN_REPORT = "=1+1\x07 study", "=1+1 study"


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    """The flat-jaw case with two pairs (a wrench table: solves in about a second), marked:
    SP1 not valid at WP 2, SP1's 6DLS value below the exact one at WP 3, SP2 cannot hold
    at WP 1; its reports with and without the selection."""
    from selection_cases import flat_jaw_files

    from solver.scenario import load_scenario
    from solver.selection import select, settings_from_scenario
    from solver.study import run_study

    folder = tmp_path_factory.mktemp("report")
    sc = load_scenario(flat_jaw_files(folder / "case", pair_keys=TWO_PAIRS,
                                      plug_keys='permissible_pressure = "0.9 MPa"'))
    res = run_study(sc)
    sel = select(res, settings_from_scenario(sc))
    res = copy.deepcopy(res)
    res.scenario = dataclasses.replace(res.scenario, name=NAME)
    sp1, sp2 = res.cables[0].grippers["a"].pairs
    sp1.status[1] = "overstretched"
    sp1.forces_6dls[2] = 0.9 * sp1.forces[2]
    sp2.forces[0] = math.inf
    paths = {k: folder / f"{k}.xlsx" for k in ("plain", "selection")}
    report.write_report(res, paths["plain"])
    report.write_report(res, paths["selection"], selection=sel)
    books = {k: load_workbook(p) for k, p in paths.items()}
    return {"res": res, "sel": sel, "paths": paths, "books": books}


def _head_row(ws, first: str, col: int = 1, start: int = 1) -> int:
    """The first row from ``start`` on whose column ``col`` holds ``first``."""
    return next(r for r in range(start, ws.max_row + 1) if ws.cell(r, col).value == first)


def _saved(x: float) -> float:
    """``x`` as the file holds it: openpyxl writes numbers with 16 significant digits."""
    return float(f"{x:.16g}")


def _width(ws, row: int) -> int:
    """The last column of ``row`` holding a value."""
    return max(c.column for c in ws[row] if c.value is not None)


# ------------------------------------------------------------------ tests
def test_table_heads_are_white_on_blue_and_wrapped(case):
    book = case["books"]["selection"]
    summary = book["Summary"]
    heads = [(summary, _head_row(summary, "Gripper", col=2)),
             (summary, _head_row(summary, "Input")),
             (summary, _head_row(summary, "Gripper", col=2,
                                 start=_head_row(summary, "Input") + 1)),
             (book["Inputs"], 1), (book["X"], _head_row(book["X"], "WP")),
             (book["Selection loads"], 4), (book["Assumptions"], 1), (book["Provenance"], 1)]
    for ws, r in heads:
        cells = ws[r][:_width(ws, r)]
        assert len(cells) >= 2, (ws.title, r)
        for c in cells:
            assert (c.font, c.fill, c.alignment) == (HEAD, HEAD_FILL, HEAD_ALIGN), c.coordinate
    assert book["Inputs"]["A2"].fill.fill_type is None          # the rows below are plain
    assert summary.row_dimensions[heads[0][1]].height == 45


def test_summary_marks_recommended_and_invalid_rows(case):
    ws = case["books"]["plain"]["Summary"]
    head = _head_row(ws, "Cable")
    cols = {ws.cell(head, c).value: c for c in range(1, _width(ws, head) + 1)}
    rows = {ws.cell(r, cols["Surface pair"]).value: r for r in range(head + 1, ws.max_row + 1)}
    assert set(rows) == {"SP1", "SP2"}
    sp1, sp2 = rows["SP1"], rows["SP2"]
    assert ws.cell(sp1, cols["Validity"]).value == "not valid at WP 2 (see the cable sheet)"
    assert ws.cell(sp2, cols["Required force [N]"]).value == "cannot hold"
    assert ws.cell(sp1, cols["Recommended"]).value == "yes"     # SP2 cannot hold
    for c in range(1, len(cols) + 1):
        bad = c in (5, 6, 9)
        assert ws.cell(sp1, c).fill == (BAD_FILL if bad else BEST_FILL), c
        assert ws.cell(sp2, c).fill.fill_type is None, c
    force = ws.cell(sp1, cols["Required force [N]"])
    sp1_forces = case["res"].cables[0].grippers["a"].pairs[0].forces
    assert force.value == _saved(max(sp1_forces)) and force.number_format == "0.0"
    assert ws.cell(head + 1, 1).number_format == "General"     # text keeps no format


def test_purchasing_lines_candidates_and_their_colours(case):
    ws = case["books"]["selection"]["Summary"]
    last = get_column_letter(len(SEL_HEAD))
    merged = {str(r) for r in ws.merged_cells.ranges}
    assert {f"A2:{last}2", f"A3:{last}3"} <= merged
    buy, note = ws["A2"], ws["A3"]
    assert buy.value.startswith("Buy Test GOOD (T-5)")
    assert (buy.font, buy.fill, buy.alignment) == (BOLD, BEST_FILL, WRAP_TOP)
    assert "ILLUSTRATIVE" in note.value and note.font == WARN_FONT
    head = _head_row(ws, "Model", col=4)
    cols = {v: c for c, v in enumerate(SEL_HEAD, start=1)}
    rows = list(range(head + 1, _head_row(ws, "Selection inputs")))[:-1]
    assert len(rows) == 12                                      # 6 models × 2 pairs
    sel = {(c.surface_pair, f"{c.vendor} {c.model}"): c for c in case["sel"].candidates}
    for r in rows:
        cand = sel[(ws.cell(r, 3).value, ws.cell(r, cols["Model"]).value)]
        for c in range(1, len(SEL_HEAD) + 1):
            cell = ws.cell(r, c)
            assert cell.fill == (PASS_FILL if cand.passes else FAIL_FILL), cell.coordinate
            assert cell.font.b is bool(cand.recommended), cell.coordinate
        mass = ws.cell(r, cols["Mass [kg]"])
        assert mass.value == _saved(cand.mass) and mass.number_format == "0.00"


def test_cable_sheet_values_formats_and_marks(case):
    ws = case["books"]["selection"]["X"]
    gr = case["res"].cables[0].grippers["a"]
    head = _head_row(ws, "WP")
    cols = {ws.cell(head, c).value: c for c in range(1, _width(ws, head) + 1)}
    assert list(cols) == ["WP", "time [s]", "Fx [N]", "Fy [N]", "Fz [N]", "Tx [N·m]",
                          "Ty [N·m]", "Tz [N·m]", "SP1 [N]", "SP2 [N]", "SP1 6DLS [N]",
                          "SP2 6DLS [N]", "validity"]
    n = case["res"].cables[0].n_waypoints
    for k in range(n + 1):
        r = head + 1 + k
        wrench = gr.wrench_cci[min(k, n - 1)] + (gr.mating_cci if k == n else 0)
        for j in range(6):
            cell = ws.cell(r, 3 + j)
            assert cell.value == _saved(wrench[j]) and cell.number_format == "0.000"
        for j, pf in enumerate(gr.pairs):
            exact, lp = ws.cell(r, 9 + j), ws.cell(r, 11 + j)
            assert exact.number_format == lp.number_format == "0.0"
            expect = "cannot hold" if math.isinf(pf.forces[k]) else _saved(pf.forces[k])
            assert exact.value == expect
            marked = (j, k) == (0, 2)
            assert lp.value == (f"▼ {pf.forces_6dls[k]:.1f}" if marked
                                else _saved(pf.forces_6dls[k]))
            assert (lp.fill == LOW_FILL) if marked else (lp.fill.fill_type is None)
            bad = (j, k) == (0, 1)
            assert (exact.fill == BAD_FILL) if bad else (exact.fill.fill_type is None)
        validity = ws.cell(r, cols["validity"])
        assert validity.value == ("overstretched" if k == 1 else "ok")
        assert (validity.fill == BAD_FILL) if k == 1 else (validity.fill.fill_type is None)
    assert ws.cell(head + 1, 9 + 1).value == "cannot hold"      # SP2 at WP 1
    assert ws.cell(head + 1, 9 + 1).data_type == "s"


def test_a_gripper_without_pairs_names_why_a_waypoint_is_invalid(case, tmp_path):
    """A gripper with no surface pairs still shows the cable wrench per waypoint: a
    waypoint outside the model's validity says why in its validity column, in red."""
    res = copy.deepcopy(case["res"])
    cab = res.cables[0]
    cab.grippers["a"].pairs = []
    cab.status = ["ok"] * cab.n_waypoints
    cab.status[2] = "overstretched"
    report.write_report(res, tmp_path / "r.xlsx")
    ws = load_workbook(tmp_path / "r.xlsx")["X"]
    head = _head_row(ws, "WP")
    assert [ws.cell(head, c).value for c in range(1, 10)] == [
        "WP", "time [s]", "Fx [N]", "Fy [N]", "Fz [N]", "Tx [N·m]", "Ty [N·m]", "Tz [N·m]",
        "validity"]
    for k in range(cab.n_waypoints):
        cell = ws.cell(head + 1 + k, 9)
        assert cell.value == ("overstretched" if k == 2 else "ok")
        assert (cell.fill == BAD_FILL) if k == 2 else (cell.fill.fill_type is None)


def test_user_text_stays_text(case):
    ws = case["books"]["plain"]["Summary"]
    name = ws.cell(_head_row(ws, "Study"), 2)
    assert (name.value, name.data_type, name.quotePrefix) == (NAME_IN_REPORT, "s", True)


def test_a_cable_name_with_a_control_character_still_gives_a_file_that_opens(case, tmp_path):
    """A cable name from the API may hold a control character (the scenario reader refuses
    them): the sheet name and the chart titles drop it, as the cells do, so that the file
    is valid XML."""
    res = copy.deepcopy(case["res"])
    res.cables[0].name = "cab\x07le"
    report.write_report(res, tmp_path / "r.xlsx")
    book = load_workbook(tmp_path / "r.xlsx")
    assert "cable" in book.sheetnames
    with zipfile.ZipFile(tmp_path / "r.xlsx") as z:
        charts = [z.read(n) for n in z.namelist() if n.startswith("xl/charts/")]
    assert charts and not any(b"\x07" in c for c in charts)
    assert any(b"cable, gripper" in c for c in charts)


def test_layout_and_print_setup(case):
    book = case["books"]["selection"]
    widths = {"Inputs": {"A": 44, "B": 22, "C": 9, "D": 75},
              "Assumptions": {"A": 22, "B": 100}, "Provenance": {"A": 36, "B": 70},
              "X": {"A": 12, "B": 9, "C": 10, "U": 10}, "Summary": {"A": 12, "P": 36}}
    for title, expected in widths.items():
        dims = book[title].column_dimensions
        assert {k: dims[k].width for k in expected} == expected, title
    assert book["Inputs"].freeze_panes == "A2"
    plain = case["books"]["plain"]["Summary"].column_dimensions
    assert (plain["A"].width, plain["I"].width) == (18, 13)
    for ws in book.worksheets:
        ps = ws.page_setup
        assert (ps.orientation, ps.paperSize, ps.fitToWidth, ps.fitToHeight) == (
            "landscape", int(ws.PAPERSIZE_A4), 1, 0), ws.title
        assert ws.sheet_properties.pageSetUpPr.fitToPage, ws.title


NS = {"c": "http://schemas.openxmlformats.org/drawingml/2006/chart",
      "a": "http://schemas.openxmlformats.org/drawingml/2006/main",
      "xdr": "http://schemas.openxmlformats.org/drawingml/2006/spreadsheetDrawing"}


def test_chart_plots_the_force_columns_against_the_waypoints(case):
    """One line chart per gripper with pairs: a series per pair from its column of the
    table (title from the head), waypoint labels as categories, markers, y axis "0"."""
    import xml.etree.ElementTree as ET

    raw = workbook_dump(case["paths"]["selection"])["raw"]
    charts = [ET.fromstring(v) for k, v in raw.items() if k.startswith("xl/charts/")]
    assert len(charts) == 1
    chart = charts[0]
    ws = case["books"]["selection"]["X"]
    head = _head_row(ws, "WP")
    first, last = head + 1, head + case["res"].cables[0].n_waypoints + 1
    series = chart.findall(".//c:lineChart/c:ser", NS)
    assert len(series) == 2
    for j, ser in enumerate(series):
        col = get_column_letter(9 + j)
        assert ser.find("c:tx//c:f", NS).text == f"'X'!{col}{head}"
        assert ser.find("c:val//c:f", NS).text == f"'X'!${col}${first}:${col}${last}"
        assert ser.find("c:cat//c:f", NS).text == f"'X'!$A${first}:$A${last}"
        assert ser.find("c:smooth", NS).get("val") == "0"
        assert ser.find("c:marker/c:symbol", NS).get("val") == "circle"
        assert ser.find("c:marker/c:size", NS).get("val") == "5"
    val_ax = chart.find(".//c:valAx", NS)
    assert val_ax.find("c:numFmt", NS).get("formatCode") == "0"
    assert val_ax.find("c:majorGridlines", NS) is not None
    for ax in (val_ax, chart.find(".//c:catAx", NS)):
        assert ax.find("c:delete", NS).get("val") == "0"
    titles = ["".join(t.itertext()) for t in chart.iter(f"{{{NS['c']}}}title")]
    assert titles == ["X, gripper a", "waypoint (4* = mounted + mating force)",
                      "required force per jaw [N]"]
    drawing = ET.fromstring(raw["xl/drawings/drawing1.xml"])
    anchor = drawing.find(".//xdr:from", NS)
    assert (anchor.find("xdr:col", NS).text, anchor.find("xdr:row", NS).text) == ("14", "2")


def test_a_run_folder_states_one_date_in_results_json_and_the_report(case, tmp_path,
                                                                      monkeypatch):
    """results.json and report.xlsx of one run give the same date, even when the clock
    passes a second between writing the two (here it does at every reading)."""
    import json
    from datetime import UTC, datetime, timedelta

    from solver import results_io
    from solver.runner import write_outputs

    ticks = iter(range(1000))

    class Clock(datetime):
        @classmethod
        def now(cls, tz=None):
            return datetime(2026, 1, 1, tzinfo=UTC) + timedelta(seconds=next(ticks))

    monkeypatch.setattr(results_io, "datetime", Clock)
    write_outputs(case["res"], tmp_path / "out", plots=False)
    doc = json.loads((tmp_path / "out" / "results.json").read_text(encoding="utf-8"))
    sheet = load_workbook(tmp_path / "out" / "report.xlsx")["Provenance"]
    dates = [r[1] for r in sheet.iter_rows(values_only=True) if r[0] == "date (UTC)"]
    assert dates == [doc["provenance"]["date"]] == ["2026-01-01T00:00:00+00:00"]
