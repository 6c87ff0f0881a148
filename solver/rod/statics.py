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
from scipy.linalg import LinAlgError, cholesky_banded, cho_solve_banded, eig_banded

from . import energy as en
from .geometry import EYE3, expm
from .model import Discretization, RodProperties

_DEBUG = False


@dataclass
class SolverOptions:
    """Newton settings. Tolerances are relative to the moment scale max(EI)/L + |load| L."""

    rtol: float = 1e-10
    max_iterations: int = 40
    max_rotation_step: float = 0.6      # rad, per node and Newton step
    fd_step: float = 1e-7               # rad, finite-difference step of the Hessian
    central_differences: bool = False
    line_search_min: float = 1.0 / 256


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


def straight_state(disc: Discretization, p_a: np.ndarray, r_a: np.ndarray) -> RodState:
    """Stress-free straight rod along d3 of clamp A, frames equal to clamp A's rotation."""
    s = np.linspace(0.0, disc.props.length, disc.n + 1)
    return RodState(np.repeat(r_a[None], disc.n + 1, axis=0),
                    p_a + s[:, None] * r_a[:, 2][None, :])


def _band_matvec(ab: np.ndarray, v: np.ndarray) -> np.ndarray:
    """y = H v for symmetric H in lower band storage."""
    n = v.size
    y = ab[0] * v
    for k in range(1, ab.shape[0]):
        y[k:] += ab[k, : n - k] * v[: n - k]
        y[: n - k] += ab[k, : n - k] * v[k:]
    return y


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

    def energy(self, r: np.ndarray) -> float:
        try:
            x, _, _ = self.positions(r)
        except en.GeometryError:
            return np.inf
        return en.total_energy(self.disc, r, x, self.loads)

    def free_rotation_gradient(self, g_w: np.ndarray) -> np.ndarray:
        return g_w[1:] if self.clamps.free_b else g_w[1:-1]

    def update(self, r: np.ndarray, dw: np.ndarray, alpha: float) -> np.ndarray:
        """Frames after the body increment ``alpha * dw`` on the free nodes."""
        out = r.copy()
        sl = slice(1, None) if self.clamps.free_b else slice(1, -1)
        out[sl] = r[sl] @ expm(alpha * dw)
        return out


def _reduced_band(prob: _Problem, h12: np.ndarray) -> np.ndarray:
    band = en.assemble_band(prob.disc, h12)[:, prob.lo:prob.hi].copy()
    m = band.shape[1]
    for k in range(1, band.shape[0]):
        band[k, m - k:] = 0.0
    return band


def _newton_direction(prob: _Problem, band: np.ndarray, g_full: np.ndarray
                      ) -> tuple[np.ndarray, bool, float]:
    """Solve H d = -g on the free dofs; returns (rotation part (k,3), positive definite?, min
    eigenvalue of the Jacobi-scaled Hessian when indefinite else nan)."""
    diag = np.abs(band[0])
    dsc = 1.0 / np.sqrt(np.where(diag > 0.0, diag, 1.0))
    m = band.shape[1]
    scaled = band.copy()
    for k in range(band.shape[0]):
        scaled[k, : m - k] *= dsc[: m - k] * dsc[k:]
    rhs = -g_full * dsc
    try:
        cb = cholesky_banded(scaled, lower=True)
        d = cho_solve_banded((cb, True), rhs) * dsc
        return d.reshape(-1, 6)[:, 3:], True, np.nan
    except LinAlgError:
        pass
    lam, vec = eig_banded(scaled, lower=True, select="i", select_range=(0, 0))
    lam_min = float(lam[0])
    tau = max(-lam_min, 0.0) * 1.5 + 1e-6
    shifted = scaled.copy()
    shifted[0] += tau
    try:
        cb = cholesky_banded(shifted, lower=True)
        d = cho_solve_banded((cb, True), rhs) * dsc
    except LinAlgError:
        d = rhs * dsc
    v = (vec[:, 0] * dsc).reshape(-1, 6)[:, 3:]
    vmax = float(np.abs(v).max())
    dw = d.reshape(-1, 6)[:, 3:]
    if lam_min < 0.0 and vmax > 0.0:
        g_rot = g_full.reshape(-1, 6)[:, 3:]
        sgn = -1.0 if float(np.sum(g_rot * v)) > 0.0 else 1.0
        dw = dw + sgn * (0.2 / vmax) * v
    return dw, False, lam_min


def wrenches(prob: _Problem, r: np.ndarray, g_x: np.ndarray, g_w: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray | None]:
    """Wrench of the cable on each clamp: minus the energy gradient w.r.t. the clamp pose."""
    w_a = np.concatenate([-g_x[0], -(r[0] @ g_w[0])])
    if prob.clamps.free_b:
        return w_a, None
    return w_a, np.concatenate([-g_x[-1], -(r[-1] @ g_w[-1])])


def newton(disc: Discretization, clamps: Clamps, loads: np.ndarray, frames0: np.ndarray,
           options: SolverOptions | None = None) -> StaticResult:
    """Minimise the energy from the initial frames ``frames0`` (ends are overwritten)."""
    opt = options or SolverOptions()
    prob = _Problem(disc, clamps, loads)
    r = frames0.copy()
    prob.fix_ends(r)
    nan6 = np.full(6, np.nan)
    try:
        x, t, sig = prob.positions(r)
    except en.GeometryError as exc:
        return StaticResult(False, f"initial state invalid: {exc}", np.inf, 0,
                            RodState(r, np.full((disc.n + 1, 3), np.nan)), np.nan, nan6,
                            None if clamps.free_b else nan6, False)
    tol = opt.rtol * (prob.scale + float(np.abs(t).max()) * disc.props.length)
    energy = en.total_energy(disc, r, x, loads)
    pd_here: bool | None = None   # Hessian positive definite at the current iterate?
    nneg = 0
    reason = ""
    res = np.inf
    it = 0
    converged = False
    while True:
        g_x, g_w, et = en.gradient(disc, r, x, loads, sig)
        res = float(np.abs(prob.free_rotation_gradient(g_w)).max())
        tol = opt.rtol * (prob.scale + float(np.abs(t).max()) * disc.props.length)
        if _DEBUG:
            print(it, res, tol, energy, pd_here)
        if not np.isfinite(res):
            reason = "non-finite residual"
            break
        if res <= tol and pd_here:
            converged = True
            break
        if it >= opt.max_iterations:
            reason = f"no convergence in {opt.max_iterations} Newton iterations"
            break
        it += 1
        h12 = en.element_hessians(disc, r, x, et, opt.fd_step, opt.central_differences)
        band = _reduced_band(prob, h12)
        g_full = np.concatenate([g_x, g_w], axis=1)[1:] if clamps.free_b else \
            np.concatenate([g_x, g_w], axis=1)[1:-1]
        g_full = g_full.ravel()
        dw, pd, _ = _newton_direction(prob, band, g_full)
        if res <= tol and pd:
            pd_here = True
            continue
        if not pd:
            nneg += 1
        step = float(np.abs(dw).max())
        if step > opt.max_rotation_step:
            dw = dw * (opt.max_rotation_step / step)
        slope = float(np.sum(prob.free_rotation_gradient(g_w) * dw))
        alpha = 1.0
        accepted = False
        roundoff = 1e-13 * (abs(energy) + prob.scale * disc.props.length)
        while alpha >= opt.line_search_min:
            r_try = prob.update(r, dw, alpha)
            e_try = prob.energy(r_try)
            ok = e_try <= energy + 1e-4 * alpha * min(slope, 0.0) + roundoff
            if not pd:
                ok = e_try < energy or (e_try <= energy + roundoff and res <= tol * 10)
            if ok:
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            if res <= 10.0 * tol and pd:
                converged = True
                break
            reason = f"line search failed (residual {res:.3e} N*m)"
            break
        r = r_try
        x, t, sig = prob.positions(r)
        energy = e_try
        pd_here = pd and alpha == 1.0 and step <= opt.max_rotation_step
    g_x, g_w, _ = en.gradient(disc, r, x, loads, sig)
    w_a, w_b = wrenches(prob, r, g_x, g_w)
    state = RodState(r, x)
    if not converged:
        return StaticResult(False, reason, res, it, state, energy, nan6,
                            None if clamps.free_b else nan6, False, nneg, t)
    return StaticResult(True, "", res, it, state, energy, w_a, w_b, True, nneg, t)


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


__all__ = ["EYE3", "Clamps", "RodState", "SolverOptions", "StaticResult", "newton",
           "solve_static", "straight_state"]
