"""Newton on the frames with exact position elimination: one static equilibrium.

For fixed node frames the energy is quadratic in the positions; they are eliminated
exactly, so the unknowns are the interior node frames (and the frame of a free end B).
Each iteration assembles the full banded Hessian (positions and rotations), whose Newton
step restricted to the rotations equals the Newton step of the reduced problem (Schur
complement), then updates the frames on the group ``R_i <- R_i expm(dw_i)``.

Mixed formulation (clamped end B): the iterate is (frames, sectional force ``t_0`` of the
first element), the positions follow from force balance and the constitutive law summed
from clamp A, and the end-B closure gap is prescribed in the linearised equilibrium; the
Newton update of the end force comes from the linearised reaction, so a small frame error
never turns into a large false axial force (error x EA). Steps are accepted on the exact
reduced energy. If the undamped step fails or the Hessian is indefinite, the iterate is
reset to the exact elimination and Levenberg-Marquardt damping / negative-curvature escape
steps are used (:mod:`steps`); a solution is only accepted when the Hessian there is
positive definite (a stable equilibrium).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import energy as en
from . import kernels
from .banded import ScaledHessian, sparse_band_matvec, sub_band
from .model import Discretization
from .problem import Clamps, Evaluation, Problem, RodState, linear_step
from .stability import condense, condensed_lowest_eigenvalue, reduced_lowest_eigenvalue
from .steps import Corrector, damped_step, escape_step
from .symmetry import family_pin, pin_family, rotation_axis
from .threads import single_blas_thread

#: energy round-off allowance (multiples of kernels.ROUNDOFF (|E| + scale L)) within which a full
#: Newton step is judged by its residual instead (see _Newton._undamped)
ROUNDOFF_SLACK = 1e3


@dataclass
class SolverOptions:
    """Newton settings. Tolerances are relative to the moment scale max(EI)/L + |load| L."""

    rtol: float = 1e-10
    max_iterations: int = 40
    max_rotation_step: float = 0.6      # rad, per node and Newton step
    fd_step: float = 1e-5               # rad, finite-difference step (analytic_hessian off)
    central_differences: bool = True
    analytic_hessian: bool = True       # exact element Hessians (else finite differences)
    mixed: bool = True                  # keep the end force as a Newton unknown (clamped B)
    line_search_min: float = 1.0 / 256
    max_negative_steps: int | None = None   # give up after this many escape steps (None: no)
    fitted_force: bool = True           # globalise at the fitted force (Problem.fitted_evaluation)
    # stability of a converged state: "band" (Cholesky of the full [x, w] band), "condensed"
    # (lowest eigenvalue of the condensed reduced Hessian, accurate at high stiffness
    # contrast, one Lanczos solve per converged state), "auto" (condensed where the band's
    # condition estimate exceeds CONDENSED_ABOVE)
    stability: str = "auto"


@dataclass
class StaticResult:
    """Outcome of one static solve. Wrenches: exerted BY the cable ON the clamp, world
    components, torque about the clamp point, ``[F (N), T (N*m)]`` (NaN if not converged).
    ``residual``: max free-rotation gradient, N*m. ``energy``: elastic + load potential, J.
    ``section_forces`` (N,3) world, N. ``hessian_band``: full lower band (all dofs) of the
    last Hessian."""

    converged: bool
    reason: str
    residual: float
    iterations: int
    state: RodState
    energy: float
    wrench_a: np.ndarray
    wrench_b: np.ndarray | None
    stable: bool
    negative_curvature_steps: int = 0
    section_forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    hessian_band: np.ndarray | None = None
    symmetric_escapes: int = 0   # escape steps whose branch the symmetry rule chose
    neutral: bool = False        # stable only up to a zero-stiffness mode (is_neutral)


def element_hessians(disc: Discretization, r: np.ndarray, x: np.ndarray, et: en.ElementTerms,
                     opt: SolverOptions) -> np.ndarray:
    """Element Hessians: analytic by default, finite differences on request."""
    if opt.analytic_hessian:
        return en.element_hessians_analytic(disc, r, et)
    return en.element_hessians(disc, r, x, et, opt.fd_step, opt.central_differences)


def full_hessian(disc: Discretization, r: np.ndarray, ev: Evaluation, opt: SolverOptions
                 ) -> np.ndarray:
    """Full lower band (12, 6(N+1)) of the Hessian at the iterate ``(r, ev)``."""
    return en.assemble_band(disc, element_hessians(disc, r, ev.x, ev.et, opt))


#: negative-curvature steps of a solve after which globalised steps start from the fitted
#: force (:meth:`_Newton._restart`)
FIT_AFTER_NEGATIVE_STEPS = 1
#: shift (of the Jacobi-scaled Hessian, diagonal 1) regularising the Newton step at a
#: neutral equilibrium (:meth:`_Newton._neutral_step`)
NEUTRAL_SHIFT = 1e-9
#: smallest eigenvalue of the reduced Hessian still counted as zero, relative to the
#: stiffness of the softest smooth mode (:func:`mode_stiffness`)
NEUTRAL_RTOL = 1e-5


#: values of ``SolverOptions.stability``
STABILITY_TESTS = ("auto", "band", "condensed")
#: :func:`band_condition` above which ``SolverOptions(stability="auto")`` decides the
#: stability of converged states on the condensed reduced Hessian: the band's error in
#: the lowest eigenvalue, measured ~1.5e-3 eps x the condition (docs/rod.md, failure 9),
#: is then above ~3e-7 of it
CONDENSED_ABOVE = 1e12


def band_condition(disc: Discretization) -> float:
    """Condition estimate of the Jacobi-scaled full [x, w] Hessian band:
    ``max(EA, GA) L^2 / min(EI) N^2`` (axial and shear entries ~EA/h against the softest
    mode's eigenvalue ~EI h / L^2)."""
    p = disc.props
    return float(disc.axial.max() * p.length**2 / disc.bend[:2].min() * disc.n**2)


def mode_stiffness(disc: Discretization) -> float:
    """Eigenvalue scale of the reduced Hessian (N*m/rad, Euclidean metric of the nodal
    rotation increments) of the softest smooth mode: ``min(EI1, EI2, GJ) pi^2 h / L^2``
    (a half-wave rotation field of unit norm over the nodes)."""
    return float(disc.bend.min() * np.pi**2 * disc.h / disc.props.length**2)


def is_neutral(disc: Discretization, lin: ScaledHessian) -> bool:
    """Positive semi-definite up to round-off: the lowest eigenvalue of the reduced
    Hessian (positions eliminated) is zero within :data:`NEUTRAL_RTOL` of
    :func:`mode_stiffness`. Such an equilibrium is one of a continuous family (e.g. an
    isotropic rod, EI1 = EI2, whose bent shape can turn about the chord between clamps on
    it at no energy cost): no descent exists, Cholesky fails by round-off. A state that is
    merely close to a bifurcation (a small but physical negative eigenvalue, e.g. the
    planar arch of issue 17 case 4 past its swing instability) is not neutral: the
    Jacobi-scaled eigenvalue used before could not tell the two apart (it is ~1e-8 x the
    physical one when the shear penalty dominates the diagonal)."""
    return reduced_lowest_eigenvalue(lin.band) >= -NEUTRAL_RTOL * mode_stiffness(disc)


def newton(disc: Discretization, clamps: Clamps, loads: np.ndarray, frames0: np.ndarray,
           options: SolverOptions | None = None, force0: np.ndarray | None = None
           ) -> StaticResult:
    """Minimise the energy from the initial frames ``frames0`` (ends are overwritten).

    ``force0``: initial sectional force ``t_0`` of the first element, N, world (e.g. from
    the tangent predictor); None starts from the exact position elimination.
    """
    with single_blas_thread():
        return solve(disc, clamps, loads, frames0, options, force0)


def solve(disc: Discretization, clamps: Clamps, loads: np.ndarray, frames0: np.ndarray,
          options: SolverOptions | None = None, force0: np.ndarray | None = None
          ) -> StaticResult:
    """:func:`newton` for a caller that already limits BLAS threads (path following:
    entering the limit costs ~40 us, paid once per path)."""
    return _Newton(disc, clamps, loads, options or SolverOptions()).run(frames0, force0)


class _Newton:
    """State of one Newton solve (see :func:`newton`)."""

    def __init__(self, disc: Discretization, clamps: Clamps, loads: np.ndarray,
                 opt: SolverOptions):
        self.disc = disc
        self.clamps = clamps
        self.loads = loads
        if opt.stability not in STABILITY_TESTS:
            raise ValueError(f"SolverOptions.stability must be one of {STABILITY_TESTS}, "
                             f"got {opt.stability!r}")
        self.opt = opt
        self.prob = Problem(disc, clamps, loads)
        self.iterations = 0
        self.negative_steps = 0
        self.symmetric_escapes = 0
        self.neutral = False
        self.shift = 0.0
        self.full_band: np.ndarray | None = None
        self.lin: ScaledHessian | None = None   # scaled free-dof Hessian of full_band
        self.pd_here: bool | None = None   # Hessian positive definite at the iterate?
        # (evaluation, lowest eigenvalue of the condensed reduced Hessian there)
        self.condensed_lambda: tuple[Evaluation, float] | None = None
        self.ev_now: Evaluation | None = None   # the iterate of the current Hessian
        self._condensed: bool | None = None   # _condensed_test, fixed per solve
        # the rotation symmetry of the problem (fixed clamps and loads), for family_pin
        self.axis = rotation_axis(disc.props.EI1, disc.props.EI2, clamps, loads,
                                  disc.props.length)

    def _failure(self, r: np.ndarray, reason: str, residual: float, energy: float,
                 ev: Evaluation | None) -> StaticResult:
        nan6 = np.full(6, np.nan)
        x = np.full((self.disc.n + 1, 3), np.nan) if ev is None else ev.x
        forces = np.zeros((0, 3)) if ev is None else ev.t
        return StaticResult(
            converged=False, reason=reason, residual=residual, iterations=self.iterations,
            state=RodState(r, x), energy=energy, wrench_a=nan6,
            wrench_b=None if self.clamps.free_b else nan6.copy(), stable=False,
            negative_curvature_steps=self.negative_steps, section_forces=forces,
            hessian_band=self.full_band, symmetric_escapes=self.symmetric_escapes)

    def _success(self, r: np.ndarray, residual: float, energy: float, ev: Evaluation
                 ) -> StaticResult:
        w_a, w_b = self.prob.wrenches(r, ev)
        state = RodState(r, ev.x)
        state.cache = (self.clamps.copy(), np.array(self.loads, dtype=float), r.copy(), ev,
                       self.full_band, self.lin, self.prob)
        return StaticResult(
            converged=True, reason="", residual=residual, iterations=self.iterations,
            state=state, energy=energy, wrench_a=w_a, wrench_b=w_b, stable=True,
            negative_curvature_steps=self.negative_steps, section_forces=ev.t,
            hessian_band=self.full_band, symmetric_escapes=self.symmetric_escapes,
            neutral=self.neutral)

    def run(self, frames0: np.ndarray, force0: np.ndarray | None) -> StaticResult:
        opt, prob = self.opt, self.prob
        r = frames0.copy()
        prob.fix_ends(r)
        t0 = None
        if force0 is not None and opt.mixed and not self.clamps.free_b:
            t0 = np.asarray(force0, dtype=float).copy()
        length = self.disc.props.length
        fast = self._undamped_start(r, t0) if self._compiled_loop() else None
        if fast is not None:
            r, ev, energy, roundoff = fast
        else:
            try:
                ev = prob.evaluate(r, t0)
            except en.GeometryError as exc:
                return self._failure(r, f"initial state invalid: {exc}", np.inf, np.nan, None)
            energy = prob.energy_at(ev)
            roundoff = (kernels.ROUNDOFF * (abs(energy) + prob.scale * length)
                        if np.isfinite(energy) else 0.0)
        while True:
            g_red = prob.free_rotation_gradient(ev.g_w)
            if kernels.COMPILED:
                res = kernels.max_abs(g_red)
                tol = opt.rtol * (prob.scale + kernels.max_abs(ev.t) * length)
            else:
                res = float(np.abs(g_red).max())
                tol = opt.rtol * (prob.scale + float(np.abs(ev.t).max()) * length)
            if not math.isfinite(res):
                return self._failure(r, "non-finite residual", res, energy, ev)
            if res <= tol and self.pd_here:
                if ev.gap is None:
                    if not self._condensed_test() or self._condensed_lowest(r, ev) > 0.0:
                        return self._success(r, res, energy, ev)
                    self.pd_here = False   # unstable after all: leave it (escape steps)
                    continue
                ev = prob.evaluate(r, None, ev.ct)   # close the gap exactly, then re-check
                continue
            if self.iterations >= opt.max_iterations:
                return self._failure(
                    r, f"no convergence in {opt.max_iterations} Newton iterations", res,
                    energy, ev)
            self.iterations += 1
            h9, lin = self._hessian(r, ev)
            self.ev_now = ev
            pd = lin.positive_definite
            if res <= tol and ev.gap is None and self._condensed_test():
                # the stability of the converged state, decided accurately
                pd = self._condensed_lowest(r, ev, h9) > 0.0
            self.pd_here = pd
            if res <= tol and ev.gap is None and (
                    pd or (self.neutral and self._is_neutral(lin))):
                if not pd:
                    return self._success(r, res, energy, ev)
                continue
            g_all = np.concatenate([ev.g_x, ev.g_w], axis=1).ravel()
            if pd and self.shift == 0.0:
                moved = self._undamped(r, ev, lin, g_all, energy, roundoff)
                if moved is not None:
                    r, ev, energy = moved
                    continue
            if ev.gap is not None and ev.exact_g_red is None:
                # globalise at the exact elimination at the same frames (or, if its force is
                # a closure error, at the fitted mixed state)
                ev = self._restart(r, ev.ct)
                self.pd_here = None
                continue
            g_full, g_red = self._step_gradients(ev, g_all, g_red)
            corr = None if self.clamps.free_b else Corrector(self.full_band, ev.t[0])
            if pd:
                out = damped_step(prob, lin, r, g_full, g_red, energy,
                                  max(self.shift, 1e-10), opt.max_rotation_step, corr)
            else:
                moved = self._neutral_step(r, ev, lin, g_full, energy, roundoff)
                if moved is not None:
                    r, ev, energy = moved
                    continue
                if opt.max_negative_steps is not None and \
                        self.negative_steps >= opt.max_negative_steps:
                    return self._failure(
                        r, f"indefinite Hessian after {self.negative_steps} negative-curvature "
                        f"steps (residual {res:.3e} N*m)", res, energy, ev)
                self.negative_steps += 1
                out = escape_step(prob, lin, r, g_full, g_red, energy, self.shift,
                                  opt.max_rotation_step, corr)
                self.symmetric_escapes += int(out.symmetric)
            if not out.accepted:
                if res <= 10.0 * tol and pd:
                    return self._success(r, res, energy, ev)
                if res <= 10.0 * tol and self._is_neutral(lin):
                    self.neutral = True
                    return self._success(r, res, energy, ev)
                return self._failure(r, f"no descent step found (residual {res:.3e} N*m)",
                                     res, energy, ev)
            self.pd_here = False
            self.shift = 0.0 if out.shift < 1e-9 else out.shift / 8.0
            r = out.frames
            ev = self._restart(r, None)
            energy = out.energy

    def _compiled_loop(self) -> bool:
        """Whether the start and the undamped iterations run as one compiled loop
        (:meth:`_undamped_start`): the compiled kernels, exact Hessians, no tip body, no
        rotation family (its pin changes the band) and no condensed stability test."""
        return (kernels.COMPILED and self.opt.analytic_hessian and self.clamps.tip is None
                and self.axis is None and not self._condensed_test())

    def _undamped_start(self, r: np.ndarray, t0: np.ndarray | None
                        ) -> tuple[np.ndarray, Evaluation, float, float] | None:
        """The start evaluation and the undamped iterations from the frames ``r`` (ends
        fixed) and the mixed state's force ``t0`` in one compiled call
        (:func:`kernels.undamped_newton`), bit for bit the iterations :meth:`run` would
        take: sets the iteration count, :attr:`pd_here` and the last Hessian, and returns
        ``(frames, evaluation, energy, roundoff)`` of the loop top where :meth:`run`
        continues (converged, or an iteration that needs a globalised step, which it
        repeats); None if the start needs the Python path (invalid geometry, an element
        rotation near pi)."""
        disc, prob, opt, c = self.disc, self.prob, self.opt, self.clamps
        code, its, pd, energy, roundoff, has_gap, has_hess, r, ch, st, hs = \
            kernels.undamped_newton(
                r, t0, opt.mixed, prob.free, prob.lo, prob.hi, disc.h, disc.axial, disc.bend,
                en.COS_MAX_ELEMENT_ROTATION, prob.cum, prob.loads, c.p_a, c.p_b,
                en.NODE_PERM, en.NODE_SIGN, opt.rtol, prob.scale, disc.props.length,
                opt.max_iterations, opt.max_rotation_step, ROUNDOFF_SLACK)
        if code == kernels.FAST_NOT_STARTED:
            return None
        self.iterations = its
        self.pd_here = None if pd < 0 else pd == 1
        if has_hess:
            _, self.full_band, band, dsc, scaled, cb = hs
            self.lin = ScaledHessian.from_parts(band, dsc, scaled, cb)
        p, chord0, s, phi, pp, pp2, _ = ch
        ct = (p, chord0, s, prob.cum, phi, {"pp": pp, "pp2": pp2})
        x, t, sig, _, e, g_wa, g_wb, g_dx, jli, u, d, g_phi, th2, bt, dbt, uu, g_x, g_w = st
        et = en.ElementTerms(e, g_wa, g_wb, g_dx, jli, phi, u, sig, d, g_phi, th2, bt, dbt,
                             uu)
        gap = c.p_b - x[-1] if has_gap else None
        return r, Evaluation(x, t, sig, gap, g_x, g_w, et, ct), energy, roundoff

    def _hessian(self, r: np.ndarray, ev: Evaluation) -> tuple[np.ndarray, ScaledHessian]:
        """Element Hessians at the iterate ``(r, ev)``; sets the full band
        (:attr:`full_band`) and the scaled free-dof Hessian (:attr:`lin`, with its
        factor: the compiled :func:`kernels.hessian_system` in one call where no tip body
        or family pin modifies the band)."""
        disc, prob, et = self.disc, self.prob, ev.et
        fused = (kernels.COMPILED and self.opt.analytic_hessian and self.clamps.tip is None
                 and et.th2 is not None and (self.axis is None or family_pin(
                     disc, self.clamps, self.loads, ev.x, self.axis) is None))
        if fused:
            h9, full, band, dsc, scaled, cb = kernels.hessian_system(
                r[:-1], et.phi, et.u, et.sig, et.dmat, et.jli, et.th2, et.bt, et.dbt,
                et.g_phi, disc.axial, disc.bend, disc.h, en.NODE_PERM, en.NODE_SIGN,
                prob.lo, prob.hi)
            self.full_band = full
            self.lin = ScaledHessian.from_parts(band, dsc, scaled, cb)
            return h9, self.lin
        h9 = element_hessians(disc, r, ev.x, et, self.opt)
        self.full_band = prob.add_tip_hessian(en.assemble_band(disc, h9), r)
        self.lin = ScaledHessian(pin_family(disc, self.clamps, self.loads, ev.x,
                                            sub_band(self.full_band, prob.lo, prob.hi),
                                            self.axis))
        return h9, self.lin

    def _condensed_lowest(self, r: np.ndarray, ev: Evaluation, h9: np.ndarray | None = None
                          ) -> float:
        """Lowest eigenvalue (N*m/rad) of the condensed reduced Hessian at the iterate
        ``(r, ev)`` (:func:`stability.condense`; ``h9``: its element Hessians if known),
        computed once per iterate."""
        if self.condensed_lambda is None or self.condensed_lambda[0] is not ev:
            if h9 is None:
                h9 = element_hessians(self.disc, r, ev.x, ev.et, self.opt)
            pin = family_pin(self.disc, self.clamps, self.loads, ev.x, self.axis)
            tip = self.clamps.tip
            lam = condensed_lowest_eigenvalue(condense(
                h9, self.clamps.free_b, pin,
                None if tip is None else tip.hessian(r[-1])))
            self.condensed_lambda = (ev, lam)
        return self.condensed_lambda[1]

    def _is_neutral(self, lin: ScaledHessian) -> bool:
        """:func:`is_neutral` at this iterate, on the condensed lowest eigenvalue where
        that decided the stability (:meth:`_condensed_test`)."""
        if self.condensed_lambda is not None and self.condensed_lambda[0] is self.ev_now:
            return self.condensed_lambda[1] >= -NEUTRAL_RTOL * mode_stiffness(self.disc)
        return is_neutral(self.disc, lin)

    def _condensed_test(self) -> bool:
        """Decide the stability of converged states on the condensed reduced Hessian
        (:func:`stability.condense`) instead of the full band's Cholesky:
        ``SolverOptions.stability`` "condensed", or "auto" where the band's round-off
        would blur the lowest eigenvalue (:func:`band_condition` above
        :data:`CONDENSED_ABOVE`). A rotation family's mode is pinned there as in the band
        (:func:`symmetry.family_pin`)."""
        if self._condensed is None:
            mode = self.opt.stability
            self._condensed = mode == "condensed" or (
                mode == "auto" and band_condition(self.disc) > CONDENSED_ABOVE)
        return self._condensed

    def _restart(self, r: np.ndarray, ct: tuple | None) -> Evaluation:
        """The state a globalised step starts from (:meth:`Problem.fitted_evaluation`);
        the plain exact elimination with ``SolverOptions(fitted_force=False)``."""
        if not (self.opt.mixed and self.opt.fitted_force) or \
                self.negative_steps < FIT_AFTER_NEGATIVE_STEPS:
            return self.prob.evaluate(r, None, ct)
        return self.prob.fitted_evaluation(r, ct)

    def _step_gradients(self, ev: Evaluation, g_all: np.ndarray, g_red: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
        """Right-hand side of the globalised steps on the free dofs and the reduced
        gradient (of the exact reduced energy). At a mixed state the right-hand side
        includes the linearised response to closing the end-B gap (as in the undamped
        step), so the step stays on the closure to first order."""
        prob = self.prob
        if ev.gap is None:
            return g_all.reshape(-1, 6)[prob.free].ravel(), g_red
        rhs = g_all + sparse_band_matvec(self.full_band, prob.clamp_increments(ev.gap))
        return rhs[prob.lo:prob.hi], ev.exact_g_red

    def _neutral_step(self, r: np.ndarray, ev: Evaluation, lin: ScaledHessian,
                      g_full: np.ndarray, energy: float, roundoff: float
                      ) -> tuple[np.ndarray, Evaluation, float] | None:
        """Semi-definite Hessian (a zero-stiffness mode, :func:`is_neutral`): the Newton
        step regularised by the shift :data:`NEUTRAL_SHIFT` (no motion along the neutral mode),
        accepted if it halves the residual without raising the energy beyond round-off.
        Near such states the energy decrease of a step is below round-off, so the energy
        alone cannot accept it (and the escape finds no descent)."""
        if not self._is_neutral(lin):
            return None
        d = lin.solve(-g_full, 10.0 * NEUTRAL_SHIFT)
        if d is None:
            return None
        prob = self.prob
        dw = d.reshape(-1, 6)[:, 3:]
        big = float(np.abs(dw).max())
        if not big <= self.opt.max_rotation_step:
            return None
        r_try = prob.update(r, dw, 1.0)
        e_try, ct = prob.energy_chords(r_try)
        if not e_try <= energy + ROUNDOFF_SLACK * roundoff:
            return None
        try:
            ev_new = prob.evaluate(r_try, None, ct)
        except en.GeometryError:
            return None
        res_old = float(np.abs(prob.free_rotation_gradient(ev.g_w)).max())
        res_new = float(np.abs(prob.free_rotation_gradient(ev_new.g_w)).max())
        if not res_new <= 0.5 * res_old:
            return None
        self.neutral = True
        self.pd_here = False
        return r_try, ev_new, e_try

    def _trial(self, r: np.ndarray, lin: ScaledHessian, g_all: np.ndarray,
               zc: np.ndarray | None) -> tuple | None:
        """The undamped step from ``r`` (:func:`problem.linear_step`, clamp increments
        ``zc``), its length (rotation increments capped at ``max_rotation_step``) and the
        exact reduced energy at the trial frames: ``(df, scale, r_try, e_try, ct)``, None if
        the Hessian is not positive definite (one compiled call,
        :func:`kernels.trial_step`)."""
        prob, opt = self.prob, self.opt
        if kernels.COMPILED:
            cb = lin.factor(0.0)
            if cb is None:
                return None
            disc, c = self.disc, self.clamps
            _, df, scale, r_try, flags, e, chords = kernels.trial_step(
                self.full_band, cb, lin.dsc, g_all, zc, prob.lo, prob.hi, r, prob.free,
                opt.max_rotation_step, disc.h, disc.axial, disc.bend,
                en.COS_MAX_ELEMENT_ROTATION, prob.cum, prob.loads, c.p_a, c.p_b)
            return (df, scale, r_try) + prob.compiled_energy(r_try, flags, e, chords)
        step = linear_step(self.full_band, lin, prob, g_all, zc)
        if step is None:
            return None
        dz, df = step
        dw = dz.reshape(-1, 6)[prob.free, 3:]
        big = float(np.abs(dw).max())
        scale = min(1.0, opt.max_rotation_step / big) if big > 0.0 else 1.0
        r_try = prob.update(r, dw, scale)
        return (df, scale, r_try) + prob.energy_chords(r_try)

    def _undamped(self, r: np.ndarray, ev: Evaluation, lin: ScaledHessian, g_all: np.ndarray,
                  energy: float, roundoff: float
                  ) -> tuple[np.ndarray, Evaluation, float] | None:
        """The undamped (mixed) Newton step if it does not increase the exact reduced
        energy: (frames, evaluation, energy), else None."""
        prob, opt = self.prob, self.opt
        trial = self._trial(r, lin, g_all, prob.clamp_increments(ev.gap))
        if trial is None:
            return None
        df, scale, r_try, e_try, ct = trial
        # near convergence the energy decrease (~ residual^2 / stiffness) falls below the
        # round-off of the energy sum (~ N eps |E|): a full step whose energy is equal to
        # within ROUNDOFF_SLACK x that round-off is accepted if it halves the residual
        near = scale == 1.0 and e_try <= energy + ROUNDOFF_SLACK * roundoff
        if not (e_try <= energy + roundoff or near):
            return None
        t_try = None
        if not self.clamps.free_b and opt.mixed:
            t_try = ev.t[0] + scale * df
        try:
            ev_new = prob.evaluate(r_try, t_try, ct)
        except en.GeometryError:
            return None
        if not e_try <= energy + roundoff:
            res_old = float(np.abs(prob.free_rotation_gradient(ev.g_w)).max())
            res_new = float(np.abs(prob.free_rotation_gradient(ev_new.g_w)).max())
            if not res_new <= 0.5 * res_old:
                return None
        self.pd_here = scale == 1.0
        return r_try, ev_new, e_try
