"""Post-buckled lateral-torsional states (issue 17, failure 7): a cantilever loaded at
its tip in the stiff plane buckles sideways at P_cr = 4.013 sqrt(EI_weak GJ) / L^2
(x (1 - EI_weak/EI_stiff)^-1/2, the pre-buckling deflection correction); ``solve_static``
used not to converge at 1.01 - 1.2 P_cr."""

from __future__ import annotations

import numpy as np
import pytest

from solver.rod import RodProperties, solve_static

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
