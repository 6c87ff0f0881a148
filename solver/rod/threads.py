"""BLAS threading for the rod solver's small, latency-bound products.

The rod solver does many small batched products and banded solves; OpenBLAS threads
cost more than they save there and, on a loaded machine, spin waiting for cores.
:func:`single_blas_thread` limits BLAS to one thread for the duration of a block
(threadpoolctl, scoped: the previous limits are restored on exit).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache

from threadpoolctl import ThreadpoolController


@lru_cache(maxsize=1)
def _controller() -> ThreadpoolController:
    # inspecting the loaded libraries costs ~0.2 ms; the controller is built once
    return ThreadpoolController()


@contextmanager
def single_blas_thread() -> Iterator[None]:
    """Run the block with BLAS limited to one thread (restored afterwards)."""
    with _controller().limit(limits=1, user_api="blas"):
        yield
