"""Tangent (Euler) predictor of the frames after a clamp motion."""

from __future__ import annotations

import numpy as np

from . import kernels
from .banded import ScaledHessian, sub_band
from .geometry import logm
from .model import Discretization
from .newton import SolverOptions, full_hessian
from .problem import (
    Clamps,
    Problem,
    RodState,
    cached_evaluation,
    cached_hessian,
    cached_problem,
    linear_step,
)
from .symmetry import pin_family
from .threads import single_blas_thread


def tangent_predictor(disc: Discretization, loads: np.ndarray, state: RodState,
                      band: np.ndarray | None, old_clamps: Clamps, new_clamps: Clamps,
                      options: SolverOptions | None = None
                      ) -> tuple[np.ndarray, np.ndarray | None]:
    """First-order prediction of the frames after a clamp motion, and of the sectional
    force ``t_0`` of the first element (N, world; None for a free end B or when the step
    had to be shortened or the Hessian is not positive definite), the start of the mixed
    Newton iteration.

    Solves the linearised equilibrium ``H_ff dz_f = -(g_f + H_fc dz_c)`` at the old
    equilibrium, with ``dz_c`` the prescribed clamp increments, so the predicted frames
    are consistent with the moved ends to first order. ``band``: full Hessian band at
    ``state`` if known.
    """
    with single_blas_thread():
        return predict(disc, loads, state, band, old_clamps, new_clamps, options)


def predict(disc: Discretization, loads: np.ndarray, state: RodState,
            band: np.ndarray | None, old: Clamps, new: Clamps,
            options: SolverOptions | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`tangent_predictor` for a caller that already limits BLAS threads."""
    opt = options or SolverOptions()
    r = state.frames
    ev = cached_evaluation(state, old, loads)
    prob = cached_problem(state) if ev is not None and band is not None else None
    if prob is None:
        prob = Problem(disc, old, loads)
    if ev is None:
        ev = prob.evaluate(r, None)
    full_band = band if band is not None else prob.add_tip_hessian(
        full_hessian(disc, r, ev, opt), r)
    zc = np.zeros(6 * (disc.n + 1))
    zc[0:3] = new.p_a - old.p_a
    zc[3:6] = logm(old.r_a.T @ new.r_a)
    if not old.free_b:
        zc[-6:-3] = new.p_b - old.p_b
        zc[-3:] = logm(old.r_b.T @ new.r_b)
    g_all = np.concatenate([ev.g_x, ev.g_w], axis=1).ravel()
    lin = cached_hessian(state, full_band, prob)    # its factor is already computed
    if lin is None:
        lin = ScaledHessian(pin_family(disc, old, loads, ev.x,
                                       sub_band(full_band, prob.lo, prob.hi)))
    step = _step(full_band, lin, prob, g_all, zc, r, opt.max_rotation_step)
    out = r.copy()
    force = None
    if step is not None:
        df, scale, out = step
        if not old.free_b and scale == 1.0:
            force = ev.t[0] + df
    out[0] = new.r_a
    if not new.free_b:
        out[-1] = new.r_b
    return out, force


def _step(full_band: np.ndarray, lin: ScaledHessian, prob: Problem, g_all: np.ndarray,
          zc: np.ndarray, r: np.ndarray, max_step: float
          ) -> tuple[np.ndarray, float, np.ndarray] | None:
    """The predictor's linear step from the frames ``r`` (:func:`problem.linear_step`), its
    length (rotation increments capped at ``max_step`` rad) and the frames it leads to:
    ``(df, scale, frames)``, None if the Hessian is not positive definite (one compiled
    call, :func:`kernels.step_frames`)."""
    if kernels.COMPILED:
        cb = lin.factor(0.0)
        if cb is None:
            return None
        _, df, scale, frames = kernels.step_frames(full_band, cb, lin.dsc, g_all, zc,
                                                   prob.lo, prob.hi, r, prob.free, max_step)
        return df, scale, frames
    step = linear_step(full_band, lin, prob, g_all, zc)
    if step is None:
        return None
    dz, df = step
    dw = dz.reshape(-1, 6)[prob.free, 3:]
    big = float(np.abs(dw).max())
    scale = min(1.0, max_step / big) if big > 0.0 else 1.0
    return df, scale, prob.update(r, dw, scale)
