"""Sweeps over a scenario's inputs (SPEC section 8): variants on a process pool or a Dask
cluster, resumable results on disk, envelopes and sensitivities.

Modules: `keypath` (key paths into the scenario document), `spec` (the sweep file and
its variants), `executor` (``map`` over a local process pool or Dask), `task` (what a
worker solves), `store` (crash-safe results on disk), `envelope`, `sensitivity`,
`plots`, `report` (the sweep's Excel report), `run` (the whole sweep), `command` (CLI).
"""

from solver.sweep.spec import SCHEMA, SweepSpec, Variant, load_sweep, sweep_from_dict

__all__ = ["SCHEMA", "SweepSpec", "Variant", "load_sweep", "sweep_from_dict"]
