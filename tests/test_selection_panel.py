"""Selection panel (desktop): real key and mouse events on the real widgets."""

from __future__ import annotations

import pytest

pytest.importorskip("PySide6")

from PySide6.QtCore import QPoint, Qt  # noqa: E402
from PySide6.QtTest import QTest  # noqa: E402
from selection_cases import flat_jaw_files  # noqa: E402

from desktop.selection_panel import BEST_COLOR, FAIL_COLOR, SelectionPanel  # noqa: E402
from solver.scenario import load_scenario  # noqa: E402
from solver.study import run_study  # noqa: E402


@pytest.fixture(scope="module")
def flat_result(tmp_path_factory):
    sc = load_scenario(flat_jaw_files(tmp_path_factory.mktemp("panel"),
                                      plug_keys='permissible_pressure = "0.9 MPa"\n'
                                                'mass = "0.2 kg"'))
    return run_study(sc)


@pytest.fixture
def panel(qtbot, flat_result):
    w = SelectionPanel()
    qtbot.addWidget(w)
    w.resize(1400, 600)
    w.show()
    w.set_result(flat_result, run=False)
    return w


def _type(qtbot, edit, text):
    edit.setFocus()
    QTest.mouseDClick(edit, Qt.MouseButton.LeftButton)
    QTest.keyClick(edit, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    QTest.keyClicks(edit, text)
    QTest.keyClick(edit, Qt.Key.Key_Return)


def _run(qtbot, panel):
    with qtbot.waitSignal(panel.selection_done, timeout=120_000) as sig:
        QTest.mouseClick(panel.run_button, Qt.MouseButton.LeftButton)
    return sig.args[0]


def _cell(panel, row, name):
    return panel.table.item(row, panel.column(name))


def _row_of(panel, model):
    col = panel.column("Model")
    return next(r for r in range(panel.table.rowCount())
                if panel.table.item(r, col).text() == f"Test {model}")


def test_select_fills_the_candidates_with_colours_and_limiting_checks(qtbot, panel):
    assert panel.catalogue.currentText().endswith("grippers.toml")   # from [selection]
    sel = _run(qtbot, panel)
    assert panel.table.rowCount() == 6
    good = _row_of(panel, "GOOD")
    assert _cell(panel, good, "Recommended").text() == "yes"
    assert _cell(panel, good, "Passes").background().color() == BEST_COLOR
    soft = _row_of(panel, "SOFTGUIDE")
    assert _cell(panel, soft, "Limiting check").text() == "Mx 0.75 N*m > 0.5 N*m"
    assert _cell(panel, soft, "Model").background().color() == FAIL_COLOR
    assert _cell(panel, good, "F* [N]").text() == "30.0"
    assert panel.lines.text().startswith("Buy Test GOOD (T-5) for cable X, gripper a")
    assert "ILLUSTRATIVE" in panel.status.text()
    assert sel.recommendations[0].candidate.model == "GOOD"


def test_settings_typed_with_units_change_the_selection(qtbot, panel):
    _type(qtbot, panel.acceleration, "5000 cm/s^2")          # 50 m/s² on 0.2 kg
    assert panel.acceleration.value() == pytest.approx(50.0)
    QTest.mouseClick(panel.use_friction_min, Qt.MouseButton.LeftButton)
    assert panel.use_friction_min.isChecked()
    _type(qtbot, panel.friction_min, "0.5")
    _type(qtbot, panel.safety, "1.5")
    sel = _run(qtbot, panel)
    assert sel.settings.safety_factor == 1.5 and sel.settings.robot_acceleration == 50.0
    good = _row_of(panel, "GOOD")
    # worst acceleration direction (±1, 1, 0)/√2: 30 + 10·√2 N
    assert float(_cell(panel, good, "F* [N]").text()) == pytest.approx(44.1, abs=0.05)
    assert float(_cell(panel, good, "S·F* [N]").text()) == pytest.approx(66.2, abs=0.05)


def test_sorting_by_clicking_a_header(qtbot, panel):
    _run(qtbot, panel)
    header = panel.table.horizontalHeader()
    col = panel.column("Grip force [N]")

    def grips():
        return [float(panel.table.item(r, col).text()) for r in range(panel.table.rowCount())]

    assert grips() == [50, 100, 100, 200, 100, 150]          # catalogue order
    pos = QPoint(header.sectionViewportPosition(col) + header.sectionSize(col) // 2, 5)
    QTest.mouseClick(header.viewport(), Qt.MouseButton.LeftButton, pos=pos)
    first = grips()
    QTest.mouseClick(header.viewport(), Qt.MouseButton.LeftButton, pos=pos)
    assert {tuple(first), tuple(grips())} == {(50, 100, 100, 100, 150, 200),
                                             (200, 150, 100, 100, 100, 50)}


def test_bad_value_is_refused_with_the_reason(qtbot, panel):
    _type(qtbot, panel.safety, "two")
    assert not panel.safety.is_valid()
    with qtbot.waitSignal(panel.selection_failed, timeout=10_000) as sig:
        QTest.mouseClick(panel.run_button, Qt.MouseButton.LeftButton)
    assert "safety factor" in sig.args[0] and "'two'" in sig.args[0]
    assert panel.status.text().startswith("error:")
