"""Geometry checks for ``python -m solver check``: meshes load, patches lie on the plug,
face indices exist, the jaws of each pair face each other."""

from __future__ import annotations

from solver.scenario import Scenario


def validate_geometry(sc: Scenario) -> list[str]:
    """Load every plug mesh and jaw patch; raise InputError on bad geometry.

    Returns warnings (things that are allowed but worth a look).
    """
    from solver.contact import load_mesh
    from solver.contact.checks import check_pair
    from solver.pipeline import load_pair_patches

    warnings: list[str] = []
    for i, plug in enumerate(sc.plugs):
        mesh = load_mesh(plug.mesh, plug.mesh_scale, field=f"plugs[{i}].mesh")
        for j, sp in enumerate(plug.surface_pairs):
            pa, pb = load_pair_patches(sc, plug, sp)
            warnings += check_pair(mesh, pa, pb, field=f"plugs[{i}].surface_pairs[{j}]",
                                   file=sc.path)
    return warnings
