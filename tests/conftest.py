"""Shared fixtures (small scenario folders written into tmp_path) and how the suite runs in
parallel.

``python -m pytest`` runs on ``-n auto`` pytest-xdist workers (pyproject addopts): one per
core, at most :data:`MAX_WORKERS`. A run naming test files or test ids (a developer's
``python -m pytest tests/test_x.py``) stays in one process; ``-n 2`` forces workers, ``-n 0``
forbids them. Shared state of parallel workers, and why it is safe:

- numba's cache (``solver/*/__pycache__``, :mod:`solver.jit`): in a fresh checkout two
  workers may compile the same kernel at once; numba writes each cache file to a unique
  temporary file and renames it, and tolerates missing entries, so both end up with the
  same machine code (the product's sweep workers rely on the same). So that they do not
  both compile everything, :func:`_compiled_kernels` shares the compile out.
- pint's unit cache (``~/.cache/cablegrasp/pint``): solver.units survives a half-written one.
- Qt's test-mode settings (``~/.qttest``, the recent-files list of the main window): one
  folder per test session, see :func:`_private_qt_settings`.
- X displays: pytest-xvfb starts one Xvfb per worker (``-displayfd``, a free display each).
- Result folders, locks, autosaves, scratch files: below ``tmp_path`` (one base per worker);
  the persistent cache of contact data (solver/cache.py) in one folder of the session.
- Dask LocalClusters: random scheduler ports, no dashboard (solver.sweep.executor).

Tests of one module that share a module-scoped fixture (a solved study, a built wheel)
run on one worker, so that fixture is computed once: :func:`pytest_collection_modifyitems`.
"""

from __future__ import annotations

import os
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: Most xdist workers ``-n auto`` starts (each compiles the numba kernels in a fresh
#: checkout and some tests start 2-process pools of their own).
MAX_WORKERS = 4


def _names_test_files(config: pytest.Config) -> bool:
    """Whether the command line names test files or test ids (not folders)."""
    if config.args_source != pytest.Config.ArgsSource.ARGS:
        return False  # testpaths: the whole suite
    paths = [a.split("::")[0] for a in config.args]
    return bool(paths) and all(Path(p).suffix == ".py" for p in paths)


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_auto_num_workers(config: pytest.Config) -> int | None:
    """``-n auto``: no workers when test files are named (starting workers costs more than
    it saves there), else one per usable core, at most :data:`MAX_WORKERS`."""
    if os.environ.get("PYTEST_XDIST_AUTO_NUM_WORKERS"):
        return None  # xdist's own rule reads it
    if _names_test_files(config):
        return 0
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(cores or 1, MAX_WORKERS))


#: Modules whose tests take minutes of one worker (the wheel's fresh install compiles every
#: rod and LP kernel again; Dask clusters and process pools): collected first, so that they
#: start beside the rest of the suite instead of running alone at its end (xdist hands
#: tests out in collection order).
LONG_MODULES = ("test_wheel", "test_sweep_run", "test_contact_kernel", "test_fuzz")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Keep the tests of a module that share a module- or class-scoped fixture on one xdist
    worker (``--dist loadgroup``), so the fixture is built once per run; the
    :data:`LONG_MODULES` first."""
    def rank(item: pytest.Item) -> int:
        name = getattr(getattr(item, "module", None), "__name__", "")
        return LONG_MODULES.index(name) if name in LONG_MODULES else len(LONG_MODULES)

    items.sort(key=rank)  # stable: each module keeps its own order
    for item in items:
        info, module = getattr(item, "_fixtureinfo", None), getattr(item, "module", None)
        if info is None or module is None:
            continue
        shared = any(d.scope in ("module", "class", "package")
                     for defs in info.name2fixturedefs.values() for d in defs)
        if shared and not item.get_closest_marker("xdist_group"):
            item.add_marker(pytest.mark.xdist_group(module.__name__))


def _compile_exact_kernel() -> None:
    """The exact contact solver's compiled kernel (solver/contact/_exact_kernel.py)."""
    import numpy as np

    from solver.contact import shapes
    from solver.contact.exact import DualExactSolver
    from solver.contact.pair import build_jaws

    _, ja, jb = build_jaws(*shapes.flat_pair(na=4, nb=2), 0.5, "uniform")
    DualExactSolver((ja, jb)).solve(np.array([0.0, 0.0, 75.0, 0.0, 0.0, 0.0]))


def _compile_rod_and_lp_kernels(folder: Path) -> None:
    """The rod's and the 6DLS LP's compiled kernels (solver/rod/kernels.py,
    solver/contact/_lp_kernel.py): the tiny sweep scenario solved with the LP route."""
    from test_sweep_fixtures import TINY_SCENARIO

    from solver.scenario import load_scenario
    from solver.study import run_study

    write_box_plug(folder)
    (folder / "study.toml").write_text(textwrap.dedent(TINY_SCENARIO))
    run_study(load_scenario(folder / "study.toml"), method="lp")


@pytest.fixture(scope="session", autouse=True)
def _compiled_kernels(tmp_path_factory):
    """In an xdist worker, compile (or load from numba's cache) the kernels before the first
    test, the workers sharing out the work.

    In a fresh checkout every worker would otherwise compile every kernel itself when its
    first test needs it (about 90 s of CPU here each). Here the kernels come in two parts
    (exact solver; rod + LP) of similar compile time; worker k starts with part k, holding
    that part's file lock while it compiles, and then takes the other part's lock, which the
    other worker holds while it compiles that part: it then loads the cache that worker
    wrote. Run in one process (``-n 0``, a test file named), nothing happens here. Any
    error is left to the tests that use the kernel to report."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if not worker.startswith("gw") or sys.platform == "win32":
        yield
        return
    import fcntl

    shared = tmp_path_factory.getbasetemp().parent  # one folder for the workers of a run
    scratch = tmp_path_factory.mktemp("warm")
    parts = [("exact", _compile_exact_kernel),
             ("rod-lp", lambda: _compile_rod_and_lp_kernels(scratch))]
    k = int(worker[2:]) % len(parts)
    for name, compile_part in parts[k:] + parts[:k]:
        with open(shared / f"compile-{name}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                compile_part()
            except Exception:  # noqa: BLE001 - the tests that use the kernel report it
                pass
    yield


@pytest.fixture(scope="session", autouse=True)
def _private_derived_cache(tmp_path_factory):
    """The persistent cache of contact data (solver/cache.py) of every run in this session,
    and of the CLI subprocesses it starts, is one folder of the session's (shared by its
    workers), not the user's: the suite neither reads another session's entries nor leaves
    its own behind."""
    from solver.cache import DIR_ENV

    old = os.environ.get(DIR_ENV)
    os.environ[DIR_ENV] = str(tmp_path_factory.getbasetemp().parent / "derived-cache")
    yield
    if old is None:
        os.environ.pop(DIR_ENV, None)
    else:
        os.environ[DIR_ENV] = old


@pytest.fixture(scope="session", autouse=True)
def _private_qt_settings(tmp_path_factory):
    """The desktop's QSettings (recent files, in Qt's test mode below ``~/.qttest``) go to a
    folder of this test session: parallel workers, and earlier runs, cannot change the
    recent-files list a test reads back."""
    if "PySide6" in sys.modules:
        from PySide6.QtCore import QSettings

        folder = str(tmp_path_factory.mktemp("qsettings"))
        for fmt in (QSettings.Format.NativeFormat, QSettings.Format.IniFormat):
            QSettings.setPath(fmt, QSettings.Scope.UserScope, folder)
    yield


def write_box_stl(path: Path, extents=(30.0, 20.0, 50.0), center_z=-25.0) -> Path:
    import trimesh

    box = trimesh.creation.box(extents=extents)
    box.apply_translation([0, 0, center_z])
    box.export(path)
    return path


def write_box_plug(folder: Path, patches: tuple[str, str] = ("sp1_a.stl", "sp1_b.stl")
                   ) -> Path:
    """The box plug ``plug.stl`` (30 × 20 × 50 mm, mm units) in ``folder`` and its +x and
    −x side faces as the jaw patch files ``patches``; returns the folder."""
    import trimesh

    folder.mkdir(parents=True, exist_ok=True)
    write_box_stl(folder / "plug.stl")
    box = trimesh.load(folder / "plug.stl")
    normals = box.face_normals
    box.submesh([normals[:, 0] > 0.99], append=True).export(folder / patches[0])
    box.submesh([normals[:, 0] < -0.99], append=True).export(folder / patches[1])
    return folder


#: The scenario block of :func:`write_box_plug`'s plug with its surface pair SP1 (indented
#: like the dedented scenario texts it is inserted into).
BOX_PLUG_TOML = """\
    [[plugs]]
    name = "box plug"
    mesh = "plug.stl"
    mesh_unit = "mm"
    cci = { position = ["0 mm", "0 mm", "-50 mm"], rpy = ["180 deg", "0 deg", "0 deg"] }

    [[plugs.surface_pairs]]
    name = "SP1"
    jaw_a = "sp1_a.stl"
    jaw_b = "sp1_b.stl"
"""


@pytest.fixture
def scenario_dir(tmp_path: Path) -> Path:
    """A folder with a box plug, two flat patch files, a wrench table and a scenario."""
    write_box_plug(tmp_path)
    (tmp_path / "wrenches.csv").write_text(
        "waypoint,gripper,Fx_N,Fy_N,Fz_N,Tx_Nm,Ty_Nm,Tz_Nm\n"
        "1,a,0,0,0,0,0,0\n1,b,0,0,0,0,0,0\n2,a,1,2,3,0.1,0.2,0.3\n2,b,-1,-2,-3,0,0,0\n")
    (tmp_path / "study.toml").write_text(textwrap.dedent(SCENARIO_TEXT))
    return tmp_path


SCENARIO_TEXT = """\
    schema = "cablegrasp.scenario/1"
    name = "test study"

    [settings]
    waypoints = 15
    elements = 40
    gravity = ["0 m/s^2", "0 m/s^2", "0 m/s^2"]
    friction = 0.5
    pressure = "uniform"
    mating_wrench = ["0 N", "0 N", "-75 N", "0 N*m", "0 N*m", "0 N*m"]

""" + BOX_PLUG_TOML + """
    [[plugs.surface_pairs]]
    name = "SP2"
    jaw_a_faces = [1, 5]
    jaw_b_faces = [7, 9]
    grasp_axis = [0, 2, 0]

    [[cables]]
    name = "cable 1"
    type = "HV-50-Cu"
    length = "0.30 m"
    plug_a = "box plug"
    plug_b = "box plug"

    [cables.end_a]
    supply = { position = ["0.10 m", "0 m", "0.02 m"], rpy = ["0 deg", "90 deg", "0 deg"] }
    mating = { position = ["0.40 m", "0.1 m", "0.15 m"], rpy = ["0 deg", "0 deg", "0 deg"] }
    removal_height = "60 mm"
    pre_pose_distance = "30 mm"

    [cables.end_b]
    supply = { position = ["0.50 m", "0 m", "0.02 m"], quat_wxyz = [0.7071067811865476, 0, -0.7071067811865476, 0] }
    mating = { position = ["0.60 m", "0.1 m", "0.15 m"], rpy = ["0 deg", "0 deg", "90 deg"] }

    [[cables.delays]]
    gripper = "a"
    from_waypoint = 5
    to_waypoint = 12
    delay = "0.08 s"

    [[cables]]
    name = "cable 2"
    EA = "3 MN"
    EI1 = "0.4 N*m^2"
    EI2 = "0.6 N*m^2"
    GJ = "0.3 N*m^2"
    rho_L = "0.3 kg/m"
    length = "300 mm"

    [[cables.waypoints]]
    end_a = { position = [0, 0, 0], rpy = ["0 deg", "0 deg", "0 deg"] }
    end_b = { position = [0, 0, 0.3], rpy = ["180 deg", "0 deg", "0 deg"] }

    [[cables.waypoints]]
    end_a = { position = [0, 0, 0], rpy = ["0 deg", "0 deg", "0 deg"] }
    end_b = { position = ["0 m", "0 m", "0.25 m"], rpy = ["180 deg", "0 deg", "0 deg"] }

    [[cables]]
    name = "measured"
    type = "HV-50-Al"
    GJ = "0.2 N*m^2"
    length = "0.4 m"
    plug_a = "box plug"
    wrench_table = "wrenches.csv"
"""
