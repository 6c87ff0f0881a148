"""Loads of the plug itself (SPEC 7.3): its weight and its inertia under robot acceleration.

Wrenches are ON the plug, EC frame, torque about the EC origin (N, N·m), like the cable
wrench they are added to.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from solver.frames import Pose

#: Quasi-uniform directions added to the 26 of the cube (SPEC 7.3: at least 100).
N_SPREAD_DIRECTIONS = 100


def force_at(point_ec, force_ec) -> np.ndarray:
    """Wrench (6,) of a force (N, EC frame) acting at a point (m, EC frame)."""
    f = np.asarray(force_ec, float)
    return np.concatenate([f, np.cross(np.asarray(point_ec, float), f)])


def weight_wrench(mass: float, center_of_mass_ec, gravity_world, pose_ec_in_world: Pose
                  ) -> np.ndarray:
    """The plug's weight m·g (g in world, m/s²) at its centre of mass, in the EC frame of a
    plug whose EC frame has the pose ``pose_ec_in_world``."""
    g_ec = pose_ec_in_world.rotation.T @ np.asarray(gravity_world, float)
    return force_at(center_of_mass_ec, mass * g_ec)


def mesh_center_of_mass(mesh) -> tuple[float, float, float]:
    """Centre of mass (m, EC frame) of a plug mesh (trimesh, in metres) of uniform density:
    of the volume when the mesh is closed, else of its surface (SPEC 7.2's default)."""
    c = mesh.center_mass if mesh.is_volume else mesh.centroid
    return tuple(float(v) for v in c)


def cube_directions() -> np.ndarray:
    """The 26 unit directions to the cube's face centres, edge midpoints and corners."""
    d = np.array([v for v in itertools.product((-1, 0, 1), repeat=3) if any(v)], float)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def spread_directions(n: int = N_SPREAD_DIRECTIONS) -> np.ndarray:
    """``n`` quasi-uniform unit directions (Fibonacci sphere)."""
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = math.pi * (3.0 - math.sqrt(5.0)) * k
    r = np.sqrt(1.0 - z * z)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def acceleration_directions() -> np.ndarray:
    """The directions searched for the worst inertial load: cube's 26, then 100 spread."""
    return np.vstack([cube_directions(), spread_directions()])


def inertia_wrenches(mass: float, acceleration: float, center_of_mass_ec,
                     directions: np.ndarray) -> np.ndarray:
    """Wrenches (k, 6) of the force m·a·d at the centre of mass, for unit directions d
    (EC frame). The set is symmetric, so the sign convention of the inertial force does not
    change the worst case."""
    f = mass * acceleration * np.asarray(directions, float)
    c = np.asarray(center_of_mass_ec, float)
    return np.concatenate([f, np.cross(c[None], f)], axis=1)
