"""Trajectories of the two plugs of one cable (SPEC section 4, docs/trajectories.md).

- `straight` — the paper's automatic trajectories (section 3.3): removal, straight-line
  transfer with a constant rotation rate, mating; user delays. The default.
- `plan` — `TrajectoryPlan`: the editable options of a cable's automatic trajectory
  (kind "straight" | "relaxed", via points, rotation schedule, transfer timing).
- `relaxed` — the relaxed transfer whose relative plug motion follows the cable's
  force-free shape.
- `generate` — `automatic_trajectory`: one entry point for every kind.
"""

from solver.trajectory.generate import automatic_trajectory, planned_phase_durations
from solver.trajectory.plan import KINDS, EndPlan, TrajectoryPlan
from solver.trajectory.relaxed import CableGeometry, force_free_offset
from solver.trajectory.straight import (
    PHASES,
    Delay,
    EndMotion,
    MotionSettings,
    Trajectory,
    gripper_times,
    phase_durations,
    pose_at,
    poses_at,
    straight_trajectory,
)

__all__ = ["KINDS", "PHASES", "CableGeometry", "Delay", "EndMotion", "EndPlan",
           "MotionSettings", "Trajectory", "TrajectoryPlan", "automatic_trajectory",
           "force_free_offset", "gripper_times", "phase_durations", "planned_phase_durations",
           "pose_at", "poses_at", "straight_trajectory"]
