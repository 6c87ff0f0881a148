"""Desktop application: document, cable table, worker, export, save/open (pytest-qt)."""

from __future__ import annotations

import dataclasses
import math
import os

import pytest

os.environ.setdefault("QT_API", "pyside6")
pytest.importorskip("PySide6")
pytest.importorskip("pyvistaqt")

from desktop_helpers import STUDY_TIMEOUT_MS, write_small_scenario  # noqa: E402
from PySide6.QtCore import QStandardPaths  # noqa: E402

pytestmark = pytest.mark.gui


@pytest.fixture(autouse=True)
def _isolated_paths(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg-data"))
    monkeypatch.setenv("CABLEGRASP_AUTOSAVE_DIR", str(tmp_path / "autosave"))
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "xdg-config"))
    QStandardPaths.setTestModeEnabled(True)
    yield


@pytest.fixture
def window(qtbot, tmp_path):
    from desktop.document import ScenarioDocument
    from desktop.main_window import MainWindow

    w = MainWindow(ScenarioDocument(), ask=False)
    qtbot.addWidget(w)
    w.resize(1200, 800)
    path = write_small_scenario(tmp_path / "study")
    assert w.open_file(path), w.status.text()
    yield w
    w.cancel_study()
    for t in list(w._draining):
        t.wait(60_000)


def test_open_sample_scenario(window):
    sc = window.doc.scenario
    assert sc.name == "desktop test"
    assert window.cable_table.table.rowCount() == 1
    assert window.cable_table.cell_text(0, "name") == "cable 1"
    assert window.plug_view.pair_list.count() == 1
    assert window.plug_view.mesh is not None and len(window.plug_view.mesh.faces) == 12
    assert window.scene.slider.maximum() == 4
    assert not window.doc.dirty


def test_invalid_unit_in_cable_table_is_refused(window):
    table = window.cable_table
    before = window.doc.scenario
    table.set_cell(0, "EI1", "3 kg")
    assert window.doc.scenario == before  # never reaches the scenario
    reason = table.cell_error(0, "EI1")
    assert "bending stiffness" in reason and "EI1" in reason
    table.set_cell(0, "EA", "banana")
    assert table.cell_error(0, "EA")
    assert window.doc.scenario == before
    table.set_cell(0, "EI1", "1.5 N*m^2")
    assert window.doc.scenario.cables[0].parameters["EI1"] == pytest.approx(1.5)
    assert dict(window.doc.scenario.cables[0].overrides)["EI1"] == pytest.approx(1.5)
    assert window.doc.dirty
    window.doc.undo_stack.undo()
    assert window.doc.scenario == before
    window.doc.undo_stack.redo()
    assert window.doc.scenario.cables[0].parameters["EI1"] == pytest.approx(1.5)


def test_choosing_a_type_fills_parameters(window):
    from solver.library import default_library

    table = window.cable_table
    table.set_type(0, "HV-50-Al")
    cable = window.doc.scenario.cables[0]
    assert cable.type == "HV-50-Al" and cable.overrides == ()
    assert cable.parameters == default_library().get("HV-50-Al").parameters()
    assert table.cell_text(0, "EA").endswith("MN")


def test_length_with_units_and_trajectory_settings(window):
    window.cable_table.set_cell(0, "length", "310 mm")
    assert window.doc.scenario.cables[0].length == pytest.approx(0.31)
    ed = window.trajectory
    ed.friction.setText("0.3")
    ed.friction.editingFinished.emit()
    assert window.doc.scenario.settings.friction == pytest.approx(0.3)
    ed.end_a.removal.setText("5 s")
    ed.end_a.removal.editingFinished.emit()
    assert ed.end_a.removal.toolTip()  # refused, reason shown
    assert window.doc.scenario.cables[0].end_a.removal_height == pytest.approx(0.06)
    ed.end_a.removal.setText("8 cm")
    ed.end_a.removal.editingFinished.emit()
    assert window.doc.scenario.cables[0].end_a.removal_height == pytest.approx(0.08)


def test_a_new_session_reads_the_contact_models_of_an_earlier_one(window, qtbot,
                                                                  monkeypatch):
    """The window's runs use the disk cache of contact data (solver.cache): after the
    in-process models are gone (a new session), an unchanged plug's models are read,
    not built, and give the same forces."""
    from solver.contact import SurfacePairModel
    from solver.study import clear_model_cache

    with qtbot.waitSignal(window.study_finished, timeout=STUDY_TIMEOUT_MS) as first:
        assert window.run_study()
    qtbot.waitUntil(lambda: window.worker is None, timeout=10_000)
    clear_model_cache()

    def no_build(*args, **kwargs):
        raise AssertionError("a contact model was built again")

    monkeypatch.setattr(SurfacePairModel, "build", staticmethod(no_build))
    sc = window.doc.scenario
    window.doc.apply(dataclasses.replace(sc, settings=dataclasses.replace(
        sc.settings, waypoints=3)), "fewer waypoints")
    finished, failed = [], []
    window.study_finished.connect(finished.append)
    window.study_failed.connect(failed.append)
    assert window.run_study()
    qtbot.waitUntil(lambda: bool(finished or failed), timeout=STUDY_TIMEOUT_MS)
    assert not failed, failed[0]
    qtbot.waitUntil(lambda: window.worker is None, timeout=10_000)
    a = first.args[0].cables[0].grippers["a"].pairs[0]
    b = finished[0].cables[0].grippers["a"].pairs[0]
    assert b.mating_only == a.mating_only and math.isfinite(a.mating_only)  # same model


def test_run_in_worker_then_export_excel(window, qtbot, tmp_path):
    import openpyxl

    with qtbot.waitSignal(window.study_finished, timeout=STUDY_TIMEOUT_MS) as blocker:
        assert window.run_study()
        assert not window.run_study()  # one at a time
    res = blocker.args[0]
    assert res.cables[0].n_waypoints == 4
    pf = res.cables[0].grippers["a"].pairs[0]
    assert pf.surface_pair == "SP1" and len(pf.forces) == 5
    qtbot.waitUntil(lambda: window.worker is None, timeout=10_000)
    assert window.results.figure.axes  # curves drawn
    assert window.results.table.rowCount() == 6  # 4 WPs, 5*, mating only
    window.results.tabs.setCurrentIndex(2)
    assert window.results.gws_pair.count() == 1
    assert len(window.results.gws_figure.axes) == 2
    # clicking waypoint 2 on a curve moves the scene
    window.results.waypoint_at_click(0, 2)
    assert window.scene.waypoint() == 2
    out = tmp_path / "export"
    written = window.export_to(out)
    assert (out / "report.xlsx") in written
    assert any(p.suffix == ".png" for p in written)
    wb = openpyxl.load_workbook(out / "report.xlsx")
    assert len(wb.sheetnames) >= 2
    # a report open in an office program is not overwritten without saying so
    before = (out / "report.xlsx").read_bytes()
    (out / ".~lock.report.xlsx#").write_text("open elsewhere")
    assert window.export_to(out) == []
    assert "open in another program" in window.status.text()
    assert (out / "report.xlsx").read_bytes() == before
    assert (out / "report.xlsx") in window.export_to(out, force=True)


def test_cancel_stops_the_worker(window, qtbot):
    window.doc.apply(dataclasses.replace(
        window.doc.scenario, settings=dataclasses.replace(window.doc.scenario.settings,
                                                          waypoints=30)), "more waypoints")
    with qtbot.waitSignal(window.study_cancelled, timeout=STUDY_TIMEOUT_MS):
        window.run_study()
        window.cancel_study()
    qtbot.waitUntil(lambda: window.worker is None, timeout=10_000)
    assert window.result is None


def test_save_open_round_trip(window, tmp_path):
    from solver.scenario import load_scenario

    window.cable_table.set_cell(0, "GJ", "0.25 N*m^2")
    assert window.doc.dirty
    target = tmp_path / "elsewhere" / "copy.toml"
    assert window.save_to(target)
    assert not window.doc.dirty
    assert window.recent_files()[0] == str(target.resolve())
    loaded = load_scenario(target)
    assert loaded == window.doc.scenario
    window.cable_table.set_cell(0, "GJ", "0.3 N*m^2")
    assert window.save_to(target)
    assert target.with_name("copy.toml.bak").exists()
    assert window.open_file(target)
    assert window.doc.scenario.cables[0].parameters["GJ"] == pytest.approx(0.3)


def test_autosave_and_recovery_files(window):
    from desktop.document import pending_recoveries
    from solver.scenario import load_scenario

    assert window.doc.autosave() is None  # nothing unsaved
    window.cable_table.set_cell(0, "rho_L", "0.5 kg/m")
    path = window.doc.autosave()
    assert path is not None and path.exists()
    found = pending_recoveries()
    assert [p for p, _m in found] == [path]
    assert found[0][1]["original"] == str(window.doc.path)
    assert load_scenario(path).cables[0].parameters["rho_L"] == pytest.approx(0.5)
    assert window.save()
    assert not path.exists()


def test_grow_selection_on_box():
    import trimesh

    from desktop.meshes import grow_selection

    box = trimesh.creation.box(extents=(1, 2, 3))
    n = box.face_normals
    face = int(next(i for i in range(len(n)) if n[i, 0] > 0.99))
    side = grow_selection(box, face, 20.0)
    assert len(side) == 2 and all(n[f, 0] > 0.99 for f in side)
    assert len(grow_selection(box, face, 90.0)) == 12


def test_screenshot_command(tmp_path, qtbot):
    """`python -m desktop SCENARIO --screenshot FILE` (no run) writes a PNG.

    Run as the user does, in its own process: the command runs and quits its own
    QApplication, which must not end the event loops of the tests after this one."""
    import subprocess
    import sys

    from PySide6.QtGui import QImage

    path = write_small_scenario(tmp_path / "s")
    out = tmp_path / "shot.png"
    r = subprocess.run([sys.executable, "-m", "desktop", str(path), "--screenshot", str(out),
                        "--size", "900x600"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    img = QImage(str(out))
    assert img.width() >= 900 and img.height() >= 600


def _enter(edit, text):
    edit.setText(text)
    edit.editingFinished.emit()


def test_plug_view_cci_pose_editor_is_undoable(window):
    view = window.plug_view
    doc = window.doc
    before = doc.scenario
    assert before.plugs[0].cci.position[2] == pytest.approx(-0.05)
    z = view.cci_editor.pos[2]
    assert z.text() == "-50 mm"
    _enter(z, "-40 mm")
    cci = doc.scenario.plugs[0].cci
    assert cci.position[2] == pytest.approx(-0.04)
    assert cci.rpy[0] == pytest.approx(math.pi)
    assert doc.dirty
    doc.undo_stack.undo()
    assert doc.scenario == before
    assert view.cci_editor.pos[2].text() == "-50 mm"
    # an invalid unit is refused: red with the reason, never reaching the scenario
    _enter(view.cci_editor.pos[0], "3 N")
    assert not view.cci_editor.pos[0].is_valid()
    assert "length" in view.cci_editor.pos[0].toolTip()
    assert doc.scenario == before
    _enter(view.cci_editor.rot[2], "2 mm")
    assert not view.cci_editor.rot[2].is_valid()
    assert doc.scenario == before


def test_plug_view_grasp_axis_override(window):
    view = window.plug_view
    doc = window.doc
    before = doc.scenario
    assert view.current_pair().grasp_axis is None
    assert view.axis_auto.isChecked()
    assert not view.axis_edits[0].isEnabled()
    assert abs(abs(view.axis_edits[0].value()) - 1) < 1e-9  # x, from the normals
    view.axis_auto.click()  # given from now on: the axis shown is stored
    assert not view.axis_auto.isChecked()
    assert all(e.isEnabled() for e in view.axis_edits)
    axis = doc.scenario.plugs[0].surface_pairs[0].grasp_axis
    assert axis is not None and abs(abs(axis[0]) - 1) < 1e-9
    x, y, z = view.axis_edits
    _enter(x, "0")  # (0, 0, 0): refused, red
    assert not x.is_valid() and "zero" in x.toolTip()
    assert doc.scenario.plugs[0].surface_pairs[0].grasp_axis == axis
    _enter(y, "2")
    sp = doc.scenario.plugs[0].surface_pairs[0]
    assert sp.grasp_axis == pytest.approx((0.0, 1.0, 0.0))
    assert all(e.is_valid() for e in view.axis_edits)
    assert y.value() == pytest.approx(1.0)  # shown normalised
    assert view.pair_geometry(sp)["axis"] == pytest.approx([0.0, 1.0, 0.0])
    assert "given" in view.pair_info.text()
    view.axis_auto.click()  # back to the patch normals
    assert doc.scenario.plugs[0].surface_pairs[0].grasp_axis is None
    assert view.axis_auto.isChecked() and not y.isEnabled()
    assert "patch normals" in view.pair_info.text()
    doc.undo_stack.undo()
    assert doc.scenario.plugs[0].surface_pairs[0].grasp_axis == pytest.approx((0, 1, 0))
    assert not view.axis_auto.isChecked()
    while doc.undo_stack.canUndo():
        doc.undo_stack.undo()
    assert doc.scenario == before
