"""Closest points on a plug mesh, its reused triangle index, and the patch edge checks."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from solver.contact import Patch
from solver.contact.mesh import _closest_on_triangles, closest_points, triangle_index
from solver.contact.patches import _edge_keys
from solver.errors import InputError


def _plug() -> trimesh.Trimesh:
    """A closed, unevenly triangulated test plug (metres): a sphere and a box joined."""
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.008)
    box = trimesh.creation.box(extents=(0.03, 0.01, 0.004))
    return trimesh.util.concatenate([sphere, box])


def _brute_force(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Least distance of each point to every triangle, by the same exact triangle test."""
    tri = np.asarray(mesh.triangles)
    out = np.empty(len(points))
    for i, p in enumerate(points):
        pp = np.repeat(p[None], len(tri), axis=0)
        q = _closest_on_triangles(pp, tri[:, 0], tri[:, 1], tri[:, 2])
        out[i] = np.linalg.norm(q - pp, axis=1).min()
    return out


def test_closest_points_match_brute_force():
    mesh = _plug()
    rng = np.random.default_rng(7)
    points = np.concatenate([rng.uniform(-0.03, 0.03, (150, 3)),      # off the surface
                             np.asarray(mesh.vertices)[::5],           # on corners
                             mesh.triangles_center[::7]])              # inside faces
    best, dist, tri = closest_points(mesh, points)
    np.testing.assert_array_equal(dist, _brute_force(mesh, points))
    np.testing.assert_allclose(np.linalg.norm(best - points, axis=1), dist, atol=1e-15)
    # the triangle returned holds the closest point
    corners = np.asarray(mesh.triangles)[tri]
    q = _closest_on_triangles(points, corners[:, 0], corners[:, 1], corners[:, 2])
    np.testing.assert_array_equal(q, best)


def test_triangle_index_reused_until_the_mesh_changes():
    mesh = _plug()
    first = triangle_index(mesh)
    assert triangle_index(mesh) is first
    assert triangle_index(mesh.copy()) is first           # same triangles, another object
    points = mesh.triangles_center[:20]
    mesh.apply_translation([1e-3, 2e-3, -1e-3])
    moved = triangle_index(mesh)
    assert moved is not first
    np.testing.assert_allclose(moved.cen, first.cen + [1e-3, 2e-3, -1e-3], atol=1e-15)
    _, dist, _ = closest_points(mesh, points)
    np.testing.assert_array_equal(dist, _brute_force(mesh, points))
    assert dist.max() > 1e-4


def test_edge_keys_group_like_unique_rows():
    rng = np.random.default_rng(3)
    for low, high in ((0, 5), (0, 40), (-7, 7)):
        edges = rng.integers(low, high, (300, 2))
        keys = _edge_keys(edges)
        _, inv_rows = np.unique(np.sort(edges, axis=1), axis=0, return_inverse=True)
        _, inv_keys = np.unique(keys, return_inverse=True)
        np.testing.assert_array_equal(inv_keys, inv_rows.ravel())


def test_patch_check_finds_non_manifold_edges():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1.0]]) * 1e-3
    # three triangles on the edge 0-1
    patch = Patch(v, np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]]))
    with pytest.raises(InputError, match="non-manifold"):
        patch.check()
    Patch(v, np.array([[0, 1, 2], [1, 0, 3]])).check()   # two, wound consistently


def test_closest_triangle_ties_and_both_search_branches():
    """One call with points on the surface, within 1 µm of it (the first search: each
    point's own cells) and far off (the second search): the distances are the brute
    force's, and among equally near triangles (a corner's) the first in the index's tie
    order (its radius group, then its id) is returned."""
    mesh = _plug()
    rng = np.random.default_rng(11)
    on = np.asarray(mesh.vertices)[::3]
    points = np.concatenate([on, on[::4] + rng.normal(scale=1e-6, size=on[::4].shape),
                             rng.uniform(-0.1, 0.1, (60, 3))])
    _, dist, tri = closest_points(mesh, points)
    np.testing.assert_array_equal(dist, _brute_force(mesh, points))
    index = triangle_index(mesh)
    all_tri = np.asarray(mesh.triangles)
    for p, t in zip(on, tri[:len(on)], strict=True):
        pp = np.repeat(p[None], len(all_tri), axis=0)
        d = np.linalg.norm(_closest_on_triangles(pp, *all_tri.transpose(1, 0, 2)) - pp, axis=1)
        tied = np.flatnonzero(d == d.min())
        assert len(tied) > 1                               # a corner: several at 0
        assert t == tied[np.argmin(index.rank[tied])]
