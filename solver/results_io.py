"""Result files for scripts (SPEC section 5): ``grasp_forces.csv`` and ``results.json``."""

from __future__ import annotations

import csv
import io
import json
import math
import platform
from datetime import UTC, datetime
from itertools import chain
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


def results_json(res: StudyResult, selection=None, prov: dict | None = None) -> str:
    """The text of results.json; ``selection``: a
    :class:`solver.selection.SelectionResult` to include (SPEC 7.5), or None; ``prov``:
    the run's :func:`provenance`, shared with the run's other files so that they state one
    date (computed here when None)."""
    return json_text(results_document(res, selection, prov))


def results_document(res: StudyResult, selection=None, prov: dict | None = None) -> dict:
    """The results.json document (nested dicts, lists and JSON scalars); see
    :func:`results_json`."""
    sc = res.scenario
    base = Path(sc.path).parent if sc.path else Path.cwd()
    models = {}
    for (plug, sp), m in res.pair_models.items():
        models.setdefault(plug, {})[sp] = m.summary()
    doc = {
        "schema": "cablegrasp.results/1",
        "provenance": provenance(res) if prov is None else prov,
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
    return doc


# --- json.dumps(doc, indent=1, allow_nan=False), faster (json_text) -------------------------

_encode_str = json.encoder.encode_basestring_ascii  # json's own (C) string encoder
_NUMBER_TYPES = frozenset((int, float))  # exactly these: bool and subclasses go the long way
_SEQUENCES = (list, tuple)
_SEQUENCE_TYPES = frozenset(_SEQUENCES)


class _Unusual(Exception):
    """Something :func:`json_text` leaves to json: a NaN or infinity, an object json cannot
    encode, a key json rejects, nesting too deep or circular."""


def json_text(doc) -> str:
    """``json.dumps(doc, indent=1, allow_nan=False)``, byte for byte, about twice as fast.

    Why: json's C encoder only runs without ``indent``; with it json uses its pure-Python
    generators, 0.05-0.15 s of CPU for the reference study's results.json (mostly lists of
    floats: centre lines, curvatures, forces), on the critical path of every CLI ``run``.

    How: it walks the document once and formats each list of plain numbers (exactly ``int`` or
    ``float``), and each list of equally long such lists (a centre line), with one
    C-level join or %-format of their ``repr``; json formats them with the same
    ``int.__repr__`` / ``float.__repr__`` (also for subclasses such as numpy.float64),
    and strings and keys with the same ``encode_basestring_ascii``. Containers and
    scalars are told apart in json's order, keys converted by json's rules. On anything
    unusual (see :class:`_Unusual`) the whole document goes to ``json.dumps``, so that
    the text and the errors (ValueError for NaN/inf or a circular reference, TypeError for
    an object or key it cannot encode) are json's own.
    """
    try:
        return _text(doc, 0)
    except (_Unusual, RecursionError):
        return json.dumps(doc, indent=1, allow_nan=False)


def _text(o, level: int) -> str:
    """The text of ``o``, whose first line is already indented ``level`` spaces."""
    if isinstance(o, str):
        return _encode_str(o)
    if o is None:
        return "null"
    if o is True:
        return "true"
    if o is False:
        return "false"
    if isinstance(o, int):
        return int.__repr__(o)
    if isinstance(o, float):
        return _float_text(o)
    if isinstance(o, _SEQUENCES):
        return _list_text(o, level)
    if isinstance(o, dict):
        return _dict_text(o, level)
    raise _Unusual


def _float_text(x: float) -> str:
    if math.isfinite(x):
        return float.__repr__(x)
    raise _Unusual


def _list_text(seq, level: int) -> str:
    if not seq:
        return "[]"
    inner = "\n" + " " * (level + 1)
    body = _numbers_text(seq, inner)
    if body is None:
        body = _rows_text(seq, inner)
    if body is None:
        body = ("," + inner).join([_text(v, level + 1) for v in seq])
    return "[" + inner + body + "\n" + " " * level + "]"


def _numbers_text(seq, inner: str) -> str | None:
    """The items of a list of plain numbers, each on a line indented by ``inner``; None
    if ``seq`` is not one."""
    if type(seq) not in _SEQUENCES or not set(map(type, seq)) <= _NUMBER_TYPES:
        return None
    return _finite(("," + inner).join(map(repr, seq)))


def _rows_text(rows, inner: str) -> str | None:
    """The rows of a list of equally long, non-empty lists of plain numbers, each row
    indented by ``inner``; None if ``rows`` is not one."""
    if type(rows) not in _SEQUENCES or not set(map(type, rows)) <= _SEQUENCE_TYPES:
        return None
    lengths = set(map(len, rows))
    flat = tuple(chain.from_iterable(rows))
    if len(lengths) != 1 or not flat or not set(map(type, flat)) <= _NUMBER_TYPES:
        return None
    inner2 = inner + " "
    row = "[" + inner2 + ("," + inner2).join(["%r"] * lengths.pop()) + inner + "]"
    return _finite(("," + inner).join([row] * len(rows)) % flat)


def _finite(numbers: str) -> str:
    """``numbers`` (reprs of ints and floats) if none is NaN or infinite: only their
    reprs, ``nan`` and ``inf``, hold the letter n."""
    if "n" in numbers:
        raise _Unusual
    return numbers


def _dict_text(d: dict, level: int) -> str:
    if not d:
        return "{}"
    inner = "\n" + " " * (level + 1)
    body = ("," + inner).join([_key_text(k) + ": " + _text(v, level + 1)
                               for k, v in d.items()])
    return "{" + inner + body + "\n" + " " * level + "}"


def _key_text(k) -> str:
    """A dict key as json writes it: str as it is; float, bool, None, int as their JSON
    text, in quotes."""
    if isinstance(k, str):
        return _encode_str(k)
    if isinstance(k, float):
        k = _float_text(k)
    elif k is True:
        k = "true"
    elif k is False:
        k = "false"
    elif k is None:
        k = "null"
    elif isinstance(k, int):
        k = int.__repr__(k)
    else:
        raise _Unusual
    return _encode_str(k)
