"""The 6DLS sampling of one jaw: friction wrenches and slip dissipation from one product."""

from __future__ import annotations

import numpy as np
import pytest

from solver.contact import shapes
from solver.contact.jaw import JawSurface
from solver.contact.limit_surface import sample_twists


@pytest.mark.parametrize("chunks", [1, 3])
def test_friction_and_dissipation_equal_the_separate_calls(chunks):
    """Bit for bit the same as friction_wrenches and slip_support, in one chunk (one
    shared point-velocity product) and in several (the slip support's own product)."""
    patch = shapes.cylinder_pair()[0]
    jaw = JawSurface.build(patch, patch.mean_inward_normal(), 0.5, "uniform", "A")
    tw = sample_twists(jaw, 90, seed=3)
    chunk = len(tw) * jaw.m // chunks
    w, slip = jaw.friction_and_dissipation(tw, chunk)
    assert np.array_equal(w, jaw.friction_wrenches(tw, chunk))
    assert np.array_equal(slip, jaw.slip_support(tw))
    alone, none = jaw.friction_and_dissipation(tw, chunk, dissipation=False)
    assert none is None and np.array_equal(alone, w)
    # the dissipation of a twist is −ξ·w(ξ) (maximum dissipation), to rounding
    np.testing.assert_allclose(-np.einsum("ki,ki->k", tw, w), slip, rtol=1e-12, atol=1e-15)
