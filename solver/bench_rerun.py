"""``python -m solver bench rerun``: the GUI's re-run after one cable parameter changed.

The user edits EI1 of cable 1 of the reference study; the straightforward way solves the
whole edited study again (:func:`solver.study.run_study`), the staged way prepares it
(trajectories; contact models from the cache) and re-solves only cable 1
(:func:`solver.study.solve_cable`), keeping the other cables' results. Medians over
``repeats`` runs after a warm-up, in the same process, and their ratio.
"""

from __future__ import annotations

import dataclasses
import statistics
import time

from solver.library import SAMPLES

REFERENCE = SAMPLES / "battery_modules" / "battery_modules_cu.toml"
CABLE = "cable 1"


def edited(sc, factor: float):
    """The scenario with cable 1's EI1 scaled by ``factor`` (as the GUI's cable table does)."""
    cables = []
    for c in sc.cables:
        if c.name == CABLE:
            c = dataclasses.replace(c, parameters={**c.parameters,
                                                   "EI1": factor * c.parameters["EI1"]})
        cables.append(c)
    return dataclasses.replace(sc, cables=tuple(cables))


def _median_time(fn, repeats: int) -> tuple[float, list[float], float]:
    """Median wall time, the runs, and the median CPU time of this process (on a busy
    machine the CPU time is what an idle core would take for single-threaded work)."""
    times, cpu = [], []
    for k in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn(k)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(times), times, statistics.median(cpu)


def run(report=print, repeats: int = 5) -> dict:
    from solver.scenario import load_scenario
    from solver.study import prepare, run_study, solve_cable

    sc = load_scenario(REFERENCE)
    run_study(sc)  # warm-up: imports, compiled kernels, contact models into the cache
    variants = [edited(sc, 1.0 + 0.05 * (k + 1)) for k in range(repeats)]

    def staged(k: int) -> None:
        solve_cable(prepare(variants[k]), CABLE)

    def whole(k: int) -> None:
        run_study(variants[k])

    one, one_runs, one_cpu = _median_time(staged, repeats)
    full, full_runs, full_cpu = _median_time(whole, min(repeats, 3))
    report(f"GUI re-run ({REFERENCE.name}, EI1 of {CABLE} changed): re-solve that cable "
           f"{one:.3f} s wall / {one_cpu:.3f} s CPU (median of {repeats}; goal <= 0.5 s); "
           f"whole study again {full:.2f} s wall / {full_cpu:.2f} s CPU (median of "
           f"{len(full_runs)}); ratio {full / one:.1f}x")
    return {"rerun_one_cable_s": one, "rerun_runs_s": one_runs, "rerun_cpu_s": one_cpu,
            "whole_study_s": full, "whole_study_runs_s": full_runs,
            "whole_study_cpu_s": full_cpu, "ratio": full / one}
