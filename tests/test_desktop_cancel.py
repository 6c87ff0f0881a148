"""Cancel in the main window during each phase of a run (issue 10/16): a click on Cancel
ends the run quietly within 0.5 s — no "internal error", no error message — and the next
run works. Re-running after one cable's change re-solves only that cable."""

from __future__ import annotations

import dataclasses
import os
import time

import pytest

os.environ.setdefault("QT_API", "pyside6")
pytest.importorskip("pyvistaqt")

from desktop_helpers import STUDY_TIMEOUT_MS, write_small_scenario  # noqa: E402
from PySide6.QtCore import QStandardPaths, Qt  # noqa: E402

pytestmark = pytest.mark.gui
CANCEL_LIMIT_S = 0.5


@pytest.fixture(scope="module")
def _warm(tmp_path_factory):
    """Compile the contact and rod kernels (numba; on a fresh installation over a minute,
    once) outside the measured runs: a whole study of the small scenario."""
    from solver.scenario import load_scenario
    from solver.study import clear_model_cache, run_study
    from solver.validation import resolve_mesh_defaults

    sc = resolve_mesh_defaults(load_scenario(write_small_scenario(
        tmp_path_factory.mktemp("warm"))))
    run_study(sc)
    clear_model_cache()


@pytest.fixture
def window(qtbot, tmp_path, monkeypatch, _warm):
    from desktop.document import ScenarioDocument
    from desktop.main_window import MainWindow
    from solver.study import clear_model_cache

    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("CABLEGRASP_AUTOSAVE_DIR", str(tmp_path / "autosave"))
    # the contact phase must build its models: none from the disk cache of earlier runs
    monkeypatch.setenv("CABLEGRASP_CACHE", "0")
    QStandardPaths.setTestModeEnabled(True)
    clear_model_cache()
    w = MainWindow(ScenarioDocument(), ask=False)
    qtbot.addWidget(w)
    w.resize(1200, 800)
    w.show()
    assert w.open_file(write_small_scenario(tmp_path / "study"))
    yield w
    w.cancel_study()
    for t in list(w._draining):
        t.wait(60_000)
    w.doc.discard_autosave()


def _settings(w, **kw) -> None:
    sc = w.doc.scenario
    w.doc.apply(dataclasses.replace(sc, settings=dataclasses.replace(sc.settings, **kw)),
                "test settings")


# phase → (message shown while in it, settings); each phase is made to last a few seconds
# whatever the machine (below): the window shows progress at most 4 times a second, and a
# phase that ends sooner may never show its message
PHASES = {
    "contact": ("contact model", {"ls_vertices": 300}),
    "rod": ("cable mechanics", {"waypoints": 40, "elements": 60}),
    # the rod's last waypoint is reported, then the grasp forces start
    "grasp forces": ("waypoint 12/12", {"waypoints": 12, "elements": 12, "ls_vertices": 400}),
}


def _slow_phase(phase: str, monkeypatch) -> None:
    """Make ``phase`` last: a contact model build or a surface pair's grasp forces take 3 s
    more (one work unit the solver cannot interrupt: the window must end the run without
    waiting for it), each rod waypoint 0.1 s more (the solver checks cancel between
    waypoints)."""
    from solver import study
    from solver.contact import SurfacePairModel

    if phase == "contact":
        build = SurfacePairModel.build

        def slow_build(*args, **kwargs):
            time.sleep(3.0)
            return build(*args, **kwargs)

        monkeypatch.setattr(SurfacePairModel, "build", staticmethod(slow_build))
    elif phase == "rod":
        solve_rod = study._solve_rod

        def slow_rod(sc, cab, plan, step, cancel, **kwargs):
            def slow_step(units, msg):
                time.sleep(0.1)
                step(units, msg)

            return solve_rod(sc, cab, plan, slow_step, cancel, **kwargs)

        monkeypatch.setattr(study, "_solve_rod", slow_rod)
    else:
        pair_forces = study._pair_forces

        def slow_pair_forces(*args, **kwargs):
            time.sleep(3.0)
            return pair_forces(*args, **kwargs)

        monkeypatch.setattr(study, "_pair_forces", slow_pair_forces)


@pytest.mark.parametrize("phase", list(PHASES))
def test_cancel_during_phase_is_quiet_and_quick(window, qtbot, phase, monkeypatch):
    w = window
    text, settings = PHASES[phase]
    _settings(w, **settings)
    _slow_phase(phase, monkeypatch)
    failed = []
    w.study_failed.connect(failed.append)
    finished = []
    w.study_finished.connect(finished.append)
    assert w.run_study()
    qtbot.waitUntil(lambda: text in w.status.text() or w.worker is None, timeout=300_000)
    assert w.worker is not None, f"the run ended before the {phase} phase: {w.status.text()}"
    t0 = time.perf_counter()
    with qtbot.waitSignal(w.study_cancelled, timeout=int(CANCEL_LIMIT_S * 1000)):
        qtbot.mouseClick(w.cancel_button, Qt.MouseButton.LeftButton)
    assert time.perf_counter() - t0 < CANCEL_LIMIT_S
    assert w.worker is None and w.act_run.isEnabled()
    assert w.status.text() == "study cancelled"
    for t in list(w._draining):  # the solver thread stops at its next check
        assert t.wait(60_000)
    qtbot.waitUntil(lambda: not w._draining, timeout=5_000)
    assert not failed and not finished and w.result is None


def test_next_run_after_cancel_and_rerun_of_one_changed_cable(window, qtbot, monkeypatch):

    w = window
    _settings(w, waypoints=30)
    with monkeypatch.context() as slow:
        _slow_phase("rod", slow)
        assert w.run_study()
        qtbot.waitUntil(lambda: "cable mechanics" in w.status.text(), timeout=60_000)
        w.cancel_study()
    _settings(w, waypoints=3, elements=12)
    with qtbot.waitSignal(w.study_finished, timeout=STUDY_TIMEOUT_MS) as first:
        assert w.run_study()  # waits for the cancelled thread, then solves
    res1 = first.args[0]
    assert res1.cables[0].n_waypoints == 3
    qtbot.waitUntil(lambda: w.worker is None, timeout=10_000)

    # a second cable, then change only that one: the first is reused
    sc = w.doc.scenario
    c2 = dataclasses.replace(sc.cables[0], name="cable 2")
    w.doc.apply(dataclasses.replace(sc, cables=sc.cables + (c2,)), "add cable 2")
    with qtbot.waitSignal(w.study_finished, timeout=STUDY_TIMEOUT_MS) as second:
        w.run_study()
    res2 = second.args[0]
    assert res2.cable("cable 1") is res1.cable("cable 1")
    qtbot.waitUntil(lambda: w.worker is None, timeout=10_000)
    sc = w.doc.scenario
    longer = dataclasses.replace(sc.cables[1], length=sc.cables[1].length * 1.05)
    w.doc.apply(dataclasses.replace(sc, cables=(sc.cables[0], longer)), "longer cable 2")
    t0 = time.perf_counter()
    with qtbot.waitSignal(w.study_finished, timeout=STUDY_TIMEOUT_MS) as third:
        w.run_study()
    res3 = third.args[0]
    assert res3.cable("cable 1") is res2.cable("cable 1")
    assert res3.cable("cable 2") is not res2.cable("cable 2")
    assert "1 unchanged cable reused" in w.status.text()
    assert time.perf_counter() - t0 < 60


def test_a_result_that_arrives_as_the_user_cancels_is_ignored(window, qtbot):
    """The worker's signals are queued to the GUI thread: a result posted just before the
    user's click on Cancel arrives after it, and the window ignores it (no result shown,
    no study_finished after study_cancelled)."""
    import threading

    from solver.study import run_study

    w = window
    res = run_study(w.doc.scenario)  # a real result, to be posted by the worker thread
    _settings(w, waypoints=30)
    finished, cancelled = [], []
    w.study_finished.connect(finished.append)
    w.study_cancelled.connect(lambda: cancelled.append(True))
    with pytest.MonkeyPatch.context() as slow:
        _slow_phase("rod", slow)
        assert w.run_study()
        worker = w.worker
        poster = threading.Thread(target=worker.finished_ok.emit, args=(res,))
        poster.start()
        poster.join()  # queued, not yet delivered: this thread has not run its events
        w.cancel_study()
        qtbot.wait(300)  # deliver the queued signals
    assert cancelled and not finished and w.result is None
    assert w.status.text() == "study cancelled"
    for t in list(w._draining):
        assert t.wait(60_000)
