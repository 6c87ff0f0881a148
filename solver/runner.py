"""``python -m solver run``: solve a scenario and write its result folder atomically."""

from __future__ import annotations

import os
import sys
import time
import warnings as warnings_module
from collections.abc import Callable
from pathlib import Path

from solver.errors import InputError
from solver.governing import pair_summaries, recommendation_status, recommended
from solver.outputs.folder import (
    FolderLock,
    check_is_result_folder,
    check_out_path,
    fault_point,
    write_folder,
)
from solver.outputs.plot_workers import WARM_UP, PlotWorkers
from solver.scenario import load_scenario
from solver.study import StudyResult, run_study

OUTPUT_FILES = ("grasp_forces.csv", "results.json", "report.xlsx")

#: (wall, CPU of this process) time [s] of each stage of the last `run_command` /
#: `write_outputs` in this process, in order (``python -m solver bench run`` reports them)
STAGES: dict[str, tuple[float, float]] = {}
_mark = [0.0, 0.0]
#: the persistent cache's counts of the last `run_command` (:class:`solver.cache.CacheStats`;
#: empty when the cache was off)
CACHE_STATS: list = []


def _stage(name: str | None = None) -> None:
    """End the stage ``name`` now (None: only restart the clocks)."""
    now, cpu = time.perf_counter(), time.process_time()
    if name is not None:
        wall0, cpu0 = STAGES.get(name, (0.0, 0.0))
        STAGES[name] = (wall0 + now - _mark[0], cpu0 + cpu - _mark[1])
    _mark[:] = [now, cpu]


def lock_files(path: Path) -> list[Path]:
    """Lock files that office programs leave beside a document they have open."""
    return [p for p in (path.with_name(f".~lock.{path.name}#"), path.with_name(f"~${path.name}"))
            if p.exists()]


def check_not_open(out: Path) -> None:
    report = out / "report.xlsx"
    locks = lock_files(report)
    if locks:
        raise InputError(f"the report is open in another program (lock file {locks[0].name}); "
                         "close it or pass --force to overwrite it anyway", file=report,
                         field="--out")


def check_output_folder(out: Path | str) -> Path:
    """Refuse an output path that cannot be a writable folder, before any solving.

    Returns it as an absolute path. The folder itself appears only when the results are
    written (`solver.outputs.folder`); its parent is created here.
    """
    out = check_out_path(out)
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a folder", file=out, field="--out")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder: {exc.strerror}", file=out.parent,
                         field="--out") from None
    if not os.access(out.parent, os.W_OK):
        raise InputError("the folder it goes in is not writable", file=out.parent,
                         field="--out")
    if out.is_dir() and not os.access(out, os.W_OK):
        raise InputError("the folder is not writable", file=out, field="--out")
    check_is_result_folder(out)
    return out


def write_outputs(res: StudyResult, out: Path, *, plots: bool = True, selection=None,
                  extra: Callable[[Path], None] | None = None,
                  plotters: PlotWorkers | None = None) -> list[Path]:
    """Write every result file of ``res`` into ``out`` atomically: the folder holds the
    complete old or the complete new result at every instant (`solver.outputs.folder`).
    A second writer of the same folder gets an InputError naming this process.

    ``extra(tmp)`` may write further files (or change ours) in the new folder before it
    is swapped in, so that they appear atomically with the rest. ``plotters``: worker
    processes that draw the PNGs while the other files are written (else drawn here).
    """

    def fill(tmp: Path) -> None:
        from solver.report import write_report
        from solver.results_io import csv_text, provenance, results_json

        _stage("folder set-up")
        if plots and plotters is not None:  # drawn while the files below are written
            from solver.plot_data import plot_data

            drawn = plotters.submitted()  # e.g. by the study as it solved each cable
            plotters.submit([c for c in plot_data(res) if c.name not in drawn])
        (tmp / "grasp_forces.csv").write_text(csv_text(res), encoding="utf-8")
        _stage("grasp_forces.csv")
        fault_point("csv")
        prov = provenance(res)  # one date in all files
        (tmp / "results.json").write_text(results_json(res, selection, prov),
                                          encoding="utf-8")
        _stage("results.json")
        fault_point("json")
        if selection is not None:  # SPEC 7.5 (solver.selection)
            from solver.selection import selection_csv_text

            (tmp / "selection.csv").write_text(selection_csv_text(selection), encoding="utf-8")
            _stage("selection.csv")
        write_report(res, tmp / "report.xlsx", selection=selection, prov=prov)
        _stage("report.xlsx")
        fault_point("report")
        if plots:
            if plotters is not None:
                plotters.wait(tmp / "plots")
                _stage("plots (rest after the files above, drawn by workers)")
            else:
                from solver.plots import write_plots

                write_plots(res, tmp / "plots")
                _stage("plots")
            fault_point("plots")
        if extra is not None:
            extra(tmp)

    _stage()
    written = write_folder(out, fill)
    _stage("fsync + swap")
    return written


def _has_pairs(sc, plug_name: str | None) -> bool:
    plug = None if plug_name is None else sc.plug(plug_name)
    return plug is not None and bool(plug.surface_pairs)


def figure_count(sc) -> int:
    """PNGs a run of ``sc`` writes: one per cable with surface pairs at either end."""
    return sum(_has_pairs(sc, c.plug_a) or _has_pairs(sc, c.plug_b) for c in sc.cables)


def warm_up_shape(sc) -> tuple[int, int]:
    """(gripper panels, waypoints) of the first PNG a run of ``sc`` draws, for the plot
    workers' warm-up figure (:func:`solver.plots.warm_up`); their default shape when the
    count is known only after the study (a wrench table)."""
    for c in sc.cables:
        panels = sum(_has_pairs(sc, c.plug_a if g == "a" else c.plug_b) for g in c.grippers)
        if not panels:
            continue
        if c.trajectory_kind == "automatic":
            return panels, sc.settings.waypoints
        if c.trajectory_kind == "explicit waypoints":
            return panels, len(c.waypoints)
        break
    return WARM_UP


def summary_table(res: StudyResult) -> str:
    """Per cable and gripper: max force per surface pair, its waypoint, mating-only force.

    A maximum or a recommendation that rests on a waypoint outside the model's validity
    (overstretched, not converged, ...) says so on its line, with the reason.
    """
    sums = pair_summaries(res)
    head = f"{'cable':<14} {'gripper':<7} {'pair':<6} {'max [N]':>10} {'at WP':>6} " \
           f"{'mating-only [N]':>16}"
    lines = [head, "-" * len(head)]
    last = None
    for s in sums:
        key = (s.cable, s.gripper)
        if last is not None and key != last:
            lines.append(_recommendation_line(sums, *last))
        last = key
        mark = " *" if s.recommended else ""
        lines.append(f"{s.cable:<14} {s.gripper:<7} {s.surface_pair:<6} {_force(s.max_force)} "
                     f"{s.at:>6} {_force(s.mating_only, 16)}{mark}{_note(s)}")
    if last is not None:
        lines.append(_recommendation_line(sums, *last))
    for cab in res.cables:
        for g, gr in cab.grippers.items():
            if gr.plug is None:
                lines.append(f"{cab.name:<14} {g:<7} (no plug: cable wrenches only)")
            elif not gr.pairs:
                lines.append(f"{cab.name:<14} {g:<7} (plug without surface pairs: cable "
                             "wrenches only)")
    return "\n".join(lines)


def _force(v: float, width: int = 10) -> str:
    if v != v:  # nan: no number to show; the note says why
        return f"{'-':>{width}}"
    if v == float("inf"):
        return f"{'cannot hold':>{width}}"
    return f"{v:>{width}.2f}"


def _note(s) -> str:
    note = ""
    if s.unavailable:
        note += f"  ({s.unavailable} WP without a value)"
    if not s.valid:
        note += f"  [INVALID: {s.status}]"
    others = [w for w in s.invalid if w != s.at]
    if others:
        note += f"  [{len(others)} other WP outside validity]"
    return note


def _recommendation_line(sums, cable: str, gripper: str) -> str:
    rec = recommended(sums, cable, gripper)
    why = recommendation_status(sums, cable, gripper)
    rests = "" if why == "ok" or rec == "-" else f"  (rests on {why}: outside the model's " \
        "validity, do not use without review)"
    return f"{'':<14} {'':<7} recommended: {rec}{rests}"


def _numeric_warnings(caught) -> list[str]:
    """Python warnings of a solve (numpy's RuntimeWarnings, ...), one line per distinct
    message instead of raw multi-line warnings."""
    counts: dict[tuple[str, str], int] = {}
    for w in caught:
        kind = "numerical" if issubclass(w.category, RuntimeWarning) else w.category.__name__
        key = (kind, " ".join(str(w.message).split()))
        counts[key] = counts.get(key, 0) + 1
    return [f"{kind}: {msg} ({n}×) during the solve" for (kind, msg), n in counts.items()]


def invalid_waypoint_warnings(res: StudyResult) -> list[str]:
    """One line per cable and reason: the waypoints whose cable solution is outside the
    model's validity (the CSV's ``status`` column has them row by row)."""
    out = []
    for cab in res.cables:
        by_reason: dict[str, list[str]] = {}
        for k, st in enumerate(cab.status):
            if st != "ok":
                by_reason.setdefault(st, []).append(str(k + 1))
        for why, wps in by_reason.items():
            out.append(f"cable {cab.name!r}: WP {_ranges(wps)}: {why} — the forces there "
                       "are outside the model's validity")
    return out


def _ranges(labels: list[str]) -> str:
    """"1, 3–5" from ["1", "3", "4", "5"]."""
    nums = [int(x) for x in labels]
    parts, start = [], nums[0]
    for a, b in zip(nums, [*nums[1:], None], strict=True):
        if b != a + 1:
            parts.append(f"{start}" if start == a else f"{start}–{a}")
            start = b
    return ", ".join(parts)


def run_command(args, plotters: PlotWorkers) -> int:
    """``python -m solver run``. ``plotters``: the plot workers, started before this
    module was imported and without a warm-up (``solver.cli``); they are told the warm-up
    shape once the scenario is read, or ended when it has no figure."""
    from solver.cache import default_cache
    from solver.validation import resolve_mesh_defaults, validate_geometry

    STAGES.clear()
    _stage()
    check_out_path(args.out)  # a bad --out is refused before anything is read
    sc = load_scenario(args.scenario)
    # the plug facts, checked jaw patches and contact models of earlier runs (solver.cache)
    disk = None if getattr(args, "no_cache", False) else default_cache()
    if disk is not None and _inside(disk.folder, Path(args.out)):
        disk = None  # never in the result folder, which is replaced as a whole
    CACHE_STATS[:] = [] if disk is None else [disk.stats]
    _stage("read scenario")
    # the PNGs' process imports matplotlib while this one checks the geometry (on a core
    # the run leaves idle until the study), then draws each cable's figure as soon as the
    # study has solved that cable
    if figure_count(sc):
        plotters.warm_up(warm_up_shape(sc))
    else:
        plotters.close()
    with plotters:
        _stage("plot worker started")
        sc = resolve_mesh_defaults(sc, disk)
        if getattr(args, "verify", False):  # run --verify = settings.verify (solver.verify)
            from solver.verify import with_verify

            sc = with_verify(sc)
        # bad geometry fails here, before any progress output
        warnings = [*sc.warnings, *validate_geometry(sc, disk)]
        out = check_output_folder(args.out)
        if not args.force:
            check_not_open(out)
        _stage("check geometry")
        t0 = time.perf_counter()
        res, selection, written, numeric = _solve_and_write(args, sc, out, plotters, disk)
    _stage("plot worker ended")
    print(f"{sc.name}: {len(sc.cables)} cable(s), method {res.method}, "
          f"{time.perf_counter() - t0:.2f} s")
    print(summary_table(res))
    for line in [] if selection is None else selection.lines():
        print(line)
    for line in invalid_waypoint_warnings(res):
        print(f"warning: {line}")
    warn = [(c.name, k + 1, s.reason) for c in res.cables for k, s in enumerate(c.rod or [])
            if not s.converged]
    for name, wp, why in warn:
        print(f"warning: {name} WP {wp}: rod solution did not converge: {why}")
    for w in [*warnings, *numeric]:
        print(f"warning: {w}")
    print(f"wrote {len(written)} files into {out}")
    return 0


def _inside(folder: Path, out: Path) -> bool:
    """Whether ``folder`` is ``out`` or inside it."""
    try:
        folder.resolve().relative_to(out.resolve())
    except ValueError:
        return False
    return True


def _import_outputs() -> None:
    """Import what :func:`write_outputs` needs (openpyxl: ~0.2 s), while the study's
    worker thread solves the last cable's grasp forces in compiled code beside it."""
    import solver.report
    import solver.results_io  # noqa: F401


def _solve_and_write(args, sc, out: Path, plotters: PlotWorkers, disk=None):
    """The study of a checked scenario and its result folder: (result, selection, written
    files, warnings of the solve). Each cable's figure goes to ``plotters`` as soon as
    the study has solved the cable; ``disk``: the persistent cache of contact data."""
    from solver.plot_data import cable_plot_data
    from solver.selection.select import prepare_selection, select

    quiet = args.quiet
    last = [0.0]

    def progress(frac: float, msg: str) -> None:
        now = time.perf_counter()
        if quiet or (now - last[0] < 0.2 and frac < 1.0):
            return
        last[0] = now
        print(f"[{100 * frac:5.1f} %] {msg}", file=sys.stderr, flush=True)

    def plot(cab) -> None:
        figure = cable_plot_data(cab)
        if figure is not None:
            plotters.submit([figure])

    chosen = prepare_selection(sc)  # a bad catalogue fails before solving
    with FolderLock(out):
        _stage("selection catalogue")
        with warnings_module.catch_warnings(record=True) as numeric:
            warnings_module.simplefilter("always", RuntimeWarning)
            res = run_study(sc, progress=progress, method=args.method, on_cable=plot,
                            meanwhile=_import_outputs, disk=disk)
        _stage("study")
        selection = None if chosen is None else select(res, *chosen)
        _stage("selection")
        written = write_outputs(res, out, selection=selection, plotters=plotters)
    return res, selection, written, _numeric_warnings(numeric)
