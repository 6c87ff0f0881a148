"""Scenario → results: trajectories, rod statics, contact models, required grasp forces.

The one entry point front ends call is `run_study`. Frames (SPEC section 3): the rod
works in world coordinates; cable wrenches are reported in each gripper's CCI frame and
moved into the plug's EC frame for the contact model.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from solver.errors import Cancelled, InputError
from solver.frames import Pose, transport_wrench
from solver.scenario import Cable, Plug, Scenario, SurfacePair, read_wrench_table
from solver.trajectory import Trajectory, automatic_trajectory

GRIPPERS = ("a", "b")
ROT_X_PI = Pose.rot_x(math.pi)


ProgressFn = Callable[[float, str], None]  # (fraction 0..1, message)
CancelFn = Callable[[], bool]


@dataclass
class PairForces:
    """Required grasp forces of one surface pair at one gripper.

    ``forces[i]`` for waypoint i+1 (N values), then the mated evaluation ``N+1*``;
    ``mating_only`` is the force for the mating wrench alone. inf = cannot hold,
    nan = the waypoint's cable wrench is not available (rod did not converge).
    ``forces_6dls`` are the same with the paper's 6DLS route (LP over the vertices,
    identical to the hull).
    """

    surface_pair: str
    forces: np.ndarray
    mating_only: float
    forces_6dls: np.ndarray
    mating_only_6dls: float
    reasons: list[str]


@dataclass
class GripperResult:
    gripper: str  # "a" | "b"
    plug: str | None
    wrench_cci: np.ndarray  # (N, 6) cable wrench on the plug, CCI frame, N / N·m
    wrench_ec: np.ndarray | None  # (N, 6) the same in the EC frame (None without plug)
    mating_cci: np.ndarray | None  # (6,) mating wrench moved into the CCI frame
    pairs: list[PairForces] = field(default_factory=list)

    def pair(self, name: str) -> PairForces:
        for p in self.pairs:
            if p.surface_pair == name:
                return p
        raise KeyError(name)


@dataclass
class CableResult:
    name: str
    n_waypoints: int
    times: np.ndarray | None  # (N,) s, None when the trajectory has no clock
    kind: str  # automatic | explicit waypoints | wrench table
    grippers: dict[str, GripperResult]
    poses_ec: dict[str, list[Pose]] | None  # world EC pose of each end per waypoint
    rod: list | None  # list[solver.rod.WaypointSolution] or None (wrench table)
    trajectory: Trajectory | None = None

    def labels(self) -> list[str]:
        return [str(i + 1) for i in range(self.n_waypoints)] + [f"{self.n_waypoints + 1}*"]


@dataclass
class StudyResult:
    scenario: Scenario
    method: str
    cables: list[CableResult]
    pair_models: dict[tuple[str, str], object]  # (plug, pair) → SurfacePairModel
    timings: dict[str, float]

    def cable(self, name: str) -> CableResult:
        for c in self.cables:
            if c.name == name:
                return c
        raise KeyError(name)


# --------------------------------------------------------------------------------------
def cable_trajectory(sc: Scenario, cable: Cable) -> tuple[Trajectory | None,
                                                         dict[str, list[Pose]] | None]:
    """World EC poses of both ends per waypoint (None for a wrench table)."""
    if cable.trajectory_kind == "automatic":
        traj = automatic_trajectory(cable.end_a.motion(), cable.end_b.motion(),
                                    sc.settings.waypoints, sc.settings.motion.settings(),
                                    cable.delays)
        return traj, {"a": list(traj.poses_a), "b": list(traj.poses_b)}
    if cable.trajectory_kind == "explicit waypoints":
        return None, {"a": [w.end_a.pose() for w in cable.waypoints],
                      "b": [w.end_b.pose() for w in cable.waypoints]}
    return None, None


def cci_in_ec(plug: Plug | None) -> Pose:
    """CCI pose in the EC frame; without a plug the EC frame is the CCI frame."""
    return plug.cci_pose() if plug is not None else Pose.identity()


def clamp_poses(sc: Scenario, cable: Cable, poses_ec: dict[str, list[Pose]]
                ) -> tuple[list[tuple[np.ndarray, np.ndarray]], list[tuple[np.ndarray,
                                                                            np.ndarray]]]:
    """Rod material frames at s = 0 and s = L (SPEC section 3 clamping convention)."""
    ca = cci_in_ec(sc.plug(cable.plug_a))
    cb = cci_in_ec(sc.plug(cable.plug_b))
    out_a, out_b = [], []
    for pa, pb in zip(poses_ec["a"], poses_ec["b"], strict=True):
        A = pa @ ca
        B = pb @ cb @ ROT_X_PI
        out_a.append((A.position.copy(), A.rotation.copy()))
        out_b.append((B.position.copy(), B.rotation.copy()))
    return out_a, out_b


def world_to_cci(w_world: np.ndarray, cci_world: Pose) -> np.ndarray:
    """A wrench with world components about the CCI origin → CCI-frame components."""
    R = cci_world.rotation
    w = np.asarray(w_world, float)
    return np.concatenate([w[..., :3] @ R, w[..., 3:] @ R], axis=-1)


# --------------------------------------------------------------------------------------
def build_pair_models(sc: Scenario, progress: ProgressFn | None = None,
                      cancel: CancelFn | None = None) -> dict[tuple[str, str], object]:
    """One contact model per (plug, surface pair) used by a cable."""
    from solver.contact import SurfacePairModel, load_mesh

    used = {n for c in sc.cables for n in (c.plug_a, c.plug_b) if n is not None}
    todo = [(p, sp) for p in sc.plugs if p.name in used for sp in p.surface_pairs]
    meshes = {}
    models: dict[tuple[str, str], object] = {}
    s = sc.settings
    for k, (plug, sp) in enumerate(todo):
        if cancel is not None and cancel():
            raise Cancelled()
        if progress:
            progress(k / max(len(todo), 1), f"contact model {plug.name} / {sp.name}")
        i = sc.plugs.index(plug)
        if plug.name not in meshes:
            meshes[plug.name] = load_mesh(plug.mesh, plug.mesh_scale, field=f"plugs[{i}].mesh")
        try:
            pa, pb = load_pair_patches(sc, plug, sp, meshes[plug.name])
            models[(plug.name, sp.name)] = SurfacePairModel.build(
                pa, pb, mu=s.friction, pressure=s.pressure,
                grasp_axis=None if sp.grasp_axis is None else np.array(sp.grasp_axis),
                n_twists=s.twists, n_vertices=s.ls_vertices, name=sp.name,
                max_edge=s.element_size if s.element_size is not None else "auto")
        except InputError as exc:
            j = plug.surface_pairs.index(sp)
            raise exc.with_context(file=sc.path, field=f"plugs[{i}].surface_pairs[{j}]"
                                   ) from None
    return models


def load_pair_patches(sc: Scenario, plug: Plug, sp: SurfacePair, mesh=None):
    """Both jaw patches of a pair (EC frame, m), checked to lie on the plug mesh.

    ``mesh``: the plug mesh if already loaded (metres).
    """
    from solver.contact import Patch, load_mesh

    i = sc.plugs.index(plug)
    j = plug.surface_pairs.index(sp)
    where = f"plugs[{i}].surface_pairs[{j}]"
    if mesh is None:
        mesh = load_mesh(plug.mesh, plug.mesh_scale, field=f"plugs[{i}].mesh")
    patches = []
    for jaw in ("jaw_a", "jaw_b"):
        f = getattr(sp, jaw)
        if f is not None:
            patch = Patch.from_file(f, plug.mesh_scale, field=f"{where}.{jaw}", plug=mesh)
        else:
            patch = Patch.from_faces(mesh, np.array(getattr(sp, f"{jaw}_faces")),
                                     field=f"{where}.{jaw}_faces")
        patches.append(patch)
    return patches


# --------------------------------------------------------------------------------------
def run_study(sc: Scenario, progress: ProgressFn | None = None, cancel: CancelFn | None = None,
              method: str | None = None) -> StudyResult:
    """Solve the whole study. ``progress(fraction, message)``; ``cancel()`` → True stops."""
    from solver.rod import RodProperties, solve_path

    method = method or sc.settings.contact_method
    t0 = time.perf_counter()
    timings: dict[str, float] = {}

    def report(frac: float, msg: str) -> None:
        if progress:
            progress(min(max(frac, 0.0), 1.0), msg)

    def check_cancel() -> None:
        if cancel is not None and cancel():
            raise Cancelled()

    report(0.0, "building contact models")
    models = build_pair_models(sc, lambda f, m: report(0.25 * f, m), cancel)
    timings["contact_models_s"] = time.perf_counter() - t0

    results: list[CableResult] = []
    n_cab = len(sc.cables)
    t_rod = 0.0
    t_force = 0.0
    for ci, cable in enumerate(sc.cables):
        base = 0.25 + 0.75 * ci / n_cab
        span = 0.75 / n_cab
        check_cancel()
        traj, poses = cable_trajectory(sc, cable)
        rod = None
        times = None if traj is None else np.asarray(traj.times, float)
        wrench_cci: dict[str, np.ndarray] = {}
        if poses is not None:
            t1 = time.perf_counter()
            ca, cb = clamp_poses(sc, cable, poses)
            p = cable.parameters
            props = RodProperties(EA=p["EA"], EI1=p["EI1"], EI2=p["EI2"], GJ=p["GJ"],
                                  rho_L=p["rho_L"], length=cable.length)

            def rod_progress(done: int, total: int, _b=base, _s=span, _n=cable.name) -> None:
                report(_b + 0.6 * _s * done / max(total, 1),
                       f"{_n}: cable mechanics, waypoint {done}/{total}")

            rod = solve_path(props, sc.settings.elements, ca, cb,
                             gravity=sc.settings.gravity, progress=rod_progress,
                             cancel=cancel)
            t_rod += time.perf_counter() - t1
            for g in GRIPPERS:
                plug = sc.plug(cable.plug_a if g == "a" else cable.plug_b)
                cci = cci_in_ec(plug)
                rows = []
                for k, sol in enumerate(rod):
                    w = sol.wrench_a if g == "a" else sol.wrench_b
                    if not sol.converged or w is None:
                        rows.append(np.full(6, np.nan))
                    else:
                        rows.append(world_to_cci(w, poses[g][k] @ cci))
                wrench_cci[g] = np.array(rows)
            n = len(rod)
        else:
            table = read_wrench_table(cable.wrench_table)
            n = max(k[0] for k in table)
            for g in GRIPPERS:
                if any(k[1] == g for k in table):
                    wrench_cci[g] = np.array([table[(i + 1, g)] for i in range(n)])
        t1 = time.perf_counter()
        grippers: dict[str, GripperResult] = {}
        for g, W in wrench_cci.items():
            check_cancel()
            plug_name = cable.plug_a if g == "a" else cable.plug_b
            plug = sc.plug(plug_name)
            gr = GripperResult(g, plug_name, W, None, None)
            if plug is not None:
                cci = plug.cci_pose()
                gr.wrench_ec = transport_wrench(cci, W)
                mating = np.asarray(sc.settings.mating_wrench, float)
                gr.mating_cci = transport_wrench(cci.inverse(), mating)
                ext = np.vstack([gr.wrench_ec, gr.wrench_ec[-1] + mating, mating])
                for sp in plug.surface_pairs:
                    model = models[(plug.name, sp.name)]
                    gr.pairs.append(_pair_forces(model, sp.name, ext, method))
            grippers[g] = gr
        t_force += time.perf_counter() - t1
        results.append(CableResult(cable.name, n, times, cable.trajectory_kind, grippers,
                                   poses, rod, traj))
        report(base + span, f"{cable.name}: done")
    timings["rod_s"] = t_rod
    timings["grasp_force_s"] = t_force
    timings["total_s"] = time.perf_counter() - t0
    report(1.0, "done")
    return StudyResult(sc, method, results, models, timings)


def _pair_forces(model, name: str, ext: np.ndarray, method: str) -> PairForces:
    """Forces for rows of external wrenches (EC frame): N waypoints, N+1*, mating-only.

    Besides the selected method, the paper's 6DLS route (LP over the ellipsoid vertices,
    equal to the hull) is always evaluated so that its deviation can be reported.
    """
    forces = np.full(len(ext), np.nan)
    forces_6dls = np.full(len(ext), np.nan)
    reasons = ["cable wrench not available (rod solution did not converge)"] * len(ext)
    ok = np.flatnonzero(np.all(np.isfinite(ext), axis=1))
    # along a trajectory the wrenches change gradually: solve them as a warm-started sequence
    for k, r in zip(ok, model.required_force_results(ext[ok], method), strict=True):
        forces[k] = r.force
        reasons[k] = r.reason
    forces_6dls[ok] = forces[ok] if method == "lp" else model.required_forces(ext[ok], "lp")
    return PairForces(name, forces[:-1], float(forces[-1]), forces_6dls[:-1],
                      float(forces_6dls[-1]), reasons)
