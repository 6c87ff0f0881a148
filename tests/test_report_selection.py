"""The Excel report with a selection: page 1 for purchasing, validity and 6DLS marks."""

from __future__ import annotations

import copy

import pytest
from openpyxl import load_workbook
from selection_cases import flat_jaw_files

from solver.report import BAD_FILL, FAIL_FILL, LOW_FILL, PASS_FILL, write_report
from solver.scenario import load_scenario
from solver.selection import select, settings_from_scenario
from solver.study import run_study


@pytest.fixture(scope="module")
def book(tmp_path_factory):
    folder = tmp_path_factory.mktemp("report")
    sc = load_scenario(flat_jaw_files(folder / "case",
                                      plug_keys='permissible_pressure = "0.9 MPa"'))
    res = run_study(sc)
    sel = select(res, settings_from_scenario(sc))
    res = copy.deepcopy(res)
    pf = res.cables[0].grippers["a"].pairs[0]
    pf.status[1] = "overstretched"               # WP 2 outside the model's validity
    pf.forces_6dls[2] = 0.9 * pf.forces[2]         # WP 3: the 6DLS route under-sizes
    write_report(res, folder / "report.xlsx", selection=sel)
    return load_workbook(folder / "report.xlsx")


def _rgb(cell) -> str:
    return cell.fill.fgColor.rgb[-6:]


def test_page_one_opens_with_the_purchase_line(book):
    ws = book.worksheets[0]
    assert ws.title == "Summary"
    assert ws["A2"].value.startswith("Buy Test GOOD (T-5) for cable X, gripper a, surface "
                                     "pair SP1: needs 30.0 N per jaw (×2 = 60.0 N), has "
                                     "100.0 N; limiting margin: Mx 25 %; holds down to μ = ")
    assert "ILLUSTRATIVE" in ws["A3"].value


def test_candidate_table_colours_and_limiting_checks(book):
    ws = book.worksheets[0]
    head = next(r for r in range(1, 40) if ws.cell(r, 1).value == "Cable"
                and ws.cell(r, 4).value == "Model")
    cols = {ws.cell(head, c).value: c for c in range(1, 20) if ws.cell(head, c).value}
    rows = {ws.cell(r, cols["Model"]).value: r for r in range(head + 1, head + 7)}
    assert set(rows) == {f"Test {m}" for m in ("WEAK", "SHORT", "SOFTGUIDE", "CRUSHER",
                                               "GOOD", "HEAVY")}
    lim = cols["Limiting check"]
    assert ws.cell(rows["Test SOFTGUIDE"], lim).value == "Mx 0.75 N*m > 0.5 N*m"
    assert ws.cell(rows["Test CRUSHER"], lim).value == "pressure 1 MPa > 0.9 MPa"
    assert _rgb(ws.cell(rows["Test SOFTGUIDE"], 1)) == FAIL_FILL.fgColor.rgb[-6:]
    assert _rgb(ws.cell(rows["Test GOOD"], 1)) == PASS_FILL.fgColor.rgb[-6:]
    assert ws.cell(rows["Test GOOD"], cols["Recommended"]).value == "yes"
    assert ws.cell(rows["Test GOOD"], cols["Mx [N·m]"]).value == pytest.approx(0.75, rel=1e-6)
    inputs = [ws.cell(r, 1).value for r in range(head, ws.max_row + 1)]
    assert "gripper catalogue file" in inputs and "safety factor S" in inputs


def test_invalid_waypoints_red_with_reason_and_6dls_marks(book):
    ws = book["X"]
    head = next(r for r in range(1, 20) if ws.cell(r, 1).value == "WP")
    cols = {ws.cell(head, c).value: c for c in range(1, 20) if ws.cell(head, c).value}
    wp = {ws.cell(r, 1).value: r for r in range(head + 1, head + 5)}
    assert ws.cell(wp["2"], cols["validity"]).value == "overstretched"
    assert _rgb(ws.cell(wp["2"], cols["SP1 [N]"])) == BAD_FILL.fgColor.rgb[-6:]
    assert ws.cell(wp["1"], cols["validity"]).value == "ok"
    low = ws.cell(wp["3"], cols["SP1 6DLS [N]"])
    assert low.value.startswith("▼ 27.0") and _rgb(low) == LOW_FILL.fgColor.rgb[-6:]
    assert isinstance(ws.cell(wp["1"], cols["SP1 6DLS [N]"]).value, float)
    # the summary's validity column names the reason, in red
    summ = book.worksheets[0]
    cells = [c for row in summ.iter_rows() for c in row
             if c.value == "not valid at WP 2 (see the cable sheet)"]
    assert cells and _rgb(cells[0]) == BAD_FILL.fgColor.rgb[-6:]


def test_selection_loads_sheet_names_the_governing_case(book):
    ws = book["Selection loads"]
    head = {ws.cell(4, c).value: c for c in range(1, 16)}
    assert ws.cell(5, head["F* [N]"]).value == pytest.approx(30.0, rel=1e-6)
    assert ws.cell(5, head["|Mx| [N·m]"]).value == pytest.approx(0.75, rel=1e-6)
    assert ws.cell(5, head["Governing acceleration direction (EC)"]).value == "-"
