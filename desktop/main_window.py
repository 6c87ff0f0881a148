"""The main window: editors on the left, 3-D scene and results on the right."""

from __future__ import annotations

import dataclasses
import threading
import time
from pathlib import Path

import numpy as np
from PySide6.QtCore import QSettings, Qt, QTimer, Signal
from PySide6.QtGui import QAction, QCloseEvent, QImage, QKeySequence, QPainter, QPixmap
from PySide6.QtWidgets import (
    QFileDialog,
    QLabel,
    QMainWindow,
    QMessageBox,
    QProgressBar,
    QPushButton,
    QScrollArea,
    QSplitter,
    QTabWidget,
    QWidget,
)

from desktop.cable_table import CableTable
from desktop.document import ScenarioDocument
from desktop.plug_view import PlugView
from desktop.results_view import ResultsView
from desktop.scene_view import SceneView
from desktop.selection_panel import SelectionPanel
from desktop.trajectory_editor import TrajectoryEditor
from desktop.widgets import FieldNote
from desktop.worker import StudyWorker
from solver.errors import InputError
from solver.scenario import Scenario
from solver.study import StudyResult

MAX_RECENT = 8
SOLVED_SCENARIO = "solved_scenario.toml"  # exported beside a result of unsaved edits
PROGRESS_INTERVAL_S = 0.25  # a run's progress bar and message: at most 4 updates/s
LOW_WINDOW_PX = 800  # below this window height the results get 64 % of the right column
PLUG_VIEW_SHARE = 0.40  # of the window width for the 3-D plug view on the plug tab
SCENARIO_FILTER = "CableGrasp scenarios (*.toml)"


def export_folder(chosen: Path, stem: str) -> Path:
    """Where an export goes: the chosen folder when it is empty or holds a result,
    else a new "<stem> results" folder inside it (the user's files are never swapped)."""
    from solver.outputs.folder import MARKER

    if not chosen.exists() or (chosen / MARKER).exists() or not any(chosen.iterdir()):
        return chosen
    return chosen / f"{stem} results"


#: What opening a scenario imports (trimesh and SciPy's spatial stack, ~1–3 s): loaded in
#: the background once the first window is up, so that the user's first "Open" does not
#: wait for it (an open during the preload waits only for its rest: Python's import lock).
PRELOAD = ("solver.contact", "solver.study", "solver.validation")
_preload: threading.Thread | None = None


def preload_solver() -> threading.Thread:
    """Start importing :data:`PRELOAD` in a daemon thread (once per process)."""
    global _preload
    if _preload is None:
        def run() -> None:
            import importlib

            for name in PRELOAD:
                importlib.import_module(name)

        _preload = threading.Thread(target=run, name="preload solver", daemon=True)
        _preload.start()
    return _preload


def same_physics(a: Scenario | None, b: Scenario | None) -> bool:
    """True when ``a`` and ``b`` differ at most in the safety factor (which scales the
    answer but changes no solved number)."""
    if a is None or b is None:
        return a is b
    return a == dataclasses.replace(b, settings=dataclasses.replace(
        b.settings, safety_factor=a.settings.safety_factor))


class MainWindow(QMainWindow):
    """CableGrasp main window.

    ``study_finished(StudyResult)``, ``study_failed(str)`` and ``study_cancelled()`` are
    emitted when a run ends (tests wait on them).
    """

    study_finished = Signal(object)
    study_failed = Signal(str)
    study_cancelled = Signal()

    def __init__(self, doc: ScenarioDocument | None = None, *, ask: bool = True) -> None:
        super().__init__()
        self.doc = doc or ScenarioDocument()
        self.ask = ask  # False in tests and scripted runs: no modal dialogs
        self.result: StudyResult | None = None
        self.result_scenario: Scenario | None = None
        self.result_saved = False  # the result was solved from the file as saved
        self._run_saved = False
        self.worker: StudyWorker | None = None
        self._draining: list[StudyWorker] = []  # cancelled workers still stopping
        self._progress_shown = 0.0  # perf_counter of the last progress shown
        self._progress_pending: tuple[float, str] | None = None
        self._progress_timer = QTimer(self)
        self._progress_timer.setSingleShot(True)
        self._progress_timer.timeout.connect(self._show_progress)
        self.settings = QSettings("CableGrasp", "CableGrasp")
        self.resize(1500, 950)

        self.plug_view = PlugView(self.doc)
        self.cable_table = CableTable(self.doc)
        self.trajectory = TrajectoryEditor(self.doc)
        self.scene = SceneView()
        self.results = ResultsView()
        self.selection = SelectionPanel()
        area = QScrollArea()  # narrow windows scroll the panel instead of growing
        area.setWidget(self.selection)
        area.setWidgetResizable(True)
        self.results.tabs.addTab(area, "Gripper selection")
        self.selection.selection_done.connect(self._selection_done)
        self.editors = QTabWidget()
        self.editors.addTab(self.plug_view, "Plug && surface pairs")
        self.editors.addTab(self.cable_table, "Cables")
        self.editors.addTab(self.trajectory, "Trajectories && settings")
        right = QSplitter(Qt.Orientation.Vertical)
        right.addWidget(self.scene)
        right.addWidget(self.results)
        right.setSizes([430, 520])
        self.right = right
        split = QSplitter()
        split.addWidget(self.editors)
        split.addWidget(right)
        split.setSizes([620, 880])
        split.setCollapsible(0, False)
        self.split = split
        self.setCentralWidget(split)
        self.editors.currentChanged.connect(lambda _i: self._apply_layout())
        self.plug_view.panel_toggled.connect(lambda _on: self._apply_layout())

        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setMaximumWidth(260)
        self.progress.setVisible(False)
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.setVisible(False)
        self.cancel_button.clicked.connect(self.cancel_study)
        self.status = QLabel("")
        self.statusBar().addWidget(self.status, 1)
        self.statusBar().addPermanentWidget(self.progress)
        self.statusBar().addPermanentWidget(self.cancel_button)

        self._build_menus()
        self.doc.changed.connect(self._scenario_changed)
        self.doc.dirty_changed.connect(lambda _d: self._update_title())
        self.doc.path_changed.connect(lambda _p: self._update_title())
        self.scene.waypoint_changed.connect(self.results.set_waypoint)
        self.results.waypoint_clicked.connect(self.scene.set_waypoint)
        self.plug_view.error.connect(lambda msg: self.show_message(msg, error=True))
        self.cable_table.feedback.connect(self._feedback)
        self.results.safety_factor_edited.connect(self.set_safety_factor)
        self.results.summary.motion_edited.connect(self.set_motion)
        for note in self.findChildren(FieldNote):  # a refused field's reason, also here
            note.feedback.connect(self._feedback)
        if self.doc.scenario is not None:
            self._scenario_changed(self.doc.scenario)
        self._update_title()
        preload_solver()

    # ------------------------------------------------------------------ menus
    def _build_menus(self) -> None:
        m = self.menuBar().addMenu("&File")
        self.act_open = self._action(m, "&Open…", self.open_dialog, QKeySequence.StandardKey.Open)
        self.recent_menu = m.addMenu("Open &recent")
        self._fill_recent()
        self.act_save = self._action(m, "&Save", self.save, QKeySequence.StandardKey.Save)
        self._action(m, "Save &as…", self.save_as_dialog, QKeySequence.StandardKey.SaveAs)
        m.addSeparator()
        self.act_export = self._action(m, "&Export report and plots…", self.export_dialog,
                                       "Ctrl+E")
        self._action(m, "Open s&weep results…", self.open_sweep_dialog)
        m.addSeparator()
        self._action(m, "&Quit", self.close, QKeySequence.StandardKey.Quit)
        e = self.menuBar().addMenu("&Edit")
        undo = self.doc.undo_stack.createUndoAction(self, "&Undo")
        undo.setShortcut(QKeySequence.StandardKey.Undo)
        redo = self.doc.undo_stack.createRedoAction(self, "&Redo")
        redo.setShortcuts([QKeySequence(QKeySequence.StandardKey.Redo),
                           QKeySequence("Ctrl+Y")])
        e.addAction(undo)
        e.addAction(redo)
        s = self.menuBar().addMenu("&Study")
        self.act_run = self._action(s, "&Run", self.run_study, "F5")
        self.act_cancel = self._action(s, "&Cancel", self.cancel_study, "Esc")
        self.act_cancel.setEnabled(False)
        s.addSeparator()
        self._action(s, "S&weep…", self.sweep_dialog)
        self._action(s, "&Optimise trajectories…", self.optimize_dialog)
        v = self.menuBar().addMenu("&View")
        self._action(v, "Reset 3-D camera", self.scene.reset_camera)

    def _action(self, menu, text: str, slot, shortcut=None) -> QAction:
        a = QAction(text, self)
        if shortcut is not None:
            a.setShortcut(QKeySequence(shortcut) if isinstance(shortcut, str) else shortcut)
        a.triggered.connect(lambda _checked=False: slot())
        menu.addAction(a)
        return a

    # ------------------------------------------------------------------ layout
    def _apply_layout(self) -> None:
        """On the plug tab the 3-D plug view gets at least PLUG_VIEW_SHARE of the window
        width (the scene and results share the rest); elsewhere the editors get 40 %."""
        total = max(self.split.width(), 1)
        height = max(self.right.height(), 1)  # a low window: the curves get more of it
        scene = int((0.36 if self.height() < LOW_WINDOW_PX else 0.45) * height)
        self.right.setSizes([scene, height - scene])
        if self.editors.currentWidget() is self.plug_view:
            pv = self.plug_view
            panel = int(min(max(0.22 * self.width(), pv.side_tabs.minimumWidth()),
                            pv.side_tabs.maximumWidth())) if not pv.side_tabs.isHidden() else 0
            need = (PLUG_VIEW_SHARE + 0.03) * self.width() + panel + 24
            left = int(min(max(0.6 * total, need), 0.85 * total))
            self.split.setSizes([left, total - left])
            pv.split.setSizes([max(left - panel, 1), panel])
        else:
            left = int(0.4 * total)
            self.split.setSizes([left, total - left])

    def resizeEvent(self, event) -> None:  # noqa: N802 - Qt API
        super().resizeEvent(event)
        self._apply_layout()

    # ------------------------------------------------------------------ state
    def _update_title(self) -> None:
        name = self.doc.path.name if self.doc.path else "untitled"
        self.setWindowTitle(f"{name}{' *' if self.doc.dirty else ''} — CableGrasp")

    def _scenario_changed(self, sc: Scenario) -> None:
        fresh = self.result is not None and same_physics(sc, self.result_scenario)
        self.scene.show_study(sc, self.result if fresh else None)
        self.results.mark_stale(self.result is not None and not fresh)
        self.results.set_safety_factor(sc.settings.safety_factor)
        self.results.summary.set_motion(sc.settings.motion)

    def show_message(self, text: str, error: bool = False) -> None:
        self._progress_pending = None  # a run's late progress never hides this
        self._progress_timer.stop()
        self.status.setText(text)
        self.status.setStyleSheet("color: #b00000;" if error else "")
        if error and self.ask:
            QMessageBox.warning(self, "CableGrasp", text)

    # ------------------------------------------------------------------ other tools
    def sweep_dialog(self) -> None:
        """Study ▸ Sweep…: a grid of variants of the open scenario (solver.sweep)."""
        if self.doc.scenario is None:
            return
        from desktop.sweep_dialog import SweepDialog

        dlg = SweepDialog(self.doc.scenario, self)
        dlg.finished.connect(self.results.set_sweep)
        dlg.show()
        self._dialogs = [d for d in getattr(self, "_dialogs", []) if d.isVisible()] + [dlg]

    def open_sweep_dialog(self) -> None:
        folder = QFileDialog.getExistingDirectory(self, "Sweep results folder")
        if folder:
            self.results.set_sweep(folder)

    def optimize_dialog(self) -> None:
        """Study ▸ Optimise trajectories…: accepting applies the optimised trajectory
        plans and delays of every cable as one undoable edit."""
        if self.doc.scenario is None:
            return
        from desktop.optimize_dialog import OptimizeDialog

        dlg = OptimizeDialog(self.doc.scenario, self)
        dlg.accepted_scenario.connect(self.apply_optimized)
        dlg.open()
        self._dialogs = [d for d in getattr(self, "_dialogs", []) if d.isVisible()] + [dlg]

    def apply_optimized(self, optimized: Scenario) -> None:
        sc = self.doc.scenario
        new = {c.name: c for c in optimized.cables}
        cables = tuple(dataclasses.replace(c, trajectory=new[c.name].trajectory,
                                           delays=new[c.name].delays)
                       if c.name in new else c for c in sc.cables)
        self.doc.apply(dataclasses.replace(sc, cables=cables), "optimised trajectories")

    def _selection_done(self, sel) -> None:
        self.results.summary.set_recommendation("; ".join(sel.lines()))

    def _feedback(self, text: str, error: bool) -> None:
        """Input feedback in the status bar (no dialog: the field stays red)."""
        self.status.setText(text)
        self.status.setStyleSheet("color: #b00000;" if error else "")

    def set_safety_factor(self, sf: float) -> None:
        """The safety factor as one undoable edit (the results stay valid: it only
        scales the answer)."""
        sc = self.doc.scenario
        if sc is None or sf == sc.settings.safety_factor:
            return
        self.doc.apply(dataclasses.replace(sc, settings=dataclasses.replace(
            sc.settings, safety_factor=float(sf))), f"safety factor {sf:g}")

    def set_motion(self, motion) -> None:
        """New motion speeds (settings.motion) as one undoable edit; they change the
        trajectories' timing, so a result shown is marked stale."""
        sc = self.doc.scenario
        if sc is None or motion == sc.settings.motion:
            return
        self.doc.note_units({f"settings.motion.{key}": e.typed_unit
                             for key, e in self.results.summary.speeds.items()
                             if e.typed_unit is not None})
        self.doc.apply(dataclasses.replace(sc, settings=dataclasses.replace(
            sc.settings, motion=motion)), "motion speeds")

    # ------------------------------------------------------------------ files
    def recent_files(self) -> list[str]:
        v = self.settings.value("recent", [])
        if isinstance(v, str):
            v = [v]
        return [str(x) for x in (v or [])]

    def _add_recent(self, path: Path) -> None:
        items = [str(path)] + [p for p in self.recent_files() if p != str(path)]
        self.settings.setValue("recent", items[:MAX_RECENT])
        self._fill_recent()

    def _fill_recent(self) -> None:
        self.recent_menu.clear()
        for p in self.recent_files():
            a = self.recent_menu.addAction(p)
            a.triggered.connect(lambda _c=False, path=p: self.open_file(path))
        self.recent_menu.setEnabled(bool(self.recent_files()))

    def confirm_discard(self) -> bool:
        """True when there are no unsaved changes or the user agrees to drop/save them."""
        if not self.doc.dirty or not self.ask:
            return True
        r = QMessageBox.question(
            self, "Unsaved changes", "The scenario has unsaved changes. Save them first?",
            QMessageBox.StandardButton.Save | QMessageBox.StandardButton.Discard
            | QMessageBox.StandardButton.Cancel)
        if r == QMessageBox.StandardButton.Save:
            return self.save()
        return r == QMessageBox.StandardButton.Discard

    def open_dialog(self) -> None:
        if not self.confirm_discard():
            return
        start = str(self.doc.path.parent) if self.doc.path else ""
        path, _ = QFileDialog.getOpenFileName(self, "Open scenario", start, SCENARIO_FILTER)
        if path:
            self.open_file(path)

    def open_file(self, path: str | Path, *, confirm: bool = False) -> bool:
        """Open a scenario file; errors are shown, never raised."""
        if confirm and not self.confirm_discard():
            return False
        previous = (self.result, self.result_scenario, self.scene._first)
        self.result = None
        self.result_scenario = None
        self.scene._first = True  # the new scenario's camera
        try:
            self.doc.discard_autosave()
            self.doc.open(path)  # → _scenario_changed: one scene rebuild
        except InputError as exc:
            self.result, self.result_scenario, self.scene._first = previous
            self.show_message(exc.one_line(), error=True)
            return False
        self.results.set_result(None)
        self._add_recent(self.doc.path)
        self.show_message(f"opened {self.doc.path}")
        return True

    def save(self) -> bool:
        if self.doc.path is None:
            return self.save_as_dialog()
        return self.save_to(self.doc.path)

    def save_as_dialog(self) -> bool:
        start = str(self.doc.path) if self.doc.path else ""
        path, _ = QFileDialog.getSaveFileName(self, "Save scenario", start, SCENARIO_FILTER)
        if not path:
            return False
        if not path.endswith(".toml"):
            path += ".toml"
        return self.save_to(Path(path))

    def save_to(self, path: Path) -> bool:
        existed = Path(path).exists()
        try:
            written = self.doc.save(path)
        except (OSError, InputError, ValueError) as exc:
            self.show_message(f"could not save {path}: {exc}", error=True)
            return False
        self._add_recent(written)
        self.show_message(f"saved {written}" + (" (previous version kept as .bak)"
                                                if existed else ""))
        return True

    def export_dialog(self) -> None:
        if self.result is None:
            self.show_message("run the study first", error=True)
            return
        start = str(self.doc.path.parent) if self.doc.path else ""
        folder = QFileDialog.getExistingDirectory(self, "Export results into folder", start)
        if not folder:
            return
        folder = export_folder(Path(folder), self.doc.path.stem if self.doc.path else "study")
        from solver.runner import lock_files

        force = False
        if lock_files(Path(folder) / "report.xlsx"):
            answer = QMessageBox.question(
                self, "Report is open",
                f"{Path(folder) / 'report.xlsx'} is open in another program. Overwrite it "
                "anyway? (The other program will not see the new version until it reloads.)")
            if answer != QMessageBox.StandardButton.Yes:
                return
            force = True
        self.export_to(Path(folder), force=force)

    def export_to(self, folder: Path, *, force: bool = False) -> list[Path]:
        """Write report.xlsx, CSV, JSON and PNG plots into ``folder`` (atomically).

        A result solved from unsaved edits is exported with the scenario that was solved
        (``solved_scenario.toml`` in the folder; the provenance hashes that text, not the
        file on disk). A report that is open in an office program (lock file beside it)
        is only overwritten with ``force``."""
        import tempfile

        from solver.runner import check_not_open, write_outputs
        from solver.scenario import dumps_scenario

        res = self.result
        unsaved = not self.result_saved
        try:
            if not force:
                check_not_open(folder)
            if not unsaved:
                written = write_outputs(res, folder)
            else:
                text = dumps_scenario(res.scenario, Path(folder)).encode("utf-8")
                with tempfile.TemporaryDirectory() as tmp:
                    solved = Path(tmp) / SOLVED_SCENARIO
                    solved.write_bytes(text)
                    written = write_outputs(
                        dataclasses.replace(res, scenario=dataclasses.replace(
                            res.scenario, path=solved)), folder,
                        extra=lambda new: (new / SOLVED_SCENARIO).write_bytes(text))
                written.append(Path(folder) / SOLVED_SCENARIO)
        except (OSError, InputError) as exc:
            self.show_message(f"export failed: {exc}", error=True)
            return []
        note = f" (solved from unsaved changes: see {SOLVED_SCENARIO})" if unsaved else ""
        self.show_message(f"exported {len(written)} files into {folder}{note}")
        return written

    # ------------------------------------------------------------------ study
    def run_study(self) -> bool:
        """Start the study in a worker thread; False when one is already running.

        Cables whose inputs did not change since the last result are reused."""
        if self.worker is not None or self.doc.scenario is None:
            return False
        self._run_saved = not self.doc.dirty and self.doc.path is not None
        self.worker = StudyWorker(self.doc.scenario, self, previous=self.result,
                                  after=list(self._draining))
        self.worker.progress.connect(self._progress)
        self.worker.finished_ok.connect(self._finished)
        self.worker.failed.connect(self._failed)
        self.worker.cancelled.connect(self._cancelled)
        self.worker.finished.connect(lambda w=self.worker: self._worker_done(w))
        self.progress.setValue(0)
        self._progress_shown = 0.0
        self._progress_pending = None
        self.progress.setVisible(True)
        self.cancel_button.setVisible(True)
        self.cancel_button.setEnabled(True)
        self.act_run.setEnabled(False)
        self.act_cancel.setEnabled(True)
        self.show_message("running…")
        self.worker.start()
        return True

    def cancel_study(self) -> None:
        """Stop the running study. The window is free at once; the worker thread stops
        at the solver's next cancel check and its outcome is ignored."""
        w = self.worker
        if w is None:
            return
        w.cancel()
        for sig in (w.progress, w.finished_ok, w.failed, w.cancelled):
            sig.disconnect()
        self._draining.append(w)
        self._end_run()
        self._show_cancelled()

    def _from_running_worker(self) -> bool:
        """Whether the signal being handled comes from the running worker. A worker's
        signals are queued to this thread: one posted just before the user cancelled (a
        result, an error, progress) arrives after, and is ignored."""
        return self.worker is not None and self.sender() is self.worker

    def _progress(self, frac: float, msg: str) -> None:
        """Progress of the run, shown at most every PROGRESS_INTERVAL_S (the latest one
        at the end of the interval: a single-shot timer, only while messages come):
        QProgressBar repaints synchronously on each visible change, and with the OpenGL
        views in the window every repaint composes them (~50 ms on software OpenGL)."""
        if not self._from_running_worker():
            return
        self._progress_pending = (frac, msg)
        wait = self._progress_shown + PROGRESS_INTERVAL_S - time.perf_counter()
        if wait <= 0:
            self._show_progress()
        elif not self._progress_timer.isActive():
            self._progress_timer.start(int(1000 * wait) + 1)

    def _show_progress(self) -> None:
        if self._progress_pending is None or self.worker is None:
            return
        frac, msg = self._progress_pending
        self._progress_pending = None
        self._progress_shown = time.perf_counter()
        bar = self.progress
        bar.setUpdatesEnabled(False)  # setValue's repaint() → one update() below
        bar.setValue(int(1000 * frac))
        bar.setUpdatesEnabled(True)
        bar.update()
        self.status.setText(msg)

    def _finished(self, res: StudyResult) -> None:
        if not self._from_running_worker():
            return
        self.result = res
        self.result_scenario = res.scenario
        self.result_saved = self._run_saved
        fresh = same_physics(self.doc.scenario, res.scenario)
        self.scene.show_study(self.doc.scenario, res if fresh else None)
        self.results.set_result(res)
        self.results.mark_stale(self.doc.scenario != res.scenario)
        self.results.set_waypoint(self.scene.waypoint())
        self.results.summary.set_recommendation("")
        self.selection.set_result(res)
        reused = self.worker.reused if self.worker is not None else []
        note = f" ({len(reused)} unchanged cable{'s' if len(reused) != 1 else ''} reused)" \
            if reused else ""
        self.show_message(f"study solved in {res.timings.get('total_s', 0):.1f} s{note}")
        self.study_finished.emit(res)

    def _failed(self, msg: str) -> None:
        if not self._from_running_worker():
            return
        self.show_message(msg.splitlines()[0], error=True)
        self.study_failed.emit(msg)

    def _cancelled(self) -> None:
        """The running worker's solver stopped cancelled."""
        if self._from_running_worker():
            self._show_cancelled()

    def _show_cancelled(self) -> None:
        self.show_message("study cancelled")
        self.study_cancelled.emit()

    def _end_run(self) -> None:
        self.worker = None
        self._progress_pending = None
        self._progress_timer.stop()
        self.progress.setVisible(False)
        self.cancel_button.setVisible(False)
        self.act_run.setEnabled(True)
        self.act_cancel.setEnabled(False)

    def _worker_done(self, w: StudyWorker) -> None:
        if w is self.worker:
            self._end_run()
        if w in self._draining:
            self._draining.remove(w)
        w.deleteLater()

    # ------------------------------------------------------------------ output
    def grab_with_gl(self) -> QPixmap:
        """The window as a pixmap, the VTK views pasted from their render windows
        (QWidget.grab may leave OpenGL views grey)."""
        pm = self.grab()
        painter = QPainter(pm)
        for plotter in (self.scene.plotter, self.plug_view.plotter):
            w: QWidget = plotter.interactor
            if not w.isVisible() or w.width() == 0:
                continue
            try:
                plotter.render()
                img = np.ascontiguousarray(plotter.screenshot(return_img=True))
            except (RuntimeError, AttributeError, ValueError):
                continue
            h, wd = img.shape[:2]
            qimg = QImage(img.data, wd, h, 3 * wd, QImage.Format.Format_RGB888).copy()
            top_left = w.mapTo(self, w.rect().topLeft())
            painter.drawImage(top_left.x(), top_left.y(), qimg.scaled(w.width(), w.height()))
        painter.end()
        return pm

    def closeEvent(self, event: QCloseEvent) -> None:  # noqa: N802 - Qt API
        if not self.confirm_discard():
            event.ignore()
            return
        if self.worker is not None:
            self.cancel_study()
        for w in list(self._draining):
            w.wait(30_000)
        if getattr(self.selection, "worker", None) is not None:
            self.selection.worker.wait(30_000)
        self.doc.discard_autosave()
        self.scene.close_view()
        self.plug_view.close_view()
        event.accept()
