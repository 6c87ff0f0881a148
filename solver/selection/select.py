"""The selection stage (SPEC 7): after a study, check every catalogue model on every
surface pair of every gripper end and recommend the lightest passing one.

``select(study_result, settings, catalogue) -> SelectionResult`` (plain picklable data).
The study's own curves stay at ``settings.friction``; the selection re-evaluates the
required forces with the exact contact model at ``friction_min`` (when given), with the
plug's weight as the study included it (or from the selection's gravity where the study
had none) and its inertia for the robot acceleration (worst of the sampled directions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from solver.errors import InputError
from solver.grippers import Catalogue, GripperModel
from solver.scenario import check_approach
from solver.selection.checks import (
    CHECKS,
    GUIDE_LOADS,
    CheckResult,
    check_model,
    gripper_frame,
    guide_loads,
    pressure_per_newton,
)
from solver.selection.equilibrium import ExactEquilibrium
from solver.selection.evaluate import LoadEvaluator, PairLoadCase
from solver.selection.loads import (
    acceleration_directions,
    inertia_wrenches,
    mesh_center_of_mass,
    weight_wrench,
)
from solver.selection.settings import SelectionSettings

FRICTION_RESOLUTION = 0.005   # bisection on μ: the reported value holds, ≤ this above the limit
OK = "ok"
NOT_VALID = "not valid: "


@dataclass
class PairSelection:
    """Loads of one surface pair at one gripper end, as the selection evaluated them."""

    cable: str
    gripper: str
    plug: str
    surface_pair: str
    friction: float                        # μ used (a cap on each jaw's own μ)
    finger_length: float                   # m
    approach: tuple[float, float, float]   # EC
    labels: list[str]                      # rows: "1" … "N", "N+1*"
    forces: list[float]                    # N per row (worst direction)
    directions: list[tuple[float, float, float] | None]   # governing acceleration direction
    guide: list[list[list[float]]]         # per row, per jaw: [Fz, Mx, My, Mz] (G frame)
    required_force: float                  # F* (N); nan when a row is not available
    governing: str                         # label of the row of F*
    guide_max: dict[str, float]            # max |value| over rows and jaws
    pressure_per_newton: float             # Pa per N of grip force
    invalid: list[str] = field(default_factory=list)   # "WP 5: not converged", …

    @property
    def governing_direction(self) -> tuple[float, float, float] | None:
        if self.governing in self.labels:
            return self.directions[self.labels.index(self.governing)]
        return None


@dataclass
class Candidate:
    """One row of selection.csv."""

    cable: str
    gripper: str
    surface_pair: str
    vendor: str
    model: str
    part_number: str
    mass: float
    required_force: float
    design_force: float
    grip_force: float
    permissible_force: float
    guide_max: dict[str, float]
    passes: bool
    limiting: str
    margins: dict[str, float]
    recommended: bool = False


@dataclass
class Recommendation:
    cable: str
    gripper: str
    candidate: Candidate | None
    reason: str = ""                  # why there is none
    friction_threshold: float | None = None   # smallest μ at which it still holds

    def line(self, safety_factor: float) -> str:
        """The purchasing line of SPEC 7 / issue 12."""
        cable = cable_label(self.cable)
        if self.candidate is None:
            return f"No catalogue model for {cable}, gripper {self.gripper}: {self.reason}"
        c = self.candidate
        part = f" ({c.part_number})" if c.part_number else ""
        m = min(CHECKS, key=lambda k: c.margins[k])
        text = (f"Buy {c.vendor} {c.model}{part} for {cable}, gripper {c.gripper}, "
                f"surface pair {c.surface_pair}: needs {c.required_force:.1f} N per jaw "
                f"(×{safety_factor:g} = {c.design_force:.1f} N), has {c.grip_force:.1f} N; "
                f"limiting margin: {m} {c.margins[m]:.0f} %")
        if self.friction_threshold is not None:
            text += f"; holds down to μ = {self.friction_threshold:.3f}"
        return text


def cable_label(name: str) -> str:
    """``cable X`` (a name that already reads "cable …" is kept as it is)."""
    return name if name.lower().startswith("cable") else f"cable {name}"


@dataclass
class SelectionResult:
    settings: SelectionSettings
    catalogue_files: list[str]
    illustrative: bool
    pairs: list[PairSelection]
    candidates: list[Candidate]
    recommendations: list[Recommendation]
    solves: int = 0

    def lines(self) -> list[str]:
        return [r.line(self.settings.safety_factor) for r in self.recommendations]


# --------------------------------------------------------------------------------------
def select(res, settings: SelectionSettings, catalogue: Catalogue | None = None
           ) -> SelectionResult:
    """Check every catalogue model per (cable, gripper end, surface pair); recommend."""
    if catalogue is None:
        catalogue = Catalogue.from_choice(settings.catalogue, file=settings.file)
    sc = res.scenario
    pairs: list[PairSelection] = []
    cases: dict[tuple[str, str, str], tuple[LoadEvaluator, list[int]]] = {}
    solves = 0
    for cab in res.cables:
        for g, gr in cab.grippers.items():
            if gr.plug is None or not gr.pairs:
                continue
            plug = sc.plug(gr.plug)
            for pf in gr.pairs:
                ps, ev = _evaluate_pair(res, settings, cab, g, gr, plug, pf)
                pairs.append(ps)
                solves += ev.solves
                order = list(np.argsort([-f if math.isfinite(f) else -math.inf
                                         for f in ps.forces]))
                cases[(cab.name, g, pf.surface_pair)] = (ev, order)
    candidates = [c for ps in pairs for c in _candidates(ps, catalogue.models, settings)]
    recs = _recommend(res, candidates)
    for r in recs:
        if r.candidate is not None:
            c = r.candidate
            ev, order = cases[(c.cable, c.gripper, c.surface_pair)]
            ps = next(p for p in pairs if (p.cable, p.gripper, p.surface_pair)
                      == (c.cable, c.gripper, c.surface_pair))
            r.friction_threshold, n = friction_threshold(ev, order, c.grip_force,
                                                         ps.friction)
            solves += n
    return SelectionResult(settings, [str(f) for f in catalogue.files], catalogue.illustrative,
                           pairs, candidates, recs, solves)


def _external_rows(res, settings: SelectionSettings, cab, g: str, gr, plug_name: str
                   ) -> np.ndarray:
    """Waypoints 1…N and N+1* (EC frame) as the study loaded the plug: the cable wrench
    plus the plug's weight where the study included it (``gr.weight_ec``); otherwise the
    weight from the selection's gravity where the plug's pose is known."""
    mating = np.asarray(res.scenario.settings.mating_wrench, float)
    weight = getattr(gr, "weight_ec", None)
    loads = settings.plug(plug_name)
    if weight is None and loads.mass and cab.poses_ec is not None and np.any(settings.gravity):
        com = center_of_mass(res, plug_name, settings)
        weight = np.array([weight_wrench(loads.mass, com, settings.gravity, pose)
                           for pose in cab.poses_ec[g]])
    rows = gr.wrench_ec if weight is None else gr.wrench_ec + weight
    return np.vstack([rows, rows[-1] + mating])


def center_of_mass(res, plug_name: str, settings: SelectionSettings) -> np.ndarray:
    """The plug's centre of mass (EC, m): given (in the selection settings or, filled in
    by the study, in its scenario), else that of its mesh."""
    loads = settings.plug(plug_name)
    plug = res.scenario.plug(plug_name)
    given = loads.center_of_mass if loads.center_of_mass is not None else plug.center_of_mass
    if given is not None:
        return np.asarray(given, float)
    from solver.contact import load_mesh

    return np.asarray(mesh_center_of_mass(load_mesh(plug.mesh, plug.mesh_scale)), float)


def _evaluate_pair(res, settings: SelectionSettings, cab, g: str, gr, plug, pf):
    model = _pair_model(res, plug, pf.surface_pair)
    key = (plug.name, pf.surface_pair)
    where = settings.pair_field(*key)
    geom = settings.pairs.get(key)
    if geom is None:
        raise InputError("missing finger_length: the selection needs it for every surface "
                         "pair", file=settings.file, field=f"{where}.finger_length")
    if not geom.finger_length >= 0:
        raise InputError(f"finger_length must not be negative, got {geom.finger_length!r} m",
                         file=settings.file, field=f"{where}.finger_length")
    approach = None
    if geom.approach is not None:
        approach = np.asarray(geom.approach, float) / np.linalg.norm(geom.approach)
        try:
            check_approach(approach, model.grasp_axis, field=f"{where}.approach")
        except InputError as exc:
            raise exc.with_context(file=settings.file) from None
    frame = gripper_frame(model, geom.finger_length, approach)
    own = max(j.mu for j in model.jaws)
    mu = own if settings.friction_min is None else min(settings.friction_min, own)
    rows = _external_rows(res, settings, cab, g, gr, plug.name)
    labels = cab.labels()
    case = PairLoadCase(rows, labels)
    loads = settings.plug(plug.name)
    if settings.robot_acceleration:
        if not loads.mass:
            raise InputError("missing mass: selection.robot_acceleration needs the plug's "
                             "mass", file=settings.file,
                             field=f"{_plug_field(res, plug.name)}.mass")
        com = center_of_mass(res, plug.name, settings)
        case.directions = acceleration_directions()
        case.inertia_force = loads.mass * settings.robot_acceleration
        case.center_of_mass = com
        case.inertia = inertia_wrenches(loads.mass, settings.robot_acceleration, com,
                                        case.directions)
    ev = LoadEvaluator(ExactEquilibrium.of_model(model, mu), case)
    status = list(getattr(pf, "status", []) or [])
    invalid = []
    forces, dirs, guide = [], [], []
    valid_rows = [k for k in range(len(labels)) if np.all(np.isfinite(rows[k]))]
    case.rows = rows[valid_rows]
    results = dict(zip(valid_rows, ev.worst(), strict=True)) if valid_rows else {}
    case.rows = rows
    for k, lab in enumerate(labels):
        st = status[k] if k < len(status) else OK
        if k not in results:
            invalid.append(f"WP {lab}: no cable wrench ({st if st != OK else 'not available'})")
            forces.append(math.nan)
            dirs.append(None)
            guide.append([[math.nan] * 4] * 2)
            continue
        if st != OK:
            invalid.append(f"WP {lab}: {st}")
        r = results[k]
        forces.append(r.force)
        dirs.append(None if r.direction is None
                    else tuple(float(v) for v in case.directions[r.direction]))
        jl = r.equilibrium.jaw_wrenches
        guide.append(guide_loads(frame, jl).tolist() if np.all(np.isfinite(jl))
                     else [[math.nan] * 4] * 2)
    f = np.asarray(forces, float)
    if np.any(np.isnan(f)):
        fstar, gov = math.nan, ""
    else:
        k = int(np.argmax(f))
        fstar, gov = float(f[k]), labels[k]
    gl = np.abs(np.asarray(guide, float))            # (rows, 2, 4)
    gmax = {n: float(np.max(gl[:, :, i])) if np.all(np.isfinite(gl[:, :, i])) else math.nan
            for i, n in enumerate(GUIDE_LOADS)}
    ps = PairSelection(cab.name, g, plug.name, pf.surface_pair, float(mu), geom.finger_length,
                       tuple(float(v) for v in frame.rotation[:, 2]), labels,
                       [float(v) for v in f], dirs, guide, fstar, gov, gmax,
                       pressure_per_newton(model), invalid)
    return ps, ev


def _plug_field(res, plug_name: str) -> str:
    names = [p.name for p in res.scenario.plugs]
    return f"plugs[{names.index(plug_name)}]" if plug_name in names else "plugs"


def _pair_model(res, plug, pair: str):
    models = res.pair_models
    if (plug.name, pair) in models:
        return models[(plug.name, pair)]
    for k, m in models.items():       # keyed otherwise (e.g. by file identity)
        if isinstance(k, tuple) and len(k) >= 2 and k[0] == plug.name and k[1] == pair:
            return m
    raise KeyError((plug.name, pair))


def _candidates(ps: PairSelection, models: list[GripperModel], settings: SelectionSettings
                ) -> list[Candidate]:
    out = []
    S = settings.safety_factor
    perm_p = settings.plug(ps.plug).permissible_pressure
    perm_force = math.inf if perm_p is None else perm_p / ps.pressure_per_newton
    for gm in models:
        design = S * ps.required_force
        chk: CheckResult = check_model(gm, design, ps.finger_length, ps.guide_max,
                                       ps.pressure_per_newton, perm_p)
        passes = chk.passes
        limiting = chk.limiting()
        if ps.invalid:
            passes = False
            limiting = f"{NOT_VALID}{ps.invalid[0]}" + (
                f" (+{len(ps.invalid) - 1} more)" if len(ps.invalid) > 1 else "")
        out.append(Candidate(ps.cable, ps.gripper, ps.surface_pair, gm.vendor, gm.model,
                             gm.part_number, gm.mass, ps.required_force, design,
                             gm.grip_force_at(ps.finger_length), perm_force,
                             dict(ps.guide_max), passes, limiting,
                             {k: chk.margin(k) for k in CHECKS}))
    return out


def _recommend(res, candidates: list[Candidate]) -> list[Recommendation]:
    """Lightest passing model per (cable, gripper end); ties: lower grip force, lower F*."""
    out = []
    ends = []
    for c in candidates:
        if (c.cable, c.gripper) not in ends:
            ends.append((c.cable, c.gripper))
    for cable, g in ends:
        mine = [c for c in candidates if (c.cable, c.gripper) == (cable, g)]
        ok = [c for c in mine if c.passes]
        if ok:
            best = min(ok, key=lambda c: (c.mass, c.grip_force, c.required_force))
            best.recommended = True
            out.append(Recommendation(cable, g, best))
        else:
            out.append(Recommendation(cable, g, None, _why_none(mine)))
    return out


def _why_none(mine: list[Candidate]) -> str:
    """Why no model is recommended: the waypoints outside the model's validity when every
    pair has some, else the candidate that came closest (best smallest margin)."""
    valid = [c for c in mine if not c.limiting.startswith(NOT_VALID)]
    if not valid:
        return (f"no surface pair has valid results at every waypoint ("
                f"{mine[0].surface_pair}: {mine[0].limiting}); nothing is recommended on "
                "numbers outside the model's validity")

    def score(c: Candidate) -> float:
        vals = [v for v in c.margins.values() if not math.isnan(v)]
        return min(vals) if vals else -math.inf

    best = max(valid, key=score)
    return (f"no model passes every check; closest: {best.vendor} {best.model} on "
            f"{best.surface_pair}, {best.limiting}")


def friction_threshold(ev: LoadEvaluator, order: list[int], grip_force: float,
                       mu_max: float) -> tuple[float, int]:
    """Smallest μ (within FRICTION_RESOLUTION, rounded up) at which the pair still holds
    every row with ``grip_force`` (no safety factor): bisection with the exact model."""
    lo, hi = 0.0, float(mu_max)
    n = 0
    case = ev.case
    jaws, length = ev.eq.jaws, ev.eq.length
    while hi - lo > FRICTION_RESOLUTION:
        mid = 0.5 * (lo + hi)
        trial = LoadEvaluator(ExactEquilibrium(jaws, length, mid), case)
        ok = trial.holds(grip_force, order)
        n += trial.solves
        if ok:
            hi = mid
        else:
            lo = mid
    return hi, n


def prepare_selection(sc) -> tuple[SelectionSettings, Catalogue] | None:
    """Settings and catalogue of a scenario's ``[selection]`` (None without one), read
    before any solving so that a bad catalogue fails at once."""
    from solver.selection.settings import settings_from_scenario

    settings = settings_from_scenario(sc)
    if settings is None:
        return None
    return settings, Catalogue.from_choice(settings.catalogue, file=settings.file)
