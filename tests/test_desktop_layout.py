"""Main window layout (issue 16): on the plug tab the 3-D plug view gets at least 40 % of
the window width at every size from 1024 × 640 up; the side panel collapses."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("QT_API", "pyside6")
pytest.importorskip("pyvistaqt")

from desktop_helpers import write_small_scenario  # noqa: E402
from PySide6.QtCore import QStandardPaths, Qt  # noqa: E402

pytestmark = pytest.mark.gui


@pytest.fixture
def window(qtbot, tmp_path, monkeypatch):
    from desktop.document import ScenarioDocument
    from desktop.main_window import MainWindow

    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("CABLEGRASP_AUTOSAVE_DIR", str(tmp_path / "autosave"))
    QStandardPaths.setTestModeEnabled(True)
    w = MainWindow(ScenarioDocument(), ask=False)
    qtbot.addWidget(w)
    w.show()
    assert w.open_file(write_small_scenario(tmp_path / "study"))
    yield w


@pytest.mark.parametrize("size", [(1024, 640), (1280, 800), (1600, 1000), (1920, 1080)])
def test_plug_view_gets_forty_percent(window, qtbot, size):
    w = window
    w.editors.setCurrentWidget(w.cable_table)
    w.resize(*size)
    w.editors.setCurrentWidget(w.plug_view)  # the user picks the plug tab
    qtbot.waitUntil(lambda: w.width() == size[0], timeout=3000)
    qtbot.wait(50)
    view = w.plug_view.plotter.interactor
    assert view.width() >= 0.40 * w.width(), (view.width(), w.width())
    assert w.plug_view.side_tabs.isVisible()
    # collapsing the side panel gives the view even more
    before = view.width()
    qtbot.mouseClick(w.plug_view.panel_button, Qt.MouseButton.LeftButton)
    qtbot.wait(50)
    assert not w.plug_view.side_tabs.isVisible() and view.width() > before
    qtbot.mouseClick(w.plug_view.panel_button, Qt.MouseButton.LeftButton)
    assert w.plug_view.side_tabs.isVisible()
