"""Globalisation steps of the Newton solver, accepted on the exact reduced energy:
Levenberg-Marquardt damping (positive definite Hessian) and the negative-curvature escape
(indefinite Hessian: saddles, buckling points)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .banded import ScaledHessian
from .problem import Problem
from .stability import lowest_scaled_eigenpair, rotation_mode


@dataclass
class StepOutcome:
    """A globalised step: new frames and energy, the damping shift to continue with, and
    whether a step lowering the energy was found."""

    frames: np.ndarray
    energy: float
    shift: float
    accepted: bool


def capped(dw: np.ndarray, cap: float) -> np.ndarray:
    """``dw`` scaled down so that no node rotates by more than ``cap`` rad."""
    step = float(np.abs(dw).max())
    return dw * (cap / step) if step > cap else dw


def damped_step(prob: Problem, lin: ScaledHessian, r: np.ndarray, g_full: np.ndarray,
                g_red: np.ndarray, energy: float, shift: float, max_rotation: float
                ) -> StepOutcome:
    """Levenberg-Marquardt step on a positive definite Hessian (Armijo on the energy)."""
    roundoff = 1e-13 * (abs(energy) + prob.scale * prob.disc.props.length)
    for _ in range(30):
        d = lin.solve(-g_full, shift)
        if d is None:
            shift = max(4.0 * shift, 1e-10)
            continue
        dw = capped(d.reshape(-1, 6)[:, 3:], max_rotation)
        slope = float(np.sum(g_red * dw))
        r_try = prob.update(r, dw, 1.0)
        e_try = prob.energy(r_try)
        if e_try <= energy + 1e-4 * min(slope, 0.0) + roundoff:
            return StepOutcome(r_try, e_try, 0.0 if shift < 1e-9 else shift / 8.0, True)
        shift = max(4.0 * shift, 1e-10)
    return StepOutcome(r, energy, shift, False)


def _oriented(mode: np.ndarray, g_red: np.ndarray) -> np.ndarray:
    """``mode`` normalised to max 1, signed to descend; at a symmetric point (zero slope)
    the sign of the start vector of the inverse iteration is kept (the documented,
    deterministic imperfection rule of docs/rod.md)."""
    mode = mode / max(float(np.abs(mode).max()), 1e-300)
    return -mode if float(np.sum(g_red * mode)) > 0.0 else mode


def escape_step(prob: Problem, lin: ScaledHessian, r: np.ndarray, g_full: np.ndarray,
                g_red: np.ndarray, energy: float, shift: float, max_rotation: float
                ) -> StepOutcome:
    """Indefinite Hessian (e.g. a compressed straight column): leave the saddle along the
    most negative curvature direction ``v``. The exact reduced energy is scanned along
    ``+-alpha v`` for geometrically spaced amplitudes (largest rotation ``alpha`` from the
    step cap down to ~1e-3 of it), and the shifted Newton step is tried alone and combined
    with the best mode amplitude; the lowest energy below the current one is taken. The
    scan finds the mode amplitude that absorbs the end shortening in one step, instead of
    many small escape steps. Ties (equal energies of +-v, symmetric states) keep the first
    tried, +v."""
    lam, vec, tau = lowest_scaled_eigenpair(lin)
    shift = max(shift / 4.0, tau, 1.5 * max(-lam, 0.0) + 1e-10)
    best_e, best_r = energy, r
    best_alpha = 0.0
    v_rot = vec.reshape(-1, 6)[:, 3:]
    for mode in (rotation_mode(lin.band), v_rot):
        mode = _oriented(mode, g_red)
        alpha = max_rotation
        for _ in range(11):
            for sgn in (1.0, -1.0):
                r_try = prob.update(r, mode, sgn * alpha)
                e_try = prob.energy(r_try)
                if e_try < best_e:
                    best_e, best_r = e_try, r_try
                    best_alpha = sgn * alpha
                    v_rot = mode
            alpha *= 0.5
    for _ in range(12):
        d = lin.solve(-g_full, shift)
        if d is None:
            shift *= 4.0
            continue
        base = d.reshape(-1, 6)[:, 3:]
        for gamma in dict.fromkeys((0.0, best_alpha, 0.5 * best_alpha)):
            dw = capped(base + gamma * v_rot, max_rotation)
            r_try = prob.update(r, dw, 1.0)
            e_try = prob.energy(r_try)
            if e_try < best_e:
                best_e, best_r = e_try, r_try
        break
    if best_e < energy:
        return StepOutcome(best_r, best_e, shift, True)
    return StepOutcome(r, energy, shift, False)
