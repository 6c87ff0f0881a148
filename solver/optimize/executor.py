"""The executor the optimiser evaluates candidates on.

The sweep executor (`solver.sweep.executor.make_executor`: in-process, process pool or
Dask) where it is installed; otherwise an equivalent minimal one on
`concurrent.futures` with the same ``map(fn, items, progress=None, cancel=None)``
yielding ``(index, result)``.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from solver.errors import Cancelled, InputError


def make(workers: int | None = None, dask: str | None = None):
    """An executor with ``workers`` processes (1: in this process) or on a Dask scheduler."""
    try:
        from solver.sweep.executor import make_executor
    except ImportError:
        if dask is not None:
            raise InputError("Dask needs the sweep executor (solver.sweep), not installed",
                             field="--dask") from None
        return _Pool(workers)
    return make_executor(workers=workers, dask=dask)


class _Pool:
    """Fallback: a spawn-started process pool (workers=1: in this process)."""

    def __init__(self, workers: int | None):
        self.workers = workers or max(multiprocessing.cpu_count(), 1)
        self._pool = None

    def map(self, fn, items, progress=None, cancel=None):
        items = list(items)
        if self.workers == 1:
            for i, item in enumerate(items):
                if cancel is not None and cancel():
                    raise Cancelled()
                yield i, fn(item)
                if progress:
                    progress(i + 1, len(items))
            return
        if self._pool is None:
            self._pool = ProcessPoolExecutor(self.workers,
                                             mp_context=multiprocessing.get_context("spawn"))
        futs = {self._pool.submit(fn, item): i for i, item in enumerate(items)}
        done = 0
        try:
            while futs:
                finished, _ = wait(futs, timeout=0.2, return_when=FIRST_COMPLETED)
                if cancel is not None and cancel():
                    raise Cancelled()
                for f in finished:
                    i = futs.pop(f)
                    done += 1
                    if progress:
                        progress(done, len(items))
                    yield i, f.result()
        finally:
            for f in futs:
                f.cancel()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


