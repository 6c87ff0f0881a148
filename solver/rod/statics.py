"""Static equilibrium of one rod state: Newton on the frames with exact position elimination.

For fixed node frames the energy is quadratic in the positions; they are eliminated
exactly (:func:`energy.eliminate_positions`), so the unknowns are the interior node frames
(and the frame of a free end B). Each iteration assembles the full banded Hessian
(positions and rotations), whose Newton step restricted to the rotations equals the Newton
step of the reduced problem (Schur complement), then updates the frames on the group
``R_i <- R_i expm(dw_i)``, re-eliminates the positions and backtracks (Armijo) on the
reduced energy. An indefinite Hessian (failed Cholesky) is shifted, and a component along
the most negative curvature direction is added so that saddles and buckling points are
left instead of converged to. A solution is only accepted when the Hessian there is
positive definite (a stable equilibrium).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import LinAlgError
from scipy.linalg.lapack import dpbtrf, dpbtrs

from solver.contact.blas import single_threaded_blas

from . import energy as en
from .geometry import expm, logm
from .model import Discretization, RodProperties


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


@dataclass
class Clamps:
    """End conditions: clamp A (position (3,), rotation (3,3)); clamp B or None (free)."""

    p_a: np.ndarray
    r_a: np.ndarray
    p_b: np.ndarray | None
    r_b: np.ndarray | None

    @property
    def free_b(self) -> bool:
        return self.p_b is None


@dataclass
class RodState:
    """Node frames (N+1,3,3) and positions (N+1,3), world."""

    frames: np.ndarray
    positions: np.ndarray
    # evaluation at these frames from the solve that produced the state (clamps, loads,
    # frames, _Eval), reused by the tangent predictor when everything still matches
    cache: tuple | None = field(default=None, repr=False, compare=False)

    def copy(self) -> RodState:
        return RodState(self.frames.copy(), self.positions.copy())


@dataclass
class StaticResult:
    """Outcome of one static solve. Wrenches: exerted BY the cable ON the clamp, world
    components, torque about the clamp point, ``[F (N), T (N*m)]``."""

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
    hessian_band: np.ndarray | None = None   # full lower band (all dofs) of the last Hessian


def straight_state(disc: Discretization, p_a: np.ndarray, r_a: np.ndarray) -> RodState:
    """Stress-free straight rod along d3 of clamp A, frames equal to clamp A's rotation."""
    s = np.linspace(0.0, disc.props.length, disc.n + 1)
    return RodState(np.repeat(r_a[None], disc.n + 1, axis=0),
                    p_a + s[:, None] * r_a[:, 2][None, :])


_SHIFT_INDEX: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}


def _shift_index(rows: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """For lower band storage (rows, m): index ``[k, j] -> j + k`` (the row of entry
    ``ab[k, j]``; ``m`` = padding beyond the matrix) and the mask of entries outside it."""
    key = (rows, m)
    if key not in _SHIFT_INDEX:
        idx = np.arange(m)[None, :] + np.arange(rows)[:, None]
        outside = idx >= m
        _SHIFT_INDEX[key] = (np.where(outside, m, idx), outside)
    return _SHIFT_INDEX[key]


def _band_matvec(ab: np.ndarray, v: np.ndarray) -> np.ndarray:
    """y = H v for symmetric H in lower band storage (entries outside the matrix ignored)."""
    m = v.size
    idx, outside = _shift_index(ab.shape[0], m)
    vp = np.append(v, 0.0)
    lower = ab * vp[idx]                          # ab[k, j] * v[j + k] -> row j
    lower[outside] = 0.0
    y = lower.sum(axis=0)
    upper = ab[1:] * v                            # ab[k, j] * v[j] -> row j + k
    upper[outside[1:]] = 0.0
    y += np.bincount(idx[1:].ravel(), weights=upper.ravel(), minlength=m + 1)[:m]
    return y


def _sparse_band_matvec(ab: np.ndarray, v: np.ndarray) -> np.ndarray:
    """:func:`_band_matvec` for a ``v`` whose nonzeros span a short range (e.g. clamp
    increments at one end): only the window of rows and columns it touches is multiplied."""
    nz = np.flatnonzero(v)
    m = v.size
    y = np.zeros(m)
    if nz.size == 0:
        return y
    k = ab.shape[0] - 1
    lo, hi = max(int(nz[0]) - k, 0), min(int(nz[-1]) + k + 1, m)
    if hi - lo > m // 2:
        return _band_matvec(ab, v)
    y[lo:hi] = _band_matvec(ab[:, lo:hi], v[lo:hi])
    return y


def _cholesky(mat: np.ndarray) -> np.ndarray:
    """Lower band Cholesky factor (LAPACK ``pbtrf``); LinAlgError if not positive definite."""
    if not np.isfinite(mat).all():
        raise ValueError("array must not contain infs or NaNs")
    cb, info = dpbtrf(mat, lower=1)
    if info > 0:
        raise LinAlgError(f"{info}-th leading minor not positive definite")
    if info < 0:
        raise ValueError(f"illegal value in {-info}-th argument of internal pbtrf")
    return cb


def _cho_solve(cb: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve with a lower band Cholesky factor (LAPACK ``pbtrs``)."""
    x, info = dpbtrs(cb, rhs, lower=1)
    if info != 0:
        raise ValueError(f"illegal value in {-info}-th argument of internal pbtrs")
    return x


@dataclass
class _Eval:
    """Positions, forces and gradient at one iterate (``gap``: end-B closure, mixed only)."""

    x: np.ndarray
    t: np.ndarray
    sig: np.ndarray
    gap: np.ndarray | None
    g_x: np.ndarray
    g_w: np.ndarray
    et: en.ElementTerms
    ct: tuple | None = None   # chord data at the same frames (energy.chord_terms)


def element_hessians(disc: Discretization, r: np.ndarray, x: np.ndarray, et: en.ElementTerms,
                     opt: SolverOptions) -> np.ndarray:
    """Element Hessians: analytic by default, finite differences on request."""
    if opt.analytic_hessian:
        return en.element_hessians_analytic(disc, r, et)
    return en.element_hessians(disc, r, x, et, opt.fd_step, opt.central_differences)


class _Problem:
    """Fixed data of one static solve (discretisation, clamps, loads)."""

    def __init__(self, disc: Discretization, clamps: Clamps, loads: np.ndarray):
        self.disc = disc
        self.clamps = clamps
        self.loads = loads
        n = disc.n
        self.lo = 6
        self.hi = 6 * (n + 1) if clamps.free_b else 6 * n
        total = float(np.abs(loads).sum())
        self.scale = disc.moment_scale + total * disc.props.length

    def fix_ends(self, r: np.ndarray) -> None:
        r[0] = self.clamps.r_a
        if not self.clamps.free_b:
            r[-1] = self.clamps.r_b

    def positions(self, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        en.check_geometry(r)
        c = self.clamps
        return en.eliminate_positions(self.disc, r, c.p_a, c.p_b, self.loads)

    def evaluate(self, r: np.ndarray, t0: np.ndarray | None, ct: tuple | None = None
                 ) -> _Eval:
        """State quantities at frames ``r``: exact position elimination (``t0`` None) or the
        mixed state with sectional force ``t0`` of the first element (clamped end B)."""
        c = self.clamps
        if ct is None:
            ct = en.chord_terms(self.disc, r, self.loads, check=True)
        if t0 is None or c.free_b:
            x, t, sig = en.eliminate_from_chords(self.disc, ct, c.p_a, c.p_b, self.loads)
            gap = None
        else:
            x, t, sig = en.positions_from_chords(self.disc, ct, c.p_a, t0)
            gap = c.p_b - x[-1]
        g_x, g_w, et = en.gradient(self.disc, r, x, self.loads, sig, ct[4], ct[5])
        return _Eval(x, t, sig, gap, g_x, g_w, et, ct)

    def energy_at(self, ev: _Eval) -> float:
        """Exact reduced energy at the frames of ``ev`` (from its chord data)."""
        if ev.gap is None:
            x, t = ev.x, ev.t
        else:
            c = self.clamps
            x, t, _ = en.eliminate_from_chords(self.disc, ev.ct, c.p_a, c.p_b, self.loads)
        return en.reduced_energy(self.disc, ev.ct, x, t, self.loads)

    def energy(self, r: np.ndarray) -> float:
        return self.energy_chords(r)[0]

    def energy_chords(self, r: np.ndarray) -> tuple[float, tuple | None]:
        """Exact reduced energy (positions eliminated) and the chord data, (inf, None) for
        an invalid geometry."""
        try:
            ct = en.chord_terms(self.disc, r, self.loads, check=True)
        except en.GeometryError:
            return np.inf, None
        c = self.clamps
        x, t, _ = en.eliminate_from_chords(self.disc, ct, c.p_a, c.p_b, self.loads)
        return en.reduced_energy(self.disc, ct, x, t, self.loads), ct

    def free_rotation_gradient(self, g_w: np.ndarray) -> np.ndarray:
        return g_w[1:] if self.clamps.free_b else g_w[1:-1]

    def update(self, r: np.ndarray, dw: np.ndarray, alpha: float) -> np.ndarray:
        """Frames after the body increment ``alpha * dw`` on the free nodes."""
        out = r.copy()
        sl = slice(1, None) if self.clamps.free_b else slice(1, -1)
        out[sl] = r[sl] @ expm(alpha * dw)
        return out


def _reduced_band(prob: _Problem, full_band: np.ndarray) -> np.ndarray:
    band = full_band[:, prob.lo:prob.hi].copy()
    band[_shift_index(band.shape[0], band.shape[1])[1]] = 0.0
    return band


class _Linear:
    """Jacobi-scaled banded Hessian on the free dofs with shifted Cholesky solves."""

    def __init__(self, band: np.ndarray):
        self.band = band
        diag = np.abs(band[0])
        self.dsc = 1.0 / np.sqrt(np.where(diag > 0.0, diag, 1.0))
        idx, outside = _shift_index(band.shape[0], band.shape[1])
        self.scaled = band * (np.append(self.dsc, 0.0)[idx] * self.dsc)
        self.scaled[outside] = band[outside]
        self._factors: dict[float, np.ndarray | None] = {}
        self._lam: float | None = None

    def factor(self, shift: float) -> np.ndarray | None:
        if shift not in self._factors:
            mat = self.scaled.copy()
            mat[0] += shift
            try:
                self._factors[shift] = _cholesky(mat)
            except LinAlgError:
                self._factors[shift] = None
        return self._factors[shift]

    @property
    def positive_definite(self) -> bool:
        return self.factor(0.0) is not None

    def min_eig(self) -> tuple[float, np.ndarray, float]:
        """Most negative eigenpair of the scaled Hessian by shifted inverse iteration.

        Returns (eigenvalue estimate, unscaled eigenvector, positive-definite shift found).
        """
        tau = 1e-8
        while self.factor(tau) is None and tau < 1e8:
            tau *= 4.0
        cb = self.factor(tau)
        m = self.scaled.shape[1]
        v = np.cos(np.arange(m) * 0.7) + 0.1
        if cb is None:
            return -tau, v * self.dsc, tau
        for _ in range(8):
            v = _cho_solve(cb, v)
            v /= np.linalg.norm(v)
        lam = float(v @ _band_matvec(self.scaled, v))
        return lam, v * self.dsc, tau

    def rotation_mode(self) -> np.ndarray:
        """Lowest eigenvector of the rotation Schur complement (positions eliminated) in the
        Euclidean metric of the rotation dofs, by inverse iteration with a rotation-only
        diagonal shift that makes the matrix positive definite. Under compression this is
        the lowest buckling mode (the Jacobi-scaled eigenvector can be a short wave).
        Returns the rotation part (k, 3)."""
        m = self.band.shape[1]
        rot = (np.arange(m) % 6) >= 3
        scale = float(np.abs(self.band[0][rot]).max())
        tau = 1e-10 * scale
        cb = None
        while tau < 1e8 * scale:
            mat = self.band.copy()
            mat[0, rot] += tau
            try:
                cb = _cholesky(mat)
                break
            except LinAlgError:
                tau *= 4.0
        v = np.where(rot, np.cos(np.arange(m) * 0.37) + 0.2, 0.0)
        if cb is None:
            return v.reshape(-1, 6)[:, 3:]
        for _ in range(10):
            v = np.where(rot, _cho_solve(cb, v), 0.0)
            v /= np.linalg.norm(v)
        return v.reshape(-1, 6)[:, 3:]

    def solve(self, rhs: np.ndarray, shift: float) -> np.ndarray | None:
        """``(H + shift D) d = rhs`` (D the Jacobi diagonal), or None if not PD."""
        cb = self.factor(shift)
        if cb is None:
            return None
        return _cho_solve(cb, rhs * self.dsc) * self.dsc


def _newton_direction(prob: _Problem, band: np.ndarray, g_full: np.ndarray
                      ) -> tuple[np.ndarray, bool, float]:
    """Newton direction on the free dofs: rotation part (k,3), positive definite?, shift."""
    lin = _Linear(band)
    d = lin.solve(-g_full, 0.0)
    if d is not None:
        return d.reshape(-1, 6)[:, 3:], True, 0.0
    lam, _, _ = lin.min_eig()
    shift = 1.5 * max(-lam, 0.0) + 1e-10
    d = lin.solve(-g_full, shift)
    if d is None:
        d = -g_full * lin.dsc**2
    return d.reshape(-1, 6)[:, 3:], False, shift


def wrenches(prob: _Problem, r: np.ndarray, g_x: np.ndarray, g_w: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray | None]:
    """Wrench of the cable on each clamp: minus the energy gradient w.r.t. the clamp pose."""
    w_a = np.concatenate([-g_x[0], -(r[0] @ g_w[0])])
    if prob.clamps.free_b:
        return w_a, None
    return w_a, np.concatenate([-g_x[-1], -(r[-1] @ g_w[-1])])


def _capped(dw: np.ndarray, cap: float) -> np.ndarray:
    step = float(np.abs(dw).max())
    return dw * (cap / step) if step > cap else dw


def _damped_step(prob: _Problem, lin: _Linear, r: np.ndarray, g_full: np.ndarray,
                 g_red: np.ndarray, energy: float, shift: float, opt: SolverOptions
                 ) -> tuple[np.ndarray, float, float, bool]:
    """Levenberg-Marquardt step on a positive definite Hessian: (frames, energy, shift, ok)."""
    roundoff = 1e-13 * (abs(energy) + prob.scale * prob.disc.props.length)
    for _ in range(30):
        d = lin.solve(-g_full, shift)
        if d is None:
            shift = max(4.0 * shift, 1e-10)
            continue
        dw = _capped(d.reshape(-1, 6)[:, 3:], opt.max_rotation_step)
        slope = float(np.sum(g_red * dw))
        r_try = prob.update(r, dw, 1.0)
        e_try = prob.energy(r_try)
        if e_try <= energy + 1e-4 * min(slope, 0.0) + roundoff:
            return r_try, e_try, (0.0 if shift < 1e-9 else shift / 8.0), True
        shift = max(4.0 * shift, 1e-10)
    return r, energy, shift, False


def _escape_step(prob: _Problem, lin: _Linear, r: np.ndarray, g_full: np.ndarray,
                 g_red: np.ndarray, energy: float, shift: float, opt: SolverOptions
                 ) -> tuple[np.ndarray, float, float, bool]:
    """Indefinite Hessian (e.g. a compressed straight column): leave the saddle along the
    most negative curvature direction ``v``. The exact reduced energy is scanned along
    ``+-alpha v`` for geometrically spaced amplitudes (largest rotation ``alpha`` from the
    step cap down to ~1e-3 of it), and the shifted Newton step is tried alone and combined
    with the best mode amplitude; the lowest energy below the current one is taken. The
    scan finds the mode amplitude that absorbs the end shortening in one step, instead of
    many small escape steps."""
    lam, vec, tau = lin.min_eig()
    shift = max(shift / 4.0, tau, 1.5 * max(-lam, 0.0) + 1e-10)
    best = (energy, r)
    best_alpha = 0.0
    v_rot = vec.reshape(-1, 6)[:, 3:]
    for mode in (lin.rotation_mode(), v_rot):
        vmax = max(float(np.abs(mode).max()), 1e-300)
        mode = mode / vmax
        if float(np.sum(g_red * mode)) > 0.0:
            mode = -mode
        alpha = opt.max_rotation_step
        for _ in range(11):
            for sgn in (1.0, -1.0):
                r_try = prob.update(r, mode, sgn * alpha)
                e_try = prob.energy(r_try)
                if e_try < best[0]:
                    best = (e_try, r_try)
                    best_alpha = sgn * alpha
                    v_rot = mode
            alpha *= 0.5
    for _ in range(12):
        d = lin.solve(-g_full, shift)
        if d is None:
            shift *= 4.0
            continue
        base = d.reshape(-1, 6)[:, 3:]
        for gamma in {0.0, best_alpha, 0.5 * best_alpha}:
            dw = _capped(base + gamma * v_rot, opt.max_rotation_step)
            r_try = prob.update(r, dw, 1.0)
            e_try = prob.energy(r_try)
            if e_try < best[0]:
                best = (e_try, r_try)
        break
    if best[0] < energy:
        return best[1], best[0], shift, True
    return r, energy, shift, False


def _same(p: np.ndarray | None, q: np.ndarray | None) -> bool:
    """Equal up to round-off (a clamp pose interpolated to t = 1 vs. the waypoint pose)."""
    if p is None or q is None:
        return p is None and q is None
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    return p.shape == q.shape and float(np.abs(p - q).max()) <= 1e-14 * max(
        1.0, float(np.abs(q).max()))


def _cached_eval(state: RodState, clamps: Clamps, loads: np.ndarray) -> _Eval | None:
    """The exact-elimination evaluation stored with ``state`` if it is for the same clamps,
    loads and (unchanged) frames, else None."""
    if state.cache is None:
        return None
    c, ld, frames, ev = state.cache
    if not (_same(c.p_a, clamps.p_a) and _same(c.r_a, clamps.r_a) and _same(c.p_b, clamps.p_b)
            and _same(c.r_b, clamps.r_b) and np.array_equal(ld, loads)
            and np.array_equal(frames, state.frames)):
        return None
    return ev


def _clamp_increments(prob: _Problem, gap: np.ndarray | None) -> np.ndarray | None:
    """Prescribed increments of all dofs closing the end-B gap (mixed state), else None."""
    if gap is None:
        return None
    zc = np.zeros(6 * (prob.disc.n + 1))
    zc[-6:-3] = gap
    return zc


def _linear_step(full_band: np.ndarray, lin: _Linear, prob: _Problem, g_all: np.ndarray,
                 zc: np.ndarray | None) -> tuple[np.ndarray, np.ndarray] | None:
    """Undamped Newton step of the (mixed) linearised equilibrium with the clamp increments
    ``zc`` prescribed: returns (all-dof increment, increment of the end-B reaction force)."""
    rhs = g_all if zc is None else g_all + _sparse_band_matvec(full_band, zc)
    d = lin.solve(-rhs[prob.lo:prob.hi], 0.0)
    if d is None:
        return None
    dz = np.zeros_like(g_all) if zc is None else zc.copy()
    dz[prob.lo:prob.hi] += d
    # rows -6..-4 of H dz only involve the last 6 + (band - 1) dofs
    w = dz.size - 6 - (full_band.shape[0] - 1)
    df = _band_matvec(full_band[:, w:], dz[w:])[-6:-3]
    return dz, df


def newton(disc: Discretization, clamps: Clamps, loads: np.ndarray, frames0: np.ndarray,
           options: SolverOptions | None = None, force0: np.ndarray | None = None
           ) -> StaticResult:
    """Minimise the energy from the initial frames ``frames0`` (ends are overwritten).

    Mixed Newton (clamped end B): the iterate is (frames, sectional force ``t_0``), the
    positions follow from force balance and the constitutive law summed from clamp A, and
    the end-B closure gap is prescribed in the linearised equilibrium; the Newton update of
    the end force comes from the linearised reaction, so a small frame error never turns
    into a large false axial force (error x EA). ``force0``: initial ``t_0`` (e.g. from the
    tangent predictor); None starts from the exact position elimination. Steps are accepted
    on the exact reduced energy (positions eliminated). If the undamped step fails or the
    Hessian is indefinite, the iterate is reset to the exact elimination and
    Levenberg-Marquardt damping / negative-curvature escape steps are used; a solution is
    only accepted when the Hessian there is positive definite (a stable equilibrium).
    """
    with single_threaded_blas():
        return _newton(disc, clamps, loads, frames0, options, force0)


def _newton(disc: Discretization, clamps: Clamps, loads: np.ndarray, frames0: np.ndarray,
            options: SolverOptions | None, force0: np.ndarray | None) -> StaticResult:
    """:func:`newton` (BLAS limited to one thread by the caller)."""
    opt = options or SolverOptions()
    prob = _Problem(disc, clamps, loads)
    r = frames0.copy()
    prob.fix_ends(r)
    nan6 = np.full(6, np.nan)
    t0 = None
    if force0 is not None and opt.mixed and not clamps.free_b:
        t0 = np.asarray(force0, dtype=float).copy()
    try:
        ev = prob.evaluate(r, t0)
    except en.GeometryError as exc:
        return StaticResult(False, f"initial state invalid: {exc}", np.inf, 0,
                            RodState(r, np.full((disc.n + 1, 3), np.nan)), np.nan, nan6,
                            None if clamps.free_b else nan6, False)
    energy = prob.energy_at(ev)
    pd_here: bool | None = None   # Hessian positive definite at the current iterate?
    full_band = None
    nneg = 0
    reason = ""
    res = np.inf
    it = 0
    shift = 0.0
    converged = False
    sl = slice(1, None) if clamps.free_b else slice(1, -1)
    length = disc.props.length
    roundoff = 1e-13 * (abs(energy) + prob.scale * length) if np.isfinite(energy) else 0.0
    while True:
        g_red = prob.free_rotation_gradient(ev.g_w)
        res = float(np.abs(g_red).max())
        tol = opt.rtol * (prob.scale + float(np.abs(ev.t).max()) * length)
        if not np.isfinite(res):
            reason = "non-finite residual"
            break
        if res <= tol and pd_here:
            if ev.gap is None:
                converged = True
                break
            ev = prob.evaluate(r, None, ev.ct)   # close the gap exactly, then re-check
            continue
        if it >= opt.max_iterations:
            reason = f"no convergence in {opt.max_iterations} Newton iterations"
            break
        it += 1
        h9 = element_hessians(disc, r, ev.x, ev.et, opt)
        full_band = en.assemble_band(disc, h9)
        lin = _Linear(_reduced_band(prob, full_band))
        pd = lin.positive_definite
        pd_here = pd
        if res <= tol and pd and ev.gap is None:
            continue
        g_all = np.concatenate([ev.g_x, ev.g_w], axis=1).ravel()
        if pd and shift == 0.0:
            step = _linear_step(full_band, lin, prob, g_all, _clamp_increments(prob, ev.gap))
            if step is not None:
                dz, df = step
                dw = dz.reshape(-1, 6)[sl, 3:]
                big = float(np.abs(dw).max())
                scale = min(1.0, opt.max_rotation_step / big) if big > 0.0 else 1.0
                r_try = prob.update(r, dw, scale)
                e_try, ct = prob.energy_chords(r_try)
                if e_try <= energy + roundoff:
                    t_try = None
                    if not clamps.free_b and opt.mixed:
                        t_try = ev.t[0] + scale * df
                    try:
                        ev = prob.evaluate(r_try, t_try, ct)
                        r, energy = r_try, e_try
                        pd_here = scale == 1.0
                        continue
                    except en.GeometryError:
                        pass
        if ev.gap is not None:
            # fall back to the exact elimination at the same frames
            ev = prob.evaluate(r, None, ev.ct)
            pd_here = None
            continue
        g_full = g_all.reshape(-1, 6)[sl].ravel()
        if pd:
            r_try, e_try, shift, accepted = _damped_step(prob, lin, r, g_full, g_red, energy,
                                                          max(shift, 1e-10), opt)
        else:
            if opt.max_negative_steps is not None and nneg >= opt.max_negative_steps:
                reason = (f"indefinite Hessian after {nneg} negative-curvature steps "
                          f"(residual {res:.3e} N*m)")
                break
            nneg += 1
            r_try, e_try, shift, accepted = _escape_step(prob, lin, r, g_full, g_red, energy,
                                                          shift, opt)
        if not accepted:
            if res <= 10.0 * tol and pd:
                converged = True
                break
            reason = f"no descent step found (residual {res:.3e} N*m)"
            break
        pd_here = False
        shift = 0.0 if shift < 1e-9 else shift / 8.0
        r = r_try
        ev = prob.evaluate(r, None)
        energy = e_try
    w_a, w_b = wrenches(prob, r, ev.g_x, ev.g_w)
    state = RodState(r, ev.x)
    if converged and ev.gap is None:
        kept = Clamps(*(None if v is None else np.array(v, dtype=float) for v in
                        (clamps.p_a, clamps.r_a, clamps.p_b, clamps.r_b)))
        state.cache = (kept, np.array(loads, dtype=float), r.copy(), ev)
    if not converged:
        return StaticResult(False, reason, res, it, state, energy, nan6,
                            None if clamps.free_b else nan6, False, nneg, ev.t, full_band)
    return StaticResult(True, "", res, it, state, energy, w_a, w_b, True, nneg, ev.t,
                        full_band)


def tangent_predictor(disc: Discretization, loads: np.ndarray, state: RodState,
                      band: np.ndarray | None, old_clamps: Clamps, new_clamps: Clamps,
                      options: SolverOptions | None = None, return_force: bool = False):
    """First-order (Euler) prediction of the frames after a clamp motion.

    Solves the linearised equilibrium ``H_ff dz_f = -(g_f + H_fc dz_c)`` at the old
    equilibrium, with ``dz_c`` the prescribed clamp increments, so the predicted frames
    are consistent with the moved ends to first order. ``band``: full Hessian band at
    ``state`` if known. With ``return_force`` also returns the predicted sectional force
    ``t_0`` of the first element (linearised reaction; None for a free end B or when the
    Hessian is not positive definite), the start of the mixed Newton iteration.
    """
    with single_threaded_blas():
        return _tangent_predictor(disc, loads, state, band, old_clamps, new_clamps, options,
                                  return_force)


def _tangent_predictor(disc: Discretization, loads: np.ndarray, state: RodState,
                       band: np.ndarray | None, old_clamps: Clamps, new_clamps: Clamps,
                       options: SolverOptions | None, return_force: bool):
    """:func:`tangent_predictor` (BLAS limited to one thread by the caller)."""
    opt = options or SolverOptions()
    r = state.frames
    prob = _Problem(disc, old_clamps, loads)
    ev = _cached_eval(state, old_clamps, loads)
    if ev is None:
        ev = prob.evaluate(r, None)
    full_band = band
    if full_band is None:
        full_band = en.assemble_band(disc, element_hessians(disc, r, ev.x, ev.et, opt))
    ndof = 6 * (disc.n + 1)
    zc = np.zeros(ndof)
    zc[0:3] = new_clamps.p_a - old_clamps.p_a
    zc[3:6] = logm(old_clamps.r_a.T @ new_clamps.r_a)
    if not old_clamps.free_b:
        zc[-6:-3] = new_clamps.p_b - old_clamps.p_b
        zc[-3:] = logm(old_clamps.r_b.T @ new_clamps.r_b)
    g_all = np.concatenate([ev.g_x, ev.g_w], axis=1).ravel()
    lin = _Linear(_reduced_band(prob, full_band))
    step = _linear_step(full_band, lin, prob, g_all, zc)
    out = r.copy()
    force = None
    if step is not None:
        dz, df = step
        sl = slice(1, None) if old_clamps.free_b else slice(1, -1)
        dw = dz.reshape(-1, 6)[sl, 3:]
        big = float(np.abs(dw).max())
        scale = min(1.0, opt.max_rotation_step / big) if big > 0.0 else 1.0
        out = prob.update(r, dw, scale)
        if not old_clamps.free_b and scale == 1.0:
            force = ev.t[0] + df
    out[0] = new_clamps.r_a
    if not new_clamps.free_b:
        out[-1] = new_clamps.r_b
    if return_force:
        return out, force
    return out


def solve_static(props: RodProperties, n_elements: int,
                 clamp_a: tuple[np.ndarray, np.ndarray],
                 clamp_b: tuple[np.ndarray, np.ndarray] | None,
                 gravity: np.ndarray | tuple[float, float, float] = (0.0, 0.0, -9.81),
                 initial_state: RodState | None = None,
                 tip_force: np.ndarray | None = None,
                 options: SolverOptions | None = None) -> StaticResult:
    """One static equilibrium (no continuation).

    ``clamp_a``/``clamp_b``: (position (3,) m, rotation (3,3)) world; the rotation is the
    rod's material frame at that end (d3 = tangent towards s = L at both ends).
    ``clamp_b=None``: end B free. ``tip_force``: dead force on end B (N, world).
    Starts from ``initial_state`` or the straight stress-free rod at clamp A.
    """
    disc = Discretization.build(props, n_elements)
    p_a = np.asarray(clamp_a[0], dtype=float)
    r_a = np.asarray(clamp_a[1], dtype=float)
    clamps = Clamps(p_a, r_a, None, None) if clamp_b is None else Clamps(
        p_a, r_a, np.asarray(clamp_b[0], dtype=float), np.asarray(clamp_b[1], dtype=float))
    loads = disc.node_loads(np.asarray(gravity, dtype=float), tip_force)
    state = initial_state or straight_state(disc, p_a, r_a)
    return newton(disc, clamps, loads, state.frames, options)


__all__ = ["Clamps", "RodState", "SolverOptions", "StaticResult", "newton",
           "solve_static", "straight_state"]
