"""Plug view picking on a real OpenGL view (Xvfb): project face centres, pick there."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("QT_API", "pyside6")
pytest.importorskip("pyvistaqt")

from desktop_helpers import needs_display, write_small_scenario  # noqa: E402

pytestmark = [pytest.mark.gui3d, needs_display]


@pytest.fixture
def plug_view(qtbot, tmp_path):
    from PySide6.QtCore import QStandardPaths

    from desktop.document import ScenarioDocument
    from desktop.plug_view import PlugView

    QStandardPaths.setTestModeEnabled(True)
    doc = ScenarioDocument()
    doc.open(write_small_scenario(tmp_path / "s"))
    view = PlugView(doc)
    qtbot.addWidget(view)
    view.resize(900, 600)
    view.show()
    qtbot.waitExposed(view)
    view.redraw()
    view.plotter.render()
    yield view
    view.close_view()


def _visible_face(view, normal) -> int:
    n = view.mesh.face_normals
    return int(next(i for i in range(len(n)) if np.dot(n[i], normal) > 0.99))


def _pick_centre(view, face):
    x, y = view.display_point(face)
    return view.pick_at(x, y)


def test_pick_faces_and_background(plug_view):
    v = plug_view
    w, h = v.plotter.renderer.GetSize()
    assert w > 100 and h > 100  # a zero-size view picks the same cell everywhere
    fx = _visible_face(v, [1, 0, 0])
    fy = _visible_face(v, [0, 1, 0])
    px, py = _pick_centre(v, fx), _pick_centre(v, fy)
    assert px is not None and py is not None
    assert v.mesh.face_normals[px] @ [1, 0, 0] > 0.99
    assert v.mesh.face_normals[py] @ [0, 1, 0] > 0.99
    assert px != py
    assert v.pick_at(3, 3) is None  # background


def test_build_surface_pair_from_picks(plug_view):
    v = plug_view
    doc = v.doc
    fx = _pick_centre(v, _visible_face(v, [1, 0, 0]))
    v.select_face(fx)
    assert len(v.selection) == 2  # grown over the flat side
    v.start_pair()
    v.assign("a")
    # turn the camera to see the -x side and pick there
    v.plotter.view_vector((-1, -1, 1))
    v.plotter.render()
    fb = _pick_centre(v, _visible_face(v, [-1, 0, 0]))
    assert fb is not None and v.mesh.face_normals[fb] @ [-1, 0, 0] > 0.99
    v.select_face(fb)
    v.select_face(fb, "remove")
    assert not v.selection
    v.select_face(fb, "add")
    v.assign("b")
    pairs = doc.scenario.plugs[0].surface_pairs
    assert len(pairs) == 2
    sp = pairs[1]
    assert len(sp.jaw_a_faces) == 2 and len(sp.jaw_b_faces) == 2
    assert set(sp.jaw_a_faces).isdisjoint(sp.jaw_b_faces)
    g = v.pair_geometry(sp)
    assert abs(abs(g["axis"][0]) - 1) < 1e-9
    assert g["a"].n_elements == 2
    assert "grasp axis" in v.pair_info.text()
    doc.undo_stack.undo()
    assert len(doc.scenario.plugs[0].surface_pairs) == 1
