"""The search space of the trajectory optimiser: a point x ∈ [0, 1]^d ↔ a `TrajectoryPlan`.

Parameters (one cable; SI; ranges in `PARAMETERS`):

- relax_exponent (0.5 … 12, log scale): relaxed kind, when the pre-pose state is blended in;
- transfer_time_scale (1 … 1.15): transfer duration over its shortest within nominal speeds;
- rotation_start_a/b (0 … 0.25), rotation_end_a/b (0.75 … 1): when plug a/b turns, as
  fractions of the transfer (per-gripper timing of the rotation);
- via_height (0 … 60 mm), via_lateral (−40 … 40 mm): via offset at mid-transfer.

Both plugs get the same via offset: in the relaxed kind a common offset moves the pair
without changing the cable's shape. The kind itself is not a coordinate; the optimiser
samples both kinds and refines within the better one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.trajectory import EndPlan, TrajectoryPlan


@dataclass(frozen=True)
class Parameter:
    name: str
    low: float
    high: float
    log: bool = False
    unit: str = ""

    def value(self, u: float) -> float:
        """The parameter at the unit coordinate u ∈ [0, 1] (clipped)."""
        u = min(max(float(u), 0.0), 1.0)
        if self.log:
            return math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        return self.low + u * (self.high - self.low)

    def coordinate(self, v: float) -> float:
        """The unit coordinate of the value v (clipped into the range)."""
        if self.log:
            u = (math.log(v) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        else:
            u = (v - self.low) / (self.high - self.low)
        return min(max(u, 0.0), 1.0)


PARAMETERS: tuple[Parameter, ...] = (
    Parameter("relax_exponent", 0.5, 12.0, log=True),
    Parameter("transfer_time_scale", 1.0, 1.15),
    Parameter("rotation_start_a", 0.0, 0.25),
    Parameter("rotation_end_a", 0.75, 1.0),
    Parameter("rotation_start_b", 0.0, 0.25),
    Parameter("rotation_end_b", 0.75, 1.0),
    Parameter("via_height", 0.0, 0.06, unit="m"),
    Parameter("via_lateral", -0.04, 0.04, unit="m"),
)
NAMES = tuple(p.name for p in PARAMETERS)
DIM = len(PARAMETERS)


def plan_from_point(x: np.ndarray, kind: str) -> TrajectoryPlan:
    """The plan at the unit point x (d,) for the given kind."""
    v = {p.name: p.value(u) for p, u in zip(PARAMETERS, np.asarray(x, float), strict=True)}

    def end(g: str) -> EndPlan:
        return EndPlan(v["via_height"], v["via_lateral"], v[f"rotation_start_{g}"],
                       v[f"rotation_end_{g}"])

    return TrajectoryPlan(kind, v["transfer_time_scale"], v["relax_exponent"], end("a"),
                          end("b"))


def point_from_plan(plan: TrajectoryPlan) -> np.ndarray:
    """The unit point of a plan (values outside the ranges are clipped; the via offset of
    end A stands for both)."""
    v = {"relax_exponent": plan.relax_exponent,
         "transfer_time_scale": plan.transfer_time_scale,
         "via_height": plan.end_a.via_height, "via_lateral": plan.end_a.via_lateral}
    for g in ("a", "b"):
        e = plan.end(g)
        v[f"rotation_start_{g}"] = e.rotation_start
        v[f"rotation_end_{g}"] = e.rotation_end
    return np.array([p.coordinate(v[p.name]) for p in PARAMETERS])


def values(x: np.ndarray) -> dict[str, float]:
    """Parameter values (SI) at the unit point x, by name."""
    return {p.name: p.value(u) for p, u in zip(PARAMETERS, np.asarray(x, float), strict=True)}
