"""Mesh helpers shared by the 3-D views: loading (solver.contact.load_mesh), conversion to
pyvista, and the smooth-region growing used by face selection (pure geometry)."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyvista as pv

from solver.frames import Pose

if TYPE_CHECKING:  # trimesh loads in ~1 s: only when a mesh is read
    import trimesh


def load_metric_mesh(path: Path, unit_scale: float) -> trimesh.Trimesh:
    """The mesh in metres exactly as the solver sees it (face indices match)."""
    from solver.contact import load_mesh

    return load_mesh(path, unit_scale)


def to_polydata(mesh: trimesh.Trimesh) -> pv.PolyData:
    """A pyvista surface with the same vertices and faces (cell i = face i)."""
    faces = np.asarray(mesh.faces, dtype=np.int64)
    cells = np.hstack([np.full((len(faces), 1), 3, dtype=np.int64), faces]).ravel()
    return pv.PolyData(np.asarray(mesh.vertices, float), cells)


def pose_matrix(pose: Pose) -> np.ndarray:
    """4×4 homogeneous matrix of a pose."""
    m = np.eye(4)
    m[:3, :3] = pose.rotation
    m[:3, 3] = pose.position
    return m


GROW_MODES = ("flat", "curved")


@dataclass(frozen=True)
class GrowRule:
    """How a click grows a selection from the seed face (angles in degrees).

    ``flat``: faces joined across edges whose two normals differ by at most
    ``neighbour_deg`` AND whose normal differs from the seed's by at most ``seed_deg``
    (so a flat side stops at its fillet: a fillet of 8 facets per 90° starts 5.6° off;
    3° still tolerates the draft angle of a moulded side).
    ``curved``: faces joined the same way whose normals stay within ``band_deg`` of the
    plane normal to the surface axis (estimated from the faces around the seed) and within
    ``sweep_deg`` of the seed normal (90° = half a cylinder).
    """

    neighbour_deg: float = 20.0
    seed_deg: float = 3.0
    mode: str = "flat"
    band_deg: float = 5.0
    sweep_deg: float = 90.0


AXIS_PROBE_DEG = 30.0  # faces this close to the seed normal estimate a curved axis


class FaceGraph:
    """Edge adjacency of a mesh's faces with the angle across each edge (built once)."""

    def __init__(self, mesh: trimesh.Trimesh) -> None:
        self.normals = np.asarray(mesh.face_normals, float)
        self.areas = np.asarray(mesh.area_faces, float)
        n = len(self.normals)
        adj = np.asarray(mesh.face_adjacency, dtype=np.int64).reshape(-1, 2)
        angles = np.degrees(np.asarray(mesh.face_adjacency_angles, float))
        order = np.argsort(np.concatenate([adj[:, 0], adj[:, 1]]), kind="stable")
        both = np.concatenate([adj[:, 1], adj[:, 0]])[order]
        both_angles = np.concatenate([angles, angles])[order]
        counts = np.bincount(np.concatenate([adj[:, 0], adj[:, 1]]), minlength=n)
        self._start = np.concatenate([[0], np.cumsum(counts)])
        self._nbr = both
        self._angle = both_angles

    @property
    def n_faces(self) -> int:
        return len(self.normals)

    def grow(self, seed: int, neighbour_deg: float, accept: np.ndarray) -> set[int]:
        """Faces reachable from ``seed`` over edges of at most ``neighbour_deg`` through
        faces where ``accept`` (bool per face) is true."""
        if not 0 <= seed < self.n_faces:
            return set()
        smooth = self._angle <= neighbour_deg + 1e-6
        seen = {seed}
        todo = deque([seed])
        while todo:
            f = todo.popleft()
            lo, hi = self._start[f], self._start[f + 1]
            for g, ok in zip(self._nbr[lo:hi].tolist(), smooth[lo:hi].tolist(), strict=True):
                if ok and g not in seen and accept[g]:
                    seen.add(g)
                    todo.append(g)
        return seen

    def deviation_deg(self, normal) -> np.ndarray:
        """Angle (degrees) between every face normal and ``normal``."""
        v = np.asarray(normal, float)
        v = v / np.linalg.norm(v)
        return np.degrees(np.arccos(np.clip(self.normals @ v, -1.0, 1.0)))

    def curved_axis(self, seed: int, neighbour_deg: float) -> np.ndarray | None:
        """Axis of a curved surface at ``seed``: the direction the normals of the faces
        around it are most nearly perpendicular to; None where the surface is flat."""
        near = self.grow(seed, neighbour_deg, self.deviation_deg(self.normals[seed])
                         <= AXIS_PROBE_DEG)
        idx = np.fromiter(near, int)
        nrm = self.normals[idx]
        m = (nrm * self.areas[idx, None]).T @ nrm
        w, v = np.linalg.eigh(m)
        if w[1] < 1e-3 * w[2]:  # normals along one direction only: flat
            return None
        return v[:, 0]

    def region(self, seed: int, rule: GrowRule) -> set[int]:
        """The smooth region around ``seed`` under ``rule``."""
        if not 0 <= seed < self.n_faces:
            return set()
        dev = self.deviation_deg(self.normals[seed])
        if rule.mode == "curved":
            axis = self.curved_axis(seed, rule.neighbour_deg)
            if axis is not None:
                off_plane = np.degrees(np.arcsin(np.clip(np.abs(self.normals @ axis), 0, 1)))
                accept = (off_plane <= rule.band_deg + 1e-6) & (dev <= rule.sweep_deg + 1e-6)
                return self.grow(seed, rule.neighbour_deg, accept)
        return self.grow(seed, rule.neighbour_deg, dev <= rule.seed_deg + 1e-6)

    def within(self, normal, theta_deg: float) -> set[int]:
        """All faces (connected or not) whose normal is within ``theta_deg`` of ``normal``."""
        return set(np.flatnonzero(self.deviation_deg(normal) <= theta_deg + 1e-6).tolist())


def grow_selection(mesh: trimesh.Trimesh, seed: int, max_angle_deg: float,
                   seed_angle_deg: float = 180.0) -> set[int]:
    """Faces reachable from ``seed`` across edges whose two faces' normals differ by at
    most ``max_angle_deg`` and whose normals differ from the seed's by at most
    ``seed_angle_deg``. 0° selects coplanar neighbours."""
    rule = GrowRule(neighbour_deg=max_angle_deg, seed_deg=seed_angle_deg)
    return FaceGraph(mesh).region(seed, rule)


def parse_face_list(text: str, n_faces: int) -> tuple[int, ...]:
    """Face indices from text such as ``"3, 7-9 12"`` (0-based, ranges inclusive).

    Raises ValueError naming the bad item."""
    out: set[int] = set()
    for item in text.replace(",", " ").split():
        lo, sep, hi = item.partition("-")
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise ValueError(f"{item!r} is not a face index or range like 3-7") from None
        if a > b or a < 0 or b >= n_faces:
            raise ValueError(f"{item!r}: faces are numbered 0 to {n_faces - 1}")
        out.update(range(a, b + 1))
    if not out:
        raise ValueError("no face index given")
    return tuple(sorted(out))


def compact_ranges(faces) -> str:
    """``"0-3, 7, 9-10"`` for a set of face indices (how the view lists them)."""
    fs = sorted(int(f) for f in faces)
    parts = []
    i = 0
    while i < len(fs):
        j = i
        while j + 1 < len(fs) and fs[j + 1] == fs[j] + 1:
            j += 1
        parts.append(str(fs[i]) if i == j else f"{fs[i]}-{fs[j]}")
        i = j + 1
    return ", ".join(parts)
