"""Cable mechanics: quasi-static geometrically exact (Kirchhoff) rod finite elements.

Public API: :class:`RodProperties`, :func:`solve_path` returning one
:class:`WaypointSolution` per waypoint, :func:`solve_static` for a single state, and
:class:`Cancelled`. Frames: a clamp rotation passed here IS the rod's material frame at
that end (columns d1, d2, d3; d3 the tangent from s = 0 towards s = L at both ends).
Wrenches are exerted BY the cable ON the clamp, world components, torque about the clamp
point.
"""

from .model import RodProperties, TipBody
from .path import Cancelled, PathOptions, WaypointSolution, solve_path
from .statics import RodState, SolverOptions, StaticResult, solve_static

__all__ = ["Cancelled", "PathOptions", "RodProperties", "RodState", "SolverOptions",
           "StaticResult", "TipBody", "WaypointSolution", "solve_path", "solve_static"]
