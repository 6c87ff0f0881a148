"""Post-buckled lateral-torsional states (issue 17, failure 7): a cantilever loaded at
its tip in the stiff plane buckles sideways at P_cr = 4.013 sqrt(EI_weak GJ) / L^2
(x (1 - EI_weak/EI_stiff)^-1/2, the pre-buckling deflection correction); ``solve_static``
used not to converge at 1.01 - 1.2 P_cr."""

from __future__ import annotations

import numpy as np
import pytest

from solver.rod import RodProperties, SolverOptions, solve_static

L = 1.0
# bending about d1 (deflection along y) soft, about d2 (deflection along x) 100x stiffer
BEAM = RodProperties(EA=1e8, EI1=1.0, EI2=100.0, GJ=0.8, rho_L=0.0, length=L)
P_CR = 4.013 * np.sqrt(BEAM.EI1 * BEAM.GJ) / L**2 / np.sqrt(1.0 - BEAM.EI1 / BEAM.EI2)
CLAMP = (np.zeros(3), np.eye(3))


def tip_loaded(factor: float):
    return solve_static(BEAM, 40, CLAMP, None, gravity=(0.0, 0.0, 0.0),
                        tip_force=np.array([factor * P_CR, 0.0, 0.0]))


def test_below_the_critical_load_stays_in_plane():
    res = tip_loaded(0.95)
    assert res.converged and res.stable
    assert np.abs(res.state.positions[:, 1]).max() < 1e-9


@pytest.mark.parametrize("factor", [1.01, 1.1, 1.2])
def test_post_buckled_states_converge(factor):
    res = tip_loaded(factor)
    assert res.converged and res.stable
    side = np.abs(res.state.positions[:, 1]).max()
    assert side > 0.02 * L                                 # buckled sideways
    # equilibrium of the whole cantilever: clamp reaction = - tip force
    assert res.wrench_a[:3] == pytest.approx([factor * P_CR, 0.0, 0.0], abs=1e-9 * P_CR)


def test_post_buckled_amplitude_grows_with_the_load():
    sides = [np.abs(tip_loaded(f).state.positions[:, 1]).max() for f in (1.01, 1.1, 1.2)]
    assert sides[0] < sides[1] < sides[2]


def _critical_gamma() -> float:
    """gamma = P_cr L^2 / sqrt(EI_weak GJ) of the cantilever tip-loaded at the centroid,
    without pre-buckling deflection: phi'' + gamma^2 (1 - s)^2 phi = 0, phi(0) = 0,
    phi'(1) = 0 (twist angle phi, s = x / L), shooting with scipy (4.01260)."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    def end_slope(g: float) -> float:
        sol = solve_ivp(lambda s, y: [y[1], -g * g * (1 - s) ** 2 * y[0]], (0.0, 1.0),
                        [0.0, 1.0], rtol=1e-12, atol=1e-14)
        return float(sol.y[1, -1])
    return brentq(end_slope, 3.5, 4.5, xtol=1e-13)


def test_critical_load_at_stiffness_ratio_1e4():
    """Failure 9, second figure: at EI_stiff / EI_weak = 1e4 the in-plane state was judged
    stable up to 1.23 P_cr (measured 2026-12-20: +23 %, N = 100 ... 400): the shear
    penalty GA = 1e6 max(EI) / L^2 = 1e10 N makes the full band's condition ~1e14 and its
    Cholesky blind to the lateral mode. On the condensed reduced Hessian (default "auto")
    the bisected critical load is within 3e-5 of gamma sqrt(EI_weak GJ) / L^2 corrected
    for the pre-buckling deflection, 1 / sqrt((1 - EI_w/EI_s)(1 - GJ/EI_s)) (a 1e-4 effect
    here; measured +8.4e-5, +3.0e-5, +1.6e-5 at N = 100, 200, 400)."""
    beam = RodProperties(EA=1e8, EI1=1.0, EI2=1e4, GJ=0.8, rho_L=0.0, length=L)
    p_ref = _critical_gamma() * np.sqrt(beam.EI1 * beam.GJ) / L**2 / np.sqrt(
        (1.0 - beam.EI1 / beam.EI2) * (1.0 - beam.GJ / beam.EI2))
    no_escape = SolverOptions(max_negative_steps=0)

    def in_plane(p: float) -> bool:
        res = solve_static(beam, 200, CLAMP, None, gravity=(0.0, 0.0, 0.0),
                           tip_force=np.array([p, 0.0, 0.0]), options=no_escape)
        return res.converged and res.stable and np.abs(res.state.positions[:, 1]).max() < 1e-9

    lo, hi = 0.9 * p_ref, 1.1 * p_ref
    assert in_plane(lo) and not in_plane(hi)
    for _ in range(24):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if in_plane(mid) else (lo, mid)
    assert lo / p_ref - 1.0 == pytest.approx(3.0e-5, abs=1.5e-5)
