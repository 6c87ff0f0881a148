"""``python -m solver sweep SWEEP.toml --out DIR`` and ``check`` of a sweep file.

Progress on stderr: a bar with ETA (tqdm) on a terminal, otherwise one line per 10 %.
"""

from __future__ import annotations

import copy
import math
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the spec loads the scenario model and pint: not for `--help`
    from solver.sweep.spec import SweepSpec


def add_parser(sub) -> None:
    """Register the ``sweep`` subcommand on the CLI's subparsers."""
    s = sub.add_parser("sweep", help="solve every variant of a sweep file (SPEC 8) on a "
                                     "process pool or a Dask cluster")
    s.add_argument("sweep", type=Path, help="sweep TOML file (schema cablegrasp.sweep/1)")
    s.add_argument("--out", type=Path, required=True,
                   help="output folder; running again into it resumes the sweep")
    s.add_argument("--workers", type=int, help="worker processes (default: one per core)")
    s.add_argument("--dask", metavar="ADDRESS",
                   help="run on a Dask scheduler (tcp://host:8786), or 'local' for a "
                        "LocalCluster on this machine")
    s.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    s.add_argument("--quiet", action="store_true", help="no progress on stderr")


def is_sweep_file(path: Path) -> bool:
    """True when the TOML file declares a sweep schema (any version: ``check`` then says
    which one it expects)."""
    import tomllib

    from solver.sweep.spec import SCHEMA

    try:
        schema = tomllib.loads(Path(path).read_text(encoding="utf-8")).get("schema")
    except (OSError, ValueError):
        return False
    return isinstance(schema, str) and schema.startswith(SCHEMA.split("/")[0] + "/")


def describe(spec: SweepSpec, n: int) -> str:
    from solver.sweep.store import value_text

    lines = [f"sweep {spec.name!r}: base scenario {spec.scenario_path.name}, "
             f"{n} variant(s), " + ("full grid" if spec.mode == "grid" else
                                    f"{spec.mode} sampling, seed {spec.seed}")]
    for p in spec.parameters:
        if p.values is not None:
            what = ", ".join(value_text(x) for x in p.values)
        elif p.distribution == "normal":
            what = f"normal, mean {p.mean:g}, std {p.std:g}"
        else:
            what = f"{p.distribution} {p.low:g} … {p.high:g}" + (
                f", mode {p.peak:g}" if p.peak is not None else "")
        also = [t.label() for t in p.targets]
        lines.append(f"  vary {p.column}: {what}")
        lines.append(f"       sets {', '.join(also)}")
    return "\n".join(lines)


def check_sweep(path: Path) -> int:
    """Validate the sweep file and every variant's scenario; print a summary."""
    from solver.scenario import scenario_from_dict
    from solver.sweep.spec import load_sweep
    from solver.validation import resolve_mesh_defaults, validate_geometry

    spec = load_sweep(path)
    scenarios = spec.check()
    base = resolve_mesh_defaults(scenario_from_dict(copy.deepcopy(spec.base),
                                                    spec.scenario_path))
    warnings = [*getattr(base, "warnings", ()), *validate_geometry(base)]
    print(describe(spec, len(scenarios)))
    for w in warnings:
        print(f"warning: {w}")
    print("\nOK: sweep is valid.")
    return 0


class Progress:
    """Variants done of total: tqdm bar on a terminal, else a line per 10 %."""

    def __init__(self, quiet: bool = False, stream=None):
        self.stream = stream or sys.stderr
        self.quiet = quiet
        self.bar = None
        self.t0 = time.perf_counter()
        self.start = None
        self.next_tenth = 1

    def __call__(self, done: int, total: int) -> None:
        if self.quiet or total == 0:
            return
        if self.start is None:
            self.start = done
            self.next_tenth = 10 * done // total + 1
            if self.stream.isatty():
                from tqdm import tqdm

                self.bar = tqdm(total=total, initial=done, unit="variant", file=self.stream,
                                desc="sweep", dynamic_ncols=True)
            return
        if self.bar is not None:
            self.bar.update(done - self.bar.n)
            return
        tenth = min(10 * done // total, 10)
        if tenth >= self.next_tenth:
            elapsed = time.perf_counter() - self.t0
            rate = (done - self.start) / elapsed if elapsed > 0 else 0.0
            eta = (total - done) / rate if rate > 0 else math.nan
            print(f"sweep: {10 * tenth:3d} % ({done}/{total} variants), elapsed "
                  f"{_clock(elapsed)}, ETA {_clock(eta)}", file=self.stream, flush=True)
            self.next_tenth = tenth + 1

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _clock(s: float) -> str:
    if not math.isfinite(s):
        return "--:--"
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else \
        f"{s // 60:02d}:{s % 60:02d}"


def sweep_command(args) -> int:
    from solver.sweep.executor import make_executor
    from solver.sweep.run import run_sweep
    from solver.sweep.spec import load_sweep
    from solver.sweep.store import check_out_folder

    spec = load_sweep(args.sweep)
    check_out_folder(args.out)
    progress = Progress(args.quiet)
    t0 = time.perf_counter()

    def log(msg: str) -> None:
        if not args.quiet:
            print(msg, file=sys.stderr, flush=True)

    try:
        with make_executor(args.workers, args.dask) as ex:
            log(f"{spec.name}: {type(ex).__name__} with {ex.workers} worker(s)")
            res = run_sweep(spec, args.out, ex, progress=progress, plots=not args.no_plots,
                            log=log)
    finally:
        progress.close()
    print(f"{spec.name}: {len(res.variants)} variants ({res.resumed} resumed, "
          f"{len(res.failed)} failed) in {time.perf_counter() - t0:.1f} s")
    print(worst_table(res))
    for line in res.selection.lines if res.selection is not None else []:
        print(line)
    print(f"results in {args.out}")
    return 0


def worst_table(res) -> str:
    head = f"{'cable':<14} {'gripper':<7} {'pair':<6} {'worst [N]':>10} {'variant':>8}"
    lines = [head, "-" * len(head)]
    for w in res.worst():
        force = "n/a" if w.invalid else f"{w.force:10.2f}"
        note = f"  (no valid value in variant(s) {', '.join(map(str, w.invalid[:5]))}" \
               f"{', …' if len(w.invalid) > 5 else ''})" if w.invalid else ""
        lines.append(f"{w.cable:<14} {w.gripper:<7} {w.surface_pair:<6} {force:>10} "
                     f"{w.variant if w.variant else '-':>8}{note}")
    return "\n".join(lines)
