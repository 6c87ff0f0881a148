"""The "Optimise" dialog with real clicks (desktop/optimize_dialog.py)."""

from __future__ import annotations

import pytest

pytest.importorskip("PySide6")

from PySide6.QtCore import Qt  # noqa: E402
from PySide6.QtTest import QTest  # noqa: E402

from desktop.optimize_dialog import OptimizeDialog  # noqa: E402
from solver.scenario import load_scenario  # noqa: E402
from tests.optimize_scene import write_scene  # noqa: E402

pytestmark = pytest.mark.gui
TIMEOUT_MS = 300_000


@pytest.fixture
def dialog(qtbot, tmp_path):
    sc = load_scenario(write_scene(tmp_path / "scene"))
    d = OptimizeDialog(sc, workers=1)
    qtbot.addWidget(d)
    d.max_duration.setValue(1.6)
    d.evaluations.setValue(10)
    d.samples.setValue(2)
    d.show()
    return d


def test_optimise_then_accept(dialog, qtbot):
    assert not dialog.accept_button.isEnabled()
    QTest.mouseClick(dialog.run_button, Qt.MouseButton.LeftButton)
    assert not dialog.run_button.isEnabled() and dialog.cancel_button.isEnabled()
    qtbot.waitUntil(lambda: dialog.result is not None, timeout=TIMEOUT_MS)
    assert dialog.accept_button.isEnabled()
    assert "before" in dialog.summary.toPlainText()
    assert dialog.figure.axes and dialog.figure.axes[0].lines
    with qtbot.waitSignal(dialog.accepted_scenario, timeout=5_000) as blocker:
        QTest.mouseClick(dialog.accept_button, Qt.MouseButton.LeftButton)
    sc = blocker.args[0]
    assert not sc.cables[0].trajectory.is_default
    assert sc.cables[0].end_a == dialog.scenario.cables[0].end_a


def test_cancel_leaves_the_scenario(dialog, qtbot):
    got = []
    dialog.accepted_scenario.connect(got.append)
    QTest.mouseClick(dialog.run_button, Qt.MouseButton.LeftButton)
    QTest.mouseClick(dialog.cancel_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: dialog.worker is None, timeout=TIMEOUT_MS)
    assert dialog.result is None and not dialog.accept_button.isEnabled()
    assert "cancelled" in dialog.status.text()
    QTest.mouseClick(dialog.discard_button, Qt.MouseButton.LeftButton)
    assert got == [] and not dialog.isVisible()
