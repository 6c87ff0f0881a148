"""The "Optimise" dialog: grasp-force-minimal trajectories of the open scenario
(`solver.optimize`, docs/trajectories.md), searched in a background thread.

Progress shows the best objective so far; Cancel stops at the next round of candidates.
When the search is done the dialog shows the required force before (dashed) and after
(solid) per cable and gripper for the pair with the largest force before, and the CLI's
table. "Accept" emits ``accepted(Scenario)`` — the optimised scenario, for the main
window to apply as one undoable edit — and closes; "Discard" closes without a change.
The dialog holds no physics: every number comes from `solver.optimize.optimize`.
"""

from __future__ import annotations

import threading
from pathlib import Path

from matplotlib.backends.backend_qtagg import FigureCanvasQTAgg
from matplotlib.figure import Figure
from PySide6.QtCore import QThread, Signal
from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDoubleSpinBox,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QPlainTextEdit,
    QProgressBar,
    QPushButton,
    QSpinBox,
    QVBoxLayout,
)

from solver.errors import Cancelled, InputError, SolveError
from solver.optimize import OBJECTIVES, OptimizeOptions, optimize
from solver.optimize.command import summary_lines
from solver.scenario import Scenario


class OptimizeWorker(QThread):
    """Runs `solver.optimize.optimize` off the GUI thread. Signals: ``progress(float,
    str)``, ``finished_ok(object)`` (OptimizeResult), ``failed(str)``, ``cancelled()``."""

    progress = Signal(float, str)
    finished_ok = Signal(object)
    failed = Signal(str)
    cancelled = Signal()

    def __init__(self, scenario: Scenario, options: OptimizeOptions, workers: int,
                 parent=None):
        super().__init__(parent)
        self.scenario, self.options, self.workers = scenario, options, workers
        self._cancel = threading.Event()

    def cancel(self) -> None:
        self._cancel.set()

    def run(self) -> None:  # QThread entry point
        sc = self.scenario
        folder = sc.path.parent if sc.path is not None else Path.cwd()
        try:
            res = optimize(sc, folder, self.options, workers=self.workers,
                           progress=lambda f, m: self.progress.emit(float(f), str(m)),
                           cancel=self._cancel.is_set)
        except Cancelled:
            self.cancelled.emit()
        except (InputError, SolveError) as exc:
            self.failed.emit(exc.one_line())
        except Exception as exc:  # shown to the user, never swallowed silently
            self.failed.emit(f"internal error: {exc!r}")
        else:
            if self._cancel.is_set():
                self.cancelled.emit()
            else:
                self.finished_ok.emit(res)


class OptimizeDialog(QDialog):
    """Options, Optimise / Cancel, progress, before/after curves, Accept / Discard."""

    accepted_scenario = Signal(object)  # the optimised Scenario

    def __init__(self, scenario: Scenario, parent=None, workers: int | None = None):
        super().__init__(parent)
        self.setWindowTitle("Optimise trajectories")
        self.scenario = scenario
        self.worker: OptimizeWorker | None = None
        self.result = None
        d = OptimizeOptions()
        self.objective = QComboBox()
        self.objective.addItems(list(OBJECTIVES))
        self.max_duration = QDoubleSpinBox()
        self.max_duration.setRange(1.0, 5.0)
        self.max_duration.setSingleStep(0.05)
        self.max_duration.setValue(d.max_duration)
        self.evaluations = QSpinBox()
        self.evaluations.setRange(1, 10_000)
        self.evaluations.setValue(d.evaluations)
        self.samples = QSpinBox()
        self.samples.setRange(0, 1_000)
        self.samples.setValue(d.samples)
        self.workers = QSpinBox()
        self.workers.setRange(1, 256)
        if workers is None:
            from solver.sweep.executor import default_workers

            workers = default_workers()
        self.workers.setValue(workers)
        form = QFormLayout()
        form.addRow("objective", self.objective)
        form.addRow("max. duration (× original)", self.max_duration)
        form.addRow("candidates per cable", self.evaluations)
        form.addRow("global samples per cable", self.samples)
        form.addRow("worker processes", self.workers)
        self.bar = QProgressBar()
        self.bar.setRange(0, 1000)
        self.status = QLabel("")
        self.figure = Figure(figsize=(6, 3))
        self.canvas = FigureCanvasQTAgg(self.figure)
        self.summary = QPlainTextEdit()
        self.summary.setReadOnly(True)
        self.run_button = QPushButton("Optimise")
        self.run_button.clicked.connect(self.start)
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.setEnabled(False)
        self.cancel_button.clicked.connect(self.stop)
        self.accept_button = QPushButton("Accept")
        self.accept_button.setEnabled(False)
        self.accept_button.clicked.connect(self._accept)
        self.discard_button = QPushButton("Discard")
        self.discard_button.clicked.connect(self._discard)
        buttons = QHBoxLayout()
        buttons.addWidget(self.run_button)
        buttons.addWidget(self.cancel_button)
        buttons.addStretch(1)
        buttons.addWidget(self.accept_button)
        buttons.addWidget(self.discard_button)
        lay = QVBoxLayout(self)
        lay.addLayout(form)
        lay.addWidget(self.bar)
        lay.addWidget(self.status)
        lay.addWidget(self.canvas, 2)
        lay.addWidget(self.summary, 1)
        lay.addLayout(buttons)
        self.resize(720, 640)

    def options(self) -> OptimizeOptions:
        return OptimizeOptions(self.objective.currentText(), self.max_duration.value(),
                               self.evaluations.value(), self.samples.value())

    def start(self) -> None:
        try:
            opts = self.options()
            opts.check()
        except InputError as exc:
            self.status.setText(exc.one_line())
            return
        self.result = None
        self.accept_button.setEnabled(False)
        self.run_button.setEnabled(False)
        self.cancel_button.setEnabled(True)
        self.bar.setValue(0)
        self.status.setText("preparing the contact models …")
        self.worker = OptimizeWorker(self.scenario, opts, self.workers.value(), self)
        self.worker.progress.connect(self._progress)
        self.worker.finished_ok.connect(self._done)
        self.worker.failed.connect(self._failed)
        self.worker.cancelled.connect(self._cancelled)
        self.worker.start()

    def stop(self) -> None:
        if self.worker is not None:
            self.worker.cancel()
            self.cancel_button.setEnabled(False)
            self.status.setText("cancelling (the candidates being solved finish first) …")

    def _progress(self, frac: float, msg: str) -> None:
        self.bar.setValue(int(1000 * frac))
        self.status.setText(msg)

    def _finished(self) -> None:
        self.run_button.setEnabled(True)
        self.cancel_button.setEnabled(False)
        if self.worker is not None:
            self.worker.wait()
            self.worker = None

    def _done(self, res) -> None:
        self._finished()
        self.result = res
        self.bar.setValue(1000)
        self.status.setText(f"done: {res.evaluations} candidates, {res.wall_s:.1f} s")
        self.summary.setPlainText("\n".join(summary_lines(res)))
        self._plot(res)
        self.accept_button.setEnabled(True)

    def _failed(self, msg: str) -> None:
        self._finished()
        self.status.setText(msg)

    def _cancelled(self) -> None:
        self._finished()
        self.status.setText("cancelled; the scenario is unchanged")

    def _plot(self, res) -> None:
        """Per cable and gripper, the pair with the largest force before: before dashed,
        after solid (waypoints 1…N and N+1*)."""
        self.figure.clear()
        ax = self.figure.add_subplot(111)
        for cb, ca in zip(res.before.cables, res.after.cables, strict=True):
            for g, gr in ca.grippers.items():
                if not gr.pairs:
                    continue
                before = cb.grippers[g]
                worst = max(before.pairs, key=lambda p: float(max(p.forces)))
                x = range(1, len(worst.forces) + 1)
                line, = ax.plot(x, worst.forces, "--", label=f"{ca.name} {g} {worst.surface_pair}"
                                " before")
                ax.plot(x, gr.pair(worst.surface_pair).forces, "-", color=line.get_color(),
                        label="after")
        ax.set_xlabel("waypoint (last: N+1*)")
        ax.set_ylabel("required grasp force [N]")
        ax.legend(fontsize=6, ncol=2)
        self.figure.tight_layout()
        self.canvas.draw_idle()

    def _accept(self) -> None:
        if self.result is not None:
            self.accepted_scenario.emit(self.result.optimized)
        self.accept()

    def _discard(self) -> None:
        if self.worker is not None:
            self.worker.cancel()
            self.worker.wait()
            self.worker = None
        self.reject()
