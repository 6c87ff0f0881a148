"""The paper's straight-line automatic trajectories (SPEC section 4, paper section 3.3).

Every pose here is the pose of a plug's EC frame in the WORLD frame (m, rad); every time
is in seconds.

Each plug ("a" holds end A, "b" end B) runs through three phases:

1. **removal** — a straight line from its supply pose straight up (world +z) by the
   removal height, orientation unchanged;
2. **transfer** — a straight line from the end of the removal to the *pre-pose*, the
   mating pose moved back against insertion (along −z of the mating EC frame) by the
   pre-pose distance; the orientation turns from the supply to the mating orientation
   along the shortest arc at a constant rate (slerp);
3. **mating** — a straight line along the insertion direction (+z of the mating EC
   frame) from the pre-pose into the mating pose, orientation unchanged.

Within a phase every plug moves at constant velocity (and constant angular velocity).
The two plugs of one cable are synchronised in velocity: each phase lasts the longer of
the two plugs' durations at the nominal speeds of `MotionSettings`, and the plug with the
shorter way moves slower, so both start and finish every phase at the same moment. A
transfer lasts ``max(distance / transfer_speed, angle / rotation_speed)``.

Waypoints are sampled at a constant time rate of the synchronised ("master") clock,
``t_k = (k − 1) · T / (n − 1)`` for k = 1 … n, T the total duration: waypoint 1 is the
supply, waypoint n the mounted state.

**User adaptation (`Delay`)**: a time delay ``d`` of one gripper over a range of
waypoints. For the waypoints ``from_waypoint ≤ k ≤ to_waypoint`` (1-based, inclusive) the
delayed gripper is evaluated at its trajectory time ``τ_k = max(t_k − d, 0)``: it lags
behind its synchronised path by ``d`` (never before its supply pose). At every other
waypoint ``τ_k = t_k``, so after ``to_waypoint`` the gripper is back on its original,
synchronised trajectory and both plugs meet the original poses again. Delays of one
gripper must not overlap. A delay that reaches the last waypoint leaves that plug short
of its mating pose at waypoint n.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from solver.errors import InputError
from solver.frames import Pose, matrices_of, rotvec_of

PHASES: tuple[str, str, str] = ("removal", "transfer", "mating")
"""Names of the three phases, in order."""

_WORLD_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class MotionSettings:
    """Nominal speeds of the automatic trajectories (SI).

    removal_speed: m/s, vertical lift out of the supply.
    transfer_speed: m/s, straight-line translation to the pre-pose.
    rotation_speed: rad/s, constant turning rate during the transfer; a transfer lasts
        ``max(distance / transfer_speed, angle / rotation_speed)``.
    mating_speed: m/s, insertion from the pre-pose into the mating pose.
    """

    removal_speed: float = 0.05
    transfer_speed: float = 0.25
    rotation_speed: float = 1.5
    mating_speed: float = 0.03


@dataclass(frozen=True)
class EndMotion:
    """Automatic-trajectory input of one plug: EC-frame poses in WORLD.

    supply: EC pose at the supply (waypoint 1).
    mating: EC pose when mated (waypoint n).
    removal_height: m, vertical lift (world +z) out of the supply, ≥ 0.
    pre_pose_distance: m, distance of the pre-pose from the mating pose against the
        insertion direction (−z of the mating EC frame), ≥ 0.
    """

    supply: Pose
    mating: Pose
    removal_height: float = 0.06
    pre_pose_distance: float = 0.03

    @property
    def removal_end(self) -> Pose:
        """EC pose at the end of the removal: the supply lifted by the removal height."""
        return Pose(self.supply.rotation,
                    self.supply.position + self.removal_height * _WORLD_UP)

    @property
    def pre_pose(self) -> Pose:
        """EC pose at the end of the transfer: the mating pose moved back against insertion."""
        insertion = self.mating.rotation[:, 2]
        return Pose(self.mating.rotation,
                    self.mating.position - self.pre_pose_distance * insertion)

    def transfer_angle(self) -> float:
        """Angle (rad, in [0, π]) of the shortest rotation from supply to mating orientation.

        For a turn of exactly π the axis is ambiguous; SciPy's choice
        (:func:`solver.frames.rotvec_of`) is used consistently.
        """
        rel = self.supply.rotation.T @ self.mating.rotation
        return float(np.linalg.norm(rotvec_of(rel)))

    def nominal_durations(self, settings: MotionSettings) -> tuple[float, float, float]:
        """Durations (s) of removal, transfer and mating of this plug alone at nominal speeds."""
        transfer_dist = float(np.linalg.norm(self.pre_pose.position
                                             - self.removal_end.position))
        return (self.removal_height / settings.removal_speed,
                max(transfer_dist / settings.transfer_speed,
                    self.transfer_angle() / settings.rotation_speed),
                self.pre_pose_distance / settings.mating_speed)


@dataclass(frozen=True)
class Delay:
    """A time delay of one gripper over a waypoint range (user adaptation).

    gripper: "a" or "b".
    from_waypoint, to_waypoint: 1-based, inclusive waypoint range.
    delay: s, ≥ 0; inside the range the gripper is at its trajectory time ``max(t − delay, 0)``.
    """

    gripper: str
    from_waypoint: int
    to_waypoint: int
    delay: float


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Sampled trajectories of both plugs of one cable.

    times: (n,) s, waypoint times of the synchronised master clock.
    poses_a, poses_b: EC pose of plug A / plug B in world per waypoint.
    phases_a, phases_b: phase ("removal" | "transfer" | "mating") of each plug per
        waypoint, from its own trajectory time (informative; a waypoint on a phase
        boundary is counted to the earlier phase, waypoint 1 is "removal").
    phase_times: durations of the three synchronised phases, s.
    taus_a, taus_b: (n,) s, trajectory time at which each plug is evaluated per waypoint
        (equal to ``times`` except where a `Delay` applies).
    """

    times: np.ndarray
    poses_a: tuple[Pose, ...]
    poses_b: tuple[Pose, ...]
    phases_a: tuple[str, ...]
    phases_b: tuple[str, ...]
    phase_times: tuple[float, float, float]
    taus_a: np.ndarray = field(default_factory=lambda: np.zeros(0))
    taus_b: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n_waypoints(self) -> int:
        return int(len(self.times))

    @property
    def duration(self) -> float:
        """Total duration T of the synchronised motion, s."""
        return float(sum(self.phase_times))


# --------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------
def _check_settings(settings: MotionSettings) -> None:
    for name in ("removal_speed", "transfer_speed", "rotation_speed", "mating_speed"):
        v = getattr(settings, name)
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise InputError(f"must be a positive finite speed, got {v!r}",
                             field=f"motion.{name}")


def _check_end(end: EndMotion, prefix: str) -> None:
    for name in ("supply", "mating"):
        if not isinstance(getattr(end, name), Pose):
            raise InputError(f"expected a Pose, got {type(getattr(end, name)).__name__}",
                             field=f"{prefix}.{name}")
        pose = getattr(end, name)
        if not (np.all(np.isfinite(pose.position)) and np.all(np.isfinite(pose.rotation))):
            raise InputError("pose is not finite", field=f"{prefix}.{name}")
    for name in ("removal_height", "pre_pose_distance"):
        v = getattr(end, name)
        if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
            raise InputError(f"must be a finite length ≥ 0, got {v!r}",
                             field=f"{prefix}.{name}")


def _check_delays(delays: Sequence[Delay], n: int) -> None:
    ranges: dict[str, list[tuple[int, int, int]]] = {"a": [], "b": []}
    for i, d in enumerate(delays):
        p = f"delays[{i}]"
        if d.gripper not in ("a", "b"):
            raise InputError(f"gripper must be 'a' or 'b', got {d.gripper!r}",
                             field=f"{p}.gripper")
        for name in ("from_waypoint", "to_waypoint"):
            v = getattr(d, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer):
                raise InputError(f"must be a whole waypoint number, got {v!r}",
                                 field=f"{p}.{name}")
            if not 1 <= v <= n:
                raise InputError(f"waypoint {v} is outside 1 … {n}", field=f"{p}.{name}")
        if d.to_waypoint < d.from_waypoint:
            raise InputError(f"to_waypoint ({d.to_waypoint}) is before from_waypoint "
                             f"({d.from_waypoint})", field=f"{p}.to_waypoint")
        if not (isinstance(d.delay, int | float) and math.isfinite(d.delay) and d.delay >= 0):
            raise InputError(f"must be a finite time ≥ 0, got {d.delay!r}", field=f"{p}.delay")
        for j, lo, hi in ranges[d.gripper]:
            if d.from_waypoint <= hi and lo <= d.to_waypoint:
                raise InputError(f"waypoints {d.from_waypoint}–{d.to_waypoint} of gripper "
                                 f"{d.gripper!r} overlap delays[{j}] ({lo}–{hi})",
                                 field=f"{p}.from_waypoint")
        ranges[d.gripper].append((i, d.from_waypoint, d.to_waypoint))


def _check_phase_times(phase_times: Sequence[float]) -> tuple[float, float, float]:
    pt = tuple(float(x) for x in phase_times)
    if len(pt) != 3 or not all(math.isfinite(x) and x >= 0 for x in pt):
        raise InputError(f"expected three finite durations ≥ 0, got {list(phase_times)!r}",
                         field="phase_times")
    return pt[0], pt[1], pt[2]


# --------------------------------------------------------------------------------------
# Evaluation
# --------------------------------------------------------------------------------------
def phase_durations(end_a: EndMotion, end_b: EndMotion,
                    settings: MotionSettings = MotionSettings()) -> tuple[float, float, float]:
    """Synchronised durations (s) of removal, transfer, mating: the longer of the two plugs'."""
    _check_settings(settings)
    _check_end(end_a, "end_a")
    _check_end(end_b, "end_b")
    da = end_a.nominal_durations(settings)
    db = end_b.nominal_durations(settings)
    return (max(da[0], db[0]), max(da[1], db[1]), max(da[2], db[2]))


def _phase_fractions(phase_times: tuple[float, float, float], taus: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per time: phase index (0, 1, 2) and progress s ∈ [0, 1] of removal, transfer, mating."""
    t1, t2, t3 = phase_times
    b1, b2 = t1, t1 + t2
    tau = np.clip(taus, 0.0, b2 + t3)

    def frac(start: float, length: float) -> np.ndarray:
        if length <= 0.0:
            return (tau >= start).astype(float)
        return np.clip((tau - start) / length, 0.0, 1.0)

    s1, s2, s3 = frac(0.0, t1), frac(b1, t2), frac(b2, t3)
    phase = np.where(tau <= b1, 0, np.where(tau <= b2, 1, 2))
    return phase, s1, s2, s3


def poses_at(end: EndMotion, phase_times: Sequence[float], taus: Sequence[float] | np.ndarray
             ) -> tuple[Pose, ...]:
    """EC poses in world of one plug at the trajectory times ``taus`` (s), vectorised.

    ``phase_times`` are the synchronised durations of removal, transfer and mating (s),
    e.g. `Trajectory.phase_times`. Times before 0 give the supply pose, times after the
    end the mating pose.
    """
    _check_end(end, "end")
    pt = _check_phase_times(phase_times)
    tau = np.atleast_1d(np.asarray(taus, dtype=float))
    if not np.all(np.isfinite(tau)):
        raise InputError("trajectory times must be finite", field="tau")
    _, s1, s2, s3 = _phase_fractions(pt, tau)
    p0 = end.supply.position
    p1 = end.removal_end.position
    p2 = end.pre_pose.position
    p3 = end.mating.position
    # The phases follow one another: progress of a later phase is 0 until the earlier ends.
    pos = (p0 + s1[:, None] * (p1 - p0) + s2[:, None] * (p2 - p1)
           + s3[:, None] * (p3 - p2))
    R0, R3 = end.supply.rotation, end.mating.rotation
    rel = rotvec_of(R0.T @ R3)
    rot = R0 @ matrices_of(s2[:, None] * rel)
    return tuple(Pose(r, p) for r, p in zip(rot, pos, strict=True))


def pose_at(end: EndMotion, phase_times: Sequence[float], tau: float) -> Pose:
    """EC pose in world of one plug at trajectory time ``tau`` (s); see `poses_at`."""
    return poses_at(end, phase_times, [float(tau)])[0]


def gripper_times(times: np.ndarray, delays: Sequence[Delay], gripper: str) -> np.ndarray:
    """Trajectory times (s) of one gripper at the waypoints ``times`` under its delays.

    Waypoint k (1-based) inside a delay's range gets ``max(t_k − delay, 0)``, every other
    waypoint ``t_k``.
    """
    t = np.asarray(times, dtype=float)
    _check_delays(delays, len(t))
    tau = t.copy()
    k = np.arange(1, len(t) + 1)
    for d in delays:
        if d.gripper == gripper:
            inside = (k >= d.from_waypoint) & (k <= d.to_waypoint)
            tau[inside] = np.maximum(t[inside] - d.delay, 0.0)
    return tau


def _phase_names(phase_times: tuple[float, float, float], taus: np.ndarray) -> tuple[str, ...]:
    phase, *_ = _phase_fractions(phase_times, taus)
    return tuple(PHASES[int(i)] for i in phase)


def straight_trajectory(end_a: EndMotion, end_b: EndMotion, n_waypoints: int = 15,
                        settings: MotionSettings = MotionSettings(),
                        delays: Sequence[Delay] = ()) -> Trajectory:
    """The paper's synchronised straight-line trajectories of both plugs, at waypoints.

    end_a, end_b: supply/mating EC poses in world, removal height and pre-pose distance (m).
    n_waypoints: number of waypoints (≥ 2), at a constant time rate over the whole motion.
    settings: nominal speeds. delays: user adaptations (see the module docstring).

    Raises InputError naming the field (``end_a.removal_height``, ``delays[1].to_waypoint``,
    ``motion.transfer_speed``, ``n_waypoints``); the caller prefixes its own key path.
    """
    if isinstance(n_waypoints, bool) or not isinstance(n_waypoints, int | np.integer) \
            or n_waypoints < 2:
        raise InputError(f"needs a whole number ≥ 2, got {n_waypoints!r}", field="n_waypoints")
    n = int(n_waypoints)
    pt = phase_durations(end_a, end_b, settings)
    _check_delays(delays, n)
    times = np.linspace(0.0, sum(pt), n)
    taus_a = gripper_times(times, delays, "a")
    taus_b = gripper_times(times, delays, "b")
    taus_a.setflags(write=False)
    taus_b.setflags(write=False)
    times.setflags(write=False)
    return Trajectory(times=times,
                      poses_a=poses_at(end_a, pt, taus_a),
                      poses_b=poses_at(end_b, pt, taus_b),
                      phases_a=_phase_names(pt, taus_a),
                      phases_b=_phase_names(pt, taus_b),
                      phase_times=pt, taus_a=taus_a, taus_b=taus_b)
