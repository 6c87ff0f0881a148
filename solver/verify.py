"""The built-in discretisation check (``settings.verify = true``, ``run --verify``).

Every cable's rod is solved a second time along the same clamp poses with
:data:`REFINEMENT` × the elements and :data:`REFINEMENT` × the sub-steps (the
continuation's largest clamp rotation and translation per sub-step divided by it, see
:class:`solver.rod.PathOptions`), and the wrench the cable exerts on each clamped end is
compared per waypoint:

    change = |w − w_fine|_L / max(|w_fine|_L, floor),   |w|_L = sqrt(|F|² + (|T| / L)²)

with F (N) and T (N·m, about the clamp point) the force and torque on the plug, L (m) the
cable length (so a torque counts as the force pair that would make it across the cable's
length) and ``floor`` = :data:`FLOOR_FRACTION` · max(EI1, EI2, GJ) / L² (N), a wrench far
below any the cable's bending can produce, so that a nearly unloaded end (a straight
cable without gravity) does not divide round-off by zero. The norm is the same in every
frame. A waypoint whose change exceeds :data:`THRESHOLD` on either end gets the status
``discretisation: wrench on end a changes 3.2 % at 2× elements and sub-steps``; one whose
refined solve does not converge (while the study's did) gets
``discretisation: not checked, ...``. The statuses join the rod's (``study.waypoint_status``)
before the grasp forces are evaluated, so they appear wherever ``status`` does: the CSV,
results.json, the report and the summary. The changes themselves go into results.json
(``cables[].discretisation``).

A large change means the element count (``settings.elements``) or the waypoint spacing
does not resolve the cable's shape there (or the refined solve followed another
equilibrium branch): raise ``settings.elements`` / ``settings.waypoints`` until the check
passes. The refined solve costs 1.1–1.7 × the study's rod solve (CPU time, the three
cables of the reference study; :data:`COST_FACTOR` is what ``check`` estimates with).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from solver.errors import SolveError
from solver.formats import json_number

__all__ = ["COST_FACTOR", "FLOOR_FRACTION", "REFINEMENT", "THRESHOLD", "DiscretisationCheck",
           "check_discretisation", "compare_solutions", "refined_options", "wrench_change",
           "with_verify"]

#: factor on the element count and on the number of sub-steps of the refined solve
REFINEMENT = 2
#: relative wrench change above which a waypoint is flagged (1 %)
THRESHOLD = 0.01
#: the change's denominator is at least this fraction of max(EI) / L² (N)
FLOOR_FRACTION = 1e-3
FLAG_PREFIX = "discretisation: "
#: CPU time of the refined solve / the study's rod solve (measured 1.1–1.7, see above)
COST_FACTOR = 2.0


@dataclass
class DiscretisationCheck:
    """Outcome of the check of one cable (plain data, pickles with the CableResult).

    ``change[g][k]``: relative wrench change on end g ("a"/"b") at waypoint k+1 (see the
    module doc; NaN where either solve has no wrench). ``flags[k]``: the status text the
    check adds to waypoint k+1, "" when it passes. ``elements`` / ``elements_fine``: rod
    elements of the study and of the refined solve; ``substep_factor``: how many times
    smaller the refined solve's sub-steps are at most.
    """

    elements: int
    elements_fine: int
    substep_factor: int
    threshold: float
    change: dict[str, np.ndarray]
    flags: list[str]
    floor_N: float
    substeps: list[int] = field(default_factory=list)
    substeps_fine: list[int] = field(default_factory=list)

    @property
    def max_change(self) -> float:
        """The largest change over ends and waypoints (NaN when none was compared)."""
        vals = [v for c in self.change.values() for v in c if math.isfinite(v)]
        return max(vals) if vals else float("nan")

    def merged_status(self, status: list[str]) -> list[str]:
        """``status`` (per waypoint ``"ok"`` or why not) with the check's flags joined."""
        out = []
        for st, flag in zip(status, self.flags, strict=True):
            if flag:
                st = flag if st == "ok" else f"{st}; {flag}"
            out.append(st)
        return out

    def to_json(self) -> dict:
        """The results.json entry ``cables[].discretisation``."""
        return {
            "elements": self.elements, "elements_fine": self.elements_fine,
            "substep_factor": self.substep_factor, "threshold": self.threshold,
            "measure": "|w - w_fine|_L / max(|w_fine|_L, floor), |w|_L = sqrt(|F|^2 + "
                       "(|T|/L)^2), F N, T N*m about the clamp, L the cable length",
            "floor_N": json_number(self.floor_N),
            "relative_change": {g: [json_number(v) for v in c]
                                for g, c in self.change.items()},
            "max_relative_change": json_number(self.max_change),
            "substeps": list(self.substeps), "substeps_fine": list(self.substeps_fine),
            "flags": list(self.flags),
        }


def with_verify(sc):
    """The scenario with ``settings.verify`` switched on (``run --verify``)."""
    return dataclasses.replace(sc, settings=dataclasses.replace(sc.settings, verify=True))


def refined_options(base=None, factor: int = REFINEMENT):
    """Path options with ``factor`` × smaller sub-steps than ``base`` (default options)."""
    from solver.rod import PathOptions

    base = base or PathOptions()
    return dataclasses.replace(
        base, max_rotation_per_step=base.max_rotation_per_step / factor,
        max_translation_per_step=base.max_translation_per_step / factor)


def wrench_change(w: np.ndarray | None, w_fine: np.ndarray | None, length: float,
                  floor: float) -> float:
    """Relative change of a wrench ``[F (N), T (N·m)]`` (module doc); NaN if either is
    missing or not finite."""
    if w is None or w_fine is None:
        return float("nan")
    w = np.asarray(w, float)
    w_fine = np.asarray(w_fine, float)
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(w_fine))):
        return float("nan")
    scale = np.array([1.0, 1.0, 1.0, 1.0 / length, 1.0 / length, 1.0 / length])
    num = float(np.linalg.norm((w - w_fine) * scale))
    den = max(float(np.linalg.norm(w_fine * scale)), floor)
    return num / den


def compare_solutions(coarse: list, fine: list, grippers: tuple[str, ...], length: float,
                      floor: float, threshold: float = THRESHOLD
                      ) -> tuple[dict[str, np.ndarray], list[str]]:
    """Per-end changes and per-waypoint flags of two lists of
    :class:`solver.rod.WaypointSolution` along the same clamps."""
    change = {g: np.full(len(coarse), np.nan) for g in grippers}
    flags = []
    for k, (c, f) in enumerate(zip(coarse, fine, strict=True)):
        for g in grippers:
            change[g][k] = wrench_change(getattr(c, f"wrench_{g}"), getattr(f, f"wrench_{g}"),
                                         length, floor)
        flag = ""
        if c.converged and not f.converged:
            flag = (f"{FLAG_PREFIX}not checked, the solve at {REFINEMENT}× elements and "
                    f"sub-steps did not converge ({f.reason})")
        else:
            worst = max(grippers, key=lambda g: -1.0 if math.isnan(change[g][k])
                        else change[g][k])
            if change[worst][k] > threshold:
                flag = (f"{FLAG_PREFIX}wrench on end {worst} changes "
                        f"{100 * change[worst][k]:.3g} % at {REFINEMENT}× elements and "
                        "sub-steps")
        flags.append(flag)
    return change, flags


def check_discretisation(cab, elements: int, rod: list, solve, step=None
                         ) -> DiscretisationCheck:
    """Solve the cable's rod again, refined, and compare with ``rod`` (the study's
    solutions at ``elements`` rod elements). ``solve(elements, options, step)`` solves the
    rod along the study's clamps (the study passes its own rod stage);
    ``step(units, message)``: the study's progress, one unit per refined waypoint."""
    p = cab.parameters
    length = cab.length
    floor = FLOOR_FRACTION * max(p["EI1"], p["EI2"], p["GJ"]) / length**2
    n_fine = REFINEMENT * elements

    def fine_step(units: int, msg: str) -> None:
        if step is not None:
            step(units, f"discretisation check ({n_fine} elements): {msg}")

    try:
        fine = solve(n_fine, refined_options(), fine_step)
    except SolveError as exc:
        why = f"{FLAG_PREFIX}not checked, the solve at {REFINEMENT}× elements failed " \
              f"({exc.what})"
        nan = {g: np.full(len(rod), np.nan) for g in cab.grippers}
        return DiscretisationCheck(elements, n_fine, REFINEMENT, THRESHOLD, nan,
                                   [why if s.converged else "" for s in rod], floor)
    change, flags = compare_solutions(rod, fine, cab.grippers, length, floor)
    return DiscretisationCheck(elements, n_fine, REFINEMENT, THRESHOLD, change, flags, floor,
                               [int(s.substeps) for s in rod],
                               [int(s.substeps) for s in fine])
