"""Sweeps over a scenario's inputs (SPEC section 8): variants on a process pool or a Dask
cluster, resumable results on disk, envelopes and sensitivities.

Modules: `keypath` (key paths into the scenario document), `spec` (the sweep file and
its variants), `executor` (``map`` over a local process pool or Dask), `task` (what a
worker solves), `store` (crash-safe results on disk), `envelope`, `sensitivity`,
`plots`, `report` (the sweep's Excel report), `run` (the whole sweep), `command` (CLI).
"""

from __future__ import annotations

import importlib

#: resolved from `spec` on first use, so that ``solver.sweep.command.add_parser`` (the
#: CLI's ``--help``) does not load the scenario model and pint
_LAZY = ("SCHEMA", "SweepSpec", "Variant", "load_sweep", "sweep_from_dict")

__all__ = list(_LAZY)


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module 'solver.sweep' has no attribute {name!r}")
    value = getattr(importlib.import_module("solver.sweep.spec"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
