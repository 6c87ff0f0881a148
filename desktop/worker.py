"""Running a study off the GUI thread, with progress and cancel."""

from __future__ import annotations

import threading
import traceback

from PySide6.QtCore import QThread, Signal

from solver.errors import InputError
from solver.scenario import Scenario
from solver.study import Cancelled, run_study


class StudyWorker(QThread):
    """Runs :func:`solver.study.run_study` in its own thread.

    Signals (delivered in the GUI thread): ``progress(float, str)``,
    ``finished_ok(StudyResult)``, ``failed(str)`` (message), ``cancelled()``.
    """

    progress = Signal(float, str)
    finished_ok = Signal(object)
    failed = Signal(str)
    cancelled = Signal()

    def __init__(self, scenario: Scenario, parent=None) -> None:
        super().__init__(parent)
        self.scenario = scenario
        self._cancel = threading.Event()

    def cancel(self) -> None:
        """Ask the pipeline to stop at its next cancel check."""
        self._cancel.set()

    def is_cancelled(self) -> bool:
        return self._cancel.is_set()

    def run(self) -> None:  # noqa: D401 - QThread entry point
        try:
            res = run_study(self.scenario, lambda f, m: self.progress.emit(float(f), str(m)),
                            self._cancel.is_set)
        except Cancelled:
            self.cancelled.emit()
        except InputError as exc:
            self.failed.emit(exc.one_line())
        except Exception as exc:  # noqa: BLE001 - shown to the user, never swallowed silently
            self.failed.emit(f"internal error: {exc!r}\n{traceback.format_exc()}")
        else:
            self.finished_ok.emit(res)
