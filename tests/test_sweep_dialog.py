"""The desktop "Sweep" dialog with real Qt input: type the values, click Run / Cancel."""

from __future__ import annotations

import csv

import pytest

pytest.importorskip("PySide6")
from PySide6.QtCore import Qt  # noqa: E402
from PySide6.QtTest import QTest  # noqa: E402
from test_sweep_fixtures import write_tiny  # noqa: E402

from desktop.sweep_dialog import SweepDialog  # noqa: E402
from solver.scenario import load_scenario  # noqa: E402

pytestmark = pytest.mark.gui


def _type(widget, text: str) -> None:
    widget.selectAll()
    QTest.keyClick(widget, Qt.Key.Key_Delete)
    QTest.keyClicks(widget, text)


def _dialog(qtbot, tmp_path, friction: str, stiffness: str) -> SweepDialog:
    write_tiny(tmp_path)
    dlg = SweepDialog(load_scenario(tmp_path / "study.toml"))
    qtbot.addWidget(dlg)
    dlg.show()
    _type(dlg.friction, friction)
    _type(dlg.stiffness, stiffness)
    dlg.workers.setValue(1)
    _type(dlg.folder, str(tmp_path / "out"))
    return dlg


def test_run_writes_the_grid_and_reports_the_worst_case(qtbot, tmp_path):
    dlg = _dialog(qtbot, tmp_path, "0.3, 0.6", "0.2")
    with qtbot.waitSignal(dlg.finished, timeout=240_000) as sig:
        QTest.mouseClick(dlg.run_button, Qt.MouseButton.LeftButton)
    assert sig.args == [str(tmp_path / "out")]
    rows = list(csv.DictReader((tmp_path / "out" / "sweep.csv").open()))
    assert {(r["variant"], r["settings.friction [-]"], r["cables.EI1 [N*m^2]"])
            for r in rows} == {("1", "0.3", "0.2"), ("2", "0.6", "0.2")}
    assert all(r["status"] == "ok" for r in rows)
    assert "worst [N]" in dlg.summary.toPlainText()
    assert dlg.run_button.isEnabled() and not dlg.cancel_button.isEnabled()
    # μ doubles: a planar pair needs about half the force (SPEC 3: f = F / 2μ)
    f = {r["variant"]: float(r["governing_force_N"]) for r in rows if r["gripper"] == "a"}
    assert f["2"] < f["1"]


def test_cancel_keeps_finished_variants_and_run_resumes(qtbot, tmp_path):
    dlg = _dialog(qtbot, tmp_path, "0.3, 0.6", "0.15, 0.3, 0.5")
    QTest.mouseClick(dlg.run_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: dlg.bar.value() >= 1, timeout=240_000)
    with qtbot.waitSignal(dlg.worker.cancelled, timeout=240_000):
        QTest.mouseClick(dlg.cancel_button, Qt.MouseButton.LeftButton)
    assert "cancelled" in dlg.status.text()
    done = [d for d in (tmp_path / "out" / "variants").iterdir() if d.name.isdigit()]
    assert 1 <= len(done) < 6
    with qtbot.waitSignal(dlg.finished, timeout=240_000):
        QTest.mouseClick(dlg.run_button, Qt.MouseButton.LeftButton)
    assert dlg.result.resumed == len(done)
    assert len({d.name for d in (tmp_path / "out" / "variants").iterdir()}) == 6
