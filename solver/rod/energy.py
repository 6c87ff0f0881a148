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

import numpy as np

from .geometry import EYE3, beta, expm, hat, jl, logm, transpose
from .model import Discretization

E3 = np.array([0.0, 0.0, 1.0])
BAND = 12  # rows of the lower band storage (half-bandwidth 11)

# node-local dofs (x_e, w_e, x_e+1, w_e+1) -> element variables (w_a, w_b, dx), with sign
_P = np.array([6, 7, 8, 0, 1, 2, 6, 7, 8, 3, 4, 5])
_S = np.array([-1.0] * 3 + [1.0] * 9)


def _mv(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched ``m @ v``."""
    return (m @ v[..., None])[..., 0]


def _tmv(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched ``m^T @ v``."""
    return (v[..., None, :] @ m)[..., 0, :]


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


def element_terms(a: np.ndarray, b: np.ndarray, dx: np.ndarray, disc: Discretization,
                  energy_only: bool = False, sig: np.ndarray | None = None) -> ElementTerms:
    """Energy and analytic gradient of elements with end frames ``a``, ``b`` and chord ``dx``.

    ``sig``: the stress resultant ``C Gamma`` (material components, N) when known from
    equilibrium (position elimination); it replaces ``C Gamma`` computed from the chords,
    which for stiff EA loses digits (``EA * eps``).
    """
    h = disc.h
    kk = disc.bend
    cc = disc.axial
    phi = logm(transpose(a) @ b)
    th2 = np.sum(phi * phi, axis=-1)
    bt, dbt = beta(np.sqrt(th2))
    u = _tmv(a, dx) / h
    pu = np.sum(phi * u, axis=-1)
    p2u = phi * pu[..., None] - th2[..., None] * u
    gam = u - 0.5 * np.cross(phi, u) + bt[..., None] * p2u - E3
    if sig is None:
        sig = cc * gam
    mu = kk * phi / h
    energy = 0.5 * h * np.sum(gam * sig, axis=-1) + 0.5 * np.sum(phi * mu, axis=-1)
    pp = hat(phi)
    pp2 = pp @ pp
    jli = EYE3 - 0.5 * pp + bt[..., None, None] * pp2
    if energy_only:
        return ElementTerms(energy, phi, phi, phi, jli, phi)
    jri = EYE3 + 0.5 * pp + bt[..., None, None] * pp2
    uu = hat(u)
    d = (0.5 * uu + dbt[..., None, None] * (p2u[..., :, None] * phi[..., None, :])
         + bt[..., None, None] * (pu[..., None, None] * EYE3 + phi[..., :, None] * u[..., None, :]
                                  - 2.0 * u[..., :, None] * phi[..., None, :]))
    dg_wa = -d @ jli + jli @ uu
    dg_wb = d @ jri
    hs = h * sig
    g_wa = _tmv(dg_wa, hs) - _tmv(jli, mu)
    g_wb = _tmv(dg_wb, hs) + _tmv(jri, mu)
    g_dx = _mv(a, _tmv(jli, sig))
    g_phi = _tmv(d, hs) + mu
    return ElementTerms(energy, g_wa, g_wb, g_dx, jli, phi, u, sig, d, g_phi)


def check_geometry(r: np.ndarray, limit: float = 2.5) -> None:
    """Raise :class:`GeometryError` if adjacent node frames differ by more than ``limit`` rad."""
    q = np.einsum("eji,ejk->eik", r[:-1], r[1:])
    c = 0.5 * (np.trace(q, axis1=1, axis2=2) - 1.0)
    if np.any(c < np.cos(limit)) or not np.all(np.isfinite(c)):
        raise GeometryError("relative rotation across an element too large")


def _chord_terms(disc: Discretization, r: np.ndarray, loads: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``P_e = A_e J_l(phi_e)``, stress-free chords, element compliances and load sums."""
    h = disc.h
    a = r[:-1]
    phi = logm(np.einsum("eji,ejk->eik", a, r[1:]))
    p = a @ jl(phi)
    chord0 = h * p[:, :, 2]
    s = h * np.einsum("eik,k,ejk->eij", p, 1.0 / disc.axial, p)
    cum = np.zeros((disc.n, 3))
    cum[1:] = np.cumsum(loads[1:disc.n], axis=0)
    return p, chord0, s, cum, phi


def _positions(disc: Discretization, p: np.ndarray, chord0: np.ndarray, s: np.ndarray,
               t: np.ndarray, p_a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    dx = chord0 + np.einsum("eij,ej->ei", s, t)
    x = np.empty((disc.n + 1, 3))
    x[0] = p_a
    x[1:] = p_a + np.cumsum(dx, axis=0)
    sig = np.einsum("eji,ej->ei", p, t)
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


def chord_terms(disc: Discretization, r: np.ndarray, loads: np.ndarray) -> tuple:
    """Frame-dependent chord data, shared by :func:`eliminate_from_chords`,
    :func:`positions_from_chords` and :func:`reduced_energy`."""
    return _chord_terms(disc, r, loads)


def eliminate_from_chords(disc: Discretization, ct: tuple, p_a: np.ndarray,
                          p_b: np.ndarray | None, loads: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`eliminate_positions` from precomputed :func:`chord_terms`."""
    p, chord0, s, cum = ct[:4]
    if p_b is None:
        t0 = loads[1:].sum(axis=0)
    else:
        rhs = (p_b - p_a) - chord0.sum(axis=0) + np.einsum("eij,ej->i", s, cum)
        t0 = np.linalg.solve(s.sum(axis=0), rhs)
    t = t0 - cum
    x, sig = _positions(disc, p, chord0, s, t, p_a)
    if p_b is not None:
        x[-1] = p_b
    return x, t, sig


def positions_for_force(disc: Discretization, r: np.ndarray, p_a: np.ndarray,
                        t0: np.ndarray, loads: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions for fixed frames and a given sectional force ``t_0`` of the first element
    (mixed formulation): force balance and the constitutive law hold exactly, the chords
    are summed from clamp A, and end B's position is whatever results (the closure gap is
    an equation of the Newton iteration, not re-solved). Returns ``(X, t, sig)``."""
    return positions_from_chords(disc, _chord_terms(disc, r, loads), p_a, t0)


def positions_from_chords(disc: Discretization, ct: tuple, p_a: np.ndarray, t0: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`positions_for_force` from precomputed :func:`chord_terms`."""
    p, chord0, s, cum = ct[:4]
    t = np.asarray(t0, dtype=float) - cum
    x, sig = _positions(disc, p, chord0, s, t, p_a)
    return x, t, sig


def reduced_energy(disc: Discretization, ct: tuple, x: np.ndarray, t: np.ndarray,
                   loads: np.ndarray) -> float:
    """Energy of a state whose positions follow from the forces ``t`` (constitutive law
    exact): ``sum 1/2 t.S t + 1/2 phi.K phi / h - sum f.x`` (no strain cancellation)."""
    s, phi = ct[2], ct[4]
    stretch = 0.5 * float(np.einsum("ei,eij,ej->", t, s, t))
    bend = 0.5 * float(np.sum(phi * phi * disc.bend)) / disc.h
    return stretch + bend - float(np.sum(loads * x))


def total_energy(disc: Discretization, r: np.ndarray, x: np.ndarray, loads: np.ndarray) -> float:
    """Elastic energy plus potential of the dead loads, J."""
    et = element_terms(r[:-1], r[1:], np.diff(x, axis=0), disc, energy_only=True)
    return float(et.energy.sum() - np.sum(loads * x))


def gradient(disc: Discretization, r: np.ndarray, x: np.ndarray, loads: np.ndarray,
             sig: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, ElementTerms]:
    """Full gradient: ``(g_x (N+1,3) world N, g_w (N+1,3) material N*m, element terms)``.

    ``sig``: stress resultants from :func:`eliminate_positions` (see :func:`element_terms`).
    """
    et = element_terms(r[:-1], r[1:], np.diff(x, axis=0), disc, sig=sig)
    g_x = -loads.copy()
    g_x[:-1] -= et.g_dx
    g_x[1:] += et.g_dx
    g_w = np.zeros_like(g_x)
    g_w[:-1] += et.g_wa
    g_w[1:] += et.g_wb
    return g_x, g_w, et


def _outer(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Batched ``p q^T``."""
    return p[..., :, None] * q[..., None, :]


def _dlog_parts(phi: np.ndarray, v: np.ndarray, bt: np.ndarray, dbt: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """``(S, O)`` with ``d(J_l^{-1}(+-phi) v)/dphi = S +- O`` for a fixed vector ``v``."""
    pv = np.sum(phi * v, axis=-1)
    th2 = np.sum(phi * phi, axis=-1)
    p2v = phi * pv[..., None] - th2[..., None] * v
    odd = (dbt[..., None, None] * _outer(p2v, phi)
           + bt[..., None, None] * (pv[..., None, None] * EYE3 + _outer(phi, v)
                                    - 2.0 * _outer(v, phi)))
    return 0.5 * hat(v), odd


def _delta(th: np.ndarray) -> np.ndarray:
    """``gamma'(th)/th`` with ``gamma = beta'(th)/th`` (second derivative of J_l^{-1})."""
    th2 = th * th
    small = th < 0.5
    ts = np.where(small, 1.0, th)
    half = 0.5 * ts
    cot = np.cos(half) / np.sin(half)
    closed = (32.0 - 6.0 * ts * cot - 6.0 * ts**2 / (1.0 - np.cos(ts))
              - ts**3 * cot / np.sin(half) ** 2) / (4.0 * ts**6)
    series = (1.0 / 3780.0 + th2 / 50400.0 + th2**2 / 997920.0
              + 691.0 * th2**3 / 16345929600.0)
    return np.where(small, series, closed)


def element_hessians_analytic(disc: Discretization, r: np.ndarray, et: ElementTerms
                              ) -> np.ndarray:
    """Exact element Hessians (N, 9, 9) in the element variables ``(w_a, w_b, dx)``.

    The element energy depends on the frames and the chord only through ``phi = log(A^T B)``
    and ``u = A^T dx / h``; the Hessian is ``J^T H_y J + T`` with ``H_y`` the (analytic)
    second derivatives in ``y = (phi, u)``, ``J`` the first derivatives of ``y`` w.r.t. the
    body increments and the chord, and ``T`` the derivative of ``J^T`` contracted with the
    gradient. The rotation block is symmetrised (removes the skew connection term of the
    body parametrisation), as the finite-difference version does. ``et`` must be the full
    (not energy-only) terms at ``r``.
    """
    h = disc.h
    cc = disc.axial
    a = r[:-1]
    phi, u, sig, d, jli = et.phi, et.u, et.sig, et.dmat, et.jli
    th2 = np.sum(phi * phi, axis=-1)
    th = np.sqrt(th2)
    bt, dbt = beta(th)
    dl = _delta(th)
    jri = transpose(jli)
    g_phi = et.g_phi
    g_u = h * _tmv(jli, sig)
    # H_y: second derivatives in (phi, u)
    su = np.sum(sig * u, axis=-1)
    sp_ = np.sum(sig * phi, axis=-1)
    pu = np.sum(phi * u, axis=-1)
    q = sp_ * pu - th2 * su
    wv = sig * pu[..., None] + u * sp_[..., None] - 2.0 * su[..., None] * phi
    f2 = (dl[..., None, None] * q[..., None, None] * _outer(phi, phi)
          + dbt[..., None, None] * (_outer(phi, wv) + _outer(wv, phi) + q[..., None, None] * EYE3)
          + bt[..., None, None] * (_outer(sig, u) + _outer(u, sig)
                                   - 2.0 * su[..., None, None] * EYE3))
    cd = cc[:, None] * d                               # C D
    cj = cc[:, None] * jli                             # C J_l^{-1}
    h_pp = h * (transpose(d) @ cd + f2) + np.diag(disc.bend) / h
    s_sig, o_sig = _dlog_parts(phi, sig, bt, dbt)
    h_up = h * (jri @ cd - (s_sig - o_sig))
    h_uu = h * (jri @ cj)
    # J: phi rows [-Jli, Jri, 0], u rows [hat(u), 0, A^T/h]
    uu = hat(u)
    at = transpose(a) / h
    # H_y J, block rows phi / u, block columns (w_a, w_b, dx)
    hpj_a = -h_pp @ jli + transpose(h_up) @ uu
    hpj_b = h_pp @ jri
    huj_a = -h_up @ jli + h_uu @ uu
    huj_b = h_up @ jri
    huj_x = h_uu @ at
    out = np.empty((disc.n, 9, 9))
    nj = -jri                                          # (-Jli)^T
    out[:, 0:3, 0:3] = nj @ hpj_a + transpose(uu) @ huj_a
    out[:, 0:3, 3:6] = nj @ hpj_b + transpose(uu) @ huj_b
    out[:, 3:6, 0:3] = jli @ hpj_a
    out[:, 3:6, 3:6] = jli @ hpj_b
    out[:, 6:9, 0:3] = a @ huj_a / h
    out[:, 6:9, 3:6] = a @ huj_b / h
    out[:, 6:9, 6:9] = a @ huj_x / h
    # T: derivative of J^T (at fixed gradient) along the body increments
    s_g, o_g = _dlog_parts(phi, g_phi, bt, dbt)
    dga = s_g - o_g                                    # d(-J_l^{-T} g_phi)/dphi
    dgb = s_g + o_g                                    # d(J_r^{-T} g_phi)/dphi
    gh = hat(g_u)
    out[:, 0:3, 0:3] += -dga @ jli + gh @ uu
    out[:, 0:3, 3:6] += dga @ jri
    out[:, 3:6, 0:3] += -dgb @ jli
    out[:, 3:6, 3:6] += dgb @ jri
    out[:, 6:9, 0:3] += -(a @ gh) / h
    out[:, 0:6, 6:9] = transpose(out[:, 6:9, 0:6])
    rot = out[:, :6, :6]
    out[:, :6, :6] = 0.5 * (rot + transpose(rot))
    return out


_PERT = None


def _perturbations(eps: float) -> np.ndarray:
    """(12, 3, 3): expm(+eps e_j) then expm(-eps e_j), j = 0..5 (node a: 0..2, node b: 3..5)."""
    global _PERT
    if _PERT is None or _PERT[0] != eps:
        base = np.concatenate([np.eye(3), np.eye(3)]) * eps
        _PERT = (eps, expm(np.concatenate([base, -base])))
    return _PERT[1]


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


_BAND_INDEX: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _band_index(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if n not in _BAND_INDEX:
        rr, cc = np.tril_indices(12)
        ndof = 6 * (n + 1)
        e = np.arange(n)[:, None]
        flat = (rr - cc)[None, :] * ndof + 6 * e + cc[None, :]
        _BAND_INDEX[n] = (_P[rr] * 9 + _P[cc], _S[rr] * _S[cc], flat.ravel())
    return _BAND_INDEX[n]


def assemble_band(disc: Discretization, h9: np.ndarray) -> np.ndarray:
    """Lower band storage (12, 6(N+1)) of the global Hessian (all dofs, none removed).

    Node order ``[x_i, w_i]``; ``dx = x_{e+1} - x_e`` gives the signs.
    """
    n = disc.n
    src, sgn, flat = _band_index(n)
    ndof = 6 * (n + 1)
    vals = (h9.reshape(n, 81)[:, src] * sgn).ravel()
    return np.bincount(flat, weights=vals, minlength=BAND * ndof).reshape(BAND, ndof)
