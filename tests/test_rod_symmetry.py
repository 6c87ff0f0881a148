"""The symmetry rule applied to the result (solver/rod/symmetry.py) and the physical
neutrality test (newton.is_neutral): a mirrored equilibrium is an equilibrium; only true
zero-stiffness modes count as neutral, not a small physical negative eigenvalue."""

from __future__ import annotations

import numpy as np
import pytest

from solver.rod import RodProperties, solve_path
from solver.rod.banded import ScaledHessian, sub_band
from solver.rod.model import Discretization
from solver.rod.newton import SolverOptions, full_hessian, is_neutral, mode_stiffness
from solver.rod.problem import Clamps, Problem, RodState
from solver.rod.stability import reduced_lowest_eigenvalue
from solver.rod.symmetry import BROKEN, KEPT, NO_REFLECTION, rule_image

L = 0.5
I3 = np.eye(3)
ZERO_G = np.zeros(3)


def _column(props: RodProperties, n: int, d: float):
    sol = solve_path(props, n, [(np.zeros(3), I3)] * 2,
                     [(np.array([0.0, 0.0, L]), I3), (np.array([0.0, 0.0, d * L]), I3)],
                     gravity=ZERO_G)[-1]
    clamps = Clamps(np.zeros(3), I3, np.array([0.0, 0.0, d * L]), I3)
    return sol, clamps


def _band(props, n, clamps, frames):
    disc = Discretization.build(props, n)
    prob = Problem(disc, clamps, disc.node_loads(ZERO_G))
    ev = prob.evaluate(frames, None)
    return disc, prob, ev, sub_band(full_hessian(disc, frames, ev, SolverOptions()), 6, 6 * n)


def test_rule_image_mirrors_onto_the_rules_side():
    props = RodProperties(EA=1e6, EI1=1.0, EI2=3.0, GJ=0.7, rho_L=0.0, length=L)
    n = 20
    sol, clamps = _column(props, n, 0.9)
    straight = RodState(np.repeat(I3[None], n + 1, axis=0),
                        np.linspace(0.0, 0.9 * L, n + 1)[:, None] * np.array([0, 0, 1.0]))
    loads = np.zeros((n + 1, 3))
    state = RodState(sol.node_frames, sol.centerline)
    assert state.positions[n // 2, 1] > 0.05 * L           # the rule's side (+d2)
    # its mirror image (-y) is mapped back onto it
    image, verdict = rule_image(straight, clamps, loads, state, L)
    assert verdict == BROKEN and image is None
    m = RodState(sol.node_frames * np.array([1.0, -1.0, 1.0])[None, :, None],
                 sol.centerline * np.array([1.0, -1.0, 1.0]))
    m.frames[:, :, 1] *= -1.0
    back, verdict = rule_image(straight, clamps, loads, m, L)
    assert verdict == BROKEN
    assert np.abs(back.positions - state.positions).max() < 1e-12
    assert np.abs(back.frames - state.frames).max() < 1e-12
    # the mirrored state is an equilibrium with the same energy (a true symmetry)
    disc, prob, ev, _ = _band(props, n, clamps, m.frames)
    assert np.abs(prob.free_rotation_gradient(ev.g_w)).max() < 1e-8
    assert prob.energy(m.frames) == pytest.approx(sol.energy, rel=1e-12)
    # a state keeping the symmetries: no branch was chosen
    assert rule_image(straight, clamps, loads, straight, L) == (None, KEPT)
    # clamps without a reflection symmetry (end B turned about x and y)
    from solver.rod.geometry import expm
    tilted = Clamps(np.zeros(3), I3, clamps.p_b, expm(np.array([0.1, 0.2, 0.0])))
    assert rule_image(straight, tilted, loads, state, L) == (None, NO_REFLECTION)


def test_neutral_only_for_a_zero_stiffness_mode():
    # isotropic column buckled between clamps on its chord: it can turn about the chord
    # at no cost, the reduced Hessian's lowest eigenvalue is zero to round-off
    iso = RodProperties(EA=1e6, EI1=1.0, EI2=1.0, GJ=0.7, rho_L=0.0, length=L)
    n = 20
    sol, clamps = _column(iso, n, 0.9)
    disc, _, _, band = _band(iso, n, clamps, sol.node_frames)
    lam = reduced_lowest_eigenvalue(band)
    assert abs(lam) < 1e-8 * mode_stiffness(disc)
    assert is_neutral(disc, ScaledHessian(band))
    # the same column with EI2 = 3: the lowest eigenvalue is physical, not neutral
    stiff = RodProperties(EA=1e6, EI1=1.0, EI2=3.0, GJ=0.7, rho_L=0.0, length=L)
    sol, clamps = _column(stiff, n, 0.9)
    disc, _, _, band = _band(stiff, n, clamps, sol.node_frames)
    assert reduced_lowest_eigenvalue(band) > 0.05 * mode_stiffness(disc)
    # the straight compressed column is unstable (negative, far from zero)
    straight = np.repeat(I3[None], n + 1, axis=0)
    disc, _, _, band = _band(stiff, n, clamps, straight)
    assert reduced_lowest_eigenvalue(band) < -1.0 * mode_stiffness(disc)
    assert not is_neutral(disc, ScaledHessian(band))
