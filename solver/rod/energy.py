"""Energy, analytic gradient, banded Hessian and exact position elimination.

State: node frames ``R`` (N+1, 3, 3) and node positions ``X`` (N+1, 3), world, m.
Rotation variations are body (material) increments: ``R_i <- R_i expm(w_i)``; the
gradient w.r.t. ``w_i`` is a moment in material components at node i (N*m).

Element energy (length h, strains constant over the element):
``E_e = h/2 Gamma.C.Gamma + h/2 kappa.K.kappa`` with ``K = diag(EI1, EI2, GJ)`` and
``C = diag(GA, GA, EA)``. Dead loads ``f_i`` add ``-sum f_i . x_i``.

Unknown ordering for the Hessian: node by node ``[x_i (3), w_i (3)]``; an element couples
two nodes, so the matrix has half-bandwidth 11 and is stored in LAPACK lower band form.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import kernels
from .geometry import EYE3, beta, expm, hat, log_jl_parts, logm, transpose
from .model import Discretization

E3 = np.array([0.0, 0.0, 1.0])
BAND = 12  # rows of the lower band storage (half-bandwidth 11)
MAX_ELEMENT_ROTATION = 2.5  # rad: larger relative rotations across an element are refused
COS_MAX_ELEMENT_ROTATION = float(np.cos(MAX_ELEMENT_ROTATION))

# node-local dofs (x_e, w_e, x_e+1, w_e+1) -> element variables (w_a, w_b, dx), with sign
_P = np.array([6, 7, 8, 0, 1, 2, 6, 7, 8, 3, 4, 5])
_S = np.array([-1.0] * 3 + [1.0] * 9)
NODE_PERM, NODE_SIGN = _P, _S   # (for the compiled assembly, kernels.hessian_system)


def _mv(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched ``m @ v``."""
    return (m @ v[..., None])[..., 0]


def _tmv(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched ``m^T @ v``."""
    return (v[..., None, :] @ m)[..., 0, :]


def _dot(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Batched ``p . q`` over the last axis."""
    return np.einsum("...i,...i->...", p, q)


def _outer(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Batched ``p q^T``."""
    return p[..., :, None] * q[..., None, :]


class GeometryError(ArithmeticError):
    """The relative rotation across an element is too large for the discretisation."""


@dataclass
class ElementTerms:
    """Per-element energy and gradient blocks (leading shape = batch of elements)."""

    energy: np.ndarray   # (m,) J
    g_wa: np.ndarray     # (m, 3) dE/dw at the element's first node (material comps), N*m
    g_wb: np.ndarray     # (m, 3) dE/dw at the second node, N*m
    g_dx: np.ndarray     # (m, 3) dE/d(x_{e+1}-x_e) = sectional force, world, N
    jli: np.ndarray      # (m, 3, 3) J_l^{-1}(phi)
    phi: np.ndarray      # (m, 3) relative rotation vector = h * kappa
    u: np.ndarray | None = None      # (m, 3) A^T dx / h
    sig: np.ndarray | None = None    # (m, 3) stress resultant C Gamma (material), N
    dmat: np.ndarray | None = None   # (m, 3, 3) d Gamma / d phi
    g_phi: np.ndarray | None = None  # (m, 3) dE/dphi
    th2: np.ndarray | None = None    # (m,) |phi|^2
    bt: np.ndarray | None = None     # (m,) beta(|phi|)
    dbt: np.ndarray | None = None    # (m,) beta'(|phi|)/|phi|
    uu: np.ndarray | None = None     # (m, 3, 3) hat(u)


def _frame_terms(phi: np.ndarray, disc: Discretization, frame: dict | None) -> dict:
    """Terms of :func:`element_terms` that depend on the frames only (``phi``), computed
    once per frame state: ``frame`` (e.g. the cache of :func:`chord_terms`, which may hold
    ``pp`` = hat(phi) and ``pp2`` = hat(phi)^2) is filled in place and returned."""
    if frame is None:
        frame = {}
    if "jli" not in frame:
        th2 = _dot(phi, phi)
        bt, dbt = beta(np.sqrt(th2))
        pp = frame.get("pp")
        if pp is None:
            pp = hat(phi)
            frame["pp"] = pp
        pp2 = frame.get("pp2")
        if pp2 is None:
            pp2 = pp @ pp
        mu = disc.bend * phi / disc.h
        frame.update(th2=th2, bt=bt, dbt=dbt, mu=mu, ebend=0.5 * _dot(phi, mu),
                     jli=EYE3 - 0.5 * pp + bt[..., None, None] * pp2)
    return frame


def element_terms(a: np.ndarray, b: np.ndarray, dx: np.ndarray, disc: Discretization,
                  energy_only: bool = False, sig: np.ndarray | None = None,
                  phi: np.ndarray | None = None, frame: dict | None = None) -> ElementTerms:
    """Energy and analytic gradient of elements with end frames ``a``, ``b`` and chord ``dx``.

    ``sig``: the stress resultant ``C Gamma`` (material components, N) when known from
    equilibrium (position elimination); it replaces ``C Gamma`` computed from the chords,
    which for stiff EA loses digits (``EA * eps``). ``phi``: ``log(a^T b)`` if already
    known (e.g. from :func:`chord_terms` at the same frames), ``frame``: the frame-only
    cache belonging to that ``phi`` (see :func:`_frame_terms`).
    """
    h = disc.h
    cc = disc.axial
    if (kernels.COMPILED and not energy_only and sig is not None and phi is not None
            and frame is not None and "pp2" in frame and a.ndim == 3):
        (energy, g_wa, g_wb, g_dx, jli, u, d, g_phi, th2, bt, dbt,
         uu) = kernels.element_terms(a, dx, phi, frame["pp"], frame["pp2"], sig, h, cc,
                                     disc.bend)
        return ElementTerms(energy, g_wa, g_wb, g_dx, jli, phi, u, sig, d, g_phi, th2, bt,
                            dbt, uu)
    if phi is None:
        phi = logm(transpose(a) @ b)
        frame = None
    fr = _frame_terms(phi, disc, frame)
    th2, bt, dbt, pp, mu, jli = fr["th2"], fr["bt"], fr["dbt"], fr["pp"], fr["mu"], fr["jli"]
    u = _tmv(a, dx) / h
    pu = _dot(phi, u)
    p2u = phi * pu[..., None] - th2[..., None] * u
    gam = u - 0.5 * _mv(pp, u) + bt[..., None] * p2u - E3
    if sig is None:
        sig = cc * gam
    energy = 0.5 * h * _dot(gam, sig) + fr["ebend"]
    btm = bt[..., None, None]
    if energy_only:
        return ElementTerms(energy, phi, phi, phi, jli, phi)
    uu = hat(u)
    d = (0.5 * uu + dbt[..., None, None] * _outer(p2u, phi)
         + btm * (pu[..., None, None] * EYE3 + _outer(phi, u) - 2.0 * _outer(u, phi)))
    # g_wa = -J_l^{-T} g_phi - u x (J_l^{-T} h sig), g_wb = J_r^{-T} g_phi = J_l^{-1} g_phi
    g_phi = _tmv(d, h * sig) + mu
    jt = (np.stack([g_phi, sig], axis=-2) @ jli)          # rows: J_l^{-T} g_phi, J_l^{-T} sig
    jg, js = jt[..., 0, :], jt[..., 1, :]
    g_wa = -jg - h * _mv(uu, js)
    g_wb = _mv(jli, g_phi)
    g_dx = _mv(a, js)
    return ElementTerms(energy, g_wa, g_wb, g_dx, jli, phi, u, sig, d, g_phi, th2, bt, dbt, uu)


def _relative(r: np.ndarray, limit: float = MAX_ELEMENT_ROTATION) -> np.ndarray:
    """``R_e^T R_{e+1}`` of adjacent node frames; raises :class:`GeometryError` if they
    differ by more than ``limit`` rad."""
    q = transpose(r[:-1]) @ r[1:]
    flat = q.reshape(-1, 9)
    c = 0.5 * (flat[:, 0] + flat[:, 4] + flat[:, 8] - 1.0)
    if not np.isfinite(c).all() or (c < np.cos(limit)).any():
        raise GeometryError("relative rotation across an element too large")
    return q


def check_geometry(r: np.ndarray, limit: float = MAX_ELEMENT_ROTATION) -> None:
    """Raise :class:`GeometryError` if adjacent node frames differ by more than ``limit`` rad."""
    _relative(r, limit)


def load_sums(disc: Discretization, loads: np.ndarray) -> np.ndarray:
    """``cum[e] = sum_{i=1..e} f_i`` (N, 3), N: the loads between clamp A and element e."""
    cum = np.zeros((disc.n, 3))
    np.cumsum(loads[1:disc.n], axis=0, out=cum[1:])
    return cum


def _chord_terms(disc: Discretization, r: np.ndarray, loads: np.ndarray,
                 q: np.ndarray | None = None) -> tuple:
    """``P_e = A_e J_l(phi_e)``, stress-free chords, element compliances, load sums, phi."""
    h = disc.h
    a = r[:-1]
    if q is None:
        q = transpose(a) @ r[1:]
    phi, jlp, pp, pp2 = log_jl_parts(q)
    p = a @ jlp
    chord0 = h * p[:, :, 2]
    s = (p * (h / disc.axial)) @ transpose(p)
    cum = np.zeros((disc.n, 3))
    np.cumsum(loads[1:disc.n], axis=0, out=cum[1:])
    return p, chord0, s, cum, phi, {"pp": pp, "pp2": pp2}


def _positions(disc: Discretization, p: np.ndarray, chord0: np.ndarray, s: np.ndarray,
               t: np.ndarray, p_a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    dx = chord0 + _mv(s, t)
    x = np.empty((disc.n + 1, 3))
    x[0] = p_a
    np.cumsum(dx, axis=0, out=x[1:])
    x[1:] += p_a
    sig = _tmv(p, t)
    return x, sig


def eliminate_positions(disc: Discretization, r: np.ndarray, p_a: np.ndarray,
                        p_b: np.ndarray | None, loads: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact minimiser of the energy over the positions for fixed frames.

    Force balance along the rod gives the sectional force ``t_e = t_0 - sum_{i=1..e} f_i``;
    the chords follow from the constitutive law, ``t_0`` from the end condition (end B
    clamped at ``p_b``, or free: ``t_{N-1} = f_N``). Returns ``(X, t, sig)``, (N+1,3), (N,3)
    and the material stress resultants (N,3).
    """
    return eliminate_from_chords(disc, _chord_terms(disc, r, loads), p_a, p_b, loads)


def chord_terms(disc: Discretization, r: np.ndarray, loads: np.ndarray,
                check: bool = False, cum: np.ndarray | None = None) -> tuple:
    """Frame-dependent chord data, shared by :func:`eliminate_from_chords`,
    :func:`positions_from_chords` and :func:`reduced_energy`. ``check``: first apply
    :func:`check_geometry` (same relative rotations, computed once). ``cum``: the load
    sums of ``loads`` (:func:`load_sums`) if known."""
    if kernels.COMPILED:
        out, bad = kernels.chords(r, disc.h, disc.axial, COS_MAX_ELEMENT_ROTATION)
        if check and bad:
            raise GeometryError("relative rotation across an element too large")
        if out is not None:
            p, chord0, s, phi, pp, pp2, _ = out
            if cum is None:
                cum = load_sums(disc, loads)
            return p, chord0, s, cum, phi, {"pp": pp, "pp2": pp2}
    return _chord_terms(disc, r, loads, _relative(r) if check else None)


def eliminate_from_chords(disc: Discretization, ct: tuple, p_a: np.ndarray,
                          p_b: np.ndarray | None, loads: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`eliminate_positions` from precomputed :func:`chord_terms`."""
    p, chord0, s, cum = ct[:4]
    if kernels.COMPILED:
        if p_b is None:
            return kernels.positions(p, chord0, s, cum, p_a, None, loads[1:].sum(axis=0))
        return kernels.positions(p, chord0, s, cum, p_a, p_b, None)
    if p_b is None:
        t0 = loads[1:].sum(axis=0)
    else:
        rhs = (p_b - p_a) - chord0.sum(axis=0) + _mv(s, cum).sum(axis=0)
        t0 = np.linalg.solve(s.sum(axis=0), rhs)
    t = t0 - cum
    x, sig = _positions(disc, p, chord0, s, t, p_a)
    if p_b is not None:
        x[-1] = p_b
    return x, t, sig


def positions_from_chords(disc: Discretization, ct: tuple, p_a: np.ndarray, t0: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions for fixed frames and a given sectional force ``t_0`` of the first element
    (mixed formulation), from precomputed :func:`chord_terms`: force balance and the
    constitutive law hold exactly, the chords are summed from clamp A, and end B's position
    is whatever results (the closure gap is an equation of the Newton iteration).
    Returns ``(X, t, sig)``."""
    p, chord0, s, cum = ct[:4]
    if kernels.COMPILED:
        return kernels.positions(p, chord0, s, cum, p_a, None, t0)
    t = np.asarray(t0, dtype=float) - cum
    x, sig = _positions(disc, p, chord0, s, t, p_a)
    return x, t, sig


def reduced_energy(disc: Discretization, ct: tuple, x: np.ndarray, t: np.ndarray,
                   loads: np.ndarray) -> float:
    """Energy of a state whose positions follow from the forces ``t`` (constitutive law
    exact): ``sum 1/2 t.S t + 1/2 phi.K phi / h - sum f.x`` (no strain cancellation)."""
    s, phi = ct[2], ct[4]
    if kernels.COMPILED:
        return kernels.reduced_energy(s, phi, t, x, loads, disc.bend, disc.h)
    stretch = 0.5 * float(np.einsum("ei,ei->", t, _mv(s, t)))
    bend = 0.5 * float(np.einsum("ei,ei,i->", phi, phi, disc.bend)) / disc.h
    return stretch + bend - float(np.einsum("ei,ei->", loads, x))


def total_energy(disc: Discretization, r: np.ndarray, x: np.ndarray, loads: np.ndarray) -> float:
    """Elastic energy plus potential of the dead loads, J."""
    et = element_terms(r[:-1], r[1:], np.diff(x, axis=0), disc, energy_only=True)
    return float(et.energy.sum() - np.sum(loads * x))


def gradient(disc: Discretization, r: np.ndarray, x: np.ndarray, loads: np.ndarray,
             sig: np.ndarray | None = None, phi: np.ndarray | None = None,
             frame: dict | None = None) -> tuple[np.ndarray, np.ndarray, ElementTerms]:
    """Full gradient: ``(g_x (N+1,3) world N, g_w (N+1,3) material N*m, element terms)``.

    ``sig``: stress resultants from :func:`eliminate_positions` (see :func:`element_terms`);
    ``phi``: relative rotations at ``r`` if known (:func:`chord_terms`), ``frame`` their
    frame-only cache (the last entry of the chord data).
    """
    if (kernels.COMPILED and sig is not None and phi is not None and frame is not None
            and "pp2" in frame):
        g_x, g_w, (energy, g_wa, g_wb, g_dx, jli, u, d, g_phi, th2, bt, dbt, uu) = \
            kernels.element_gradient(r[:-1], x, phi, frame["pp"], frame["pp2"], sig,
                                     disc.h, disc.axial, disc.bend, loads)
        return g_x, g_w, ElementTerms(energy, g_wa, g_wb, g_dx, jli, phi, u, sig, d, g_phi,
                                      th2, bt, dbt, uu)
    et = element_terms(r[:-1], r[1:], np.diff(x, axis=0), disc, sig=sig, phi=phi,
                       frame=frame)
    g_x = -loads
    g_x = g_x.copy()
    g_x[:-1] -= et.g_dx
    g_x[1:] += et.g_dx
    g_w = np.empty_like(g_x)
    g_w[:-1] = et.g_wa
    g_w[-1] = 0.0
    g_w[1:] += et.g_wb
    return g_x, g_w, et


def _dlog_parts(phi: np.ndarray, v: np.ndarray, bt: np.ndarray, dbt: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """``(S, O)`` with ``d(J_l^{-1}(+-phi) v)/dphi = S +- O`` for a fixed vector ``v``.

    ``phi``, ``bt``, ``dbt`` may lack a leading batch axis of ``v`` (broadcast)."""
    pv = _dot(phi, v)
    th2 = _dot(phi, phi)
    p2v = phi * pv[..., None] - th2[..., None] * v
    odd = (dbt[..., None, None] * _outer(p2v, phi)
           + bt[..., None, None] * (pv[..., None, None] * EYE3 + _outer(phi, v)
                                    - 2.0 * _outer(v, phi)))
    return 0.5 * hat(v), odd


def _delta(th: np.ndarray) -> np.ndarray:
    """``gamma'(th)/th`` with ``gamma = beta'(th)/th`` (second derivative of J_l^{-1})."""
    th2 = th * th
    small = th < 0.5
    series = 1.0 / 3780.0 + th2 * (1.0 / 50400.0 + th2 * (1.0 / 997920.0
                                                           + th2 * (691.0 / 16345929600.0)))
    if small.all():
        return series
    ts = np.where(small, 1.0, th)
    half = 0.5 * ts
    cot = np.cos(half) / np.sin(half)
    closed = (32.0 - 6.0 * ts * cot - 6.0 * ts**2 / (1.0 - np.cos(ts))
              - ts**3 * cot / np.sin(half) ** 2) / (4.0 * ts**6)
    return np.where(small, series, closed)


def element_hessians_analytic(disc: Discretization, r: np.ndarray, et: ElementTerms
                              ) -> np.ndarray:
    """Exact element Hessians (N, 9, 9) in the element variables ``(w_a, w_b, dx)``:
    the compiled kernel (:mod:`kernels`) where numba is installed, else
    :func:`element_hessians_numpy`."""
    if not kernels.COMPILED:
        return element_hessians_numpy(disc, r, et)
    th2, bt, dbt = et.th2, et.bt, et.dbt
    if th2 is None:
        th2 = _dot(et.phi, et.phi)
        bt, dbt = beta(np.sqrt(th2))
    return kernels.element_hessians(r[:-1], et.phi, et.u, et.sig, et.dmat, et.jli, th2, bt,
                                    dbt, et.g_phi, disc.axial, disc.bend, disc.h)


def element_hessians_numpy(disc: Discretization, r: np.ndarray, et: ElementTerms
                           ) -> np.ndarray:
    """Exact element Hessians (N, 9, 9) in the element variables ``(w_a, w_b, dx)``.

    The element energy depends on the frames and the chord only through ``phi = log(A^T B)``
    and ``u = A^T dx / h``; the Hessian is ``J^T H_y J + T`` with ``H_y`` the (analytic)
    second derivatives in ``y = (phi, u)``, ``J`` the first derivatives of ``y`` w.r.t. the
    body increments and the chord, and ``T`` the derivative of ``J^T`` contracted with the
    gradient. The rotation block is symmetrised (removes the skew connection term of the
    body parametrisation), as the finite-difference version does. ``et`` must be the full
    (not energy-only) terms at ``r``.

    Evaluated with few large batched products: ``H_y`` (6x6) from one product
    ``[D, J_l^{-1}]^T C [D, J_l^{-1}]``, and ``(J^T H_y + G) J`` with ``T = G J`` (plus the
    chord-row part of ``T``), all elements at once.
    """
    h = disc.h
    n = et.phi.shape[0]
    a = r[:-1]
    phi, u, sig, d, jli = et.phi, et.u, et.sig, et.dmat, et.jli
    th2, bt, dbt, uu = et.th2, et.bt, et.dbt, et.uu
    if th2 is None:
        th2 = _dot(phi, phi)
        bt, dbt = beta(np.sqrt(th2))
        uu = hat(u)
    dl = _delta(np.sqrt(th2))
    jri = transpose(jli)
    g_u = h * _tmv(jli, sig)
    # H_y: second derivatives in (phi, u)
    su = _dot(sig, u)
    sp_ = _dot(sig, phi)
    pu = _dot(phi, u)
    q = sp_ * pu - th2 * su
    wv = sig * pu[:, None] + u * sp_[:, None] - 2.0 * su[:, None] * phi
    pw = _outer(phi, wv)
    f2 = (dl[:, None, None] * q[:, None, None] * _outer(phi, phi)
          + dbt[:, None, None] * (pw + transpose(pw) + q[:, None, None] * EYE3)
          + bt[:, None, None] * (_outer(sig, u) + _outer(u, sig) - 2.0 * su[:, None, None] * EYE3))
    # derivative parts of J_l^{-1}(+-phi) v for v = sig and v = g_phi, in one batch
    s_v, o_v = _dlog_parts(phi, np.stack([sig, et.g_phi]), bt, dbt)
    dj = np.empty((n, 3, 6))
    dj[:, :, :3] = d
    dj[:, :, 3:] = jli
    hy = transpose(dj) @ (disc.axial[:, None] * dj)     # [D, Jli]^T C [D, Jli]
    hy *= h
    hy[:, :3, :3] += h * f2
    hy[:, 0, 0] += disc.bend[0] / h
    hy[:, 1, 1] += disc.bend[1] / h
    hy[:, 2, 2] += disc.bend[2] / h
    dso = h * (s_v[0] - o_v[0])
    hy[:, 3:, :3] -= dso
    hy[:, :3, 3:] -= transpose(dso)
    # J: phi rows [-Jli, Jri, 0], u rows [hat(u), 0, A^T/h]
    jac = np.zeros((n, 6, 9))
    jac[:, :3, :3] = -jli
    jac[:, :3, 3:6] = jri
    jac[:, 3:, :3] = uu
    jac[:, 3:, 6:] = transpose(a) / h
    # G (T = G J on the rotation rows): w_a rows [d(-J_l^{-T} g)/dphi, hat(g_u)],
    # w_b rows [d(J_r^{-T} g)/dphi, 0]
    m = transpose(jac) @ hy
    gh = hat(g_u)
    m[:, :3, :3] += s_v[1] - o_v[1]
    m[:, :3, 3:] += gh
    m[:, 3:6, :3] += s_v[1] + o_v[1]
    out = m @ jac
    out[:, 6:, :3] -= (a @ gh) / h                       # chord-row part of T
    out += transpose(out)
    out *= 0.5
    return out


@lru_cache(maxsize=4)
def _perturbations(eps: float) -> np.ndarray:
    """(12, 3, 3): expm(+eps e_j) then expm(-eps e_j), j = 0..5 (node a: 0..2, node b: 3..5).
    Read-only (shared between calls)."""
    base = np.concatenate([np.eye(3), np.eye(3)]) * eps
    out = expm(np.concatenate([base, -base]))
    out.setflags(write=False)
    return out


def element_hessians(disc: Discretization, r: np.ndarray, x: np.ndarray, et: ElementTerms,
                     eps: float = 1e-7, central: bool = False) -> np.ndarray:
    """Element Hessians (N, 9, 9) in the element variables ``(w_a, w_b, dx)``.

    Rotation columns by finite differences of the analytic gradient (all elements and
    directions in one vectorised batch; forward by default, central on request), position
    columns analytic; symmetrised, which also removes the skew connection term of the body
    parametrisation. ``et`` must be the terms at ``(r, x)`` with the same ``sig``.
    """
    n = disc.n
    a = r[:-1]
    b = r[1:]
    dx = np.diff(x, axis=0)
    npert = 12 if central else 6
    pert = _perturbations(eps)[:npert]
    is_a = (np.arange(npert) % 6) < 3
    aa = np.where(is_a[:, None, None, None], a[None] @ pert[:, None], a[None])
    bb = np.where(is_a[:, None, None, None], b[None], b[None] @ pert[:, None])
    tp = element_terms(aa, bb, np.broadcast_to(dx, (npert, n, 3)), disc)
    g = np.concatenate([tp.g_wa, tp.g_wb, tp.g_dx], axis=-1)  # (npert, n, 9)
    if central:
        cols = (g[:6] - g[6:]) / (2.0 * eps)
    else:
        base = element_terms(a, b, dx, disc)
        g0 = np.concatenate([base.g_wa, base.g_wb, base.g_dx], axis=-1)
        cols = (g - g0[None]) / eps
    h9 = np.empty((n, 9, 9))
    h9[:, :, :6] = np.transpose(cols, (1, 2, 0))
    h9[:, :6, 6:] = np.transpose(h9[:, 6:, :6], (0, 2, 1))
    m = a @ transpose(et.jli)                                # A J_l^{-T}
    h9[:, 6:, 6:] = (m * disc.axial) @ transpose(m) / disc.h
    h9[:, :6, :6] = 0.5 * (h9[:, :6, :6] + np.transpose(h9[:, :6, :6], (0, 2, 1)))
    return h9


@lru_cache(maxsize=8)
def _band_index(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gather indices, signs and flat band positions of the element Hessian entries."""
    rr, cc = np.tril_indices(12)
    ndof = 6 * (n + 1)
    e = np.arange(n)[:, None]
    flat = (rr - cc)[None, :] * ndof + 6 * e + cc[None, :]
    out = (_P[rr] * 9 + _P[cc], _S[rr] * _S[cc], flat.ravel())
    for a in out:
        a.setflags(write=False)
    return out


def assemble_band(disc: Discretization, h9: np.ndarray) -> np.ndarray:
    """Lower band storage (12, 6(N+1)) of the global Hessian (all dofs, none removed).

    Node order ``[x_i, w_i]``; ``dx = x_{e+1} - x_e`` gives the signs.
    """
    if kernels.COMPILED:
        return kernels.assemble(h9, _P, _S)
    n = disc.n
    src, sgn, flat = _band_index(n)
    ndof = 6 * (n + 1)
    vals = (h9.reshape(n, 81)[:, src] * sgn).ravel()
    return np.bincount(flat, weights=vals, minlength=BAND * ndof).reshape(BAND, ndof)
