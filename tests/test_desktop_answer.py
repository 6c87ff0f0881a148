"""The answer on screen and the file bugs of issue 16: summary strip with an editable
safety factor, maximum and safety-factor line on the curves, engineering formatting and
highlighted rows in the table, Save As without a stale autosave, a new file not called
".bak", export provenance of unsaved edits, Ctrl+Y redo, no "-2.18e-18" in axis fields,
loading a new plug mesh asks what happens to the old pairs."""

from __future__ import annotations

import dataclasses
import json
import os

import numpy as np
import pytest

os.environ.setdefault("QT_API", "pyside6")
pytest.importorskip("pyvistaqt")

from desktop_helpers import (  # noqa: E402
    STUDY_TIMEOUT_MS,
    open_main_window,
    when_open,
    write_small_scenario,
)
from PySide6.QtCore import Qt  # noqa: E402
from PySide6.QtTest import QTest  # noqa: E402

pytestmark = pytest.mark.gui


@pytest.fixture
def window(qtbot, tmp_path, monkeypatch):
    with open_main_window(qtbot, tmp_path, monkeypatch,
                          write_small_scenario(tmp_path / "study")) as w:
        yield w


@pytest.fixture
def solved(window, qtbot):
    with qtbot.waitSignal(window.study_finished, timeout=STUDY_TIMEOUT_MS):
        window.run_study()
    qtbot.waitUntil(lambda: window.worker is None, timeout=10_000)
    return window


def test_summary_strip_safety_factor_and_curves(solved, qtbot):
    from solver.governing import pair_summaries

    w = solved
    res = w.result
    s = next(x for x in pair_summaries(res) if x.gripper == "a" and x.recommended)
    text = w.results.summary.label.text()
    assert "<b>a</b>:" in text and "<b>b</b>:" in text and s.surface_pair in text
    from desktop.formatting import eng

    assert eng(s.max_force, "N") in text and eng(2.0 * s.max_force, "N") in text
    ax = w.results.figure.axes[0]
    sf_lines = [ln for ln in ax.lines if np.allclose(ln.get_ydata(), 2.0 * s.max_force)]
    assert sf_lines, "the safety-factor line is drawn at S × max"
    assert any(t.get_text().startswith("max ") for t in ax.texts)

    # edit the safety factor with the keyboard: one undoable edit, results stay valid
    box = w.results.summary.sf
    box.selectAll()
    QTest.keyClicks(box, "3")
    QTest.keyClick(box, Qt.Key.Key_Return)
    assert w.doc.scenario.settings.safety_factor == pytest.approx(3.0)
    assert w.results.stale.text() == ""
    assert eng(3.0 * s.max_force, "N") in w.results.summary.label.text()
    ax = w.results.figure.axes[0]
    assert any(np.allclose(ln.get_ydata(), 3.0 * s.max_force) for ln in ax.lines)
    w.doc.undo_stack.undo()
    assert w.results.summary.sf.value() == pytest.approx(2.0)


def test_table_format_highlight_and_keyboard(solved, qtbot):
    w = solved
    t = w.results.table
    headers = [t.horizontalHeaderItem(c).text() for c in range(t.columnCount())]
    assert headers[:3] == ["waypoint", "status", "time [s]"]
    col = headers.index("a: SP1 [N]")
    texts = [t.item(r, col).text() for r in range(t.rowCount())]
    assert all(x.endswith(" N") or x.endswith("kN") or x in ("n/a", "cannot hold")
               for x in texts)
    assert all("e-" not in x for r in range(t.rowCount()) for x in
               [t.item(r, c).text() for c in range(t.columnCount()) if t.item(r, c)])
    bold = [r for r in range(t.rowCount()) if t.item(r, col).font().bold()]
    pf = w.result.cables[0].grippers["a"].pairs[0]
    assert bold == [int(np.nanargmax(pf.forces))]
    assert all(t.horizontalHeaderItem(c).toolTip() for c in range(t.columnCount()))
    # the current waypoint's row follows the scene
    w.scene.set_waypoint(3)
    assert t.item(2, 0).background().color().name() == "#dbe9ff"
    assert t.item(0, 0).background().style() == Qt.BrushStyle.NoBrush
    # keyboard on the curves: → steps the waypoint; Tab leaves the table
    w.results.tabs.setCurrentIndex(0)
    w.activateWindow()
    w.results.canvas.setFocus()
    qtbot.waitUntil(w.results.canvas.hasFocus)
    QTest.keyClick(w.results.canvas, Qt.Key.Key_Right)
    assert w.scene.waypoint() == 4
    assert w.results.marker_x() and len(set(w.results.marker_x())) >= 1
    assert not t.tabKeyNavigation()


def test_engineering_format():
    from desktop.formatting import eng

    assert eng(1234.5, "N") == "1.234 kN"
    assert eng(0.0123, "N·m") == "12.3 mN·m"
    assert eng(-2.18e-18, "", scale=1.0) == "0"
    assert eng(1e-15, "N", scale=400.0) == "0 N"
    assert eng(float("nan"), "N") == "n/a" and eng(float("inf"), "N") == "cannot hold"


def test_export_of_unsaved_edits_writes_what_was_solved(window, qtbot, tmp_path):
    import hashlib

    w = window
    w.cable_table.set_cell(0, "rho_L", "0.5 kg/m")  # unsaved edit, then solve it
    with qtbot.waitSignal(w.study_finished, timeout=STUDY_TIMEOUT_MS):
        w.run_study()
    qtbot.waitUntil(lambda: w.worker is None, timeout=10_000)
    out = tmp_path / "export"
    written = w.export_to(out)
    assert out / "solved_scenario.toml" in written
    assert "unsaved changes" in w.status.text()
    meta = json.loads((out / "results.json").read_text(encoding="utf-8"))
    digest = hashlib.sha256((out / "solved_scenario.toml").read_bytes()).hexdigest()
    assert digest in json.dumps(meta)
    on_disk = hashlib.sha256(w.doc.path.read_bytes()).hexdigest()
    assert on_disk not in json.dumps(meta)
    from solver.scenario import load_scenario

    assert load_scenario(out / "solved_scenario.toml").cables[0].parameters["rho_L"] == \
        pytest.approx(0.5)


def test_save_as_new_file_autosave_and_redo(window, qtbot, tmp_path):
    w = window
    w.cable_table.set_cell(0, "rho_L", "0.5 kg/m")
    old_autosave = w.doc.autosave()
    assert old_autosave.exists()
    new = tmp_path / "elsewhere" / "copy.toml"
    new.parent.mkdir()
    assert w.save_to(new)
    assert not old_autosave.exists()  # Save As leaves no false recovery behind
    assert ".bak" not in w.status.text()  # a brand-new file has no previous version
    w.cable_table.set_cell(0, "rho_L", "0.6 kg/m")
    assert w.save_to(new)
    assert ".bak" in w.status.text()
    # Ctrl+Z, then Ctrl+Y redoes
    w.activateWindow()
    qtbot.waitUntil(w.isActiveWindow)
    QTest.keyClick(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert w.doc.scenario.cables[0].parameters["rho_L"] == pytest.approx(0.5)
    QTest.keyClick(w, Qt.Key.Key_Y, Qt.KeyboardModifier.ControlModifier)
    assert w.doc.scenario.cables[0].parameters["rho_L"] == pytest.approx(0.6)


def test_grasp_axis_fields_show_no_round_off(window):
    pv = window.plug_view
    pv.pair_list.setCurrentRow(0)
    texts = [e.text() for e in pv.axis_edits]
    assert texts == ["1", "0", "0"] or texts == ["-1", "0", "0"], texts


def test_new_plug_mesh_asks_about_index_pairs(window, qtbot, tmp_path):
    import trimesh

    w = window
    pv = w.plug_view
    sc = w.doc.scenario
    plug = sc.plugs[0]
    pairs = plug.surface_pairs + (dataclasses.replace(plug.surface_pairs[0], name="big",
                                                      jaw_a=None, jaw_b=None,
                                                      jaw_a_faces=(0, 1),
                                                      jaw_b_faces=(2, 3)),
                                  dataclasses.replace(plug.surface_pairs[0], name="far",
                                                      jaw_a=None, jaw_b=None,
                                                      jaw_a_faces=(0,),
                                                      jaw_b_faces=(500,)))
    w.doc.apply(dataclasses.replace(sc, plugs=(dataclasses.replace(
        plug, surface_pairs=pairs),)), "index pairs")
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=10.0)  # 320 faces
    mesh.apply_translation([0, 0, -12.0])
    path = tmp_path / "new plug.stl"
    mesh.export(path)

    def keep_valid(dlg):
        dlg.keep_valid.setChecked(True)
        dlg.accept()

    when_open(lambda: pv.mesh_dialog, keep_valid)
    assert pv.set_plug_mesh(path)
    new = w.doc.scenario.plugs[0]
    assert new.name == "new plug"  # not silently kept
    assert new.cci.position[2] == pytest.approx(-0.022)  # default CCI of the new mesh
    assert [sp.name for sp in new.surface_pairs] == ["SP1", "big"]  # "far": face 500 gone
    assert "far" in w.status.text()
    assert all(c.plug_a in (None, "new plug") for c in w.doc.scenario.cables)
    # Cancel keeps everything
    when_open(lambda: pv.mesh_dialog, lambda d: d.reject())
    before = w.doc.scenario
    assert not pv.set_plug_mesh(path)
    assert w.doc.scenario is before
    # a broken mesh: the error dialog's text names the file
    bad = tmp_path / "broken.stl"
    bad.write_text("solid x\nendsolid x\n")
    assert not pv.set_plug_mesh(bad)
    assert "broken.stl" in w.status.text()


def test_cable_table_feedback_stays_red_when_selected(window, qtbot):
    from PySide6.QtWidgets import QApplication

    from desktop.cable_table import COLUMNS

    w = window
    w.editors.setCurrentWidget(w.cable_table)
    t = w.cable_table.table
    col = COLUMNS.index("EI1")
    w.activateWindow()
    qtbot.waitUntil(w.isActiveWindow)
    t.setCurrentCell(0, col)
    t.setFocus()
    QTest.keyClick(t, Qt.Key.Key_F2)
    editor = QApplication.focusWidget()
    editor.selectAll()
    QTest.keyClicks(editor, "0.4 kg")  # not a bending stiffness
    QTest.keyClick(editor, Qt.Key.Key_Return)
    qtbot.waitUntil(lambda: w.cable_table.cell_error(0, "EI1") != "", timeout=3000)
    reason = w.cable_table.cell_error(0, "EI1")
    assert "EI1" in reason
    assert reason in w.cable_table.message.text() and reason in w.status.text()
    # selected, the cell is still red
    t.setCurrentCell(0, col)
    qtbot.wait(20)
    img = t.viewport().grab().toImage()
    rect = t.visualItemRect(t.item(0, col))
    c = img.pixelColor(rect.left() + 2, rect.top() + 2)
    assert c.red() > 150 and c.red() > c.green() + 60, c.name()
    # header tooltips name meaning and unit; an override is marked
    assert "bending stiffness" in t.horizontalHeaderItem(col).toolTip()
    assert "N*m^2" in t.horizontalHeaderItem(col).toolTip()
    w.cable_table.set_cell(0, "rho_L", "0.5 kg/m")
    item = t.item(0, COLUMNS.index("rho_L"))
    assert item.font().bold() and "overrides the library value" in item.toolTip()
