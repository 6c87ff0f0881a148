"""Geometry checks for ``python -m solver check``: meshes load, patches lie on the plug,
face indices exist, the jaws of each pair face each other."""

from __future__ import annotations

import dataclasses

from solver.errors import InputError
from solver.scenario import Scenario, default_cci


def resolve_mesh_defaults(sc: Scenario) -> Scenario:
    """``sc`` with what it leaves to the meshes filled in: each plug's default CCI (SPEC
    section 3: on the plug axis at the back face). Reads only the meshes of plugs that
    need it; returns ``sc`` itself when none does."""
    from solver.contact import load_mesh

    plugs = []
    for i, plug in enumerate(sc.plugs):
        if plug.cci is None:
            field = f"plugs[{i}].mesh"
            try:
                zmin = float(load_mesh(plug.mesh, plug.mesh_scale, field=field).bounds[0][2])
            except InputError as exc:
                raise exc.with_context(file=sc.path, field=field) from None
            plug = dataclasses.replace(plug, cci=default_cci(zmin))
        plugs.append(plug)
    if all(a is b for a, b in zip(plugs, sc.plugs, strict=True)):
        return sc
    return dataclasses.replace(sc, plugs=tuple(plugs))


def validate_geometry(sc: Scenario) -> list[str]:
    """Load every plug mesh and jaw patch; raise InputError (naming file and key path) on
    bad geometry. Returns warnings: things that are allowed but worth a look."""
    import numpy as np

    from solver.contact import load_mesh
    from solver.contact.pair import build_jaws
    from solver.study import load_pair_patches

    warnings: list[str] = []
    used = {n for c in sc.cables for n in (c.plug_a, c.plug_b) if n is not None}
    for i, plug in enumerate(sc.plugs):
        try:
            mesh = load_mesh(plug.mesh, plug.mesh_scale, field=f"plugs[{i}].mesh")
        except InputError as exc:
            raise exc.with_context(file=plug.mesh) from None
        dropped = mesh.metadata.get("dropped_degenerate_faces", 0)
        if dropped and any(sp.jaw_a_faces or sp.jaw_b_faces for sp in plug.surface_pairs):
            warnings.append(f"plugs[{i}].mesh has {dropped} zero-area triangles, which are "
                            "dropped: face indices count the remaining triangles (as the "
                            "desktop app shows them), not the file's order")
        if not mesh.is_watertight:
            warnings.append(f"plugs[{i}].mesh ({plug.mesh.name}) is not watertight")
        if plug.name not in used:
            warnings.append(f"plug {plug.name!r} is not used by any cable")
        if not plug.surface_pairs:
            warnings.append(f"plug {plug.name!r} has no surface pairs: no grasp forces")
        for j, sp in enumerate(plug.surface_pairs):
            where = f"plugs[{i}].surface_pairs[{j}]"
            try:
                pa, pb = load_pair_patches(sc, plug, sp, mesh)
                axis = None if sp.grasp_axis is None else np.array(sp.grasp_axis)
                build_jaws(pa, pb, sc.settings.friction, sc.settings.pressure, axis)
            except InputError as exc:
                raise exc.with_context(file=sc.path, field=where) from None
            for tag, p in (("jaw_a", pa), ("jaw_b", pb)):
                if p.n_elements < 50:
                    warnings.append(f"{where}.{tag} has only {p.n_elements} triangles; the "
                                    "contact model refines it, curvature stays as meshed")
    return warnings
