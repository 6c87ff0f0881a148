"""Mesh loading, patch construction and input checks of the contact model."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from solver.contact import Patch, SurfacePairModel, load_mesh, shapes, step_supported
from solver.errors import InputError


def _box_mm() -> trimesh.Trimesh:
    return trimesh.creation.box(extents=(20.0, 10.0, 30.0))      # millimetres


@pytest.mark.parametrize("suffix", [".stl", ".obj", ".ply"])
def test_load_mesh_formats_and_unit_scale(tmp_path, suffix):
    path = tmp_path / f"plug{suffix}"
    _box_mm().export(path)
    mesh = load_mesh(path, 1e-3, field="plugs[0].mesh")
    np.testing.assert_allclose(mesh.extents, [0.02, 0.01, 0.03], rtol=1e-9)
    assert mesh.is_watertight and mesh.volume > 0


def test_load_mesh_errors(tmp_path):
    with pytest.raises(InputError, match="not found") as err:
        load_mesh(tmp_path / "missing.stl", 1e-3, field="plugs[0].mesh")
    assert err.value.field == "plugs[0].mesh"
    bad = tmp_path / "plug.xyz"
    bad.write_text("nothing")
    with pytest.raises(InputError, match="unsupported mesh format"):
        load_mesh(bad, 1e-3)
    empty = tmp_path / "empty.stl"
    empty.write_text("solid empty\nendsolid empty\n")
    with pytest.raises(InputError):
        load_mesh(empty, 1e-3)
    good = tmp_path / "ok.stl"
    _box_mm().export(good)
    with pytest.raises(InputError, match="unit scale"):
        load_mesh(good, 0.0)


def test_step_needs_cascadio(tmp_path):
    path = tmp_path / "plug.step"
    path.write_text("ISO-10303-21;\nEND-ISO-10303-21;\n")
    if step_supported():
        pytest.skip("cascadio installed")
    with pytest.raises(InputError, match="cascadio"):
        load_mesh(path, 1e-3)


def test_patch_from_file_and_faces(tmp_path):
    box = _box_mm()
    box.apply_scale(1e-3)
    # faces of the +x side of the box
    side = np.flatnonzero(box.face_normals[:, 0] > 0.99)
    patch = Patch.from_faces(box, side, field="jaw_a_faces")
    assert patch.area == pytest.approx(0.01 * 0.03, rel=1e-9)
    np.testing.assert_allclose(patch.normals, np.tile([1.0, 0, 0], (patch.n_elements, 1)))
    # the same patch as a file in mm, checked against the plug
    sub = trimesh.Trimesh(patch.vertices * 1e3, patch.faces)
    path = tmp_path / "sp1_a.stl"
    sub.export(path)
    from_file = Patch.from_file(path, 1e-3, field="jaw_a", plug=box)
    assert from_file.area == pytest.approx(patch.area, rel=1e-9)
    # a reversed patch file is re-oriented to the plug's outward normals
    trimesh.Trimesh(patch.vertices * 1e3, patch.faces[:, ::-1]).export(path)
    flipped = Patch.from_file(path, 1e-3, field="jaw_a", plug=box)
    assert flipped.normals[:, 0].min() > 0.99 and flipped.notes


def test_patch_errors():
    box = _box_mm()
    box.apply_scale(1e-3)
    with pytest.raises(InputError, match="out of range"):
        Patch.from_faces(box, [0, 99], field="jaw_a_faces")
    with pytest.raises(InputError, match="empty"):
        Patch.from_faces(box, [], field="jaw_a_faces")
    # degenerate: all points on a line
    with pytest.raises(InputError, match="degenerate"):
        Patch.from_arrays(np.array([[0, 0, 0], [1e-3, 0, 0], [2e-3, 0, 0.0]]),
                          np.array([[0, 1, 2]]))
    # inconsistent winding of two neighbouring triangles
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]]) * 1e-3
    with pytest.raises(InputError, match="inconsistent normals"):
        Patch.from_arrays(v, np.array([[0, 1, 2], [0, 3, 2]]))
    # a patch floating 5 mm away from the plug
    v, f = shapes.rectangle(0.005, 0.005, centre=(0.015, 0, 0), normal=(1, 0, 0))
    with pytest.raises(InputError, match="does not lie on the plug"):
        Patch.from_arrays(v, f).on_plug(box)


def test_jaws_not_facing():
    va, fa = shapes.rectangle(0.01, 0.01, centre=(-0.005, 0, 0), normal=(-1, 0, 0))
    vb, fb = shapes.rectangle(0.01, 0.01, centre=(0, 0.005, 0), normal=(0, 1, 0))
    with pytest.raises(InputError, match="do not face each other"):
        SurfacePairModel.build(Patch.from_arrays(va, fa), Patch.from_arrays(vb, fb), 0.5)
    # normals inverted (pointing into the plug): the jaws would pull
    pa, pb = shapes.flat_pair()
    inv_a = Patch.from_arrays(pa.vertices, pa.faces[:, ::-1])
    inv_b = Patch.from_arrays(pb.vertices, pb.faces[:, ::-1])
    with pytest.raises(InputError, match="do not face each other"):
        SurfacePairModel.build(inv_a, inv_b, 0.5)
    with pytest.raises(InputError, match="friction"):
        SurfacePairModel.build(pa, pb, -0.1)


def test_refinement_keeps_geometry():
    pa, _ = shapes.cylinder_pair(n_theta=6, n_len=2)
    fine = pa.refined(0.5e-3)
    assert fine.max_edge <= 0.5e-3 + 1e-12
    assert fine.area == pytest.approx(pa.area, rel=1e-12)
    assert fine.n_elements > 10 * pa.n_elements
    with pytest.raises(InputError):
        pa.refined(0.0)


def test_hertz_requires_known_model():
    pa, pb = shapes.flat_pair()
    with pytest.raises(InputError, match="unknown pressure model"):
        SurfacePairModel.build(pa, pb, 0.5, pressure="parabolic")


def test_cylinder_from_plug_faces_matches_analytic():
    plug = trimesh.creation.cylinder(radius=0.01, height=0.02, sections=144)
    c = plug.triangles_center
    ang = np.degrees(np.arctan2(c[:, 1], c[:, 0]))
    side = np.abs(plug.face_normals[:, 2]) < 1e-6
    a_faces = np.flatnonzero(side & (np.abs(ang) < 30))
    b_faces = np.flatnonzero(side & (np.abs(np.abs(ang) - 180) < 30))
    pa = Patch.from_faces(plug, a_faces, "jaw_a_faces")
    pb = Patch.from_faces(plug, b_faces, "jaw_b_faces")
    model = SurfacePairModel.build(pa, pb, 0.5, n_twists=60)
    expected = 75 * math.sin(math.pi / 6) / (2 * 0.5 * math.pi / 6)
    assert model.required_force([0, 0, -75, 0, 0, 0]).force == pytest.approx(expected, rel=5e-3)


def test_trimesh_comes_without_the_modules_it_never_needs_here(tmp_path):
    """`import solver.contact` loads no trimesh (a run whose models come from the disk cache
    reads no mesh); the first mesh imports it with scipy.optimize, scipy.spatial,
    scipy.sparse, networkx, scipy.ndimage, numpy's recfunctions, Pillow's image modules
    and cascadio deferred (solver/contact/mesh.py DEFERRED_IMPORTS), and the patch check
    (closest_points: its own grids) imports nothing of SciPy's; loading and checking
    meshes and patches keeps them all deferred, and trimesh's functions that need them
    (hulls, k-d trees, splitting, smoothing, PLY files) still work and get the real
    objects."""
    import subprocess
    import sys

    from test_contact_step import BOX_MM, step_boxes

    trimesh.creation.box(extents=(20.0, 10.0, 30.0)).export(tmp_path / "plug.stl")
    step = tmp_path / "plug.step"
    step.write_text(step_boxes([BOX_MM], "mm"))
    size = [float(v) for v in np.ptp(np.array(BOX_MM), axis=0) * 1e-3]   # metres
    code = f"""
import importlib.util, sys
import numpy as np
import solver.contact.pair
from solver.contact import Patch, load_mesh, mesh as M
from solver.deferred import Deferred

heavy = ("trimesh", "networkx", "scipy.optimize", "scipy.spatial", "scipy.sparse",
         "scipy.ndimage", "PIL", "numpy.f2py", "numpy.testing", "numpy.lib.recfunctions")
assert not [m for m in heavy if m in sys.modules], [m for m in heavy if m in sys.modules]
names = dict(M.DEFERRED_IMPORTS)

def deferred():
    return sorted(n for n in names if isinstance(sys.modules.get(n), Deferred))

# (the top-level package: finding a submodule would import its package)
present = sorted(n for n in names if importlib.util.find_spec(n.split(".")[0]) is not None)
plug = load_mesh({str(tmp_path / "plug.stl")!r}, 1e-3)
top = np.flatnonzero(plug.face_normals[:, 2] > 0.9)
Patch.from_faces(plug, top).on_plug(plug)
assert len(Patch.from_faces(plug, top).refined(2e-3).faces) > len(top)
assert plug.is_watertight and plug.volume > 0 and plug.is_volume
assert np.allclose(plug.center_mass, plug.bounds.mean(axis=0))
# DEFERRED_IMPORTS lists what trimesh 5.2 imports with itself: another release may
# import other modules (then they load for real: slower, still correct)
from importlib.metadata import version
listed = version("trimesh").startswith("5.2.")
assert deferred() == present or not listed, deferred()
# (scipy's package itself is imported: finding the deferred submodules imports it)
scipy_loaded = [m for m in ("scipy.spatial._ckdtree", "scipy._lib._util", "scipy.linalg")
                if m in sys.modules]
assert not scipy_loaded, scipy_loaded

import trimesh
import scipy.optimize
assert trimesh.nsphere.fit_nsphere(trimesh.creation.icosphere().vertices)[1] > 0.99
assert trimesh.nsphere.leastsq is scipy.optimize.leastsq   # the forward was replaced
hull = trimesh.creation.icosphere().convex_hull               # loads scipy.spatial
import scipy.spatial
assert hull.is_watertight and trimesh.convex.ConvexHull is scipy.spatial.ConvexHull
assert type(scipy.spatial) is not Deferred
assert scipy.spatial._ckdtree is sys.modules["scipy.spatial._ckdtree"]
assert plug.kdtree.query([0.0, 0.0, 0.0])[0] >= 0
two = trimesh.util.concatenate([plug, plug.copy().apply_translation([1.0, 0, 0])])
assert len(two.split()) == 2                                  # scipy.sparse.csgraph
import scipy.sparse
assert trimesh.graph.coo_matrix is scipy.sparse.coo_matrix
smooth = trimesh.smoothing.filter_mut_dif_laplacian(trimesh.creation.icosphere())
assert np.all(np.isfinite(smooth.vertices))                   # scipy.sparse.linalg
import numpy.testing
numpy.testing.assert_allclose(np.testing.assert_equal(1, 1) or 1.0, 1.0)
if "networkx" in present:  # an optional dependency of trimesh's
    assert not isinstance(object(), trimesh.base.Graph)      # loads networkx
    from networkx import Graph
    assert trimesh.base.Graph is Graph and type(Graph) is type
    assert isinstance(trimesh.creation.box().vertex_adjacency_graph, Graph)
from PIL import Image
assert type(Image.Image) is type
trimesh.creation.box(extents=(2.0, 1.0, 3.0)).export({str(tmp_path / "box.ply")!r})
box = load_mesh({str(tmp_path / "box.ply")!r}, 1e-3)
assert box.is_watertight and np.allclose(box.extents, [2e-3, 1e-3, 3e-3])
pair = np.dtype([("a", "<i4"), ("b", "<i4")])                   # PLY edges:
packed = trimesh.exchange.ply.unstructured_to_structured(np.arange(4).reshape(2, 2),
                                                         dtype=pair)  # numpy.lib.recfunctions
from numpy.lib import recfunctions
assert trimesh.exchange.ply.structured_to_unstructured is \
    recfunctions.structured_to_unstructured
assert trimesh.exchange.ply.structured_to_unstructured(packed).tolist() == [[0, 1], [2, 3]]
loaded = {{"scipy.optimize", "scipy.spatial", "scipy.sparse", "scipy.sparse.linalg",
          "networkx", "PIL.Image", "numpy.testing", "numpy.lib.recfunctions"}}
if "cascadio" in present:                                      # STEP files
    from solver.contact import step_supported
    assert step_supported()
    solid = load_mesh({str(step)!r}, 1e-3)
    assert solid.is_watertight and np.allclose(solid.extents, {size!r})
    loaded |= {{"cascadio"}}
assert deferred() == sorted(set(present) - loaded) or not listed, deferred()
print("ok")
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_a_merged_mesh_is_not_merged_again_with_the_same_result(tmp_path):
    """load_mesh merges a file's vertices once (trimesh.load) instead of twice: the same
    vertices, faces, normals and metadata as merging again, also where vertices agree
    only to trimesh's merge tolerance; with a degenerate triangle dropped it merges again."""
    from solver.contact.mesh import clean_mesh

    box = _box_mm()
    tri = box.triangles.copy()
    tri[::3, 0] += 1e-10                     # duplicates within the merge tolerance
    meshes = [trimesh.Trimesh(**trimesh.triangles.to_kwargs(tri))]
    flat = np.concatenate([box.triangles, [[[0.0, 0, 0], [1, 1, 1], [2, 2, 2]]]])
    meshes.append(trimesh.Trimesh(**trimesh.triangles.to_kwargs(flat)))
    for mesh in meshes:
        path = tmp_path / "m.stl"
        mesh.export(path)
        loaded = trimesh.load(path, force="mesh", process=True)
        once = clean_mesh(loaded.copy(), merged=True)
        twice = clean_mesh(loaded.copy())
        assert np.array_equal(once.vertices, twice.vertices)
        assert np.array_equal(once.faces, twice.faces)
        assert np.array_equal(once.face_normals, twice.face_normals)
        assert once.metadata == twice.metadata
        assert np.array_equal(load_mesh(path, 1e-3).vertices, twice.vertices * 1e-3)
    assert once.metadata["dropped_degenerate_faces"] == 1


def _brute_closest(mesh: trimesh.Trimesh, points: np.ndarray, rank: np.ndarray):
    """Least distance of each point to every triangle by the same exact triangle test,
    and the triangle :func:`closest_points` must return: the first of the equally near
    ones in the tie order ``rank``."""
    from solver.contact.mesh import _closest_on_triangles

    tri = np.asarray(mesh.triangles)
    dist, best = np.empty(len(points)), np.empty(len(points), np.int64)
    for i, p in enumerate(points):
        pp = np.repeat(p[None], len(tri), axis=0)
        d = np.linalg.norm(_closest_on_triangles(pp, *tri.transpose(1, 0, 2)) - pp, axis=1)
        tied = np.flatnonzero(d == d.min())
        dist[i], best[i] = d.min(), tied[np.argmin(rank[tied])]
    return dist, best


@pytest.mark.parametrize("scale, offset", [(1.0, 0.0), (1e4, 0.0), (1.0, 0.5)])
def test_closest_points_at_any_scale_and_distance(scale, offset):
    """closest_points equals the brute force (distance, and among equally near triangles
    the first in the index's order) for points on the surface (corners, edges, faces:
    the first search), just off it (the own cells' least distance bounds the second
    search), in cells without triangles (a cube of cells) and far off (every bounding
    sphere tested): on a plug in metres, the same 10⁴ times as large (coordinates ~100:
    the bounds' margins scale with the mesh; fixed ones of 1e-15 dropped the closest
    triangle of ~200 of these points, which then got no answer) and one 0.5 m from the
    origin."""
    from solver.contact.mesh import _DENSE_COLUMNS, closest_points, triangle_index

    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.008)
    box = trimesh.creation.box(extents=(0.03, 0.01, 0.004))
    mesh = trimesh.util.concatenate([sphere, box])
    mesh.apply_scale(scale)
    mesh.apply_translation([offset, -offset, offset])
    rng = np.random.default_rng(5)
    v, tri = np.asarray(mesh.vertices), np.asarray(mesh.triangles)
    size = float(np.ptp(v, axis=0).max())
    w = rng.dirichlet([1, 1, 1], len(tri))
    points = np.concatenate([
        v[::4], tri.mean(axis=1), np.einsum("ij,ijk->ik", w, tri),
        tri[:40, 0] + rng.uniform(size=(40, 1)) * (tri[:40, 1] - tri[:40, 0]),
        v[::6] + rng.normal(scale=1e-4 * size, size=v[::6].shape),
        v[::6] + rng.normal(scale=3e-2 * size, size=v[::6].shape),
        mesh.bounds.mean(axis=0) + rng.normal(scale=3 * size, size=(30, 3))])
    index = triangle_index(mesh)
    # the far points' cubes (half-edge > size) span more columns than the cube search takes
    assert (2 * size / min(g.cell for g in index.grids)) ** 2 > _DENSE_COLUMNS
    best, dist, tri_id = closest_points(mesh, points)
    want_d, want_t = _brute_closest(mesh, points, index.rank)
    np.testing.assert_array_equal(dist, want_d)
    np.testing.assert_array_equal(tri_id, want_t)
    np.testing.assert_allclose(np.linalg.norm(best - points, axis=1), dist,
                               rtol=1e-12, atol=1e-15 * scale)


def test_closest_points_never_answers_with_an_undefined_triangle():
    """A degenerate triangle (two equal corners: load_mesh drops those) never wins, a
    point with nothing else near is an error naming the count, and a mesh with
    non-finite or no vertices is refused by name (not a garbage distance or id)."""
    from solver.contact.mesh import _closest_on_triangles, closest_points

    p = np.array([[0.68893648, -0.79776426, 1.60271493]])
    mixed = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1]],
                            [[0, 1, 2], [3, 3, 1]], process=False)
    _, dist, tri_id = closest_points(mixed, p)
    t = np.asarray(mixed.triangles)[:1]
    want = np.linalg.norm(_closest_on_triangles(p, t[:, 0], t[:, 1], t[:, 2]) - p, axis=1)
    assert tri_id.tolist() == [0] and dist.tolist() == want.tolist()
    only = trimesh.Trimesh([[0, 0, 0], [1, 0, 0]], [[0, 0, 1]], process=False)
    with pytest.raises(ValueError, match="1 of 1 points"):
        closest_points(only, p)
    bad = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, np.nan, 0]], [[0, 1, 2]], process=False)
    with pytest.raises(ValueError, match="non-finite"):
        closest_points(bad, p)
