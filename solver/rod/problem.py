"""One static problem: clamps, loads, the rod state, and the state quantities at an iterate.

For fixed node frames the energy is quadratic in the positions; they are eliminated exactly
(:func:`energy.eliminate_from_chords`), or, in the mixed formulation (clamped end B), follow
from a given sectional force ``t_0`` of the first element (the end-B closure gap is then an
equation of the Newton iteration).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import energy as en
from . import kernels
from .banded import band_matvec, sparse_band_matvec
from .geometry import expm
from .model import Discretization, TipBody


@dataclass
class Clamps:
    """End conditions: clamp A (position (3,), rotation (3,3)); clamp B or None (free).

    ``tip``: a rigid body hanging on a free end B (:class:`model.TipBody`: plug B's weight
    at its centre of mass, fixed in the end frame), or None. Its force on node N is in the
    node loads; the frame-dependent part (the moment of the offset) is added here to the
    energy, gradient and Hessian (:meth:`Problem.evaluate`, :meth:`Problem.add_tip_hessian`).
    """

    p_a: np.ndarray
    r_a: np.ndarray
    p_b: np.ndarray | None
    r_b: np.ndarray | None
    tip: TipBody | None = None

    @property
    def free_b(self) -> bool:
        return self.p_b is None

    def copy(self) -> Clamps:
        return Clamps(*(None if v is None else np.array(v, dtype=float) for v in
                        (self.p_a, self.r_a, self.p_b, self.r_b)), tip=self.tip)

    def scaled(self, factor: float) -> Clamps:
        """The same clamps with the tip body's weight times ``factor`` (load ramps)."""
        if self.tip is None:
            return self
        return Clamps(self.p_a, self.r_a, self.p_b, self.r_b, self.tip.scaled(factor))


@dataclass
class RodState:
    """Node frames (N+1,3,3) and positions (N+1,3), world."""

    frames: np.ndarray
    positions: np.ndarray
    # evaluation at these frames from the solve that produced the state (clamps, loads,
    # frames, Evaluation, its last Hessian band, that band's ScaledHessian, its Problem),
    # reused by the tangent predictor when everything still matches
    cache: tuple | None = field(default=None, repr=False, compare=False)

    def copy(self) -> RodState:
        return RodState(self.frames.copy(), self.positions.copy())


def straight_state(disc: Discretization, p_a: np.ndarray, r_a: np.ndarray) -> RodState:
    """Stress-free straight rod along d3 of clamp A, frames equal to clamp A's rotation."""
    s = np.linspace(0.0, disc.props.length, disc.n + 1)
    return RodState(np.repeat(r_a[None], disc.n + 1, axis=0),
                    p_a + s[:, None] * r_a[:, 2][None, :])


@dataclass
class Evaluation:
    """Positions, forces and gradient at one iterate (``gap``: end-B closure, mixed only)."""

    x: np.ndarray
    t: np.ndarray
    sig: np.ndarray
    gap: np.ndarray | None
    g_x: np.ndarray
    g_w: np.ndarray
    et: en.ElementTerms
    ct: tuple | None = None   # chord data at the same frames (energy.chord_terms)
    # mixed state at the fitted force (Problem.fitted_evaluation): the rotation gradient
    # of the exact elimination at the same frames (free nodes), i.e. of the reduced energy
    exact_g_red: np.ndarray | None = None
    # frame-dependent potential of the tip body at these frames (Clamps.tip), J
    tip_energy: float = 0.0


class Problem:
    """Fixed data of one static solve (discretisation, clamps, loads) and the operations on
    an iterate (frames ``r``)."""

    def __init__(self, disc: Discretization, clamps: Clamps, loads: np.ndarray):
        self.disc = disc
        self.clamps = clamps
        self.loads = loads
        n = disc.n
        self.lo = 6
        self.hi = 6 * (n + 1) if clamps.free_b else 6 * n
        self.free = slice(1, None) if clamps.free_b else slice(1, -1)
        total = float(np.abs(loads).sum())
        self.scale = disc.moment_scale + total * disc.props.length
        self.cum = en.load_sums(disc, loads)   # fixed loads: their sums once per problem

    def fix_ends(self, r: np.ndarray) -> None:
        r[0] = self.clamps.r_a
        if not self.clamps.free_b:
            r[-1] = self.clamps.r_b

    def evaluate(self, r: np.ndarray, t0: np.ndarray | None, ct: tuple | None = None
                 ) -> Evaluation:
        """State quantities at frames ``r``: exact position elimination (``t0`` None) or the
        mixed state with sectional force ``t0`` of the first element (clamped end B)."""
        c = self.clamps
        if ct is None:
            ct = en.chord_terms(self.disc, r, self.loads, check=True, cum=self.cum)
        if kernels.COMPILED and "pp2" in ct[5]:
            return self._evaluate_compiled(r, t0, ct)
        if t0 is None or c.free_b:
            x, t, sig = en.eliminate_from_chords(self.disc, ct, c.p_a, c.p_b, self.loads)
            gap = None
        else:
            x, t, sig = en.positions_from_chords(self.disc, ct, c.p_a, t0)
            gap = c.p_b - x[-1]
        g_x, g_w, et = en.gradient(self.disc, r, x, self.loads, sig, ct[4], ct[5])
        if c.tip is None:
            return Evaluation(x, t, sig, gap, g_x, g_w, et, ct)
        g_w[-1] += c.tip.gradient(r[-1])
        return Evaluation(x, t, sig, gap, g_x, g_w, et, ct, tip_energy=c.tip.energy(r[-1]))

    def _evaluate_compiled(self, r: np.ndarray, t0: np.ndarray | None, ct: tuple
                           ) -> Evaluation:
        """:meth:`evaluate` in one compiled call (:func:`kernels.evaluate`)."""
        c, disc = self.clamps, self.disc
        mixed = t0 is not None and not c.free_b
        if c.free_b:
            t0 = self.loads[1:].sum(axis=0)
        elif not mixed:
            t0 = None
        (x, t, sig), g_x, g_w, terms = kernels.evaluate(r, ct, c.p_a, c.p_b, t0, disc.h,
                                                        disc.axial, disc.bend, self.loads)
        energy, g_wa, g_wb, g_dx, jli, u, d, g_phi, th2, bt, dbt, uu = terms
        et = en.ElementTerms(energy, g_wa, g_wb, g_dx, jli, ct[4], u, sig, d, g_phi, th2, bt,
                             dbt, uu)
        gap = c.p_b - x[-1] if mixed else None
        if c.tip is None:
            return Evaluation(x, t, sig, gap, g_x, g_w, et, ct)
        g_w[-1] += c.tip.gradient(r[-1])
        return Evaluation(x, t, sig, gap, g_x, g_w, et, ct, tip_energy=c.tip.energy(r[-1]))

    def tip_energy(self, r: np.ndarray) -> float:
        """Frame-dependent potential of the tip body (J), 0 without one."""
        tip = self.clamps.tip
        return 0.0 if tip is None else tip.energy(r[-1])

    def add_tip_hessian(self, full_band: np.ndarray, r: np.ndarray) -> np.ndarray:
        """Add the tip body's Hessian (node N's rotation block) to the full lower band
        (all dofs, :func:`energy.assemble_band`) in place; returns it."""
        tip = self.clamps.tip
        if tip is not None:
            h = tip.hessian(r[-1])
            j0 = 6 * self.disc.n + 3
            for a in range(3):
                for b in range(a + 1):
                    full_band[a - b, j0 + b] += h[a, b]
        return full_band

    def fitted_force(self, r: np.ndarray, ct: tuple, t_ref: np.ndarray) -> np.ndarray:
        """Sectional force ``t_0`` of the first element (N, world) that best balances the
        bending moments of the frames ``r``: least squares of the free-node rotation
        gradient of the mixed state (positions summed from clamp A at that force), which is
        affine in ``t_0`` up to the axial strain. Directions the moments do not determine
        (the axial force of a straight rod) keep ``t_ref`` (regularised least squares)."""
        base = en.positions_from_chords(self.disc, ct, self.clamps.p_a, t_ref)
        g0 = self._mixed_rotation_gradient(r, ct, base)
        step = max(float(np.abs(t_ref).max()), self.scale / self.disc.props.length) * 1e-3
        cols = []
        for k in range(3):
            t = t_ref.copy()
            t[k] += step
            xk = en.positions_from_chords(self.disc, ct, self.clamps.p_a, t)
            cols.append((self._mixed_rotation_gradient(r, ct, xk) - g0) / step)
        jac = np.stack(cols, axis=1)
        reg = 1e-8 * float(np.linalg.norm(jac))
        lhs = jac.T @ jac + reg**2 * np.eye(3)
        return t_ref + np.linalg.solve(lhs, -jac.T @ g0)

    def _mixed_rotation_gradient(self, r: np.ndarray, ct: tuple, xts: tuple) -> np.ndarray:
        x, _, sig = xts
        g_w = en.gradient(self.disc, r, x, self.loads, sig, ct[4], ct[5])[1]
        return g_w[self.free].ravel()

    def fitted_evaluation(self, r: np.ndarray, ct: tuple | None = None,
                          rtol: float = 0.5) -> Evaluation:
        """The state at frames ``r`` on which to build a globalised (damped or escape)
        step: the exact elimination, unless its sectional force is dominated by the
        closure error of the frames (a frame error d costs a force ~ EA d / L: with a
        stiff EA far beyond the physical force, whose geometric stiffness then makes the
        Hessian falsely indefinite), i.e. differs from the :meth:`fitted_force` by more
        than ``rtol`` x (|fitted force| + the force scale ``scale / L``); then the mixed
        state at the fitted force (the Lagrange-multiplier estimate of SQP), with the
        exact reduced gradient attached (``exact_g_red``)."""
        ev = self.evaluate(r, None, ct)
        if self.clamps.free_b:
            return ev
        t_fit = self.fitted_force(r, ev.ct, ev.t[0])
        scale = self.scale / self.disc.props.length
        if float(np.linalg.norm(ev.t[0] - t_fit)) <= rtol * (float(np.linalg.norm(t_fit))
                                                            + scale):
            return ev
        out = self.evaluate(r, t_fit, ev.ct)
        out.exact_g_red = self.free_rotation_gradient(ev.g_w).copy()
        return out

    def energy_at(self, ev: Evaluation) -> float:
        """Exact reduced energy at the frames of ``ev`` (from its chord data)."""
        if ev.gap is None:
            x, t = ev.x, ev.t
        else:
            c = self.clamps
            x, t, _ = en.eliminate_from_chords(self.disc, ev.ct, c.p_a, c.p_b, self.loads)
        return en.reduced_energy(self.disc, ev.ct, x, t, self.loads) + ev.tip_energy

    def energy(self, r: np.ndarray) -> float:
        return self.energy_chords(r)[0]

    def energy_chords(self, r: np.ndarray) -> tuple[float, tuple | None]:
        """Exact reduced energy (positions eliminated) and the chord data, (inf, None) for
        an invalid geometry."""
        if kernels.COMPILED:
            disc, c = self.disc, self.clamps
            flags, e, chords, _ = kernels.energy_chords(
                r, disc.h, disc.axial, disc.bend, en.COS_MAX_ELEMENT_ROTATION, self.cum,
                self.loads, c.p_a, c.p_b)
            return self.compiled_energy(r, flags, e, chords)
        return self._energy_chords_numpy(r)

    def compiled_energy(self, r: np.ndarray, flags: int, e: float, chords: tuple
                        ) -> tuple[float, tuple | None]:
        """:meth:`energy_chords` from the ``(flags, energy, chords)`` of
        :func:`kernels.energy_chords` at the frames ``r``."""
        if flags & 2:
            return np.inf, None
        if flags == 0:
            p, chord0, s, phi, pp, pp2, _ = chords
            ct = (p, chord0, s, self.cum, phi, {"pp": pp, "pp2": pp2})
            return e + self.tip_energy(r), ct
        return self._energy_chords_numpy(r)

    def _energy_chords_numpy(self, r: np.ndarray) -> tuple[float, tuple | None]:
        """:meth:`energy_chords` by :func:`energy.chord_terms` (an element rotation near pi,
        or no compiled kernels)."""
        try:
            ct = en.chord_terms(self.disc, r, self.loads, check=True, cum=self.cum)
        except en.GeometryError:
            return np.inf, None
        c = self.clamps
        x, t, _ = en.eliminate_from_chords(self.disc, ct, c.p_a, c.p_b, self.loads)
        return en.reduced_energy(self.disc, ct, x, t, self.loads) + self.tip_energy(r), ct

    def free_rotation_gradient(self, g_w: np.ndarray) -> np.ndarray:
        return g_w[self.free]

    def update(self, r: np.ndarray, dw: np.ndarray, alpha: float) -> np.ndarray:
        """Frames after the body increment ``alpha * dw`` on the free nodes."""
        if kernels.COMPILED:
            return kernels.rotate(r, self.free, dw, alpha)
        out = r.copy()
        out[self.free] = r[self.free] @ expm(alpha * dw)
        return out

    def wrenches(self, r: np.ndarray, ev: Evaluation) -> tuple[np.ndarray, np.ndarray | None]:
        """Wrench of the cable on each clamp: minus the energy gradient w.r.t. the clamp
        pose (world components, torque about the clamp point)."""
        w_a = np.concatenate([-ev.g_x[0], -(r[0] @ ev.g_w[0])])
        if self.clamps.free_b:
            return w_a, None
        return w_a, np.concatenate([-ev.g_x[-1], -(r[-1] @ ev.g_w[-1])])

    def clamp_increments(self, gap: np.ndarray | None) -> np.ndarray | None:
        """Prescribed increments of all dofs closing the end-B gap (mixed state), else None."""
        if gap is None:
            return None
        zc = np.zeros(6 * (self.disc.n + 1))
        zc[-6:-3] = gap
        return zc


def closure_correction(full_band: np.ndarray, lin, prob: Problem, r_try: np.ndarray,
                       ct_try: tuple, t_ref: np.ndarray, shift: float = 0.0
                       ) -> np.ndarray | None:
    """Second-order correction of a trial step (clamped end B): frames ``r_try`` whose
    chords, summed from clamp A at the sectional force ``t_ref`` (N, world, first element),
    miss clamp B by ``gap`` get the linearised response to closing that gap (the Hessian
    ``lin`` + ``shift`` D of the iterate the step started from, zero gradient). A rotation
    step of the frames alone misses the closure at second order, and with a stiff EA that
    error costs ~ EA/L gap^2, far more than a step along a flat, curved valley gains (the
    Maratos effect of SQP): without the correction such steps are rejected and Newton
    crawls. Returns the corrected frames, None if not applicable (free end B) or the
    shifted Hessian is not positive definite."""
    c = prob.clamps
    if c.free_b or ct_try is None:
        return None
    x, _, _ = en.positions_from_chords(prob.disc, ct_try, c.p_a, t_ref)
    zc = prob.clamp_increments(c.p_b - x[-1])
    rhs = sparse_band_matvec(full_band, zc)
    d = lin.solve(-rhs[prob.lo:prob.hi], shift)
    if d is None:
        return None
    dw = d.reshape(-1, 6)[:, 3:]
    return prob.update(r_try, dw, 1.0)


def linear_step(full_band: np.ndarray, lin, prob: Problem, g_all: np.ndarray,
                zc: np.ndarray | None) -> tuple[np.ndarray, np.ndarray] | None:
    """Undamped Newton step of the (mixed) linearised equilibrium with the clamp increments
    ``zc`` prescribed (``lin``: the :class:`banded.ScaledHessian` of the free dofs):
    returns (all-dof increment, increment of the end-B reaction force), None if the
    Hessian is not positive definite."""
    if kernels.COMPILED:
        cb = lin.factor(0.0)
        if cb is None:
            return None
        return kernels.linear_step(full_band, cb, lin.dsc, g_all, zc, prob.lo, prob.hi)
    rhs = g_all if zc is None else g_all + sparse_band_matvec(full_band, zc)
    d = lin.solve(-rhs[prob.lo:prob.hi], 0.0)
    if d is None:
        return None
    dz = np.zeros_like(g_all) if zc is None else zc.copy()
    dz[prob.lo:prob.hi] += d
    # rows -6..-4 of H dz only involve the last 6 + (band - 1) dofs
    w = dz.size - 6 - (full_band.shape[0] - 1)
    df = band_matvec(full_band[:, w:], dz[w:])[-6:-3]
    return dz, df


def same_pose(p: np.ndarray | None, q: np.ndarray | None) -> bool:
    """Equal up to round-off (a clamp pose interpolated to t = 1 vs. the waypoint pose)."""
    if p is None or q is None:
        return p is None and q is None
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    if kernels.COMPILED:
        return p.shape == q.shape and kernels.close(p, q, 1e-14)
    return p.shape == q.shape and float(np.abs(p - q).max()) <= 1e-14 * max(
        1.0, float(np.abs(q).max()))


def cached_evaluation(state: RodState, clamps: Clamps, loads: np.ndarray) -> Evaluation | None:
    """The exact-elimination evaluation stored with ``state`` if it is for the same clamps,
    loads and (unchanged) frames, else None."""
    if state.cache is None:
        return None
    c, ld, frames, ev = state.cache[:4]
    if not (same_pose(c.p_a, clamps.p_a) and same_pose(c.r_a, clamps.r_a)
            and same_pose(c.p_b, clamps.p_b) and same_pose(c.r_b, clamps.r_b)
            and np.array_equal(ld, loads) and np.array_equal(frames, state.frames)):
        return None
    return ev


def cached_problem(state: RodState) -> Problem | None:
    """The :class:`Problem` of the solve that produced ``state``, None if not stored. Its
    clamps equal the new ones only to round-off (:func:`cached_evaluation`): use it for
    what depends on the discretisation, the loads and which ends are free (``lo``, ``hi``,
    ``free``, :meth:`Problem.update`, :func:`linear_step`, fixed load sums), not for
    anything evaluated at the clamps."""
    if state.cache is None or len(state.cache) < 7:
        return None
    return state.cache[6]


def cached_hessian(state: RodState, full_band: np.ndarray, prob: Problem):
    """The :class:`banded.ScaledHessian` (with its factors) that the solve producing
    ``state`` built from ``full_band`` (the same array object) on ``prob``'s free dofs,
    else None."""
    if state.cache is None or len(state.cache) < 6:
        return None
    band, lin = state.cache[4:6]
    if band is not full_band or lin is None or lin.band.shape[1] != prob.hi - prob.lo:
        return None
    return lin
