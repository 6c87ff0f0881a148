"""Command line: ``python -m solver {check,run,bench}``.

Exit status (SPEC section 5): 0 success, 2 bad input (one line naming file, field and
reason on stderr), 1 internal error.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import gc
import os
import sys
import traceback
from pathlib import Path

from solver import __version__
from solver.errors import InputError, SolveError
from solver.formats import CONTACT_METHODS


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m solver",
        description="CableGrasp: required grasp force of two-jaw grippers on connector "
                    "plugs of stiff cables (headless solver).")
    p.add_argument("--version", action="version", version=f"cablegrasp {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    c = sub.add_parser("check", help="validate a scenario and print a readable summary")
    c.add_argument("scenario", type=Path, help="scenario TOML file")
    r = sub.add_parser("run", help="solve a scenario and write results into a folder")
    r.add_argument("scenario", type=Path, help="scenario TOML file")
    r.add_argument("--out", required=True,
                   help="output folder (written atomically; DIR.previous during the swap)")
    r.add_argument("--method", choices=CONTACT_METHODS,
                   help="contact method (overrides settings.contact_method)")
    r.add_argument("--force", action="store_true",
                   help="overwrite results in --out even if a report there looks open")
    r.add_argument("--quiet", action="store_true", help="no progress on stderr")
    r.add_argument("--no-cache", action="store_true",
                   help="neither read nor write the cache of checked jaw patches and contact "
                        "models (as CABLEGRASP_CACHE=0; solver/cache.py)")
    r.add_argument("--verify", action="store_true",
                   help="discretisation check: re-solve each cable at 2x elements and 2x "
                        "sub-steps, flag waypoints whose wrench changes > 1 %% "
                        "(as settings.verify = true)")
    o = sub.add_parser("optimize", help="search grasp-force-minimal trajectories "
                       "(docs/trajectories.md) and write the optimised scenario and its results")
    o.add_argument("scenario", type=Path, help="scenario TOML file")
    o.add_argument("--out", type=Path, required=True, help="output folder")
    o.add_argument("--objective", choices=("every-pair", "peak", "best-pair"),
                   help="what to minimise (default every-pair)")
    o.add_argument("--max-duration", type=float,
                   help="duration limit as a multiple of the original (default 1.3)")
    o.add_argument("--evaluations", type=int, help="solved candidates per cable (default 50)")
    o.add_argument("--samples", type=int, help="quasi-random points per cable (default 12)")
    o.add_argument("--seed", type=int, help="of the quasi-random sample (default 1)")
    par = o.add_mutually_exclusive_group()
    par.add_argument("--workers", type=int, help="worker processes (1: in this process)")
    par.add_argument("--dask", metavar="ADDRESS", help="Dask scheduler address or 'local'")
    o.add_argument("--force", action="store_true",
                   help="overwrite results in --out even if a report there looks open")
    o.add_argument("--quiet", action="store_true", help="no progress on stderr")
    from solver.sweep.command import add_parser as add_sweep_parser

    add_sweep_parser(sub)
    f = sub.add_parser("fuzz", help="fuzz `check` with mutated scenarios (solver/fuzz.py)")
    f.add_argument("--n", type=int, default=2000, help="number of inputs (default 2000)")
    f.add_argument("--seed", type=int, default=0)
    f.add_argument("--seconds", type=float, help="stop after this time budget")
    f.add_argument("--save", type=Path, help="keep failing inputs in this folder")
    f.add_argument("--full-every", type=int, default=1, metavar="K",
                   help="every K-th input through the whole check, the others through its "
                        "reading half (default 1: all)")
    f.add_argument("--quiet", action="store_true", help="no progress every 500 inputs")
    b = sub.add_parser("bench", help="run benchmarks and print medians and ratios")
    b.add_argument("which", nargs="?", default="all",
                   choices=("all", "rod", "contact", "study", "run", "rerun", "sweep",
                            "accuracy"))
    b.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    return p


_exit_prepared = [False]


def _prepare_exit() -> None:
    """Make leaving the process cheap: at exit, before the interpreter tears its modules
    down, move every object to the collector's permanent generation (``gc.freeze``), so
    that the final garbage collections do not walk them all again (after a ``run``:
    0.6 s of CPU on the 2-core benchmark machine, 0.07 s frozen). Nothing is lost: the
    handlers registered before this one still run, and every file a command writes is
    closed before it returns; the memory goes back to the system with the process."""
    if not _exit_prepared[0]:
        atexit.register(gc.freeze)
        _exit_prepared[0] = True


#: the collector's youngest-generation threshold while a command runs (Python's default is
#: 700 new objects): see :func:`_fewer_collections`
GC_YOUNG_THRESHOLD = 10_000


@contextlib.contextmanager
def _fewer_collections():
    """Run a command with the cyclic garbage collector's first threshold raised to
    :data:`GC_YOUNG_THRESHOLD`. A command imports libraries of millions of long-lived
    objects (numba, scipy, pint, trimesh) and builds large results; at the default
    threshold the collector runs ~500 times during ``run`` and walks them all again in
    each full pass (0.5 s of CPU on the 2-core benchmark machine, 0.2 s at 10 000,
    which skips the full passes). Garbage is still collected, only in larger steps; the
    numbers computed do not depend on it. The previous thresholds are restored after."""
    old = gc.get_threshold()
    gc.set_threshold(max(old[0], GC_YOUNG_THRESHOLD), *old[1:])
    try:
        yield
    finally:
        gc.set_threshold(*old)


def main(argv: list[str] | None = None) -> int:
    _prepare_exit()
    with _fewer_collections():
        return _main(argv)


def _main(argv: list[str] | None) -> int:
    args = _parser().parse_args(argv)
    if args.command is None:
        _parser().print_help()
        return 0
    try:
        if args.command == "check":
            return _check(args)
        if args.command == "fuzz":
            from solver.fuzz import fuzz_command

            return fuzz_command(args)
        if args.command == "run":
            # the PNGs' process starts first: it imports matplotlib while this one imports
            # the solver and reads the scenario (solver.outputs.plot_workers); not for a
            # scenario path that names no file, refused at once
            from solver.outputs.plot_workers import PlotWorkers, worker_count

            workers = worker_count(1) if Path(args.scenario).is_file() else 0
            with PlotWorkers(workers, warm_up=None) as plotters:
                from solver.runner import run_command

                return run_command(args, plotters)
        if args.command == "optimize":
            from solver.optimize.command import optimize_command

            return optimize_command(args)
        if args.command == "sweep":
            from solver.sweep.command import sweep_command

            return sweep_command(args)
        if args.command == "bench":
            from solver.bench import run_benchmarks

            return run_benchmarks(args.which, args.json)
    except InputError as exc:
        print(f"error: {exc.one_line()}", file=sys.stderr)
        return 2
    except SolveError as exc:  # valid input, but the solve could not be completed
        print(f"error: {exc.one_line()}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # e.g. `python -m solver run … | head`
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silence the flush at exit
        return 0
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception:
        traceback.print_exc()
        print("internal error (please report it with the traceback above)", file=sys.stderr)
        return 1
    return 0


def _check(args) -> int:
    from solver.scenario import load_scenario
    from solver.sweep.command import check_sweep, is_sweep_file

    try:
        sweep = is_sweep_file(args.scenario)
    except RecursionError:  # too deeply nested for a sweep; the scenario reader says why
        sweep = False
    if sweep:
        return check_sweep(args.scenario)
    from solver.summary import scenario_summary
    from solver.validation import check_geometry, resolve_mesh_defaults

    sc = resolve_mesh_defaults(load_scenario(args.scenario))
    report = check_geometry(sc)
    from solver.selection.select import prepare_selection

    chosen = prepare_selection(sc)  # [selection]: reads the gripper catalogue (bad → exit 2)
    print(scenario_summary(sc))
    if chosen is not None:
        print(f"\nSelection: {len(chosen[1])} gripper models from "
              f"{', '.join(Path(f).name for f in chosen[1].files)}")
    print("\nGeometry:")
    for fact in report.facts:
        print(f"  {fact}")
    print(f"  {report.estimate.describe()}")
    for w in [*sc.warnings, *report.warnings]:
        print(f"warning: {w}")
    print("\nOK: scenario is valid.")
    return 0
