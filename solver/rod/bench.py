"""Rod solver benchmark: U-bend path, Newton vs an L-BFGS baseline on the same energy.

``run()`` drives a straight cable (L = 0.5 m, EA = 1e7 N, EI = 1 N*m^2, rho_L = 0.3 kg/m,
gravity on) into a 180 deg U over 20 waypoints and reports the median wall time per
waypoint after the first (warm-up) waypoints, Newton iterations per waypoint, and the same
waypoints solved by scipy L-BFGS-B on the same reduced energy (positions eliminated
exactly, frames parametrised by body rotation vectors from the same warm start).

``convergence()`` measures the observed order of the element count on given clamp paths
(``python -m solver bench rod`` runs it on the reference study's cables, see
``solver.bench.bench_rod_convergence``): the path solved at N = 25, 50, ..., 400
elements, the largest wrench change between N and 2N over the waypoints and both ends
(successive differences: for an error C h^p they fall by 2^p per doubling without needing
an exact reference), and the order p = log2(Δ_N / Δ_2N).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from . import energy as en
from .geometry import expm, jl
from .model import Discretization, RodProperties
from .newton import newton
from .path import PathOptions, solve_path
from .predictor import tangent_predictor
from .problem import Clamps, RodState

PROPS = RodProperties(EA=1e7, EI1=1.0, EI2=1.0, GJ=0.77, rho_L=0.3, length=0.5)
GRAVITY = np.array([0.0, 0.0, -9.81])
WAYPOINTS = 20
WARMUP = 4


def ubend_path(k: int = WAYPOINTS, length: float = PROPS.length):
    """End A fixed (d3 = +z); end B swung over +x into a U with end distance 0.4 L."""
    a, b = [], []
    for i in range(k + 1):
        w = i / k
        a.append((np.zeros(3), np.eye(3)))
        b.append(((1 - w) * np.array([0.0, 0.0, length]) + w * np.array([0.4 * length, 0, 0]),
                  expm(np.array([0.0, np.pi * w, 0.0]))))
    return a, b


def _lbfgs_solve(disc: Discretization, clamps: Clamps, loads: np.ndarray, frames0: np.ndarray,
                 gtol: float) -> tuple[np.ndarray, int]:
    """Baseline: L-BFGS-B over body rotation vectors of the free frames."""
    free = slice(1, -1)
    k = disc.n - 1

    def frames(z: np.ndarray) -> np.ndarray:
        r = frames0.copy()
        r[free] = frames0[free] @ expm(z.reshape(k, 3))
        return r

    def fun(z: np.ndarray) -> tuple[float, np.ndarray]:
        r = frames(z)
        try:
            x, _, sig = en.eliminate_positions(disc, r, clamps.p_a, clamps.p_b, loads)
        except en.GeometryError:
            return 1e30, np.zeros_like(z)
        e = en.total_energy(disc, r, x, loads)
        _, g_w, _ = en.gradient(disc, r, x, loads, sig)
        # chain rule through R exp(z): dE/dz = J_r(z)^T g_body, J_r(z) = J_l(-z)
        jr = jl(-z.reshape(k, 3))
        gz = np.einsum("eji,ej->ei", jr, g_w[free])
        return e, gz.ravel()

    out = minimize(fun, np.zeros(3 * k), jac=True, method="L-BFGS-B",
                   options={"maxiter": 200000, "maxfun": 400000, "gtol": gtol, "ftol": 0.0,
                            "maxcor": 20})
    return frames(out.x), int(out.nit)


def _baseline(n: int, states: list[RodState], a, b, start: int, count: int
              ) -> tuple[float, float]:
    """Median time and iterations of L-BFGS per waypoint, warm started like the Newton."""
    disc = Discretization.build(PROPS, n)
    loads = disc.node_loads(GRAVITY)
    times, its = [], []
    for k in range(start, start + count):
        old = Clamps(a[k - 1][0], a[k - 1][1], b[k - 1][0], b[k - 1][1])
        new = Clamps(a[k][0], a[k][1], b[k][0], b[k][1])
        tol = 1e-7 * disc.moment_scale
        t0 = time.perf_counter()
        guess, _ = tangent_predictor(disc, loads, states[k - 1], None, old, new)
        frames, nit = _lbfgs_solve(disc, new, loads, guess, tol)
        times.append(time.perf_counter() - t0)
        its.append(nit)
        check = newton(disc, new, loads, frames)   # agreement with the Newton answer
        if not check.converged:
            raise RuntimeError("baseline state not near an equilibrium")
    return float(np.median(times)), float(np.median(its))


#: issue 11's rod goal: CPU time per steady waypoint of the U-bend at GOAL_ELEMENTS
#: elements, checks on (ms)
GOAL_MS, GOAL_ELEMENTS = 2.0, 100


def run(report: Callable[[str], None] = print,
        sizes: tuple[int, ...] = (25, 50, 100, 200, 400),
        baseline_sizes: tuple[int, ...] = (25, 50, 100), baseline_waypoints: int = 3,
        speed: Callable[[], float] | None = None) -> dict:
    """Run the benchmark; returns a dict of the figures (also reported line by line).
    ``speed``: the caller's measure of this machine's speed (s of a pure-Python 1e7 loop,
    ``solver.bench.python_speed``), reported beside the goal figure if given."""
    a, b = ubend_path()
    results: dict = {"path": f"U-bend, {WAYPOINTS} waypoints, warm-up {WARMUP}", "sizes": {}}
    report(f"rod benchmark: {results['path']}; EA={PROPS.EA:g} N, EI={PROPS.EI1:g} N*m^2, "
           f"L={PROPS.length:g} m, gravity on")
    for n in sizes:
        t_wp: list[float] = []
        last = [time.perf_counter()]

        def progress(done: int, total: int, t_wp=t_wp, last=last) -> None:
            now = time.perf_counter()
            t_wp.append(now - last[0])
            last[0] = now

        t0 = time.perf_counter()
        sols = solve_path(PROPS, n, a, b, GRAVITY, progress=progress, options=PathOptions())
        total = time.perf_counter() - t0
        ok = all(s.converged for s in sols)
        steady = t_wp[WARMUP:]
        iters = [s.iterations for s in sols[WARMUP:]]
        entry = {"median_ms_per_waypoint": 1e3 * float(np.median(steady)),
                 "median_newton_iterations": float(np.median(iters)),
                 "total_s": total, "all_converged": ok,
                 "first_waypoint_iterations": sols[1].iterations}
        if n in baseline_sizes:
            states = [RodState(s.node_frames, s.centerline) for s in sols]
            t_b, it_b = _baseline(n, states, a, b, WARMUP, baseline_waypoints)
            entry["baseline_ms_per_waypoint"] = 1e3 * t_b
            entry["baseline_iterations"] = it_b
            entry["speedup"] = t_b / float(np.median(steady))
        results["sizes"][n] = entry
        line = (f"  N={n:4d}: {entry['median_ms_per_waypoint']:8.2f} ms/waypoint, "
                f"{entry['median_newton_iterations']:.0f} Newton it/waypoint, "
                f"total {total:.2f} s, converged={ok}")
        if "speedup" in entry:
            line += (f"; L-BFGS baseline {entry['baseline_ms_per_waypoint']:.1f} ms "
                     f"({entry['baseline_iterations']:.0f} it, {baseline_waypoints} waypoints)"
                     f" -> {entry['speedup']:.1f}x")
        report(line)
    report("cost of the issue-17 path checks on this smooth path (PathOptions(checks=False) "
           "vs on, alternated, CPU time, best of 5):")
    results["checks_cost"] = checks_cost(report)
    results["goal"] = goal(results["checks_cost"], report, speed)
    return results


def goal(cost: dict, report: Callable[[str], None] = print,
         speed: Callable[[], float] | None = None) -> dict:
    """Issue 11's rod goal against the figures of :func:`checks_cost` (CPU time per
    steady waypoint with the checks on, best of its repeats), with the load average and,
    if ``speed`` is given, the machine's loop time (this machine is shared and noisy)."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    loop = speed() if speed is not None else float("nan")
    ms = cost[GOAL_ELEMENTS]["ms_per_waypoint_checks"] if GOAL_ELEMENTS in cost else math.nan
    met = ms <= GOAL_MS
    per_n = ", ".join(f"N={n}: {c['ms_per_waypoint_checks']:.2f}" for n, c in cost.items())
    report(f"issue 11 rod goal: <= {GOAL_MS:g} ms CPU per waypoint at N={GOAL_ELEMENTS} "
           f"(U-bend, checks on): {ms:.2f} ms -> {'met' if met else 'NOT met'} "
           f"({per_n} ms; load average {load:.2f}"
           + (f", pure-Python 1e7 loop {loop:.2f} s" if speed is not None else "") + ")")
    return {"goal_ms": GOAL_MS, "elements": GOAL_ELEMENTS, "ms_per_waypoint": ms,
            "met": met, "load_average": load, "python_loop_1e7_s": loop}


def _cpu_per_waypoint(n: int, options: PathOptions) -> tuple[float, list]:
    """Median CPU time (s) per steady waypoint of the U-bend at ``n`` elements (after
    :data:`WARMUP`), and the solutions."""
    a, b = ubend_path()
    t_wp: list[float] = []
    last = [time.process_time()]

    def progress(done: int, total: int) -> None:
        now = time.process_time()
        t_wp.append(now - last[0])
        last[0] = now

    sols = solve_path(PROPS, n, a, b, GRAVITY, progress=progress, options=options)
    return float(np.median(t_wp[WARMUP:])), sols


def checks_cost(report: Callable[[str], None] = print, sizes: tuple[int, ...] = (25, 100, 400),
                repeats: int = 5) -> dict:
    """Cost of issue 17's per-sub-step path checks on a smooth path (the U-bend: no
    restart, no bifurcation): the same path with ``PathOptions(checks=False)`` and with
    the checks on, alternated in this process, CPU time per steady waypoint (median over
    the waypoints, best of ``repeats``). Also checks that both give the same wrenches
    (on a smooth path the checks only look)."""
    out: dict = {}
    for n in sizes:
        best = {True: math.inf, False: math.inf}
        same = True
        for _ in range(repeats):
            wrenches = {}
            for checks in (False, True):
                t, sols = _cpu_per_waypoint(n, PathOptions(checks=checks))
                best[checks] = min(best[checks], t)
                wrenches[checks] = np.array([s.wrench_a for s in sols])
            same = same and bool(np.array_equal(wrenches[True], wrenches[False]))
        ratio = best[True] / best[False]
        out[n] = {"ms_per_waypoint_checks": 1e3 * best[True],
                  "ms_per_waypoint_no_checks": 1e3 * best[False], "ratio": ratio,
                  "same_wrenches": same}
        report(f"  N={n:4d}: checks on {1e3 * best[True]:7.2f} ms CPU/waypoint, off "
               f"{1e3 * best[False]:7.2f} ms -> ratio {ratio:.3f}; same wrenches: {same}")
    return out


def observed_orders(changes: Sequence[float], refinement: float = 2.0) -> list[float]:
    """Observed orders p_i = log(Δ_i / Δ_{i+1}) / log(refinement) of a sequence of
    changes Δ_i at element counts growing by ``refinement`` per step (NaN where a change
    is not positive and finite)."""
    out = []
    for c0, c1 in zip(changes[:-1], changes[1:], strict=True):
        ok = all(math.isfinite(c) and c > 0.0 for c in (c0, c1))
        out.append(math.log(c0 / c1) / math.log(refinement) if ok else float("nan"))
    return out


@dataclass
class Convergence:
    """Element-count study of one clamp path.

    ``sizes``: element counts (each 2x the previous); ``change[i]``: largest wrench change
    between ``sizes[i]`` and ``sizes[i+1]`` over waypoints and clamped ends (the caller's
    measure, dimensionless); ``to_finest[i]``: the same against the finest solve;
    ``orders[i]`` = log2(change[i] / change[i+1]); ``cpu_s[i]``: CPU time of the solve at
    ``sizes[i]``; ``statuses[i]``: the waypoint statuses other than "ok" of that solve.
    """

    sizes: tuple[int, ...]
    change: list[float]
    to_finest: list[float]
    orders: list[float]
    cpu_s: list[float]
    statuses: list[list[str]] = field(default_factory=list)


def convergence(props: RodProperties, clamps_a: list, clamps_b: list | None,
                gravity: np.ndarray, measure: Callable[[np.ndarray, np.ndarray], float],
                sizes: tuple[int, ...] = (25, 50, 100, 200, 400),
                waypoints: int | None = None) -> Convergence:
    """Solve the clamp path (``solve_path`` lists, end B None = free) at every element
    count in ``sizes`` (each twice the previous) and measure the wrench changes with
    ``measure(w, w_fine)`` (wrenches [F (N), T (N*m)] on the clamp, world components);
    ``waypoints`` caps the path to its first waypoints (cheaper; None: all)."""
    if any(b != 2 * a for a, b in zip(sizes[:-1], sizes[1:], strict=True)):
        raise ValueError(f"sizes must double at each step, got {sizes}")
    k = len(clamps_a) if waypoints is None else min(waypoints, len(clamps_a))
    ca = clamps_a[:k]
    cb = None if clamps_b is None else clamps_b[:k]
    ends = ("a",) if cb is None else ("a", "b")
    sols, cpu = [], []
    for n in sizes:
        c0 = time.process_time()
        sols.append(solve_path(props, n, ca, cb, gravity))
        cpu.append(time.process_time() - c0)

    def worst(coarse: list, fine: list) -> float:
        vals = [measure(getattr(c, f"wrench_{g}"), getattr(f, f"wrench_{g}"))
                for c, f in zip(coarse, fine, strict=True) for g in ends]
        return max(vals) if all(math.isfinite(v) for v in vals) else float("nan")

    change = [worst(c, f) for c, f in zip(sols[:-1], sols[1:], strict=True)]
    to_finest = [worst(c, sols[-1]) for c in sols[:-1]]
    statuses = [[s.status if f"WP {i + 1}" in s.status else f"WP {i + 1}: {s.status}"
                 for i, s in enumerate(ss) if s.status != "ok"] for ss in sols]
    return Convergence(tuple(sizes), change, to_finest, observed_orders(change), cpu,
                       statuses)


def report_convergence(name: str, conv: Convergence, report: Callable[[str], None] = print
                       ) -> None:
    """The table of one :class:`Convergence`: one line per N."""
    report(f"  {name}: N -> 2N wrench change, order p = log2(change_N / change_2N), "
           f"change to N={conv.sizes[-1]}, CPU s of the solve at N")
    for i, n in enumerate(conv.sizes[:-1]):
        p = f"{conv.orders[i]:5.2f}" if i < len(conv.orders) else "    -"
        report(f"    N={n:4d}: {conv.change[i]:9.3e}  p={p}  to N={conv.sizes[-1]}: "
               f"{conv.to_finest[i]:9.3e}  CPU {conv.cpu_s[i]:5.2f} s")
    report(f"    N={conv.sizes[-1]:4d}: (reference){'':37}CPU {conv.cpu_s[-1]:5.2f} s")
    flagged = [f"N={n}: " + "; ".join(st) for n, st in zip(conv.sizes, conv.statuses,
                                                           strict=True) if st]
    for line in flagged:
        report(f"    flagged {line}")


if __name__ == "__main__":
    run()
