"""Running a study off the GUI thread, with progress, cancel and reuse of unchanged cables."""

from __future__ import annotations

import threading
import time
import traceback

from PySide6.QtCore import QThread, Signal

from solver.cache import default_cache
from solver.errors import Cancelled, InputError, SolveError
from solver.scenario import Cable, Scenario
from solver.study import CableResult, StudyResult, prepare, solve_cable


def cable_inputs(sc: Scenario, cable: Cable) -> tuple:
    """Everything a cable's result depends on: the cable, the settings, its two plugs.

    Two scenarios with equal inputs for a cable give the same :class:`CableResult`."""
    return (cable, sc.settings, sc.plug(cable.plug_a) if cable.plug_a else None,
            sc.plug(cable.plug_b) if cable.plug_b else None)


def reusable(previous: StudyResult | None, sc: Scenario) -> dict[str, CableResult]:
    """Cable results of ``previous`` whose inputs are unchanged in ``sc``."""
    if previous is None or previous.method != sc.settings.contact_method:
        return {}
    old = {c.name: c for c in previous.scenario.cables}
    out = {}
    for cable in sc.cables:
        before = old.get(cable.name)
        if before is not None and cable_inputs(previous.scenario, before) == cable_inputs(
                sc, cable):
            out[cable.name] = previous.cable(cable.name)
    return out


class StudyWorker(QThread):
    """Solves a scenario with :func:`solver.study.prepare` and
    :func:`solver.study.solve_cable`, reusing the cables of ``previous`` whose inputs did
    not change (contact models come from the study's model cache).

    Signals (delivered in the GUI thread): ``progress(float, str)``,
    ``finished_ok(StudyResult)``, ``failed(str)`` (message), ``cancelled()``.
    ``reused``: names of the cables taken from ``previous`` (set before solving).
    ``after``: threads (cancelled runs) to wait for before solving.
    """

    progress = Signal(float, str)
    finished_ok = Signal(object)
    failed = Signal(str)
    cancelled = Signal()

    def __init__(self, scenario: Scenario, parent=None, *,
                 previous: StudyResult | None = None,
                 after: list[QThread] | None = None) -> None:
        super().__init__(parent)
        self._after = list(after or ())  # cancelled runs that must stop first
        self.scenario = scenario
        self.previous = previous
        self.reused: list[str] = []
        self._cancel = threading.Event()

    def cancel(self) -> None:
        """Ask the solver to stop at its next cancel check."""
        self._cancel.set()

    def is_cancelled(self) -> bool:
        return self._cancel.is_set()

    def _report(self, frac: float, msg: str) -> None:
        if not self._cancel.is_set():
            self.progress.emit(float(frac), str(msg))

    def solve(self) -> StudyResult:
        """The study (in this thread); raises Cancelled, InputError, SolveError."""
        sc = self.scenario
        for t in self._after:
            self._report(0.0, "waiting for the cancelled run to stop")
            t.wait()
        t0 = time.perf_counter()
        keep = reusable(self.previous, sc)
        self.reused = [c.name for c in sc.cables if c.name in keep]
        todo = [c for c in sc.cables if c.name not in keep]
        share = 0.1 if todo else 1.0  # of the bar for the contact models
        # the contact data of earlier sessions and runs (solver.cache): an unchanged plug's
        # jaw patches and contact models are read, not built again
        prep = prepare(sc, progress=lambda f, m: self._report(share * f, m),
                       cancel=self._cancel.is_set, disk=default_cache())
        results = []
        for cable in sc.cables:
            if cable.name in keep:
                results.append(keep[cable.name])
                continue
            i = todo.index(cable)

            def sub(f: float, m: str, _i: int = i) -> None:
                self._report(share + (1 - share) * (_i + f) / len(todo), m)

            results.append(solve_cable(prep, cable.name, progress=sub,
                                       cancel=self._cancel.is_set))
        timings = dict(prep.timings)
        timings["total_s"] = time.perf_counter() - t0
        return StudyResult(sc, prep.method, results, prep.pair_models, timings)

    def run(self) -> None:  # noqa: D401 - QThread entry point
        try:
            res = self.solve()
        except Cancelled:
            self.cancelled.emit()
        except Exception as exc:  # noqa: BLE001 - shown to the user, never swallowed silently
            if self._cancel.is_set():  # stopped while being cancelled: quietly
                self.cancelled.emit()
            elif isinstance(exc, InputError | SolveError):
                self.failed.emit(str(exc.one_line() if isinstance(exc, InputError) else exc))
            else:
                self.failed.emit(f"internal error: {exc!r}\n{traceback.format_exc()}")
        else:
            if self._cancel.is_set():
                self.cancelled.emit()
            else:
                self.finished_ok.emit(res)
