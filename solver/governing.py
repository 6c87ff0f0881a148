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
                if bad:
                    # a maximum over the waypoints that happen to have a value could hide
                    # the governing case: no number, never recommended
                    rows.append((pf.surface_pair, float("nan"), "", pf.mating_only, bad))
                else:
                    k = int(np.argmax(f))
                    rows.append((pf.surface_pair, float(f[k]), labels[k], pf.mating_only, 0))
            finite = [r[1] for r in rows if np.isfinite(r[1])]
            best = min(finite) if finite else None
            for name, mx, at, mo, bad in rows:
                out.append(PairSummary(cab.name, g, name, mx, at, mo, bad,
                                       best is not None and mx == best))
    return out


def recommended(summaries: list[PairSummary], cable: str, gripper: str) -> str:
    for s in summaries:
        if s.cable == cable and s.gripper == gripper and s.recommended:
            return s.surface_pair
    return "-"
