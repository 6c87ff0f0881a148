"""Loading plug and patch meshes (STL, OBJ, PLY; STEP when cascadio is importable).

All meshes are returned in metres, in the frame they were modelled in (the EC frame for
plug meshes and patch files). ``unit_scale`` is the factor from the file's length unit to
metres (``1e-3`` for a file in millimetres). STEP files declare their own length unit and
are converted to metres by the reader, so ``unit_scale`` does not apply to them.
"""

from __future__ import annotations

import hashlib
import importlib.util
import itertools
import sys
import threading
import types
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from solver.deferred import import_deferring
from solver.errors import InputError
from solver.formats import MESH_SUFFIXES, STEP_SUFFIXES

if TYPE_CHECKING:
    import trimesh


#: What trimesh imports with itself but CableGrasp's use of it never needs: module →
#: names trimesh binds from it at import time. Deferred (:mod:`solver.deferred`), they
#: cost nothing unless used: cascadio (OpenCASCADE, the STEP reader) 0.2-0.5 s CPU;
#: scipy.optimize (trimesh.nsphere, trimesh.bounds), networkx (trimesh.graph,
#: trimesh.base), scipy.ndimage (trimesh.voxel) and Pillow's image modules (trimesh.visual,
#: trimesh.path.raster) ~0.5 s together (`import solver.contact` 0.85 → 0.37 s CPU at load
#: 5.9, 1e7 loop 2.8 s); scipy.spatial and scipy.sparse (trimesh's nearest-point queries,
#: convex hulls, graphs, smoothing; with them SciPy's linear algebra, special functions and
#: rotations): trimesh's import 0.9-1.2 → 0.25-0.33 s CPU (load 2-4, loop 1.3-1.8 s);
#: numpy.lib.recfunctions (the edges of PLY files) with numpy.ma.mrecords. Loading,
#: merging, cleaning and measuring a mesh (bounds, watertightness, volume, centre of mass,
#: face areas and normals) and subdividing a patch use none of them; :func:`closest_points`
#: imports SciPy's k-d tree alone (:func:`kdtree_class`). A submodule comes after its
#: package (its stand-in is found through the package's).
_TRIMESH_LOCK = threading.Lock()
DEFERRED_IMPORTS: dict[str, tuple[str, ...]] = {
    "cascadio": (),
    "scipy.optimize": ("leastsq",),
    "scipy.ndimage": (),
    "scipy.spatial": ("cKDTree", "ConvexHull", "QhullError"),
    "scipy.sparse": ("coo_matrix", "csgraph", "eye"),
    "scipy.sparse.linalg": ("spsolve",),
    "networkx": ("Graph",),
    "numpy.lib.recfunctions": ("structured_to_unstructured", "unstructured_to_structured"),
    "PIL.Image": ("Image", "fromarray"),
    "PIL.ImageChops": (),
    "PIL.ImageDraw": (),
}

#: What SciPy's k-d tree (:func:`kdtree_class`) imports with itself but never uses: the
#: rest of scipy.spatial (see :data:`DEFERRED_IMPORTS`), and two of the submodules numpy
#: loads on first access, which scipy._lib's array-API layer reads all of when it copies
#: numpy's namespace: ``numpy.f2py`` (with charset_normalizer) and ``numpy.testing``
#: (with unittest). Importing ``scipy.spatial._ckdtree`` after numpy:
#: 0.29-0.36 → 0.11-0.15 s CPU (load 2, 1e7 loop 1.4 s). (numpy.ma and numpy.polynomial,
#: which that copy loads too, are imported anyway: by ``numpy.unique`` and by numba.)
KDTREE_DEFERRED: dict[str, tuple[str, ...]] = {
    "scipy.spatial": (),
    "numpy.f2py": (),
    "numpy.testing": (),
}
_KDTREE_LOCK = threading.Lock()


def trimesh_module() -> types.ModuleType:
    """trimesh, imported on the first call with :data:`DEFERRED_IMPORTS` deferred (the
    contact stack imports it only when it reads or builds a mesh: a run whose contact
    models come from the disk cache needs none). After its import no stand-in hands out
    forwards any more, and each one knows where trimesh bound its forwards, to put the
    real objects there when it loads."""
    with _TRIMESH_LOCK:
        if "trimesh" not in sys.modules:
            import_deferring("trimesh", DEFERRED_IMPORTS)
    import trimesh  # waits if another thread is importing it

    return trimesh


def kdtree_class() -> type:
    """SciPy's ``cKDTree`` (the class ``scipy.spatial.cKDTree`` names), imported on the
    first call from its own module with :data:`KDTREE_DEFERRED` deferred unless
    scipy.spatial is imported already."""
    with _KDTREE_LOCK:
        if "scipy.spatial._ckdtree" not in sys.modules:
            import_deferring("scipy.spatial._ckdtree", KDTREE_DEFERRED)
    from scipy.spatial._ckdtree import cKDTree

    return cKDTree


def step_supported() -> bool:
    """True when STEP files can be read (trimesh delegates STEP to ``cascadio``)."""
    return importlib.util.find_spec("cascadio") is not None


def load_mesh(path: str | Path, unit_scale: float, field: str = "mesh") -> trimesh.Trimesh:
    """Load a triangle mesh and scale it to metres.

    Parameters
    ----------
    path: mesh file (STL, OBJ, PLY; STEP/STP when ``cascadio`` is installed).
    unit_scale: metres per file unit (``1e-3`` for millimetres). It must be a positive
        number for every format, but it is **not applied to STEP files**: a STEP file
        declares its length unit in its header data (``SI_UNIT(.MILLI.,.METRE.)``,
        ``SI_UNIT($,.METRE.)``, a conversion-based unit such as inch, ...) and
        ``cascadio`` (OpenCASCADE) tessellates the solids and returns the geometry in
        metres whatever that unit is. So a STEP plug gives the same mesh for
        ``mesh_unit = "mm"`` and ``mesh_unit = "m"``.
    field: key path named in errors.

    Returns a single :class:`trimesh.Trimesh` (scenes are concatenated, with their
    transforms applied; the bodies of a STEP file become one mesh) with merged vertices
    and degenerate (zero-area) triangles removed. A closed plug mesh is oriented with
    outward normals. STEP geometry passes through a GLB with float32 coordinates
    (relative rounding ~1e-7) and curved faces are tessellated with cascadio's default
    tolerances.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"mesh file not found: {p}", file=p, field=field)
    if not np.isfinite(unit_scale) or unit_scale <= 0:
        raise InputError(f"unit scale must be a positive number, got {unit_scale!r}",
                         file=p, field=field)
    suffix = p.suffix.lower()
    if suffix in STEP_SUFFIXES:
        if not step_supported():
            raise InputError("STEP files need the optional package 'cascadio' (not installed);"
                             " export the surface as STL, OBJ or PLY", file=p, field=field)
    elif suffix not in MESH_SUFFIXES:
        raise InputError(f"unsupported mesh format {suffix!r}; use STL, OBJ or PLY",
                         file=p, field=field)
    if suffix in STEP_SUFFIXES:
        return clean_mesh(_load_step(p, field), file=p, field=field)
    trimesh = trimesh_module()
    try:
        loaded = trimesh.load(str(p), force="mesh", process=True)
    except Exception as exc:  # noqa: BLE001 - trimesh raises many types
        raise InputError(f"cannot read mesh: {exc}", file=p, field=field) from exc
    if not isinstance(loaded, trimesh.Trimesh):
        raise InputError("file holds no triangle mesh", file=p, field=field)
    mesh = clean_mesh(loaded, file=p, field=field, merged=True)
    mesh.apply_scale(float(unit_scale))
    return mesh


def _load_step(p: Path, field: str) -> trimesh.Trimesh:
    """Tessellate a STEP file through trimesh/cascadio into one mesh in metres."""
    trimesh = trimesh_module()
    try:
        loaded = trimesh.load(str(p), file_type="step", process=False)
    except Exception as exc:  # noqa: BLE001 - cascadio/trimesh raise many types
        # cascadio does not raise on a file OpenCASCADE cannot parse or transfer; it
        # writes no GLB and trimesh then fails to open it (FileNotFoundError).
        detail = "" if isinstance(exc, FileNotFoundError) else f" ({exc})"
        raise InputError(f"cannot read STEP file: OpenCASCADE could not translate it to a "
                         f"mesh{detail}; check the file is a valid ISO 10303-21 (STEP) file",
                         file=p, field=field) from exc
    if isinstance(loaded, trimesh.Scene):
        units = loaded.units
        if not loaded.geometry:
            raise InputError("STEP file holds no solid or surface geometry",
                             file=p, field=field)
        mesh = loaded.to_mesh()
    elif isinstance(loaded, trimesh.Trimesh):
        units, mesh = loaded.units, loaded
    else:
        raise InputError("STEP file holds no triangle mesh", file=p, field=field)
    # the GLB intermediate is in metres (glTF convention); convert should that change
    if units not in (None, "m", "meter", "meters", "metre", "metres"):
        mesh.apply_scale(trimesh.units.unit_conversion(units, "meters"))
    return mesh


def clean_mesh(mesh: trimesh.Trimesh, *, file: str | Path | None = None,
               field: str = "mesh", merged: bool = False) -> trimesh.Trimesh:
    """Merge vertices, drop degenerate triangles, orient closed meshes outward.

    ``merged``: the vertices of ``mesh`` are merged already (``trimesh.load(...,
    process=True)``). Then, when no triangle is dropped, they are not merged again: a
    second merge of merged vertices keeps every vertex in place (each one's rounded
    coordinates are unique), so the result is the same, at half the cost.

    Raises :class:`InputError` for an empty mesh or one whose triangles are all
    degenerate.
    """
    if len(mesh.faces) == 0 or len(mesh.vertices) == 0:
        raise InputError("mesh has no triangles", file=file, field=field)
    verts = np.asarray(mesh.vertices, dtype=float)
    if not np.all(np.isfinite(verts)):
        raise InputError("mesh has non-finite vertex coordinates", file=file, field=field)
    size = float(np.ptp(verts, axis=0).max())
    if size <= 0:
        raise InputError("mesh is degenerate (all vertices coincide)", file=file, field=field)
    areas = np.asarray(mesh.area_faces)
    keep = areas > (1e-10 * size) ** 2
    if not np.any(keep):
        raise InputError("mesh is degenerate (all triangles have zero area)",
                         file=file, field=field)
    trimesh = trimesh_module()
    if merged and keep.all():
        out = trimesh.Trimesh(vertices=verts, faces=np.asarray(mesh.faces), process=False)
        out.metadata["processed"] = True  # as Trimesh(..., process=True) records
    else:
        out = trimesh.Trimesh(vertices=verts, faces=np.asarray(mesh.faces)[keep],
                              process=True)
    if out.is_watertight and out.volume < 0:
        out.invert()
    # Face indices (jaw_*_faces, GUI picks) refer to this cleaned mesh; record what differs
    # from the file's own face order so that callers can warn.
    out.metadata["dropped_degenerate_faces"] = int((~keep).sum())
    return out


def _closest_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray,
                          c: np.ndarray) -> np.ndarray:
    """Closest points on triangles (a, b, c) to points p, all (k, 3) (Ericson's regions)."""
    def dot(x, y):
        return np.einsum("ij,ij->i", x, y)

    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = dot(ab, ap), dot(ac, ap)
    bp = p - b
    d3, d4 = dot(ab, bp), dot(ac, bp)
    cp = p - c
    d5, d6 = dot(ab, cp), dot(ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v_in = np.where(denom != 0, vb / denom, 0.0)
        w_in = np.where(denom != 0, vc / denom, 0.0)
        out = a + ab * v_in[:, None] + ac * w_in[:, None]
        bc_w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        m = (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0)
        out[m] = (b + (c - b) * bc_w[:, None])[m]
        ac_w = d2 / (d2 - d6)
        m = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
        out[m] = (a + ac * ac_w[:, None])[m]
        m = (d6 >= 0) & (d5 <= d6)
        out[m] = c[m]
        ab_v = d1 / (d1 - d3)
        m = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
        out[m] = (a + ab * ab_v[:, None])[m]
        m = (d3 >= 0) & (d4 <= d3)
        out[m] = b[m]
        m = (d1 <= 0) & (d2 <= 0)
        out[m] = a[m]
    return out


@dataclass(frozen=True)
class TriangleIndex:
    """k-d trees over a mesh's triangles for :func:`closest_points` (metres).

    ``tri`` (m, 3, 3) corners, ``cen`` (m, 3) centroids, ``rad`` (m,) bounding radii about
    them, ``tree`` over all centroids, and ``groups``: (triangle ids, largest radius,
    tree of their centroids) per radius class (factors of 2). ``rank`` (m,): each
    triangle's place in the order that breaks ties between equally near triangles (its
    group, then its id). ``normal`` (m, 3): unit normals (zero for a degenerate triangle).
    """

    tri: np.ndarray
    cen: np.ndarray
    rad: np.ndarray
    tree: object
    groups: tuple[tuple[np.ndarray, float, object], ...]
    rank: np.ndarray
    normal: np.ndarray

    @classmethod
    def build(cls, tri: np.ndarray) -> TriangleIndex:
        cKDTree = kdtree_class()

        cen = tri.mean(axis=1)
        rad = np.linalg.norm(tri - cen[:, None], axis=2).max(axis=1)
        group = np.floor(np.log2(np.maximum(rad, 1e-300) / max(rad.max(), 1e-300))).clip(-30)
        groups = []
        for gval in np.unique(group):
            ids = np.flatnonzero(group == gval)
            groups.append((ids, float(rad[ids].max()), cKDTree(cen[ids])))
        rank = np.empty(len(tri), dtype=np.int64)
        rank[np.concatenate([ids for ids, _, _ in groups])] = np.arange(len(tri))
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        length = np.linalg.norm(normal, axis=1, keepdims=True)
        normal = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)
        return cls(tri, cen, rad, cKDTree(cen), tuple(groups), rank, normal)


#: indexes of the last few meshes searched (the jaw patches of one plug all search it)
INDEX_CACHE_SIZE = 4
_INDEXES: OrderedDict[bytes, TriangleIndex] = OrderedDict()
_INDEXES_LOCK = threading.Lock()


#: key of a mesh's index in its own trimesh cache (emptied by trimesh when the mesh changes)
_INDEX_CACHE_KEY = "solver.contact.mesh.triangle_index"


def triangle_index(mesh: trimesh.Trimesh) -> TriangleIndex:
    """The :class:`TriangleIndex` of ``mesh``, reused while its triangles are unchanged:
    kept in the mesh's own cache, and across mesh objects keyed by a digest of the
    triangles' coordinates (a mesh loaded again finds the index of the first load)."""
    # trimesh verifies its cache against the mesh data (as for mesh.triangles), so the
    # jaw patches of one plug look up the index without hashing its triangles each time
    index = mesh._cache[_INDEX_CACHE_KEY]
    if index is not None:
        return index
    tri = np.ascontiguousarray(mesh.triangles, dtype=float)
    digest = hashlib.blake2b(repr(tri.shape).encode(), digest_size=16)
    digest.update(tri.data)
    key = digest.digest()
    with _INDEXES_LOCK:
        index = _INDEXES.get(key)
        if index is not None:
            _INDEXES.move_to_end(key)
    if index is None:
        index = TriangleIndex.build(tri)
        with _INDEXES_LOCK:
            _INDEXES[key] = index
            while len(_INDEXES) > INDEX_CACHE_SIZE:
                _INDEXES.popitem(last=False)
    mesh._cache[_INDEX_CACHE_KEY] = index
    return index


def closest_points(mesh: trimesh.Trimesh, points: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest points on ``mesh`` to ``points`` (k, 3): (closest, distance, triangle id).

    Exact point-triangle distances. A k-d tree of the triangle centroids gives an upper
    bound ``ub``: the distance to the triangle of the nearest centroid. Then every triangle
    whose bounding sphere and plane could beat it (|p − c| − r ≤ ub and the distance to
    its plane ≤ ub, both lower bounds of the distance) is evaluated exactly. Triangles
    are grouped by bounding radius (factors of 2) with one tree per group, so big triangles
    do not widen the search around every point (:func:`triangle_index`, built once per
    mesh). The result does not depend on how tight ``ub`` is: every triangle at the least
    distance passes the test, in the same order (group, then triangle id), and ties go to
    the first of them. The patch points checked here lie on the mesh, where the nearest
    centroid's triangle already gives ub ≈ 0.
    """
    index = triangle_index(mesh)
    tri = index.tri
    points = np.atleast_2d(np.asarray(points, float))
    n = len(points)
    _, near = index.tree.query(points, k=1)
    near = np.asarray(near).reshape(n)
    q = _closest_on_triangles(points, tri[near, 0], tri[near, 1], tri[near, 2])
    ub = np.linalg.norm(q - points, axis=1)
    pi, ti = _candidates(index, points, ub)
    # the same test with each triangle's own radius instead of its group's largest: a
    # triangle it drops is farther than ub, so it could neither win nor tie
    gap = np.linalg.norm(index.cen[ti] - points[pi], axis=1) - index.rad[ti] * (1 + 1e-12)
    keep = np.flatnonzero(gap <= ub[pi] + 1e-15)
    pi, ti = pi[keep], ti[keep]
    # and by the distance to the triangle's plane, also a lower bound of the distance to
    # it (about 2/3 of the HV50 patch points' candidates lie on other planes)
    plane = np.abs(np.einsum("ij,ij->i", points[pi] - tri[ti, 0], index.normal[ti]))
    keep = np.flatnonzero(plane <= ub[pi] * (1 + 1e-12) + 1e-15)
    pi, ti = pi[keep], ti[keep]
    q = _closest_on_triangles(points[pi], tri[ti, 0], tri[ti, 1], tri[ti, 2])
    d = np.linalg.norm(q - points[pi], axis=1)
    order = np.lexsort((index.rank[ti], d, pi))  # ties: group, then triangle id
    first = np.ones(len(order), bool)
    first[1:] = pi[order][1:] != pi[order][:-1]
    sel = order[first]
    best_pt = np.empty_like(points)
    best_d = np.empty(n)
    best_t = np.empty(n, dtype=np.int64)
    best_pt[pi[sel]] = q[sel]
    best_d[pi[sel]] = d[sel]
    best_t[pi[sel]] = ti[sel]
    return best_pt, best_d, best_t


def _candidates(index: TriangleIndex, points: np.ndarray, ub: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """(point, triangle) pairs: every triangle of each radius group whose centroid lies
    within ub + r_max (its group's largest radius) of a point (k, 3), and possibly more
    (the caller's test with each triangle's own radius drops those).

    Points near the mesh (ub ≤ the smallest group's r_max: all points of a patch on the
    plug) are paired with a group's centroids in one call over a tree of these points,
    at one radius ≥ each one's (``sparse_distance_matrix`` returns arrays, where
    ``query_ball_point`` builds a Python list per point: ~60 % of the search's time). The
    others, whose radii can differ much, query their own.
    """
    cKDTree = kdtree_class()

    cut = min(r_max for _, r_max, _ in index.groups)
    near, far = np.flatnonzero(ub <= cut), np.flatnonzero(ub > cut)
    near_tree = cKDTree(points[near]) if len(near) else None
    pis, tis = [], []
    for ids, r_max, tree in index.groups:
        reach = r_max * (1 + 1e-12) + 1e-15
        if near_tree is not None:
            radius = (float(ub[near].max()) + reach) * (1 + 1e-9)
            pairs = near_tree.sparse_distance_matrix(tree, radius, output_type="ndarray")
            pis.append(near[pairs["i"]])
            tis.append(ids[pairs["j"]])
        if len(far):
            balls = tree.query_ball_point(points[far], ub[far] + reach)
            counts = np.fromiter(map(len, balls), dtype=np.int64, count=len(far))
            pis.append(np.repeat(far, counts))
            tis.append(ids[np.fromiter(itertools.chain.from_iterable(balls), dtype=np.int64,
                                       count=int(counts.sum()))])
    return np.concatenate(pis), np.concatenate(tis)
