"""Analytic test and benchmark surfaces (triangulated), in metres.

These build the patches used by the verification tests and the benchmark: flat
rectangles and discs and cylindrical jaw patches, each with OUTWARD normals of the plug
(the plug lies on the side opposite to the normal).
"""

from __future__ import annotations

import numpy as np


def _frame(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    helper = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(helper, n)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    return e1, e2, n


def rectangle(a: float, b: float, centre=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0),
              na: int = 20, nb: int = 10, u_dir=None) -> tuple[np.ndarray, np.ndarray]:
    """Flat a × b rectangle (m), centred at ``centre``, outward normal ``normal``.

    ``u_dir`` (optional) is the direction of side a; it is made orthogonal to the normal.
    Returns (vertices (k,3), faces (m,3)) with counter-clockwise winding about the normal.
    """
    e1, e2, n = _frame(normal)
    if u_dir is not None:
        u = np.asarray(u_dir, float)
        u = u - (u @ n) * n
        e1 = u / np.linalg.norm(u)
        e2 = np.cross(n, e1)
    s = np.linspace(-a / 2, a / 2, na + 1)
    t = np.linspace(-b / 2, b / 2, nb + 1)
    ss, tt = np.meshgrid(s, t, indexing="ij")
    verts = np.asarray(centre, float) + ss.reshape(-1, 1) * e1 + tt.reshape(-1, 1) * e2
    faces = _grid_faces(na, nb)
    return verts, faces


def _grid_faces(na: int, nb: int) -> np.ndarray:
    idx = np.arange((na + 1) * (nb + 1)).reshape(na + 1, nb + 1)
    v00 = idx[:-1, :-1].ravel()
    v10 = idx[1:, :-1].ravel()
    v01 = idx[:-1, 1:].ravel()
    v11 = idx[1:, 1:].ravel()
    return np.concatenate([np.stack([v00, v10, v11], 1), np.stack([v00, v11, v01], 1)])


def disc(radius: float, centre=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0),
         n_rings: int = 20, n_sectors: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """Flat disc of ``radius`` (m): a fan of rings, outward normal ``normal``.

    The outer polygon has ``n_sectors`` vertices on the circle; its area is slightly less
    than πR² (relative deficit ≈ (2π/n_sectors)²/6).
    """
    e1, e2, n = _frame(normal)
    c = np.asarray(centre, float)
    verts = [c]
    faces: list[list[int]] = []
    ang = np.linspace(0.0, 2 * np.pi, n_sectors, endpoint=False)
    ring_prev: list[int] = [0] * n_sectors
    for k in range(1, n_rings + 1):
        r = radius * k / n_rings
        start = len(verts)
        for a in ang:
            verts.append(c + r * (np.cos(a) * e1 + np.sin(a) * e2))
        ring = list(range(start, start + n_sectors))
        for j in range(n_sectors):
            j2 = (j + 1) % n_sectors
            if k == 1:
                faces.append([0, ring[j], ring[j2]])
            else:
                faces.append([ring_prev[j], ring[j], ring[j2]])
                faces.append([ring_prev[j], ring[j2], ring_prev[j2]])
        ring_prev = ring
    return np.asarray(verts), np.asarray(faces, dtype=np.int64)


def cylinder_patch(radius: float, half_angle: float, length: float, centre_angle: float = 0.0,
                   axis: int = 2, n_theta: int = 24, n_len: int = 20,
                   centre=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Patch of a cylinder of ``radius`` (m) about a coordinate axis through ``centre``.

    Covers angles ``centre_angle ± half_angle`` (rad, measured in the plane normal to the
    axis from the next axis, e.g. from +x for axis z) and ``length`` along the axis,
    centred. Vertices lie on the cylinder (facets are chords); normals point outward.
    """
    th = centre_angle + np.linspace(-half_angle, half_angle, n_theta + 1)
    zz = np.linspace(-length / 2, length / 2, n_len + 1)
    tt, hh = np.meshgrid(th, zz, indexing="ij")
    p = np.stack([radius * np.cos(tt).ravel(), radius * np.sin(tt).ravel(), hh.ravel()], 1)
    verts = p
    if axis == 0:
        verts = np.stack([p[:, 2], p[:, 0], p[:, 1]], 1)
    elif axis == 1:
        verts = np.stack([p[:, 1], p[:, 2], p[:, 0]], 1)
    verts = verts + np.asarray(centre, float)
    faces = _grid_faces(n_theta, n_len)
    return verts, faces


def closed_box(size=(0.02, 0.01, 0.03), centre=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Closed box (m) with outward normals (a plug stand-in)."""
    from solver.contact.mesh import trimesh_module

    box = trimesh_module().creation.box(extents=size)
    box.apply_translation(centre)
    return np.asarray(box.vertices), np.asarray(box.faces)


def flat_pair(a: float = 0.02, b: float = 0.01, gap: float = 0.01, na: int = 20, nb: int = 10):
    """Two facing a × b rectangles at x = ∓gap/2 (jaw A at −x pushing +x). Returns Patches."""
    from solver.contact.patches import Patch

    va, fa = rectangle(a, b, centre=(-gap / 2, 0, 0), normal=(-1, 0, 0), na=na, nb=nb,
                       u_dir=(0, 0, 1))
    vb, fb = rectangle(a, b, centre=(gap / 2, 0, 0), normal=(1, 0, 0), na=na, nb=nb,
                       u_dir=(0, 0, 1))
    return Patch.from_arrays(va, fa, "jaw_a"), Patch.from_arrays(vb, fb, "jaw_b")


def cylinder_pair(radius: float = 0.01, half_angle: float = np.pi / 6, length: float = 0.02,
                  n_theta: int = 24, n_len: int = 20):
    """Two cylindrical jaws about the z axis centred on −x (A) and +x (B). Returns Patches."""
    from solver.contact.patches import Patch

    va, fa = cylinder_patch(radius, half_angle, length, centre_angle=np.pi, n_theta=n_theta,
                            n_len=n_len)
    vb, fb = cylinder_patch(radius, half_angle, length, centre_angle=0.0, n_theta=n_theta,
                            n_len=n_len)
    return Patch.from_arrays(va, fa, "jaw_a"), Patch.from_arrays(vb, fb, "jaw_b")


def disc_pair(radius: float = 0.005, gap: float = 0.01, n_rings: int = 20, n_sectors: int = 96):
    """Two facing discs at x = ∓gap/2. Returns Patches."""
    from solver.contact.patches import Patch

    va, fa = disc(radius, centre=(-gap / 2, 0, 0), normal=(-1, 0, 0), n_rings=n_rings,
                  n_sectors=n_sectors)
    vb, fb = disc(radius, centre=(gap / 2, 0, 0), normal=(1, 0, 0), n_rings=n_rings,
                  n_sectors=n_sectors)
    return Patch.from_arrays(va, fa, "jaw_a"), Patch.from_arrays(vb, fb, "jaw_b")


def sphere_cap_pair(radius: float = 0.01, half_angle: float = np.pi / 6, gap: float = 0.0,
                    n_rings: int = 8, n_sectors: int = 24):
    """Two spherical caps of a ball of ``radius`` (m) about ∓x (jaw A at −x), each
    covering polar angles ≤ ``half_angle`` (rad). ``gap`` shifts the caps apart along x.
    Returns Patches."""
    from solver.contact.patches import Patch

    out = []
    for sign, name in ((-1.0, "jaw_a"), (1.0, "jaw_b")):
        flat, faces = disc(half_angle, normal=(sign, 0, 0), n_rings=n_rings,
                           n_sectors=n_sectors)
        theta = np.linalg.norm(flat[:, 1:], axis=1)
        scale = np.where(theta > 0, np.sin(theta) / np.where(theta > 0, theta, 1.0), 1.0)
        verts = np.column_stack([sign * radius * np.cos(theta) + sign * gap / 2,
                                 radius * scale * flat[:, 1], radius * scale * flat[:, 2]])
        out.append(Patch.from_arrays(verts, faces, name))
    return tuple(out)


def v_groove_pair(flank_angle: float = np.pi / 4, flank: float = 0.006, length: float = 0.02,
                  gap: float = 0.01, n_flank: int = 6, n_len: int = 20):
    """Two V-ridges of the plug (ridge along z at x = ∓gap/2) seated in V-groove jaws.

    Each ridge has two flat flanks of width ``flank`` (m) whose outward normals make
    ``flank_angle`` (rad) with the grasp axis ∓x. Returns Patches.
    """
    from solver.contact.patches import Patch

    c, s = np.cos(flank_angle), np.sin(flank_angle)
    out = []
    for sx, name in ((-1.0, "jaw_a"), (1.0, "jaw_b")):
        verts, faces = [], []
        for sy in (1.0, -1.0):
            d = np.array([-sx * s, sy * c, 0.0])           # from the ridge along the flank
            normal = np.array([sx * c, sy * s, 0.0])
            centre = np.array([sx * gap / 2, 0.0, 0.0]) + d * flank / 2
            v, f = rectangle(flank, length, centre=centre, normal=normal, na=n_flank,
                             nb=n_len, u_dir=d)
            faces.append(f + sum(len(x) for x in verts))
            verts.append(v)
        out.append(Patch.from_arrays(np.concatenate(verts), np.concatenate(faces), name))
    return tuple(out)
