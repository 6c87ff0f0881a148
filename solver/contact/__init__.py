"""Contact model of a two-jaw grasp on a plug: 6DLS (Xu et al.) and exact Coulomb model.

Public API::

    load_mesh(path, unit_scale, field) -> trimesh.Trimesh        # metres, EC frame
    Patch.from_file / Patch.from_faces / patch.refined(max_edge_m)
    SurfacePairModel.build(patch_a, patch_b, mu, pressure, grasp_axis, ...)
    model.required_force(wrench_ec, method) -> ForceResult
    model.required_forces(wrenches, method) -> np.ndarray
    model.summary() -> dict ; model.gws_points(method) -> (k, 6)

Wrenches are ON the plug, EC frame, torque about the EC origin; forces in N.
"""

from solver.contact.jaw import JawSurface
from solver.contact.limit_surface import LimitSurface6D, fit_limit_surface
from solver.contact.mesh import load_mesh, step_supported  # trimesh: on first use
from solver.contact.pair import METHODS, ForceResult, SurfacePairModel, default_grasp_axis
from solver.contact.patches import Patch

__all__ = ["load_mesh", "step_supported", "Patch", "JawSurface", "LimitSurface6D",
           "fit_limit_surface", "SurfacePairModel", "ForceResult", "METHODS",
           "default_grasp_axis"]
