"""Grasp-force-minimal trajectories (issue 14, docs/trajectories.md).

`optimize(scenario, out, OptimizeOptions(...))` → `OptimizeResult`;
`write_optimize_outputs(result, out)`; the CLI is ``python -m solver optimize``.
"""

from solver.optimize.command import OptimizeResult, optimize, write_optimize_outputs
from solver.optimize.search import OBJECTIVES, OptimizeOptions

__all__ = ["OBJECTIVES", "OptimizeOptions", "OptimizeResult", "optimize",
           "write_optimize_outputs"]
