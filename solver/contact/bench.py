"""Benchmark of the contact model (``python -m solver bench contact``).

One run measures, on analytic jaw geometries (cylindrical jaws R = 10 mm, 2 × 60° wrap,
20 mm long; flat 20 × 10 mm jaws; Ø10 mm discs), μ = 0.5, uniform pressure:

- build times per surface for 300, 2 000 and 10 000 elements: element model, 6DLS fit,
  fast exact solver set-up, conic (clarabel) set-up;
- time per required-force evaluation for every method;
- 6-D hull build time and size;
- deviation of every method from the exact answer, and of the exact answer from the
  analytic values, on every test case.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from solver.contact import shapes
from solver.contact.pair import SurfacePairModel

MU = 0.5
ALPHA = math.pi / 6
CYL_ANALYTIC = 75 * math.sin(ALPHA) / (2 * MU * ALPHA)


def _cylinder_grid(elements_per_surface: int) -> tuple[int, int]:
    """(n_theta, n_len) with 2·n_theta·n_len ≈ elements (aspect: square elements)."""
    # element size: arc 2αR / n_theta ≈ L / n_len  → n_theta ≈ 0.52 n_len
    n_len = max(2, int(round(math.sqrt(elements_per_surface / (2 * 0.5236)))))
    n_theta = max(2, int(round(elements_per_surface / (2 * n_len))))
    return n_theta, n_len


def _wrenches(k: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    w = rng.standard_normal((k, 6))
    w[:, :3] *= 40.0
    w[:, 3:] *= 0.3
    w[0] = [0, 0, -75, 0, 0, 0]
    return w


def _time_evals(model: SurfacePairModel, wrenches: np.ndarray, method: str) -> tuple[float,
                                                                                   np.ndarray]:
    """Mean wall time per evaluation (s) and the forces."""
    forces = []
    t0 = time.perf_counter()
    for w in wrenches:
        forces.append(model.required_force(w, method).force)
    return (time.perf_counter() - t0) / len(wrenches), np.asarray(forces)


def _exact_stats(model: SurfacePairModel, wrenches: np.ndarray) -> dict:
    """Per-evaluation times of the default exact method, cold and warm-started."""
    times, via_dual = [], 0
    for w in wrenches:
        t0 = time.perf_counter()
        res = model.required_force(w, "exact")
        times.append(time.perf_counter() - t0)
        via_dual += int(res.solver == "dual")
    t0 = time.perf_counter()
    model.required_forces(_trajectory(len(wrenches)))
    warm = (time.perf_counter() - t0) / len(wrenches)
    return {"mean_s": float(np.mean(times)), "median_s": float(np.median(times)),
            "fast_path": f"{via_dual}/{len(wrenches)}", "warm_sequence_mean_s": warm}


def _trajectory(k: int) -> np.ndarray:
    """A smooth sequence of k wrenches (like waypoints along a trajectory)."""
    t = np.linspace(0, 1, k)[:, None]
    return np.hstack([20 * np.sin(3 * t), 10 * np.cos(2 * t), -30 - 40 * t,
                      0.1 * np.sin(t), 0.05 * t, 0.2 * np.cos(4 * t)])


def _rel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = np.isfinite(a) & np.isfinite(b) & (b > 0)
    return (a[ok] - b[ok]) / b[ok]


def run(report: Callable[[str], None] = print, sizes=(300, 2000, 10000),
        n_wrenches: int = 20) -> dict:
    """Run the benchmark; ``report`` receives human-readable lines. Returns all figures."""
    out: dict = {"mu": MU, "sizes": {}, "cases": {}}
    report(f"contact benchmark: mu = {MU}, uniform pressure, cylindrical jaws "
           "R = 10 mm, 2 x 60 deg, 20 mm long")
    wrenches = _wrenches(n_wrenches)
    for size in sizes:
        n_theta, n_len = _cylinder_grid(size)
        pa, pb = shapes.cylinder_pair(n_theta=n_theta, n_len=n_len)
        t0 = time.perf_counter()
        model = SurfacePairModel.build(pa, pb, MU, max_edge=None, n_twists=600,
                                       n_vertices=40)
        t_build = time.perf_counter() - t0
        m = model.jaws[0].m
        model._get("dual")
        model._get("conic")
        bt = model.build_times
        row = {"elements_per_surface": m, "build_total_s": t_build,
               "elements_s_per_surface": bt["elements_s"] / 2,
               "limit_surface_s_per_surface": bt["limit_surfaces_s"] / 2,
               "dual_setup_s": bt["dual_s"], "conic_setup_s": bt["conic_s"],
               "fit_rms": [ls.fit_rms for ls in model.limit_surfaces]}
        n_conic = n_wrenches if m <= 2500 else max(3, n_wrenches // 5)
        t_exact, f_exact = _time_evals(model, wrenches, "exact")
        stats = _exact_stats(model, wrenches)
        t_conic, f_conic = _time_evals(model, wrenches[:n_conic], "exact-conic")
        t_lp, f_lp = _time_evals(model, wrenches, "lp")
        t_highs, f_highs = _time_evals(model, wrenches, "lp-highs")
        t_socp, f_socp = _time_evals(model, wrenches, "socp")
        row.update({
            "eval_exact_s": t_exact, "eval_exact_median_s": stats["median_s"],
            "exact_fast_path": stats["fast_path"],
            "eval_exact_warm_sequence_s": stats["warm_sequence_mean_s"],
            "eval_exact_conic_s": t_conic,
            "eval_lp_s": t_lp, "eval_lp_highs_s": t_highs, "eval_socp_s": t_socp,
            "lp_highs_vs_lp_max_rel": float(np.max(np.abs(_rel(f_highs, f_lp)))),
            "exact_vs_conic_max_rel": float(np.max(np.abs(_rel(f_exact[:n_conic], f_conic)))),
            "lp_vs_exact_median_rel": float(np.median(_rel(f_lp, f_exact))),
            "socp_vs_exact_median_rel": float(np.median(_rel(f_socp, f_exact))),
            "cylinder_exact_vs_analytic_rel": float(f_exact[0] / CYL_ANALYTIC - 1)})
        report(f"- {m} elements/surface: build {t_build:.2f} s (elements "
               f"{row['elements_s_per_surface'] * 1e3:.1f} ms, 6DLS "
               f"{row['limit_surface_s_per_surface'] * 1e3:.0f} ms per surface; exact set-up "
               f"{bt['dual_s'] * 1e3:.0f} ms, conic set-up {bt['conic_s'] * 1e3:.0f} ms)")
        report(f"  per evaluation: exact mean {t_exact * 1e3:.2f} ms, median "
               f"{stats['median_s'] * 1e3:.2f} ms (fast path {stats['fast_path']}, warm-started"
               f" sequence {stats['warm_sequence_mean_s'] * 1e3:.2f} ms), exact-conic "
               f"{t_conic * 1e3:.1f} ms, LP {t_lp * 1e3:.2f} ms (HiGHS {t_highs * 1e3:.2f} ms), "
               f"SOCP {t_socp * 1e3:.2f} ms")
        report(f"  exact vs conic max {row['exact_vs_conic_max_rel']:.1e}; cylinder 75 N axial:"
               f" exact {f_exact[0]:.3f} N vs analytic {CYL_ANALYTIC:.3f} N "
               f"({row['cylinder_exact_vs_analytic_rel'] * 100:+.3f} %)")
        if size == sizes[min(1, len(sizes) - 1)]:
            t0 = time.perf_counter()
            hull = model.hull()
            t_hull = time.perf_counter() - t0
            t_h, f_h = _time_evals(model, wrenches, "hull")
            row.update({"hull_build_s": t_hull, "hull_vertices": int(len(hull.points)),
                        "hull_facets": hull.n_facets, "eval_hull_s": t_h,
                        "hull_vs_lp_max_rel": float(np.max(np.abs(_rel(f_h, f_lp)))),
                        "hull_build_over_lp_eval": t_hull / t_lp,
                        "hull_build_over_lp_highs_eval": t_hull / t_highs,
                        "hull_build_over_socp_eval": t_hull / t_socp})
            report(f"  6-D hull ({model.n_vertices} vertices/jaw): build {t_hull:.2f} s, "
                   f"{len(hull.points)} vertices, {hull.n_facets} facets, eval "
                   f"{t_h * 1e3:.2f} ms; hull = LP to {row['hull_vs_lp_max_rel']:.1e}; hull "
                   f"build / LP eval = {t_hull / t_lp:.0f}x (HiGHS {t_hull / t_highs:.0f}x), / SOCP"
                   f" eval = {t_hull / t_socp:.0f}x")
        out["sizes"][str(m)] = row
    out["cases"] = deviation_table(report)
    return out


def deviation_table(report: Callable[[str], None] = print, n_vertices: int = 40) -> dict:
    """Required force per method on every test case, deviation from the exact answer."""
    cases = []
    pa, pb = shapes.flat_pair()
    cases.append(("flat 20x10 mm, 75 N along the jaws", (pa, pb), [0, 0, -75, 0, 0, 0], 75.0))
    a, b = 0.02, 0.01
    d = math.hypot(a, b)
    tau_rect = MU / (12 * a * b) * (2 * a * b * d + a**3 * math.log((b + d) / a)
                                    + b**3 * math.log((a + d) / b))
    cases.append(("flat 20x10 mm, 0.5 N*m torsion", (pa, pb), [0, 0, 0, 0.5, 0, 0],
                  0.5 / (2 * tau_rect)))
    # 0.2 N*m = 40 N x 5 mm: jaw B's friction takes all 40 N, jaw A's none -> f = 40 N / mu
    cases.append(("flat 20x10 mm, 40 N + 0.2 N*m tilt", (pa, pb), [0, 40, 0, 0, 0, 0.2],
                  40 / MU))
    ca, cb = shapes.cylinder_pair()
    cases.append(("cylinder 2x60 deg, 75 N axial", (ca, cb), [0, 0, -75, 0, 0, 0],
                  CYL_ANALYTIC))
    cases.append(("cylinder 2x60 deg, 0.3 N*m about axis", (ca, cb), [0, 0, 0, 0, 0, 0.3],
                  0.3 * math.sin(ALPHA) / (2 * MU * 0.01 * ALPHA)))
    cases.append(("cylinder 2x60 deg, 30 N lateral (y)", (ca, cb), [0, 30, 0, 0, 0, 0],
                  30 / (2 * MU)))
    da, db = shapes.disc_pair()
    cases.append(("discs R5 mm, 0.1 N*m torsion", (da, db), [0, 0, 0, 0.1, 0, 0],
                  0.1 / (2 * 2 / 3 * MU * 0.005)))
    models: dict = {}
    table = {}
    report(f"deviation from the exact model ({n_vertices} vertices/jaw for hull/LP):")
    report(f"  {'case':44s} {'analytic':>9s} {'exact':>9s} {'socp':>8s} {'hull':>8s}")
    for name, pair, wrench, analytic in cases:
        key = id(pair[0])
        if key not in models:
            models[key] = SurfacePairModel.build(*pair, MU, n_vertices=n_vertices)
        model = models[key]
        exact = model.required_force(wrench, "exact").force
        socp = model.required_force(wrench, "socp").force
        lp = model.required_force(wrench, "lp").force
        hull = model.required_force(wrench, "hull").force
        row = {"analytic_N": analytic, "exact_N": exact, "socp_N": socp, "lp_N": lp,
               "hull_N": hull, "socp_dev": socp / exact - 1, "hull_dev": hull / exact - 1,
               "exact_vs_analytic": None if analytic is None else exact / analytic - 1}
        table[name] = row
        ana = f"{analytic:9.3f}" if analytic is not None else f"{'-':>9s}"
        report(f"  {name:44s} {ana} {exact:9.3f} {row['socp_dev'] * 100:+7.2f}% "
               f"{row['hull_dev'] * 100:+7.2f}%")
    return table
