"""`automatic_trajectory`: the automatic trajectories of one cable for any `TrajectoryPlan`.

The default plan runs the paper's straight-line code (`straight_trajectory`) unchanged.
Any other plan keeps the removal and mating phases and every mark pose (supply, end of
removal, pre-pose, mating) and replaces the transfer phase by a `TransferPath`: per plug
an EC pose in world as a function of the transfer progress s ∈ [0, 1] (linear in time).
Phases stay synchronised (both plugs start and finish each phase — and mating —
together); delays apply on top as in the straight case. Units SI, poses world.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from solver.errors import InputError
from solver.frames import ROT_X_PI, Pose, matrices_of, rotvec_of
from solver.trajectory.plan import EndPlan, TrajectoryPlan
from solver.trajectory.relaxed import (
    CableGeometry,
    continuous_rotvecs,
    force_free_offset,
)
from solver.trajectory.straight import (
    Delay,
    EndMotion,
    MotionSettings,
    Trajectory,
    _check_delays,
    _phase_fractions,
    _phase_names,
    gripper_times,
    phase_durations,
    straight_trajectory,
)

GRID = 513
"""Transfer-progress samples for the speed limits and the continuity of rotation vectors."""

_UP = np.array([0.0, 0.0, 1.0])
NOMINAL = MotionSettings()
"""The default nominal speeds."""


class TransferPath:
    """Transfer poses of both plugs under a plan, as functions of the progress s."""

    def __init__(self, end_a: EndMotion, end_b: EndMotion, plan: TrajectoryPlan,
                 geometry: CableGeometry | None = None):
        if plan.kind == "relaxed" and geometry is None:
            raise InputError("the relaxed trajectory needs the cable length and CCI poses",
                             field="kind")
        self.ends = {"a": end_a, "b": end_b}
        self.plan = plan
        self.geometry = geometry
        mid = 0.5 * ((end_a.pre_pose.position - end_a.removal_end.position)
                     + (end_b.pre_pose.position - end_b.removal_end.position))
        lat = np.cross(_UP, mid)
        n = np.linalg.norm(lat)
        self.lateral = lat / n if n > 1e-12 else np.array([1.0, 0.0, 0.0])
        self._rel = {g: rotvec_of(e.supply.rotation.T @ e.mating.rotation)
                     for g, e in self.ends.items()}

    # ----------------------------------------------------------------------------------
    def rotation_progress(self, g: str, s: np.ndarray) -> np.ndarray:
        e: EndPlan = self.plan.end(g)
        return np.clip((s - e.rotation_start) / (e.rotation_end - e.rotation_start), 0.0, 1.0)

    def rotations(self, g: str, s: np.ndarray) -> np.ndarray:
        """(n, 3, 3) EC orientations of plug g: slerp on its rotation schedule."""
        r = self.rotation_progress(g, s)
        R0 = self.ends[g].supply.rotation
        return R0 @ matrices_of(r[:, None] * self._rel[g])

    def via(self, g: str, s: np.ndarray) -> np.ndarray:
        e = self.plan.end(g)
        v = e.via_height * _UP + e.via_lateral * self.lateral
        return (4.0 * s * (1.0 - s))[:, None] * v

    def straight_positions(self, g: str, s: np.ndarray) -> np.ndarray:
        e = self.ends[g]
        p1, p2 = e.removal_end.position, e.pre_pose.position
        return p1 + s[:, None] * (p2 - p1)

    def at(self, s: Sequence[float] | np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """EC positions (n, 3) and rotations (n, 3, 3) of both plugs at progress s."""
        s = np.clip(np.asarray(s, dtype=float).ravel(), 0.0, 1.0)
        if self.plan.kind == "straight":
            return {g: (self.straight_positions(g, s) + self.via(g, s), self.rotations(g, s))
                    for g in ("a", "b")}
        # relaxed: evaluate on the sorted union with a fine grid so that the rotation
        # vectors of the relative rotation can be made continuous, then pick the s asked
        allv, inv = np.unique(np.concatenate([np.linspace(0.0, 1.0, GRID), s]),
                              return_inverse=True)
        pos, rot = self._relaxed(allv)
        idx = inv[GRID:]
        return {g: (pos[g][idx], rot[g][idx]) for g in ("a", "b")}

    def _relaxed(self, s: np.ndarray) -> tuple[dict, dict]:
        geo = self.geometry
        cci = {"a": geo.cci_a, "b": geo.cci_b @ ROT_X_PI}
        rot = {g: self.rotations(g, s) for g in ("a", "b")}
        clamp_rot = {g: rot[g] @ cci[g].rotation for g in ("a", "b")}
        Q = np.einsum("nji,njk->nik", clamp_rot["a"], clamp_rot["b"])
        phi = continuous_rotvecs(Q)
        free = force_free_offset(phi, geo.length)
        # clamp positions at both ends of the transfer (the unchanged mark poses)
        c0 = {g: self.ends[g].removal_end.position + rot[g][0] @ cci[g].position
              for g in ("a", "b")}
        c1 = {g: self.ends[g].pre_pose.position + rot[g][-1] @ cci[g].position
              for g in ("a", "b")}
        dev0 = clamp_rot["a"][0].T @ (c0["b"] - c0["a"]) - free[0]
        dev1 = clamp_rot["a"][-1].T @ (c1["b"] - c1["a"]) - free[-1]
        w = (s ** self.plan.relax_exponent)[:, None]
        rel_local = free + (1.0 - w) * dev0 + w * dev1
        rel = np.einsum("nij,nj->ni", clamp_rot["a"], rel_local)
        mid = (1.0 - s)[:, None] * 0.5 * (c0["a"] + c0["b"]) \
            + s[:, None] * 0.5 * (c1["a"] + c1["b"])
        clamp = {"a": mid - 0.5 * rel + self.via("a", s), "b": mid + 0.5 * rel + self.via("b", s)}
        pos = {g: clamp[g] - np.einsum("nij,j->ni", rot[g], cci[g].position)
               for g in ("a", "b")}
        return pos, rot

    # ----------------------------------------------------------------------------------
    def shortest_duration(self, settings: MotionSettings) -> float:
        """Shortest transfer duration (s) at which no plug exceeds the nominal transfer or
        rotation speed anywhere on its path (path speeds sampled on `GRID` points)."""
        s = np.linspace(0.0, 1.0, GRID)
        t = 0.0
        for g, (pos, _rot) in self.at(s).items():
            speed = float(np.max(np.linalg.norm(np.diff(pos, axis=0), axis=1))) * (GRID - 1)
            e = self.plan.end(g)
            rate = float(np.linalg.norm(self._rel[g])) / (e.rotation_end - e.rotation_start)
            t = max(t, speed / settings.transfer_speed, rate / settings.rotation_speed)
        return t

    def poses(self, g: str, phase_times: tuple[float, float, float], taus: np.ndarray
              ) -> tuple[Pose, ...]:
        """EC poses in world of plug g at its trajectory times ``taus`` (s)."""
        e = self.ends[g]
        _, s1, s2, s3 = _phase_fractions(phase_times, np.asarray(taus, dtype=float))
        tpos, trot = self.at(s2)[g]
        p0, p1 = e.supply.position, e.removal_end.position
        p2, p3 = e.pre_pose.position, e.mating.position
        pos = p0 + s1[:, None] * (p1 - p0) + (tpos - p1) + s3[:, None] * (p3 - p2)
        return tuple(Pose(r, p) for r, p in zip(trot, pos, strict=True))


def planned_phase_durations(end_a: EndMotion, end_b: EndMotion,
                            settings: MotionSettings = NOMINAL,
                            plan: TrajectoryPlan | None = None,
                            geometry: CableGeometry | None = None
                            ) -> tuple[float, float, float]:
    """Synchronised phase durations (s) under a plan: removal and mating as in the paper,
    the transfer ``transfer_time_scale`` × the shortest duration within the nominal speeds."""
    pt = phase_durations(end_a, end_b, settings)
    if plan is None or plan.is_default:
        return pt
    plan.check()
    path = TransferPath(end_a, end_b, plan, geometry)
    return pt[0], plan.transfer_time_scale * path.shortest_duration(settings), pt[2]


def automatic_trajectory(end_a: EndMotion, end_b: EndMotion, n_waypoints: int = 15,
                         settings: MotionSettings = NOMINAL,
                         delays: Sequence[Delay] = (), plan: TrajectoryPlan | None = None,
                         geometry: CableGeometry | None = None) -> Trajectory:
    """Synchronised automatic trajectories of both plugs of one cable, at waypoints.

    end_a, end_b: supply/mating EC poses in world, removal height, pre-pose distance (m).
    n_waypoints: ≥ 2, at a constant time rate over the whole motion. settings: nominal
    speeds. delays: user adaptations (`solver.trajectory.straight`). plan: the options
    (None or the default plan: the paper's straight line). geometry: cable length and
    CCI poses, needed by the relaxed kind.

    Raises InputError naming the field; the caller prefixes its own key path.
    """
    if plan is None or plan.is_default:
        return straight_trajectory(end_a, end_b, n_waypoints, settings, delays)
    if isinstance(n_waypoints, bool) or not isinstance(n_waypoints, int | np.integer) \
            or n_waypoints < 2:
        raise InputError(f"needs a whole number ≥ 2, got {n_waypoints!r}", field="n_waypoints")
    n = int(n_waypoints)
    pt = planned_phase_durations(end_a, end_b, settings, plan, geometry)
    _check_delays(delays, n)
    path = TransferPath(end_a, end_b, plan, geometry)
    times = np.linspace(0.0, sum(pt), n)
    taus = {g: gripper_times(times, delays, g) for g in ("a", "b")}
    for arr in (times, *taus.values()):
        arr.setflags(write=False)
    return Trajectory(times=times,
                      poses_a=path.poses("a", pt, taus["a"]),
                      poses_b=path.poses("b", pt, taus["b"]),
                      phases_a=_phase_names(pt, taus["a"]),
                      phases_b=_phase_names(pt, taus["b"]),
                      phase_times=pt, taus_a=taus["a"], taus_b=taus["b"])


