"""Checks of a scenario against its files, before any solving (``python -m solver check``
and the start of ``run``): meshes load, patches lie on the plug, face indices exist, the
jaws of each pair face each other, plug sizes fit their unit, the poses do not ask for a
chord longer than the cable, and the run's work and memory fit the machine.

Large plug meshes (more than `LARGE_MESH_TRIANGLES`) are not loaded by ``check`` when
nothing needs them: a binary STL's triangle count and bounds are read directly.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from solver.errors import InputError
from solver.scenario import Scenario

LARGE_MESH_TRIANGLES = 250_000
#: A connector plug is larger than this and smaller than PLUG_SIZE_MAX (m, largest extent).
PLUG_SIZE_MIN, PLUG_SIZE_MAX = 1e-3, 1.0
CHORD_TOLERANCE = 1e-6  # relative: a taut straight cable is fine, rounding aside
MEMORY_SHARE = 0.5  # of the machine's physical memory a run may plan to use
MAX_RUN_SECONDS = 12 * 3600.0
MAX_RESULTS_BYTES = 2e9  # results.json a script can still read


@dataclass(frozen=True)
class MeshInfo:
    """Triangle count and bounding box (EC frame, m) of a mesh file."""

    triangles: int
    lo: np.ndarray
    hi: np.ndarray

    @property
    def size(self) -> np.ndarray:
        return self.hi - self.lo


def stl_info(path: Path, scale: float) -> MeshInfo | None:
    """Count and bounds of a binary STL read straight from the file (fast for millions of
    triangles); None for any other file (ASCII STL, other formats)."""
    if path.suffix.lower() != ".stl":
        return None
    try:
        size = path.stat().st_size
        with open(path, "rb") as fh:
            fh.seek(80)
            n = int(np.frombuffer(fh.read(4), "<u4")[0]) if size >= 84 else -1
    except OSError:
        return None
    if n <= 0 or size != 84 + 50 * n:
        return None
    rec = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    tri = np.memmap(path, dtype=rec, mode="r", offset=84, shape=(n,))["v"].reshape(-1, 3)
    if not np.all(np.isfinite(tri)):
        return None  # let the full loader name the problem
    return MeshInfo(n, tri.min(axis=0).astype(float) * scale,
                    tri.max(axis=0).astype(float) * scale)


@contextlib.contextmanager
def native_output_captured():
    """Send what native libraries print (OpenCASCADE writes STEP parse errors to the
    process's stdout/stderr itself) to a buffer instead of the terminal; an InputError
    raised inside gets the library's first message line appended to its reason."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with tempfile.TemporaryFile() as buf:
        os.dup2(buf.fileno(), 1)
        os.dup2(buf.fileno(), 2)
        try:
            yield
        except InputError as exc:
            detail = _first_native_line(buf)
            if detail and detail not in exc.reason:
                raise InputError(f"{exc.reason} ({detail})", file=exc.file,
                                 field=exc.field) from None
            raise
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)


def _first_native_line(buf) -> str:
    buf.seek(0)
    text = re.sub(r"\x1b\[[0-9;]*m", "", buf.read(4096).decode("utf-8", "replace"))
    for line in text.splitlines():
        line = " ".join(line.replace("*", " ").split())
        if line:
            return f"OpenCASCADE: {line}" if "StepFile" in line or "STEP" in line else line
    return ""


@dataclass
class _PlugMesh:
    """A plug mesh as the check sees it: its facts (:func:`solver.study.plug_mesh_facts`;
    None for a large mesh read only by :func:`stl_info`) and the mesh once loaded
    (:meth:`get` loads it when a pair's patches are not cached)."""

    plug: object
    field: str
    file: object
    info: MeshInfo
    facts: dict | None
    mesh: object | None = None

    def get(self):
        if self.mesh is None:
            from solver.study import load_plug_mesh

            self.mesh = load_plug_mesh(self.plug, self.file, self.field)
        return self.mesh


def _plug_info(plug, field_: str, file, disk=None) -> _PlugMesh:
    """The plug's mesh facts, from ``disk`` (the persistent cache) or from the loaded
    mesh, unless it is large and not needed (then only its size is read)."""
    from solver.study import plug_mesh_facts

    info = stl_info(plug.mesh, plug.mesh_scale)
    needs_mesh = plug.cci is None or any(sp.jaw_a_faces or sp.jaw_b_faces
                                         for sp in plug.surface_pairs)
    if info is not None and info.triangles > LARGE_MESH_TRIANGLES and not needs_mesh:
        return _PlugMesh(plug, field_, file, info, None)
    facts, mesh = plug_mesh_facts(disk, plug, file, field_)
    info = MeshInfo(facts["triangles"], np.asarray(facts["lo"], float),
                    np.asarray(facts["hi"], float))
    return _PlugMesh(plug, field_, file, info, facts, mesh)


def resolve_mesh_defaults(sc: Scenario, disk=None) -> Scenario:
    """:func:`solver.study.resolve_mesh_defaults` with what a native mesh reader prints
    folded into the one-line error (STEP files). ``disk``: the persistent cache of contact
    data (:mod:`solver.cache`) to take the meshes' facts from; default none."""
    from solver.study import resolve_mesh_defaults as resolve

    with native_output_captured():
        return resolve(sc, disk)


@dataclass
class GeometryReport:
    """What ``check`` found: warnings, facts worth printing, and the run's estimate."""

    warnings: list[str] = field(default_factory=list)
    facts: list[str] = field(default_factory=list)
    estimate: WorkEstimate | None = None


def validate_geometry(sc: Scenario, disk=None) -> list[str]:
    """Load every plug mesh and jaw patch; raise InputError (naming file and key path) on
    bad geometry or on a run that would exceed the machine. Returns warnings: things
    that are allowed but worth a look. ``disk``: see :func:`check_geometry`."""
    return check_geometry(sc, disk).warnings


def check_geometry(sc: Scenario, disk=None) -> GeometryReport:
    """`validate_geometry` with the facts (plug sizes, triangle counts) and the estimate.

    ``disk``: the persistent cache of contact data (:class:`solver.cache.DiskCache`;
    default none). Mesh facts and jaw patches found there passed these same checks for
    the same file contents, settings and code (its key), so they are not loaded and
    checked again; the jaws' facing and pressure (``build_jaws``), the chords and the
    work estimate are checked every time. ``python -m solver check`` does not use it.
    """

    with native_output_captured():
        return _check_geometry(sc, disk)


def _check_geometry(sc: Scenario, disk=None) -> GeometryReport:
    from solver.contact.pair import build_jaws
    from solver.study import load_pair_patches

    rep = GeometryReport()
    used = {n for c in sc.cables for n in (c.plug_a, c.plug_b) if n is not None}
    patches: dict[tuple[str, str], tuple] = {}
    for i, plug in enumerate(sc.plugs):
        plug_mesh = _plug_info(plug, f"plugs[{i}].mesh", sc.path, disk)
        _plug_facts(rep, i, plug, plug_mesh.info, plug_mesh.facts)
        if plug.name not in used:
            rep.warnings.append(f"plug {plug.name!r} is not used by any cable")
        if not plug.surface_pairs:
            rep.warnings.append(f"plug {plug.name!r} has no surface pairs: no grasp forces")
        for j, sp in enumerate(plug.surface_pairs):
            where = f"plugs[{i}].surface_pairs[{j}]"
            try:
                pa, pb = (load_pair_patches(sc, plug, sp, plug_mesh.get, disk=disk)
                          if plug_mesh.facts is not None else _free_patches(plug, sp, where))
                axis = None if sp.grasp_axis is None else np.array(sp.grasp_axis)
                build_jaws(pa, pb, sc.settings.friction, sc.settings.pressure, axis)
            except InputError as exc:
                raise exc.with_context(file=sc.path, field=where) from None
            patches[(plug.name, sp.name)] = (pa, pb)
            for tag, p in (("jaw_a", pa), ("jaw_b", pb)):
                if p.n_elements < 50:
                    rep.warnings.append(f"{where}.{tag} has only {p.n_elements} triangles; "
                                        "the contact model refines it, curvature stays as "
                                        "meshed")
    rep.warnings += chord_warnings(sc)
    rep.estimate = estimate_work(sc, patches)
    rep.estimate.refuse_if_too_big(sc)
    return rep


def _free_patches(plug, sp, where: str):
    """Patch files of a pair, not checked against a plug mesh too large to load here."""
    from solver.contact import Patch

    return tuple(Patch.from_file(getattr(sp, jaw), plug.mesh_scale, field=f"{where}.{jaw}")
                 for jaw in ("jaw_a", "jaw_b"))


def _plug_facts(rep: GeometryReport, i: int, plug, info: MeshInfo, facts: dict | None
                ) -> None:
    dims = " × ".join(f"{v * 1e3:.4g}" for v in info.size)
    rep.facts.append(f"plug {plug.name!r}: {info.triangles} triangles, {dims} mm "
                     f"(mesh_unit {plug.mesh_unit!r})")
    extent = float(info.size.max())
    if not PLUG_SIZE_MIN <= extent <= PLUG_SIZE_MAX:
        rep.warnings.append(
            f"plugs[{i}].mesh_unit: the plug is {dims} mm with mesh_unit "
            f"{plug.mesh_unit!r} — implausible for a connector plug (expected "
            f"{PLUG_SIZE_MIN * 1e3:g} mm … {PLUG_SIZE_MAX * 1e3:g} mm); is the unit right?")
    if facts is None:
        rep.warnings.append(f"plugs[{i}].mesh has {info.triangles} triangles: check reads "
                            "only its size; run checks that the patches lie on it")
    else:
        dropped = facts["dropped"]
        if dropped and any(sp.jaw_a_faces or sp.jaw_b_faces for sp in plug.surface_pairs):
            rep.warnings.append(
                f"plugs[{i}].mesh has {dropped} zero-area triangles, which are dropped: face "
                "indices count the remaining triangles (as the desktop app shows them), not "
                "the file's order")
        if not facts["watertight"]:
            rep.warnings.append(f"plugs[{i}].mesh ({plug.mesh.name}) is not watertight")


def chord_warnings(sc: Scenario) -> list[str]:
    """Waypoints whose poses put the two CCIs of a cable farther apart than its length:
    the rod would be stretched far outside its validity (SPEC: status "overstretched")."""
    from solver.study import cci_in_ec, plan_cable

    out = []
    for i, cable in enumerate(sc.cables):
        if cable.trajectory_kind == "wrench table":
            continue
        try:
            plan = plan_cable(sc, cable)
        except InputError as exc:
            raise exc.with_context(file=sc.path, prefix=f"cables[{i}]") from None
        if plan.poses_ec is None or "b" not in plan.poses_ec:  # no table; not a free end B
            continue
        ca, cb = cci_in_ec(sc.plug(cable.plug_a)), cci_in_ec(sc.plug(cable.plug_b))
        far = []
        for k, (pa, pb) in enumerate(zip(plan.poses_ec["a"], plan.poses_ec["b"], strict=True)):
            chord = float(np.linalg.norm((pa @ ca).position - (pb @ cb).position))
            if chord > cable.length * (1.0 + CHORD_TOLERANCE):
                far.append((k + 1, chord))
        if far:
            k, chord = max(far, key=lambda x: x[1])
            out.append(f"cables[{i}] {cable.name!r}: at {len(far)} waypoint(s) the poses put "
                       f"the plugs' CCIs up to {chord:.4g} m apart (WP {k}), more than the "
                       f"cable length {cable.length:.4g} m: those waypoints are overstretched "
                       "(outside the model's validity)")
    return out


@dataclass(frozen=True)
class WorkEstimate:
    """A run's expected duration (s) and peak memory (bytes), with the dominant setting.

    Rough on purpose (factors of 2–3): rates measured on the reference study.
    """

    seconds: float
    memory: float
    output: float  # bytes of results.json
    drivers: dict[str, float]  # setting → seconds it contributes

    def describe(self) -> str:
        return (f"estimated run: ~{_duration(self.seconds)}, ~{_bytes(self.memory)} memory, "
                f"~{_bytes(self.output)} of results")

    def _output_driver(self) -> str:
        return max(("settings.waypoints", "settings.elements"), key=self.drivers.get)

    def refuse_if_too_big(self, sc: Scenario) -> None:
        ram = physical_memory()
        main = max(self.drivers, key=self.drivers.get) if self.drivers else "settings"
        if ram and self.memory + self.output > MEMORY_SHARE * ram:
            raise InputError(f"{self.describe()}: more than {MEMORY_SHARE:.0%} of this "
                             f"machine's {_bytes(ram)}; reduce {main}", file=sc.path,
                             field=main)
        if self.output > MAX_RESULTS_BYTES:
            raise InputError(f"{self.describe()}: results.json beyond "
                             f"{_bytes(MAX_RESULTS_BYTES)}; reduce {self._output_driver()}",
                             file=sc.path, field=self._output_driver())
        if self.seconds > MAX_RUN_SECONDS:
            raise InputError(f"{self.describe()}: more than {_duration(MAX_RUN_SECONDS)}; "
                             f"reduce {main}", file=sc.path, field=main)


# Rates of the reference study (2 cores): rod s per (waypoint × element), 6DLS fit s per
# (element × twist), grasp-force s per (evaluation × element); bytes per stored value.
_ROD_RATE, _FIT_RATE, _FORCE_RATE = 3e-4, 8e-7, 6e-6
_JSON_BYTES_PER_VALUE = 25


def estimate_work(sc: Scenario, patches: dict) -> WorkEstimate:
    """The work of ``run`` from the settings and the loaded patches (see WorkEstimate)."""
    s = sc.settings
    elems = {key: [_elements(p, s.element_size) for p in pair] for key, pair in patches.items()}
    drivers = {"settings.waypoints": 0.0, "settings.elements": 0.0, "settings.twists": 0.0,
               "settings.element_size": 0.0, "settings.ls_vertices": 0.0}
    memory = output = 0.0
    for n_a, n_b in elems.values():
        n = n_a + n_b
        fit = n * s.twists * _FIT_RATE
        drivers["settings.twists" if s.element_size is None else "settings.element_size"] += fit
        memory = max(memory, n * s.twists * 6 * 8.0 + n * 2000.0)
    if s.contact_method == "hull":
        memory = max(memory, (2.0 * s.ls_vertices) ** 3 * 56.0)
        drivers["settings.ls_vertices"] += (2.0 * s.ls_vertices) ** 3 * 1e-7
    for cable in sc.cables:
        n_wp = _waypoints(sc, cable)
        if cable.trajectory_kind != "wrench table":
            rod = n_wp * s.elements * _ROD_RATE * (1 + _verify_cost(s))
            drivers["settings.waypoints"] += rod / 2
            drivers["settings.elements"] += rod / 2
            output += n_wp * (s.elements + 1) * 6 * _JSON_BYTES_PER_VALUE
        for plug_name in (cable.plug_a, cable.plug_b):
            for key, (n_a, n_b) in elems.items():
                if key[0] == plug_name:
                    drivers["settings.waypoints"] += (n_wp + 2) * (n_a + n_b) * _FORCE_RATE
    return WorkEstimate(sum(drivers.values()), memory, output, drivers)


def _verify_cost(s) -> float:
    """Extra rod work of settings.verify, relative to the study's rod solve."""
    if not s.verify:
        return 0.0
    from solver.verify import COST_FACTOR

    return COST_FACTOR


def _elements(patch, element_size: float | None) -> int:
    from solver.contact.pair import DEFAULT_TARGET_ELEMENTS

    if element_size is None:
        return max(patch.n_elements, 2 * DEFAULT_TARGET_ELEMENTS)
    return max(patch.n_elements, int(2.0 * patch.area / element_size**2))


def _waypoints(sc: Scenario, cable) -> int:
    """Waypoints a cable is solved at (a wrench table's own count is bounded by its
    reader; settings.waypoints stands in for it here)."""
    if cable.trajectory_kind == "explicit waypoints":
        return len(cable.waypoints)
    return sc.settings.waypoints


def physical_memory() -> float | None:
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def _bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} TB"


def _duration(s: float) -> str:
    if s < 120:
        return f"{s:.2g} s"
    if s < 7200:
        return f"{s / 60:.3g} min"
    return f"{s / 3600:.3g} h"


__all__ = ["GeometryReport", "MeshInfo", "WorkEstimate", "check_geometry", "chord_warnings",
           "estimate_work", "resolve_mesh_defaults", "stl_info", "validate_geometry"]
