"""The study as public stages: scenario → :class:`Prepared` → :class:`CableResult` s.

- :func:`prepare` — per cable the trajectory, the world EC poses and the rod clamp poses
  (or the wrench table), and one contact model per (plug, surface pair), built once and
  kept in a small cache so that variants which do not change the contact inputs
  (geometry, friction, pressure, refinement, 6DLS sampling) reuse them.
- :func:`solve_cable` — the rod statics of one cable and its required grasp forces.
- :func:`run_study` — both, for every cable.

Everything passed between the stages is plain data (numbers, strings, numpy arrays,
dataclasses of those): :class:`Prepared` and :class:`StudyResult` pickle, so a worker
process (or another machine) solves a cable without reading the mesh files.

Frames (SPEC section 3): the rod works in world coordinates; cable wrenches are reported
in each gripper's CCI frame and moved into the plug's EC frame for the contact model.

Progress: ``progress(fraction, message)`` with the fraction of the work units done —
one unit per contact model built, per rod waypoint solved and per grasp-force
evaluation. ``cancel()`` returning True stops at the next unit with
:class:`solver.errors.Cancelled`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import math
import os
import pickle
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from solver import cache as disk_cache
from solver.errors import CableGraspError, Cancelled, InputError, SolveError
from solver.frames import ROT_X_PI, Pose, transport_wrench
from solver.scenario import (
    Cable,
    Plug,
    Scenario,
    SurfacePair,
    default_cci,
    read_wrench_table,
    relative_paths,
)
from solver.trajectory import CableGeometry, Trajectory, automatic_trajectory

__all__ = ["GRIPPERS", "OK", "Cancelled", "CablePlan", "CableResult", "GripperResult",
           "PairForces", "Prepared", "StudyResult", "cable_trajectory", "cci_in_ec",
           "clamp_poses", "load_pair_patches", "prepare", "run_study", "solve_cable",
           "waypoint_status", "world_to_cci"]

GRIPPERS = ("a", "b")
OK = "ok"
#: Axial strain above which a rod solution is outside the model's validity (SPEC 5).
MAX_AXIAL_STRAIN = 0.01
#: Contact models kept for reuse across variants (each a few MB at most).
MODEL_CACHE_SIZE = 32
#: ``CABLEGRASP_STUDY_THREADS=1`` makes :func:`run_study` solve one cable after the other
#: in the calling thread, ``2`` solves a cable's grasp forces beside the next cable's rod
#: (:func:`study_threads`; ``python -m solver bench run`` compares both)
THREADS_ENV = "CABLEGRASP_STUDY_THREADS"

ProgressFn = Callable[[float, str], None]  # (fraction 0..1, message)
CancelFn = Callable[[], bool]


# ------------------------------------------------------------------------------ pickling
def canonical_bytes(obj) -> bytes:
    """``obj`` pickled without the memo: equal values give equal bytes, whichever objects
    happen to be shared (an interned string, a pose referenced twice), so a round trip
    through pickle reproduces the bytes. Plain data only (no reference cycles)."""
    buf = io.BytesIO()
    pickler = pickle.Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL)
    pickler.fast = True
    pickler.dump(obj)
    return buf.getvalue()


def _restore(cls: type, blob: bytes):
    obj = object.__new__(cls)
    obj.__dict__.update(pickle.loads(blob))
    return obj


class PlainPickle:
    """Pickles its fields canonically (:func:`canonical_bytes`)."""

    def __reduce__(self):
        return _restore, (type(self), canonical_bytes(self.__dict__))


# ------------------------------------------------------------------------------ results
@dataclass
class PairForces:
    """Required grasp forces of one surface pair at one gripper.

    ``forces[i]`` for waypoint i+1 (N values), then the mated evaluation ``N+1*``;
    ``mating_only`` is the force for the mating wrench alone. inf = cannot hold,
    nan = the waypoint's cable wrench is not available (rod did not converge).
    ``forces_6dls`` are the same with the paper's 6DLS route (LP over the vertices,
    identical to the hull). ``reasons``: the contact solve's reason per evaluation
    (N+2 entries, "" when fine). ``status``: per evaluation (N+2) ``"ok"`` or why the
    number is outside the model's validity (the rod's status of that waypoint, or a
    contact solve that failed).
    """

    surface_pair: str
    forces: np.ndarray
    mating_only: float
    forces_6dls: np.ndarray
    mating_only_6dls: float
    reasons: list[str]
    status: list[str] = field(default_factory=list)


@dataclass
class GripperResult:
    gripper: str  # "a" | "b"
    plug: str | None
    wrench_cci: np.ndarray  # (N, 6) cable wrench on the plug, CCI frame, N / N·m
    wrench_ec: np.ndarray | None  # (N, 6) the same in the EC frame (None without plug)
    mating_cci: np.ndarray | None  # (6,) mating wrench moved into the CCI frame
    pairs: list[PairForces] = field(default_factory=list)
    #: (N, 6) the plug's own weight on the plug, EC frame (SPEC 7.3), where the plug has a
    #: mass, gravity is on and its pose is known; the required forces include it (rows
    #: 1…N and N+1*, not the mating-only row). None: no weight in the forces.
    weight_ec: np.ndarray | None = None

    def pair(self, name: str) -> PairForces:
        for p in self.pairs:
            if p.surface_pair == name:
                return p
        raise KeyError(name)


@dataclass
class CableResult(PlainPickle):
    """One cable's results. ``status[k]``: waypoint k+1 ``"ok"`` or why not (rod)."""

    name: str
    n_waypoints: int
    times: np.ndarray | None  # (N,) s, None when the trajectory has no clock
    kind: str  # automatic | explicit waypoints | wrench table
    grippers: dict[str, GripperResult]
    poses_ec: dict[str, list[Pose]] | None  # world EC pose of each end per waypoint
    rod: list | None  # list[solver.rod.WaypointSolution] or None (wrench table)
    trajectory: Trajectory | None = None
    status: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    #: settings.verify: the rod re-solved at 2× elements and sub-steps
    #: (:class:`solver.verify.DiscretisationCheck`), else None
    discretisation: object | None = None
    #: a free end B carrying a plug (``end_b = "free"`` with ``plug_b``): that plug's name;
    #: its weight hangs on the rod's end (:func:`hanging_plug_load`) and so is in gripper
    #: a's cable wrench (and required forces). None otherwise.
    hanging_plug: str | None = None

    def labels(self) -> list[str]:
        return [str(i + 1) for i in range(self.n_waypoints)] + [f"{self.n_waypoints + 1}*"]

    def status_of(self, label: str) -> str:
        """Status of a waypoint label (``"3"``, ``"16*"`` = the last waypoint's)."""
        if label == "mating-only" or not self.status:
            return OK
        k = int(label.rstrip("*")) - 1
        return self.status[min(k, self.n_waypoints - 1)]


@dataclass
class StudyResult(PlainPickle):
    """The study's results (plain data).

    ``scenario`` is the solved scenario; pickled, it holds its paths relative to the
    scenario file's folder and ``path`` = the file's name
    (:func:`solver.scenario.relative_paths`), so a result sent to another process or
    machine carries no path of this one; :func:`solver.scenario.rebased` makes them
    absolute again.
    """

    scenario: Scenario
    method: str
    cables: list[CableResult]
    pair_models: dict[tuple[str, str], object]  # (plug, pair) → SurfacePairModel
    timings: dict[str, float]
    #: SHA-256 of every input file, keyed by its path relative to the scenario's folder
    inputs: dict[str, str] = field(default_factory=dict)

    def cable(self, name: str) -> CableResult:
        for c in self.cables:
            if c.name == name:
                return c
        raise KeyError(name)

    def __reduce__(self):
        fields = dict(self.__dict__, scenario=relative_paths(self.scenario))
        return _restore, (type(self), canonical_bytes(fields))


# ------------------------------------------------------------------------------ prepared
@dataclass
class CablePlan:
    """What a cable's solve needs besides the contact models (plain data).

    ``clamps``: rod material frames (position (3,), rotation (3,3)) at s = 0 and s = L per
    waypoint; ``table``: the wrench table {(waypoint, gripper): (6,) CCI frame} instead.
    """

    cable: Cable
    trajectory: Trajectory | None
    poses_ec: dict[str, list[Pose]] | None
    clamps: tuple[list, list] | None
    table: dict[tuple[int, str], np.ndarray] | None = None


@dataclass
class Prepared(PlainPickle):
    """A scenario ready to solve: cable plans and contact models (picklable)."""

    scenario: Scenario
    method: str
    plans: dict[str, CablePlan]
    pair_models: dict[tuple[str, str], object]  # (plug, pair) → SurfacePairModel
    timings: dict[str, float] = field(default_factory=dict)
    #: SHA-256 of every input file, keyed by its path relative to the scenario's folder
    inputs: dict[str, str] = field(default_factory=dict)

    def plan(self, cable: str | Cable) -> CablePlan:
        """The plan of a cable given by name, or of a (possibly edited) :class:`Cable`.

        An edited cable whose trajectory inputs equal the prepared one's reuses its plan;
        otherwise its trajectory is computed here (its plugs must be in the scenario).
        """
        if isinstance(cable, str):
            try:
                return self.plans[cable]
            except KeyError:
                raise KeyError(f"no cable {cable!r} in the prepared study") from None
        old = self.plans.get(cable.name)
        if old is not None and _same_path(old.cable, cable):
            return dataclasses.replace(old, cable=cable)
        return plan_cable(self.scenario, cable)


def _same_path(a: Cable, b: Cable) -> bool:
    keys = ("plug_a", "plug_b", "end_a", "end_b", "delays", "trajectory", "waypoints",
            "wrench_table", "free_end_b")
    return all(getattr(a, k) == getattr(b, k) for k in keys)


# ------------------------------------------------------------------------------ geometry
def cable_trajectory(sc: Scenario, cable: Cable) -> tuple[Trajectory | None,
                                                         dict[str, list[Pose]] | None]:
    """World EC poses of both ends per waypoint (None for a wrench table); with end B
    free (``cable.free_end_b``) only end A's, and the trajectory has no plug B."""
    if cable.trajectory_kind == "automatic":
        geometry = CableGeometry(cable.length, cci_in_ec(sc.plug(cable.plug_a)),
                                 cci_in_ec(sc.plug(None if cable.free_end_b
                                                   else cable.plug_b)))
        # a free end B: plug A's motion, synchronised with itself (its own durations)
        end_b = cable.end_a if cable.free_end_b else cable.end_b
        traj = automatic_trajectory(cable.end_a.motion(), end_b.motion(),
                                    sc.settings.waypoints, sc.settings.motion.settings(),
                                    cable.delays, plan=cable.trajectory, geometry=geometry)
        if cable.free_end_b:
            traj = dataclasses.replace(traj, poses_b=(), phases_b=(), taus_b=np.zeros(0))
            return traj, {"a": list(traj.poses_a)}
        return traj, {"a": list(traj.poses_a), "b": list(traj.poses_b)}
    if cable.trajectory_kind == "explicit waypoints":
        return None, {g: [getattr(w, f"end_{g}").pose() for w in cable.waypoints]
                      for g in cable.grippers}
    return None, None


def cci_in_ec(plug: Plug | None) -> Pose:
    """CCI pose in the EC frame; without a plug the EC frame is the CCI frame."""
    return plug.cci_pose() if plug is not None else Pose.identity()


def clamp_poses(sc: Scenario, cable: Cable, poses_ec: dict[str, list[Pose]]
                ) -> tuple[list[tuple[np.ndarray, np.ndarray]], list[tuple[np.ndarray,
                                                                            np.ndarray]]]:
    """Rod material frames at s = 0 and s = L (SPEC section 3 clamping convention); the
    second list is None when end B is free (no ``"b"`` poses)."""
    ca = cci_in_ec(sc.plug(cable.plug_a))

    def frames(poses: list[Pose], *then: Pose) -> list[tuple[np.ndarray, np.ndarray]]:
        out = []
        for frame in poses:
            for f in then:  # left to right, as the convention reads
                frame = frame @ f
            out.append((frame.position.copy(), frame.rotation.copy()))
        return out

    out_a = frames(poses_ec["a"], ca)
    if "b" not in poses_ec:
        return out_a, None
    if len(poses_ec["b"]) != len(out_a):
        raise ValueError("end A and end B have different numbers of poses")
    return out_a, frames(poses_ec["b"], cci_in_ec(sc.plug(cable.plug_b)), ROT_X_PI)


def world_to_cci(w_world: np.ndarray, cci_world: Pose) -> np.ndarray:
    """A wrench with world components about the CCI origin → CCI-frame components."""
    R = cci_world.rotation
    w = np.asarray(w_world, float)
    return np.concatenate([w[..., :3] @ R, w[..., 3:] @ R], axis=-1)


def plan_cable(sc: Scenario, cable: Cable) -> CablePlan:
    """Trajectory, EC poses and clamp poses of one cable (or its wrench table, read now)."""
    traj, poses = cable_trajectory(sc, cable)
    if poses is None:
        return CablePlan(cable, None, None, None, read_wrench_table(cable.wrench_table))
    return CablePlan(cable, traj, poses, clamp_poses(sc, cable, poses))


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def input_hashes(sc: Scenario) -> dict[str, str]:
    """SHA-256 of the scenario file and every file it names (meshes, patches, wrench
    tables), keyed by the path relative to the scenario's folder (portable)."""
    base = Path(sc.path).parent if sc.path is not None else Path.cwd()
    files: list[Path] = [Path(sc.path)] if sc.path is not None else []
    for p in sc.plugs:
        files += [p.mesh] + [x for sp in p.surface_pairs for x in (sp.jaw_a, sp.jaw_b) if x]
    files += [c.wrench_table for c in sc.cables if c.wrench_table is not None]
    return {Path(os.path.relpath(f, base)).as_posix(): file_sha256(Path(f))
            for f in files if Path(f).is_file()}


# ------------------------------------------------------------------------------ contact
_MODELS: OrderedDict[tuple, object] = OrderedDict()
_MODELS_LOCK = threading.Lock()  # the GUI solves in a worker thread, sweeps may too


def _cached_model(key: tuple):
    with _MODELS_LOCK:
        model = _MODELS.get(key)
        if model is not None:
            _MODELS.move_to_end(key)
        return model


def _cache_model(key: tuple, model) -> None:
    with _MODELS_LOCK:
        _MODELS[key] = model
        while len(_MODELS) > MODEL_CACHE_SIZE:
            _MODELS.popitem(last=False)


def _file_key(path: Path | None) -> tuple | None:
    if path is None:
        return None
    try:
        st = Path(path).stat()
    except OSError:
        return (str(path),)
    return (str(path), st.st_size, st.st_mtime_ns)


def model_key(sc: Scenario, plug: Plug, sp: SurfacePair) -> tuple:
    """Every input a surface pair's contact model depends on (files by name, size, mtime)."""
    s = sc.settings
    return (_file_key(plug.mesh), plug.mesh_scale, sp.name, _file_key(sp.jaw_a),
            _file_key(sp.jaw_b), sp.jaw_a_faces, sp.jaw_b_faces, sp.grasp_axis,
            pair_friction(sc, sp), s.pressure, s.twists, s.ls_vertices, s.element_size)


def pair_friction(sc: Scenario, sp: SurfacePair) -> tuple[float, float]:
    """Coulomb coefficients of jaw A and jaw B: the pair's own, else the scenario's."""
    return sp.friction if sp.friction is not None else (sc.settings.friction,) * 2


def _used_pairs(sc: Scenario) -> list[tuple[Plug, SurfacePair]]:
    # plugs a gripper holds (a plug dangling on a free end B needs no contact model)
    used = {n for c in sc.cables for n in (c.plug_a, None if c.free_end_b else c.plug_b)
            if n is not None}
    return [(p, sp) for p in sc.plugs if p.name in used for sp in p.surface_pairs]


def build_pair_models(sc: Scenario, progress: ProgressFn | None = None,
                      cancel: CancelFn | None = None, *, cache: bool = True,
                      disk: disk_cache.DiskCache | None = None
                      ) -> dict[tuple[str, str], object]:
    """One contact model per (plug, surface pair) used by a cable.

    ``progress(done, total)`` after each model; with ``cache`` models of identical inputs
    (:func:`model_key`) come from a bounded in-process cache. ``disk``: the persistent
    cache (:mod:`solver.cache`) the models and their jaw patches are looked up in, and
    stored in when built (:func:`disk_model_key`); a model from it needs no mesh file.
    """
    todo = _used_pairs(sc)
    n_build = sum(not cache or model_key(sc, p, sp) not in _MODELS for p, sp in todo)
    built = 0
    meshes = {}
    models: dict[tuple[str, str], object] = {}
    for plug, sp in todo:
        _check(cancel)
        key = model_key(sc, plug, sp)
        hit = _cached_model(key) if cache else None
        if hit is not None:
            models[(plug.name, sp.name)] = hit
            continue
        dkey = None if disk is None else disk_model_key(sc, plug, sp)
        t0 = time.perf_counter()
        model = None if disk is None else disk.load("model", dkey)
        if model is not None:  # its build times are those of another run: say so instead
            model.build_times = {"read_from_cache_s": time.perf_counter() - t0}
        else:
            model = _build_model(sc, plug, sp, meshes, disk)
            if disk is not None:
                disk.store("model", dkey, model)  # as built: before any solve used it
        models[(plug.name, sp.name)] = model
        if cache:
            _cache_model(key, model)
        built += 1
        if progress:
            progress(built, n_build)
    return models


def _build_model(sc: Scenario, plug: Plug, sp: SurfacePair, meshes: dict,
                 disk: disk_cache.DiskCache | None):
    """Build one pair's contact model from its jaw patches (``meshes``: the plug meshes
    loaded so far, by plug name)."""
    from solver.contact import SurfacePairModel, load_mesh

    s = sc.settings
    i = sc.plugs.index(plug)
    patches = None if disk is None else cached_pair_patches(disk, sc, plug, sp)
    if patches is None and plug.name not in meshes and not _patches_cached(sc, plug, sp):
        meshes[plug.name] = load_mesh(plug.mesh, plug.mesh_scale, field=f"plugs[{i}].mesh")
    try:
        pa, pb = patches or load_pair_patches(sc, plug, sp, meshes.get(plug.name), disk=disk)
        mu_a, mu_b = pair_friction(sc, sp)
        model = SurfacePairModel.build(
            pa, pb, mu=mu_a, mu_b=mu_b, pressure=s.pressure,
            grasp_axis=None if sp.grasp_axis is None else np.array(sp.grasp_axis),
            n_twists=s.twists, n_vertices=s.ls_vertices, name=sp.name,
            max_edge=s.element_size if s.element_size is not None else "auto")
    except InputError as exc:
        j = plug.surface_pairs.index(sp)
        raise exc.with_context(file=sc.path, field=f"plugs[{i}].surface_pairs[{j}]"
                               ) from None
    return model


def clear_model_cache() -> None:
    """Forget the cached contact models and jaw patches (e.g. after editing a mesh file
    in place)."""
    with _MODELS_LOCK:
        _MODELS.clear()
        _PATCHES.clear()


#: Jaw patches kept for reuse (the geometry check and the model build of one ``run`` read
#: the same files); patches are never modified after they are built.
PATCH_CACHE_SIZE = 16
_PATCHES: OrderedDict[tuple, list] = OrderedDict()


def load_pair_patches(sc: Scenario, plug: Plug, sp: SurfacePair, mesh=None, *,
                      disk: disk_cache.DiskCache | None = None):
    """Both jaw patches of a pair (EC frame, m), checked to lie on the plug mesh.

    ``mesh``: the plug mesh if already loaded (metres), or a function that loads it
    (called only when the patches are not cached). Patches of unchanged files (name,
    size, mtime) come from a small in-process cache, else from ``disk`` (the persistent
    cache, :func:`cached_pair_patches`), which the patches computed here are stored in.
    """
    hit = cached_pair_patches(disk, sc, plug, sp)
    if hit is not None:
        return hit
    i = sc.plugs.index(plug)
    patches = _load_pair_patches(plug, sp, _patch_key(sc, plug, sp)[0], i,
                                 mesh() if callable(mesh) else mesh)
    _remember_patches(sc, plug, sp, patches)
    if disk is not None:
        disk.store("patches", disk_patches_key(sc, plug, sp), patches)
    return list(patches)


def cached_pair_patches(disk: disk_cache.DiskCache | None, sc: Scenario, plug: Plug,
                        sp: SurfacePair) -> list | None:
    """A pair's jaw patches from the in-process cache, else from ``disk`` (kept in the
    in-process cache then), else None. Patches in the persistent cache passed the checks
    of :func:`load_pair_patches` for the same file contents and code."""
    key = _patch_key(sc, plug, sp)
    with _MODELS_LOCK:
        if key in _PATCHES:
            _PATCHES.move_to_end(key)
            return list(_PATCHES[key])
    if disk is None:
        return None
    patches = disk.load("patches", disk_patches_key(sc, plug, sp))
    if patches is None:
        return None
    _remember_patches(sc, plug, sp, patches)
    return list(patches)


def _remember_patches(sc: Scenario, plug: Plug, sp: SurfacePair, patches: list) -> None:
    with _MODELS_LOCK:
        _PATCHES[_patch_key(sc, plug, sp)] = patches
        while len(_PATCHES) > PATCH_CACHE_SIZE:
            _PATCHES.popitem(last=False)


# ------------------------------------------------------------------ persistent cache keys
def plug_facts_key(plug: Plug) -> str | None:
    """Key of a plug mesh's facts in the persistent cache (:mod:`solver.cache`): the mesh
    file's content, its format and the unit scale; None when the file cannot be read."""
    return disk_cache.entry_key("plug", _plug_mesh_parts(plug))


def _plug_mesh_parts(plug: Plug) -> tuple:
    return (disk_cache.file_part(plug.mesh), Path(plug.mesh).suffix.lower(),
            float(plug.mesh_scale))


def _patches_parts(sc: Scenario, plug: Plug, sp: SurfacePair) -> tuple:
    """Every input of a pair's jaw patches: the key path and file names (named in the
    patches and their errors), the contents of the plug mesh and the patch files, the
    unit scale and the face indices."""
    def faces(f):
        return None if f is None else tuple(int(x) for x in f)

    jaws = tuple((None if f is None else str(f), disk_cache.file_part(f))
                 for f in (sp.jaw_a, sp.jaw_b))
    return (_patch_key(sc, plug, sp)[0], _plug_mesh_parts(plug), jaws,
            faces(sp.jaw_a_faces), faces(sp.jaw_b_faces))


def disk_patches_key(sc: Scenario, plug: Plug, sp: SurfacePair) -> str | None:
    """Key of a pair's checked jaw patches in the persistent cache."""
    return disk_cache.entry_key("patches", _patches_parts(sc, plug, sp))


def disk_model_key(sc: Scenario, plug: Plug, sp: SurfacePair) -> str | None:
    """Key of a pair's contact model in the persistent cache: the patches' inputs and
    every setting :meth:`solver.contact.SurfacePairModel.build` is given."""
    s = sc.settings
    axis = None if sp.grasp_axis is None else tuple(float(v) for v in sp.grasp_axis)
    settings = (sp.name, axis, tuple(float(v) for v in pair_friction(sc, sp)), s.pressure,
                int(s.twists), int(s.ls_vertices),
                None if s.element_size is None else float(s.element_size))
    return disk_cache.entry_key("model", (_patches_parts(sc, plug, sp), settings))


def _patch_key(sc: Scenario, plug: Plug, sp: SurfacePair) -> tuple:
    """The jaw-patch cache key of a pair: its key path, then every input of its patches."""
    where = f"plugs[{sc.plugs.index(plug)}].surface_pairs[{plug.surface_pairs.index(sp)}]"
    return (where, _file_key(plug.mesh), plug.mesh_scale, _file_key(sp.jaw_a),
            _file_key(sp.jaw_b), sp.jaw_a_faces, sp.jaw_b_faces)


def _patches_cached(sc: Scenario, plug: Plug, sp: SurfacePair) -> bool:
    """Whether :func:`load_pair_patches` has the pair's patches without the plug mesh (the
    geometry check of the same run read them)."""
    with _MODELS_LOCK:
        return _patch_key(sc, plug, sp) in _PATCHES


def _load_pair_patches(plug: Plug, sp: SurfacePair, where: str, i: int, mesh) -> list:
    from solver.contact import Patch, load_mesh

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


# ------------------------------------------------------------------------------ stages
def _check(cancel: CancelFn | None) -> None:
    if cancel is not None and cancel():
        raise Cancelled()


def _clamped(progress: ProgressFn | None) -> ProgressFn | None:
    if progress is None:
        return None
    return lambda f, m: progress(min(max(float(f), 0.0), 1.0), m)


def prepare(sc: Scenario, *, progress: ProgressFn | None = None,
            cancel: CancelFn | None = None, method: str | None = None,
            disk: disk_cache.DiskCache | None = None) -> Prepared:
    """Trajectories and clamp poses per cable, contact models per (plug, surface pair).

    ``progress``: contact models built of their total; ``method``: the contact method
    :func:`solve_cable` uses (default the scenario's); ``disk``: the persistent cache of
    contact data to use (:mod:`solver.cache`; default none).
    """
    t0 = time.perf_counter()
    sc = resolve_mesh_defaults(sc, disk)
    plans = _plans(sc, cancel)
    return _prepare(sc, plans, time.perf_counter() - t0, _clamped(progress), cancel, method,
                    disk)


def resolve_mesh_defaults(sc: Scenario, disk: disk_cache.DiskCache | None = None
                          ) -> Scenario:
    """``sc`` with what parsing leaves to the meshes filled in: each plug's default CCI
    (SPEC section 3: on the plug axis at the back face, z = the mesh's lowest z) and, for a
    plug with a mass, its default centre of mass (SPEC 7.2: the mesh's, of its volume when
    closed, else of its surface). Reads only the meshes of plugs that need it (not even
    those when their facts are in ``disk``, :func:`plug_mesh_facts`); returns ``sc``
    itself when none does."""
    plugs = []
    for i, plug in enumerate(sc.plugs):
        need_com = bool(plug.mass) and plug.center_of_mass is None
        if plug.cci is None or need_com:
            facts = plug_mesh_facts(disk, plug, sc.path, f"plugs[{i}].mesh", com=need_com)[0]
            if plug.cci is None:
                plug = dataclasses.replace(plug, cci=default_cci(facts["lo"][2]))
            if need_com:
                plug = dataclasses.replace(plug, center_of_mass=facts["com"])
        plugs.append(plug)
    if all(a is b for a, b in zip(plugs, sc.plugs, strict=True)):
        return sc
    return dataclasses.replace(sc, plugs=tuple(plugs))


def load_plug_mesh(plug: Plug, file, field_: str):
    """A plug's mesh (metres, EC frame); errors name ``file`` and ``field_``."""
    from solver.contact import load_mesh

    try:
        return load_mesh(plug.mesh, plug.mesh_scale, field=field_)
    except InputError as exc:
        raise exc.with_context(file=file, field=field_) from None


def plug_mesh_facts(disk: disk_cache.DiskCache | None, plug: Plug, file, field_: str, *,
                    com: bool = False) -> tuple[dict, object | None]:
    """What the check and the mesh defaults need of a plug mesh, and the mesh if it was
    loaded for it (None when the facts came from ``disk``, the persistent cache): a dict
    of ``triangles``, ``lo`` / ``hi`` (bounds, m, EC frame), ``watertight``, ``dropped``
    (zero-area triangles removed by :func:`solver.contact.load_mesh`) and ``com`` (the
    default centre of mass, m, EC frame; computed when ``com`` is asked, else maybe None).
    Errors of the mesh name ``file`` and ``field_``."""
    key = None if disk is None else plug_facts_key(plug)
    facts = None if disk is None else disk.load("plug", key)
    if facts is not None and (not com or facts.get("com") is not None):
        return facts, None
    mesh = load_plug_mesh(plug, file, field_)
    facts = _mesh_facts(mesh, com or (facts or {}).get("com") is not None)
    if disk is not None:
        disk.store("plug", key, facts)
    return facts, mesh


def _mesh_facts(mesh, com: bool) -> dict:
    from solver.selection.loads import mesh_center_of_mass

    lo, hi = (tuple(float(v) for v in b) for b in mesh.bounds)
    return {"triangles": len(mesh.faces), "lo": lo, "hi": hi,
            "watertight": bool(mesh.is_watertight),
            "dropped": int(mesh.metadata.get("dropped_degenerate_faces", 0)),
            "com": mesh_center_of_mass(mesh) if com else None}


def hanging_plug_load(sc: Scenario, cable: Cable) -> tuple[float, np.ndarray] | None:
    """Plug B of a cable whose end B is free (``end_b = "free"`` with ``plug_b``) as a dead
    load on the rod's end: (mass kg, centre of mass offset c (m) from the cable end in the
    rod's material frame at s = L), else None. ``sc`` must have its mesh defaults resolved
    (:func:`resolve_mesh_defaults`: the CCI and the centre of mass).

    Frames (SPEC section 3): the plug's CCI frame sits on the cable end, the rod's material
    frame there is ``R_N = R_CCI_B Rot_x(pi)`` (d1 = x, d2 = -y, d3 = -z of CCI_B, so d3
    points from the cable into the plug). With the CCI pose (R_cci, p_cci) in the EC frame
    and the centre of mass c_EC (EC frame): ``c_CCI = R_cci^T (c_EC - p_cci)`` and
    ``c = Rot_x(pi) c_CCI = (c_x, -c_y, -c_z)``; the weight m g acts at ``x_N + R_N c``."""
    if not cable.free_end_b or cable.plug_b is None:
        return None
    plug = sc.plug(cable.plug_b)
    if not plug.mass or plug.center_of_mass is None:
        raise InputError("plug on a free end B needs its mass and centre of mass "
                         "(resolve_mesh_defaults)", field=f"cable {cable.name!r}.plug_b")
    cci = plug.cci_pose()
    c_cci = cci.rotation.T @ (np.asarray(plug.center_of_mass, float) - cci.position)
    return float(plug.mass), ROT_X_PI.rotation.T @ c_cci


def hanging_plug_pose(sc: Scenario, cable: Cable, sol) -> Pose | None:
    """World pose of the EC frame of plug B dangling on a free end B at the rod solution
    ``sol`` (:class:`solver.rod.WaypointSolution`), None without such a plug or solution.
    The rod's end node frame (x_N, R_N) is ``CCI_B Rot_x(pi)`` (SPEC section 3), so
    ``EC_B = (x_N, R_N) Rot_x(pi) CCI^-1`` (for drawing plug B where it hangs)."""
    if not cable.free_end_b or cable.plug_b is None or sol is None or not sol.converged \
            or sol.node_frames is None:
        return None
    end = Pose(sol.node_frames[-1], sol.centerline[-1])
    return end @ ROT_X_PI @ sc.plug(cable.plug_b).cci_pose().inverse()


def plug_weight(sc: Scenario, plug: Plug, poses_ec: dict[str, list[Pose]] | None,
                gripper: str) -> np.ndarray | None:
    """The plug's weight m·g at its centre of mass per waypoint, (N, 6) on the plug in the
    EC frame (N, N·m; SPEC 7.3), or None without a mass, gravity or known plug poses."""
    g_world = np.asarray(sc.settings.gravity, float)
    if not plug.mass or not np.any(g_world) or poses_ec is None:
        return None
    from solver.selection.loads import weight_wrench

    return np.array([weight_wrench(plug.mass, plug.center_of_mass, g_world, pose)
                     for pose in poses_ec[gripper]])


def _plans(sc: Scenario, cancel: CancelFn | None) -> dict[str, CablePlan]:
    plans: dict[str, CablePlan] = {}
    for cable in sc.cables:
        _check(cancel)
        plans[cable.name] = plan_cable(sc, cable)
    return plans


def _prepare(sc: Scenario, plans: dict[str, CablePlan], t_plans: float,
             progress: ProgressFn | None, cancel: CancelFn | None,
             method: str | None, disk: disk_cache.DiskCache | None = None) -> Prepared:
    def model_progress(done: int, total: int) -> None:
        if progress:
            progress(done / total, f"contact model {done}/{total}")

    if progress:
        progress(0.0, "building contact models")
    t0 = time.perf_counter()
    models = build_pair_models(sc, model_progress, cancel, disk=disk)
    return Prepared(sc, method or sc.settings.contact_method, plans, models,
                    {"trajectories_s": t_plans, "contact_models_s": time.perf_counter() - t0},
                    input_hashes(sc))


def solve_cable(prepared: Prepared, cable: str | Cable, *, progress: ProgressFn | None = None,
                cancel: CancelFn | None = None, method: str | None = None,
                six_dls: bool = True) -> CableResult:
    """Rod statics along the cable's trajectory and the required grasp forces.

    ``cable``: a name of the prepared scenario, or a :class:`Cable` (e.g. with edited
    parameters). ``six_dls=False`` skips the paper's 6DLS companion (``forces_6dls`` stay
    NaN; for searches that only need the selected method). Progress: rod waypoints solved
    plus grasp-force evaluations made, of their total for this cable.
    """
    return _grasp_stage(_rod_stage(prepared, cable, progress, cancel, method, six_dls))


@dataclass
class _RodStage:
    """A cable after its rod statics, before its grasp forces (the two halves of
    :func:`solve_cable`; :func:`run_study` overlaps one cable's grasp forces with the next
    cable's rod)."""

    prepared: Prepared
    plan: CablePlan
    method: str
    six_dls: bool
    cancel: CancelFn | None
    step: Callable[[int, str], None]
    rod: list | None
    check: object | None
    wrench_cci: dict[str, np.ndarray]
    status: list[str]
    timings: dict[str, float]


def _rod_stage(prepared: Prepared, cable: str | Cable, progress: ProgressFn | None,
               cancel: CancelFn | None, method: str | None, six_dls: bool) -> _RodStage:
    """The first half of :func:`solve_cable`: the cable wrenches (CCI frame) per gripper
    from the rod along the trajectory, or from the wrench table."""
    progress = _clamped(progress)
    plan = prepared.plan(cable)
    cab = plan.cable
    sc = prepared.scenario
    method = method or prepared.method
    n = _plan_size(plan)[0]
    total = max(_plan_units(sc, plan, _evaluations(method, six_dls)), 1)
    done = [0]

    def step(units: int, msg: str) -> None:
        done[0] += units
        if progress:
            progress(done[0] / total, f"{cab.name}: {msg}")

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    rod = check = None
    wrench_cci: dict[str, np.ndarray] = {}
    if plan.clamps is not None:
        rod = _solve_rod(sc, cab, plan, step, cancel)
        for g in cab.grippers:
            cci = cci_in_ec(sc.plug(cab.plug_a if g == "a" else cab.plug_b))
            rows = []
            for k, sol in enumerate(rod):
                w = sol.wrench_a if g == "a" else sol.wrench_b
                if not sol.converged or w is None:
                    rows.append(np.full(6, np.nan))
                else:
                    rows.append(world_to_cci(w, plan.poses_ec[g][k] @ cci))
            wrench_cci[g] = np.array(rows)
        status = [waypoint_status(s, cab.parameters["EA"]) for s in rod]
        if sc.settings.verify:
            from solver.verify import check_discretisation

            t_v = time.perf_counter()
            check = check_discretisation(
                cab, sc.settings.elements, rod,
                lambda n_el, options, step_: _solve_rod(sc, cab, plan, step_, cancel,
                                                        elements=n_el, options=options),
                step)
            status = check.merged_status(status)
            timings["verify_s"] = time.perf_counter() - t_v
    else:
        for g in GRIPPERS:
            if any(k[1] == g for k in plan.table):
                wrench_cci[g] = np.array([plan.table[(i + 1, g)] for i in range(n)])
        status = [OK] * n
    timings["rod_s"] = time.perf_counter() - t0
    return _RodStage(prepared, plan, method, six_dls, cancel, step, rod, check, wrench_cci,
                     status, timings)


def _grasp_stage(stage: _RodStage) -> CableResult:
    """The second half of :func:`solve_cable`: the required grasp forces of every surface
    pair at each gripper for the stage's cable wrenches (+ plug weight, mating wrench)."""
    plan, cancel, method = stage.plan, stage.cancel, stage.method
    cab = plan.cable
    sc = stage.prepared.scenario
    per_wrench = _evaluations(method, stage.six_dls)
    t1 = time.perf_counter()
    grippers: dict[str, GripperResult] = {}
    for g, W in stage.wrench_cci.items():
        _check(cancel)
        plug_name = cab.plug_a if g == "a" else cab.plug_b
        plug = sc.plug(plug_name)
        gr = GripperResult(g, plug_name, W, None, None)
        if plug is not None:
            cci = plug.cci_pose()
            gr.wrench_ec = transport_wrench(cci, W)
            mating = np.asarray(sc.settings.mating_wrench, float)
            gr.mating_cci = transport_wrench(cci.inverse(), mating)
            gr.weight_ec = plug_weight(sc, plug, plan.poses_ec, g)
            loads = gr.wrench_ec if gr.weight_ec is None else gr.wrench_ec + gr.weight_ec
            ext = np.vstack([loads, loads[-1] + mating, mating])
            for sp in _pairs(sc, cab, g):
                _check(cancel)
                model = _fresh(stage.prepared.pair_models[(plug.name, sp.name)])
                pf = _pair_forces(model, sp.name, ext, method, stage.status, stage.six_dls)
                gr.pairs.append(pf)
                stage.step(per_wrench * len(ext), f"grasp forces {g} / {sp.name}")
        grippers[g] = gr
    timings = dict(stage.timings, grasp_force_s=time.perf_counter() - t1)
    return CableResult(cab.name, _plan_size(plan)[0], None if plan.trajectory is None else
                       np.asarray(plan.trajectory.times, float), cab.trajectory_kind,
                       grippers, plan.poses_ec, stage.rod, plan.trajectory, stage.status,
                       timings, stage.check,
                       cab.plug_b if cab.free_end_b and stage.rod is not None else None)


def _fresh(model):
    """The model without the state earlier solves left (which moves the last digits), so
    that a cable's numbers do not depend on what was solved before: a re-run, a cached
    model, another process all give the same bytes. The stateless solvers are shared
    (:meth:`solver.contact.SurfacePairModel.fresh`): the exact solver's basis gauges are
    computed once per model, not once per cable."""
    return model.fresh()


def _pairs(sc: Scenario, cab: Cable, g: str) -> tuple[SurfacePair, ...]:
    plug = sc.plug(cab.plug_a if g == "a" else cab.plug_b)
    return () if plug is None else plug.surface_pairs


def _solve_rod(sc: Scenario, cab: Cable, plan: CablePlan, step, cancel, *,
               elements: int | None = None, options=None) -> list:
    """The rod along the plan's clamps; ``elements`` (default settings.elements) and
    ``options`` (a :class:`solver.rod.PathOptions`) for the discretisation check."""
    from solver.rod import RodProperties, solve_path

    p = cab.parameters
    props = RodProperties(EA=p["EA"], EI1=p["EI1"], EI2=p["EI2"], GJ=p["GJ"],
                          rho_L=p["rho_L"], length=cab.length)
    last = [0]

    def rod_progress(k: int, total: int) -> None:
        step(k - last[0], f"cable mechanics, waypoint {k}/{total}")
        last[0] = k

    ca, cb = plan.clamps
    # the phase is shown before the first waypoint, which on a fresh installation also
    # compiles the rod kernels (about a minute, once)
    step(0, f"cable mechanics, waypoint 0/{len(ca)}")
    # plug B dangling on a free end B: a tip body
    tip_mass, tip_offset = (hanging_plug_load(sc, cab) if cb is None else None) or (0.0, None)
    try:
        return solve_path(props, elements or sc.settings.elements, ca, cb,
                          gravity=sc.settings.gravity, progress=rod_progress, cancel=cancel,
                          options=options, tip_mass=tip_mass, tip_offset=tip_offset)
    except CableGraspError:
        raise
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
        # numerical breakdown inside the rod solver: the input was valid, the solve is not
        raise SolveError(f"cable mechanics failed: {exc}", cable=cab.name,
                         waypoint=min(last[0] + 1, len(ca))) from exc


def waypoint_status(sol, EA: float) -> str:
    """``"ok"`` or why a rod solution is outside the model's validity (SPEC 5).

    ``"overstretched"`` (end distance above the cable length, or axial strain N/EA above
    :data:`MAX_AXIAL_STRAIN`) followed by the rod solver's own status (not converged,
    snap-through, bifurcation, ...: :attr:`solver.rod.WaypointSolution.status`).
    """
    out = []
    if sol.converged:
        strain = 0.0
        if sol.section_forces is not None and sol.frames is not None:
            axial = np.einsum("ei,ei->e", sol.section_forces, sol.frames[:, :, 2])
            strain = float(np.abs(axial).max(initial=0.0)) / EA
        if sol.overstretch or strain > MAX_AXIAL_STRAIN:
            out.append("overstretched")
    elif sol.overstretch:
        out.append("overstretched")
    if sol.status != OK:
        out.append(sol.status)
    return "; ".join(out) if out else OK


def run_study(sc: Scenario, progress: ProgressFn | None = None, cancel: CancelFn | None = None,
              method: str | None = None, on_cable: Callable[[CableResult], None] | None = None,
              meanwhile: Callable[[], None] | None = None,
              disk: disk_cache.DiskCache | None = None) -> StudyResult:
    """Solve the whole study: :func:`prepare`, then :func:`solve_cable` for every cable.

    ``progress(fraction, message)``: fraction of the work units (contact models built,
    rod waypoints solved, grasp-force evaluations made) done; ``cancel()`` → True stops
    with :class:`~solver.errors.Cancelled`. ``on_cable(result)`` is called with each
    cable's result as soon as it is solved, in the cables' order (from the thread that
    solved it; it must not raise). ``meanwhile()`` is called once in this thread when it
    has solved the last cable's rod while the grasp forces are still being solved beside
    it (:func:`study_threads` = 2), e.g. to import what the outputs need. ``disk``: the
    persistent cache of contact data (:mod:`solver.cache`; default none).
    """
    progress = _clamped(progress)
    t0 = time.perf_counter()
    sc = resolve_mesh_defaults(sc, disk)
    plans = _plans(sc, cancel)
    t_plans = time.perf_counter() - t0
    to_build = sum(model_key(sc, p, sp) not in _MODELS for p, sp in _used_pairs(sc))
    per_wrench = _evaluations(method or sc.settings.contact_method, True)
    parts = _ProgressParts(progress, [to_build] + [_plan_units(sc, plans[c.name], per_wrench)
                                                   for c in sc.cables])
    prep, results = _solve_cables(
        lambda: _prepare(sc, plans, t_plans, parts.part(0), cancel, method, disk),
        Prepared(sc, method or sc.settings.contact_method, plans, {}),
        [c.name for c in sc.cables], parts, cancel, on_cable, meanwhile)
    timings = dict(prep.timings)
    timings["rod_s"] = sum(c.timings["rod_s"] for c in results)
    timings["grasp_force_s"] = sum(c.timings["grasp_force_s"] for c in results)
    timings["total_s"] = time.perf_counter() - t0
    if progress:
        progress(1.0, "done")
    return StudyResult(sc, prep.method, results, prep.pair_models, timings, prep.inputs)


class _ProgressParts:
    """One progress of several parts that may advance at the same time (from two
    threads): part i reports the fraction of its ``units[i]`` work units done, the whole
    reports the sum of all parts' units done of their total (so it never goes back)."""

    def __init__(self, progress: ProgressFn | None, units: list[int]) -> None:
        self._progress = progress
        self._units = units
        self._done = [0.0] * len(units)
        self._total = max(sum(units), 1)
        self._lock = threading.Lock()

    def part(self, i: int) -> ProgressFn | None:
        if self._progress is None:
            return None

        def report(fraction: float, message: str) -> None:
            with self._lock:  # reported inside, so that two threads never go back
                self._done[i] = max(self._done[i], fraction * self._units[i])
                self._progress(sum(self._done) / self._total, message)

        return report


def study_threads() -> int:
    """Threads :func:`run_study` solves in: 2 (one cable's grasp forces beside the next
    cable's rod) on a machine with two cores or more, else 1; :data:`THREADS_ENV` = 1 or 2
    sets it. The second thread costs no extra CPU time: the same work, overlapped."""
    wanted = os.environ.get(THREADS_ENV, "").strip()
    if wanted:
        if wanted not in ("1", "2"):
            raise InputError(f"expected 1 or 2 threads, got {wanted!r}", field=THREADS_ENV)
        return int(wanted)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else \
        (os.cpu_count() or 1)
    return 2 if cores >= 2 else 1


def _solve_cables(prepare_: Callable[[], Prepared], rod_only: Prepared, cables: list[str],
                  parts: _ProgressParts, cancel: CancelFn | None,
                  on_cable: Callable[[CableResult], None] | None = None,
                  meanwhile: Callable[[], None] | None = None
                  ) -> tuple[Prepared, list[CableResult]]:
    """The contact models (``prepare_()``), then :func:`solve_cable` of each cable, in order.

    With :func:`study_threads` = 2 a worker thread builds the contact models while this
    thread solves the first cable's rod (which does not need them: ``rod_only`` is the
    study without models), then solves each cable's grasp forces, in order, while this
    thread goes on with the next cables' rods (it never waits for a grasp stage). The
    compiled kernels and numpy's large array operations release the GIL, so on two cores
    they run beside each other.

    The results are those of the sequential order: each stage depends only on its own
    inputs (a cable's models are fresh copies, :func:`_fresh`), and the worker runs one
    task at a time, in submission order. An error is the one the sequential order meets
    first (the models' before any cable's, a cable's grasp forces' before the next
    cable's rod). ``meanwhile()`` runs here while the worker solves the remaining grasp forces.
    """
    from concurrent.futures import ThreadPoolExecutor

    def done(result: CableResult) -> CableResult:
        if on_cable is not None:
            on_cable(result)
        return result

    if study_threads() == 1:
        prep = prepare_()
        out = []
        for i, name in enumerate(cables):
            _check(cancel)
            out.append(done(solve_cable(prep, name, progress=parts.part(i + 1),
                                        cancel=cancel)))
        return prep, out

    def grasp(stage: _RodStage) -> CableResult:
        # the worker runs the models' task before this one: its result is there
        stage = dataclasses.replace(stage, prepared=models.result())
        return done(_grasp_stage(stage))

    grasps: list = []  # the grasp-force tasks, in cable order
    with ThreadPoolExecutor(1, thread_name_prefix="cablegrasp-grasp-forces") as pool:
        models = pool.submit(prepare_)
        try:
            for i, name in enumerate(cables):
                _check(cancel)
                _raise_first_failure([models, *grasps], finished_only=True)
                stage = _rod_stage(rod_only, name, parts.part(i + 1), cancel, None, True)
                grasps.append(pool.submit(grasp, stage))
            if meanwhile is not None:
                meanwhile()
            results = [task.result() for task in grasps]
            prep = models.result()
        except BaseException:
            # every task submitted comes before this error in the sequential order
            _raise_first_failure([models, *grasps])
            raise
    return prep, results


def _raise_first_failure(tasks: list, finished_only: bool = False) -> None:
    """Raise the error of the first of ``tasks`` (futures, in the sequential order) that
    failed, waiting for each in turn; with ``finished_only``, stop at the first one still
    running (an error after it may not be the first)."""
    for task in tasks:
        if finished_only and not task.done():
            return
        failed = task.exception()
        if failed is not None:
            raise failed from None


def _evaluations(method: str, six_dls: bool) -> int:
    """Grasp-force evaluations per external wrench: the method, plus the 6DLS companion."""
    return 2 if six_dls and method != "lp" else 1


def _plan_units(sc: Scenario, plan: CablePlan, per_wrench: int = 2) -> int:
    """Work units of a cable: rod waypoints plus grasp-force evaluations (N + 2 wrenches
    per surface pair)."""
    n, rod = _plan_size(plan)
    pairs = sum(len(_pairs(sc, plan.cable, g)) for g in plan.cable.grippers)
    if sc.settings.verify:
        rod *= 2  # the discretisation check solves every rod waypoint again
    return rod + pairs * per_wrench * (n + 2)


def _plan_size(plan: CablePlan) -> tuple[int, int]:
    """(waypoints, rod waypoints to solve)."""
    if plan.clamps is not None:
        return len(plan.clamps[0]), len(plan.clamps[0])
    return max(k[0] for k in plan.table), 0


def _pair_forces(model, name: str, ext: np.ndarray, method: str,
                 status: list[str], six_dls: bool = True) -> PairForces:
    """Forces for rows of external wrenches (EC frame): N waypoints, N+1*, mating-only.

    Besides the selected method, the paper's 6DLS route (LP over the ellipsoid vertices,
    equal to the hull) is evaluated (unless ``six_dls`` is False) so that its deviation
    can be reported. ``status``: the rod's status per waypoint (N).
    """
    forces = np.full(len(ext), np.nan)
    forces_6dls = np.full(len(ext), np.nan)
    reasons = ["cable wrench not available (rod solution did not converge)"] * len(ext)
    ok = np.flatnonzero(np.all(np.isfinite(ext), axis=1))
    # along a trajectory the wrenches change gradually: solve them as a warm-started sequence
    for k, r in zip(ok, model.required_force_results(ext[ok], method), strict=True):
        forces[k] = r.force
        reasons[k] = r.reason
    if method == "lp":
        forces_6dls[ok] = forces[ok]
    elif six_dls:
        forces_6dls[ok] = model.required_forces(ext[ok], "lp")
    rows = [*status, status[-1], OK]  # N waypoints, N+1* (rests on N), mating-only
    pair_status = []
    for k, st in enumerate(rows):
        if st == OK and math.isnan(forces[k]):
            st = reasons[k] or "contact solve failed"
        pair_status.append(st)
    return PairForces(name, forces[:-1], float(forces[-1]), forces_6dls[:-1],
                      float(forces_6dls[-1]), reasons, pair_status)
