"""Single-jaw contact model: friction capacities against analytic values, 6DLS samples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.contact import JawSurface, Patch, fit_limit_surface, shapes
from solver.contact.pair import auto_refined

MU = 0.5


def _jaw(vertices, faces, mu=MU, pressure="uniform") -> JawSurface:
    patch = auto_refined(Patch.from_arrays(vertices, faces))
    return JawSurface.build(patch, np.array([0.0, 0.0, -1.0]), mu, pressure, "A")


def test_flat_patch_force_capacity_is_mu_n():
    jaw = _jaw(*shapes.rectangle(0.02, 0.01))
    for direction in ([1.0, 0, 0], [0, 1.0, 0], [0.6, 0.8, 0]):
        twist = np.concatenate([direction, [0, 0, 0]])[None]
        assert jaw.slip_support(twist)[0] == pytest.approx(MU * 1.0, rel=1e-12)
        # the frictional wrench opposes the slip with magnitude μN
        w = jaw.friction_wrenches(twist)[0]
        assert np.linalg.norm(w[:3]) == pytest.approx(MU, rel=1e-12)
        assert w[:3] @ np.asarray(direction) == pytest.approx(-MU, rel=1e-12)


def test_disc_torsion_two_thirds_mu_n_r():
    radius = 0.005
    jaw = _jaw(*shapes.disc(radius, n_rings=20, n_sectors=96))
    torsion = jaw.slip_support(np.array([[0, 0, 0, 0, 0, 1.0]]))[0]
    assert torsion == pytest.approx(2.0 / 3.0 * MU * radius, rel=1e-3)


def test_rectangle_torsion_closed_form():
    a, b = 0.02, 0.01
    d = math.hypot(a, b)
    analytic = MU / (12 * a * b) * (2 * a * b * d + a**3 * math.log((b + d) / a)
                                    + b**3 * math.log((a + d) / b))
    assert analytic * 1e3 == pytest.approx(2.96617, abs=1e-5)
    jaw = _jaw(*shapes.rectangle(a, b, na=2, nb=1))        # auto-refined from 4 triangles
    torsion = jaw.slip_support(np.array([[0, 0, 0, 0, 0, 1.0]]))[0]
    assert torsion == pytest.approx(analytic, rel=1e-3)


def test_hertz_pressure_normalised_along_axis():
    jaw = _jaw(*shapes.rectangle(0.02, 0.01), pressure="hertz")
    assert float(jaw.c @ (-jaw.n @ jaw.axis)) == pytest.approx(1.0, rel=1e-12)
    # hertz concentrates pressure at the centre: less torsion than uniform
    uni = _jaw(*shapes.rectangle(0.02, 0.01))
    tw = np.array([[0, 0, 0, 0, 0, 1.0]])
    assert jaw.slip_support(tw)[0] < uni.slip_support(tw)[0]


def test_curved_patch_pressure_sum_shows_wedge_effect():
    alpha = math.pi / 6
    v, f = shapes.cylinder_patch(0.01, alpha, 0.02, n_theta=24, n_len=10)
    jaw = JawSurface.build(Patch.from_arrays(v, f), np.array([-1.0, 0, 0]), MU, "uniform", "A")
    # Σ pA = α / sin α at 1 N along the axis (faceted: within 1e-3)
    assert jaw.total_normal == pytest.approx(alpha / math.sin(alpha), rel=1e-3)


@pytest.mark.parametrize("kind", ["flat", "cylinder"])
def test_sampled_6dls_wrenches_are_support_points(kind):
    if kind == "flat":
        jaw = _jaw(*shapes.rectangle(0.02, 0.01, centre=(0.003, -0.002, 0.01)))
    else:
        v, f = shapes.cylinder_patch(0.01, math.pi / 6, 0.02, n_theta=12, n_len=10)
        jaw = JawSurface.build(Patch.from_arrays(v, f), np.array([-1.0, 0, 0]), MU,
                               "uniform", "A")
    ls, twists, wrenches = fit_limit_surface(jaw, n_twists=300)
    # support value of each sample along its own (negated) twist: μ Σ pᵢAᵢ |v_t,i|
    dissipation = -np.einsum("ki,ki->k", twists, wrenches)
    np.testing.assert_allclose(dissipation, jaw.slip_support(twists), rtol=1e-10, atol=1e-14)
    assert ls.support_check < 1e-10
    # every sample lies inside the friction set: ξ'·w(ξ) ≥ −μΣcᵢ|v_t,i(ξ')| for any ξ'
    rng = np.random.default_rng(3)
    other = rng.standard_normal((200, 6))
    other[:, 3:] /= ls.length
    lhs = -other @ wrenches.T                                  # (200, k)
    bound = jaw.slip_support(other)[:, None]
    assert np.all(lhs <= bound * (1 + 1e-9) + 1e-15)


def test_ellipsoid_fit_rank_and_quality():
    flat = _jaw(*shapes.rectangle(0.02, 0.01))
    ls, _, w = fit_limit_surface(flat, n_twists=400)
    assert ls.rank == 3                      # in-plane force and torsion only
    assert np.all(np.linalg.eigvalsh(ls.A) > -1e-9)
    assert ls.fit_rms < 0.1
    v, f = shapes.cylinder_patch(0.01, math.pi / 6, 0.02, n_theta=12, n_len=10)
    cyl = JawSurface.build(Patch.from_arrays(v, f), np.array([-1.0, 0, 0]), MU, "uniform", "A")
    ls_c, _, _ = fit_limit_surface(cyl, n_twists=400)
    assert ls_c.rank == 6
    assert np.all(np.linalg.eigvalsh(ls_c.A) > 0)
    assert ls_c.fit_rms < 0.15
    # the denormalised ellipsoid support |Lᵀu| approximates the exact friction support
    rng = np.random.default_rng(0)
    u = rng.standard_normal((50, 6))
    u[:, 3:] /= ls.length
    exact = flat.slip_support(-u)
    approx = ls.support(u)
    assert np.median(np.abs(approx / exact - 1)) < 0.15


def test_zero_friction_limit_surface_is_empty():
    jaw = _jaw(*shapes.rectangle(0.02, 0.01), mu=0.0)
    ls, _, w = fit_limit_surface(jaw, n_twists=50)
    assert ls.rank == 0 and np.all(w == 0)
