"""Search for grasp-force-minimal trajectories, one cable at a time (docs/trajectories.md).

Candidates are `TrajectoryPlan` s of a cable (`solver.optimize.space`). One candidate
evaluation = the cable's trajectory, the rod statics at every waypoint and the required
grasp forces of every surface pair at both grippers, through `solver.study.solve_cable`
with the SOCP on the 6DLS ellipsoids (`SEARCH_METHOD`, the fastest route, within a few
per cent of the exact one) and without the 6DLS companion; the answers reported are
recomputed with the scenario's method by the caller.

Constraints (an infeasible candidate gets `PENALTY` plus its number of bad waypoints):
supply, removal, pre-pose and mating poses unchanged and both grippers synchronised
(by construction of every plan, no delays); total duration ≤ ``max_duration`` × the
original; every waypoint "ok" in `solver.study.waypoint_status` (rod converged, axial
strain below 1 %, no snap-through or branch flag); every force finite.

Objectives (over waypoints 1…N; N+1* is the floor no trajectory can lower):

- ``every-pair`` (default): the ratios peak / floor (N+1*) of every gripper and surface
  pair, combined as their power mean of order `SMOOTH_MAX_ORDER` (a smooth maximum:
  close to the largest ratio, but every pair's excess counts, each relative to what the
  pair needs anyway);
- ``peak``: the largest required force of any gripper and surface pair, N;
- ``best-pair``: per gripper the smallest peak over its surface pairs, the larger of
  the two grippers', N (the pair a designer would choose).

``peak`` and ``best-pair`` are multiplied by ``1 + TIE_BREAK · mean(peak / floor)`` so
that, where the primary value is stuck at a floor, the other pairs still get lower.

Budget: ``evaluations`` candidates per cable whose rod was solved; candidates refused
before the rod (duration over the limit, invalid plan) cost a few milliseconds and count
only towards a cap of `CHEAP_FACTOR` × ``evaluations``.

Method: a global stage — the original trajectory, the relaxed generator with a few
blend exponents (`EXPONENTS`) and a scrambled Halton sample (`scipy.stats.qmc`) over the unit box of
both kinds — then a local stage, Nelder–Mead (adaptive coefficients) from the best
feasible point in its kind. Evaluations run through the sweep executor
(`ex.map(fn, items, progress, cancel)`): the whole global stage at once, then one
Nelder–Mead step of every cable per round.
"""

from __future__ import annotations

import dataclasses
import math
import uuid
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass, field

import numpy as np

from solver.errors import Cancelled, InputError, SolveError
from solver.optimize import space
from solver.scenario import Cable
from solver.study import OK, CablePlan, Prepared, cci_in_ec, clamp_poses, solve_cable
from solver.trajectory import CableGeometry, TrajectoryPlan, automatic_trajectory

OBJECTIVES: tuple[str, ...] = ("every-pair", "peak", "best-pair")
SEARCH_METHOD = "socp"
PENALTY = 1e9
TIE_BREAK = 0.01
SMOOTH_MAX_ORDER = 8
CHEAP_FACTOR = 3
EXPONENTS = (1.0, 2.0, 3.0, 5.0, 8.0)  # relaxed-generator blends always tried in the global stage


@dataclass(frozen=True)
class OptimizeOptions:
    """objective: one of OBJECTIVES. max_duration: duration limit as a multiple of the
    original. evaluations: candidate budget per cable (global + local). samples: quasi-random
    points per cable in the global stage. seed: of the Halton scrambling."""

    objective: str = "every-pair"
    max_duration: float = 1.3
    evaluations: int = 50
    samples: int = 12
    seed: int = 1

    def check(self) -> None:
        if self.objective not in OBJECTIVES:
            raise InputError(f"must be one of {', '.join(OBJECTIVES)}, got {self.objective!r}",
                             field="--objective")
        if not (math.isfinite(self.max_duration) and self.max_duration >= 1.0):
            raise InputError(f"must be a number ≥ 1, got {self.max_duration!r}",
                             field="--max-duration")
        if self.samples < 0:
            raise InputError(f"must be ≥ 0, got {self.samples}", field="--samples")
        if self.evaluations < len(EXPONENTS) + self.samples + 1:
            raise InputError(f"must be at least {len(EXPONENTS) + self.samples + 1} (the "
                             f"global stage), got {self.evaluations}", field="--evaluations")


@dataclass(frozen=True)
class Context:
    """Everything a worker needs (pickles): the prepared study and the limits."""

    prepared: Prepared
    objective: str
    max_duration_s: dict[str, float]  # per cable
    token: str = field(default_factory=lambda: uuid.uuid4().hex)


@dataclass(frozen=True)
class Candidate:
    """One evaluation to make. x: unit point (None for the original trajectory)."""

    context: Context
    cable: str
    plan: TrajectoryPlan
    delays: tuple = ()
    x: np.ndarray | None = None
    stage: str = "global"


@dataclass
class Evaluation:
    """The result of one candidate. peaks/floors: per (gripper, pair), N, search method."""

    cable: str
    stage: str
    kind: str
    x: np.ndarray | None
    plan: TrajectoryPlan
    objective: float
    feasible: bool
    reason: str = ""
    duration_s: float = math.nan
    peaks: dict[tuple[str, str], float] = field(default_factory=dict)
    floors: dict[tuple[str, str], float] = field(default_factory=dict)
    index: int = 0  # evaluation number of its cable, 1-based (set by the driver)
    solved: bool = False  # the rod was solved (False: refused before, a few ms)


# ------------------------------------------------------------------------------ one candidate
def cable_of(prepared: Prepared, name: str) -> Cable:
    for c in prepared.scenario.cables:
        if c.name == name:
            return c
    raise KeyError(name)


def cable_plan(prepared: Prepared, cable: Cable) -> CablePlan:
    """Trajectory, EC poses and clamp poses of an automatic cable under its own plan."""
    sc = prepared.scenario
    geo = CableGeometry(cable.length, cci_in_ec(sc.plug(cable.plug_a)),
                        cci_in_ec(sc.plug(cable.plug_b)))
    traj = automatic_trajectory(cable.end_a.motion(), cable.end_b.motion(), sc.settings.waypoints,
                                sc.settings.motion.settings(), cable.delays,
                                plan=cable.trajectory, geometry=geo)
    poses = {"a": list(traj.poses_a), "b": list(traj.poses_b)}
    return CablePlan(cable, traj, poses, clamp_poses(sc, cable, poses))


def pair_extremes(res) -> tuple[dict, dict]:
    """Per (gripper, pair): the largest force over WPs 1…N and the N+1* force (N)."""
    peaks, floors = {}, {}
    for g, gr in res.grippers.items():
        for pf in gr.pairs:
            n = len(pf.forces) - 1
            peaks[(g, pf.surface_pair)] = float(np.max(pf.forces[:n]))
            floors[(g, pf.surface_pair)] = float(pf.forces[n])
    return peaks, floors


def objective_value(peaks: dict, floors: dict, objective: str) -> float:
    """The objective (see the module docstring) from per-(gripper, pair) peaks and floors."""
    ratios = [peaks[k] / floors[k] if floors[k] > 0 else 1.0 for k in peaks]
    if objective == "peak":
        primary = max(peaks.values())
    elif objective == "best-pair":
        grippers = sorted({g for g, _ in peaks})
        primary = max(min(v for (g, _), v in peaks.items() if g == gg) for gg in grippers)
    else:  # every-pair
        r = np.asarray(ratios, dtype=float)
        return float(np.mean(r ** SMOOTH_MAX_ORDER) ** (1.0 / SMOOTH_MAX_ORDER))
    return primary * (1.0 + TIE_BREAK * float(np.mean(ratios)))


def evaluate(c: Candidate) -> Evaluation:
    """Evaluate one candidate (module level: runs in worker processes)."""
    prep = c.context.prepared
    base = cable_of(prep, c.cable)
    cab = dataclasses.replace(base, trajectory=c.plan, delays=tuple(c.delays))
    ev = Evaluation(c.cable, c.stage, c.plan.kind, c.x, c.plan, PENALTY, False)
    try:
        plan = cable_plan(prep, cab)
    except InputError as exc:
        ev.reason = f"trajectory: {exc.reason}"
        return ev
    ev.duration_s = plan.trajectory.duration
    limit = c.context.max_duration_s[c.cable]
    if ev.duration_s > limit * (1 + 1e-12):
        ev.reason = f"duration {ev.duration_s:.3f} s > {limit:.3f} s"
        ev.objective = PENALTY * (1 + ev.duration_s / limit)
        return ev
    one = Prepared(prep.scenario, SEARCH_METHOD, {c.cable: plan}, prep.pair_models)
    ev.solved = True
    try:
        res = solve_cable(one, c.cable, method=SEARCH_METHOD, six_dls=False)
    except SolveError as exc:
        ev.reason = exc.one_line()
        return ev
    bad = [k + 1 for k, st in enumerate(res.status) if st != OK]
    if bad:
        ev.reason = f"WP {bad[0]}: {res.status[bad[0] - 1]}" + (
            f" (and {len(bad) - 1} more)" if len(bad) > 1 else "")
        ev.objective = PENALTY * (1 + len(bad))
        return ev
    ev.peaks, ev.floors = pair_extremes(res)
    values = list(ev.peaks.values()) + list(ev.floors.values())
    if not values or not all(math.isfinite(v) for v in values):
        ev.reason = "cannot hold at some waypoint" if values else "no surface pairs"
        return ev
    ev.objective = objective_value(ev.peaks, ev.floors, c.context.objective)
    ev.feasible = True
    return ev


# ------------------------------------------------------------------------------ Nelder–Mead
def nelder_mead(x0: np.ndarray, f0: float, step: float = 0.15, xtol: float = 1e-3,
                ftol: float = 1e-4) -> Generator[np.ndarray, float, None]:
    """Nelder–Mead on the unit box as an ask/tell generator: it yields points, the caller
    sends their values back. Adaptive coefficients (Gao & Han 2012); points are clipped
    into [0, 1]^d. Stops when the simplex is smaller than xtol and its values agree to
    ftol (relative), or when the caller stops sending."""
    d = len(x0)
    a, g, r, s = 1.0, 1.0 + 2.0 / d, 0.75 - 1.0 / (2 * d), 1.0 - 1.0 / d
    pts = [np.asarray(x0, float)]
    vals = [float(f0)]
    for i in range(d):
        x = pts[0].copy()
        x[i] = x[i] + step if x[i] + step <= 1.0 else x[i] - step
        pts.append(x)
        vals.append((yield x))
    while True:
        order = np.argsort(vals, kind="stable")
        pts = [pts[i] for i in order]
        vals = [vals[i] for i in order]
        size = max(np.max(np.abs(p - pts[0])) for p in pts[1:])
        if size < xtol and vals[-1] - vals[0] <= ftol * max(abs(vals[0]), 1e-12):
            return
        c = np.mean(pts[:-1], axis=0)
        xr = np.clip(c + a * (c - pts[-1]), 0.0, 1.0)
        fr = yield xr
        if fr < vals[0]:
            xe = np.clip(c + g * (xr - c), 0.0, 1.0)
            fe = yield xe
            pts[-1], vals[-1] = (xe, fe) if fe < fr else (xr, fr)
        elif fr < vals[-2]:
            pts[-1], vals[-1] = xr, fr
        else:
            outside = fr < vals[-1]
            xc = np.clip(c + r * ((xr if outside else pts[-1]) - c), 0.0, 1.0)
            fc = yield xc
            if fc < (fr if outside else vals[-1]):
                pts[-1], vals[-1] = xc, fc
            else:
                for i in range(1, d + 1):
                    pts[i] = pts[0] + s * (pts[i] - pts[0])
                    vals[i] = yield pts[i]


# ------------------------------------------------------------------------------ driver
ProgressFn = Callable[[float, str], None]


@dataclass
class CableSearch:
    """The search of one cable: every evaluation in order, the best feasible one."""

    cable: str
    original: Evaluation | None = None
    history: list[Evaluation] = field(default_factory=list)

    def add(self, ev: Evaluation) -> None:
        ev.index = len(self.history) + 1
        self.history.append(ev)
        if ev.stage == "original":
            self.original = ev

    @property
    def solved(self) -> int:
        """Evaluations that solved the rod (not refused before it)."""
        return sum(1 for e in self.history if e.solved)

    @property
    def best(self) -> Evaluation:
        feas = [e for e in self.history if e.feasible]
        pool = feas or self.history
        return min(pool, key=lambda e: e.objective)


def global_candidates(ctx: Context, cable: Cable, opts: OptimizeOptions) -> list[Candidate]:
    """The original trajectory, the relaxed generator at a few blends, a Halton sample."""
    from scipy.stats import qmc

    out = [Candidate(ctx, cable.name, cable.trajectory, cable.delays, None, "original")]
    for k in EXPONENTS:
        plan = TrajectoryPlan("relaxed", relax_exponent=k)
        out.append(Candidate(ctx, cable.name, plan, (), space.point_from_plan(plan)))
    if opts.samples:
        sob = qmc.Halton(space.DIM, scramble=True, seed=opts.seed).random(opts.samples)
        for i, x in enumerate(sob):
            kind = "straight" if i % 4 == 3 else "relaxed"
            out.append(Candidate(ctx, cable.name, space.plan_from_point(x, kind), (), x))
    return out


def search(prepared: Prepared, cables: Sequence[Cable], opts: OptimizeOptions, executor,
           max_duration_s: dict[str, float], progress: ProgressFn | None = None,
           cancel: Callable[[], bool] | None = None) -> dict[str, CableSearch]:
    """Optimise the plans of ``cables`` (automatic trajectories) of a prepared study."""
    opts.check()
    ctx = Context(prepared, opts.objective, dict(max_duration_s))
    out = {c.name: CableSearch(c.name) for c in cables}
    total = opts.evaluations * len(cables)
    done = [0]

    def run(cands: list[Candidate]) -> list[Evaluation]:
        res: list[Evaluation | None] = [None] * len(cands)
        for i, ev in executor.map(evaluate, cands, cancel=cancel):
            res[i] = ev
        for ev in res:
            out[ev.cable].add(ev)
        done[0] += len(cands)
        if progress is not None:
            best = {n: s.best.objective for n, s in out.items() if s.history}
            progress(min(done[0] / total, 1.0), "best so far: " + ", ".join(
                f"{n} {v:.4g}" for n, v in best.items()))
        return res

    if cancel is not None and cancel():
        raise Cancelled()
    run([c for cab in cables for c in global_candidates(ctx, cab, opts)])
    # local stage: one Nelder–Mead per cable from its best feasible point of the global stage
    gens: dict[str, tuple[Generator, str, np.ndarray]] = {}
    for cab in cables:
        s = out[cab.name]
        starts = [e for e in s.history if e.x is not None and e.feasible] or \
                 [e for e in s.history if e.x is not None]
        best = min(starts, key=lambda e: e.objective)
        gen = nelder_mead(best.x, best.objective)
        gens[cab.name] = (gen, best.kind, next(gen))
    while gens:
        if cancel is not None and cancel():
            raise Cancelled()
        names = [n for n in gens if out[n].solved < opts.evaluations
                 and len(out[n].history) < CHEAP_FACTOR * opts.evaluations]
        for n in [n for n in gens if n not in names]:
            gens.pop(n)[0].close()
        if not names:
            break
        cands = [Candidate(ctx, n, space.plan_from_point(gens[n][2], gens[n][1]), (),
                           gens[n][2], "local") for n in names]
        for n, ev in zip(names, run(cands), strict=True):
            gen, kind, _ = gens[n]
            try:
                gens[n] = (gen, kind, gen.send(ev.objective))
            except StopIteration:
                gens.pop(n)
    return out
