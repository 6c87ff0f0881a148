"""What a worker solves: one variant, from plain data (no files needed).

The parent process turns each variant into a :class:`VariantTask` — the variant's
:class:`~solver.study.Prepared` (its scenario, trajectories, clamp poses and contact
models; variants with the same contact inputs share the models the parent built once,
through the study's model cache) — and :func:`solve_variant` returns a small
:class:`VariantOutcome`: the variant's ``grasp_forces.csv`` text, the governing force of
each (cable, gripper, surface pair) and the force curves the envelope needs.
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass, field

from solver.errors import Cancelled
from solver.study import Prepared, StudyResult, solve_cable


@dataclass
class VariantTask:
    number: int
    prepared: Prepared | None  # None when the variant could not be prepared (``error``)
    error: str | None = None
    selection: tuple | None = None  # (SelectionSettings, Catalogue) of a [selection] block


@dataclass(frozen=True)
class PairCurve:
    """Required force of one pair over the evaluations 1…N and N+1* (N+1 values, N;
    inf = cannot hold, nan = no value) and whether each is valid (status "ok")."""

    cable: str
    gripper: str
    surface_pair: str
    labels: tuple[str, ...]
    forces: tuple[float, ...]
    valid: tuple[bool, ...]


@dataclass(frozen=True)
class GoverningRow:
    """One sweep.csv row without the variant's values: the governing (largest) force
    over 1…N and N+1*, its waypoint, and ``ok`` or ``failed: reason``."""

    cable: str
    gripper: str
    surface_pair: str
    force: float | None  # N; None when there is no number
    waypoint: str
    status: str


@dataclass
class VariantOutcome:
    number: int
    error: str | None  # None: solved; else why the variant failed
    rows: list[GoverningRow] = field(default_factory=list)
    curves: list[PairCurve] = field(default_factory=list)
    grasp_forces_csv: str = ""
    seconds: float = 0.0
    candidates: list[dict] = field(default_factory=list)  # the variant's selection rows

    @property
    def ok(self) -> bool:
        return self.error is None


def solve_variant(task: VariantTask) -> VariantOutcome:
    """Solve every cable of the variant; any failure becomes the outcome's ``error``."""
    t0 = time.perf_counter()
    if task.error is not None:
        return VariantOutcome(task.number, task.error)
    try:
        prepared = task.prepared
        sc = prepared.scenario
        # the sweep writes the default method's forces only: skip the 6DLS companion route
        cables = [solve_cable(prepared, c.name, six_dls=False) for c in sc.cables]
        res = StudyResult(sc, prepared.method, cables, prepared.pair_models,
                          {"total_s": time.perf_counter() - t0})
        out = outcome_of(task.number, res)
        if task.selection is not None:
            from solver.sweep.selection import variant_candidates

            out.candidates = variant_candidates(res, task.selection)
    except Cancelled:
        raise
    except Exception as exc:  # recorded with its reason; the sweep goes on
        out = VariantOutcome(task.number, failure_reason(exc))
    out.seconds = time.perf_counter() - t0
    return out


def failure_reason(exc: BaseException) -> str:
    """One line: the error's own message (CableGraspError) or its type and last frame."""
    from solver.errors import CableGraspError

    if isinstance(exc, CableGraspError):
        return " ".join(str(exc).split())
    where = traceback.extract_tb(exc.__traceback__)
    at = f" at {where[-1].filename.rsplit('/', 1)[-1]}:{where[-1].lineno}" if where else ""
    return " ".join(f"internal error {type(exc).__name__}: {exc}{at}".split())


def outcome_of(number: int, res: StudyResult) -> VariantOutcome:
    """The outcome of a solved variant (also used to compare a sweep with plain runs)."""
    from solver.governing import pair_summaries
    from solver.results_io import csv_text

    rows = []
    for s in pair_summaries(res):
        force = None if math.isnan(s.max_force) else float(s.max_force)
        status = "ok" if s.status == "ok" else f"failed: {s.status}"
        rows.append(GoverningRow(s.cable, s.gripper, s.surface_pair, force, s.at, status))
    for cab in res.cables:
        for g, gr in cab.grippers.items():
            if not gr.pairs:  # no plug or no surface pair: nothing to grasp (as in SPEC 5)
                rows.append(GoverningRow(cab.name, g, "-", None, "", "ok"))
    curves = []
    for cab in res.cables:
        labels = tuple(cab.labels())
        for g, gr in cab.grippers.items():
            for pf in gr.pairs:
                st = list(pf.status) if pf.status else [cab.status_of(x) for x in labels]
                f = tuple(float(x) for x in pf.forces)
                valid = tuple(st[k] == "ok" and not math.isnan(f[k]) for k in range(len(f)))
                curves.append(PairCurve(cab.name, g, pf.surface_pair, labels, f, valid))
    return VariantOutcome(number, None, _ordered(rows, res), curves, csv_text(res))


def failed_rows(sc, reason: str) -> list[GoverningRow]:
    """The rows of a failed variant: every (cable, gripper, surface pair), no number."""
    rows = []
    for cab in sc.cables:
        for g in cab.grippers:
            plug = sc.plug(cab.plug_a if g == "a" else cab.plug_b)
            pairs = [sp.name for sp in plug.surface_pairs] if plug is not None else []
            for name in pairs or ["-"]:
                rows.append(GoverningRow(cab.name, g, name, None, "", f"failed: {reason}"))
    return rows


def _ordered(rows: list[GoverningRow], res: StudyResult) -> list[GoverningRow]:
    """Rows in scenario order: cable, gripper a before b, pairs as in the plug."""
    order = {c.name: i for i, c in enumerate(res.cables)}
    return sorted(rows, key=lambda r: (order[r.cable], r.gripper))
