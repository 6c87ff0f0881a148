"""The desktop with a one-sided grasp (end B free, samples/one_sided/): the study runs from
the keyboard (F5), the curves, summary and table show gripper a only, the scene draws the
hanging cable and names only the gripper that exists; a plug dangling on end B is drawn
where the rod's end is."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("QT_API", "pyside6")
pytest.importorskip("pyvistaqt")

from desktop_helpers import STUDY_TIMEOUT_MS, open_main_window  # noqa: E402
from PySide6.QtCore import Qt  # noqa: E402
from PySide6.QtTest import QTest  # noqa: E402

pytestmark = pytest.mark.gui

SAMPLE = Path(__file__).resolve().parents[1] / "samples" / "one_sided"


@pytest.fixture(params=["one_sided_cu.toml"])
def window(request, qtbot, tmp_path, monkeypatch):
    with open_main_window(qtbot, tmp_path, monkeypatch, SAMPLE / request.param,
                          active=True) as w:
        yield w


def test_one_sided_study_in_the_desktop(window, qtbot):
    w = window
    cable = w.doc.scenario.cables[0]
    assert cable.free_end_b and set(cable.grippers) == {"a"}
    with qtbot.waitSignal(w.study_finished, timeout=STUDY_TIMEOUT_MS):
        QTest.keyClick(w, Qt.Key.Key_F5)
    qtbot.waitUntil(lambda: w.worker is None, timeout=10_000)
    res = w.result.cables[0]
    assert set(res.grippers) == {"a"}
    assert all(s == "ok" for s in res.status)
    axes = w.results.figure.axes
    assert len(axes) == 1 and axes[0].get_title().endswith("gripper a") and axes[0].lines
    strip = w.results.summary.label.text()
    assert "<b>a</b>:" in strip and "<b>b</b>" not in strip
    actors = w.scene._actors[cable.name]
    assert set(actors.glyphs) == {"a"} and actors.tube_scalars == "curvature [1/m]"
    names = set(w.scene.plotter.actors)
    assert "legend gripper a" in names and "legend gripper b" not in names
    w.results.fill_table()
    table = w.results.table
    assert table.rowCount() == len(res.labels()) + 1          # 1 ... N, N+1*, mating only
    headers = [table.horizontalHeaderItem(c).text() for c in range(table.columnCount())]
    assert any(h.startswith("a: |F|") for h in headers)
    assert not any(h.startswith("b:") for h in headers)


@pytest.mark.parametrize("window", ["one_sided_plug_b_cu.toml"], indirect=True)
def test_plug_dangling_on_the_free_end_is_drawn_at_the_rod_end(window, qtbot):
    import numpy as np

    from desktop.meshes import pose_matrix
    from solver.study import hanging_plug_pose

    w = window
    cable = w.doc.scenario.cables[0]
    assert cable.free_end_b and cable.plug_b
    with qtbot.waitSignal(w.study_finished, timeout=STUDY_TIMEOUT_MS):
        QTest.keyClick(w, Qt.Key.Key_F5)
    qtbot.waitUntil(lambda: w.worker is None, timeout=10_000)
    rod = w.result.cable(cable.name).rod
    plug_b = w.scene._actors[cable.name].plugs["b"]
    placed = []
    for k in (1, len(rod)):
        w.scene.slider.setValue(k)
        qtbot.wait(20)
        pose = hanging_plug_pose(w.doc.scenario, cable, rod[k - 1])
        assert plug_b.GetVisibility()
        np.testing.assert_allclose(plug_b.user_matrix, pose_matrix(pose), atol=1e-12)
        # the plug hangs at the cable's end (its EC within the plug's size of it)
        assert np.linalg.norm(pose.position - rod[k - 1].centerline[-1]) < 0.1
        placed.append(np.array(plug_b.user_matrix))
    # ... and moves with it (before, it stayed unplaced at the world origin)
    end_moved = np.linalg.norm(rod[-1].centerline[-1] - rod[0].centerline[-1])
    assert end_moved > 0.1
    assert np.linalg.norm(placed[1][:3, 3] - placed[0][:3, 3]) > 0.5 * end_moved


def _outside_view(plotter, points) -> int:
    """How many world points (m) project outside the 3-D view's viewport."""
    ren = plotter.renderer
    w, h = plotter.render_window.GetSize()
    out = 0
    for x, y, z in points:
        ren.SetWorldPoint(float(x), float(y), float(z), 1.0)
        ren.WorldToDisplay()
        u, v, _ = ren.GetDisplayPoint()
        out += not (0 <= u <= w and 0 <= v <= h)
    return out


def _every_centre_line(result):
    import numpy as np

    return np.vstack([s.centerline[::5] for c in result.cables for s in c.rod if s.converged])


@pytest.mark.parametrize("window", ["one_sided_plug_b_cu.toml"], indirect=True)
def test_first_result_widens_the_automatic_framing(window, qtbot):
    """The camera is framed when the scenario opens, before the rod says where a free end
    hangs: the first result widens the framing so the whole cable is in view, at every
    waypoint (it used to hang below the view until the camera was reset)."""
    w = window
    with qtbot.waitSignal(w.study_finished, timeout=STUDY_TIMEOUT_MS):
        QTest.keyClick(w, Qt.Key.Key_F5)
    qtbot.waitUntil(lambda: w.worker is None, timeout=10_000)
    assert _outside_view(w.scene.plotter, _every_centre_line(w.result)) == 0


@pytest.mark.parametrize("window", ["one_sided_plug_b_cu.toml"], indirect=True)
def test_a_camera_the_user_moved_is_kept_by_a_result(window, qtbot):
    import numpy as np

    w = window
    p = w.scene.plotter
    p.camera.zoom(3.0)  # the user's own view (as a wheel zoom leaves it)
    p.render()
    mine = np.asarray(p.camera_position.to_list())
    with qtbot.waitSignal(w.study_finished, timeout=STUDY_TIMEOUT_MS):
        QTest.keyClick(w, Qt.Key.Key_F5)
    qtbot.waitUntil(lambda: w.worker is None, timeout=10_000)
    np.testing.assert_allclose(np.asarray(p.camera_position.to_list()), mine, atol=1e-12)
