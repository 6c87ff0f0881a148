"""Mesh helpers shared by the 3-D views: loading (solver.contact.load_mesh), conversion to
pyvista, and the smooth-region growing used by face selection (pure geometry)."""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np
import pyvista as pv
import trimesh

from solver.frames import Pose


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


def grow_selection(mesh: trimesh.Trimesh, seed: int, max_angle_deg: float) -> set[int]:
    """Faces reachable from ``seed`` across edges whose two faces' normals differ by at
    most ``max_angle_deg`` (a smooth surface region). 0° selects coplanar neighbours."""
    n_faces = len(mesh.faces)
    if not 0 <= seed < n_faces:
        return set()
    adj = np.asarray(mesh.face_adjacency)
    if len(adj) == 0:
        return {seed}
    angles = np.degrees(np.asarray(mesh.face_adjacency_angles))
    ok = angles <= max_angle_deg + 1e-6
    neighbours: list[list[int]] = [[] for _ in range(n_faces)]
    for (a, b), good in zip(adj, ok, strict=True):
        if good:
            neighbours[a].append(int(b))
            neighbours[b].append(int(a))
    seen = {seed}
    todo = deque([seed])
    while todo:
        f = todo.popleft()
        for g in neighbours[f]:
            if g not in seen:
                seen.add(g)
                todo.append(g)
    return seen
