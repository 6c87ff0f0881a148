"""Quasi-static path following along waypoints of both clamp poses.

The rod starts straight and stress-free at clamp A's first pose (centre line along d3 of
clamp A for the cable length, material frame = clamp A rotation) and is driven to the first
waypoint, then from waypoint to waypoint. Between two poses the clamps move along
positions interpolated linearly and rotations by slerp; the step along that interpolation
is adaptive (halved on failure or on a suspicious jump, enlarged after easy steps).
Each step is warm started by the tangent predictor from the previous equilibrium. When
Newton from it does not converge quickly and end B is clamped closer than L, a strain-free
guess fitting the new clamps (:mod:`shape`) is tried; its equilibrium is accepted only if
stable and connected to the previous state (see :meth:`_Tracker._shape_step` and
docs/rod.md), otherwise the plain continuation runs with the full budget.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from solver.errors import Cancelled, InputError

from . import kernels
from .energy import GeometryError
from .geometry import expm, jl, logm, project_so3, rotation_angle, slerp
from .model import Discretization, RodProperties, TipBody
from .newton import SolverOptions, StaticResult
from .newton import solve as solve_newton
from .predictor import predict
from .problem import Clamps, RodState, straight_state
from .shape import hermite_frames, total_twist
from .symmetry import BROKEN, NO_REFLECTION, canonical, family_distance, rotation_axis, rule_image
from .threads import single_blas_thread


@dataclass
class PathOptions:
    """Continuation settings."""

    newton: SolverOptions = field(default_factory=SolverOptions)
    max_rotation_per_step: float = 0.35      # rad of clamp rotation per sub-step (initial)
    max_translation_per_step: float = 0.1    # of the cable length per sub-step (initial)
    min_step: float = 1.0 / 512              # smallest sub-step, fraction of one interval
    easy_iterations: int = 4                 # steps converging this fast enlarge the step
    jump_ratio: float = 8.0                  # shape change / end motion flagging a jump
    jump_min: float = 0.02                   # minimum shape change (of L) flagged as jump
    jump_energy: float = 1e-3                # energy released beyond the clamps' work,
    #                                          of |E| + max(EI), probed for a snap-through
    shape_guess: bool = True                 # try the strain-free guess when Newton struggles
    predictor_iterations: int = 12           # Newton budget from the predictor before that
    predictor_negative_steps: int = 2        # ... and its budget of negative-curvature steps
    connect_tol: float = 1e-6                # confirmation: position match, of L
    confirm_fraction: float = 1.0 / 256  # confirmation: first part of the step, forward
    # the per-sub-step checks of issue 17 (symmetry rule and neutral-family representative,
    # jump test, fold probe); False ONLY to measure their cost (bench rod): branch
    # choices, jumps and snap-throughs then pass unflagged
    checks: bool = True


@dataclass
class WaypointSolution:
    """Equilibrium at one waypoint. Units SI; vectors in world components.

    ``wrench_a``/``wrench_b``: wrench exerted BY the cable ON clamp A/B, ``[F (N), T (N*m)]``,
    torque about that clamp's point (NaN when not converged; ``wrench_b`` None for a free
    end B). ``centerline`` (N+1,3) m; ``curvature`` (N+1,) bending curvature magnitude
    1/m; ``frames`` (N,3,3) element mid-frames (columns d1, d2, d3); ``node_frames``
    (N+1,3,3); ``section_forces`` (N,3) internal force per element (world, N, exerted by
    the part s+ on the part s-); ``energy`` elastic + gravity potential, J. ``flags``:
    human-readable reasons beyond non-convergence and snap-through why the waypoint's
    answer may not be the one the motion reaches (:attr:`status` joins them).
    """

    converged: bool
    reason: str
    residual: float
    iterations: int
    substeps: int
    snap_through: bool
    overstretch: bool
    wrench_a: np.ndarray
    wrench_b: np.ndarray | None
    centerline: np.ndarray
    curvature: np.ndarray
    frames: np.ndarray
    energy: float
    warnings: list[str] = field(default_factory=list)
    stable: bool = False
    node_frames: np.ndarray | None = None
    section_forces: np.ndarray | None = None
    flags: list[str] = field(default_factory=list)

    @property
    def status(self) -> str:
        """``"ok"``, or why the numbers of this waypoint need the user's attention: not
        converged, snap-through, and the :attr:`flags` (bifurcation on the way to it, a
        restart not confirmed by continuation, ...), joined by ``"; "``. See docs/rod.md,
        "Flags"."""
        if not self.converged:
            return f"not converged: {self.reason}"
        out = [w for w in self.warnings if w.startswith("snap-through")] + list(self.flags)
        return "; ".join(out) if out else "ok"


Pose = tuple[np.ndarray, np.ndarray]


def _check_pose(pose: Pose, name: str) -> Pose:
    try:
        p = np.asarray(pose[0], dtype=float).reshape(3)
        r = np.asarray(pose[1], dtype=float).reshape(3, 3)
    except (TypeError, ValueError, IndexError) as exc:
        raise InputError(f"pose must be (position (3,), rotation (3,3)): {exc}",
                         field=name) from exc
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(r))):
        raise InputError("pose has non-finite entries", field=name)
    if np.abs(r.T @ r - np.eye(3)).max() > 1e-6 or np.linalg.det(r) < 0.0:
        raise InputError("rotation is not a proper rotation matrix", field=name)
    return p, project_so3(r)


def _interp(p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray, t: float) -> Pose:
    return p0 + t * (p1 - p0), slerp(r0, r1, t)


def predict_frames(frames: np.ndarray, ra_old: np.ndarray, ra_new: np.ndarray,
                   rb_old: np.ndarray | None, rb_new: np.ndarray | None) -> np.ndarray:
    """Warm start: rotate the frame at s by the clamp increments blended linearly in s."""
    n1 = frames.shape[0]
    da = logm(ra_new @ ra_old.T)
    if rb_old is None or rb_new is None:
        db = da
    else:
        db = logm(rb_new @ rb_old.T)
    s = np.linspace(0.0, 1.0, n1)[:, None]
    out = expm((1.0 - s) * da + s * db) @ frames
    out[0] = ra_new
    if rb_new is not None:
        out[-1] = rb_new
    return out


def curvature_at_nodes(disc: Discretization, frames: np.ndarray,
                       phi: np.ndarray | None = None) -> np.ndarray:
    """|bending curvature| (N+1,), 1/m: element values averaged onto the nodes. ``phi``:
    the relative rotations ``log(R_e^T R_e+1)`` (N,3) if known."""
    if phi is None:
        phi = logm(np.swapaxes(frames[:-1], 1, 2) @ frames[1:])
    if kernels.COMPILED:
        return kernels.node_curvature(phi, disc.h)
    kap = np.linalg.norm(phi[:, :2], axis=1) / disc.h
    out = np.empty(disc.n + 1)
    out[0] = kap[0]
    out[-1] = kap[-1]
    out[1:-1] = 0.5 * (kap[:-1] + kap[1:])
    return out


def mid_frames(frames: np.ndarray, phi: np.ndarray | None = None) -> np.ndarray:
    """Element mid-frames ``R_e expm(phi_e/2)`` (N,3,3); ``phi`` as in
    :func:`curvature_at_nodes`."""
    if phi is None:
        phi = logm(np.swapaxes(frames[:-1], 1, 2) @ frames[1:])
    if kernels.COMPILED:
        return kernels.rotate(frames, slice(0, frames.shape[0] - 1), phi, 0.5)[:-1]
    return frames[:-1] @ expm(0.5 * phi)


def _relative_rotations(res: StaticResult) -> np.ndarray | None:
    """``log(R_e^T R_e+1)`` of a solve's final frames from its chord data (None if the
    state carries no evaluation at exactly these frames)."""
    cache = res.state.cache
    if cache is None or cache[3].ct is None or not np.array_equal(cache[2], res.state.frames):
        return None
    return cache[3].ct[4]


@dataclass
class _Leg:
    """Outcome of following the clamps over one interpolation interval."""

    last: StaticResult | None
    iterations: int = 0
    substeps: int = 0
    snap: bool = False
    warnings: list[str] = field(default_factory=list)
    bifurcation: str = ""        # branch rule used where stability was lost, "" if none
    unconfirmed: bool = False    # a shape-guess restart was kept without confirmation
    neutral: bool = False        # the last state is stable only up to a zero-stiffness mode
    reason: str = ""             # why no equilibrium was found ("" on success)


#: flag of a neutrally stable waypoint (docs/rod.md, "Flags")
NEUTRAL_FLAG = ("neutral equilibrium: a zero-stiffness mode (e.g. an isotropic rod turning "
                "about the chord), the wrench direction depends on imperfections")
#: branch rule reported in the bifurcation flag (docs/rod.md, "Bifurcations")
RULE_SYMMETRY = "the symmetry rule (mid-span towards +d1, else +d2, of clamp A)"


class _Tracker:
    """Continuation between two clamp configurations with adaptive sub-steps."""

    def __init__(self, disc: Discretization, loads: np.ndarray, opts: PathOptions,
                 cancel: Callable[[], bool] | None, tip: TipBody | None = None):
        self.disc = disc
        self.loads = loads
        self.tip = tip   # a body hanging on the free end B (Clamps.tip)
        self.opts = opts
        self.cancel = cancel
        self._budgeted: SolverOptions | None = None

    def _budget(self) -> SolverOptions:
        """The Newton options with the predictor's small budget (``predictor_iterations``,
        ``predictor_negative_steps``), made once per path."""
        if self._budgeted is None:
            o = self.opts
            self._budgeted = replace(o.newton, max_iterations=o.predictor_iterations,
                                     max_negative_steps=o.predictor_negative_steps)
        return self._budgeted

    def _clamps(self, a: Pose, b: Pose | None) -> Clamps:
        if b is None:
            return Clamps(a[0], a[1], None, None, self.tip)
        return Clamps(a[0], a[1], b[0], b[1])

    def _predict(self, cur: RodState, band: np.ndarray | None, cur_a: Pose, cur_b: Pose | None,
                 na: Pose, nb: Pose | None) -> tuple[np.ndarray, np.ndarray | None]:
        try:
            return predict(self.disc, self.loads, cur, band,
                                     self._clamps(cur_a, cur_b), self._clamps(na, nb),
                                     self.opts.newton)
        except GeometryError:
            return predict_frames(cur.frames, cur_a[1], na[1],
                                  None if cur_b is None else cur_b[1],
                                  None if nb is None else nb[1]), None

    def initial_equilibrium(self, state: RodState, a: Pose, b: Pose | None
                            ) -> tuple[StaticResult, int]:
        """Equilibrium of ``state`` (the stress-free start) at fixed clamps under the loads;
        if Newton does not converge at once, the loads are ramped up (factor doubling
        from 1/64). Returns (result, Newton iterations)."""
        clamps = self._clamps(a, b)
        res = solve_newton(self.disc, clamps, self.loads, state.frames, self.opts.newton)
        its = res.iterations
        if res.converged:
            return res, its
        cur = state
        for fac in 2.0 ** np.arange(-6, 1):
            res = solve_newton(self.disc, clamps.scaled(fac), fac * self.loads, cur.frames,
                               self.opts.newton)
            its += res.iterations
            if not res.converged:
                return res, its
            cur = res.state
        return res, its

    def run(self, state: RodState, a0: Pose, b0: Pose | None, a1: Pose, b1: Pose | None,
            along: Callable[[float], tuple[Pose, Pose | None]] | None = None,
            band: np.ndarray | None = None, start: StaticResult | None = None) -> _Leg:
        """Follow the clamps from (a0, b0) to (a1, b1), by default interpolated linearly /
        by slerp, else along ``along(t)``.

        ``band``: Hessian band at ``state`` (from its solve) if known, for the predictor.
        ``start``: the solve that produced ``state`` (its wrenches, for the energy balance
        of the first sub-step), if known.
        """
        o = self.opts
        ang = max(rotation_angle(a0[1].T @ a1[1]),
                  0.0 if b0 is None or b1 is None else rotation_angle(b0[1].T @ b1[1]))
        dist = max(float(np.linalg.norm(a1[0] - a0[0])),
                   0.0 if b0 is None or b1 is None else float(np.linalg.norm(b1[0] - b0[0])))
        nsteps = max(1, int(np.ceil(ang / o.max_rotation_per_step)),
                     int(np.ceil(dist / (o.max_translation_per_step * self.disc.props.length))))
        dt_max = 1.0 / nsteps
        dt = dt_max
        t = 0.0
        cur = state
        cur_a, cur_b = a0, b0
        leg = _Leg(None)
        prev_energy: float | None = None
        try_shape = o.shape_guess and b0 is not None and b1 is not None
        shape_retry_dt = 0.0      # sub-step at or below which a rejected guess is retried
        probe: tuple | None = None   # a step suspected of a snap, being probed (see below)
        snapping = False             # the probe found a snap-through: halve like a jump
        energy_scale = self.disc.moment_scale * self.disc.props.length

        prev = start

        def accept(res: StaticResult, tn: float, na: Pose, nb: Pose | None) -> None:
            nonlocal t, cur, cur_a, cur_b, band, prev_energy, prev
            prev = res
            t = tn
            cur = res.state
            cur_a, cur_b = na, nb
            leg.last = res
            band = res.hessian_band
            prev_energy = res.energy
            leg.substeps += 1
            leg.neutral = res.neutral

        def snap(tn: float, res: StaticResult, what: str) -> None:
            drop = (prev_energy - res.energy) if prev_energy is not None else 0.0
            leg.snap = True
            leg.warnings.append(f"snap-through near interpolation t={tn:.4f}: {what} "
                                f"(energy change {-drop:.4g} J)")

        while t < 1.0 - 1e-12:
            if self.cancel is not None and self.cancel():
                raise Cancelled("rod path solve cancelled")
            dt = min(dt, 1.0 - t)
            if not try_shape and dt <= shape_retry_dt:
                try_shape = True
                shape_retry_dt = 0.0
            tn = t + dt
            if along is not None:
                na, nb = along(tn)
            else:
                na = _interp(a0[0], a0[1], a1[0], a1[1], tn)
                nb = None if b0 is None or b1 is None else _interp(b0[0], b0[1], b1[0], b1[1],
                                                                   tn)
            new_clamps = self._clamps(na, nb)
            guess, force = self._predict(cur, band, cur_a, cur_b, na, nb)
            # Newton from the tangent predictor; where the strain-free guess is available
            # (clamped end B closer than L) first with a small budget, see _shape_step
            alt = try_shape and nb is not None and float(
                np.linalg.norm(nb[0] - na[0])) < self.disc.props.length * (1.0 - 1e-9)
            first = o.newton
            if alt and o.predictor_iterations < o.newton.max_iterations:
                first = self._budget()
            res = solve_newton(self.disc, new_clamps, self.loads, guess, first, force)
            leg.iterations += res.iterations
            continued = True            # res comes from the continuation (not the guess)
            fallback: StaticResult | None = None
            sym_first = res.symmetric_escapes
            if not res.converged and alt:
                shaped, it2, fallback = self._shape_step(cur, band, cur_a, cur_b, na, nb)
                leg.iterations += it2
                if shaped is not None:
                    res = shaped
                    continued = False
                    # the continuation from the previous state met a symmetric unstable
                    # state in this step (or the confirmation's did): the branch is the
                    # symmetry rule's (the guess lifts towards the same side, see shape.py)
                    res, chosen = self._rule_image(
                        res, cur, self._clamps(cur_a, cur_b), new_clamps,
                        bool(sym_first or shaped.symmetric_escapes))
                    if chosen and not leg.bifurcation:
                        leg.bifurcation = RULE_SYMMETRY
                else:
                    # not confirmed: not again until the sub-step is 4x smaller (at most one
                    # attempt per two halvings: bounded extra cost), and the continuation
                    # with the full budget, exactly as without the guess
                    try_shape = False
                    shape_retry_dt = dt / 4.0
                    budget_hit = (res.iterations >= first.max_iterations
                                  or res.negative_curvature_steps >= o.predictor_negative_steps)
                    if first is not o.newton and budget_hit:
                        res = solve_newton(self.disc, new_clamps, self.loads, guess, o.newton,
                                           force)
                        leg.iterations += res.iterations
            chosen = False
            if continued and res.converged and o.checks:
                if res.negative_curvature_steps:
                    res, chosen = self._rule_image(res, cur, self._clamps(cur_a, cur_b),
                                                   new_clamps, res.symmetric_escapes > 0)
                else:
                    # Newton stayed on positive definite Hessians from the predictor: a
                    # symmetry of the previous state is kept (no branch to choose)
                    res = self._canonical(res, new_clamps)
            if res.converged:
                jump = o.checks and self._jump(cur, res.state, cur_a, cur_b, na, nb)
                # stability lost at a symmetric state: Newton from the predictor had to leave
                # an indefinite Hessian along a mode the motion does not favour, and the
                # symmetry rule picked the branch. Not bisected: just past the bifurcation
                # the energy gained by leaving it (~ overshoot^2) is below round-off.
                lost = continued and chosen
                # stability lost otherwise (a fold: Newton from the predictor had to leave
                # an indefinite Hessian by descent) with a large shape change and energy
                # released beyond the clamps' work: probe with half the sub-step. On a
                # continuous path the released energy (a trapezoid-rule error) shrinks ~8x
                # per halving; at a snap-through it stays (the energy jump between the
                # branches): then the sub-step is halved down to the smallest like a jump.
                released = 0.0
                if (o.checks and continued and not lost and res.negative_curvature_steps > 0
                        and prev is not None and self._change(cur, res.state)
                        > o.jump_min * self.disc.props.length):
                    released = self._released(prev, res, cur_a, cur_b, na, nb)
                suspect = released > o.jump_energy * (abs(res.energy) + energy_scale)
                if probe is not None:
                    # the half sub-step of a probe: snapping if the energy release stayed,
                    # else (it shrank: a continuous path) this sub-step is taken as usual
                    snapping = suspect and released >= 0.5 * probe[2]
                    probe = None
                elif suspect and not snapping and dt > o.min_step * 4:
                    probe = (tn, res, released, na, nb)
                    dt *= 0.5
                    continue
                fold = suspect and snapping
                if (jump or fold) and dt > o.min_step * 4:
                    dt *= 0.5
                    continue
                snapping = False
                if jump:
                    snap(tn, res, "shape jumps for a small end motion")
                elif fold:
                    snap(tn, res, f"energy released {released:.4g} J at the smallest sub-step")
                elif lost and not leg.bifurcation:
                    leg.bifurcation = RULE_SYMMETRY
                accept(res, tn, na, nb)
                if res.iterations <= o.easy_iterations:
                    dt = min(dt * 2.0, dt_max)
                continue
            if probe is not None:
                # the half sub-step of a probe did not converge: no evidence of a snap, the
                # probed (converged) step stands
                tp, rp, _, pa, pb = probe
                probe = None
                accept(rp, tp, pa, pb)
                continue
            if dt <= o.min_step:
                # last attempt at the smallest sub-step: a larger Newton budget (leaving an
                # unstable straight state can need many negative-curvature steps)
                patient = replace(o.newton, max_iterations=4 * o.newton.max_iterations)
                res = solve_newton(self.disc, new_clamps, self.loads, guess, patient, force)
                leg.iterations += res.iterations
                if not res.converged:
                    # near a singular state (a bifurcation or the end of a branch) the
                    # tangent predictor is dominated by the soft mode: from the previous
                    # frames instead (zero-order predictor, end frames moved)
                    plain = predict_frames(cur.frames, cur_a[1], na[1],
                                           None if cur_b is None else cur_b[1],
                                           None if nb is None else nb[1])
                    res = solve_newton(self.disc, new_clamps, self.loads, plain, patient)
                    leg.iterations += res.iterations
                if not res.converged and fallback is not None:
                    res = fallback          # the guess's equilibrium, flagged
                    leg.unconfirmed = True
                if not res.converged:
                    leg.last = res
                    leg.reason = (f"no equilibrium found at interpolation t={tn:.4f} with the "
                                  f"smallest sub-step ({res.reason})")
                    return leg
                res, chosen = self._rule_image(res, cur, self._clamps(cur_a, cur_b),
                                               new_clamps, res.symmetric_escapes > 0)
                if self._jump(cur, res.state, cur_a, cur_b, na, nb):
                    # no nearby equilibrium at the smallest sub-step: the jump persists
                    snap(tn, res, "no nearby equilibrium at the smallest sub-step")
                elif chosen and not leg.bifurcation:
                    leg.bifurcation = RULE_SYMMETRY
                accept(res, tn, na, nb)
                continue
            dt *= 0.5
        return leg

    def _axis(self, clamps: Clamps):
        """The rotation symmetry of the problem at ``clamps`` (:func:`symmetry.rotation_axis`)
        or None."""
        p = self.disc.props
        return rotation_axis(p.EI1, p.EI2, clamps, self.loads, p.length)

    def _canonical(self, res: StaticResult, clamps: Clamps) -> StaticResult:
        """An equilibrium of a problem with the rotation symmetry of an isotropic rod between
        clamps on one axis is one of a continuous family (it can turn about the axis at no
        energy cost): the family's representative (:func:`symmetry.canonical`, mid-span
        towards +d1 of clamp A), marked neutral. Deterministic: which member Newton reached
        depends on round-off (issue 17, docs/rod.md "Neutral equilibria"). Other states
        unchanged."""
        axis = self._axis(clamps)
        rep = None if axis is None else canonical(axis, res.state, self.disc.props.length)
        if rep is None:
            return res
        state, q = rep

        def wrench(w: np.ndarray | None) -> np.ndarray | None:
            return None if w is None else np.concatenate([q @ w[:3], q @ w[3:]])

        # exact images of the equilibrium (same energy); the Hessian band is not carried
        # over (body-frame dofs): the predictor rebuilds it
        return replace(res, state=state, wrench_a=wrench(res.wrench_a),
                       wrench_b=wrench(res.wrench_b), section_forces=res.section_forces @ q.T,
                       hessian_band=None, neutral=True)

    def _rule_image(self, res: StaticResult, before: RodState, before_clamps: Clamps,
                    clamps: Clamps, escaped: bool) -> tuple[StaticResult, bool]:
        """The symmetry rule applied to an equilibrium at ``clamps`` that Newton reached
        from ``before``, the equilibrium at ``before_clamps`` (:func:`symmetry.rule_image`:
        each state against the mirror plane of its own clamps), after turning it to its
        family's representative in a rotation-symmetric problem (:meth:`_canonical`): its
        mirror image if that is the rule's side (re-solved there, one or two Newton
        iterations), else ``res``; and whether a branch was chosen: the result breaks a
        reflection symmetry of ``before`` and the problem (whatever steps Newton took: no
        imperfection selected the side), or, without such a reflection, Newton left
        ``before`` through a symmetric escape (``escaped``; e.g. a straight twisted rod,
        which is chiral). Not chosen if the result keeps every reflection symmetry of
        ``before`` (Newton only passed a symmetric saddle, or took a zero-slope escape
        step inside a sub-step that ends on the symmetric state)."""
        res = self._canonical(res, clamps)
        image, verdict = rule_image(before, clamps, self.loads, res.state,
                                    self.disc.props.length, before_clamps)
        chosen = verdict == BROKEN or (verdict == NO_REFLECTION and escaped)
        if image is None:
            return res, chosen
        out = solve_newton(self.disc, clamps, self.loads, image.frames, self.opts.newton)
        if not out.converged:
            return res, chosen
        out.iterations += res.iterations
        out.symmetric_escapes += res.symmetric_escapes
        out.negative_curvature_steps += res.negative_curvature_steps
        return self._canonical(out, clamps), chosen

    def _shape_step(self, cur: RodState, band: np.ndarray | None, a_old: Pose, b_old: Pose,
                    a_new: Pose, b_new: Pose
                    ) -> tuple[StaticResult | None, int, StaticResult | None]:
        """Newton from the strain-free guess fitting the new clamps (:mod:`shape`), used when
        Newton from the tangent predictor does not converge quickly (typically: leaving a
        straight rod while the ends approach).

        Accepted only if stable and confirmed by continuation: the continuation from the
        previous state ``cur`` over a short first part of the step (``confirm_fraction``,
        halved up to three times until it converges) and the continuation back from the
        guess's equilibrium to the same intermediate clamps must reach the same state.
        (Going back to the previous clamps is not enough: all branches leaving a straight
        rod return to it.) Returns (accepted result or None, iterations, the stable but
        unconfirmed result or None)."""
        o = self.opts
        disc = self.disc
        soft = 0 if disc.props.EI1 <= disc.props.EI2 else 1
        frames = hermite_frames(disc.n, disc.props.length, a_new[0], a_new[1], b_new[0],
                                b_new[1], total_twist(cur.frames), soft)
        if frames is None:
            return None, 0, None
        new_clamps = self._clamps(a_new, b_new)
        # from a strain-free guess Newton needs more steps on fine meshes (800 elements:
        # ~50), but the guess is tried at most once per two halvings
        patient = replace(o.newton, max_iterations=2 * o.newton.max_iterations)
        res = solve_newton(disc, new_clamps, self.loads, frames, patient, None)
        its = res.iterations
        if not res.converged or not res.stable:
            return None, its, None
        frac = o.confirm_fraction
        fwd = None
        for _ in range(4):
            ma, mb = (_interp(a_old[0], a_old[1], a_new[0], a_new[1], frac),
                      _interp(b_old[0], b_old[1], b_new[0], b_new[1], frac))
            guess, force = self._predict(cur, band, a_old, b_old, ma, mb)
            fwd = solve_newton(disc, self._clamps(ma, mb), self.loads, guess, o.newton, force)
            its += fwd.iterations
            if fwd.converged:
                break
            frac *= 0.5
        if fwd is None or not fwd.converged:
            return None, its, res
        back, force = self._predict(res.state, res.hessian_band, a_new, b_new, ma, mb)
        budget = replace(o.newton, max_iterations=max(o.newton.max_iterations // 2,
                                                      o.predictor_iterations))
        ret = solve_newton(disc, self._clamps(ma, mb), self.loads, back, budget, force)
        its += ret.iterations
        if not ret.converged:
            return None, its, res
        # a problem with the rotation symmetry (isotropic rod, clamps on one axis): the same
        # state up to turning about the axis (the guess and the continuation may leave the
        # straight rod in different planes, all equivalent)
        axis = self._axis(self._clamps(ma, mb))
        if axis is None:
            dev = float(np.abs(ret.state.positions - fwd.state.positions).max())
        else:
            dev = family_distance(axis, ret.state, fwd.state, disc.props.length)
        if dev > o.connect_tol * disc.props.length:
            return None, its, res
        # whether the forward continuation left a symmetric unstable state (then the branch
        # is the one the symmetry rule picks, reported by the caller). Only its escapes
        # count, not those of Newton from the guess: the guess is no state of the path, and
        # whether Newton from it meets an indefinite iterate whose lowest mode has zero
        # slope (e.g. out of the plane of a planar guess that it returns to) depends on
        # the element count (cable 2 of the reference study, docs/rod.md "Bifurcations")
        res.symmetric_escapes = fwd.symmetric_escapes
        return res, its, None

    @staticmethod
    def _released(old: StaticResult, new: StaticResult, a_old: Pose, b_old: Pose | None,
                  a_new: Pose, b_new: Pose | None) -> float:
        """Energy released by a step beyond the work of the clamps, J: the work estimated
        by the trapezoid rule on the clamp wrenches (the energy change of an equilibrium
        path is minus the wrenches' work, dE = -w . dq) minus the actual energy change.
        O(step^3) on a continuous path, the energy jump at a snap-through."""
        def work(w_old, w_new, p0, r0, p1, r1) -> float:
            w = 0.5 * (w_old + w_new)
            return float(w[:3] @ (p1 - p0) + w[3:] @ logm(r1 @ r0.T))
        done = work(old.wrench_a, new.wrench_a, a_old[0], a_old[1], a_new[0], a_new[1])
        if b_old is not None and b_new is not None and old.wrench_b is not None:
            done += work(old.wrench_b, new.wrench_b, b_old[0], b_old[1], b_new[0], b_new[1])
        return -done - (new.energy - old.energy)

    @staticmethod
    def _change(old: RodState, new: RodState) -> float:
        """Largest node displacement between two states, m."""
        return float(np.abs(new.positions - old.positions).max())

    def _jump(self, old: RodState, new: RodState, a_old: Pose, b_old: Pose | None,
              a_new: Pose, b_new: Pose | None) -> bool:
        """Large shape change compared with the motion of the clamps."""
        L = self.disc.props.length
        motion = float(np.linalg.norm(a_new[0] - a_old[0])) + L * rotation_angle(
            a_old[1].T @ a_new[1])
        if b_old is not None and b_new is not None:
            motion = max(motion, float(np.linalg.norm(b_new[0] - b_old[0]))
                         + L * rotation_angle(b_old[1].T @ b_new[1]))
        change = float(np.abs(new.positions - old.positions).max())
        return change > self.opts.jump_min * L and change > self.opts.jump_ratio * motion


def _nan_solution(n: int, free_b: bool, reason: str, res: float, iters: int, steps: int,
                  snap: bool, over: bool, warnings: list[str]) -> WaypointSolution:
    nan6 = np.full(6, np.nan)
    return WaypointSolution(
        converged=False, reason=reason, residual=res, iterations=iters, substeps=steps,
        snap_through=snap, overstretch=over, wrench_a=nan6,
        wrench_b=None if free_b else nan6.copy(), centerline=np.full((n + 1, 3), np.nan),
        curvature=np.full(n + 1, np.nan), frames=np.full((n, 3, 3), np.nan),
        energy=float("nan"), warnings=warnings, stable=False)


def _first_legs(length: float, a1: Pose, b1: Pose) -> list:
    """Drive from the straight rod at clamp A to the first waypoint in two legs: along the
    constant-strain (helical) shapes with end B's target rotation, then linearly."""
    phi = logm(a1[1].T @ b1[1])
    e3 = np.array([0.0, 0.0, 1.0])

    def helix(t: float) -> tuple[Pose, Pose]:
        return a1, (a1[0] + length * (a1[1] @ (jl(t * phi) @ e3)), a1[1] @ expm(t * phi))

    b_straight = helix(0.0)[1]
    mid = helix(1.0)[1]
    return [(a1, b_straight, a1, mid, helix), (a1, mid, a1, b1, None)]


def solve_path(props: RodProperties, n_elements: int,
               clamp_a: Sequence[Pose],
               clamp_b: Sequence[Pose] | None,
               gravity: Sequence[float] | np.ndarray = (0.0, 0.0, -9.81),
               progress: Callable[[int, int], None] | None = None,
               cancel: Callable[[], bool] | None = None,
               options: PathOptions | None = None,
               tip_mass: float = 0.0,
               tip_offset: Sequence[float] | np.ndarray | None = None
               ) -> list[WaypointSolution]:
    """Quasi-static rod solution at every waypoint.

    ``clamp_a[k]``/``clamp_b[k]``: (position (3,) m, rotation (3,3)) world at waypoint k;
    the rotation IS the rod's material frame at that end (d3 = tangent from s=0 to s=L at
    both ends). ``clamp_b=None``: end B free. ``gravity``: m/s^2, world. Non-converged
    waypoints carry ``converged=False``, a reason and NaN numbers; the next waypoint is
    then approached from the last converged one.

    ``tip_mass`` (kg) and ``tip_offset`` (m, components in the rod's material frame at
    s = L, default 0): a rigid body (plug B) hanging on the free end B, its centre of mass
    at ``x_N + R_N tip_offset`` (:class:`model.TipBody`); only with ``clamp_b=None``. Its
    weight reaches clamp A through the rod (``wrench_a``).
    """
    with single_blas_thread():
        return _solve_path(props, n_elements, clamp_a, clamp_b, gravity, progress, cancel,
                           options, tip_mass, tip_offset)


def _solve_path(props: RodProperties, n_elements: int, clamp_a: Sequence[Pose],
                clamp_b: Sequence[Pose] | None, gravity: Sequence[float] | np.ndarray,
                progress: Callable[[int, int], None] | None,
                cancel: Callable[[], bool] | None, options: PathOptions | None,
                tip_mass: float = 0.0,
                tip_offset: Sequence[float] | np.ndarray | None = None
                ) -> list[WaypointSolution]:
    """:func:`solve_path` with BLAS limited to one thread by the caller."""
    disc = Discretization.build(props, n_elements)
    opts = options or PathOptions()
    g = np.asarray(gravity, dtype=float).reshape(3)
    if not np.all(np.isfinite(g)):
        raise InputError("gravity must be finite", field="gravity")
    poses_a = [_check_pose(p, f"clamp_a[{k}]") for k, p in enumerate(clamp_a)]
    if not poses_a:
        raise InputError("at least one waypoint is required", field="clamp_a")
    poses_b: list[Pose] | None = None
    if clamp_b is not None:
        poses_b = [_check_pose(p, f"clamp_b[{k}]") for k, p in enumerate(clamp_b)]
        if len(poses_b) != len(poses_a):
            raise InputError(f"{len(poses_b)} poses for end B but {len(poses_a)} for end A",
                             field="clamp_b")
    tip = None
    if tip_mass or tip_offset is not None:
        if clamp_b is not None:
            raise InputError("a tip body hangs on a free end B only (clamp_b=None)",
                             field="tip_mass")
        tip = TipBody.build(tip_mass, g, np.zeros(3) if tip_offset is None else tip_offset)
    loads = disc.node_loads(g, None if tip is None else tip.weight)
    L = props.length
    tracker = _Tracker(disc, loads, opts, cancel, tip)
    state = straight_state(disc, *poses_a[0])
    band = None
    last: StaticResult | None = None     # the solve that produced ``state``
    cur_a: Pose = poses_a[0]
    cur_b: Pose | None = None
    if poses_b is not None:
        cur_b = (state.positions[-1].copy(), state.frames[-1].copy())
    out: list[WaypointSolution] = []
    total = len(poses_a)
    for k in range(total):
        a1 = poses_a[k]
        b1 = None if poses_b is None else poses_b[k]
        warnings: list[str] = []
        over = False
        if b1 is not None:
            dist = float(np.linalg.norm(b1[0] - a1[0]))
            if dist > L * (1.0 + 1e-9):
                over = True
                warnings.append(f"overstretch: end distance {dist:.6g} m exceeds cable length "
                                f"{L:.6g} m")
        legs: list = [(cur_a, cur_b, a1, b1, None)]
        if k == 0 and b1 is not None and cur_b is not None:
            # from straight: first bend/twist along constant-strain shapes to the target end
            # rotation (no end approach, hence no column buckling), then move the end
            legs = _first_legs(L, a1, b1)
        iters = steps = 0
        snap = False
        reason = ""
        flags: list[str] = []
        res = None
        st = state
        st_band = band
        st_res = last
        if k == 0:
            # the straight start is stress-free but not loaded: its equilibrium under the
            # loads first (no clamp motion, so no jump test)
            res, it = tracker.initial_equilibrium(st, cur_a, cur_b)
            iters += it
            if res.converged:
                st, st_band, st_res = res.state, res.hessian_band, res
            else:
                reason = f"no equilibrium of the start state under the loads ({res.reason})"
                legs = []
        for la0, lb0, la1, lb1, along in legs:
            leg = tracker.run(st, la0, lb0, la1, lb1, along, st_band, st_res)
            res = leg.last
            iters += leg.iterations
            steps += leg.substeps
            snap = snap or leg.snap
            warnings += leg.warnings
            if leg.bifurcation:
                flags.append(f"bifurcation at WP {k + 1}: branch chosen by {leg.bifurcation}")
            if leg.unconfirmed:
                flags.append("restart not confirmed by continuation")
            if leg.neutral and not leg.reason:
                flags.append(NEUTRAL_FLAG)
            reason = leg.reason
            if reason or res is None:
                break
            st = res.state
            st_band = res.hessian_band
            st_res = res
        if reason or res is None or not res.converged:
            sol = _nan_solution(disc.n, poses_b is None, reason or "not converged",
                                np.inf if res is None else res.residual, iters, steps,
                                snap, over, warnings)
            sol.flags = flags
            out.append(sol)
        else:
            state = res.state
            band = res.hessian_band
            last = res
            cur_a, cur_b = a1, b1
            phi = _relative_rotations(res)
            strain = float(np.abs(res.section_forces).max()) / props.EA
            if strain > 0.01 and not over:
                warnings.append(f"large axial strain {strain:.3g}")
            out.append(WaypointSolution(
                converged=True, reason="", residual=res.residual, iterations=iters,
                substeps=steps, snap_through=snap, overstretch=over,
                wrench_a=res.wrench_a, wrench_b=res.wrench_b,
                centerline=res.state.positions.copy(),
                curvature=curvature_at_nodes(disc, res.state.frames, phi),
                frames=mid_frames(res.state.frames, phi), energy=res.energy, warnings=warnings,
                stable=res.stable, node_frames=res.state.frames.copy(),
                section_forces=res.section_forces.copy(), flags=flags))
        if progress is not None:
            progress(k + 1, total)
    return out
