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
    """Whole reference study (3 cables × 2 grippers × 4 surface pairs × 16 evaluations)."""
    from solver.scenario import load_scenario
    from solver.study import run_study

    sc = load_scenario(REFERENCE)
    run_study(sc)  # warm-up (imports, caches)
    times, last = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        last = run_study(sc)
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    report(f"reference study {REFERENCE.name}: median {med:.2f} s over {repeats} runs "
           f"(contact models {last.timings['contact_models_s']:.2f} s, rod "
           f"{last.timings['rod_s']:.2f} s, grasp forces {last.timings['grasp_force_s']:.2f} s)")
    return {"median_s": med, "runs_s": times, "timings_last_s": last.timings}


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
    if which == "sweep":  # minutes: not part of "all"
        from solver.sweep import bench as sweep_bench

        report("== sweep ==")
        out["sweep"] = sweep_bench.run(report)
    if json_path is not None:
        json_path.write_text(json.dumps(out, indent=1, default=float))
    return 0
