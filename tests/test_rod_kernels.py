"""The compiled element Hessian kernel equals the numpy reference (and so the analytic
Hessian, which tests/test_rod_exact.py checks against central differences)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solver.rod import RodProperties, kernels
from solver.rod import energy as en
from solver.rod.model import Discretization

pytestmark = pytest.mark.skipif(not kernels.COMPILED, reason="numba not installed")


@pytest.mark.parametrize("n, spread", [(6, 0.9), (40, 0.05), (3, 2.0)])
def test_compiled_hessians_equal_numpy(n, spread):
    """Random frames and positions; ``spread`` (rad) sets the relative rotations across
    elements (above 0.5 the closed forms instead of the series are used)."""
    rng = np.random.default_rng(n)
    props = RodProperties(EA=3e6, EI1=0.7, EI2=1.9, GJ=0.4, rho_L=0.3, length=0.4)
    disc = Discretization.build(props, n)
    steps = Rotation.from_rotvec(rng.uniform(-spread, spread, (n, 3)) / np.sqrt(3)).as_matrix()
    r = np.empty((n + 1, 3, 3))
    r[0] = np.eye(3)
    for i in range(n):
        r[i + 1] = r[i] @ steps[i]
    x = np.concatenate([np.zeros((1, 3)), np.cumsum(
        disc.h * (r[:-1, :, 2] + 0.01 * rng.normal(size=(n, 3))), axis=0)])
    loads = disc.node_loads(np.array([0.0, 0.0, -9.81]))
    _, _, et = en.gradient(disc, r, x, loads)
    fast = en.element_hessians_analytic(disc, r, et)
    ref = en.element_hessians_numpy(disc, r, et)
    assert np.abs(fast - ref).max() <= 1e-12 * np.abs(ref).max()
    # chord data (relative rotations, J_l, compliances) against the numpy path
    got = en.chord_terms(disc, r, loads)
    want = en._chord_terms(disc, r, loads)
    for g, w in zip(got[:5], want[:5], strict=True):
        assert np.abs(g - w).max() <= 1e-13 * max(np.abs(w).max(), 1e-300)
    for key in ("pp", "pp2"):
        assert np.abs(got[5][key] - want[5][key]).max() <= 1e-13 * np.abs(want[5][key]).max()
    # element energy and gradient terms (compiled with the chord data's frame cache, numpy
    # without it)
    sig = rng.normal(scale=50.0, size=(n, 3))
    dx = np.diff(x, axis=0)
    fast_t = en.element_terms(r[:-1], r[1:], dx, disc, sig=sig, phi=got[4], frame=got[5])
    ref_t = en.element_terms(r[:-1], r[1:], dx, disc, sig=sig, phi=got[4], frame=None)
    for name in ("energy", "g_wa", "g_wb", "g_dx", "jli", "u", "dmat", "g_phi", "th2", "bt",
                 "dbt", "uu"):
        g, w = getattr(fast_t, name), getattr(ref_t, name)
        # beta'/th in closed form (th >= 0.1) cancels ~6 digits: its round-off differs
        tol = 1e-9 if name == "dbt" else 1e-12
        assert np.abs(g - w).max() <= tol * max(np.abs(w).max(), 1e-300), name


def test_compiled_frame_update_and_band_scaling():
    from solver.rod.banded import shift_index
    from solver.rod.geometry import expm

    rng = np.random.default_rng(3)
    r = Rotation.random(11, random_state=1).as_matrix()
    dw = rng.normal(size=(9, 3)) * 0.7
    dw[0] = 1e-6                                             # the small-angle branch
    want = r.copy()
    want[1:-1] = r[1:-1] @ expm(0.8 * dw)
    assert np.abs(kernels.rotate(r, slice(1, -1), dw, 0.8) - want).max() < 1e-14
    band = rng.normal(size=(12, 60))
    dsc = rng.uniform(0.5, 2.0, 60)
    idx, outside = shift_index(12, 60)
    ref = band * (np.append(dsc, 0.0)[idx] * dsc)
    ref[outside] = band[outside]
    assert np.abs(kernels.scale_band(band, dsc) - ref).max() < 1e-14


@pytest.mark.parametrize("n", [2, 7, 60])
def test_compiled_assembly_and_band_product_round_like_numpy(n, monkeypatch):
    """The compiled band assembly and band matrix-vector product give the numpy code's
    numbers bit for bit (same additions in the same order): path following near
    degenerate states (an isotropic column at a bifurcation) depends on round-off, so the
    kernels must not change it."""
    from solver.rod.banded import band_matvec

    rng = np.random.default_rng(n)
    props = RodProperties(EA=3e6, EI1=0.7, EI2=1.9, GJ=0.4, rho_L=0.3, length=0.4)
    disc = Discretization.build(props, n)
    h9 = rng.normal(size=(n, 9, 9))
    ab = rng.normal(size=(12, 6 * (n + 1)))
    v = rng.normal(size=6 * (n + 1))
    fast_band, fast_y = en.assemble_band(disc, h9), band_matvec(ab, v)
    fast_window = band_matvec(ab[:, 3:20], v[3:20])          # a non-contiguous window
    monkeypatch.setattr(kernels, "COMPILED", False)
    assert np.array_equal(fast_band, en.assemble_band(disc, h9))
    assert np.array_equal(fast_y, band_matvec(ab, v))
    assert np.array_equal(fast_window, band_matvec(ab[:, 3:20], v[3:20]))
    # and the product is H v of the dense symmetric matrix
    m = v.size
    dense = np.zeros((m, m))
    for k in range(12):
        j = np.arange(m - k)
        dense[j + k, j] = ab[k, j]
        dense[j, j + k] = ab[k, j]
    assert np.abs(fast_y - dense @ v).max() <= 1e-12 * np.abs(dense).sum(axis=1).max()
