"""Editing through the main window with real key and mouse events (pytest-qt, Xvfb):
what the user typed is what Ctrl+S saves (shortest exact quantities, compact face
arrays); the motion speeds in the summary strip are undoable edits; a refused single
field says why beneath itself and in the status bar, not only in a tooltip."""

from __future__ import annotations

import os
import tomllib

import numpy as np
import pytest

os.environ.setdefault("QT_API", "pyside6")
pytest.importorskip("pyvistaqt")

from desktop_helpers import (  # noqa: E402
    STUDY_TIMEOUT_MS,
    filleted_prism,
    open_main_window,
    write_small_scenario,
)
from PySide6.QtCore import QStandardPaths, Qt  # noqa: E402
from PySide6.QtTest import QTest  # noqa: E402
from PySide6.QtWidgets import QApplication  # noqa: E402

pytestmark = pytest.mark.gui
CTRL = Qt.KeyboardModifier.ControlModifier
LEFT = Qt.MouseButton.LeftButton


@pytest.fixture
def window(qtbot, tmp_path, monkeypatch):
    from desktop.document import ScenarioDocument
    from desktop.main_window import MainWindow

    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("CABLEGRASP_AUTOSAVE_DIR", str(tmp_path / "autosave"))
    QStandardPaths.setTestModeEnabled(True)
    folder = tmp_path / "study"
    path = write_small_scenario(folder)
    filleted_prism(max_edge=2.0).export(folder / "plug.stl")  # ~7000 faces
    w = MainWindow(ScenarioDocument(), ask=False)
    qtbot.addWidget(w)
    w.resize(1400, 900)
    w.show()
    assert w.open_file(path)
    w.activateWindow()
    qtbot.waitUntil(w.isActiveWindow)
    yield w
    w.doc.discard_autosave()


def type_into(edit, text: str) -> None:
    """Click into a line edit, select its text, type ``text`` and press Return."""
    QTest.mouseClick(edit, LEFT)
    QTest.keyClick(edit, Qt.Key.Key_A, CTRL)
    QTest.keyClicks(edit, text)
    QTest.keyClick(edit, Qt.Key.Key_Return)


def click_tab(tabs, widget) -> None:
    bar = tabs.tabBar()
    QTest.mouseClick(bar, LEFT, pos=bar.tabRect(tabs.indexOf(widget)).center())
    assert tabs.currentWidget() is widget


def test_ctrl_s_saves_what_was_typed_and_compact_faces(window, qtbot):
    """"350 mm" typed into the metre column is saved as "350 mm" (it is
    0.35000000000000003 m); a surface pair picked from a 7 000-face mesh is saved as a
    compact face array, and the file reads back to the same scenario."""
    from desktop.cable_table import COLUMNS
    from solver.scenario import load_scenario

    w = window
    click_tab(w.editors, w.cable_table)
    t = w.cable_table.table
    t.setCurrentCell(0, COLUMNS.index("length"))
    t.setFocus()
    QTest.keyClick(t, Qt.Key.Key_F2)
    editor = QApplication.focusWidget()
    editor.selectAll()
    QTest.keyClicks(editor, "350 mm")
    QTest.keyClick(editor, Qt.Key.Key_Return)
    qtbot.waitUntil(lambda: w.doc.scenario.cables[0].length != 0.3, timeout=3000)
    assert repr(w.doc.scenario.cables[0].length) == "0.35000000000000003"

    click_tab(w.editors, w.plug_view)
    v = w.plug_view
    n = v.mesh.face_normals
    side_a = set(np.flatnonzero(n[:, 0] > 0.99).tolist())
    side_b = set(np.flatnonzero(n[:, 0] < -0.99).tolist())
    assert len(side_a) > 150
    qtbot.mouseClick(v.new_pair, LEFT)
    v.select_faces(side_a)  # what a click with region growing selects (test_desktop_picking)
    qtbot.mouseClick(v.assign_a, LEFT)
    v.select_faces(side_b)
    qtbot.mouseClick(v.assign_b, LEFT)
    sp = w.doc.scenario.plugs[0].surface_pairs[-1]
    assert set(sp.jaw_a_faces) == side_a

    QTest.keyClick(w, Qt.Key.Key_S, CTRL)
    assert not w.doc.dirty
    text = w.doc.path.read_text(encoding="utf-8")
    assert 'length = "350 mm"' in text
    assert "0000000" not in text and "9999999" not in text
    lines = text.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("jaw_a_faces = ["))
    end = lines.index("]", start)
    assert all(len(ln) <= 88 for ln in lines[start:end])
    assert end - start - 1 < len(side_a) / 10  # many indices per line, not one
    again = load_scenario(w.doc.path)
    assert again.cables[0].length == w.doc.scenario.cables[0].length
    assert again.plugs[0].surface_pairs[-1].jaw_a_faces == sp.jaw_a_faces
    assert tomllib.loads(text)["cables"][0]["length"] == "350 mm"


def test_motion_speeds_in_the_summary_strip(window, qtbot):
    """Typing a speed in the strip is one undoable edit (Ctrl+Z / Ctrl+Y); a speed out of
    the reader's range is refused with its reason beneath the strip and in the status
    bar; the saved file holds the typed speed."""
    from solver.units import VELOCITY, parse_quantity

    w = window
    strip = w.results.summary
    transfer = strip.speeds["transfer_speed"]
    before = w.doc.scenario.settings.motion
    shown = f"{before.transfer_speed * 1e3:g} mm/s"
    assert transfer.text() == shown  # the scenario's value, in the strip's unit
    n = w.doc.undo_stack.count()
    type_into(transfer, "150 mm/s")
    assert w.doc.scenario.settings.motion.transfer_speed == parse_quantity("150 mm/s",
                                                                           VELOCITY)
    assert w.doc.scenario.settings.motion.removal_speed == before.removal_speed
    assert w.doc.undo_stack.count() == n + 1
    assert w.doc.undo_stack.undoText() == "motion speeds"
    QTest.keyClick(w, Qt.Key.Key_Z, CTRL)
    assert w.doc.scenario.settings.motion == before
    assert transfer.text() == shown  # the strip follows undo
    QTest.keyClick(w, Qt.Key.Key_Y, CTRL)
    assert w.doc.scenario.settings.motion.transfer_speed == pytest.approx(0.15)

    rotation = strip.speeds["rotation_speed"]
    type_into(rotation, "-3 deg/s")
    assert w.doc.scenario.settings.motion.rotation_speed == before.rotation_speed
    assert rotation.styleSheet()  # red
    assert strip.note.isVisible()
    assert strip.note.text().startswith("rotation speed: ")
    assert "outside the physical range" in strip.note.text()
    assert w.status.text() == strip.note.text()
    type_into(rotation, "90 deg/s")
    assert not strip.note.isVisible() and w.status.text() == ""
    assert w.doc.scenario.settings.motion.rotation_speed == pytest.approx(np.pi / 2)

    QTest.keyClick(w, Qt.Key.Key_S, CTRL)
    motion = tomllib.loads(w.doc.path.read_text(encoding="utf-8"))["settings"]["motion"]
    assert motion["transfer_speed"] == "150 mm/s"
    assert motion["rotation_speed"] == "90 deg/s"


@pytest.mark.parametrize("where", ["removal height", "gravity", "grasp axis"])
def test_refused_field_says_why_beneath_it_and_in_the_status_bar(window, qtbot, where):
    from desktop.widgets import FieldNote

    w = window
    if where == "grasp axis":
        click_tab(w.editors, w.plug_view)
        v = w.plug_view
        v.pair_list.setCurrentRow(0)
        if v.axis_auto.isChecked():
            qtbot.mouseClick(v.axis_auto, LEFT)
        edit, bad = v.axis_edits[1], "1 m"
        expect = "grasp axis y: "
    else:
        click_tab(w.editors, w.trajectory)
        if where == "removal height":
            edit, bad, expect = w.trajectory.end_a.removal, "-5 mm", "removal height: "
        else:
            edit, bad, expect = w.trajectory.gravity[2], "9.81 N", "gravity (world) z: "
    before = w.doc.scenario
    edit.parentWidget().window().activateWindow()
    type_into(edit, bad)
    assert w.doc.scenario == before  # never reaches the scenario
    note = next(n for n in w.findChildren(FieldNote) if edit in n.edits)
    qtbot.waitUntil(note.isVisible, timeout=2000)
    assert note.text().startswith(expect), note.text()
    assert w.status.text() == note.text()
    assert note.text().removeprefix(expect) in edit.toolTip()
    # beneath the field: below its bottom edge, overlapping it horizontally
    top_left = note.mapTo(w, note.rect().topLeft())
    field_bottom = edit.mapTo(w, edit.rect().bottomLeft())
    assert 0 <= top_left.y() - field_bottom.y() < 60
    assert top_left.x() <= edit.mapTo(w, edit.rect().bottomRight()).x()
    img = note.grab().toImage()
    reds = sum(1 for x in range(0, img.width(), 2) for y in range(img.height())
               if img.pixelColor(x, y).red() > 140 and img.pixelColor(x, y).green() < 90)
    assert reds > 10  # drawn, in red
    type_into(edit, "0" if where != "removal height" else "40 mm")
    assert not note.isVisible() and w.status.text() == ""


@pytest.fixture
def plain_window(qtbot, tmp_path, monkeypatch):
    with open_main_window(qtbot, tmp_path, monkeypatch,
                          write_small_scenario(tmp_path / "study"), active=True) as w:
        yield w


def test_edit_and_rerun_touch_only_what_changed(plain_window, qtbot):
    """A cable parameter typed into the table and the re-run (F5) redraw only what
    changed: no plug-view render, one scene render each, the scene's plug actors and the
    curves' axes kept; the re-run reuses nothing of the edited cable but shows its rod."""
    from desktop.cable_table import COLUMNS
    from desktop.render import RenderCounter

    w = plain_window
    with qtbot.waitSignal(w.study_finished, timeout=STUDY_TIMEOUT_MS):
        QTest.keyClick(w, Qt.Key.Key_F5)
    qtbot.waitUntil(lambda: w.worker is None, timeout=10_000)
    click_tab(w.editors, w.cable_table)  # a new layout: the views resize (and render)
    qtbot.wait(100)
    scene = RenderCounter(w.scene.plotter)
    plug = RenderCounter(w.plug_view.plotter)
    plug_actors = dict(w.scene._actors["cable 1"].plugs)
    axes = list(w.results.figure.axes)
    assert axes and all(ax.lines for ax in axes)

    t = w.cable_table.table
    t.setCurrentCell(0, COLUMNS.index("rho_L"))
    t.setFocus()
    QTest.keyClick(t, Qt.Key.Key_F2)
    editor = QApplication.focusWidget()
    editor.selectAll()
    QTest.keyClicks(editor, "0.5 kg/m")
    QTest.keyClick(editor, Qt.Key.Key_Return)
    qtbot.waitUntil(lambda: w.doc.scenario.cables[0].parameters["rho_L"] == 0.5,
                    timeout=3000)
    qtbot.wait(50)
    assert plug.take() == 0  # a cable edit leaves the plug view alone
    assert scene.take() == 1
    assert w.scene._actors["cable 1"].plugs == plug_actors  # kept, not rebuilt
    assert w.scene._actors["cable 1"].tube_scalars is None  # stale: the grey stand-in
    assert "out of date" in w.results.stale.text()

    with qtbot.waitSignal(w.study_finished, timeout=STUDY_TIMEOUT_MS):
        QTest.keyClick(w, Qt.Key.Key_F5)
    qtbot.waitUntil(lambda: w.worker is None, timeout=10_000)
    qtbot.wait(50)
    assert plug.take() == 0
    assert scene.take() == 1
    assert w.scene._actors["cable 1"].plugs == plug_actors
    assert w.scene._actors["cable 1"].tube_scalars == "curvature [1/m]"
    assert w.results.figure.axes == axes and all(ax.lines for ax in axes)  # reused
    assert w.result.scenario.cables[0].parameters["rho_L"] == 0.5
    assert w.results.stale.text() == ""
    scene.close()
    plug.close()
