"""The observed convergence order of `bench rod` (solver.rod.bench.convergence)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.rod.bench import GRAVITY, PROPS, convergence, observed_orders, ubend_path


def test_observed_orders_of_a_power_law():
    """Changes C h^p at h halving (and thirding) give back p; zero / NaN give NaN."""
    for p in (1.0, 1.7, 2.0, 4.0):
        changes = [3.2e-2 * (1.0 / n) ** p for n in (25, 50, 100, 200)]
        assert observed_orders(changes) == pytest.approx([p, p, p], rel=1e-12)
        third = [0.5 * (1.0 / n) ** p for n in (10, 30, 90)]
        assert observed_orders(third, refinement=3.0) == pytest.approx([p, p], rel=1e-12)
    # a sequence that is not a power law: each pair on its own
    assert observed_orders([1.0, 0.25, 0.125]) == pytest.approx([2.0, 1.0], rel=1e-12)
    out = observed_orders([1e-3, 0.0, 1e-5, float("nan"), 1e-7])
    assert all(math.isnan(v) for v in out)
    assert observed_orders([1e-3]) == []


def test_sizes_must_double():
    a, b = ubend_path(1)
    with pytest.raises(ValueError, match="double"):
        convergence(PROPS, a, b, GRAVITY, lambda w, wf: 0.0, sizes=(10, 25))


def test_u_bend_with_gravity_converges_at_second_order():
    """The bench's U-bend (gravity on), 2 waypoints, N = 8 ... 64: the wrench changes
    between N and 2N fall by 4 per doubling (measured p = 2.05, 2.01)."""
    a, b = ubend_path(2)
    scale = np.r_[np.ones(3), np.ones(3) / PROPS.length]

    def rel(w, wf):
        return float(np.linalg.norm((w - wf) * scale) / np.linalg.norm(wf * scale))

    conv = convergence(PROPS, a, b, GRAVITY, rel, sizes=(8, 16, 32, 64))
    assert conv.statuses == [[], [], [], []]
    assert len(conv.change) == 3 and len(conv.orders) == 2
    assert conv.orders == pytest.approx([2.0, 2.0], abs=0.1)
    assert 1e-3 < conv.change[-1] < 1e-2            # a resolved, non-trivial change
    assert conv.to_finest[-1] == conv.change[-1]
    # the change to the finest solve is the geometric tail sum 1 + 1/4 + ... of the order
    assert conv.to_finest[0] == pytest.approx(conv.change[0] * (1 + 1 / 4 + 1 / 16), rel=0.05)
