"""The "Sweep" dialog: a friction × stiffness grid of the open scenario, solved in a
background thread on a local process pool, with progress and cancel.

The dialog only writes a sweep file (docs/sweeps.md) and the open scenario into the
chosen folder and runs :func:`solver.sweep.run.run_sweep` on them — the same as
``python -m solver sweep FOLDER/sweep.toml --out FOLDER``, which also resumes a
cancelled sweep. ``finished(folder)`` is emitted when every variant is in, so the main
window can show the folder's envelope (``envelope.csv``) in the results view.
"""

from __future__ import annotations

import threading
from pathlib import Path

import tomli_w
from PySide6.QtCore import QThread, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QDialog,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QPlainTextEdit,
    QProgressBar,
    QPushButton,
    QSpinBox,
    QVBoxLayout,
)

from solver.errors import Cancelled, InputError
from solver.scenario import Scenario, dumps_scenario
from solver.sweep.executor import default_workers


def sweep_document(friction: str, stiffness: str, same_ei2: bool) -> dict:
    """The sweep file's TOML document for the dialog's fields (comma-separated values;
    stiffness in N*m^2 unless a unit is given)."""
    def values(text: str, unit: str) -> list:
        out = []
        for part in (p.strip() for p in text.split(",")):
            if not part:
                continue
            try:
                out.append(float(part) if not unit else f"{float(part)!r} {unit}")
            except ValueError:
                out.append(part)  # a quantity with its own unit, checked by the sweep reader
        return out

    vary = [{"key": "settings.friction", "values": values(friction, "")}]
    ei = {"key": "cables.EI1", "values": values(stiffness, "N*m^2")}
    if same_ei2:
        ei["with"] = ["cables.EI2"]
    vary.append(ei)
    return {"schema": "cablegrasp.sweep/1", "name": "friction x stiffness",
            "scenario": "scenario.toml", "vary": vary}


class SweepWorker(QThread):
    """Runs the sweep off the GUI thread. Signals: ``progress(int, int)`` (variants done,
    total), ``finished_ok(object)`` (SweepResult), ``failed(str)``, ``cancelled()``."""

    progress = Signal(int, int)
    finished_ok = Signal(object)
    failed = Signal(str)
    cancelled = Signal()

    def __init__(self, sweep_file: Path, out: Path, workers: int, parent=None):
        super().__init__(parent)
        self.sweep_file, self.out, self.workers = sweep_file, out, workers
        self._cancel = threading.Event()

    def cancel(self) -> None:
        self._cancel.set()

    def run(self) -> None:  # QThread entry point
        from solver.sweep import load_sweep
        from solver.sweep.executor import make_executor
        from solver.sweep.run import run_sweep

        try:
            spec = load_sweep(self.sweep_file)
            with make_executor(self.workers) as ex:
                res = run_sweep(spec, self.out, ex, progress=self.progress.emit,
                                cancel=self._cancel.is_set)
        except Cancelled:
            self.cancelled.emit()
        except InputError as exc:
            self.failed.emit(exc.one_line())
        except Exception as exc:  # shown to the user, never swallowed silently
            self.failed.emit(f"internal error: {exc!r}")
        else:
            self.finished_ok.emit(res)


class SweepDialog(QDialog):
    """Friction values × EI values of the open scenario; Run / Cancel; a summary."""

    finished = Signal(str)  # the output folder, once complete

    def __init__(self, scenario: Scenario, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Sweep: friction × stiffness")
        self.scenario = scenario
        self.worker: SweepWorker | None = None
        self.result = None
        base = scenario.path.parent if scenario.path else Path.cwd()
        stem = scenario.path.stem if scenario.path else "scenario"
        self.friction = QLineEdit("0.3, 0.5, 0.7")
        self.stiffness = QLineEdit("0.15, 0.3, 0.5")
        self.same_ei2 = QCheckBox("EI2 = EI1 (round cross-section)")
        self.same_ei2.setChecked(True)
        self.workers = QSpinBox()
        self.workers.setRange(1, 256)
        self.workers.setValue(default_workers())
        self.folder = QLineEdit(str(base / f"{stem}_sweep"))
        browse = QPushButton("…")
        browse.clicked.connect(self._browse)
        row = QHBoxLayout()
        row.addWidget(self.folder)
        row.addWidget(browse)
        form = QFormLayout()
        form.addRow("friction values", self.friction)
        form.addRow("EI1 values [N·m²]", self.stiffness)
        form.addRow("", self.same_ei2)
        form.addRow("worker processes", self.workers)
        form.addRow("output folder", row)
        self.bar = QProgressBar()
        self.status = QLabel("")
        self.summary = QPlainTextEdit()
        self.summary.setReadOnly(True)
        self.run_button = QPushButton("Run")
        self.run_button.clicked.connect(self.start)
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.setEnabled(False)
        self.cancel_button.clicked.connect(self.stop)
        buttons = QHBoxLayout()
        buttons.addStretch(1)
        buttons.addWidget(self.run_button)
        buttons.addWidget(self.cancel_button)
        lay = QVBoxLayout(self)
        lay.addLayout(form)
        lay.addWidget(self.bar)
        lay.addWidget(self.status)
        lay.addWidget(self.summary)
        lay.addLayout(buttons)
        self.resize(560, 420)

    def _browse(self) -> None:
        d = QFileDialog.getExistingDirectory(self, "Output folder", self.folder.text())
        if d:
            self.folder.setText(d)

    def start(self) -> None:
        """Write the sweep and the scenario into the folder and start the worker."""
        out = Path(self.folder.text()).expanduser()
        try:
            out.mkdir(parents=True, exist_ok=True)
            doc = sweep_document(self.friction.text(), self.stiffness.text(),
                                 self.same_ei2.isChecked())
            (out / "scenario.toml").write_text(dumps_scenario(self.scenario, out),
                                               encoding="utf-8")
            sweep_file = out / "sweep.toml"
            sweep_file.write_text(tomli_w.dumps(doc), encoding="utf-8")
        except OSError as exc:
            self._show_error(f"{out}: {exc.strerror}")
            return
        self.bar.setRange(0, 0)  # busy until the first progress report
        self.status.setText("checking the variants …")
        self.summary.clear()
        self.run_button.setEnabled(False)
        self.cancel_button.setEnabled(True)
        self.worker = SweepWorker(sweep_file, out, self.workers.value(), self)
        self.worker.progress.connect(self._progress)
        self.worker.finished_ok.connect(self._done)
        self.worker.failed.connect(self._show_error)
        self.worker.cancelled.connect(self._cancelled)
        self.worker.start()

    def stop(self) -> None:
        if self.worker is not None:
            self.worker.cancel()
            self.status.setText("cancelling (the variants being solved finish first) …")
            self.cancel_button.setEnabled(False)

    def _progress(self, done: int, total: int) -> None:
        self.bar.setRange(0, max(total, 1))
        self.bar.setValue(done)
        self.status.setText(f"{done} of {total} variants")

    def _idle(self) -> None:
        # The worker emits its last signal just before run() returns: join it here, so no
        # QThread is ever destroyed (dialog closed, next Run) while it is still running.
        if self.worker is not None:
            self.worker.wait()
        self.run_button.setEnabled(True)
        self.cancel_button.setEnabled(False)

    def _done(self, res) -> None:
        from solver.sweep.command import worst_table

        self.result = res
        self._idle()
        n_failed = len(res.failed)
        self.status.setText(f"done: {len(res.variants)} variants ({n_failed} failed) in "
                            f"{self.folder.text()}")
        self.summary.setPlainText(worst_table(res))
        self.finished.emit(str(res.out))

    def _cancelled(self) -> None:
        self._idle()
        self.bar.setRange(0, 1)
        self.bar.setValue(0)
        self.status.setText("cancelled: the finished variants are kept; Run resumes")

    def _show_error(self, message: str) -> None:
        self._idle()
        self.bar.setRange(0, 1)
        self.status.setText("failed")
        self.summary.setPlainText(message)

    def closeEvent(self, event) -> None:  # noqa: N802 - Qt API
        if self.worker is not None and self.worker.isRunning():
            self.worker.cancel()
            self.worker.wait()
        super().closeEvent(event)
