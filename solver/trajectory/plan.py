"""`TrajectoryPlan`: the editable options of one cable's automatic trajectory.

The default plan is the paper's straight-line transfer (`solver.trajectory.straight`),
and a cable without a ``[cables.trajectory]`` table gets it, so the reference results
stay unchanged. Every option changes only the **transfer** phase; supply, removal,
pre-pose and mating poses and the removal and mating phases stay as they are.

Transfer progress ``s ∈ [0, 1]`` runs linearly in time over the transfer phase.

- ``kind``: "straight" — each plug on its own path (straight line plus its via bump);
  "relaxed" — the two plugs' relative pose follows the cable's force-free shape
  (`solver.trajectory.relaxed`), the pair's midpoint moves on the straight path.
- ``transfer_time_scale`` (≥ 1): the transfer lasts this many times the shortest
  duration at which no plug exceeds the nominal speeds of `MotionSettings`.
- ``relax_exponent`` (> 0, relaxed only): the deviation of the relative plug position
  from the force-free shape, zero at the transfer start for a stress-free supply and
  set by the pre-pose at the end, is blended in as ``s ** relax_exponent``: a larger
  exponent keeps the cable relaxed for longer and pushes it into the pre-pose state late.
- per end (`EndPlan`): ``via_height`` / ``via_lateral`` (m) — a via offset reached at
  mid-transfer as the bump ``4 s (1 − s) · (via_height · z_world + via_lateral · y_lat)``
  (a quadratic Bézier through the via point), y_lat the horizontal direction
  perpendicular to the cable's midpoint transfer direction (z_world × that direction,
  normalised; world x when the transfer is vertical); ``rotation_start`` /
  ``rotation_end`` (fractions of the transfer, 0 ≤ start < end ≤ 1) — the plug turns
  at a constant rate between them and holds its orientation outside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from solver.errors import InputError

KINDS: tuple[str, str] = ("straight", "relaxed")
"""Trajectory kinds, the default first."""


@dataclass(frozen=True)
class EndPlan:
    """Transfer options of one plug (SI: m, fractions of the transfer)."""

    via_height: float = 0.0
    via_lateral: float = 0.0
    rotation_start: float = 0.0
    rotation_end: float = 1.0

    @property
    def is_default(self) -> bool:
        return self == EndPlan()


@dataclass(frozen=True)
class TrajectoryPlan:
    """Options of one cable's automatic trajectory; see the module docstring."""

    kind: str = "straight"
    transfer_time_scale: float = 1.0
    relax_exponent: float = 3.0
    end_a: EndPlan = field(default_factory=EndPlan)
    end_b: EndPlan = field(default_factory=EndPlan)

    @property
    def is_default(self) -> bool:
        """True for the paper's straight line (the generator then runs the paper's code)."""
        return (self.kind == "straight" and self.transfer_time_scale == 1.0
                and self.end_a.is_default and self.end_b.is_default)

    def end(self, gripper: str) -> EndPlan:
        return self.end_a if gripper == "a" else self.end_b

    def check(self) -> None:
        """Raise InputError naming the field (``kind``, ``end_a.rotation_end``, …)."""
        if self.kind not in KINDS:
            raise InputError(f"must be one of {', '.join(KINDS)}, got {self.kind!r}",
                             field="kind")
        _finite(self.transfer_time_scale, "transfer_time_scale", low=1.0)
        _finite(self.relax_exponent, "relax_exponent", low=0.0, strict=True)
        for g in ("a", "b"):
            e = self.end(g)
            p = f"end_{g}"
            _finite(e.via_height, f"{p}.via_height")
            _finite(e.via_lateral, f"{p}.via_lateral")
            _finite(e.rotation_start, f"{p}.rotation_start", low=0.0, high=1.0)
            _finite(e.rotation_end, f"{p}.rotation_end", low=0.0, high=1.0)
            if not e.rotation_start < e.rotation_end:
                raise InputError(f"rotation_end ({e.rotation_end:g}) must be after "
                                 f"rotation_start ({e.rotation_start:g})",
                                 field=f"{p}.rotation_end")


def _finite(v: object, name: str, low: float | None = None, high: float | None = None,
            strict: bool = False) -> None:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(f"must be a finite number, got {v!r}", field=name)
    if low is not None and (v <= low if strict else v < low):
        raise InputError(f"must be {'>' if strict else '≥'} {low:g}, got {v:g}", field=name)
    if high is not None and v > high:
        raise InputError(f"must be ≤ {high:g}, got {v:g}", field=name)
