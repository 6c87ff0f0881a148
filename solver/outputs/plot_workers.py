"""PNG plots drawn in worker processes, in parallel with the rest of ``python -m solver run``.

Importing matplotlib and drawing the figures is most of the time a run spends on its
outputs (three cables: about a quarter of the whole run). :class:`PlotWorkers` starts its
processes when the run starts, so that they import matplotlib (and load the font) while
the main process solves the study; afterwards each draws its share of the figures
(:func:`solver.plots.draw_cables` on :class:`solver.plots.PlotCable`, a few kB per cable)
while the main process writes the CSV, results.json and the Excel report.

The PNGs are the same as drawn in-process (same code, same matplotlib settings). Anything
that goes wrong in a worker (it cannot start, dies, raises) makes :meth:`PlotWorkers.draw`
draw the affected cables in the calling process instead, so errors surface as they would
without workers. Processes are started with ``spawn`` (the same on every platform, and no
fork of a process that holds numba's and BLAS's threads); not in a frozen bundle, whose
executable is not a Python interpreter.
"""

from __future__ import annotations

import os
import signal
import sys
import traceback
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from solver.plots import PlotCable
    from solver.study import StudyResult

#: at most this many workers: on two cores, one per core (the main process has only the
#: small files left to write while they draw)
MAX_WORKERS = 2


def worker_count(n_figures: int) -> int:
    """Workers worth starting for ``n_figures`` PNGs on this machine (0: draw in-process).

    One worker costs no more CPU than drawing in-process (it imports matplotlib instead of
    the main process) and needs only a part of a core while the study runs; each further
    worker imports matplotlib once more, which pays only on a core that would be idle,
    so their number is limited to the cores not busy by the load average.
    """
    if getattr(sys, "frozen", False) or n_figures <= 0:
        return 0
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else \
        (os.cpu_count() or 1)
    if cores < 2:
        return 0
    try:
        busy = os.getloadavg()[0]
    except (AttributeError, OSError):  # Windows: no load average
        busy = 0.0
    idle = max(1, int(cores - busy + 0.5))  # cores not busy with other processes
    return min(MAX_WORKERS, n_figures, idle)


def _serve(conn, parent: int) -> None:
    """Worker main loop: import and warm matplotlib, then draw each job sent on ``conn``.

    A job is ``(cables, folder)``; the reply is ``("ok", [paths])`` or ``("error", text)``.
    ``None`` or a closed pipe ends the worker; so does a parent that has gone (a run
    killed between two files), before it writes anything more.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    try:
        from solver.plots import draw_cables, warm_up

        warm_up()
    except BaseException:  # noqa: BLE001 - reported to the parent, which draws instead
        _send(conn, ("error", traceback.format_exc()))
        return
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None or os.getppid() != parent:
            return
        cables, folder = job
        try:
            paths = draw_cables(cables, Path(folder))
            reply = ("ok", [str(p) for p in paths])
        except BaseException:  # noqa: BLE001 - the parent draws these cables itself
            reply = ("error", traceback.format_exc())
        if not _send(conn, reply):
            return


def _send(conn, msg) -> bool:
    try:
        conn.send(msg)
        return True
    except (OSError, EOFError):
        return False


class PlotWorkers:
    """Worker processes for the PNGs of one run (a context manager; see the module doc).

    ``n``: processes to start (:func:`worker_count`); 0 draws everything in-process.
    """

    def __init__(self, n: int) -> None:
        self._workers: list[tuple[object, object]] = []  # (process, connection)
        self._pending: list[tuple[object, object, list]] = []
        self._cables: list[PlotCable] = []
        self._local: list[PlotCable] = []
        self._folder = Path()
        if n <= 0:
            return
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        for _ in range(n):
            try:
                here, there = ctx.Pipe()
                proc = ctx.Process(target=_serve, args=(there, os.getpid()), daemon=True,
                                   name="cablegrasp-plots")
                proc.start()
                there.close()
            except (OSError, RuntimeError):
                break  # fewer workers; wait() draws the rest in-process
            self._workers.append((proc, here))

    def __enter__(self) -> PlotWorkers:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def submit(self, res: StudyResult, folder: Path) -> None:
        """Send the figures of ``res`` to the workers and return at once (:meth:`wait`).

        Cable k goes to worker k mod n (the figures cost about the same each).
        """
        from solver.plots import plot_data

        folder.mkdir(parents=True, exist_ok=True)
        self._folder = folder
        self._cables = plot_data(res)
        self._pending = []
        self._local = []
        n = len(self._workers)
        for i, (proc, conn) in enumerate(self._workers):
            share = self._cables[i::n]
            if share and _send(conn, (share, str(folder))):
                self._pending.append((proc, conn, share))
            else:
                self._local += share
        if n == 0:
            self._local = list(self._cables)

    def wait(self) -> list[Path]:
        """The PNGs of the last :meth:`submit` (cable order), once all are written."""
        from solver.plots import draw_cables, plot_path

        local = list(self._local)
        for proc, conn, share in self._pending:
            status = "died"
            try:
                while not conn.poll(0.2):
                    if not proc.is_alive():
                        break
                else:
                    status, _ = conn.recv()
            except (EOFError, OSError):
                pass
            if status != "ok":
                local += share
        self._pending = []
        if local:  # drawn here, so that an error is raised as without workers
            order = {c.name: k for k, c in enumerate(self._cables)}
            draw_cables(sorted(local, key=lambda c: order[c.name]), self._folder)
        return [plot_path(self._folder, c.name) for c in self._cables]

    def close(self) -> None:
        """End the workers (they exit on the closed pipe; the rest are terminated)."""
        for _, conn in self._workers:
            _send(conn, None)
            conn.close()
        for proc, _ in self._workers:
            proc.join(timeout=1.0)
            if proc.is_alive():
                proc.terminate()
                proc.join(timeout=1.0)
        self._workers = []
