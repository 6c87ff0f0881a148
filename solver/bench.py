"""``python -m solver bench [rod|contact|study|run|all]``: medians and ratios on this machine."""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from solver.library import RESOURCES

REFERENCE = RESOURCES.parent / "samples" / "battery_modules" / "battery_modules_cu.toml"


#: waypoints of each reference cable in the rod convergence study (of 15: the first 8 keep
#: the bent part of the path, WP 5-8, and halve the cost; the largest changes, WP 13-15,
#: are ~10 % above those of WP 8 with the same order)
ROD_CONVERGENCE_WAYPOINTS = 8


def bench_rod_convergence(report=print, waypoints: int | None = ROD_CONVERGENCE_WAYPOINTS,
                          sizes: tuple[int, ...] = (25, 50, 100, 200, 400)) -> dict:
    """Observed convergence order of the rod on the reference study's cables: the plug
    wrenches at N and 2N elements compared by the discretisation check's measure
    (``solver.verify.wrench_change``), see ``solver.rod.bench.convergence``."""
    from solver.rod import RodProperties
    from solver.rod.bench import convergence, report_convergence
    from solver.scenario import load_scenario
    from solver.study import plan_cable
    from solver.verify import FLOOR_FRACTION, wrench_change

    sc = load_scenario(REFERENCE)
    cap = "all waypoints" if waypoints is None else f"waypoints 1-{waypoints}"
    report(f"rod convergence on {REFERENCE.name} ({cap} of each cable; change = "
           f"solver.verify.wrench_change, max over waypoints and both plugs):")
    out = {}
    for cab in sc.cables:
        plan = plan_cable(sc, cab)
        if plan.clamps is None:
            continue  # a wrench table: no rod
        p = cab.parameters
        props = RodProperties(EA=p["EA"], EI1=p["EI1"], EI2=p["EI2"], GJ=p["GJ"],
                              rho_L=p["rho_L"], length=cab.length)
        floor = FLOOR_FRACTION * max(p["EI1"], p["EI2"], p["GJ"]) / cab.length**2
        conv = convergence(props, *plan.clamps, sc.settings.gravity,
                           lambda w, wf, L=cab.length, f=floor: wrench_change(w, wf, L, f),
                           sizes=sizes, waypoints=waypoints)
        report_convergence(cab.name, conv, report)
        out[cab.name] = {"sizes": list(conv.sizes), "change": conv.change,
                         "to_finest": conv.to_finest, "orders": conv.orders,
                         "cpu_s": conv.cpu_s, "flags": conv.statuses}
    return out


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


#: run in the fresh process of `bench_run`: the CLI `run` of argv[1] into argv[2], then one
#: JSON line with the time to import `solver.runner` and the runner's stages
_TIMED_RUN = """
import json, resource, sys, time
t0, c0 = time.perf_counter(), time.process_time()
import solver.runner
t1, c1 = time.perf_counter(), time.process_time()
from solver.cli import main
rc = main(["run", sys.argv[1], "--out", sys.argv[2], "--quiet"])
t2 = time.perf_counter()
workers = resource.getrusage(resource.RUSAGE_CHILDREN)
own = resource.getrusage(resource.RUSAGE_SELF)
stats = [vars(x) for x in solver.runner.CACHE_STATS]
print("STAGES " + json.dumps({"rc": rc, "imports": [t1 - t0, c1 - c0], "cache": stats,
                              "stages": solver.runner.STAGES, "inside": t2 - t0,
                              "cpu": own.ru_utime + own.ru_stime,
                              "workers_cpu": workers.ru_utime + workers.ru_stime}))
"""


def python_speed() -> float:
    """Seconds of a pure-Python loop of 1e7 additions, from a 2e6 loop (this machine's
    speed and load at the moment, to compare figures taken on different days)."""
    t = time.perf_counter()
    s = 0
    for i in range(2_000_000):
        s += i
    return 5 * (time.perf_counter() - t)


#: the ways `bench_run` compares, as the environment of the run: the study in one thread
#: or with the contact models built beside the first cable's rod and each cable's grasp
#: forces beside the next cable's rod (CABLEGRASP_STUDY_THREADS, solver.study.study_threads),
#: the PNGs drawn in the main process or by plot workers that start after the scenario is
#: read and draw each cable's figure as the study solves it (CABLEGRASP_PLOT_WORKERS,
#: solver/outputs/plot_workers.py). The first is the reference of the ratios.
RUN_MODES = {
    "1 thread, plots in-process": {"CABLEGRASP_STUDY_THREADS": "1",
                                   "CABLEGRASP_PLOT_WORKERS": "0"},
    "2 threads, plots in-process": {"CABLEGRASP_STUDY_THREADS": "2",
                                    "CABLEGRASP_PLOT_WORKERS": "0"},
    "2 threads, 1 plot worker": {"CABLEGRASP_STUDY_THREADS": "2",
                                 "CABLEGRASP_PLOT_WORKERS": "1"},
    "2 threads, 2 plot workers": {"CABLEGRASP_STUDY_THREADS": "2",
                                  "CABLEGRASP_PLOT_WORKERS": "2"},
}


#: not passed to the runs: the bytecode switch (see `_timed_run`) and the cache's switches (each run
#: gets its cache folder from `bench_run`)
_NOT_INHERITED = frozenset({"PYTHONDONTWRITEBYTECODE", "CABLEGRASP_CACHE", "CABLEGRASP_CACHE_DIR"})


def _timed_run(scenario: Path, out: Path, mode_env: dict[str, str]) -> tuple[float, dict]:
    # PYTHONDONTWRITEBYTECODE (set on some build and CI machines) would make every run
    # compile the solver's sources again (~0.3 s); an installed or used copy has its
    # bytecode cache, which the warm-up run writes here
    env = {k: v for k, v in os.environ.items()
           if k not in RUN_MODES_KEYS and k not in _NOT_INHERITED}
    env.update(mode_env)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", _TIMED_RUN, str(scenario), str(out)],
                          capture_output=True, text=True, check=False, env=env)
    wall = time.perf_counter() - t0
    line = next((x for x in proc.stdout.splitlines() if x.startswith("STAGES ")), None)
    if proc.returncode != 0 or line is None:
        raise RuntimeError(f"bench run: the run failed (exit {proc.returncode}):\n"
                           f"{proc.stderr[-2000:]}")
    return wall, json.loads(line.removeprefix("STAGES "))


#: the environment variables RUN_MODES set (removed from the runs' environment otherwise)
RUN_MODES_KEYS = frozenset(k for env in RUN_MODES.values() for k in env)

#: the states of the persistent cache of contact data (solver/cache.py) `bench_run` runs
#: each mode in: "cold" = an empty cache folder for every run (the run computes the plug
#: facts, jaw patches and contact models and writes them; pint's answers too, for texts
#: that are not plain: solver.units), "warm" = the folder a previous run of the same
#: scenario filled (the run reads them: no mesh is loaded)
CACHE_STATES = ("cold", "warm")


def bench_run(report=print, repeats: int = 3, scenario: Path = REFERENCE) -> dict:
    """The CLI ``python -m solver run`` of the reference study, a fresh process each time
    (imports, numba's cache loading, the study, every output file, the plot workers):
    best and median wall time and the CPU time (the run's process and its plot workers,
    user + system) of ``repeats`` runs per :data:`RUN_MODES` and
    :data:`CACHE_STATES` (in turn, so that all see the same load) after one warm-up run
    (numba's cache, the warm cache folder), each mode's best as a ratio to the first
    mode's of the same cache state, the stages of the fastest run of each state, the load average,
    :func:`python_speed` and what a run would choose now
    (:func:`solver.outputs.plot_workers.worker_count`, :func:`solver.study.study_threads`)."""
    from solver.outputs.plot_workers import worker_count
    from solver.study import study_threads

    load0 = os.getloadavg() if hasattr(os, "getloadavg") else None
    speed = python_speed()
    configs = [(state, mode) for state in CACHE_STATES for mode in RUN_MODES]
    walls: dict[tuple, list[float]] = {c: [] for c in configs}
    runs: dict[tuple, list[dict]] = {c: [] for c in configs}
    default = worker_count(3)
    first = next(iter(RUN_MODES))
    with tempfile.TemporaryDirectory(prefix="cablegrasp-bench-run-") as tmp:
        warm = {"CABLEGRASP_CACHE_DIR": str(Path(tmp) / "cache-warm")}
        _timed_run(scenario, Path(tmp) / "warm-up", {**RUN_MODES[first], **warm})
        for k in range(repeats):
            for state, mode in configs:
                cache = warm if state == "warm" else \
                    {"CABLEGRASP_CACHE_DIR": str(Path(tmp) / f"cache-cold-{k}-{mode}")}
                wall, stages = _timed_run(scenario, Path(tmp) / f"out{k}",
                                          {**RUN_MODES[mode], **cache})
                walls[(state, mode)].append(wall)
                runs[(state, mode)].append(stages)
    load1 = os.getloadavg() if hasattr(os, "getloadavg") else None
    load = "" if load0 is None else f"load average {load0[0]:.2f} → {load1[0]:.2f} on " \
        f"{os.cpu_count()} cores, "
    report(f"CLI run of {scenario.name}, a fresh process each ({load}pure-Python 1e7 loop "
           f"{speed:.2f} s; a run now would use {study_threads()} study thread(s) and start "
           f"{default} plot workers):")
    cpus = {c: [r["cpu"] + r["workers_cpu"] for r in rs] for c, rs in runs.items()}
    out: dict = {}
    for state in CACHE_STATES:
        report(f"  {state} cache of contact data (solver/cache.py: "
               + ("an empty folder each run" if state == "cold" else
                  "filled by an earlier run") + "):")
        ref = (state, first)
        for mode in RUN_MODES:
            c = (state, mode)
            w = walls[c]
            report(f"    {mode:<28} wall best {min(w):6.2f} s, median "
                   f"{statistics.median(w):6.2f} s ({min(w) / min(walls[ref]):.2f}×); CPU best "
                   f"{min(cpus[c]):6.2f} s ({min(cpus[c]) / min(cpus[ref]):.2f}×) over "
                   f"{repeats} runs")
        mode = min(RUN_MODES, key=lambda m, s=state: min(walls[(s, m)]))
        c = (state, mode)
        i = walls[c].index(min(walls[c]))
        best = runs[c][i]
        stages = {"interpreter start + exit": [walls[c][i] - best["inside"], None],
                  "imports (solver.runner)": best["imports"], **best["stages"]}
        hits = ", ".join(f"{k} {v}" for x in best.get("cache", []) for k, v in x.items())
        report(f"    stages of the fastest run ({mode}; wall / CPU of the main process; the "
               f"plot workers' CPU, {best['workers_cpu']:.2f} s, runs beside them; cache: "
               f"{hits or 'off'}):")
        for name, (wall, cpu) in stages.items():
            report(f"      {name:<54} {wall:6.2f} s"
                   + ("" if cpu is None else f" / {cpu:5.2f} s"))
        out[state] = {"modes": {m: {"best_s": min(walls[(state, m)]),
                                    "median_s": statistics.median(walls[(state, m)]),
                                    "runs_s": walls[(state, m)], "cpu_s": cpus[(state, m)],
                                    "environment": RUN_MODES[m]} for m in RUN_MODES},
                      "best_s": min(walls[c]), "fastest_mode": mode, "stages_best_s": stages,
                      "workers_cpu_s": best["workers_cpu"], "cache": best.get("cache")}
    return {"cache_states": out, "best_s": out["cold"]["best_s"],
            "best_warm_cache_s": out["warm"]["best_s"],
            "default_workers": default, "default_study_threads": study_threads(),
            "load_average": [load0, load1], "python_loop_1e7_s": speed}


def machine_now(report=print) -> dict:
    """Report and return the load average and :func:`python_speed` at this moment (a shared
    machine's figures mean little without them)."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    speed = python_speed()
    report("machine now: " + ("" if load is None else f"load average {load:.2f} on "
                              f"{os.cpu_count()} cores, ") + f"pure-Python 1e7 loop {speed:.2f} s")
    return {"load_average": load, "python_loop_1e7_s": speed}


def run_benchmarks(which: str = "all", json_path: Path | None = None, report=print) -> int:
    out: dict = {"machine": {"python": platform.python_version(),
                             "processor": platform.processor() or platform.machine()}}
    if which in ("all", "rod"):
        from solver.rod import bench as rod_bench

        report("== rod ==")
        now = machine_now(report)
        out["rod"] = rod_bench.run(report, speed=python_speed)
        out["rod"]["convergence"] = bench_rod_convergence(report)
        out["rod"]["machine_at_start"] = now
    if which in ("all", "contact"):
        from solver.contact import bench as contact_bench

        report("== contact ==")
        now = machine_now(report)
        out["contact"] = contact_bench.run(report)
        out["contact"]["machine_at_start"] = now
    if which in ("all", "study"):
        report("== reference study ==")
        now = machine_now(report)
        out["study"] = bench_study(report)
        out["study"]["machine_at_start"] = now
    if which in ("all", "run"):
        report("== CLI run of the reference study ==")
        out["run"] = bench_run(report)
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
