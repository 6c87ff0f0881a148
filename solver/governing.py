"""Governing load cases: the numbers every output (stdout, Excel, GUI) summarises."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.study import StudyResult


@dataclass(frozen=True)
class PairSummary:
    cable: str
    gripper: str
    surface_pair: str
    max_force: float  # N, over waypoints 1..N and N+1* (inf = cannot hold somewhere;
    #                   nan = some waypoint has no value, see ``unavailable``)
    at: str  # waypoint label of the maximum ("" when no value)
    mating_only: float  # N
    unavailable: int  # waypoints without a value (rod did not converge)
    recommended: bool  # lowest maximum among this gripper's pairs
    #: "ok", or why the governing waypoint's value is outside the model's validity
    #: (e.g. "WP 12: overstretched"): the maximum and a recommendation resting on it say so
    status: str = "ok"
    #: labels of every waypoint (1..N, N+1*) of this pair whose status is not "ok"
    invalid: tuple[str, ...] = ()

    @property
    def valid(self) -> bool:
        return self.status == "ok"


def pair_summaries(res: StudyResult) -> list[PairSummary]:
    out: list[PairSummary] = []
    for cab in res.cables:
        labels = cab.labels()
        for g, gr in cab.grippers.items():
            rows = []
            for pf in gr.pairs:
                f = np.asarray(pf.forces, float)
                ok = ~np.isnan(f)
                bad = int((~ok).sum())
                status = [_status(pf, cab, k) for k in range(len(f))]
                invalid = tuple(lab for lab, st in zip(labels, status, strict=True)
                                if st != "ok")
                if bad:
                    # a maximum over the waypoints that happen to have a value could hide
                    # the governing case: no number, never recommended
                    k = int(np.flatnonzero(~ok)[0])
                    rows.append((pf.surface_pair, float("nan"), "", pf.mating_only, bad,
                                 f"WP {labels[k]}: {status[k]}", invalid))
                else:
                    k = int(np.argmax(f))
                    st = "ok" if status[k] == "ok" else f"WP {labels[k]}: {status[k]}"
                    rows.append((pf.surface_pair, float(f[k]), labels[k], pf.mating_only, 0,
                                 st, invalid))
            finite = [r[1] for r in rows if np.isfinite(r[1])]
            best = min(finite) if finite else None
            for name, mx, at, mo, bad, st, invalid in rows:
                out.append(PairSummary(cab.name, g, name, mx, at, mo, bad,
                                       best is not None and mx == best, st, invalid))
    return out


def _status(pf, cab, k: int) -> str:
    """Status of a pair's evaluation k (0..N-1 waypoints, N = N+1*)."""
    if pf.status:
        return pf.status[k]
    return cab.status_of(cab.labels()[k])


def recommended(summaries: list[PairSummary], cable: str, gripper: str) -> str:
    for s in summaries:
        if s.cable == cable and s.gripper == gripper and s.recommended:
            return s.surface_pair
    return "-"


def recommendation_status(summaries: list[PairSummary], cable: str, gripper: str) -> str:
    """"ok", or why the recommended pair's governing value is outside the model's validity."""
    for s in summaries:
        if s.cable == cable and s.gripper == gripper and s.recommended:
            return s.status
    return "ok"
