"""Loading plug and patch meshes (STL, OBJ, PLY; STEP when cascadio is importable).

All meshes are returned in metres, in the frame they were modelled in (the EC frame for
plug meshes and patch files). ``unit_scale`` is the factor from the file's length unit to
metres (``1e-3`` for a file in millimetres).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import trimesh

from solver.errors import InputError

MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb", ".gltf")
STEP_SUFFIXES = (".step", ".stp")


def step_supported() -> bool:
    """True when STEP files can be read (trimesh delegates STEP to ``cascadio``)."""
    return importlib.util.find_spec("cascadio") is not None


def load_mesh(path: str | Path, unit_scale: float, field: str = "mesh") -> trimesh.Trimesh:
    """Load a triangle mesh and scale it to metres.

    Parameters
    ----------
    path: mesh file (STL, OBJ, PLY; STEP/STP when ``cascadio`` is installed).
    unit_scale: metres per file unit (``1e-3`` for millimetres).
    field: key path named in errors.

    Returns a single :class:`trimesh.Trimesh` (scenes are concatenated) with merged
    vertices and degenerate (zero-area) triangles removed. A closed plug mesh is oriented
    with outward normals.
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
    try:
        loaded = trimesh.load(str(p), force="mesh", process=True)
    except Exception as exc:  # noqa: BLE001 - trimesh raises many types
        raise InputError(f"cannot read mesh: {exc}", file=p, field=field) from exc
    if not isinstance(loaded, trimesh.Trimesh):
        raise InputError("file holds no triangle mesh", file=p, field=field)
    mesh = clean_mesh(loaded, file=p, field=field)
    mesh.apply_scale(float(unit_scale))
    return mesh


def clean_mesh(mesh: trimesh.Trimesh, *, file: str | Path | None = None,
               field: str = "mesh") -> trimesh.Trimesh:
    """Merge vertices, drop degenerate triangles, orient closed meshes outward.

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
    out = trimesh.Trimesh(vertices=verts, faces=np.asarray(mesh.faces)[keep], process=True)
    if out.is_watertight and out.volume < 0:
        out.invert()
    return out
