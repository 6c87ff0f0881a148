"""Gripper selection over a sweep (SPEC 7 with SPEC 8): the worst case of all variants.

With a ``[selection]`` block in the base scenario every variant runs the selection
(:func:`solver.selection.select`) on its own results, and the sweep combines them per
(cable, gripper, surface pair, catalogue model): the required force F* is the largest
over the variants — the envelope's maximum over waypoints and variants — and so are the
design force and the jaw-guide loads; the permissible force is the smallest; a model
passes only if it passes in every variant. ``limiting`` names the variant: the first
one that fails, or the one with the smallest margin. The recommendation per (cable,
gripper) is, as in SPEC 7.4, the lightest model passing (ties: lower grip force, then
lower F*). A failed variant fails every model (its loads are unknown).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

GUIDE = ("Fz", "Mx", "My", "Mz")


def variant_candidates(res, chosen) -> list[dict]:
    """The selection of one variant as plain data (runs in the worker)."""
    from solver.selection import select

    sel = select(res, *chosen)
    return [dataclasses.asdict(c) for c in sel.candidates]


@dataclass
class SweepSelection:
    """What ``selection.csv`` (SPEC 7.5) and the report need: candidates (as
    :class:`solver.selection.Candidate`) and one recommendation line per end."""

    candidates: list = field(default_factory=list)
    lines: list[str] = field(default_factory=list)


def _worst_margin(c: dict) -> float:
    vals = [v for v in c["margins"].values() if v is not None and not math.isnan(v)]
    return min(vals) if vals else -math.inf


def combine(outcomes: dict) -> SweepSelection | None:
    """Combine the variants' candidates; None when no variant ran a selection."""
    from solver.selection import Candidate

    per: dict[tuple, list[tuple[int, dict]]] = {}
    for n in sorted(outcomes):
        for c in outcomes[n].candidates:
            key = (c["cable"], c["gripper"], c["surface_pair"], c["vendor"], c["model"])
            per.setdefault(key, []).append((n, c))
    if not per:
        return None
    failed = [n for n, o in sorted(outcomes.items()) if not o.ok]
    cands = []
    for rows in per.values():
        first = rows[0][1]
        req = max(c["required_force"] for _, c in rows)
        fails = [(n, c) for n, c in rows if not c["passes"]]
        passes = not fails and not failed
        if failed:
            limiting = f"variant {failed[0]} failed: no loads"
        elif fails:
            limiting = f"variant {fails[0][0]}: {fails[0][1]['limiting']}"
        else:
            n_min, c_min = min(rows, key=lambda r: _worst_margin(r[1]))
            limiting = f"variant {n_min}: {c_min['limiting']}"
        guide = {k: max(c["guide_max"][k] for _, c in rows) for k in GUIDE}
        margins = {k: min(c["margins"][k] for _, c in rows) for k in first["margins"]}
        cands.append(Candidate(
            first["cable"], first["gripper"], first["surface_pair"], first["vendor"],
            first["model"], first["part_number"], first["mass"], req,
            max(c["design_force"] for _, c in rows), first["grip_force"],
            min(c["permissible_force"] for _, c in rows), guide, passes, limiting, margins))
    lines = _recommend(cands)
    return SweepSelection(cands, lines)


def _recommend(cands: list) -> list[str]:
    ends: list[tuple[str, str]] = []
    for c in cands:
        if (c.cable, c.gripper) not in ends:
            ends.append((c.cable, c.gripper))
    lines = []
    for cable, g in ends:
        ok = [c for c in cands if (c.cable, c.gripper) == (cable, g) and c.passes]
        if not ok:
            lines.append(f"No catalogue model passes in every variant for cable {cable}, "
                         f"gripper {g}")
            continue
        best = min(ok, key=lambda c: (c.mass, c.grip_force, c.required_force))
        best.recommended = True
        part = f" ({best.part_number})" if best.part_number else ""
        lines.append(f"Buy {best.vendor} {best.model}{part} for cable {cable}, gripper {g}, "
                     f"surface pair {best.surface_pair}: worst case over the variants "
                     f"{best.required_force:.1f} N per jaw (design {best.design_force:.1f} N), "
                     f"has {best.grip_force:.1f} N; {best.limiting}")
    return lines
