"""Loading plug and patch meshes (STL, OBJ, PLY; STEP when cascadio is importable).

All meshes are returned in metres, in the frame they were modelled in (the EC frame for
plug meshes and patch files). ``unit_scale`` is the factor from the file's length unit to
metres (``1e-3`` for a file in millimetres). STEP files declare their own length unit and
are converted to metres by the reader, so ``unit_scale`` does not apply to them.
"""

from __future__ import annotations

import hashlib
import importlib.util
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
#: face areas and normals), subdividing a patch and :func:`closest_points` (its own grids,
#: no k-d tree) use none of them. A submodule comes after its package (its stand-in is
#: found through the package's).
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
    loaded = _binary_stl(trimesh, p) if suffix == ".stl" else None
    try:
        if loaded is None:
            loaded = trimesh.load(str(p), force="mesh", process=True)
    except Exception as exc:  # noqa: BLE001 - trimesh raises many types
        raise InputError(f"cannot read mesh: {exc}", file=p, field=field) from exc
    if not isinstance(loaded, trimesh.Trimesh):
        raise InputError("file holds no triangle mesh", file=p, field=field)
    mesh = clean_mesh(loaded, file=p, field=field, merged=True)
    mesh.apply_scale(float(unit_scale))
    return mesh


def _binary_stl(trimesh: types.ModuleType, p: Path) -> trimesh.Trimesh | None:
    """A binary STL file (its size 84 + 50 n for the n triangles its header counts) read
    by trimesh's STL reader into a processed (merged) mesh, as ``trimesh.load(...,
    force="mesh", process=True)`` makes it, without the scene that wraps and copies the
    mesh there (~25 % of a load; the vertices and faces are the same to the bit, which
    is all :func:`clean_mesh` takes); None for any other file or any error (then
    ``trimesh.load`` reads it and names the problem)."""
    try:
        with open(p, "rb") as fh:
            head = fh.read(84)
            if len(head) < 84 or p.stat().st_size != 84 + 50 * int.from_bytes(head[80:84],
                                                                             "little"):
                return None
            fh.seek(0)
            mesh = trimesh.Trimesh(**trimesh.exchange.stl.load_stl_binary(fh), process=True)
    except Exception:  # noqa: BLE001 - trimesh.load reads it again and reports
        return None
    return mesh if len(mesh.faces) else None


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


#: the first search about each point finds every triangle within NEAR times the smallest
#: radius class's largest radius of it (:func:`closest_points`)
NEAR = 1e-3
#: a grid cell's edge (:class:`_Grid`): as near to CELL times the smallest radius class's
#: largest radius as CELL_RANGE times its own class's allows (more cells enter a triangle
#: in more cells; fewer give more candidates per point: about 250 long thin triangles of
#: the HV50 plug would be candidates of ~20 points each in cells as large as they)
CELL = 4.0
CELL_RANGE = (0.25, 1.0)


@dataclass(frozen=True)
class _Grid:
    """The triangles of one radius class of a :class:`TriangleIndex`, each entered in
    every cubic cell of edge ``cell`` (m, from the index's ``origin``) that its bounding
    box grown by the index's ``near`` overlaps: ``keys`` (ascending) are the cells'
    numbers ((i·ny + j)·nz + k, ``shape`` = (nx, ny, nz)), ``ids`` the triangle of each
    entry."""

    ids: np.ndarray
    keys: np.ndarray
    cell: float
    shape: np.ndarray


@dataclass(frozen=True)
class TriangleIndex:
    """Grids over a mesh's triangles for :func:`closest_points` (metres).

    ``tri`` (m, 3, 3) corners, ``cen`` (m, 3) centroids, ``rad`` (m,) bounding radii about
    them, ``lo`` / ``hi`` (m, 3) bounding boxes, ``grids``: one :class:`_Grid` per radius
    class (factors of 2, smallest first) with cells about as large as its triangles, so
    that big triangles do not widen the search around every point. ``rank`` (m,): each
    triangle's place in the order that breaks ties between equally near triangles (its
    class, then its id). ``normal`` (m, 3): unit normals (zero for a degenerate triangle).
    ``near`` (m): a point's own cells hold every triangle within ``near`` of it;
    ``origin`` (3,) the grids' corner; ``slack`` (m) covers rounding in the bounds.
    """

    tri: np.ndarray
    cen: np.ndarray
    rad: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    grids: tuple[_Grid, ...]
    rank: np.ndarray
    normal: np.ndarray
    near: float
    origin: np.ndarray
    slack: float

    @classmethod
    def build(cls, tri: np.ndarray) -> TriangleIndex:
        if not len(tri):
            raise ValueError("closest points: the mesh has no triangles")
        if not np.isfinite(tri).all():
            raise ValueError("closest points: the mesh has non-finite vertex coordinates")
        cen = tri.mean(axis=1)
        rad = np.linalg.norm(tri - cen[:, None], axis=2).max(axis=1)
        group = np.floor(np.log2(np.maximum(rad, 1e-300) / max(rad.max(), 1e-300))).clip(-30)
        # (with the inverse: a plain np.unique imports numpy.ma, ~25 ms, to test for a mask)
        values, label = np.unique(group, return_inverse=True)
        classes = [np.flatnonzero(label == k) for k in range(len(values))]
        # (elementwise over the corners: a reduction over the middle axis is slower)
        lo = np.minimum(np.minimum(tri[:, 0], tri[:, 1]), tri[:, 2])
        hi = np.maximum(np.maximum(tri[:, 0], tri[:, 1]), tri[:, 2])
        low, high = lo.min(axis=0), hi.max(axis=0)
        extent = float((high - low).max())
        slack = 1e-15 + 1e-12 * max(float(np.abs(low).max()), float(np.abs(high).max()),
                                    extent)
        r_class = [float(rad[ids].max()) for ids in classes]
        r_min = min(r_class)
        near = NEAR * r_min
        grow = near * (1 + 1e-9) + slack
        origin = low - grow
        # at most ~2^20 cells a side: the cell numbers stay far inside int64
        floor_cell = max((extent + 2 * grow) * 2.0**-20, 1e-300)
        grids = []
        for ids, r_max in zip(classes, r_class, strict=True):
            cell = min(max(CELL * r_min, CELL_RANGE[0] * r_max), CELL_RANGE[1] * r_max)
            # (not below the growth: a tiny mesh far from the origin, whose slack is large
            # against its triangles, would enter each in ~(slack/cell)³ cells)
            cell = max(cell, floor_cell, 2 * grow)
            grids.append(_grid(lo[ids] - grow, hi[ids] + grow, ids, cell, origin, len(tri)))
        rank = np.empty(len(tri), dtype=np.int64)
        rank[np.concatenate(classes)] = np.arange(len(tri))
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        length = np.linalg.norm(normal, axis=1, keepdims=True)
        normal = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)
        return cls(tri, cen, rad, lo, hi, tuple(grids), rank, normal, near, origin, slack)


def _grid(lo: np.ndarray, hi: np.ndarray, ids: np.ndarray, cell: float, origin: np.ndarray,
          m: int) -> _Grid:
    """The :class:`_Grid` of the triangles ``ids`` (of ``m``) with (grown) bounding boxes
    lo, hi (k, 3), m: each entered in every cell of edge ``cell`` its box overlaps."""
    first = np.floor((lo - origin) / cell).astype(np.int64)
    last = np.floor((hi - origin) / cell).astype(np.int64)
    shape = last.max(axis=0) + 1
    span = last - first + 1
    base = (first[:, 0] * shape[1] + first[:, 1]) * shape[2] + first[:, 2]
    keys, owners = [], []
    # one pass per cell offset within a box: a few (spans are 1-3 cells a side, at most
    # ~9), each over the triangles whose box reaches that far
    for dx in range(int(span[:, 0].max())):
        in_x = span[:, 0] > dx
        for dy in range(int(span[:, 1].max())):
            in_xy = in_x & (span[:, 1] > dy)
            for dz in range(int(span[:, 2].max())):
                sel = np.flatnonzero(in_xy & (span[:, 2] > dz))
                keys.append(base[sel] + ((dx * shape[1] + dy) * shape[2] + dz))
                owners.append(ids[sel])
    key, owner = np.concatenate(keys), np.concatenate(owners)
    if int(shape.prod()) < (1 << 62) // max(m, 1):
        # a sort of the values key·m + id is several times faster than an argsort
        key, owner = np.divmod(np.sort(key * m + owner), m)
    else:
        order = np.argsort(key)
        key, owner = key[order], owner[order]
    return _Grid(owner, key, cell, shape)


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

    Exact point-triangle distances, evaluated for every triangle whose bounding box,
    bounding sphere and plane could hold the closest point (the distances to them are
    lower bounds of the distance to the triangle) for an upper bound ``ub`` of the least
    distance. The triangles are found in uniform grids, one per radius class (factors
    of 2), in every cell of which each triangle is entered whose bounding box overlaps
    it (:func:`triangle_index`, built once per mesh): a first search takes the triangles
    of each point's own cells, which hold every triangle within ``near`` of it (ub =
    near). Where the least distance it finds is larger, or it finds none, a second one
    takes the cells within that distance (else the distance to the triangle of the
    nearest centroid) of the point. The result does not depend on how tight ``ub`` is:
    every triangle at the least distance passes the tests, and ties go to the first of
    them in the index's order (radius class, then triangle id). The patch points checked
    here lie on the mesh, where the first search suffices.
    """
    index = triangle_index(mesh)
    points = np.atleast_2d(np.asarray(points, float))
    if not np.all(np.isfinite(points)):
        raise ValueError("'x' must be finite, check for nan or inf values")
    n = len(points)
    own = _own_cells_pairs(index, points)
    pi, ti = _bounds_pass(index, points, *own, np.full(n, index.near))
    q, d = _exact(index, points, pi, ti)
    ub = np.full(n, np.inf)
    np.minimum.at(ub, pi, d)
    # the first search holds every triangle within `near`: enough where ub is less
    far = np.flatnonzero(~(ub <= 0.5 * index.near))
    if len(far):
        _upper_bounds(index, points, far[np.isinf(ub[far])], own, ub)
        fpi, fti = _ball_pairs(index, points, far, ub)
        fpi, fti = _bounds_pass(index, points, fpi, fti, ub)
        fq, fd = _exact(index, points, fpi, fti)
        is_far = np.zeros(n, bool)
        is_far[far] = True
        keep = np.flatnonzero(~is_far[pi])
        pi, ti = np.concatenate([pi[keep], fpi]), np.concatenate([ti[keep], fti])
        q, d = np.concatenate([q[keep], fq]), np.concatenate([d[keep], fd])
    order = np.lexsort((index.rank[ti], d, pi))  # ties: class, then triangle id
    first = np.ones(len(order), bool)
    first[1:] = pi[order][1:] != pi[order][:-1]
    sel = order[first]
    best_pt = np.empty_like(points)
    best_d = np.empty(n)
    best_t = np.empty(n, dtype=np.int64)
    best_pt[pi[sel]] = q[sel]
    best_d[pi[sel]] = d[sel]
    best_t[pi[sel]] = ti[sel]
    missing = n - int(np.isfinite(d[sel]).sum())
    if missing:  # only degenerate triangles near them (load_mesh drops those)
        raise ValueError(f"closest points: no triangle with a defined distance found for "
                         f"{missing} of {n} points (degenerate triangles?)")
    return best_pt, best_d, best_t


def _exact(index: TriangleIndex, points: np.ndarray, pi: np.ndarray, ti: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """Closest points on triangles ``ti`` to points ``pi`` and their distances (m); a
    degenerate triangle (two equal corners), whose closest point is undefined here (NaN),
    gets the distance inf: it never wins."""
    tri = index.tri
    q = _closest_on_triangles(points[pi], tri[ti, 0], tri[ti, 1], tri[ti, 2])
    d = np.linalg.norm(q - points[pi], axis=1)
    return q, np.where(np.isnan(d), np.inf, d)


def _bounds_pass(index: TriangleIndex, points: np.ndarray, pi: np.ndarray, ti: np.ndarray,
                 ub: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (point, triangle) pairs none of whose lower bounds of the distance exceeds
    the point's bound ``ub`` (n,), m: a triangle dropped here is farther than ub, so it
    could neither win nor tie."""
    p, reach = points[pi], ub[pi] * (1 + 1e-12) + index.slack
    # the bounding box, then the sphere, then the plane (about 2/3 of the HV50 patch
    # points' candidates lie on other planes)
    box = np.maximum(index.lo[ti] - p, p - index.hi[ti]).max(axis=1)
    keep = np.flatnonzero(box <= reach)
    pi, ti, p, reach = pi[keep], ti[keep], p[keep], reach[keep]
    gap = np.linalg.norm(index.cen[ti] - p, axis=1) - index.rad[ti] * (1 + 1e-12)
    plane = np.abs(np.einsum("ij,ij->i", p - index.tri[ti, 0], index.normal[ti]))
    keep = np.flatnonzero((gap <= reach) & (plane <= reach))
    return pi[keep], ti[keep]


#: (points × triangles) of one block of :func:`_nearest_centroid_bound` and
#: :func:`_sphere_pairs`
_BLOCK = 1 << 17
#: columns of cells (all grids) beyond which a point's candidates of the second search are
#: found by testing every triangle's bounding sphere instead (:func:`_ball_pairs`)
_DENSE_COLUMNS = 64


def _upper_bounds(index: TriangleIndex, points: np.ndarray, which: np.ndarray, own: tuple,
                  ub: np.ndarray) -> None:
    """Upper bounds ``ub`` (n,) of the least distance of the points ``which`` (m), which
    lie farther than ``near`` from the mesh: the least distance to the triangles of their
    own cells (``own``: the pairs of :func:`_own_cells_pairs`), else to those within a
    cell of the finest grid, else to the triangle of the nearest centroid."""
    if not len(which):
        return
    wanted = np.zeros(len(points), bool)
    wanted[which] = True
    sel = np.flatnonzero(wanted[own[0]])
    pi, ti = own[0][sel], own[1][sel]
    np.minimum.at(ub, pi, _exact(index, points, pi, ti)[1])
    rest = which[np.isinf(ub[which])]
    if len(rest):
        reach = np.full(len(points), min(grid.cell for grid in index.grids))
        pi, ti = _bounds_pass(index, points, *_ball_pairs(index, points, rest, reach), reach)
        np.minimum.at(ub, pi, _exact(index, points, pi, ti)[1])
    rest = which[np.isinf(ub[which])]
    ub[rest] = _nearest_centroid_bound(index, points[rest])


def _squared_distances(index: TriangleIndex, points: np.ndarray) -> np.ndarray:
    """Squared distances (k, m), m², of points (k, 3) to all centroids (a sum over the
    axes: faster than one (k, m, 3) array or a matrix product with 3 inner terms)."""
    cen = np.ascontiguousarray(index.cen.T)  # rows of one coordinate
    d2 = np.square(cen[0][None, :] - points[:, 0, None])
    for k in (1, 2):
        d2 += np.square(cen[k][None, :] - points[:, k, None])
    return d2


def _nearest_centroid_bound(index: TriangleIndex, points: np.ndarray) -> np.ndarray:
    """The distance (m) of each point (k, 3) to the triangle of a nearest centroid (an
    upper bound of its least distance to the mesh)."""
    out = np.empty(len(points))
    step = max(1, _BLOCK // len(index.cen))
    for s in range(0, len(points), step):
        block = points[s:s + step]
        near = _squared_distances(index, block).argmin(axis=1)
        out[s:s + step] = _exact(index, block, np.arange(len(block)), near)[1]
    return out


def _sphere_pairs(index: TriangleIndex, points: np.ndarray, which: np.ndarray,
                  ub: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(point, triangle) pairs of the points ``which`` with every triangle whose bounding
    sphere lies within ``ub`` (n,) of the point (the sphere test of :func:`_bounds_pass`,
    and more: with room for rounding), by testing all triangles (for points far from
    the mesh)."""
    pis, tis = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
    radius = index.rad * (1 + 1e-12)
    step = max(1, _BLOCK // len(index.cen))
    for s in range(0, len(which), step):
        block = which[s:s + step]
        d2 = _squared_distances(index, points[block])
        reach = (ub[block] * (1 + 1e-12) + index.slack)[:, None] + radius[None, :]
        i, t = np.nonzero(d2 <= reach * reach * (1 + 1e-9))
        pis.append(block[i])
        tis.append(t)
    return np.concatenate(pis), np.concatenate(tis)


def _cell_range(index: TriangleIndex, grid: _Grid, points: np.ndarray, radius: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First and last cells (k, 3) of ``grid`` the cube of half-edge ``radius`` (k,) about
    each point overlaps (clipped to the grid), and which cubes miss the grid (k,)."""
    r = radius[:, None]
    first = np.floor((points - r - index.origin) / grid.cell)
    last = np.floor((points + r - index.origin) / grid.cell)
    top = grid.shape - 1
    outside = np.any((last < 0) | (first > top), axis=1)
    return (np.clip(first, 0, top).astype(np.int64), np.clip(last, 0, top).astype(np.int64),
            outside)


def _pairs(grid: _Grid, pc: np.ndarray, start: np.ndarray, count: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """(point, triangle) pairs of the entries ``start`` … ``start + count`` of ``grid``
    for points ``pc``."""
    pos = np.arange(int(count.sum())) + np.repeat(start - (np.cumsum(count) - count), count)
    return np.repeat(pc, count), grid.ids[pos]


def _own_cells_pairs(index: TriangleIndex, points: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(point, triangle) pairs: the triangles of each point's own cell in every grid,
    among them every triangle within ``near`` of the point."""
    pis, tis = [], []
    offset = points - index.origin
    for grid in index.grids:
        cell = np.floor(offset / grid.cell)
        pc = np.flatnonzero(np.all((cell >= 0) & (cell < grid.shape), axis=1))
        cell = cell[pc].astype(np.int64)
        key = (cell[:, 0] * grid.shape[1] + cell[:, 1]) * grid.shape[2] + cell[:, 2]
        start = np.searchsorted(grid.keys, key, "left")
        pi, ti = _pairs(grid, pc, start, np.searchsorted(grid.keys, key, "right") - start)
        pis.append(pi)
        tis.append(ti)
    return np.concatenate(pis), np.concatenate(tis)


def _ball_pairs(index: TriangleIndex, points: np.ndarray, which: np.ndarray, ub: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """(point, triangle) pairs, each once: every triangle within ``ub`` (n,) of a point of
    ``which``, and more: those of the cells the cube about that ball overlaps, or, where
    that cube spans more than :data:`_DENSE_COLUMNS` columns of cells, those of
    :func:`_sphere_pairs`. The cells of one (i, j) column are consecutive keys: one range
    of the sorted keys per column."""
    radius = ub[which] * (1 + 1e-9) + index.slack
    ranges = [_cell_range(index, grid, points[which], radius) for grid in index.grids]
    cols = [np.where(out, 0, (hi[:, 0] - lo[:, 0] + 1) * (hi[:, 1] - lo[:, 1] + 1))
            for lo, hi, out in ranges]
    dense = np.sum(cols, axis=0) > _DENSE_COLUMNS
    pis, tis = [], []
    for grid, (lo, hi, _), col in zip(index.grids, ranges, cols, strict=True):
        col = np.where(dense, 0, col)
        pc = np.repeat(np.arange(len(which)), col)
        j = np.arange(len(pc)) - np.repeat(np.cumsum(col) - col, col)
        ny = hi[pc, 1] - lo[pc, 1] + 1
        base = ((lo[pc, 0] + j // ny) * grid.shape[1] + lo[pc, 1] + j % ny) * grid.shape[2]
        start = np.searchsorted(grid.keys, base + lo[pc, 2], "left")
        pi, ti = _pairs(grid, which[pc], start,
                        np.searchsorted(grid.keys, base + hi[pc, 2], "right") - start)
        pis.append(pi)
        tis.append(ti)
    # a triangle is entered in several cells
    m = len(index.tri)
    pair = np.unique(np.concatenate(pis) * m + np.concatenate(tis))
    spi, sti = _sphere_pairs(index, points, which[dense], ub)
    return np.concatenate([pair // m, spi]), np.concatenate([pair % m, sti])
