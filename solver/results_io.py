"""Result files for scripts (SPEC section 5): ``grasp_forces.csv`` and ``results.json``."""

from __future__ import annotations

import csv
import io
import json
import platform
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from solver import __version__
from solver.formats import csv_number as fmt
from solver.formats import json_number as _num
from solver.scenario import scenario_to_dict
from solver.study import CableResult, StudyResult, input_hashes

CSV_HEADER = ["cable", "gripper", "surface_pair", "waypoint", "time_s", "Fx_N", "Fy_N", "Fz_N",
              "Tx_Nm", "Ty_Nm", "Tz_Nm", "required_force_N", "status"]


def force_rows(res: StudyResult) -> list[list[str]]:
    """The tidy rows of grasp_forces.csv (without header)."""
    rows: list[list[str]] = []
    for cab in res.cables:
        labels = cab.labels()
        n = cab.n_waypoints
        for g, gr in cab.grippers.items():
            times = cab.times
            if gr.plug is None or not gr.pairs:  # no plug, or a plug without surface pairs
                for k in range(n):
                    t = None if times is None else times[k]
                    rows.append([cab.name, g, "-", labels[k], fmt(t),
                                 *map(fmt, gr.wrench_cci[k]), "", cab.status_of(labels[k])])
                continue
            for pf in gr.pairs:
                for k in range(n + 1):
                    w = gr.wrench_cci[k] if k < n else gr.wrench_cci[n - 1] + gr.mating_cci
                    t = None if times is None else times[min(k, n - 1)]
                    rows.append([cab.name, g, pf.surface_pair, labels[k], fmt(t), *map(fmt, w),
                                 fmt(pf.forces[k]), _pair_status(pf, cab, k)])
                rows.append([cab.name, g, pf.surface_pair, "mating-only", "",
                             *map(fmt, gr.mating_cci), fmt(pf.mating_only),
                             _pair_status(pf, cab, n + 1)])
    return rows


def _pair_status(pf, cab: CableResult, k: int) -> str:
    """Row k (0..N-1 waypoints, N = N+1*, N+1 = mating-only) of a pair: ``ok`` or why not."""
    if pf.status:
        return pf.status[k]
    return "ok" if k > cab.n_waypoints else cab.status_of(cab.labels()[k])


def csv_text(res: StudyResult) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_HEADER)
    w.writerows(force_rows(res))
    return buf.getvalue()


def _arr(a, digits: int | None = None):
    """Nested lists of JSON numbers (:func:`solver.formats.json_number` per element)."""
    a = np.asarray(a, float)
    if digits is not None:
        a = np.round(a, digits)
    if np.isfinite(a).all():  # the common case at numpy speed: the same floats
        return a.tolist()
    return [_arr(r) for r in a] if a.ndim > 1 else [_num(v) for v in a]


def provenance(res: StudyResult) -> dict:
    """Program and library versions, and the SHA-256 of the input files (taken when the
    study was prepared, keyed by their path relative to the scenario's folder)."""
    files = dict(res.inputs) or input_hashes(res.scenario)
    import numpy
    import scipy

    return {"program": "cablegrasp", "version": __version__,
            "date": datetime.now(UTC).isoformat(timespec="seconds"),
            "python": platform.python_version(), "numpy": numpy.__version__,
            "scipy": scipy.__version__, "trimesh": _trimesh_version(),
            "sha256": files}


def _trimesh_version() -> str:
    """trimesh's version without importing it (trimesh takes its ``__version__`` from the
    same package metadata): a run whose contact data came from the persistent cache
    (solver/cache.py) has not imported it, and the import costs ~1 s of CPU on the 2-core
    benchmark machine."""
    from importlib.metadata import version

    return version("trimesh")


def _cable_json(cab: CableResult, res: StudyResult) -> dict:
    d: dict = {"name": cab.name, "trajectory": cab.kind, "waypoints": cab.n_waypoints,
               "labels": cab.labels(),
               "status": list(cab.status),
               "time_s": None if cab.times is None else _arr(cab.times)}
    if cab.trajectory is not None:
        d["phase_durations_s"] = [float(x) for x in cab.trajectory.phase_times]
    if cab.poses_ec is not None:
        d["ec_poses_world"] = {g: [{"position": _arr(p.position), "quat_wxyz": _arr(
            p.quat_wxyz())} for p in poses] for g, poses in cab.poses_ec.items()}
    if cab.rod is not None:
        d["rod"] = [{
            "waypoint": k + 1, "converged": bool(s.converged), "reason": s.reason,
            "residual": _num(s.residual), "iterations": int(s.iterations),
            "substeps": int(s.substeps), "snap_through": bool(s.snap_through),
            "overstretch": bool(s.overstretch), "energy_J": _num(s.energy),
            "warnings": list(getattr(s, "warnings", []) or []),
            "centerline_m": _arr(s.centerline, 7),
            "curvature_1_per_m": _arr(s.curvature, 6),
        } for k, s in enumerate(cab.rod)]
    if cab.hanging_plug:  # end B free, carrying plug B (a dead load)
        d["end_b_carries_plug"] = cab.hanging_plug
    check = getattr(cab, "discretisation", None)
    if check is not None:  # settings.verify (solver.verify)
        d["discretisation"] = check.to_json()
    grippers = {}
    for g, gr in cab.grippers.items():
        e: dict = {"plug": gr.plug, "cable_wrench_cci": _arr(gr.wrench_cci)}
        if gr.wrench_ec is not None:
            e["cable_wrench_ec"] = _arr(gr.wrench_ec)
            e["mating_wrench_cci"] = _arr(gr.mating_cci)
            if gr.weight_ec is not None:  # included in required_force_N (SPEC 7.3 a)
                e["plug_weight_ec"] = _arr(gr.weight_ec)
            e["surface_pairs"] = {}
            for pf in gr.pairs:
                dev = [(_num((b - a) / a) if np.isfinite(a) and np.isfinite(b) and a > 0
                        else None) for a, b in zip(pf.forces, pf.forces_6dls, strict=True)]
                e["surface_pairs"][pf.surface_pair] = {
                    "required_force_N": _arr(pf.forces),
                    "mating_only_N": _num(pf.mating_only),
                    "required_force_6dls_N": _arr(pf.forces_6dls),
                    "mating_only_6dls_N": _num(pf.mating_only_6dls),
                    "relative_deviation_6dls": dev,
                    "reasons": pf.reasons,
                    "status": list(pf.status),
                }
        grippers[g] = e
    d["grippers"] = grippers
    return d


def results_json(res: StudyResult, selection=None) -> str:
    """The results.json document; ``selection``: a
    :class:`solver.selection.SelectionResult` to include (SPEC 7.5), or None."""
    sc = res.scenario
    base = Path(sc.path).parent if sc.path else Path.cwd()
    models = {}
    for (plug, sp), m in res.pair_models.items():
        models.setdefault(plug, {})[sp] = m.summary()
    doc = {
        "schema": "cablegrasp.results/1",
        "provenance": provenance(res),
        "method": res.method,
        "method_6dls_companion": "lp",
        "conventions": {
            "wrench": "[Fx, Fy, Fz, Tx, Ty, Tz] exerted ON the plug; N, N*m; torque about the "
                      "frame origin",
            "cable_wrench_cci": "in the gripper's CCI frame", "cable_wrench_ec": "in the EC "
            "frame", "required_force": "force of EACH jaw along the grasp axis, N; 'inf' = "
            "cannot hold; 'nan' = not available; for the cable wrench plus, where "
            "'plug_weight_ec' is given, the plug's own weight",
            "labels": "waypoints 1..N, then N+1* = cable wrench at N plus mating wrench",
            "status": "per waypoint 'ok' or why the value is outside the model's validity "
                      "(not converged, overstretched = axial strain > 1 % or ends farther "
                      "apart than the cable length, snap-through, ...); per surface pair "
                      "N+2 entries (waypoints, N+1*, mating-only)",
        },
        "timings_s": {k: float(v) for k, v in res.timings.items()},
        "contact_models": models,
        "cables": [_cable_json(c, res) for c in res.cables],
        "input": scenario_to_dict(sc, base),
    }
    if selection is not None:
        from solver.selection.output import selection_dict

        doc["selection"] = selection_dict(selection)
    return json.dumps(doc, indent=1, allow_nan=False)
