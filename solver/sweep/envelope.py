"""Envelopes over a sweep's variants (SPEC 8.2 ``envelope.csv``).

Per cable, gripper, surface pair and waypoint label: min / p5 / median / p95 / max of the
required force over the variants that were solved (failed variants are listed in the
report, not averaged in). Percentiles interpolate linearly (numpy's default); ``inf``
(cannot hold) counts as larger than every number. Where any solved variant has no valid
value at a waypoint (rod not converged, outside the model's validity) the statistics of
that waypoint are ``nan``: an envelope over the other variants could lie below the true
one, and a safety answer is never below its bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.sweep.task import VariantOutcome

ENVELOPE_HEADER = ["cable", "gripper", "surface_pair", "waypoint", "min_N", "p5_N", "median_N",
                   "p95_N", "max_N"]
QUANTILES = (0.0, 5.0, 50.0, 95.0, 100.0)


@dataclass(frozen=True)
class EnvelopeRow:
    cable: str
    gripper: str
    surface_pair: str
    waypoint: str
    stats: tuple[float, float, float, float, float]  # min, p5, median, p95, max (N)
    variants: int  # solved variants with this waypoint
    invalid: tuple[int, ...]  # variant numbers without a valid value here

    @property
    def complete(self) -> bool:
        return not self.invalid

    @property
    def max(self) -> float:
        return self.stats[4]


def _label_order(label: str) -> tuple[int, int]:
    return (int(label.rstrip("*")), label.endswith("*"))


def envelope(outcomes: list[VariantOutcome]) -> list[EnvelopeRow]:
    """The envelope rows in scenario order (cable, gripper, pair as first seen), waypoints
    ascending (N+1* after N)."""
    groups: dict[tuple[str, str, str], dict[str, list]] = {}
    for o in outcomes:
        if not o.ok:
            continue
        for c in o.curves:
            g = groups.setdefault((c.cable, c.gripper, c.surface_pair), {})
            for label, f, ok in zip(c.labels, c.forces, c.valid, strict=True):
                g.setdefault(label, []).append((o.number, f, ok))
    rows = []
    for (cable, gripper, pair), by_label in groups.items():
        for label in sorted(by_label, key=_label_order):
            entries = by_label[label]
            bad = tuple(n for n, f, ok in entries if not ok or math.isnan(f))
            stats = (math.nan,) * 5 if bad else quantiles([f for _, f, _ in entries])
            rows.append(EnvelopeRow(cable, gripper, pair, label, stats, len(entries), bad))
    return rows


def quantiles(values: list[float]) -> tuple[float, float, float, float, float]:
    """min, p5, median, p95, max with linear interpolation between order statistics
    (numpy's default); inf ranks above every number, and a quantile between a number
    and inf is inf."""
    a = np.sort(np.asarray(values, float))
    out = []
    for q in QUANTILES:
        pos = q / 100.0 * (len(a) - 1)
        lo = int(math.floor(pos))
        hi = min(lo + 1, len(a) - 1)
        t = pos - lo
        if t == 0.0 or a[lo] == a[hi]:
            out.append(float(a[lo]))
        elif math.isinf(a[hi]):
            out.append(math.inf)
        else:
            out.append(float(a[lo] + t * (a[hi] - a[lo])))
    return tuple(out)


def read_envelope(path) -> list[EnvelopeRow]:
    """Rows of an ``envelope.csv`` written by a sweep (e.g. for the desktop results view).
    ``variants`` and ``invalid`` are not in the file: 0 and, where the statistics are
    empty (nan), ``(0,)`` (= some variant had no valid value there)."""
    import csv

    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows or rows[0] != ENVELOPE_HEADER:
        from solver.errors import InputError

        raise InputError(f"not a sweep envelope (header must be {','.join(ENVELOPE_HEADER)})",
                         file=path)
    out = []
    for r in rows[1:]:
        stats = tuple(float(x) for x in r[4:9])
        out.append(EnvelopeRow(*r[:4], stats, 0, (0,) if any(map(math.isnan, stats)) else ()))
    return out
