"""A whole sweep: variants → tasks → executor → variant folders → envelope, sensitivity,
plots and report (SPEC 8.2).

The parent process parses every variant (so a bad value fails before any solving),
prepares each variant's :class:`~solver.study.Prepared` lazily while the workers solve
the previous ones — contact models come from the study's cache, so each distinct
(geometry, friction, pressure, sampling) is built once — and writes each finished
variant atomically (:mod:`solver.sweep.store`). Re-running into the same folder skips
the variants already there.
"""

from __future__ import annotations

import csv
import io
import math
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from solver.scenario import Scenario, atomic_write, dumps_scenario
from solver.sweep.envelope import ENVELOPE_HEADER, EnvelopeRow, envelope
from solver.sweep.sensitivity import SENSITIVITY_HEADER, SensitivityRow, sensitivity
from solver.sweep.spec import SweepSpec, Variant
from solver.sweep.store import SweepStore, outcome_from_json, sweep_rows
from solver.sweep.task import (
    VariantOutcome,
    VariantTask,
    failed_rows,
    failure_reason,
    solve_variant,
)

ProgressFn = Callable[[int, int], None]  # (variants done incl. resumed ones, total)


@dataclass(frozen=True)
class Worst:
    """The largest governing force of a (cable, gripper, pair) over all variants."""

    cable: str
    gripper: str
    surface_pair: str
    force: float  # N (inf: cannot hold in some variant; nan: no valid value anywhere)
    variant: int | None  # which variant produced it
    invalid: tuple[int, ...]  # variants without a valid governing value for this pair


@dataclass
class SweepResult:
    spec: SweepSpec
    out: Path
    variants: list[Variant]
    outcomes: dict[int, VariantOutcome]
    envelope: list[EnvelopeRow] = field(default_factory=list)
    sensitivity: list[SensitivityRow] = field(default_factory=list)
    selection: object = None  # solver.sweep.selection.SweepSelection with [selection]
    resumed: int = 0  # variants found complete in the folder
    seconds: float = 0.0
    executor: str = ""

    @property
    def failed(self) -> list[VariantOutcome]:
        return [o for n, o in sorted(self.outcomes.items()) if not o.ok]

    def variant(self, number: int) -> Variant:
        return self.variants[number - 1]

    def worst(self) -> list[Worst]:
        """Per (cable, gripper, pair) in scenario order: the worst case over variants."""
        best: dict[tuple, list] = {}
        for n in sorted(self.outcomes):
            for r in self.outcomes[n].rows:
                if r.surface_pair == "-":
                    continue
                k = (r.cable, r.gripper, r.surface_pair)
                entry = best.setdefault(k, [math.nan, None, []])
                if r.status != "ok" or r.force is None or math.isnan(r.force):
                    entry[2].append(n)
                elif math.isnan(entry[0]) or r.force > entry[0]:
                    entry[0], entry[1] = r.force, n
        return [Worst(*k, f, v, tuple(bad)) for k, (f, v, bad) in best.items()]


def run_sweep(spec: SweepSpec, out: Path, executor, *, progress: ProgressFn | None = None,
              cancel: Callable[[], bool] | None = None, plots: bool = True,
              log: Callable[[str], None] | None = None) -> SweepResult:
    """Solve the variants not yet in ``out`` and write every output file.

    Raises InputError before any solving if a variant is not a valid scenario or ``out``
    holds another sweep; :class:`~solver.errors.Cancelled` if ``cancel()`` says so
    (finished variants stay on disk and a re-run resumes).
    """
    t0 = time.perf_counter()
    variants = spec.variants()
    scenarios = spec.check()
    store = SweepStore(out, spec, len(variants))
    store.open()
    done = store.completed()
    store.check_fingerprints(done, variants)
    store.rewrite_csv(done)
    todo = [v for v in variants if v.number not in done]
    resumed = len(done)
    if log and resumed:
        log(f"resuming: {resumed} of {len(variants)} variants already in {out}")
    if progress:
        progress(resumed, len(variants))

    selections: dict[str, tuple | None] = {}

    def tasks():
        for v in todo:
            sc = scenarios[v.number - 1]
            key = repr(getattr(sc, "selection", None))
            if key not in selections:  # a bad catalogue fails here, before solving
                selections[key] = _selection_inputs(sc)
            yield make_task(v, sc, selections[key])

    def on_result(k: int, _total: int) -> None:
        if progress:
            progress(resumed + k, len(variants))

    try:
        for i, outcome in executor.map(solve_variant, tasks(), on_result, cancel,
                                       total=len(todo)):
            v = todo[i]
            sc = scenarios[v.number - 1]
            if not outcome.ok:
                outcome.rows = failed_rows(sc, outcome.error)
                if log:
                    log(f"variant {v.number} failed: {outcome.error}")
            store.write_variant(v, outcome, _scenario_text(sc, store.folder(v.number)))
            store.append_csv(sweep_rows(spec, v.values, outcome))
    finally:
        store.close()
    result = collect(spec, out, variants, store)
    result.resumed = resumed
    result.executor = type(executor).__name__
    write_outputs(result, plots=plots)
    result.seconds = time.perf_counter() - t0
    return result


def _selection_inputs(sc: Scenario) -> tuple | None:
    """(settings, catalogue) of the scenario's [selection], or None without one."""
    if getattr(sc, "selection", None) is None:
        return None
    from solver.selection.select import prepare_selection

    return prepare_selection(sc)


def make_task(v: Variant, sc: Scenario, selection: tuple | None = None) -> VariantTask:
    """The variant's task: its prepared study (contact models from the study's cache:
    built once per distinct geometry, friction, pressure and sampling). A variant that
    cannot be prepared becomes a task without a study (recorded as failed)."""
    from solver.study import prepare
    from solver.validation import resolve_mesh_defaults

    try:
        sc = resolve_mesh_defaults(sc)  # here, where the mesh files are
        prepared = prepare(sc)
    except Exception as exc:
        return VariantTask(v.number, None, failure_reason(exc))
    return VariantTask(v.number, prepared, selection=selection)


def _scenario_text(sc: Scenario, folder: Path) -> str | None:
    """The variant's scenario as TOML, paths relative to its folder."""
    try:
        return dumps_scenario(sc, folder)
    except Exception:  # a convenience copy: the results do not depend on it
        return None


def collect(spec: SweepSpec, out: Path, variants: list[Variant],
            store: SweepStore) -> SweepResult:
    """Read every finished variant back from disk and compute envelope and sensitivity."""
    done = store.completed()
    store.rewrite_csv(done)
    outcomes = {n: outcome_from_json(d) for n, d in done.items()}
    res = SweepResult(spec, Path(out), variants, outcomes)
    if len(outcomes) == len(variants):
        res.envelope = envelope([outcomes[n] for n in sorted(outcomes)])
        res.sensitivity = sensitivity(spec, variants, outcomes)
        from solver.sweep.selection import combine

        res.selection = combine(outcomes)
    return res


def _csv(header: list[str], rows: list[list[str]]) -> bytes:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue().encode("utf-8")


def envelope_rows(rows: list[EnvelopeRow]) -> list[list[str]]:
    from solver.results_io import fmt

    return [[r.cable, r.gripper, r.surface_pair, r.waypoint, *map(fmt, r.stats)] for r in rows]


def sensitivity_rows(rows: list[SensitivityRow]) -> list[list[str]]:
    from solver.results_io import fmt

    return [[r.parameter, r.cable, r.gripper, r.surface_pair, fmt(r.effect), r.measure]
            for r in rows]


def write_outputs(res: SweepResult, *, plots: bool = True) -> list[Path]:
    """envelope.csv, sensitivity.csv, plots/ and report.xlsx (each replaced atomically).
    Nothing is written before every variant is in."""
    if len(res.outcomes) != len(res.variants):
        return []
    out = res.out
    written = [out / "envelope.csv", out / "sensitivity.csv"]
    atomic_write(written[0], _csv(ENVELOPE_HEADER, envelope_rows(res.envelope)))
    atomic_write(written[1], _csv(SENSITIVITY_HEADER, sensitivity_rows(res.sensitivity)))
    if res.selection is not None:  # SPEC 7.5 over the variants' worst case
        from solver.selection import selection_csv_text

        written.append(out / "selection.csv")
        atomic_write(written[-1], selection_csv_text(res.selection).encode("utf-8"))
    tmp = Path(tempfile.mkdtemp(prefix=".tmp-outputs-", dir=out))
    try:
        from solver.sweep.report import write_report

        write_report(res, tmp / "report.xlsx")
        if plots:
            from solver.sweep.plots import write_plots

            write_plots(res, tmp / "plots")
        for f in sorted(tmp.rglob("*")):
            if f.is_file():
                dest = out / f.relative_to(tmp)
                dest.parent.mkdir(parents=True, exist_ok=True)
                os.replace(f, dest)
                written.append(dest)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return written
