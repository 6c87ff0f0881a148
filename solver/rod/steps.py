"""Globalisation steps of the Newton solver, accepted on the exact reduced energy:
Levenberg-Marquardt damping (positive definite Hessian) and the negative-curvature escape
(indefinite Hessian: saddles, buckling points)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import energy as en
from . import kernels
from .banded import ScaledHessian
from .kernels import ROUNDOFF
from .problem import Problem, closure_correction
from .stability import lowest_scaled_eigenpair, rotation_mode


@dataclass
class StepOutcome:
    """A globalised step: new frames and energy, the damping shift to continue with, and
    whether a step lowering the energy was found."""

    frames: np.ndarray
    energy: float
    shift: float
    accepted: bool
    symmetric: bool = False   # escape: the branch was chosen by the symmetry rule


#: relative slope |g.v| / (|g| |v|) below which a state counts as symmetric w.r.t. mode v
SYMMETRY_TOL = 1e-8


@dataclass
class Corrector:
    """Second-order (closure) correction of trial steps (:func:`problem.closure_correction`)
    at one iterate: its full Hessian band and sectional force of the first element."""

    full_band: np.ndarray
    t_ref: np.ndarray

    def energy(self, prob: Problem, lin: ScaledHessian, r_try: np.ndarray, shift: float,
               limit: float) -> tuple[float, np.ndarray]:
        """Energy of ``r_try``; if above ``limit``, of its corrected frames if lower.
        Returns (energy, frames)."""
        e, ct = prob.energy_chords(r_try)
        if e <= limit or ct is None:
            return e, r_try
        r2 = closure_correction(self.full_band, lin, prob, r_try, ct, self.t_ref, shift)
        if r2 is None:
            return e, r_try
        e2 = prob.energy(r2)
        return (e2, r2) if e2 < e else (e, r_try)


def _trial_energy(prob: Problem, lin: ScaledHessian, r_try: np.ndarray, shift: float,
                  limit: float, corr: Corrector | None) -> tuple[float, np.ndarray]:
    if corr is None:
        return prob.energy(r_try), r_try
    return corr.energy(prob, lin, r_try, shift, limit)


def capped(dw: np.ndarray, cap: float) -> np.ndarray:
    """``dw`` scaled down so that no node rotates by more than ``cap`` rad."""
    step = float(np.abs(dw).max())
    return dw * (cap / step) if step > cap else dw


def damped_step(prob: Problem, lin: ScaledHessian, r: np.ndarray, g_full: np.ndarray,
                g_red: np.ndarray, energy: float, shift: float, max_rotation: float,
                corr: Corrector | None = None) -> StepOutcome:
    """Levenberg-Marquardt step on a positive definite Hessian (Armijo on the energy);
    ``corr``: second-order closure correction of rejected trials."""
    roundoff = ROUNDOFF * (abs(energy) + prob.scale * prob.disc.props.length)
    for _ in range(30):
        d = lin.solve(-g_full, shift)
        if d is None:
            shift = max(4.0 * shift, 1e-10)
            continue
        dw = capped(d.reshape(-1, 6)[:, 3:], max_rotation)
        slope = float(np.sum(g_red * dw))
        limit = energy + 1e-4 * min(slope, 0.0) + roundoff
        e_try, r_try = _trial_energy(prob, lin, prob.update(r, dw, 1.0), shift, limit, corr)
        if e_try <= limit:
            return StepOutcome(r_try, e_try, 0.0 if shift < 1e-9 else shift / 8.0, True)
        shift = max(4.0 * shift, 1e-10)
    return StepOutcome(r, energy, shift, False)


def midpoint_shift(prob: Problem, r: np.ndarray, mode: np.ndarray) -> np.ndarray:
    """First-order displacement (world, m per unit amplitude) of the middle node of the
    centre line for the body rotation increments ``mode`` (free nodes, (k, 3)): each
    element chord ``h R_e e3`` turns by ``R_e (w_e x e3)``."""
    n = prob.disc.n
    w = np.zeros((n + 1, 3))
    w[prob.free] = mode
    half = n // 2
    turned = np.cross(w[:half], np.array([0.0, 0.0, 1.0]))
    return prob.disc.h * np.einsum("eij,ej->i", r[:half], turned)


def _oriented(prob: Problem, r: np.ndarray, mode: np.ndarray, g_red: np.ndarray
              ) -> tuple[np.ndarray, bool]:
    """``mode`` normalised to max 1 and signed to descend. At a symmetric state (slope
    below :data:`SYMMETRY_TOL`, both signs equivalent) the deterministic imperfection rule
    of docs/rod.md picks the sign: the middle of the centre line moves towards +d1 of
    clamp A (if that component vanishes, +d2). Returns (mode, symmetric?)."""
    mode = mode / max(float(np.abs(mode).max()), 1e-300)
    slope = float(np.sum(g_red * mode))
    if abs(slope) > SYMMETRY_TOL * float(np.linalg.norm(g_red)) * float(np.linalg.norm(mode)):
        return (-mode if slope > 0.0 else mode), False
    shift = midpoint_shift(prob, r, mode)
    ref = prob.clamps.r_a
    c1, c2 = float(shift @ ref[:, 0]), float(shift @ ref[:, 1])
    size = max(float(np.linalg.norm(shift)), 1e-300)
    key = c1 if abs(c1) > 1e-6 * size else c2
    return (-mode if key < 0.0 else mode), True


#: escape: shift floor of the Newton step, of the softest smooth mode's stiffness
ESCAPE_SHIFT_RTOL = 1e-3


def smallest_shift(prob: Problem, lin: ScaledHessian) -> float:
    """Shift (of the Jacobi-scaled Hessian) from which the escape step searches one making
    it positive definite: 1e-8, or less if that would add more than
    :data:`ESCAPE_SHIFT_RTOL` x the softest smooth mode's stiffness (``mode_stiffness``,
    N*m/rad) to a rotation dof. The scaled shift ``s`` adds ``s D_ii`` to dof i, and the
    rotation diagonal is dominated by the shear penalty (~GA h): with a stiff EA the
    default 1e-8 damped the bending modes by ~25 % and Newton converged only linearly
    (issue 17 case 5: ~3x per iteration near the buckled column)."""
    disc = prob.disc
    stiff = float(disc.bend.min() * np.pi**2 * disc.h / disc.props.length**2)
    rot = (np.arange(lin.band.shape[1]) % 6) >= 3
    diag = float(np.abs(lin.band[0][rot]).max())
    return min(1e-8, ESCAPE_SHIFT_RTOL * stiff / max(diag, 1e-300))


#: escape: the amplitudes scanned along each mode (halvings of the step cap)
ESCAPE_AMPLITUDES = 11


def escape_step(prob: Problem, lin: ScaledHessian, r: np.ndarray, g_full: np.ndarray,
                g_red: np.ndarray, energy: float, shift: float, max_rotation: float,
                corr: Corrector | None = None) -> StepOutcome:
    """Indefinite Hessian (e.g. a compressed straight column): leave the saddle along the
    most negative curvature direction ``v``. The exact reduced energy is scanned along
    ``+-alpha v`` for geometrically spaced amplitudes (largest rotation ``alpha`` from the
    step cap down to ~1e-3 of it), and the shifted Newton step is tried alone and combined
    with the best mode amplitude; the lowest energy below the current one is taken. The
    scan finds the mode amplitude that absorbs the end shortening in one step, instead of
    many small escape steps. Ties (equal energies of +-v, symmetric states) keep the first
    tried, +v. The trial energies run as one compiled call where :func:`compiled_scan`
    holds (:func:`kernels.escape_scan`, the same numbers as the Python scan)."""
    lam, vec, tau = lowest_scaled_eigenpair(lin, smallest_shift(prob, lin))
    shift = max(shift / 4.0, tau, 1.5 * max(-lam, 0.0) + 1e-10)
    v_rot = vec.reshape(-1, 6)[:, 3:]
    tie = 1e-12 * (abs(energy) + prob.scale * prob.disc.props.length)
    modes = [_oriented(prob, r, mode, g_red) for mode in (rotation_mode(lin.band), v_rot)]
    scan_shift = shift
    base = None
    for _ in range(12):
        d = lin.solve(-g_full, shift)
        if d is None:
            shift *= 4.0
            continue
        base = d.reshape(-1, 6)[:, 3:]
        break
    scan = None
    if compiled_scan(prob):
        scan = _compiled_scan(prob, lin, r, modes, v_rot, base, energy, tie, scan_shift,
                              shift, max_rotation, corr)
    if scan is None:
        best_e, best_r, best_alpha, best = _mode_scan(prob, lin, r, modes, energy, tie,
                                                      scan_shift, max_rotation, corr)
        if base is not None:
            v = v_rot if best < 0 else modes[best][0]
            best_e, best_r = _newton_trials(prob, lin, r, base, v, best_alpha, best_e,
                                            best_r, shift, max_rotation, corr)
    else:
        best_e, best_r, best = scan
    if best_e < energy:
        return StepOutcome(best_r, best_e, shift, True, best >= 0 and modes[best][1])
    return StepOutcome(r, energy, shift, False)


def compiled_scan(prob: Problem) -> bool:
    """Whether :func:`escape_step` takes its trial energies in one compiled call: the
    compiled kernels and no tip body (whose energy the compiled scan does not add)."""
    return kernels.COMPILED and prob.clamps.tip is None


def _compiled_scan(prob: Problem, lin: ScaledHessian, r: np.ndarray,
                   modes: list[tuple[np.ndarray, bool]], v_rot: np.ndarray,
                   base: np.ndarray | None, energy: float, tie: float, scan_shift: float,
                   shift: float, max_rotation: float, corr: Corrector | None
                   ) -> tuple[float, np.ndarray, int] | None:
    """:func:`_mode_scan` and :func:`_newton_trials` in one compiled call
    (:func:`kernels.escape_scan`): ``(best energy, its frames, index of the mode that
    gave it or -1)``, None if a trial needs the Python path (an element rotation near
    pi)."""
    disc, c = prob.disc, prob.clamps
    correct = corr is not None
    full = corr.full_band if correct else np.zeros((1, 6 * (disc.n + 1)))
    t_ref = corr.t_ref if correct else np.zeros(3)
    flags, best_e, _, best, best_r = kernels.escape_scan(
        r, prob.free, np.stack([modes[0][0], modes[1][0], v_rot]), ESCAPE_AMPLITUDES,
        max_rotation, energy, tie, base, correct, full,
        lin.factor(scan_shift) if correct else None,
        lin.factor(shift) if correct and base is not None else None, lin.dsc, t_ref,
        prob.lo, disc.h, disc.axial, disc.bend, en.COS_MAX_ELEMENT_ROTATION, prob.cum,
        prob.loads, c.p_a, c.p_b)
    if flags != 0:
        return None
    return best_e, (best_r if best_e < energy else r), best


def _mode_scan(prob: Problem, lin: ScaledHessian, r: np.ndarray,
               modes: list[tuple[np.ndarray, bool]], energy: float, tie: float, shift: float,
               max_rotation: float, corr: Corrector | None
               ) -> tuple[float, np.ndarray, float, int]:
    """The escape's scan along ``+-alpha mode`` for each oriented mode (``(mode,
    symmetric?)``, max 1) and :data:`ESCAPE_AMPLITUDES` halvings of ``max_rotation``:
    ``(lowest energy, its frames, its signed amplitude, index of its mode)``, ``(energy,
    r, 0, -1)`` if none is below ``energy``."""
    best_e, best_r = energy, r
    best_alpha = 0.0
    best = -1
    for which, (mode, _) in enumerate(modes):
        alpha = max_rotation
        for _ in range(ESCAPE_AMPLITUDES):
            e_p, r_p = _trial_energy(prob, lin, prob.update(r, mode, alpha), shift, best_e,
                                     corr)
            e_m, r_m = _trial_energy(prob, lin, prob.update(r, mode, -alpha), shift, best_e,
                                     corr)
            # +mode wins ties (round-off between mirror images): the symmetry rule
            e_try, r_try, sgn = (e_m, r_m, -1.0) if e_m < e_p - tie else (e_p, r_p, 1.0)
            if e_try < best_e:
                best_e, best_r = e_try, r_try
                best_alpha = sgn * alpha
                best = which
            alpha *= 0.5
    return best_e, best_r, best_alpha, best


def _newton_trials(prob: Problem, lin: ScaledHessian, r: np.ndarray, base: np.ndarray,
                   v_rot: np.ndarray, best_alpha: float, best_e: float, best_r: np.ndarray,
                   shift: float, max_rotation: float, corr: Corrector | None
                   ) -> tuple[float, np.ndarray]:
    """The shifted Newton step's rotation increments ``base`` alone and combined with the
    scan's best amplitude of its mode ``v_rot`` (and half of it), capped: the lowest
    energy and frames, starting from the scan's ``(best_e, best_r)``."""
    for gamma in dict.fromkeys((0.0, best_alpha, 0.5 * best_alpha)):
        dw = capped(base + gamma * v_rot, max_rotation)
        e_try, r_try = _trial_energy(prob, lin, prob.update(r, dw, 1.0), shift, best_e, corr)
        if e_try < best_e:
            best_e, best_r = e_try, r_try
    return best_e, best_r
