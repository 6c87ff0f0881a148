"""Surface pair model: two jaws on the plug, their contact models and the required force.

Grasp axis g (EC frame, unit): the direction in which jaw A pushes the plug; jaw B pushes
along −g. Default: g = normalise(m_A − m_B), with mⱼ the area-weighted mean inward
normal (−n) of jaw j's patch; a given axis is used as a line and oriented so that jaw A
pushes along +g. Each jaw's pressure is normalised so that its resultant along its
direction (±g) is 1 N; the jaw force f scales it, and each jaw's scale λⱼ ∈ [0, f].

Methods of :meth:`SurfacePairModel.required_force`:

- ``"exact"`` (default): element-level Coulomb discs (:mod:`solver.contact.exact`),
  fast dual solver with its own optimality check, falling back to the clarabel SOCP.
- ``"exact-conic"``: the clarabel SOCP of the exact model only.
- ``"hull"``: the paper's route: 6DLS ellipsoids → vertices → 6-D hull → facet scaling.
- ``"lp"``: the same vertex model as an LP (agrees with ``"hull"``): a compiled simplex
  with 8 rows (:class:`SimplexVertexLP`), the clarabel LP if it ever fails;
  ``"lp-clarabel"`` / ``"lp-highs"``: the same LP through clarabel / scipy's HiGHS.
  The paper's linearisation, 728 vertices per jaw, is the default (``n_vertices``).
- ``"socp"``: the 6DLS ellipsoids without linearisation (clarabel).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from solver.contact.exact import (
    ConicExactSolver,
    DualExactSolver,
    ExactSolution,
    characteristic_length,
)
from solver.contact.gws import (
    EllipsoidSOCP,
    HullGWS,
    SimplexVertexLP,
    VertexLP,
    jaw_vertices,
    lp_gauge,
    sphere_points,
)
from solver.contact.jaw import JawSurface
from solver.contact.limit_surface import LimitSurface6D, fit_limit_surface
from solver.contact.patches import Patch
from solver.errors import InputError

METHODS = ("exact", "exact-conic", "lp", "lp-clarabel", "lp-highs", "socp", "hull")
#: lazily built parts of a model that keep nothing from one solve to the next (each solve
#: starts from its own inputs; what they cache is a pure function of the jaws): copies made
#: by :meth:`SurfacePairModel.fresh` share them instead of building them again — the
#: compiled exact solver with its basis gauges, the 6DLS vertices and their simplex LP
STATELESS_PARTS = ("dual", "vertices", "lp")
PAPER_VERTICES = 728       # vertices per linearised 6DLS ellipsoid in the methodology paper
DISPLAY_HULL_VERTICES = 40  # a 6-D hull the plots can afford (~1 s, ~60 000 facets)


@dataclass
class ForceResult:
    """Required grasp force for one wrench.

    force: N per jaw along the grasp axis (``inf``: cannot hold). reason: "" when fine,
    otherwise why (cannot hold, solver trouble). jaw_forces: normal scales λ_A, λ_B (N)
    of the exact model at the optimum (NaN for other methods / when unknown).
    jaw_wrenches: (2, 6) each jaw's contact wrench ON THE PLUG at that equilibrium (rows
    jaw A, jaw B; EC frame, [F (N), T (N·m) about the EC origin]); they sum to minus the
    external wrench. None for the 6DLS methods and when the grasp cannot hold.
    """

    force: float
    method: str
    reason: str = ""
    status: str = ""
    time_s: float = 0.0
    jaw_forces: tuple[float, float] = (math.nan, math.nan)
    solver: str = ""
    jaw_wrenches: np.ndarray | None = None

    @property
    def can_hold(self) -> bool:
        return math.isfinite(self.force)

    def to_dict(self) -> dict:
        return {"force_N": self.force if math.isfinite(self.force) else None,
                "can_hold": self.can_hold, "method": self.method, "reason": self.reason,
                "status": self.status, "time_s": self.time_s,
                "jaw_forces_N": [None if not math.isfinite(v) else v for v in self.jaw_forces],
                "solver": self.solver}


DEFAULT_TARGET_ELEMENTS = 300


def auto_refined(patch: Patch, target_elements: int = DEFAULT_TARGET_ELEMENTS) -> Patch:
    """The patch refined to about ``target_elements`` triangles (unchanged if it has more)."""
    if patch.n_elements >= target_elements:
        return patch
    return patch.refined(math.sqrt(2.0 * patch.area / target_elements))


def default_grasp_axis(patch_a: Patch, patch_b: Patch) -> np.ndarray:
    """Unit grasp axis from the patches' mean inward normals; checks the jaws face."""
    ma, mb = patch_a.mean_inward_normal(), patch_b.mean_inward_normal()
    cos = float(ma @ mb)
    if cos > -0.5:
        ang = math.degrees(math.acos(max(-1.0, min(1.0, cos))))
        raise InputError(f"the jaws do not face each other: their mean pressing directions "
                         f"are {ang:.0f}° apart (need > 120°); check the patches and their "
                         "normals (outward from the plug)", field=patch_b.field)
    g = ma - mb
    return g / np.linalg.norm(g)


def _check_facing(patch_a: Patch, patch_b: Patch, g: np.ndarray) -> None:
    ca = patch_a.areas @ patch_a.centroids / patch_a.area
    cb = patch_b.areas @ patch_b.centroids / patch_b.area
    gap = float((cb - ca) @ g)
    if gap <= 0:
        raise InputError("the jaws do not face each other: jaw A would push away from jaw B "
                         "along the grasp axis (patches swapped or normals inverted)",
                         field=patch_b.field)


def build_jaws(patch_a: Patch, patch_b: Patch, mu: float, pressure: str,
               grasp_axis: np.ndarray | None = None, mu_b: float | None = None
               ) -> tuple[np.ndarray, JawSurface, JawSurface]:
    """Grasp axis (unit, EC frame, jaw A pushes along +g) and both jaws' element models.

    mu: Coulomb coefficient of jaw A (and of jaw B unless ``mu_b`` is given).
    Raises InputError when the jaws do not face each other along the axis.
    """
    if grasp_axis is None:
        g = default_grasp_axis(patch_a, patch_b)
    else:
        g = np.asarray(grasp_axis, float).ravel()
        if g.shape != (3,) or not np.all(np.isfinite(g)) or np.linalg.norm(g) == 0:
            raise InputError("grasp_axis must be a non-zero 3-vector", field="grasp_axis")
        g = g / np.linalg.norm(g)
        if float(patch_a.mean_inward_normal() @ g) < 0:
            g = -g
    _check_facing(patch_a, patch_b, g)
    ja = JawSurface.build(patch_a, g, mu, pressure, "A")
    jb = JawSurface.build(patch_b, -g, mu if mu_b is None else mu_b, pressure, "B")
    return g, ja, jb


@dataclass
class SurfacePairModel:
    """Contact model of one surface pair (EC frame, SI units). Build with :meth:`build`."""

    name: str
    jaws: tuple[JawSurface, JawSurface]
    grasp_axis: np.ndarray
    mu: float
    pressure: str
    limit_surfaces: tuple[LimitSurface6D, LimitSurface6D]
    n_twists: int
    n_vertices: int
    length: float
    build_times: dict = field(default_factory=dict)
    mu_b: float | None = None     # jaw B's Coulomb coefficient when it differs from jaw A's
    fallbacks: int = 0            # exact solves the fast dual left to the conic solver
    _cache: dict = field(default_factory=dict, repr=False)
    #: the built STATELESS_PARTS, one dict shared with every copy made by fresh()
    _shared: dict = field(default_factory=dict, repr=False)
    _last_dual: np.ndarray | None = field(default=None, repr=False)

    @classmethod
    def build(cls, patch_a: Patch, patch_b: Patch, mu: float, pressure: str = "uniform",
              grasp_axis: np.ndarray | None = None, n_twists: int = 600,
              n_vertices: int = PAPER_VERTICES, name: str = "SP1",
              max_edge: float | str | None = "auto",
              target_elements: int = DEFAULT_TARGET_ELEMENTS,
              seed: int = 0, mu_b: float | None = None) -> SurfacePairModel:
        """Build both jaws' exact element models and 6DLS fits.

        mu: Coulomb coefficient (≥ 0) of both jaws, or of jaw A when ``mu_b`` (jaw B's)
        is given. pressure: "uniform" or "hertz". grasp_axis: EC
        frame, optional. n_twists: sampled twists per jaw for the 6DLS fit. n_vertices:
        vertices per jaw for the linearised 6DLS (hull/LP). max_edge: element size (m)
        both patches are refined to; ``"auto"`` (default) refines a patch with fewer than
        ``target_elements`` triangles to edges ≤ sqrt(2·area/target_elements) (midpoint
        subdivision, geometry unchanged); ``None`` uses the patches as given.
        """
        for value in (mu,) if mu_b is None else (mu, mu_b):
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise InputError(f"friction coefficient must be a number ≥ 0, got {value!r}",
                                 field="friction")
        if max_edge == "auto":
            patch_a, patch_b = (auto_refined(p, target_elements) for p in (patch_a, patch_b))
        elif max_edge is not None:
            patch_a, patch_b = patch_a.refined(float(max_edge)), patch_b.refined(float(max_edge))
        t0 = time.perf_counter()
        g, ja, jb = build_jaws(patch_a, patch_b, mu, pressure, grasp_axis, mu_b)
        t1 = time.perf_counter()
        la = fit_limit_surface(ja, n_twists, seed)[0]
        lb = fit_limit_surface(jb, n_twists, seed + 1)[0]
        t2 = time.perf_counter()
        model = cls(name, (ja, jb), g, float(mu), pressure, (la, lb), n_twists, n_vertices,
                    characteristic_length((ja, jb)),
                    mu_b=None if mu_b is None or mu_b == mu else float(mu_b))
        model.build_times = {"elements_s": t1 - t0, "limit_surfaces_s": t2 - t1}
        return model

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict:
        """Element arrays, fits and settings only; solvers (clarabel, Qhull, compiled
        kernels) are rebuilt lazily after unpickling (they are not picklable)."""
        state = dict(self.__dict__)
        state["_cache"] = {}
        state["_shared"] = {}
        state["_last_dual"] = None
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.__dict__.setdefault("_shared", {})

    def fresh(self) -> SurfacePairModel:
        """A copy without the state solves leave behind (the last dual optimum, the conic
        and hull solvers), sharing the :data:`STATELESS_PARTS` already built: its numbers
        do not depend on what was solved before, whoever solved it (a re-run, a cached
        model, another process give the same bytes)."""
        clone = object.__new__(type(self))
        clone.__dict__.update(self.__getstate__())
        clone._shared = self._shared
        clone.build_times = dict(self.build_times)
        return clone

    # ------------------------------------------------------------------ lazy parts
    def _get(self, key: str):
        store = self._shared if key in STATELESS_PARTS else self._cache
        if key not in store:
            t0 = time.perf_counter()
            if key == "dual":
                obj = DualExactSolver(self.jaws, self.length)
            elif key == "conic":
                obj = ConicExactSolver(self.jaws, self.length)
            elif key == "vertices":
                obj = tuple(jaw_vertices(j.normal_wrench(), ls.shape, self.n_vertices, k)
                            for k, (j, ls) in enumerate(zip(self.jaws, self.limit_surfaces,
                                                             strict=True)))
            elif key == "hull":
                va, vb = self._get("vertices")
                obj = HullGWS.build(va, vb, self.length)
            elif key == "lp":
                obj = SimplexVertexLP(*self._get("vertices"), self.length)
            elif key == "lp-clarabel":
                obj = VertexLP(*self._get("vertices"), self.length)
            elif key == "display-hull":
                va, vb = (jaw_vertices(j.normal_wrench(), ls.shape,
                                       min(self.n_vertices, DISPLAY_HULL_VERTICES), k)
                          for k, (j, ls) in enumerate(zip(self.jaws, self.limit_surfaces,
                                                           strict=True)))
                obj = HullGWS.build(va, vb, self.length)
            elif key == "socp":
                obj = EllipsoidSOCP(tuple(j.normal_wrench() for j in self.jaws),
                                    tuple(ls.shape for ls in self.limit_surfaces), self.length)
            else:
                raise KeyError(key)
            store[key] = obj
            self.build_times[f"{key}_s"] = time.perf_counter() - t0
        return store[key]

    def vertices(self) -> tuple[np.ndarray, np.ndarray]:
        """Vertices (n, 6) of each jaw's linearised 6DLS at 1 N (EC frame, N and N·m)."""
        return self._get("vertices")

    def hull(self) -> HullGWS:
        return self._get("hull")

    def gws_points(self, method: str = "hull", n_directions: int = 2000) -> np.ndarray:
        """Points (k, 6) of the GWS at 1 N jaw force (EC frame; N, N·m).

        ``"hull"``: the vertices of the 6DLS hull, built (for display) from at most 40
        vertices per jaw (a 6-D hull over the paper's 2 × 728 is out of reach; the "lp"
        answer uses all ``n_vertices``). ``"exact"``: boundary points of the exact GWS,
        the support points in ``n_directions`` spread directions.
        """
        if method == "hull":
            h = self.hull() if self.n_vertices <= DISPLAY_HULL_VERTICES \
                else self._get("display-hull")
            pts = h.points.copy()
            pts[:, 3:] *= self.length
            return pts
        if method == "exact":
            u = sphere_points(6, n_directions, seed=7)
            u[:, 3:] /= self.length
            return self.exact_support_points(u)
        raise ValueError(f"unknown method {method!r}; use 'hull' or 'exact'")

    def exact_support_points(self, u: np.ndarray, chunk: int = 1_000_000) -> np.ndarray:
        """Support points (k, 6) of the exact GWS at 1 N in directions u (k, 6).

        u pairs with [F, T] (N, N·m). Per jaw the maximiser of u·w over its set: every
        element's friction along the tangential part of u_F − rᵢ × u_T at its limit, and the
        jaw's scale 1 where its support value is positive, else 0. Chunked over
        directions × elements.
        """
        u = np.atleast_2d(np.asarray(u, float))
        out = np.zeros((len(u), 6))
        for j in self.jaws:
            jac = j.point_velocity_map()                       # u_F − rᵢ × u_T = J u
            step = max(1, chunk // max(j.m, 1))
            for s in range(0, len(u), step):
                us = u[s:s + step]
                vel = (us @ jac).reshape(len(us), j.m, 3)
                vt = vel - (vel * j.n[None]).sum(axis=2)[..., None] * j.n[None]
                nrm = np.sqrt((vt * vt).sum(axis=2))
                t = vt / np.where(nrm > 0, nrm, 1.0)[..., None]
                f = (j.c[None, :, None] * (-j.n[None] + j.mu * t)).reshape(len(us), -1)
                w = f @ jac.T
                h = np.einsum("ki,ki->k", w, us)
                out[s:s + step] += np.where((h > 0)[:, None], w, 0.0)
        return out

    # ------------------------------------------------------------------ forces
    def required_force(self, wrench_ec: np.ndarray, method: str = "exact") -> ForceResult:
        """Required grasp force (N per jaw) for the EXTERNAL wrench on the plug.

        wrench_ec: [Fx, Fy, Fz, Tx, Ty, Tz] on the plug (cable + mating), EC frame, torque
        about the EC origin (N, N·m).
        """
        w = np.asarray(wrench_ec, float).ravel()
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise ValueError(f"wrench must be 6 finite numbers, got {wrench_ec!r}")
        if method not in METHODS:
            raise ValueError(f"unknown method {method!r}; use one of {METHODS}")
        t0 = time.perf_counter()
        x = -w
        if not np.any(x):
            return ForceResult(0.0, method, "", "zero wrench", time.perf_counter() - t0,
                               (0.0, 0.0), "none")
        if method in ("exact", "exact-conic"):
            return self._exact(x, method, t0)
        if method == "hull":
            f = self.hull().gauge(x)
            status, solver = "ok", "qhull"
        elif method == "lp":
            f, status = self._get("lp").solve(x)
            solver = "simplex"
            if math.isnan(f):
                f, status = self._get("lp-clarabel").solve(x)
                solver = "clarabel"
        elif method == "lp-clarabel":
            f, status = self._get("lp-clarabel").solve(x)
            solver = "clarabel"
        elif method == "lp-highs":
            va, vb = self.vertices()
            f, status = lp_gauge(va, vb, x, self.length)
            solver = "highs"
        else:
            f, status = self._get("socp").solve(x)
            solver = "clarabel"
        reason = ""
        if math.isinf(f):
            reason = self._cannot_hold_reason(None) + " (6DLS model)"
        elif math.isnan(f):
            reason = f"solver failed: {status}"
        return ForceResult(f, method, reason, status, time.perf_counter() - t0, solver=solver)

    @property
    def friction(self) -> bool:
        """True when at least one jaw has friction (μ > 0)."""
        return any(j.mu > 0 for j in self.jaws)

    def _exact(self, x: np.ndarray, method: str, t0: float,
               start: np.ndarray | None = None) -> ForceResult:
        if method == "exact" and self.friction:
            sol = self._get("dual").solve(x, start)
            return self._exact_result(x, sol, t0)
        return self._conic_result(x, method, t0)

    def _exact_result(self, x: np.ndarray, sol: ExactSolution, t0: float) -> ForceResult:
        """ForceResult of a fast dual solution; the conic solver decides when the dual did
        not certify its answer (counted in ``fallbacks``)."""
        self._last_dual = np.concatenate([sol.dual, sol.jaw_forces / sol.force]) \
            if sol.certified else None
        if sol.certified:
            return ForceResult(sol.force, "exact", "", "optimal (dual, certified)",
                               time.perf_counter() - t0,
                               tuple(float(v) for v in sol.jaw_forces), "dual",
                               sol.jaw_wrenches)
        self.fallbacks += 1
        return self._conic_result(x, "exact", t0)

    def _conic_result(self, x: np.ndarray, method: str, t0: float) -> ForceResult:
        sol = self._get("conic").solve(x)
        dt = time.perf_counter() - t0
        if math.isinf(sol.force):
            return ForceResult(np.inf, method, self._cannot_hold_reason(sol.certificate),
                               sol.status, dt, (math.nan, math.nan), "clarabel")
        reason = "" if math.isfinite(sol.force) else f"solver failed: {sol.status}"
        return ForceResult(sol.force, method, reason, sol.status, dt,
                           tuple(float(v) for v in sol.jaw_forces), "clarabel",
                           sol.jaw_wrenches if math.isfinite(sol.force) else None)

    def jaw_wrenches(self, wrench_ec: np.ndarray) -> np.ndarray:
        """Each jaw's contact wrench (2, 6) on the plug at the required-force equilibrium
        of the exact model for the EXTERNAL wrench ``wrench_ec`` (EC frame, N and N·m
        about the EC origin; rows jaw A, jaw B; they sum to −wrench_ec).

        NaN when the grasp cannot hold. Equilibrium to rounding level (dual: its
        active-set Newton point; conic fallback: clarabel's primal).
        """
        res = self.required_force(wrench_ec, "exact")
        if res.jaw_wrenches is None:
            return np.full((2, 6), np.nan)
        return np.array(res.jaw_wrenches, float)

    def _cannot_hold_reason(self, direction: np.ndarray | None) -> str:
        head = "cannot hold: no grasp force suffices"
        if not self.friction:
            head += (" - without friction (μ = 0) the jaws only press along their normals, "
                     "and the load has a component the pressure cannot balance")
        if direction is not None:
            f = ", ".join(f"{v:+.2f}" for v in direction[:3])
            t = ", ".join(f"{v:+.2f}" for v in direction[3:])
            head += (f"; the load has a component along the wrench direction [{f} | {t}] "
                     f"(EC frame, force | moment/ℓ, ℓ = {self.length * 1e3:.3g} mm) that no "
                     "contact wrench of the jaws can balance")
        return head

    def required_forces(self, wrenches: np.ndarray, method: str = "exact") -> np.ndarray:
        """Required forces (k,) for external wrenches (k, 6); inf where it cannot hold.

        With ``"exact"`` each solve is warm-started from the previous wrench's optimum
        (waypoints along a trajectory change gradually).
        """
        return np.array([r.force for r in self.required_force_results(wrenches, method)])

    def required_force_results(self, wrenches: np.ndarray,
                               method: str = "exact") -> list[ForceResult]:
        """:class:`ForceResult` per wrench (k, 6), warm-started like :meth:`required_forces`."""
        w = np.atleast_2d(np.asarray(wrenches, float))
        self._last_dual = None
        if method == "lp":
            return self._lp_results(w)
        if method != "exact" or not self.friction:
            return [self.required_force(wi, method) for wi in w]
        rows = np.flatnonzero(np.any(w != 0, axis=1) & np.all(np.isfinite(w), axis=1))
        batch = set(rows.tolist())
        out = [None if k in batch else self.required_force(wi, method)
               for k, wi in enumerate(w)]
        t0 = time.perf_counter()
        sols = self._get("dual").solve_batch(-w[rows]) if len(rows) else []
        per_row = (time.perf_counter() - t0) / max(len(rows), 1)
        for k, sol in zip(rows, sols, strict=True):
            out[k] = self._exact_result(-w[k], sol, time.perf_counter() - per_row)
        return out

    def _lp_results(self, w: np.ndarray) -> list[ForceResult]:
        """The vertex LP for every row of w (k, 6) in one simplex sequence (each solve from
        the previous row's basis); a failed row is re-solved by :meth:`required_force`."""
        ok = np.all(np.isfinite(w), axis=1) & np.any(w != 0, axis=1)
        t0 = time.perf_counter()
        sols = self._get("lp").solve_batch(-w[ok]) if ok.any() else []
        dt = (time.perf_counter() - t0) / max(int(ok.sum()), 1)
        it = iter(sols)
        out = []
        for k, wi in enumerate(w):
            f, status = next(it) if ok[k] else (np.nan, "")
            if not ok[k] or math.isnan(f):
                out.append(self.required_force(wi, "lp"))
                continue
            reason = self._cannot_hold_reason(None) + " (6DLS model)" if math.isinf(f) else ""
            out.append(ForceResult(f, "lp", reason, status, dt, solver="simplex"))
        return out

    # ------------------------------------------------------------------ report
    def summary(self) -> dict:
        """JSON-serialisable description of the model."""
        jaws = []
        for j, ls in zip(self.jaws, self.limit_surfaces, strict=True):
            jaws.append({"name": j.name, "elements": j.m, "area_m2": float(j.area.sum()),
                         "push_direction": j.axis.tolist(),
                         "pressure_sum_N": j.total_normal,
                         "normal_wrench_at_1N": j.normal_wrench().tolist(),
                         "centroid_m": j.centroid.tolist(),
                         "limit_surface": ls.to_dict()})
        out = {"name": self.name, "mu": self.mu, "pressure": self.pressure,
               **({} if self.mu_b is None else {"mu_b": self.mu_b}),
               "grasp_axis": self.grasp_axis.tolist(), "n_twists": self.n_twists,
               "n_vertices": self.n_vertices, "characteristic_length_m": self.length,
               "jaws": jaws, "build_times_s": dict(self.build_times),
               "wrench_convention": "on the plug, EC frame, torque about the EC origin",
               "default_method": "exact"}
        if "hull" in self._cache:
            h = self._cache["hull"]
            out["hull"] = {"vertices": int(len(h.points)), "facets": h.n_facets,
                           "dimension": int(h.basis.shape[1]), "qhull_options": h.options}
        return out
