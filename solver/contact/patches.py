"""Surface patches: the triangulated part of the plug surface a jaw touches.

A :class:`Patch` holds vertices (n, 3) in metres and faces (m, 3) in the EC frame; the
winding of every face gives the OUTWARD normal of the plug surface (the jaw presses
against it, i.e. along the inward normal −n).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from solver.contact.mesh import clean_mesh, closest_points, load_mesh, trimesh_module
from solver.errors import InputError

if TYPE_CHECKING:
    import trimesh


@dataclass(frozen=True)
class Patch:
    """A triangulated contact patch on the plug (metres, EC frame, outward plug normals)."""

    vertices: np.ndarray
    faces: np.ndarray
    field: str = "patch"
    source: str | None = None
    notes: tuple[str, ...] = ()

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_arrays(cls, vertices: np.ndarray, faces: np.ndarray, field: str = "patch",
                    source: str | None = None) -> Patch:
        """Patch from raw arrays (metres); checks it (see :meth:`check`)."""
        mesh = trimesh_module().Trimesh(vertices=np.asarray(vertices, float),
                                        faces=np.asarray(faces, np.int64), process=False)
        mesh = clean_mesh(mesh, file=source, field=field)
        patch = cls(np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64),
                    field=field, source=source)
        patch.check()
        return patch

    @classmethod
    def from_file(cls, path: str | Path, unit_scale: float, field: str = "patch",
                  plug: trimesh.Trimesh | None = None) -> Patch:
        """Patch from a mesh file holding just the patch triangles.

        ``unit_scale``: metres per file unit. With ``plug`` given, the patch is checked to
        lie on the plug surface and oriented like it (see :meth:`on_plug`).
        """
        mesh = load_mesh(path, unit_scale, field=field)
        patch = cls(np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64),
                    field=field, source=str(path))
        patch.check()
        return patch.on_plug(plug) if plug is not None else patch

    @classmethod
    def from_faces(cls, mesh: trimesh.Trimesh, face_indices, field: str = "patch") -> Patch:
        """Patch from indices of faces of the (already loaded, metric) plug mesh."""
        idx = np.asarray(face_indices)
        if idx.size == 0:
            raise InputError("empty list of face indices", field=field)
        if not np.issubdtype(idx.dtype, np.integer):
            if not np.all(np.equal(np.mod(idx, 1), 0)):
                raise InputError("face indices must be integers", field=field)
            idx = idx.astype(np.int64)
        idx = idx.ravel()
        nf = len(mesh.faces)
        bad = idx[(idx < 0) | (idx >= nf)]
        if bad.size:
            raise InputError(f"face index {int(bad[0])} out of range (plug mesh has {nf} "
                             "faces, indices start at 0)", field=field)
        if len(np.unique(idx)) != len(idx):
            raise InputError("duplicate face indices", field=field)
        sub = np.asarray(mesh.faces)[idx]
        used, inv = np.unique(sub.ravel(), return_inverse=True)
        verts = np.asarray(mesh.vertices, float)[used]
        return cls.from_arrays(verts, inv.reshape(-1, 3), field=field)

    # ------------------------------------------------------------------ geometry
    @property
    def n_elements(self) -> int:
        return int(len(self.faces))

    def _corners(self) -> np.ndarray:
        return self.vertices[self.faces]

    @property
    def centroids(self) -> np.ndarray:
        """Element centroids (m, 3), metres."""
        return self._corners().mean(axis=1)

    @functools.cached_property
    def area_vectors(self) -> np.ndarray:
        """Area vectors (m, 3), m², along the outward normals; read-only, computed once
        (the checks, the grasp axis and the jaw model ask for them ~9 times per patch)."""
        c = self._corners()
        av = 0.5 * np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
        av.flags.writeable = False
        return av

    @property
    def areas(self) -> np.ndarray:
        """Element areas (m,), m²."""
        return np.linalg.norm(self.area_vectors, axis=1)

    @property
    def normals(self) -> np.ndarray:
        """Unit outward plug normals per element (m, 3)."""
        av = self.area_vectors
        return av / np.linalg.norm(av, axis=1, keepdims=True)

    @property
    def area(self) -> float:
        return float(self.areas.sum())

    @property
    def max_edge(self) -> float:
        c = self._corners()
        e = np.linalg.norm(c - np.roll(c, 1, axis=1), axis=2)
        return float(e.max())

    def mean_inward_normal(self) -> np.ndarray:
        """Unit area-weighted mean of the inward normals (−n), the jaw's push direction."""
        m = -self.area_vectors.sum(axis=0)
        nm = np.linalg.norm(m)
        if nm <= 1e-12 * self.area:
            raise InputError("the patch normals cancel (closed or folded surface); a jaw "
                             "patch must face one side", field=self.field)
        return m / nm

    # ------------------------------------------------------------------ checks
    def check(self) -> None:
        """Raise :class:`InputError` for an empty, degenerate or inconsistently wound patch."""
        if self.n_elements == 0:
            raise InputError("patch has no triangles", file=self.source, field=self.field)
        areas = self.areas
        size = float(np.ptp(self.vertices, axis=0).max())
        if size <= 0 or areas.sum() <= (1e-8 * size) ** 2:
            raise InputError("patch is degenerate (zero area)", file=self.source,
                             field=self.field)
        if np.any(areas <= (1e-10 * size) ** 2):
            raise InputError("patch has degenerate (zero-area) triangles", file=self.source,
                             field=self.field)
        # winding consistency: each interior edge traversed once in each direction
        f = self.faces
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        _, inv, counts = np.unique(_edge_keys(e), return_inverse=True, return_counts=True)
        if np.any(counts > 2):
            raise InputError("patch is non-manifold (an edge shared by more than two "
                             "triangles)", file=self.source, field=self.field)
        forward = (e[:, 0] < e[:, 1]).astype(int)
        fwd_sum = np.bincount(inv, weights=forward, minlength=len(counts))
        interior = counts == 2
        if np.any(fwd_sum[interior] != 1):
            raise InputError("inconsistent normals: neighbouring triangles of the patch are "
                             "wound in opposite directions", file=self.source,
                             field=self.field)

    def on_plug(self, plug: trimesh.Trimesh, tol: float | None = None) -> Patch:
        """Check that the patch lies on ``plug`` and orient it like the plug surface.

        ``tol`` (m): allowed distance of patch points from the plug surface (default 1 % of
        the patch size, at least 1 µm). A patch wound opposite to the plug is flipped; one
        whose normals disagree with the plug in places raises :class:`InputError`.
        """
        size = float(np.linalg.norm(np.ptp(self.vertices, axis=0)))
        tol = max(0.01 * size, 1e-6) if tol is None else tol
        pts = np.concatenate([self.vertices, self.centroids])
        _, dist, tri = closest_points(plug, pts)
        worst = float(dist.max())
        if worst > tol:
            raise InputError(f"patch does not lie on the plug mesh (a point is {worst * 1e3:.3g}"
                             f" mm from its surface, tolerance {tol * 1e3:.3g} mm)",
                             file=self.source, field=self.field)
        nv = len(self.vertices)
        plug_n = np.asarray(plug.face_normals)[tri[nv:]]
        agree = np.einsum("ij,ij->i", plug_n, self.normals)
        w = self.areas
        pos = float(w[agree > 0.2].sum())
        neg = float(w[agree < -0.2].sum())
        total = float(w.sum())
        if pos >= 0.98 * total:
            return self
        if neg >= 0.98 * total:
            return Patch(self.vertices, self.faces[:, ::-1].copy(), field=self.field,
                         source=self.source, notes=self.notes + ("flipped to plug normals",))
        raise InputError("inconsistent normals: the patch normals do not follow the plug "
                         "surface (patch crosses edges or is wound inconsistently)",
                         file=self.source, field=self.field)

    # ------------------------------------------------------------------ refinement
    def refined(self, max_edge_m: float) -> Patch:
        """Subdivide (at edge midpoints, geometry unchanged) until every edge ≤ max_edge_m."""
        if not max_edge_m > 0:
            raise InputError(f"element size must be positive, got {max_edge_m!r}",
                             field=self.field)
        if self.max_edge <= max_edge_m:
            return self
        trimesh = trimesh_module()
        v, f = trimesh.remesh.subdivide_to_size(self.vertices, self.faces, max_edge=max_edge_m,
                                                max_iter=40)
        mesh = trimesh.Trimesh(vertices=v, faces=f, process=True)
        return Patch(np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64),
                     field=self.field, source=self.source, notes=self.notes)

    def transformed(self, rotation: np.ndarray, translation: np.ndarray) -> Patch:
        """Patch moved rigidly: x' = R x + p."""
        v = self.vertices @ np.asarray(rotation, float).T + np.asarray(translation, float)
        return Patch(v, self.faces.copy(), field=self.field, source=self.source,
                     notes=self.notes)


def _edge_keys(edges: np.ndarray) -> np.ndarray:
    """One integer per undirected edge (k, 2) of vertex ids, equal for equal vertex pairs
    (a 1-D :func:`numpy.unique` is several times faster than one over rows)."""
    edges = np.asarray(edges, np.int64)  # span² must not overflow a narrower dtype
    lo, hi = edges.min(axis=1), edges.max(axis=1)
    base = int(edges.min())
    span = int(edges.max()) - base + 1
    return (lo - base) * span + (hi - base)
