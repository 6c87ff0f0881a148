"""Keep numpy's OpenBLAS single-threaded inside the small, latency-bound hot loops.

The exact solver does many tiny matrix-vector products (thousands × 6 or × 21). OpenBLAS
threads them, which costs far more than it saves, and on a loaded machine it can be
slower by 10-100× (threads spin waiting for cores). :func:`single_threaded_blas` sets the
thread count of the OpenBLAS bundled with numpy to 1 for the duration of a block and
restores it afterwards; where that library or its symbols are not found it does nothing.
"""

from __future__ import annotations

import ctypes
import glob
import os
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=1)
def _openblas() -> tuple | None:
    base = os.path.join(os.path.dirname(np.__file__), os.pardir, "numpy.libs")
    for path in glob.glob(os.path.join(base, "*openblas*.so*")):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for set_name, get_name in (("scipy_openblas_set_num_threads64_",
                                    "scipy_openblas_get_num_threads64_"),
                                   ("scipy_openblas_set_num_threads",
                                    "scipy_openblas_get_num_threads"),
                                   ("openblas_set_num_threads", "openblas_get_num_threads")):
            if hasattr(lib, set_name) and hasattr(lib, get_name):
                setter, getter = getattr(lib, set_name), getattr(lib, get_name)
                setter.argtypes = [ctypes.c_int]
                getter.restype = ctypes.c_int
                return setter, getter
    return None


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run the block with numpy's OpenBLAS limited to one thread (no-op if unavailable)."""
    fns = _openblas()
    if fns is None:
        yield
        return
    setter, getter = fns
    previous = int(getter())
    if previous == 1:
        yield
        return
    setter(1)
    try:
        yield
    finally:
        setter(previous)
