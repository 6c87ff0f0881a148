"""The tangent predictor reuses the factored Hessian of the solve it continues from."""

from __future__ import annotations

import numpy as np

from solver.rod.bench import GRAVITY, PROPS, ubend_path
from solver.rod.model import Discretization
from solver.rod.newton import newton
from solver.rod.path import solve_path
from solver.rod.predictor import predict
from solver.rod.problem import Clamps, Problem, RodState, cached_hessian


def test_predictor_with_the_solve_s_factor_equals_a_fresh_one():
    """Bit-identical prediction (frames and end force) with the cached ScaledHessian of
    the Newton solve and with one built afresh from the same band; the cache is only used
    for exactly that band."""
    n = 20
    disc = Discretization.build(PROPS, n)
    loads = disc.node_loads(GRAVITY)
    a, b = ubend_path(8)
    old = Clamps(a[1][0], a[1][1], b[1][0], b[1][1])
    new = Clamps(a[2][0], a[2][1], b[2][0], b[2][1])
    wp = solve_path(PROPS, n, a[:2], b[:2], GRAVITY)[1]
    res = newton(disc, old, loads, wp.node_frames)
    assert res.converged and res.state.cache is not None
    prob = Problem(disc, old, loads)
    lin = cached_hessian(res.state, res.hessian_band, prob)
    assert lin is not None and lin.factor(0.0) is not None
    assert cached_hessian(res.state, res.hessian_band.copy(), prob) is None   # another band
    fresh_state = RodState(res.state.frames, res.state.positions)           # no cache
    f1, t1 = predict(disc, loads, res.state, res.hessian_band, old, new)
    f2, t2 = predict(disc, loads, fresh_state, res.hessian_band, old, new)
    assert np.array_equal(f1, f2)
    assert t1 is not None and np.array_equal(t1, t2)
    # and the prediction is a first-order step towards the new equilibrium
    sol = newton(disc, new, loads, f1, force0=t1)
    assert sol.converged and sol.iterations <= 4
