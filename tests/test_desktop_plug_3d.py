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


def test_approach_and_finger_length_of_the_selected_pair(qtbot, tmp_path):
    """SP1 (jaws x = ±15 mm, centred at z = -25 mm), approach +z, finger length 50 mm:
    an arrow from the grasp centre (0, 0, -25) mm along −z over 50 mm, fingers from
    the pressure centres (±15, 0, -25) mm to the guide points (±15, 0, -75) mm (SPEC
    7.2); a click on the toggle hides and shows it with one render each."""
    from PySide6.QtCore import QStandardPaths, Qt

    from desktop.document import ScenarioDocument
    from desktop.plug_view import APPROACH_COLOR, PlugView
    from desktop.render import RenderCounter

    QStandardPaths.setTestModeEnabled(True)
    path = write_small_scenario(tmp_path / "s")
    text = path.read_text()
    path.write_text(text.replace('jaw_b = "sp1_b.stl"\n', 'jaw_b = "sp1_b.stl"\n'
                                 'approach = [0, 0, 1]\nfinger_length = "50 mm"\n', 1))
    doc = ScenarioDocument()
    doc.open(path)
    v = PlugView(doc)
    qtbot.addWidget(v)
    v.resize(900, 600)
    v.show()
    qtbot.waitExposed(v)
    v.redraw()
    try:
        v.pair_list.setCurrentRow(0)
        geo = v.approach_geometry
        assert geo is not None
        np.testing.assert_allclose(geo["centre"], [0, 0, -0.025], atol=1e-12)
        np.testing.assert_allclose(geo["direction"], [0, 0, -1], atol=1e-12)
        assert geo["length"] == pytest.approx(0.05)
        np.testing.assert_allclose(sorted(geo["guide_points"].tolist()),
                                   [[-0.015, 0, -0.075], [0.015, 0, -0.075]], atol=1e-12)
        actors = v._approach_actors
        assert set(actors) == {"arrow", "fingers", "guides"}
        in_scene = set(v.plotter.renderer.actors.values())
        assert all(a in in_scene for a in actors.values())
        xmin, xmax, ymin, ymax, zmin, zmax = actors["arrow"].mapper.dataset.bounds
        # the arrow's points are float32: 1e-7 m
        assert zmin == pytest.approx(-0.075, abs=1e-7) and zmax == pytest.approx(-0.025,
                                                                                  abs=1e-7)
        assert max(abs(xmin), abs(xmax), abs(ymin), abs(ymax)) <= 0.04 * 0.05 + 1e-7
        pts = actors["fingers"].mapper.dataset
        assert pts.n_lines == 2
        np.testing.assert_allclose(np.sort(pts.points[:, 2]), [-0.075] * 2 + [-0.025] * 2,
                                   atol=1e-7)
        assert "finger length 50 mm" in v.pair_info.text()

        def magenta() -> int:
            img = v.plotter.screenshot(return_img=True)
            c = np.array([int(APPROACH_COLOR[i:i + 2], 16) for i in (1, 3, 5)])
            return int((np.abs(img[..., :3].astype(int) - c).max(axis=-1) < 40).sum())

        assert magenta() > 50  # drawn, in its colour
        counter = RenderCounter(v.plotter)
        box = v.approach_box
        qtbot.mouseClick(box, Qt.MouseButton.LeftButton, pos=box.rect().center())
        assert not box.isChecked() and counter.take() == 1
        assert v._approach_actors == {} and v.approach_geometry is None
        assert magenta() == 0
        counter.take()
        qtbot.mouseClick(box, Qt.MouseButton.LeftButton, pos=box.rect().center())
        assert box.isChecked() and counter.take() == 1
        assert set(v._approach_actors) == {"arrow", "fingers", "guides"}
        counter.close()
    finally:
        v.close_view()
