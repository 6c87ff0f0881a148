"""``python -m solver optimize``: grasp-force-minimal trajectories of a scenario's cables.

`optimize` searches (`solver.optimize.search`), writes the optimised scenario text,
reads it back and solves both the original and the re-read scenario with the scenario's
contact method — the latter with `solver.study.run_study` in this process, the very code
path of a plain ``run`` of ``optimized.toml``, so every number reported is one that run
reproduces. `write_optimize_outputs` writes ``optimized.toml``, ``optimization.csv``,
the usual ``run`` outputs of the optimised scenario and the "Before / after" sheet.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import os
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solver.errors import InputError, SolveError
from solver.optimize import space
from solver.optimize.search import CableSearch, OptimizeOptions, cable_plan, search
from solver.scenario import Scenario, atomic_write, dumps_scenario, scenario_from_dict
from solver.study import Prepared, StudyResult, plan_cable, prepare, run_study, solve_cable
from solver.sweep.executor import make_executor

OPTIMIZED = "optimized.toml"
HISTORY = "optimization.csv"


@dataclass
class PairRow:
    cable: str
    gripper: str
    surface_pair: str
    before: float  # peak over WPs 1…N, N
    after: float
    at_n: float  # WP N after
    floor: float  # N+1* after
    status: str

    @property
    def multiple(self) -> float:
        return self.after / self.floor if self.floor > 0 else math.nan


@dataclass
class OptimizeResult:
    options: OptimizeOptions
    original: Scenario
    optimized: Scenario  # read back from `text`
    text: str  # optimized.toml
    searches: dict[str, CableSearch]
    before: StudyResult
    after: StudyResult
    wall_s: float

    @property
    def evaluations(self) -> int:
        return sum(len(s.history) for s in self.searches.values())

    def kind(self, cable: str) -> str:
        for c in self.optimized.cables:
            if c.name == cable:
                return c.trajectory.kind if c.trajectory_kind == "automatic" else c.trajectory_kind
        return "?"

    def parameters(self) -> dict[str, list[tuple[str, object]]]:
        out = {}
        for c in self.optimized.cables:
            if c.name not in self.searches:
                continue
            t = c.trajectory
            rows: list[tuple[str, object]] = [("transfer_time_scale", t.transfer_time_scale)]
            if t.kind == "relaxed":
                rows.append(("relax_exponent", t.relax_exponent))
            for g in ("a", "b"):
                e = t.end(g)
                rows += [(f"end_{g}.via_height [mm]", 1e3 * e.via_height),
                         (f"end_{g}.via_lateral [mm]", 1e3 * e.via_lateral),
                         (f"end_{g}.rotation_start", e.rotation_start),
                         (f"end_{g}.rotation_end", e.rotation_end)]
            rows.append(("delays", len(c.delays)))
            out[c.name] = rows
        return out

    def pair_rows(self) -> list[PairRow]:
        rows = []
        for cb, ca in zip(self.before.cables, self.after.cables, strict=True):
            for g, gr in ca.grippers.items():
                for pf in gr.pairs:
                    n = ca.n_waypoints
                    before = cb.grippers[g].pair(pf.surface_pair).forces[:n]
                    bad = sorted({s for s in pf.status[:n + 1] if s != "ok"})
                    rows.append(PairRow(ca.name, g, pf.surface_pair, float(np.max(before)),
                                        float(np.max(pf.forces[:n])), float(pf.forces[n - 1]),
                                        float(pf.forces[n]), "; ".join(bad) or "ok"))
        return rows


def _solve(item: tuple[Prepared, str]):
    prep, name = item
    return solve_cable(prep, name)


def optimize(sc: Scenario, out: Path, opts: OptimizeOptions | None = None,
             workers: int | None = None, dask: str | None = None, progress=None,
             cancel=None) -> OptimizeResult:
    """Search every automatic cable of ``sc``; solve before and after (see module doc).

    ``out``: the folder optimized.toml will be written to (its paths are relative to it).
    ``progress(fraction, message)``; ``cancel()`` → True stops with Cancelled.
    """
    opts = opts or OptimizeOptions()
    opts.check()
    t0 = time.perf_counter()
    # a cable with a free end B has no relative plug motion to shape: it is left alone
    cables = [c for c in sc.cables if c.trajectory_kind == "automatic" and not c.free_end_b]
    if not cables:
        raise InputError("no cable with an automatic trajectory of both ends (end_a + end_b, "
                         "end B not free) to optimise", file=sc.path, field="cables")
    prep = prepare(sc, cancel=cancel)
    limits = {c.name: opts.max_duration * cable_plan(prep, c).trajectory.duration
              for c in cables}

    def sub(lo: float, hi: float):
        return None if progress is None else (lambda f, m: progress(lo + (hi - lo) * f, m))

    with make_executor(workers, dask) as ex:
        searches = search(prep, cables, opts, ex, limits, sub(0.0, 0.9), cancel)
        new = []
        for c in sc.cables:
            s = searches.get(c.name)
            if s is None or not s.best.feasible or s.best.stage == "original":
                new.append(c)
            else:
                new.append(dataclasses.replace(c, trajectory=s.best.plan, delays=()))
        target = (out / OPTIMIZED).resolve()
        text = dumps_scenario(dataclasses.replace(sc, cables=tuple(new)), target.parent)
        opt = scenario_from_dict(tomllib.loads(text), target)
        for c in cables:  # the study must follow the plan read back from the file
            mine = cable_plan(prep, next(x for x in opt.cables if x.name == c.name))
            theirs = plan_cable(opt, next(x for x in opt.cables if x.name == c.name))
            if not all(p.is_close(q, 1e-12) for p, q in zip(mine.poses_ec["a"],
                                                            theirs.poses_ec["a"], strict=True)):
                raise SolveError("the study does not follow [cables.trajectory] of "
                                 f"{OPTIMIZED}", cable=c.name)
        if progress:
            progress(0.9, "solving before and after with the scenario's contact method")
        res = [None] * len(sc.cables)
        for i, r in ex.map(_solve, [(prep, c.name) for c in sc.cables], cancel=cancel):
            res[i] = r
    before = StudyResult(sc, prep.method, res, prep.pair_models, dict(prep.timings))
    # after: exactly what `python -m solver run optimized.toml` computes, in this process
    after = run_study(opt, cancel=cancel)
    if progress:
        progress(1.0, "done")
    return OptimizeResult(opts, sc, opt, text, searches, before, after,
                          time.perf_counter() - t0)


# ------------------------------------------------------------------------------ outputs
def history_csv(result: OptimizeResult) -> str:
    """optimization.csv: one row per candidate evaluation (parameters SI, objective of the
    search's contact route; infeasible rows carry the penalty and the reason)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["cable", "iteration", "stage", "kind", *space.NAMES, "duration_s",
                "objective", "feasible", "reason"])
    for name, s in result.searches.items():
        for ev in s.history:
            vals = space.values(ev.x) if ev.x is not None else {}
            w.writerow([name, ev.index, ev.stage, ev.kind,
                        *(repr(vals[k]) if k in vals else "" for k in space.NAMES),
                        repr(ev.duration_s), repr(ev.objective),
                        "yes" if ev.feasible else "no", ev.reason])
    return buf.getvalue()


def write_optimize_outputs(result: OptimizeResult, out: Path) -> list[Path]:
    """Write every output into ``out`` (each file atomically)."""
    from openpyxl import load_workbook

    from solver.optimize.report import add_before_after_sheet
    from solver.runner import write_outputs

    written = write_outputs(result.after, out)
    report = out / "report.xlsx"
    wb = load_workbook(report)
    add_before_after_sheet(wb, result)
    fd, tmp = tempfile.mkstemp(prefix=".report.", suffix=".xlsx", dir=out)
    os.close(fd)
    try:
        wb.save(tmp)
        os.replace(tmp, report)
    finally:
        Path(tmp).unlink(missing_ok=True)
    atomic_write(out / OPTIMIZED, result.text.encode("utf-8"))
    atomic_write(out / HISTORY, history_csv(result).encode("utf-8"))
    return sorted(set(written) | {out / OPTIMIZED, out / HISTORY})


def summary_lines(result: OptimizeResult) -> list[str]:
    """What the CLI prints: per cable the peak before and after, then per pair."""
    lines = []
    rows = result.pair_rows()
    for cab in result.after.cables:
        mine = [r for r in rows if r.cable == cab.name]
        if not mine:
            continue
        s = result.searches.get(cab.name)
        b = max(r.before for r in mine)
        a = max(r.after for r in mine)
        lines.append(f"{cab.name}: peak over WPs 1…{cab.n_waypoints} before {b:.2f} N, after "
                     f"{a:.2f} N ({result.kind(cab.name)}"
                     + (f", {len(s.history)} evaluations)" if s else ")"))
        lines.append(f"  {'gripper':<7} {'pair':<6} {'before [N]':>11} {'after [N]':>10} "
                     f"{'WP N [N]':>9} {'N+1* [N]':>9} {'after/N+1*':>10}")
        for r in mine:
            lines.append(f"  {r.gripper:<7} {r.surface_pair:<6} {r.before:>11.2f} "
                         f"{r.after:>10.2f} {r.at_n:>9.2f} {r.floor:>9.2f} {r.multiple:>10.3f}"
                         + ("" if r.status == "ok" else f"  ({r.status})"))
    lines.append(f"{result.evaluations} candidate evaluations, {result.wall_s:.1f} s")
    return lines


def optimize_command(args) -> int:
    from solver.runner import check_not_open, check_output_folder
    from solver.scenario import load_scenario
    from solver.validation import validate_geometry

    given = {k: getattr(args, k) for k in ("objective", "max_duration", "evaluations",
                                           "samples", "seed")}
    opts = OptimizeOptions(**{k: v for k, v in given.items() if v is not None})
    opts.check()
    if args.workers is not None and args.workers < 1:
        raise InputError(f"must be ≥ 1, got {args.workers}", field="--workers")
    sc = load_scenario(args.scenario)
    validate_geometry(sc)
    out: Path = args.out
    check_output_folder(out)
    if not args.force:
        check_not_open(out)
    last = [0.0]

    def progress(frac: float, msg: str) -> None:
        now = time.perf_counter()
        if args.quiet or (now - last[0] < 0.5 and frac < 1.0):
            return
        last[0] = now
        print(f"[{100 * frac:5.1f} %] {msg}", file=sys.stderr, flush=True)

    result = optimize(sc, out, opts, args.workers, args.dask, progress)
    written = write_optimize_outputs(result, out)
    print("\n".join(summary_lines(result)))
    print(f"wrote {len(written)} files into {out}")
    return 0
