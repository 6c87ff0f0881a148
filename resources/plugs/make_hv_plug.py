"""Parametric high-voltage plug for 50 mm² cables, with four jaw surface pairs.

Run ``python resources/plugs/make_hv_plug.py [outdir]`` to (re)generate the binary STL
files (default ``resources/plugs/hv50/``): ``plug.stl`` and the jaw patches
``sp1_a.stl`` … ``sp4_b.stl``. Import `build_hv_plug` to get the meshes in memory.

Frame and units: every mesh is in millimetres in the plug's EC frame — origin at the
centre of the mating face, +z the insertion direction (from the plug towards the
socket). The body extends to negative z; the cable leaves the back face at
``z = -(housing_length + rear_length)`` on the axis (the CCI frame origin).

Shape: two prismatic sections, each with the cross-section "disk of radius R cut by two
planes |y| = h" (two flat flanks facing ±y, two cylindrical flanks facing ±x):

* the front housing (mating end), ``0 ≥ z ≥ -housing_length``;
* the narrower rear section (cable outlet / strain relief) behind it, down to the back face.

Surface pairs (paper figure 7); jaw A is on the + side of the grasp axis, jaw B on the −:

* SP1 — planar, the flat flanks ±y of the front housing (grasp axis EC y);
* SP2 — non-planar, the cylindrical flanks ±x of the front housing, at the same axial
  position as SP1 (grasp axis EC x);
* SP3 — planar, the flat flanks ±y of the rear section, near the CCI;
* SP4 — non-planar, the cylindrical flanks ±x of the rear section, at the axial position
  of SP3.

Every patch is a subset of the plug mesh's faces (same vertices, same outward normals),
re-exported as its own STL.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

PATCH_NAMES: tuple[str, ...] = tuple(f"sp{i}_{s}" for i in (1, 2, 3, 4) for s in ("a", "b"))
"""Names of the eight jaw patches (file stems)."""


@dataclass(frozen=True)
class HVPlugParams:
    """Dimensions of the plug, all lengths in mm, angles in degrees.

    Front housing (mating end):
        housing_radius: radius of the cylindrical flanks (half the width across EC x).
        housing_half_height: half the distance between the flat flanks (across EC y).
        housing_length: axial length from the mating face (z = 0) backwards.
    Rear section (cable outlet, round cable OD ≈ 14 mm passes through):
        rear_radius, rear_half_height, rear_length: as above; back face at
        z = -(housing_length + rear_length).
    Surface pairs:
        front_patch_offset: axial distance of the SP1/SP2 patch centre from the mating face.
        front_patch_length: axial length of SP1 and SP2.
        sp1_half_width: half width (along EC x) of the SP1 flat patches.
        sp2_half_angle: half the angle each SP2 cylindrical patch wraps (about EC z).
        rear_patch_offset: axial distance of the SP3/SP4 patch centre from the back face.
        rear_patch_length: axial length of SP3 and SP4.
        sp3_half_width: half width (along EC x) of the SP3 flat patches.
        sp4_half_angle: half angle of each SP4 cylindrical patch.
    Triangulation:
        flat_pitch: edge length across the flat flanks.
        arc_pitch_deg: angle per facet of the cylindrical flanks (≤ 3°).
        axial_pitch: axial edge length within the patches.
        coarse_axial_pitch: axial edge length outside the patches.
    """

    housing_radius: float = 19.0
    housing_half_height: float = 13.0
    housing_length: float = 36.0
    rear_radius: float = 17.0
    rear_half_height: float = 12.0
    rear_length: float = 24.0
    front_patch_offset: float = 14.0
    front_patch_length: float = 16.0
    sp1_half_width: float = 10.0
    sp2_half_angle: float = 30.0
    rear_patch_offset: float = 10.0
    rear_patch_length: float = 16.0
    sp3_half_width: float = 9.0
    sp4_half_angle: float = 30.0
    flat_pitch: float = 1.0
    arc_pitch_deg: float = 2.5
    axial_pitch: float = 1.0
    coarse_axial_pitch: float = 6.0

    @property
    def total_length(self) -> float:
        """Mating face to back face (z_EC of the CCI), mm."""
        return self.housing_length + self.rear_length

    def validate(self) -> None:
        """Raise ValueError when the dimensions do not describe a valid plug."""
        for name, value in vars(self).items():
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive, got {value!r}")
        if not self.housing_half_height < self.housing_radius:
            raise ValueError("housing_half_height must be smaller than housing_radius")
        if not (self.rear_half_height < self.rear_radius
                and self.rear_radius <= self.housing_radius
                and self.rear_half_height <= self.housing_half_height):
            raise ValueError("the rear section must fit inside the front housing's outline")
        checks = [
            (self.sp1_half_width, _flat_half(self.housing_radius, self.housing_half_height),
             "sp1_half_width"),
            (self.sp3_half_width, _flat_half(self.rear_radius, self.rear_half_height),
             "sp3_half_width"),
            (self.sp2_half_angle, _arc_half_deg(self.housing_radius, self.housing_half_height),
             "sp2_half_angle"),
            (self.sp4_half_angle, _arc_half_deg(self.rear_radius, self.rear_half_height),
             "sp4_half_angle"),
        ]
        for value, limit, name in checks:
            if not value < limit:
                raise ValueError(f"{name} ({value}) must be smaller than {limit:.4g}")
        f0, f1 = self.front_range
        r0, r1 = self.rear_range
        if not (-self.housing_length < f0 and f1 < 0):
            raise ValueError("SP1/SP2 must lie on the front housing")
        if not (-self.total_length < r0 and r1 < -self.housing_length):
            raise ValueError("SP3/SP4 must lie on the rear section")
        if self.arc_pitch_deg > 3.0:
            raise ValueError("arc_pitch_deg must be at most 3°")

    @property
    def front_range(self) -> tuple[float, float]:
        """Axial range (z_min, z_max) of SP1 and SP2, mm."""
        c = -self.front_patch_offset
        return c - self.front_patch_length / 2, c + self.front_patch_length / 2

    @property
    def rear_range(self) -> tuple[float, float]:
        """Axial range (z_min, z_max) of SP3 and SP4, mm."""
        c = -self.total_length + self.rear_patch_offset
        return c - self.rear_patch_length / 2, c + self.rear_patch_length / 2


def _flat_half(radius: float, half_height: float) -> float:
    return math.sqrt(radius**2 - half_height**2)


def _arc_half_deg(radius: float, half_height: float) -> float:
    return math.degrees(math.asin(half_height / radius))


def _breaks(knots: list[float], pitch: float) -> np.ndarray:
    """Points from knots[0] to knots[-1] through every knot, spacing ≤ pitch."""
    out = [np.array([knots[0]])]
    for lo, hi in zip(knots[:-1], knots[1:], strict=True):
        n = max(1, math.ceil(abs(hi - lo) / pitch - 1e-9))
        out.append(np.linspace(lo, hi, n + 1)[1:])
    return np.concatenate(out)


def _profile(radius: float, half_height: float, patch_half_width: float,
             patch_half_angle_deg: float, p: HVPlugParams
             ) -> tuple[np.ndarray, np.ndarray]:
    """Counter-clockwise outline (N, 2) in mm and a label per segment i → i+1.

    Labels: "+x"/"-x" on the cylindrical patches, "+y"/"-y" on the flat patches, "" else.
    """
    phi0 = math.radians(_arc_half_deg(radius, half_height))
    alpha = math.radians(patch_half_angle_deg)
    pitch = math.radians(p.arc_pitch_deg)
    arc = _breaks([-phi0, -alpha, alpha, phi0], pitch)
    c, w = _flat_half(radius, half_height), patch_half_width
    flat = _breaks([c, w, -w, -c], p.flat_pitch)
    pts, labels = [], []
    # right arc (+x), top flat (+y), left arc (-x), bottom flat (-y); drop the shared last
    # point of each piece (it starts the next one).
    pieces = [
        (np.c_[radius * np.cos(arc), radius * np.sin(arc)], arc, alpha, "+x"),
        (np.c_[flat, np.full_like(flat, half_height)], flat, w, "+y"),
        (np.c_[-radius * np.cos(arc), -radius * np.sin(arc)], arc, alpha, "-x"),
        (np.c_[-flat, np.full_like(flat, -half_height)], flat, w, "-y"),
    ]
    for xy, param, limit, label in pieces:
        mid = 0.5 * (param[:-1] + param[1:])
        pts.append(xy[:-1])
        labels += [label if abs(m) < limit else "" for m in mid]
    return np.concatenate(pts), np.array(labels)


def _wall(profile: np.ndarray, labels: np.ndarray, zs: np.ndarray, patch_z: tuple[float, float]
          ) -> tuple[np.ndarray, np.ndarray]:
    """Triangles (k, 3, 3) of the prism wall between the rings ``zs``, and a label each."""
    n = len(profile)
    a, b = profile, np.roll(profile, -1, axis=0)
    tris, labs = [], []
    z_mid = 0.5 * (zs[:-1] + zs[1:])
    for z_hi, z_lo, zm in zip(zs[:-1], zs[1:], z_mid, strict=True):
        p00 = np.c_[a, np.full(n, z_hi)]
        p10 = np.c_[b, np.full(n, z_hi)]
        p01 = np.c_[a, np.full(n, z_lo)]
        p11 = np.c_[b, np.full(n, z_lo)]
        tris += [np.stack([p00, p01, p11], axis=1), np.stack([p00, p11, p10], axis=1)]
        inside = patch_z[0] < zm < patch_z[1]
        lab = labels if inside else np.full(n, "")
        labs += [lab, lab]
    return np.concatenate(tris), np.concatenate(labs)


def _fan(profile: np.ndarray, z: float) -> np.ndarray:
    """Triangles (N, 3, 3) of a flat convex cap from its centre."""
    n = len(profile)
    centre = np.zeros((n, 3))
    centre[:, 2] = z
    ring = np.c_[profile, np.full(n, z)]
    return np.stack([centre, ring, np.roll(ring, -1, axis=0)], axis=1)


def _zipper(outer: np.ndarray, inner: np.ndarray, z: float) -> np.ndarray:
    """Triangles of the flat annulus between two nested convex outlines (merge by angle)."""
    def ordered(ring: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ang = np.mod(np.arctan2(ring[:, 1], ring[:, 0]), 2 * math.pi)
        start = int(np.argmin(ang))
        ring = np.roll(ring, -start, axis=0)
        ang = np.unwrap(np.roll(ang, -start))
        return np.vstack([ring, ring[:1]]), np.append(ang, ang[0] + 2 * math.pi)

    o, ao = ordered(outer)
    q, aq = ordered(inner)
    i = j = 0
    tris = []
    while i < len(o) - 1 or j < len(q) - 1:
        advance_outer = j == len(q) - 1 or (i < len(o) - 1 and ao[i + 1] <= aq[j + 1])
        if advance_outer:
            tris.append([o[i], o[i + 1], q[j]])
            i += 1
        else:
            tris.append([o[i], q[j + 1], q[j]])
            j += 1
    t = np.array(tris)
    return np.concatenate([t, np.full(t.shape[:2] + (1,), z)], axis=2)


def _orient(tris: np.ndarray, outward: np.ndarray) -> np.ndarray:
    """Flip triangles whose right-hand normal points against ``outward`` (k, 3) or (3,)."""
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    flip = np.einsum("ij,ij->i", n, np.broadcast_to(outward, n.shape)) < 0
    out = tris.copy()
    out[flip, 1], out[flip, 2] = tris[flip, 2], tris[flip, 1]
    return out


def _wall_outward(tris: np.ndarray) -> np.ndarray:
    """Outward direction of prism-wall triangles of a convex section: radial in xy."""
    c = tris.mean(axis=1)
    c[:, 2] = 0.0
    return c


def _axial_breaks(z_top: float, z_bottom: float, patch: tuple[float, float],
                  p: HVPlugParams) -> np.ndarray:
    """Ring z values from z_top down to z_bottom, fine inside the patch range."""
    lo, hi = patch
    upper = _breaks([z_top, hi], p.coarse_axial_pitch)
    middle = _breaks([hi, lo], p.axial_pitch)
    lower = _breaks([lo, z_bottom], p.coarse_axial_pitch)
    return np.concatenate([upper, middle[1:], lower[1:]])


def build_hv_plug(params: HVPlugParams | None = None) -> dict[str, trimesh.Trimesh]:
    """Plug mesh and jaw patches in mm, EC frame: keys "plug", "sp1_a", …, "sp4_b".

    The plug is watertight with outward normals; each patch consists of faces of the plug
    mesh (same vertex coordinates and winding).
    """
    p = params or HVPlugParams()
    p.validate()
    front, front_lab = _profile(p.housing_radius, p.housing_half_height, p.sp1_half_width,
                                p.sp2_half_angle, p)
    rear, rear_lab = _profile(p.rear_radius, p.rear_half_height, p.sp3_half_width,
                              p.sp4_half_angle, p)
    z_step, z_back = -p.housing_length, -p.total_length
    wall_f, lab_f = _wall(front, front_lab,
                          _axial_breaks(0.0, z_step, p.front_range, p), p.front_range)
    wall_r, lab_r = _wall(rear, rear_lab,
                          _axial_breaks(z_step, z_back, p.rear_range, p), p.rear_range)
    names_f = np.array([{"+y": "sp1_a", "-y": "sp1_b", "+x": "sp2_a", "-x": "sp2_b"}.get(s, "")
                        for s in lab_f])
    names_r = np.array([{"+y": "sp3_a", "-y": "sp3_b", "+x": "sp4_a", "-x": "sp4_b"}.get(s, "")
                        for s in lab_r])
    walls = np.concatenate([wall_f, wall_r])
    walls = _orient(walls, _wall_outward(walls))
    caps = [
        _orient(_fan(front, 0.0), np.array([0.0, 0.0, 1.0])),
        _orient(_zipper(front, rear, z_step), np.array([0.0, 0.0, -1.0])),
        _orient(_fan(rear, z_back), np.array([0.0, 0.0, -1.0])),
    ]
    tris = np.concatenate([walls] + caps)
    names = np.concatenate([names_f, names_r, np.full(sum(len(c) for c in caps), "")])
    # shared vertices: identical coordinates by construction, merged exactly
    flat = np.round(tris.reshape(-1, 3), 9)
    verts, inverse = np.unique(flat, axis=0, return_inverse=True)
    faces = inverse.reshape(-1, 3)
    plug = trimesh.Trimesh(verts, faces, process=False)
    out = {"plug": plug}
    for name in PATCH_NAMES:
        idx = np.flatnonzero(names == name)
        patch = plug.submesh([idx], append=True, repair=False)
        out[name] = patch
    return out


def write_hv_plug(outdir: str | Path, params: HVPlugParams | None = None) -> list[Path]:
    """Write plug.stl and the patch STLs (binary, mm) into ``outdir``; return the paths."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, mesh in build_hv_plug(params).items():
        path = outdir / f"{name}.stl"
        path.write_bytes(trimesh.exchange.stl.export_stl(mesh))
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    outdir = Path(args[0]) if args else Path(__file__).resolve().parent / "hv50"
    for path in write_hv_plug(outdir):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
