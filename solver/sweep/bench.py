"""``python -m solver bench sweep``: pool efficiency of a sweep with shared contact models.

The grid of ``samples/battery_modules/sweep_uncertainty.toml`` (friction 0.3…0.7 ×
EI1 = EI2 over the library's bracket × 3 delays = 60 variants of the reference study)
on a local pool of 2 workers. Figures:

- the single-study time: ``run_study`` of the base scenario with an empty contact-model
  cache (what one ``python -m solver run`` computes), median of the repeats;
- one by one: the same for ``k`` variants in a row (each from an empty cache, as
  separate runs would), per variant;
- the sweep's wall time per variant, and its ratio to both (goal ≤ 0.6 × single study).

``CABLEGRASP_BENCH_SWEEP=small`` runs a 12-variant sub-grid (friction 0.3, 0.7 × EI 0.15,
0.5 × 3 delays) on a busy machine. The machine's load average is printed with the
figures: on a shared machine, the ratios are what to compare.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

from solver.library import RESOURCES

SAMPLE = RESOURCES.parent / "samples" / "battery_modules" / "sweep_uncertainty.toml"
SMALL_GRID = {"settings.friction": [0.3, 0.7], "cables.EI1": ["0.15 N*m^2", "0.5 N*m^2"]}


def _spec(small: bool):
    import dataclasses

    from solver.sweep import load_sweep

    spec = load_sweep(SAMPLE)
    if not small:
        return spec
    params = []
    for p in spec.parameters:
        if p.key in SMALL_GRID:
            vals = tuple(p.values[0:1] + p.values[-1:])
            p = dataclasses.replace(p, values=vals)
        params.append(p)
    return dataclasses.replace(spec, parameters=tuple(params))


def _single_study(sc) -> float:
    from solver.study import clear_model_cache, run_study

    clear_model_cache()
    t0 = time.perf_counter()
    run_study(sc)
    return time.perf_counter() - t0


def run(report=print, workers: int = 2, repeats: int = 2, one_by_one: int = 3) -> dict:
    from solver.sweep.executor import PoolExecutor
    from solver.sweep.run import run_sweep
    from solver.validation import resolve_mesh_defaults

    small = os.environ.get("CABLEGRASP_BENCH_SWEEP", "") == "small"
    spec = _spec(small)
    variants = spec.variants()
    scenarios = [resolve_mesh_defaults(s) for s in spec.check()]
    load0 = os.getloadavg()
    _single_study(scenarios[0])  # warm-up: imports, compiled kernels
    single = statistics.median(_single_study(scenarios[0]) for _ in range(repeats))
    step = max(len(variants) // one_by_one, 1)
    picked = [scenarios[k] for k in range(0, len(variants), step)][:one_by_one]
    serial = statistics.mean(_single_study(sc) for sc in picked)
    with tempfile.TemporaryDirectory() as tmp, PoolExecutor(workers) as ex:
        list(ex.map(abs, range(workers)))  # start the workers before timing
        t0 = time.perf_counter()
        res = run_sweep(spec, Path(tmp) / "out", ex, plots=False)
        wall = time.perf_counter() - t0
    load1 = os.getloadavg()
    per = wall / len(variants)
    out = {"variants": len(variants), "workers": workers, "single_study_s": single,
           "one_by_one_per_variant_s": serial, "sweep_wall_s": wall,
           "sweep_per_variant_s": per, "ratio_to_single_study": per / single,
           "ratio_to_one_by_one": per / serial, "failed": len(res.failed),
           "loadavg_before": load0, "loadavg_after": load1, "grid": "small" if small else
           "full"}
    report(f"sweep {'12-variant sub-grid' if small else 'grid'} of {SAMPLE.name}: "
           f"{len(variants)} variants on {workers} workers in {wall:.1f} s = {per:.2f} s per "
           f"variant ({len(res.failed)} failed)")
    report(f"  single study (cold contact cache, median of {repeats}): {single:.2f} s; "
           f"variants one by one: {serial:.2f} s each ({len(picked)} measured)")
    report(f"  per variant / single study = {per / single:.2f} (goal ≤ 0.6); "
           f"per variant / one by one = {per / serial:.2f}")
    report(f"  load average (1 min) before {load0[0]:.1f}, after {load1[0]:.1f} on "
           f"{os.cpu_count()} cores")
    return out
