"""PNG plots drawn in worker processes, in parallel with the rest of ``python -m solver run``.

Importing matplotlib and drawing the figures was most of the time a run spent on its
outputs (three cables: about a quarter of the whole run). :class:`PlotWorkers` starts its
process when the run has read the scenario, so that it imports matplotlib while the main
process checks the geometry (a single-threaded phase that leaves a core idle) and then
draws a made-up figure to warm up (:func:`solver.plots.warm_up`); the run then sends it
each cable's figure (:func:`solver.plots.render_png` of a `solver.plot_data.PlotCable`, a
few kB) as soon as the study has solved that cable, so that all but the last are drawn
during the study and the last while the main process writes the CSV, results.json and
the Excel report. A thread of the run receives each PNG as soon as it is drawn (a pipe
holds about one: a worker would wait with the next until the run asks for them).

The workers send back the PNG bytes; only the main process writes into the result folder,
so the atomic write (`solver.outputs.folder`) is unchanged, and the files are the ones
drawn in-process (same code, same settings). Anything that goes wrong in a worker (it
cannot start, dies, raises) makes :meth:`PlotWorkers.wait` draw the affected cables in the
calling process instead, so errors surface as they would without workers. Processes are
started with ``spawn`` (the same on every platform, and no fork of a process that holds
numba's and BLAS's threads); none in a frozen bundle, whose executable is not Python.
"""

from __future__ import annotations

import os
import queue
import signal
import sys
import threading
import traceback
from pathlib import Path
from typing import TYPE_CHECKING

from solver.errors import InputError

if TYPE_CHECKING:
    from solver.plot_data import PlotCable

WORKERS_ENV = "CABLEGRASP_PLOT_WORKERS"

#: at most this many workers: one keeps up with the study (it draws each figure while the
#: next cable is solved); each further one costs another interpreter and matplotlib
#: import (~0.8 s of CPU) on the core the study's second thread uses
MAX_WORKERS = 1
#: idle cores (cores minus the 1-minute load average) below which no worker is started
IDLE_CORES = 0.75
#: the figure a worker draws while it waits for its first job, (panels, waypoints): the
#: shape of the reference scenarios' (two grippers, 15 waypoints); another shape still
#: gets its fonts and text measures loaded
WARM_UP = (2, 15)
#: first item of the message that asks a worker for a warm-up (:meth:`PlotWorkers.warm_up`)
WARM_UP_JOB = "warm up"


def worker_count(n_figures: int) -> int:
    """Workers worth starting for ``n_figures`` PNGs on this machine (0: draw in-process).

    Each worker costs its own interpreter and matplotlib import (~0.5 s of CPU on a quiet
    2-core machine), paid on a core the run leaves idle. Without such a core (load
    average above cores - 0.75) that CPU is taken from the run itself and drawing
    in-process is cheaper, so: none then, else one per figure, at most
    :data:`MAX_WORKERS` and the cores this process may use. ``CABLEGRASP_PLOT_WORKERS=k``
    sets the number (0: none; ``python -m solver bench run`` compares 0, 1 and 2).
    """
    if getattr(sys, "frozen", False) or n_figures <= 0:
        return 0
    wanted = os.environ.get(WORKERS_ENV, "").strip()
    if wanted:
        try:
            return max(0, min(int(wanted), n_figures))
        except ValueError:
            raise InputError(f"expected a whole number of processes, got {wanted!r}",
                             field=WORKERS_ENV) from None
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else \
        (os.cpu_count() or 1)
    try:
        busy = os.getloadavg()[0]
    except (AttributeError, OSError):  # Windows: no load average
        busy = 0.0
    if cores < 2 or cores - busy < IDLE_CORES:
        return 0
    return min(MAX_WORKERS, n_figures, cores)


def _serve(jobs, replies, parent: int, warm_up: tuple[int, int] | None) -> None:
    """Worker main loop: import matplotlib, draw the warm-up figure, then render each job
    received on ``jobs`` and send the reply on ``replies``.

    A job is a list of PlotCable; the reply ``("ok", [png bytes, ...])`` (same order) or
    ``("error", traceback text)``. ``(WARM_UP_JOB, (panels, waypoints))`` asks for a
    warm-up (:func:`solver.plots.warm_up`; no reply). ``None``, a closed pipe or a parent
    that has gone end the worker. ``warm_up``: (panels, waypoints) of a warm-up to do
    first, or None.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    try:
        _without_property_tables()
        from solver import plots
    except BaseException:  # noqa: BLE001 - reported to the parent, which draws instead
        _send(replies, ("error", traceback.format_exc()))
        return
    if warm_up is not None:
        _warm_up(plots, warm_up)
    while True:
        try:
            job = jobs.recv()
        except (EOFError, OSError):
            return
        if job is None or os.getppid() != parent:
            return
        if isinstance(job, tuple) and job[0] == WARM_UP_JOB:
            _warm_up(plots, job[1])
            continue
        try:
            reply = ("ok", [plots.render_png(cab) for cab in job])
        except BaseException:  # noqa: BLE001 - the parent draws these cables itself
            reply = ("error", traceback.format_exc())
        if not _send(replies, reply):
            return


def _without_property_tables() -> None:
    """Import matplotlib's Artist without the tables of settable properties it writes into
    docstrings: as each Artist class is created, and as ``%(Line2D:kwdoc)s`` and the like
    are filled into Axes' method docs, ``matplotlib.artist.kwdoc`` parses the docstring of
    every setter (~0.2-0.3 s of CPU, a quarter of a worker's matplotlib import). A worker
    only draws, and help texts do not change a pixel; matplotlib looks the function up
    at each call (``_docstring._ArtistKwdocLoader`` too), so an empty table is used from
    here on. The base class's own table is written by the import itself."""
    import matplotlib.artist

    matplotlib.artist.kwdoc = _no_property_table


def _no_property_table(artist) -> str:
    return "Properties: (not listed in CableGrasp's plot workers)"


def _warm_up(plots, shape: tuple[int, int]) -> None:
    try:
        plots.warm_up(*shape)
    except Exception:  # noqa: BLE001, S110 - only a head start: the jobs show any error
        pass


def _send(conn, msg) -> bool:
    try:
        conn.send(msg)
        return True
    except (OSError, EOFError, ValueError):  # ValueError: the pipe is closed
        return False


class _Worker:
    """One worker process, the pipe of its jobs and a thread that receives its replies
    as they come: a pipe holds about one PNG, so that a worker would otherwise wait with
    its second PNG until :meth:`PlotWorkers.wait`, and draw the last cable only then."""

    def __init__(self, ctx, warm_up: tuple[int, int] | None) -> None:
        jobs_out, self.jobs = ctx.Pipe(duplex=False)
        self._replies, replies_in = ctx.Pipe(duplex=False)
        self.proc = ctx.Process(target=_serve, args=(jobs_out, replies_in, os.getpid(),
                                                     warm_up),
                                daemon=True, name="cablegrasp-plots")
        try:
            self.proc.start()
        except BaseException:
            self.jobs.close()
            self._replies.close()
            raise
        finally:  # the worker's ends: with these closed, its exit closes the pipes
            jobs_out.close()
            replies_in.close()
        self._received: queue.SimpleQueue = queue.SimpleQueue()
        self._gone = False  # the reply pipe has closed: the worker has ended
        self._reader = threading.Thread(target=self._receive, daemon=True,
                                        name="cablegrasp-plot-replies")
        self._reader.start()

    def _receive(self) -> None:
        while True:
            try:
                msg = self._replies.recv()
            except Exception:  # noqa: BLE001 - EOFError, OSError: the worker has ended
                self._received.put(None)
                return
            self._received.put(msg)

    def reply(self) -> list[bytes] | None:
        """The PNGs of this worker's oldest job not yet answered, or None when that job
        failed or the worker has ended."""
        if self._gone:
            return None
        msg = self._received.get()
        if msg is None:
            self._gone = True
            return None
        status, payload = msg
        return payload if status == "ok" else None

    def close(self) -> None:
        """SIGTERM (the worker holds nothing to save: the PNGs already came back, and it
        writes no file), instead of waiting ~0.5 s for an interpreter with matplotlib
        loaded to shut down."""
        self.jobs.close()
        self.proc.terminate()

    def join(self) -> None:
        self.proc.join(timeout=5.0)
        self._reader.join(timeout=5.0)
        self._replies.close()


class PlotWorkers:
    """Worker processes for the PNGs of one run (a context manager; see the module doc).

    ``n``: processes to start (:func:`worker_count`); with 0, :meth:`wait` draws all.
    ``warm_up``: (panels, waypoints) of a figure each worker draws while it waits for its
    first job (:func:`solver.plots.warm_up`; the first figure of a shape costs about twice
    a later one), None for none.
    """

    def __init__(self, n: int, warm_up: tuple[int, int] | None = WARM_UP) -> None:
        self._workers: list[_Worker] = []
        self._jobs: list[tuple[int | None, list[PlotCable]]] = []  # (worker or None, cables)
        self._next = 0
        if n <= 0:
            return
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        for _ in range(n):
            try:
                self._workers.append(_Worker(ctx, warm_up))
            except (OSError, RuntimeError):
                break  # fewer workers; wait() draws the rest in this process

    def __enter__(self) -> PlotWorkers:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def warm_up(self, shape: tuple[int, int]) -> None:
        """Ask each worker for a warm-up of ``shape`` (panels, waypoints) before its next
        job, for workers started before the figures' shape was known (``warm_up=None``)."""
        for worker in self._workers:
            _send(worker.jobs, (WARM_UP_JOB, shape))

    def submit(self, cables: list[PlotCable]) -> None:
        """Start drawing ``cables`` (one job per cable, in turn over the workers; they
        cost about the same each); returns at once. May be called from another thread
        than :meth:`wait` (not at the same time)."""
        for cab in cables:
            k = None
            if self._workers:
                k = self._next % len(self._workers)
                self._next += 1
                if not _send(self._workers[k].jobs, [cab]):
                    k = None
            self._jobs.append((k, [cab]))

    def submitted(self) -> set[str]:
        """Names of the cables submitted and not yet written by :meth:`wait`."""
        return {cab.name for _, cables in self._jobs for cab in cables}

    def wait(self, folder: Path) -> list[Path]:
        """Write the PNGs of every :meth:`submit` so far into ``folder`` (created), in
        submission order, once they are drawn; returns their paths."""
        from solver.plot_data import plot_path

        folder.mkdir(parents=True, exist_ok=True)
        jobs, self._jobs = self._jobs, []
        out = []
        for k, cables in jobs:
            pngs = None if k is None else self._reply(k)
            if pngs is None:  # drawn here, so that an error is raised as without workers
                from solver.plots import render_png

                pngs = [render_png(cab) for cab in cables]
            for cab, png in zip(cables, pngs, strict=True):
                path = plot_path(folder, cab.name)
                path.write_bytes(png)
                out.append(path)
        return out

    def _reply(self, k: int) -> list[bytes] | None:
        """The PNGs of worker k's oldest job, or None when it failed or died."""
        return self._workers[k].reply()

    def close(self) -> None:
        """End the workers at once (:meth:`_Worker.close`)."""
        for worker in self._workers:
            worker.close()
        for worker in self._workers:
            worker.join()
        self._workers = []
