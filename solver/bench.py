"""``python -m solver bench [rod|contact|study|all]``: medians and ratios on this machine."""

from __future__ import annotations

import json
import platform
import statistics
import time
from pathlib import Path

from solver.library import RESOURCES

REFERENCE = RESOURCES.parent / "samples" / "battery_modules" / "battery_modules_cu.toml"


def bench_study(report=print, repeats: int = 3) -> dict:
    """Whole reference study (3 cables × 2 grippers × 4 surface pairs × 17 evaluations):
    best and median wall time of ``repeats`` runs after a warm-up, with the stages."""
    from solver.scenario import load_scenario
    from solver.study import run_study

    sc = load_scenario(REFERENCE)
    try:
        from solver.validation import resolve_mesh_defaults

        sc = resolve_mesh_defaults(sc)
    except ImportError:
        pass
    run_study(sc)  # warm-up (imports, compiled-kernel cache, contact-model cache)
    times, cpu, runs = [], [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        runs.append(run_study(sc))
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    med = statistics.median(times)
    best = runs[times.index(min(times))]
    stages = ", ".join(f"{k.removesuffix('_s').replace('_', ' ')} {v:.2f} s"
                       for k, v in best.timings.items() if k != "total_s")
    report(f"reference study {REFERENCE.name}: best {min(times):.2f} s, median {med:.2f} s "
           f"over {repeats} runs (CPU {min(cpu):.2f} s); stages of the best run: {stages}")
    return {"median_s": med, "best_s": min(times), "runs_s": times, "cpu_s": cpu,
            "timings_best_s": best.timings}


def run_benchmarks(which: str = "all", json_path: Path | None = None, report=print) -> int:
    out: dict = {"machine": {"python": platform.python_version(),
                             "processor": platform.processor() or platform.machine()}}
    if which in ("all", "rod"):
        from solver.rod import bench as rod_bench

        report("== rod ==")
        out["rod"] = rod_bench.run(report)
    if which in ("all", "contact"):
        from solver.contact import bench as contact_bench

        report("== contact ==")
        out["contact"] = contact_bench.run(report)
    if which in ("all", "study"):
        report("== reference study ==")
        out["study"] = bench_study(report)
    if which in ("all", "rerun"):
        from solver import bench_rerun

        report("== GUI re-run of one cable ==")
        out["rerun"] = bench_rerun.run(report)
    if which == "accuracy":  # ~1 min: the 6DLS error range of docs/contact.md
        from solver.contact import bench as contact_bench

        report("== contact accuracy (6DLS vs exact) ==")
        out["accuracy"] = contact_bench.accuracy_table(report)
    if which == "sweep":  # minutes: not part of "all"
        from solver.sweep import bench as sweep_bench

        report("== sweep ==")
        out["sweep"] = sweep_bench.run(report)
    if json_path is not None:
        json_path.write_text(json.dumps(out, indent=1, default=float))
    return 0
