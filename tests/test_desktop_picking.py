"""Plug view with a real mouse (Xvfb): QTest clicks on the VTK widget at the projected
centre of a face select its smooth region; shift adds, ctrl removes, a drag rotates,
the background selects nothing. Also: region growing on filleted and curved bodies,
the keyboard face dialog, pair colours, F2 / Delete, the measure tool, standard views."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("QT_API", "pyside6")
pytest.importorskip("pyvistaqt")

from desktop_helpers import (  # noqa: E402
    filleted_prism,
    needs_display,
    when_open,
    write_small_scenario,
)
from PySide6.QtCore import QPoint, QStandardPaths, Qt  # noqa: E402
from PySide6.QtTest import QTest  # noqa: E402
from PySide6.QtWidgets import QApplication  # noqa: E402

pytestmark = [pytest.mark.gui3d, needs_display]
LEFT = Qt.MouseButton.LeftButton
NONE = Qt.KeyboardModifier.NoModifier


@pytest.fixture
def view(qtbot, tmp_path):
    from desktop.document import ScenarioDocument
    from desktop.plug_view import PlugView

    QStandardPaths.setTestModeEnabled(True)
    doc = ScenarioDocument()
    doc.open(write_small_scenario(tmp_path / "s"))
    v = PlugView(doc)
    qtbot.addWidget(v)
    v.resize(1000, 650)
    v.show()
    qtbot.waitExposed(v)
    v.plotter.render()
    yield v
    v.close_view()


def _face(v, normal) -> int:
    """The largest face with this outward normal."""
    n = v.mesh.face_normals @ np.asarray(normal, float)
    cand = np.flatnonzero(n > 0.99)
    return int(cand[np.argmax(v.mesh.area_faces[cand])])


def click(v, pos: QPoint, modifier=NONE) -> None:
    w = v.plotter.interactor
    QTest.mousePress(w, LEFT, modifier, pos)
    QTest.mouseRelease(w, LEFT, modifier, pos)


def test_click_selects_face_region_shift_adds_ctrl_removes(view):
    v = view
    fx, fy = _face(v, [1, 0, 0]), _face(v, [0, 1, 0])
    side_x = {int(f) for f in np.flatnonzero(v.mesh.face_normals[:, 0] > 0.99)}
    side_y = {int(f) for f in np.flatnonzero(v.mesh.face_normals[:, 1] > 0.99)}
    click(v, v.widget_point(fx))
    assert v.selection == side_x
    click(v, v.widget_point(fy), Qt.KeyboardModifier.ShiftModifier)
    assert v.selection == side_x | side_y
    click(v, v.widget_point(fx), Qt.KeyboardModifier.ControlModifier)
    assert v.selection == side_y
    click(v, v.widget_point(fy))  # a plain click replaces
    assert v.selection == side_y
    click(v, QPoint(4, 4), Qt.KeyboardModifier.ShiftModifier)  # background: no change
    assert v.selection == side_y
    assert "2 faces selected" in v.sel_label.text()


def test_drag_rotates_and_does_not_select(view, qtbot):
    v = view
    w = v.plotter.interactor
    before = np.array(v.plotter.camera.position)
    start = v.widget_point(_face(v, [1, 0, 0]))
    QTest.mousePress(w, LEFT, NONE, start)
    for k in range(1, 6):
        QTest.mouseMove(w, start + QPoint(12 * k, 4 * k))
    QTest.mouseRelease(w, LEFT, NONE, start + QPoint(60, 20))
    qtbot.wait(10)
    assert not v.selection
    assert np.linalg.norm(np.array(v.plotter.camera.position) - before) > 1e-6


def test_filleted_side_stops_at_its_fillet(view, tmp_path):
    """A filleted body of ~7000 faces (fillet facets 5.6° apart at the wall): a click
    selects exactly its flat wall, not the fillets (the old 20°-between-neighbours rule
    took almost every wall face)."""
    from desktop.meshes import FaceGraph, GrowRule, grow_selection

    body = filleted_prism(max_edge=4.0)
    assert 4000 < len(body.faces) < 8000
    body.export(tmp_path / "rounded.stl")
    seed = int(np.argmax(body.face_normals[:, 0] * body.area_faces))
    flat = set(np.flatnonzero(body.face_normals[:, 0] > 1 - 1e-9).tolist())
    assert FaceGraph(body).region(seed, GrowRule()) == flat
    assert len(grow_selection(body, seed, 20.0)) > 0.8 * len(body.faces)  # the old rule

    # through the view with a real click, after loading this mesh as the plug
    v = view
    when_open(lambda: v.mesh_dialog, lambda d: d.accept())
    assert v.set_plug_mesh(tmp_path / "rounded.stl")
    assert len(v.mesh.faces) == len(body.faces)
    v.set_view("front")
    face = _face(v, [0, -1, 0])
    click(v, v.widget_point(face))
    assert v.selection == set(np.flatnonzero(v.mesh.face_normals[:, 1] < -1 + 1e-9).tolist())


def test_curved_mode_selects_half_a_cylinder():
    import trimesh

    from desktop.meshes import FaceGraph, GrowRule

    cyl = trimesh.creation.cylinder(radius=10.0, height=30.0, sections=48)
    g = FaceGraph(cyl)
    seed = int(np.argmax(cyl.face_normals[:, 0]))
    flat = g.region(seed, GrowRule())
    half = g.region(seed, GrowRule(mode="curved", sweep_deg=90.0))
    n = cyl.face_normals
    side = np.abs(n[:, 2]) < 1e-6
    assert len(flat) <= 6  # a flat rule stops after a few facets
    assert all(abs(n[f, 2]) < 1e-6 and n[f, 0] > -0.1 for f in half)  # no caps, one half
    assert len(half) >= 0.45 * side.sum()
    whole = g.region(seed, GrowRule(mode="curved", sweep_deg=180.0))
    assert whole == set(np.flatnonzero(side).tolist())
    assert abs(abs(g.curved_axis(seed, 20.0)[2]) - 1) < 1e-9


def test_keyboard_face_dialog(view, qtbot):
    v = view
    fx = _face(v, [1, 0, 0])

    def fill_indices(dlg):
        QTest.keyClicks(dlg.indices, f"{fx}, 0-1")
        QTest.keyClick(dlg.indices, Qt.Key.Key_Return)

    v.activateWindow()
    qtbot.waitUntil(v.isActiveWindow)
    when_open(lambda: v.face_dialog, fill_indices)
    QTest.keyClick(v, Qt.Key.Key_I, Qt.KeyboardModifier.ControlModifier)
    assert v.selection == {fx, 0, 1}

    def by_normal(dlg):
        dlg.by_normal.setChecked(True)
        for box, val in zip(dlg.normal, (0.0, 0.0, -1.0), strict=True):
            box.setValue(val)
        QTest.keyClick(dlg, Qt.Key.Key_Return)

    when_open(lambda: v.face_dialog, by_normal)
    v.select_dialog()
    assert v.selection == set(np.flatnonzero(v.mesh.face_normals[:, 2] < -0.99).tolist())


def test_pairs_by_clicks_colours_f2_and_delete(view, qtbot):
    from desktop.plug_view import PAIR_COLORS

    v = view
    doc = v.doc
    for normal_a, normal_b in (([1, 0, 0], [0, 1, 0]), ([0, 0, 1], [0, 1, 0])):
        qtbot.mouseClick(v.new_pair, LEFT)
        click(v, v.widget_point(_face(v, normal_a)))
        qtbot.mouseClick(v.assign_a, LEFT)
        click(v, v.widget_point(_face(v, normal_b)))
        qtbot.mouseClick(v.assign_b, LEFT)
    pairs = doc.scenario.plugs[0].surface_pairs
    assert [sp.name for sp in pairs] == ["SP1", "SP2", "SP3"]
    colours = {sp.name: v.pair_colors(sp.name) for sp in pairs}
    assert all(a != b for a, b in colours.values())  # jaw A and B differ
    assert len({c for c in colours.values()}) == 3
    rgb = v.actor.mapper.dataset.cell_data["rgb"]
    fa = pairs[1].jaw_a_faces[0]
    assert tuple(rgb[fa]) == tuple(int(PAIR_COLORS[1][0][i:i + 2], 16) for i in (1, 3, 5))

    # Delete the middle pair with the Delete key: the others keep their colours
    v.activateWindow()
    v.pair_list.setFocus()
    qtbot.waitUntil(v.pair_list.hasFocus)
    v.pair_list.setCurrentRow(1)
    QTest.keyClick(v.pair_list, Qt.Key.Key_Delete)
    pairs = doc.scenario.plugs[0].surface_pairs
    assert [sp.name for sp in pairs] == ["SP1", "SP3"]
    assert v.pair_colors("SP3") == colours["SP3"] and v.pair_colors("SP1") == colours["SP1"]

    # F2 renames in place
    v.pair_list.setCurrentRow(1)
    QTest.keyClick(v.pair_list, Qt.Key.Key_F2)
    editor = QApplication.focusWidget()
    assert editor is not v.pair_list
    editor.selectAll()
    QTest.keyClicks(editor, "top")
    QTest.keyClick(editor, Qt.Key.Key_Return)  # the delegate commits from the event loop
    qtbot.waitUntil(lambda: [sp.name for sp in doc.scenario.plugs[0].surface_pairs]
                    == ["SP1", "top"], timeout=2000)
    assert v.pair_colors("top") == colours["SP3"]


def test_measure_tool_and_standard_views(view):
    v = view
    v.set_view("front")  # looking along +y at the x-z plane
    v.measure_button.click()
    # two points on the -y face (20 mm thick box: x from -15 to 15 mm, z -50 to 0 mm)
    r = v.plotter.renderer
    from desktop.render import display_to_qt, world_to_display

    w = v.plotter.interactor
    p1 = display_to_qt(w, *world_to_display(r, (-0.010, -0.010, -0.040)))
    p2 = display_to_qt(w, *world_to_display(r, (0.010, -0.010, -0.010)))
    click(v, p1)
    assert v.measured_mm is None
    click(v, p2)
    assert v.measured_mm == pytest.approx(np.hypot(20.0, 30.0), abs=0.6)
    assert "mm" in v.measure_label.text()
    v.measure_button.click()
    assert not v.selection  # measure clicks do not select
    for name in ("top", "side", "iso", "fit"):
        v.set_view(name)
    x, y = v.display_point(0)
    w_px, h_px = r.GetSize()
    assert 0 <= x <= w_px and 0 <= y <= h_px  # fit keeps the plug in view
