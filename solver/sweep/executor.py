"""One ``map`` for sweeps, optimisers and background re-runs: in-process, on a local
process pool, or on a Dask cluster.

``ex.map(fn, items, progress=None, cancel=None)`` yields ``(index, fn(item))`` in the
order the results arrive (``index`` = position in ``items``). ``fn`` must be a
module-level function and items and results must pickle: a worker on another machine
gets nothing else. ``items`` may be a lazy iterable (pass ``total=`` for progress): only
a few items more than there are workers are taken ahead, so the caller can prepare
item k+1 while item k is solved. ``progress(done, total)`` after each result;
``cancel()`` returning True stops with :class:`~solver.errors.Cancelled` and drops the
pending work. An exception raised by ``fn`` propagates (callers that want to go on
after a failure catch it inside ``fn`` and return it as data).

- :class:`SerialExecutor` (``workers=1``): in this process, one BLAS thread.
- :class:`PoolExecutor`: ``workers`` processes (default: one per core), started with
  ``spawn`` (safe beside threads and Qt); a worker process that dies (killed, out of
  memory) is replaced and its unfinished items are run again, so nothing is lost or
  returned twice.
- :class:`DaskExecutor`: a ``distributed.Client`` on a scheduler address, or on a
  ``LocalCluster`` for ``"local"``; Dask re-runs the tasks of a lost worker itself.
"""

from __future__ import annotations

import contextlib
import os
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from solver.errors import Cancelled, InputError, SolveError

ProgressFn = Callable[[int, int], None]  # (results so far, total or 0 if unknown)
CancelFn = Callable[[], bool]
#: How often a dying worker may take the local pool down before the map gives up.
MAX_POOL_RESTARTS = 3
#: Items taken ahead per worker (keeps workers busy while the caller prepares more).
LOOKAHEAD = 2
_POLL_S = 0.2  # how often cancel() is asked while waiting


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not on Linux
        return max(os.cpu_count() or 1, 1)


def single_thread_blas():
    """A context limiting BLAS/OpenMP to one thread: several workers share the cores,
    and every executor then computes with the same threading (identical numbers)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1)


def _call(fn: Callable, item: Any) -> Any:
    with single_thread_blas():
        return fn(item)


def _total(items: Iterable, total: int | None) -> int:
    if total is not None:
        return total
    try:
        return len(items)  # type: ignore[arg-type]
    except TypeError:
        return 0


class SerialExecutor:
    """Every item in this process, one after the other."""

    workers = 1

    def map(self, fn: Callable, items: Iterable, progress: ProgressFn | None = None,
            cancel: CancelFn | None = None, *, total: int | None = None
            ) -> Iterator[tuple[int, Any]]:
        n = _total(items, total)
        for i, item in enumerate(items):
            if cancel is not None and cancel():
                raise Cancelled()
            result = _call(fn, item)
            if progress is not None:
                progress(i + 1, n)
            yield i, result

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class PoolExecutor(SerialExecutor):
    """A local pool of ``workers`` processes."""

    def __init__(self, workers: int | None = None):
        self.workers = workers or default_workers()
        self._pool: ProcessPoolExecutor | None = None

    def _start(self) -> ProcessPoolExecutor:
        if self._pool is None:
            import multiprocessing

            self._pool = ProcessPoolExecutor(self.workers,
                                             mp_context=multiprocessing.get_context("spawn"))
        return self._pool

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def map(self, fn, items, progress=None, cancel=None, *, total=None):
        n = _total(items, total)
        source = enumerate(items)
        pending: dict = {}  # future → index
        held: dict[int, Any] = {}  # index → item, until its result is in
        done = restarts = 0
        exhausted = False
        try:
            while True:
                while not exhausted and len(pending) < LOOKAHEAD * self.workers:
                    _check(cancel)
                    nxt = next(source, None)
                    if nxt is None:
                        exhausted = True
                        break
                    i, item = nxt
                    held[i] = item
                    pending[self._start().submit(_call, fn, item)] = i
                if not pending:
                    return
                finished, _ = wait(pending, timeout=_POLL_S, return_when=FIRST_COMPLETED)
                _check(cancel)
                for fut in finished:
                    i = pending.pop(fut)
                    try:
                        result = fut.result()
                    except BrokenProcessPool:
                        restarts += 1
                        if restarts > MAX_POOL_RESTARTS:
                            raise SolveError(f"worker processes died {restarts} times "
                                             "(out of memory?); giving up") from None
                        pending = self._restart(fn, held)
                        break
                    del held[i]
                    done += 1
                    if progress is not None:
                        progress(done, n)
                    yield i, result
        finally:
            for fut in pending:
                fut.cancel()

    def _restart(self, fn, held: dict[int, Any]) -> dict:
        """A new pool, with every unfinished item submitted again."""
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
        pool = self._start()
        return {pool.submit(_call, fn, item): i for i, item in held.items()}


class DaskExecutor(SerialExecutor):
    """Tasks on a Dask cluster: ``address`` of a running scheduler, or ``"local"`` for a
    LocalCluster of ``workers`` single-threaded worker processes on this machine."""

    def __init__(self, address: str = "local", workers: int | None = None):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise InputError("Dask is not installed: pip install 'cablegrasp[dask]'",
                             field="--dask") from None
        self._cluster = None
        if address == "local":
            import logging

            self._cluster = LocalCluster(n_workers=workers or default_workers(),
                                         threads_per_worker=1, processes=True,
                                         dashboard_address=None, silence_logs=logging.ERROR)
            self.client = Client(self._cluster)
        else:
            try:
                self.client = Client(address, timeout="15s")
            except OSError as exc:
                raise InputError(f"cannot connect to the Dask scheduler {address!r}: {exc}",
                                 field="--dask") from None
        self.workers = max(len(self.client.scheduler_info().get("workers", {})), 1)

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def map(self, fn, items, progress=None, cancel=None, *, total=None):
        from distributed import as_completed

        n = _total(items, total)
        tag = uuid.uuid4().hex[:8]
        source = enumerate(items)
        index: dict[str, int] = {}
        live: dict[str, Any] = {}  # futures whose result has not been taken yet
        running = as_completed()
        done = 0
        exhausted = False

        def top_up() -> None:
            nonlocal exhausted
            while not exhausted and running.count() < LOOKAHEAD * self.workers + 1:
                nxt = next(source, None)
                if nxt is None:
                    exhausted = True
                    return
                i, item = nxt
                fut = self.client.submit(_call, fn, item, key=f"{fn.__name__}-{tag}-{i}",
                                         pure=False)
                index[fut.key] = i
                live[fut.key] = fut
                running.add(fut)

        try:
            _check(cancel)
            top_up()
            while not running.is_empty():
                batch = running.next_batch(block=False)
                if not batch:
                    _check(cancel)
                    time.sleep(_POLL_S / 4)
                    continue
                for fut in batch:
                    result = fut.result()  # an exception in fn re-raises here
                    done += 1
                    if progress is not None:
                        progress(done, n)
                    del live[fut.key]
                    yield index[fut.key], result
                    fut.release()
                _check(cancel)
                top_up()
        finally:
            with contextlib.suppress(Exception):
                running.clear()
                if live:
                    self.client.cancel(list(live.values()))


def _check(cancel: CancelFn | None) -> None:
    if cancel is not None and cancel():
        raise Cancelled()


def make_executor(workers: int | None = None, dask: str | None = None):
    """The executor for the CLI options ``--workers N`` and ``--dask ADDRESS|local``."""
    if workers is not None and workers < 1:
        raise InputError(f"must be at least 1, got {workers}", field="--workers")
    if dask is not None:
        return DaskExecutor(dask, workers)
    if (workers or default_workers()) == 1:
        return SerialExecutor()
    return PoolExecutor(workers)
