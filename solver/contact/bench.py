"""Benchmark of the contact model (``python -m solver bench contact``).

One run measures, on analytic jaw geometries (cylindrical jaws R = 10 mm, 2 × 60° wrap,
20 mm long; flat 20 × 10 mm jaws; Ø10 mm discs), μ = 0.5, uniform pressure:

- the compiled exact solver's first-call compile time (fresh numba cache, in a
  subprocess) and the cached load time;
- per size (~300, 2 000, 10 000 elements per jaw): build times; the same wrenches
  solved by the compiled dual, the numpy dual (reference) and the clarabel conic program,
  cold (each wrench alone; the compiled dual also without its coarse model, from x̂)
  and warm (a smooth 20-waypoint sequence, one batch call):
  medians per evaluation (best of ``repeats`` per wrench), ratios, Newton iterations,
  conic fallbacks, agreement; the 6DLS routes (vertex LP by simplex at 728 vertices,
  the clarabel LP, SOCP, and at the middle size the 40-vertex 6-D hull = LP);
- the reference study's real pattern per gripper and pair (rounding-level wrenches of an
  unloaded cable, waypoints with no load along the grasp axis, N+1*, mating-only; one
  warm batch) on parallel flat jaws and on the cylinders at the study's element counts
  (:func:`study_pattern`);
- the per-row marginal cost of a wrench-table row in a run (exact + 6DLS LP at 728
  vertices + the CSV output) over 400 rows at 1 600 elements per jaw;
- cold solves over the broad case set with the coarse-model start against the start
  from x̂ (:func:`coarse_start_table`);
- what sets this machine's speed (:func:`machine_factors`: the load, vectorised gathers
  vs contiguous loads, the exact kernel's cost per element and pass) and, over the sizes,
  the fit time = a + b·elements (per-call vs per-element cost);
- deviation of every method from the exact answer, and of the exact answer from the
  analytic values, on every test case.

Times are wall clock on a possibly shared machine: the medians take the best of a few
repeats of each evaluation, which filters most of the noise of other processes.
"""

from __future__ import annotations

import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import numpy as np
from numba import njit

from solver.contact import shapes
from solver.contact.exact import DualExactSolver
from solver.contact.gws import SimplexVertexLP, jaw_vertices
from solver.contact.pair import PAPER_VERTICES, SurfacePairModel
from solver.jit import cache_enabled

MU = 0.5
ALPHA = math.pi / 6
CYL_ANALYTIC = 75 * math.sin(ALPHA) / (2 * MU * ALPHA)
#: vertices per jaw of the benchmark's 6-D hulls (the largest a hull builds in seconds)
HULL_VERTICES = 40
_JIT = {"cache": cache_enabled(__file__), "error_model": "numpy", "fastmath": {"reassoc"}}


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


def _trajectory(k: int) -> np.ndarray:
    """A smooth sequence of k wrenches (like waypoints along a trajectory)."""
    t = np.linspace(0, 1, k)[:, None]
    return np.hstack([20 * np.sin(3 * t), 10 * np.cos(2 * t), -30 - 40 * t,
                      0.1 * np.sin(t), 0.05 * t, 0.2 * np.cos(4 * t)])


def _rel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = np.isfinite(a) & np.isfinite(b) & (b > 0)
    return (a[ok] - b[ok]) / b[ok]


def _best(fn: Callable[[], object], repeats: int) -> tuple[float, object]:
    """Best wall time (s) of ``repeats`` calls and the last result."""
    best, out = math.inf, None
    for _ in range(max(repeats, 1)):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _per_eval(fn: Callable[[np.ndarray], object], wrenches: np.ndarray,
              repeats: int) -> tuple[float, list]:
    """Median over the wrenches of the best-of-``repeats`` time of fn(w); results."""
    times, outs = [], []
    for w in wrenches:
        t, out = _best(lambda w=w: fn(w), repeats)
        times.append(t)
        outs.append(out)
    return float(statistics.median(times)), outs


_COMPILE_SNIPPET = """
import time, numpy as np
t0 = time.perf_counter()
from solver.contact import shapes
from solver.contact.pair import build_jaws
from solver.contact.exact import DualExactSolver
from solver.contact.gws import SimplexVertexLP
_, ja, jb = build_jaws(*shapes.flat_pair(na=4, nb=2), 0.5, "uniform")
t1 = time.perf_counter()
DualExactSolver((ja, jb)).solve(np.array([0.0, 0.0, 75.0, 0.0, 0.0, 0.0]))
SimplexVertexLP(np.eye(6)[:3] + 0.1, -np.eye(6)[:3] - 0.1, 0.01).solve(np.ones(6))
print(time.perf_counter() - t1)
"""


def compile_times() -> dict:
    """First call of the compiled kernels with an empty numba cache (compile + write the
    cache) and a second process loading them from that cache; seconds."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = []
        for _ in range(2):
            r = subprocess.run([sys.executable, "-c", _COMPILE_SNIPPET], env=env,
                               capture_output=True, text=True, timeout=900)
            out.append(float(r.stdout.strip().splitlines()[-1]) if r.returncode == 0
                       else math.nan)
    return {"first_call_s": out[0], "cached_call_s": out[1]}


def _size_row(size: int, wrenches: np.ndarray, repeats: int, report, hull_vertices: int
              ) -> dict:
    """One size's figures; with the 6-D hull at ``hull_vertices`` per jaw unless 0."""
    n_theta, n_len = _cylinder_grid(size)
    pa, pb = shapes.cylinder_pair(n_theta=n_theta, n_len=n_len)
    t0 = time.perf_counter()
    model = SurfacePairModel.build(pa, pb, MU, max_edge=None, n_twists=600)
    t_build = time.perf_counter() - t0
    m = model.jaws[0].m
    dual, conic = model._get("dual"), model._get("conic")
    bt = model.build_times
    row = {"elements_per_surface": m, "build_total_s": t_build,
           "elements_s_per_surface": bt["elements_s"] / 2,
           "limit_surface_s_per_surface": bt["limit_surfaces_s"] / 2,
           "dual_setup_s": bt["dual_s"], "conic_setup_s": bt["conic_s"],
           "fit_rms": [ls.fit_rms for ls in model.limit_surfaces]}
    n_conic = len(wrenches) if m <= 2500 else max(3, len(wrenches) // 5)
    n_numpy = len(wrenches) if m <= 2500 else max(5, len(wrenches) // 2)
    # cold: each wrench alone
    t_c, sols = _per_eval(lambda w: dual.solve(-w), wrenches, repeats)
    # the same compiled solver without its coarse model: the cold start from x̂
    from_x = DualExactSolver(model.jaws, model.length, coarse_elements=0)
    t_x, sols_x = _per_eval(lambda w: from_x.solve(-w), wrenches, repeats)
    t_n, sols_n = _per_eval(lambda w: dual.solve_numpy(-w), wrenches[:n_numpy], 1)
    t_k, sols_k = _per_eval(lambda w: conic.solve(-w), wrenches[:n_conic], 1)
    f_c = np.array([s.force for s in sols])
    f_k = np.array([s.force for s in sols_k])
    # warm: a smooth trajectory in one batch call (compiled) / a start chain (numpy)
    traj = _trajectory(len(wrenches))
    # warm per evaluation: each waypoint alone, started from the previous one's optimum
    # (what a batch does), so that the best of a few repeats filters other processes
    warm = dual.solve_batch(-traj)
    starts = [np.concatenate([s.dual, s.jaw_forces / s.force]) for s in warm[:-1]]
    t_w, _ = _per_eval(lambda k: dual.solve_batch(-traj[k:k + 1], start=starts[k - 1]),
                       np.arange(1, len(traj)), repeats)
    c0 = time.process_time()
    dual.solve_batch(-traj)
    cpu_w = (time.process_time() - c0) / len(traj)
    t_wb, _ = _best(lambda: dual.solve_batch(-traj), repeats)
    t_wb /= len(traj)

    def numpy_chain():
        out, start = [], None
        for w in traj:
            out.append(dual.solve_numpy(-w, start))
            start = out[-1].dual if out[-1].certified else None
        return out

    t_nw, warm_n = _best(numpy_chain, 1)
    t_nw /= len(traj)
    f_w = np.array([s.force for s in warm])
    f_wk = np.array([conic.solve(-w).force for w in traj[:n_conic]])
    fallbacks = sum(not s.certified for s in sols + warm)
    # 6DLS routes at the paper's 728 vertices
    t_lp, lp = _per_eval(lambda w: model.required_force(w, "lp").force, wrenches, repeats)
    t_lpc, lpc = _per_eval(lambda w: model.required_force(w, "lp-clarabel").force,
                           wrenches[:5], 1)
    t_socp, _ = _per_eval(lambda w: model.required_force(w, "socp").force, wrenches, repeats)
    row.update({
        "eval_exact_median_s": t_c, "eval_exact_numpy_median_s": t_n,
        "eval_exact_conic_median_s": t_k,
        "eval_exact_warm_s": t_w, "eval_exact_warm_cpu_s": cpu_w,
        "eval_exact_warm_batch_s": t_wb,
        "eval_exact_numpy_warm_s": t_nw,
        "numpy_over_compiled_cold": t_n / t_c, "conic_over_compiled_cold": t_k / t_c,
        "numpy_over_compiled_warm": t_nw / t_w,
        "iterations_cold_median": float(np.median([s.iterations for s in sols])),
        "coarse_elements_per_surface": dual.coarse().ma,
        "coarse_iterations_cold_median": float(np.median([s.coarse_iterations
                                                          for s in sols])),
        "eval_exact_from_x_median_s": t_x, "from_x_over_compiled_cold": t_x / t_c,
        "iterations_from_x_cold_median": float(np.median([s.iterations for s in sols_x])),
        "from_x_vs_compiled_max_rel": float(np.max(np.abs(_rel([s.force for s in sols_x],
                                                               f_c)))),
        "iterations_warm_median": float(np.median([s.iterations for s in warm[1:]])),
        "iterations_numpy_cold_median": float(np.median([s.iterations for s in sols_n])),
        "iterations_numpy_warm_median": float(np.median([s.iterations for s in warm_n[1:]])),
        "fallbacks": int(fallbacks), "evaluations": len(sols) + len(warm),
        "exact_vs_conic_max_rel": float(np.max(np.abs(_rel(f_c[:n_conic], f_k)))),
        "warm_vs_conic_max_rel": float(np.max(np.abs(_rel(f_w[:n_conic], f_wk)))),
        "exact_below_conic_max_rel": float(max(0.0, -np.min(_rel(f_c[:n_conic], f_k)))),
        "eval_lp_s": t_lp, "eval_lp_clarabel_s": t_lpc, "eval_socp_s": t_socp,
        "lp_vs_lp_clarabel_max_rel": float(np.max(np.abs(_rel(lp[:5], lpc)))),
        "lp_vs_exact_median_rel": float(np.median(_rel(lp, f_c))),
        "cylinder_exact_vs_analytic_rel": float(f_c[0] / CYL_ANALYTIC - 1)})
    report(f"- {m} elements/surface: build {t_build:.2f} s (elements "
           f"{row['elements_s_per_surface'] * 1e3:.1f} ms, 6DLS "
           f"{row['limit_surface_s_per_surface'] * 1e3:.0f} ms per surface; exact set-up "
           f"{bt['dual_s'] * 1e3:.0f} ms, conic set-up {bt['conic_s'] * 1e3:.0f} ms)")
    report(f"  exact, cold (median, best of {repeats}): compiled {t_c * 1e3:.3f} ms, numpy "
           f"{t_n * 1e3:.2f} ms ({t_n / t_c:.1f}x), clarabel conic {t_k * 1e3:.1f} ms "
           f"({t_k / t_c:.0f}x); Newton iterations {row['iterations_cold_median']:.0f} "
           f"+ {row['coarse_iterations_cold_median']:.0f} on the coarse model of "
           f"{row['coarse_elements_per_surface']} elements/surface (numpy "
           f"{row['iterations_numpy_cold_median']:.0f})")
    report(f"  exact, cold from x̂ (compiled, no coarse model): {t_x * 1e3:.3f} ms "
           f"({t_x / t_c:.1f}x the coarse start), Newton iterations "
           f"{row['iterations_from_x_cold_median']:.0f}; same forces to "
           f"{row['from_x_vs_compiled_max_rel']:.0e}")
    report(f"  exact, warm along {len(traj)} waypoints: compiled {t_w * 1e3:.3f} ms/eval "
           f"(whole batch {t_wb * 1e3:.3f} ms/eval, CPU {cpu_w * 1e3:.3f} ms), "
           f"numpy {t_nw * 1e3:.2f} ms ({t_nw / t_w:.1f}x); iterations "
           f"{row['iterations_warm_median']:.0f} (numpy {row['iterations_numpy_warm_median']:.0f});"
           f" conic fallbacks {fallbacks}/{row['evaluations']}")
    report(f"  compiled vs conic: max |rel| {row['exact_vs_conic_max_rel']:.1e} cold, "
           f"{row['warm_vs_conic_max_rel']:.1e} warm (clarabel's own tolerance 1e-9); "
           f"cylinder 75 N: {f_c[0]:.3f} N vs analytic {CYL_ANALYTIC:.3f} N "
           f"({row['cylinder_exact_vs_analytic_rel'] * 100:+.3f} %)")
    report(f"  6DLS at {PAPER_VERTICES} vertices/jaw: LP (simplex) {t_lp * 1e3:.3f} ms, "
           f"LP (clarabel) {t_lpc * 1e3:.1f} ms ({t_lpc / t_lp:.0f}x), SOCP "
           f"{t_socp * 1e3:.2f} ms; simplex = clarabel LP to "
           f"{row['lp_vs_lp_clarabel_max_rel']:.0e}")
    if hull_vertices:
        row.update(_hull_row(model, wrenches, repeats, report, hull_vertices))
    return row


def _hull_row(model: SurfacePairModel, wrenches: np.ndarray, repeats: int, report,
              nv: int = HULL_VERTICES) -> dict:
    """The paper's 6-D hull at ``nv`` vertices per jaw against the LP over the same
    vertices."""
    va, vb = (jaw_vertices(j.normal_wrench(), ls.shape, nv, k)
              for k, (j, ls) in enumerate(zip(model.jaws, model.limit_surfaces, strict=True)))
    lp = SimplexVertexLP(va, vb, model.length)
    from solver.contact.gws import HullGWS, lp_gauge

    t0 = time.perf_counter()
    hull = HullGWS.build(va, vb, model.length)
    t_hull = time.perf_counter() - t0
    t_h, f_h = _per_eval(lambda w: hull.gauge(-w), wrenches, repeats)
    t_lp, f_lp = _per_eval(lambda w: lp.solve(-w)[0], wrenches, repeats)
    t_hi, f_hi = _per_eval(lambda w: lp_gauge(va, vb, -w, model.length)[0], wrenches, 1)
    out = {"hull_build_s": t_hull, "hull_vertices": int(len(hull.points)),
           "hull_facets": hull.n_facets, "eval_hull_s": t_h, "eval_lp40_s": t_lp,
           "eval_lp_highs_s": t_hi,
           "hull_vs_lp_max_rel": float(np.max(np.abs(_rel(f_h, f_lp)))),
           "lp_highs_vs_lp_max_rel": float(np.max(np.abs(_rel(f_hi, f_lp)))),
           "hull_build_over_lp_eval": t_hull / t_lp}
    report(f"  6-D hull ({nv} vertices/jaw): build {t_hull:.2f} s, {len(hull.points)} "
           f"vertices, {hull.n_facets} facets, eval {t_h * 1e3:.2f} ms; hull = LP to "
           f"{out['hull_vs_lp_max_rel']:.1e} (HiGHS {out['lp_highs_vs_lp_max_rel']:.0e}); "
           f"LP {t_lp * 1e3:.3f} ms (HiGHS {t_hi * 1e3:.2f} ms); hull build / LP eval = "
           f"{t_hull / t_lp:.0f}x")
    return out


def per_row_cost(report=print, elements: int = 1600, rows: int = 400,
                 repeats: int = 3) -> dict:
    """Marginal cost of one wrench-table row in a run: the exact force (warm batch), the
    6DLS companion (LP at 728 vertices) and the CSV row, at ``elements`` per jaw."""
    from solver.formats import csv_number as fmt

    n_theta, n_len = _cylinder_grid(elements)
    model = SurfacePairModel.build(*shapes.cylinder_pair(n_theta=n_theta, n_len=n_len), MU,
                                   max_edge=None, n_twists=600)
    traj = _trajectory(rows)
    model.required_force_results(traj[:2])
    model.required_forces(traj[:2], "lp")
    t_exact, res = _best(lambda: model.required_force_results(traj), 2 * repeats)
    t_lp, lp = _best(lambda: model.required_forces(traj, "lp"), 2 * repeats)
    c0 = time.process_time()
    model.required_force_results(traj)
    model.required_forces(traj, "lp")
    cpu = (time.process_time() - c0) / rows

    def output():
        return [",".join(fmt(v) for v in (*w, r.force, f)) for w, r, f in zip(traj, res, lp,
                                                                            strict=True)]

    t_out, _ = _best(output, repeats)
    per = (t_exact + t_lp + t_out) / rows
    out = {"elements_per_surface": model.jaws[0].m, "rows": rows,
           "exact_s_per_row": t_exact / rows, "lp728_s_per_row": t_lp / rows,
           "output_s_per_row": t_out / rows, "total_s_per_row": per,
           "cpu_exact_lp_s_per_row": cpu,
           "fallbacks": int(sum(r.solver == "clarabel" for r in res)),
           "lp_below_exact_rows": int(np.sum(lp < np.array([r.force for r in res])))}
    report(f"per-row marginal cost ({rows} rows, {model.jaws[0].m} elements/jaw, best of "
           f"{repeats}): {per * 1e3:.3f} ms = exact {t_exact / rows * 1e3:.3f} + 6DLS LP "
           f"({PAPER_VERTICES} vertices) {t_lp / rows * 1e3:.3f} + output "
           f"{t_out / rows * 1e3:.4f} ms (CPU exact + LP {cpu * 1e3:.3f} ms); conic "
           f"fallbacks {out['fallbacks']}, 6DLS below "
           f"exact on {out['lp_below_exact_rows']} rows")
    return out


def _study_batch(axis: int, waypoints: int = 11, seed: int = 3) -> np.ndarray:
    """External wrenches in the order and shape of one grasp-force batch of the reference
    study (one gripper and surface pair): 4 rounding-level wrenches (an unloaded cable
    at its first waypoints: 1e-9 N along the plug axis z, 1e-14 noise), ``waypoints``
    smooth loads in the plane perpendicular to the grasp axis ``axis`` (0, 1, 2) — no
    component along it, as for the planar routing of two of the three reference cables —
    then N+1* (the last load + the 75 N mating push along −z) and the mating push alone."""
    rng = np.random.default_rng(seed)
    noise = 1e-14 * rng.standard_normal((4, 6))
    noise[:, 2] += 3.7e-9
    t = np.linspace(0, 1, waypoints)[:, None]
    w = np.zeros((waypoints, 6))
    lateral = 1 if axis == 0 else 0              # in the plane of z and the load
    w[:, lateral] = (-20 - 80 * np.sin(2.5 * t)).ravel()
    w[:, 2] = (190 - 260 * t).ravel()
    w[:, 3 + axis] = (5 + 6 * np.sin(3 * t)).ravel()      # torsion about the grasp axis
    mating = np.array([0, 0, -75.0, 0, 0, 0])
    return np.vstack([noise, w, w[-1] + mating, mating])


def study_pattern(report=print, repeats: int = 3, flat_grid: tuple[int, int] = (20, 16),
                  cylinder_elements: int = 700) -> dict:
    """The exact solver on the reference study's real pattern (one batch per gripper and
    pair, :func:`_study_batch`) at the study's element counts, on two parallel flat jaws
    (like SP1/SP3 of the HV50 plug, 20 x 16 mm, 640 elements each) and on the benchmark's
    cylindrical jaws (~700 elements each): CPU per solve of the whole batch (best of
    ``repeats``), Newton iterations per kind of row, conic fallbacks, and the 6DLS LP
    companion on the same rows. Flat parallel jaws under a load with no component along
    the grasp axis have a segment of dual optima (both jaws at the full force): the
    active-set Newton's flat direction (``_exact_kernel._newton_step``). ``flat_grid``:
    the flat jaws' grid (2 triangles per cell), ``cylinder_elements``: per cylinder jaw
    (smaller for a smoke run)."""
    out = {}
    n_theta, n_len = _cylinder_grid(cylinder_elements)
    cases = (("flat 20x16 mm", shapes.flat_pair(b=0.016, na=flat_grid[0], nb=flat_grid[1])),
             ("cylinder 2x60 deg", shapes.cylinder_pair(n_theta=n_theta, n_len=n_len)))
    report("study pattern (per gripper and pair: 4 rounding-level wrenches, 11 waypoints "
           "with no load along the grasp axis, N+1*, mating-only; one warm batch):")
    for name, (pa, pb) in cases:
        model = SurfacePairModel.build(pa, pb, MU, max_edge=None, n_twists=200)
        ext = _study_batch(int(np.argmax(np.abs(model.grasp_axis))))
        dual = model._get("dual")
        dual.solve_batch(-ext[:2])
        model.required_forces(ext[:2], "lp")
        cpu = math.inf
        for _ in range(max(repeats, 1)):
            c0 = time.process_time()
            sols = dual.solve_batch(-ext)
            cpu = min(cpu, time.process_time() - c0)
        cpu_lp = math.inf
        for _ in range(max(repeats, 1)):
            c0 = time.process_time()
            model.required_forces(ext, "lp")
            cpu_lp = min(cpu_lp, time.process_time() - c0)
        it = np.array([s.iterations for s in sols])
        kinds = {"noise": it[:4], "waypoints": it[4:-2], "N+1*": it[-2:-1],
                 "mating-only": it[-1:]}
        row = {"elements_per_surface": model.jaws[0].m, "solves": len(ext),
               "cpu_s_per_solve": cpu / len(ext), "lp_cpu_s_per_solve": cpu_lp / len(ext),
               "iterations": {k: float(v.mean()) for k, v in kinds.items()},
               "fallbacks": int(sum(not s.certified for s in sols))}
        out[name] = row
        report(f"  {name} ({row['elements_per_surface']} elements/jaw): exact CPU "
               f"{row['cpu_s_per_solve'] * 1e3:.3f} ms/solve, 6DLS LP "
               f"{row['lp_cpu_s_per_solve'] * 1e3:.3f} ms; mean iterations "
               + ", ".join(f"{k} {v:.1f}" for k, v in row["iterations"].items())
               + f"; conic fallbacks {row['fallbacks']}/{len(ext)}")
    return out


@njit(**_JIT)
def _sum_gathered(a, idx):
    """Σ a[idx[k]]: the vectoriser loads with gathers (the indices are data)."""
    acc = 0.0
    for k in range(idx.shape[0]):
        acc += a[idx[k]]
    return acc


@njit(**_JIT)
def _sum_contiguous(a, idx):
    """Σ a[k] over the same length: contiguous vector loads."""
    acc = 0.0
    for k in range(idx.shape[0]):
        acc += a[k]
    return acc


def _cpu_per_call(fn: Callable[[], object], calls: int, repeats: int) -> float:
    """Best CPU time (s) per call of ``calls`` calls, of ``repeats`` rounds."""
    best = math.inf
    for _ in range(max(repeats, 1)):
        c0 = time.process_time()
        for _ in range(calls):
            fn()
        best = min(best, (time.process_time() - c0) / calls)
    return best


def machine_factors(report=print, elements: int = 2000, repeats: int = 5) -> dict:
    """What sets this machine's speed for the compiled kernels (CPU time, best of
    ``repeats``): the load average; vectorised gathers against contiguous loads over the
    same 4 096 numbers in cache (on CPUs with the Gather Data Sampling microcode
    mitigation a gather costs ~30 cycles: the exact kernel lost 6-8x per element to them
    before its element loops ran over unsigned indices); the exact kernel's own passes
    over the elements of a cylinder pair at ``elements`` per jaw (value; value, gradient
    and Hessian), in ns per element."""
    from solver.contact import _exact_kernel as kernel

    a = np.random.default_rng(0).random(4096)
    idx = np.arange(len(a))
    _sum_gathered(a, idx)
    _sum_contiguous(a, idx)
    t_g = _cpu_per_call(lambda: _sum_gathered(a, idx), 500, repeats) / len(a)
    t_c = _cpu_per_call(lambda: _sum_contiguous(a, idx), 500, repeats) / len(a)
    n_theta, n_len = _cylinder_grid(elements)
    dual = SurfacePairModel.build(*shapes.cylinder_pair(n_theta=n_theta, n_len=n_len), MU,
                                  max_edge=None, n_twists=50)._get("dual")
    u = np.array([0.3, -0.2, 0.9, 0.1, 1.7, 0.2])
    g, hu, wd = np.zeros(6), np.zeros(21), np.zeros((2, dual.m))
    calls = max(20, 400_000 // dual.m)

    def second_order():
        kernel._friction_second_order(u, 1e-6, 0, dual.m, dual._kb, dual.muc, wd, False, g, hu)

    second_order()
    t_v = _cpu_per_call(lambda: kernel._friction_value(u, 1e-6, 0, dual.m, dual._kb,
                                                       dual.muc), calls, repeats) / dual.m
    t_s = _cpu_per_call(second_order, calls, repeats) / dual.m
    out = {"load_average_1min": os.getloadavg()[0],
           "gather_ns_per_element": t_g * 1e9, "contiguous_ns_per_element": t_c * 1e9,
           "gather_over_contiguous": t_g / t_c, "elements_per_surface": dual.ma,
           "exact_value_pass_ns_per_element": t_v * 1e9,
           "exact_second_order_pass_ns_per_element": t_s * 1e9}
    report(f"machine: load {out['load_average_1min']:.1f}; vectorised gather "
           f"{t_g * 1e9:.2f} ns vs contiguous load {t_c * 1e9:.2f} ns per element "
           f"({t_g / t_c:.1f}x); exact kernel per element ({dual.ma} elements/jaw): value "
           f"pass {t_v * 1e9:.2f} ns, second-order pass {t_s * 1e9:.2f} ns (CPU, best of "
           f"{repeats})")
    return out


def _size_fit(rows: dict) -> dict:
    """Least-squares fit t = a + b·n of the warm and cold medians per evaluation over the
    sizes (n elements per jaw): a per-call cost a (s) and a cost per element b (s)."""
    n = np.array([r["elements_per_surface"] for r in rows.values()], float)
    out = {}
    for key, name in (("eval_exact_warm_s", "warm"), ("eval_exact_median_s", "cold")):
        t = np.array([r[key] for r in rows.values()])
        b, a = np.polyfit(n, t, 1)
        out[name] = {"per_call_s": float(a), "per_element_s": float(b)}
    return out


def run(report: Callable[[str], None] = print, sizes=(300, 2000, 10000),
        n_wrenches: int = 20, repeats: int = 3, compile_time: bool | None = None,
        hull_vertices: int = HULL_VERTICES) -> dict:
    """Run the benchmark; ``report`` receives human-readable lines. Returns all figures.

    ``hull_vertices``: vertices per jaw of the 6-D hulls (the hull row and the deviation
    table); the hull's cost grows steeply with it (2.9 s CPU for one hull at 40, 0.2 s at
    16), its agreement with the LP over the same vertices does not depend on it.
    """
    out: dict = {"mu": MU, "sizes": {}, "cases": {}}
    report(f"contact benchmark: mu = {MU}, uniform pressure, cylindrical jaws "
           "R = 10 mm, 2 x 60 deg, 20 mm long; wall-clock medians, best of "
           f"{repeats} per evaluation (shared machine)")
    if compile_time if compile_time is not None else len(sizes) > 1:
        out["compile"] = compile_times()
        report(f"compiled kernels: first call with an empty cache "
               f"{out['compile']['first_call_s']:.1f} s (compile, once per installation), "
               f"from the cache {out['compile']['cached_call_s']:.2f} s")
    wrenches = _wrenches(n_wrenches)
    for k, size in enumerate(sizes):
        row = _size_row(size, wrenches, repeats, report,
                        hull_vertices=hull_vertices if k == min(1, len(sizes) - 1) else 0)
        out["sizes"][str(row["elements_per_surface"])] = row
    if len(sizes) > 1:
        out["size_fit"] = fit = _size_fit(out["sizes"])
        report("  time = a + b x elements per jaw: " + "; ".join(
            f"{k} a = {v['per_call_s'] * 1e3:.3f} ms, b = {v['per_element_s'] * 1e9:.0f} ns"
            for k, v in fit.items()))
    out["machine"] = machine_factors(report, elements=2000 if len(sizes) > 1 else sizes[0],
                                     repeats=repeats)
    out["study_pattern"] = study_pattern(report, repeats=repeats) if len(sizes) > 1 else \
        study_pattern(report, repeats=repeats, flat_grid=(6, 5), cylinder_elements=120)
    if len(sizes) > 1:
        out["per_row"] = per_row_cost(report, repeats=repeats)
        out["coarse_start"] = coarse_start_table(report, repeats=repeats)
    else:
        out["coarse_start"] = coarse_start_table(report, loads_per_case=2, repeats=1,
                                                 geometries=("arc 60 deg",))
    out["cases"] = deviation_table(report, n_vertices=hull_vertices)
    return out


def coarse_start_table(report: Callable[[str], None] = print, loads_per_case: int = 20,
                       repeats: int = 3, geometries: tuple[str, ...] | None = None) -> dict:
    """Cold solves over the broad case set (:mod:`solver.contact.cases`, every geometry
    at μ 0.2 / 0.5 / 1.0, ``loads_per_case`` loads each): the compiled solver with its
    coarse-model start against the same solver from x̂ (``coarse_elements=0``), wall
    time best of ``repeats`` per solve (like the rest of this benchmark): the totals, the
    median and worst ratio, how many solves the coarse start made slower by more than
    20 %, the largest relative difference of the two answers where both are certified,
    and how many each leaves uncertified (the pair model hands those to clarabel)."""
    from solver.contact import cases as case_set

    ratios, total_new, total_x, worst, rel = [], 0.0, 0.0, (0.0, ""), 0.0
    uncertified = {"coarse": 0, "from_x": 0}
    for k, case in enumerate(case_set.cases(geometries)):
        coarse = DualExactSolver(case.jaws)
        from_x = DualExactSolver(case.jaws, coarse.length, coarse_elements=0)
        for w in case_set.loads(loads_per_case, seed=k):
            t_n, s_n = _best(lambda w=w, d=coarse: d.solve(-w), repeats)
            t_x, s_x = _best(lambda w=w, d=from_x: d.solve(-w), repeats)
            total_new += t_n
            total_x += t_x
            ratios.append(t_n / t_x)
            if ratios[-1] > worst[0]:
                worst = (ratios[-1], case.name)
            if s_n.certified and s_x.certified:
                rel = max(rel, abs(s_n.force / s_x.force - 1))
            uncertified["coarse"] += not s_n.certified
            uncertified["from_x"] += not s_x.certified
    r = np.array(ratios)
    out = {"solves": len(r), "coarse_total_s": total_new, "from_x_total_s": total_x,
           "median_ratio": float(np.median(r)), "worst_ratio": worst[0],
           "worst_case": worst[1], "slower_by_20pct": int((r > 1.2).sum()),
           "max_rel_difference": rel, "uncertified_coarse": uncertified["coarse"],
           "uncertified_from_x": uncertified["from_x"]}
    report(f"cold starts over the case set ({out['solves']} solves, best of {repeats}): "
           f"coarse model {total_new * 1e3:.0f} ms vs from x̂ {total_x * 1e3:.0f} ms in all "
           f"({total_new / total_x:.2f}x); per solve median {out['median_ratio']:.2f}x, "
           f"worst {worst[0]:.1f}x ({worst[1]}), {out['slower_by_20pct']} slower by > 20 %; "
           f"answers equal to {rel:.0e}; uncertified (to the conic solver) "
           f"{uncertified['coarse']} vs {uncertified['from_x']}")
    return out


def deviation_table(report: Callable[[str], None] = print,
                    n_vertices: int = HULL_VERTICES) -> dict:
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


def accuracy_table(report: Callable[[str], None] = print, loads_per_case: int = 12,
                   seed: int = 0) -> dict:
    """Deviation of the 6DLS routes from the exact model over the broad case set
    (:mod:`solver.contact.cases`: flat, 30/60/90° arcs, sphere cap, V-groove, the HV50
    pairs, μ 0.2/0.5/1.0, mixed force/torque loads): per geometry and overall, the min /
    median / max of (6DLS − exact) / exact for the LP at the paper's 728 vertices, the LP
    at 40 vertices (= the 40-vertex 6-D hull) and the ellipsoid SOCP, and how many loads
    each route UNDER-estimates (an unsafe answer)."""
    from solver.contact import cases

    routes = {"lp728": PAPER_VERTICES, "lp40": 40}
    dev: dict[str, dict[str, list[float]]] = {}
    report(f"6DLS vs exact over the case set ({loads_per_case} loads per geometry and mu; "
           "600 twists per jaw; deviation (6DLS - exact) / exact):")
    for k, case in enumerate(cases.cases()):
        model = SurfacePairModel.build(*case.patches, case.mu, max_edge=None)
        lp40 = SimplexVertexLP(*(jaw_vertices(j.normal_wrench(), ls.shape, 40, i)
                                 for i, (j, ls) in enumerate(zip(model.jaws,
                                                                 model.limit_surfaces,
                                                                 strict=True))),
                               model.length)
        w = cases.loads(loads_per_case, seed=seed + k)
        exact = np.array([r.force for r in model.required_force_results(w)])
        values = {"lp728": model.required_forces(w, "lp"),
                  "lp40": np.array([f for f, _ in lp40.solve_batch(-w)]),
                  "socp": np.array([model.required_force(x, "socp").force for x in w])}
        row = dev.setdefault(case.geometry, {r: [] for r in (*routes, "socp")})
        for r, v in values.items():
            row[r].extend(_rel(v, exact).tolist())
    table: dict = {}
    every = {r: [] for r in (*routes, "socp")}
    report(f"  {'geometry':20s} " + " ".join(f"{r:>27s}" for r in every))
    for geo, row in dev.items():
        table[geo] = {r: _summary(v) for r, v in row.items()}
        for r, v in row.items():
            every[r].extend(v)
        report(f"  {geo:20s} " + " ".join(_fmt_summary(table[geo][r]) for r in every))
    table["all"] = {r: _summary(v) for r, v in every.items()}
    report(f"  {'all':20s} " + " ".join(_fmt_summary(table['all'][r]) for r in every))
    return table


def _summary(v: list[float]) -> dict:
    a = np.asarray(v, float)
    return {"min": float(a.min()), "median": float(np.median(a)), "max": float(a.max()),
            "under": int(np.sum(a < -1e-9)), "n": int(len(a))}


def _fmt_summary(s: dict) -> str:
    return (f"{s['min'] * 100:+6.1f} {s['median'] * 100:+5.1f} {s['max'] * 100:+6.1f}% "
            f"({s['under']:>2d}/{s['n']} low)")
