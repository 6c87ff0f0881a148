"""One static equilibrium without continuation (:func:`solve_static`).

The solver itself lives in :mod:`newton` (Newton with exact position elimination),
:mod:`steps` (globalisation), :mod:`stability` (eigenpairs of the reduced Hessian),
:mod:`predictor` (tangent predictor) and :mod:`problem` (clamps, states, evaluation).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .model import Discretization, RodProperties, TipBody
from .newton import SolverOptions, StaticResult, newton
from .problem import Clamps, RodState, straight_state


def solve_static(props: RodProperties, n_elements: int,
                 clamp_a: tuple[np.ndarray, np.ndarray],
                 clamp_b: tuple[np.ndarray, np.ndarray] | None,
                 gravity: np.ndarray | tuple[float, float, float] = (0.0, 0.0, -9.81),
                 initial_state: RodState | None = None,
                 tip_force: np.ndarray | None = None,
                 options: SolverOptions | None = None,
                 tip_offset: np.ndarray | None = None) -> StaticResult:
    """One static equilibrium (no continuation).

    ``clamp_a``/``clamp_b``: (position (3,) m, rotation (3,3)) world; the rotation is the
    rod's material frame at that end (d3 = tangent towards s = L at both ends).
    ``clamp_b=None``: end B free. ``tip_force``: dead force on end B (N, world).
    ``tip_offset`` (free end B only): that force acts at ``x_N + R_N tip_offset`` (m,
    material frame at s = L), a body rigidly attached to the end (:class:`model.TipBody`).
    Starts from ``initial_state`` or the straight stress-free rod at clamp A.
    """
    disc = Discretization.build(props, n_elements)
    p_a = np.asarray(clamp_a[0], dtype=float)
    r_a = np.asarray(clamp_a[1], dtype=float)
    tip = None
    if tip_offset is not None:
        if clamp_b is not None:
            raise ValueError("tip_offset needs a free end B (clamp_b=None)")
        tip = TipBody(np.zeros(3) if tip_force is None else np.asarray(tip_force, float),
                      np.asarray(tip_offset, dtype=float).reshape(3))
    clamps = Clamps(p_a, r_a, None, None, tip) if clamp_b is None else Clamps(
        p_a, r_a, np.asarray(clamp_b[0], dtype=float), np.asarray(clamp_b[1], dtype=float))
    loads = disc.node_loads(np.asarray(gravity, dtype=float), tip_force)
    state = initial_state or straight_state(disc, p_a, r_a)
    opt = options or SolverOptions()
    res = newton(disc, clamps, loads, state.frames, opt)
    if options is None and not res.converged and res.iterations >= opt.max_iterations:
        # no continuation to shorten the way: just past a buckling load (e.g. 1.01 x the
        # lateral-torsional one) leaving the unstable state takes ~100 Newton steps, the
        # energy gained per step being tiny; continue from where the budget ran out (only
        # with the default options: a caller's budget is kept)
        more = replace(opt, max_iterations=PATIENCE * opt.max_iterations)
        again = newton(disc, clamps, loads, res.state.frames, more)
        again.iterations += res.iterations
        res = again
    return res


#: budget factor of the second attempt of :func:`solve_static`
PATIENCE = 10


__all__ = ["Clamps", "RodState", "SolverOptions", "StaticResult", "newton",
           "solve_static", "straight_state"]
