"""Grasp wrench space of the paper's 6DLS route and the gauge solvers over it.

Each jaw's set at 1 N is linearised as the polytope conv({0} ∪ Vⱼ) with vertices
Vⱼ = {Nⱼ + Lⱼzₖ}: the normal wrench Nⱼ plus points of the denormalised friction
ellipsoid {Lⱼz : |z| ≤ 1} (EC frame, torque about the EC origin). The GWS at 1 N is the
convex hull of the Minkowski sum ({0} ∪ V_A) ⊕ ({0} ∪ V_B); the required force is its
gauge at x = −w_ext:

- :class:`HullGWS`: Qhull in 6-D (in the span of the points when that is lower
  dimensional), gauge = max over facets of (nₖ·x)/(−dₖ) (the paper's facet scaling).
- :func:`lp_gauge`: the same gauge as an LP over the vertices (HiGHS), no hull.
- :class:`EllipsoidSOCP`: the gauge of the un-linearised ellipsoid model (clarabel):
  λⱼNⱼ + Lⱼyⱼ summed = x, |yⱼ| ≤ λⱼ ≤ f.

All are solved in scaled coordinates [F, T/ℓ] for conditioning.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import clarabel
import numpy as np

from solver.contact.conic import GaugeProgram, scaled, unit_direction

if TYPE_CHECKING:
    from scipy.spatial import ConvexHull


def sphere_points(dim: int, n: int, seed: int = 0) -> np.ndarray:
    """n deterministic, well spread unit vectors in R^dim.

    The ±axes first, then (n ≤ 400) a greedy farthest-point selection from random
    candidates, or (n > 400) random directions.
    """
    if dim == 0:
        return np.zeros((0, 0))
    axes = np.concatenate([np.eye(dim), -np.eye(dim)])
    if n <= len(axes):
        return axes[:n]
    rng = np.random.default_rng(seed)
    if n > 400:                      # many points: random directions are spread enough
        rest = rng.standard_normal((n - len(axes), dim))
        return np.concatenate([axes, rest / np.linalg.norm(rest, axis=1, keepdims=True)])
    cand = rng.standard_normal((20 * (n - len(axes)), dim))
    cand /= np.linalg.norm(cand, axis=1, keepdims=True)
    pts = list(axes)
    # greedy farthest-point selection for an even spread
    chosen = np.array(pts)
    dmin = np.min(cand @ chosen.T * -1.0 + 1.0, axis=1)
    for _ in range(n - len(axes)):
        k = int(np.argmax(dmin))
        pts.append(cand[k])
        dmin = np.minimum(dmin, 1.0 - cand @ cand[k])
    return np.asarray(pts)


def jaw_vertices(normal: np.ndarray, shape: np.ndarray, n_vertices: int,
                 seed: int = 0) -> np.ndarray:
    """Vertices (n, 6) of the linearised 6DLS of one jaw at 1 N (EC wrench coordinates)."""
    k = shape.shape[1]
    if k == 0:
        return normal[None, :].copy()
    z = sphere_points(k, n_vertices, seed)
    return normal[None, :] + z @ shape.T


@dataclass
class HullGWS:
    """Convex hull of the Minkowski sum of both jaws' vertex sets (scaled coordinates)."""

    basis: np.ndarray          # (6, d) orthonormal basis of the span of the points
    hull: ConvexHull
    points: np.ndarray         # (k, 6) hull vertices, scaled coordinates
    length: float
    build_time_s: float
    options: str

    @classmethod
    def build(cls, va: np.ndarray, vb: np.ndarray, length: float) -> HullGWS:
        """Hull of ({0} ∪ va) ⊕ ({0} ∪ vb); va, vb (n, 6) physical EC coordinates."""
        from scipy.spatial import ConvexHull, QhullError  # only the "hull" method needs Qhull

        t0 = time.perf_counter()
        sa = np.concatenate([np.zeros((1, 6)), scaled(va, length)])
        sb = np.concatenate([np.zeros((1, 6)), scaled(vb, length)])
        pts = (sa[:, None, :] + sb[None, :, :]).reshape(-1, 6)
        _, sv, vt = np.linalg.svd(pts, full_matrices=False)
        d = int(np.sum(sv > 1e-9 * sv[0]))
        basis = vt[:d].T
        red = pts @ basis
        options = "Qt"
        try:
            hull = ConvexHull(red, qhull_options="Qt Qx")
        except QhullError:
            options = "QJ"
            hull = ConvexHull(red, qhull_options="QJ")
        verts = pts[hull.vertices]
        return cls(basis, hull, verts, length, time.perf_counter() - t0, options)

    @property
    def n_facets(self) -> int:
        return int(len(self.hull.equations))

    def gauge(self, x: np.ndarray) -> float:
        """Smallest scale s with x (physical) in s·GWS; inf if none."""
        xs = scaled(x, self.length)
        nx = np.linalg.norm(xs)
        if nx == 0:
            return 0.0
        xr = self.basis.T @ xs
        if np.linalg.norm(xs - self.basis @ xr) > 1e-9 * nx:
            return np.inf
        eq = self.hull.equations
        normal, off = eq[:, :-1], eq[:, -1]
        proj = normal @ xr
        tiny = 1e-12 * np.abs(off).max()
        through_origin = off > -tiny
        if np.any(proj[through_origin] > 1e-10 * nx):
            return np.inf
        ok = ~through_origin
        return float(max(np.max(proj[ok] / -off[ok]), 0.0))


def lp_gauge(va: np.ndarray, vb: np.ndarray, x: np.ndarray, length: float) -> tuple[float, str]:
    """Gauge of x in conv({0}∪va) ⊕ conv({0}∪vb) as an LP (HiGHS). Returns (f, status)."""
    from scipy.optimize import linprog  # scipy.optimize costs ~0.2 s to import; rarely used

    xs = scaled(x, length)
    nx = float(np.linalg.norm(xs))
    if nx == 0:
        return 0.0, "zero wrench"
    a = scaled(va, length)
    b = scaled(vb, length)
    na, nb = len(a), len(b)
    c = np.zeros(1 + na + nb)
    c[0] = 1.0
    a_eq = np.concatenate([np.zeros((6, 1)), a.T, b.T], axis=1)
    a_ub = np.zeros((2, 1 + na + nb))
    a_ub[:, 0] = -1.0
    a_ub[0, 1:1 + na] = 1.0
    a_ub[1, 1 + na:] = 1.0
    res = linprog(c, A_ub=a_ub, b_ub=np.zeros(2), A_eq=a_eq, b_eq=xs / nx, bounds=(0, None),
                  method="highs")
    if res.status == 0:
        return float(res.fun) * nx, "optimal"
    if res.status == 2:
        return np.inf, "infeasible"
    return np.nan, res.message


class EllipsoidSOCP:
    """Gauge of the (un-linearised) 6DLS ellipsoid model, clarabel, built once."""

    def __init__(self, normals: tuple[np.ndarray, np.ndarray],
                 shapes: tuple[np.ndarray, np.ndarray], length: float, tol: float = 1e-9):
        self.length = length
        ka, kb = shapes[0].shape[1], shapes[1].shape[1]
        nvar = 3 + ka + kb
        eq = np.zeros((6, nvar))
        eq[:, 1] = scaled(normals[0], length)
        eq[:, 2] = scaled(normals[1], length)
        eq[:, 3:3 + ka] = scaled(shapes[0].T, length).T
        eq[:, 3 + ka:] = scaled(shapes[1].T, length).T
        nn = np.zeros((4, nvar))
        nn[0, 1] = nn[1, 2] = -1.0
        nn[2, [0, 1]] = [-1.0, 1.0]
        nn[3, [0, 2]] = [-1.0, 1.0]
        rows = [eq, nn]
        cones = [clarabel.ZeroConeT(6), clarabel.NonnegativeConeT(4)]
        for col, k, off in ((1, ka, 3), (2, kb, 3 + ka)):
            if k == 0:
                continue
            blk = np.zeros((k + 1, nvar))
            blk[0, col] = -1.0
            blk[1:, off:off + k] = -np.eye(k)
            rows.append(blk)
            cones.append(clarabel.SecondOrderConeT(k + 1))
        self.program = GaugeProgram(np.concatenate(rows), cones, tol)
        self.last_dual: np.ndarray | None = None

    def solve(self, x: np.ndarray) -> tuple[float, str]:
        """Gauge of x (physical EC wrench) in the ellipsoid GWS; ``last_dual`` keeps the
        optimal dual direction (scaled coordinates [u_F, ℓu_T]) for warm starts."""
        xh, nx = unit_direction(x, self.length)
        if nx == 0:
            return 0.0, "zero wrench"
        sol = self.program.solve(xh)
        status = str(sol.status)
        self.last_dual = None
        if "Infeasible" in status:
            return np.inf, status
        if "Solved" in status:
            self.last_dual = -np.asarray(sol.z)[:6]
            return float(sol.x[0]) * nx, status
        return np.nan, status


class VertexLP:
    """The vertex LP of :func:`lp_gauge` built once for clarabel (only b changes per call).

    Same problem and answer as the HiGHS LP and the hull, without linprog's per-call
    set-up cost: variables [f, α, β] ≥ 0, Σα ≤ f, Σβ ≤ f, α·V_A + β·V_B = x.
    """

    def __init__(self, va: np.ndarray, vb: np.ndarray, length: float, tol: float = 1e-10):
        self.length = length
        a, b = scaled(va, length), scaled(vb, length)
        na, nb = len(a), len(b)
        nvar = 1 + na + nb
        eq = np.concatenate([np.zeros((6, 1)), a.T, b.T], axis=1)
        ub = np.zeros((2, nvar))
        ub[:, 0] = -1.0
        ub[0, 1:1 + na] = 1.0
        ub[1, 1 + na:] = 1.0
        nn = np.concatenate([np.zeros((nvar - 1, 1)), -np.eye(nvar - 1)], axis=1)
        cones = [clarabel.ZeroConeT(6), clarabel.NonnegativeConeT(2 + nvar - 1)]
        self.program = GaugeProgram(np.concatenate([eq, ub, nn]), cones, tol)

    def solve(self, x: np.ndarray) -> tuple[float, str]:
        xh, nx = unit_direction(x, self.length)
        if nx == 0:
            return 0.0, "zero wrench"
        sol = self.program.solve(xh)
        status = str(sol.status)
        if "Infeasible" in status:
            return np.inf, status
        if "Solved" in status:
            return float(sol.x[0]) * nx, status
        return np.nan, status


class SimplexVertexLP:
    """The vertex LP of :class:`VertexLP` solved by a compiled revised simplex
    (:mod:`solver.contact._lp_kernel`): 8 rows whatever the number of vertices, so even
    the paper's 728 vertices per jaw cost a fraction of a millisecond; along a sequence
    of wrenches each solve starts from the previous optimal basis when it is still
    feasible. Same optimum as the hull and the clarabel LP (to ~1e-12)."""

    def __init__(self, va: np.ndarray, vb: np.ndarray, length: float, max_iter: int = 5000):
        self.length = length
        a, b = scaled(va, length), scaled(vb, length)
        na, nb = len(a), len(b)
        cols = np.zeros((8, 1 + na + nb + 2))
        cols[6:, 0] = -1.0
        cols[:6, 1:1 + na] = a.T
        cols[6, 1:1 + na] = 1.0
        cols[:6, 1 + na:1 + na + nb] = b.T
        cols[7, 1 + na:1 + na + nb] = 1.0
        cols[6, -2] = cols[7, -1] = 1.0
        self.cols = np.ascontiguousarray(cols)
        self.cost = np.zeros(cols.shape[1])
        self.cost[0] = 1.0
        self.max_iter = max_iter
        self.pivots = 0                      # simplex pivots of the last call

    def solve(self, x: np.ndarray) -> tuple[float, str]:
        """Gauge of x (physical EC wrench); ``(nan, "failed")`` if the simplex failed."""
        return self.solve_batch(np.asarray(x, float)[None])[0]

    def solve_batch(self, xs: np.ndarray) -> list[tuple[float, str]]:
        """:meth:`solve` per row of xs (k, 6), each from the previous row's basis."""
        from solver.contact import _lp_kernel as kernel

        out = []
        basis = np.zeros(8, np.int64)
        have = False
        self.pivots = 0
        for x in np.atleast_2d(np.asarray(xs, float)):
            xs_ = scaled(x, self.length)
            nx = float(np.linalg.norm(xs_))
            if nx == 0:
                out.append((0.0, "zero wrench"))
                continue
            status, f, piv = kernel.gauge_lp(self.cols, self.cost, xs_ / nx, basis, have,
                                             basis, self.max_iter)
            self.pivots += int(piv)
            have = status == kernel.OPTIMAL
            out.append((f * nx, "optimal") if status == kernel.OPTIMAL else
                       (np.inf, "infeasible") if status == kernel.INFEASIBLE else
                       (np.nan, "failed"))
        return out
