# -*- mode: python ; coding: utf-8 -*-
"""PyInstaller spec of the CableGrasp one-folder desktop bundle (issue 7).

Build with ``installer/build.sh`` (Linux) or ``installer/build.ps1`` (Windows), which run
``python -m PyInstaller installer/cablegrasp.spec --distpath installer/dist
--workpath installer/build``. Result::

    installer/dist/cablegrasp/
        cablegrasp[.exe]          desktop app      (desktop.app:main)
        cablegrasp-solver[.exe]   headless solver  (solver.cli:main)
        _internal/                one shared Python runtime, libraries and data
            resources/cables/     cable library           -> solver.library.RESOURCES
            resources/plugs/hv50/ plug + jaw-patch meshes  (the sample's ../../resources/...)
            samples/battery_modules/  reference study incl. scene/*.stl -> solver.bench

Why ``_internal/resources`` and ``_internal/samples``: solver/library.py locates the cable
library as ``Path(__file__).resolve().parent.parent / "resources"`` and solver/bench.py the
sample as ``RESOURCES.parent / "samples"``. In a frozen app ``solver.library.__file__`` is
``_internal/solver/library.pyc`` (the module itself lives in the executable's archive;
the path is virtual but its parents are real), so data placed at ``_internal/resources`` and
``_internal/samples`` resolves with the source unchanged (tests/test_installer.py checks it).

Two Analysis objects, one COLLECT: the solver executable gets its own, much smaller Python
archive (no Qt/VTK), the desktop executable the full one; their binaries and data are merged
(and de-duplicated) into the single ``_internal`` folder.
"""

import os
import sys
from pathlib import Path

from PyInstaller.utils.hooks import collect_submodules

ROOT = Path(SPECPATH).resolve().parent  # noqa: F821  (SPECPATH is set by PyInstaller)
IS_WIN = sys.platform == "win32"
# No global strip: the manylinux wheels' libraries were rewritten by auditwheel/patchelf,
# and `strip` on them yields "ELF load command address/offset not page-aligned" at import
# time (seen with numpy's libscipy_openblas64_). build.sh strips VTK's own libraries only
# (their symbol tables are ~130 MB), after COLLECT.
STRIP = False


def tree(src: Path, dest: str) -> list[tuple[str, str]]:
    """Every file under ``src`` as a (file, destination folder) data entry; no caches."""
    out = []
    for path in sorted(src.rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts and path.suffix != ".pyc":
            rel = path.parent.relative_to(src)
            out.append((str(path), str(Path(dest) / rel)))
    return out


# --------------------------------------------------------------------------- data
DATAS = (
    tree(ROOT / "resources" / "cables", "resources/cables")
    + tree(ROOT / "resources" / "plugs" / "hv50", "resources/plugs/hv50")
    + tree(ROOT / "samples" / "battery_modules", "samples/battery_modules")
)

# --------------------------------------------------------------------------- hidden imports
# PyInstaller follows imports inside function bodies too, so the solver's lazy imports
# (trimesh, clarabel, openpyxl, scipy.optimize/sparse/spatial/linalg, matplotlib) are found
# statically; these entries are what static analysis cannot see.
SOLVER_HIDDEN = (
    # all of our own modules, so that a module only reached through a string or a new lazy
    # import (e.g. the benchmark modules solver.rod.bench / solver.contact.bench) is never
    # missing from a bundle
    collect_submodules("solver")
    + [
        # clarabel is a compiled extension (clarabel/clarabel.abi3.so) re-exported by its
        # __init__; list it so the extension is collected even if the re-export changes
        "clarabel",
        "clarabel.clarabel",
        # the report's native Excel charts and styles (solver/report.py imports them
        # inside functions); explicit so a refactor to importlib cannot drop them
        "openpyxl.chart",
        "openpyxl.styles",
    ]
)
DESKTOP_HIDDEN = SOLVER_HIDDEN + collect_submodules("desktop") + [
    # matplotlib's Qt backend: results_view imports backend_qtagg; the hook config below
    # keeps only Agg (report plots) + QtAgg (the embedded charts)
    "matplotlib.backends.backend_qtagg",
    "matplotlib.backends.backend_agg",
    # VTK's object-factory modules: importing them registers the OpenGL render window
    # (vtkRenderingOpenGL2), the default interactor style and the text/scalar-bar
    # rendering; code that only uses vtkRenderWindow never names them. Today
    # desktop/plug_view.py's `import vtk` pulls in all of VTK anyway; these keep the 3-D
    # views working if that import is ever narrowed.
    "vtkmodules.vtkRenderingOpenGL2",
    "vtkmodules.vtkInteractionStyle",
    "vtkmodules.vtkRenderingFreeType",
    "vtkmodules.vtkRenderingUI",
    # qtpy resolves its binding at import time from QT_API (desktop sets "pyside6");
    # pyvistaqt uses qtpy.QtOpenGLWidgets.QOpenGLWidget for the render widget
    "qtpy.QtOpenGLWidgets",
    "PySide6.QtOpenGL",
    "PySide6.QtOpenGLWidgets",
    # matplotlib.backends.qt_compat does `from PySide6 import ..., QtSvg`
    "PySide6.QtSvg",
]

# --------------------------------------------------------------------------- exclusions
# Packages present in the build environment that CableGrasp never imports at run time.
# Each is reachable only through an optional `try: import` somewhere in the dependency
# tree, so PyInstaller would otherwise collect it (IPython alone drags in ~40 MB).
NEVER_IMPORTED = [
    # GUI toolkits other than PySide6 (qtpy and matplotlib probe them)
    "tkinter", "_tkinter", "PyQt5", "PyQt6", "PySide2",
    # interactive / notebook tooling (matplotlib, pyvista.jupyter and trimesh probe them)
    "IPython", "ipykernel", "ipywidgets", "jupyter_client", "jupyter_core", "notebook",
    "matplotlib_inline", "jedi", "parso", "trame", "trame_client", "trame_server",
    "trame_vtk", "nest_asyncio",
    # test and build tooling of this repository
    "pytest", "_pytest", "pytestqt", "pytest_xvfb", "pytest_benchmark", "hypothesis",
    "ruff", "setuptools", "pkg_resources", "distutils", "PyInstaller",
    # heavy optional backends that trimesh / scipy / pint probe but we never use
    "torch", "tensorflow", "jax", "cupy", "dask", "pandas", "sympy",
    "xarray", "sparse", "h5py", "netCDF4", "babel",
    # pyvista's example downloads fetch from the internet; the app loads local meshes only
    # (pyvista imports pyvista.examples, which imports pooch: pooch stays, the HTTP stack it
    # imports lazily for downloads goes; requests would also drag in cryptography, ~15 MB)
    "requests", "urllib3", "cryptography", "OpenSSL", "paramiko", "tqdm",
    # optional: scipy._lib._ccallback tries cffi; trimesh's glTF export validates with
    # jsonschema; matplotlib.cbook probes PyGObject (gi) for the GTK backends
    "cffi", "pycparser", "jsonschema", "jsonschema_specifications", "referencing", "rpds",
    "gi",
]

# Qt modules the app never imports (it uses QtCore, QtGui, QtWidgets, QtOpenGL,
# QtOpenGLWidgets; matplotlib's Qt backend also imports QtSvg). pyside6-essentials ships
# these bindings; excluding them also drops their Qt libraries, plugins and translations.
# (QtWebEngine, Qt3D, QtMultimedia, QtCharts... are not in pyside6-essentials at all;
# listed so a build in an environment with full PySide6 stays lean.)
QT_UNUSED = [f"PySide6.{m}" for m in (
    "QtNetwork", "QtQml", "QtQuick", "QtQuickWidgets", "QtQuickControls2", "QtQuickTest",
    "QtQmlFeatures", "QtSql", "QtTest", "QtDesigner", "QtHelp", "QtUiTools", "QtXml",
    "QtConcurrent", "QtDBus", "QtPrintSupport", "QtSvgWidgets", "QtLabsStyleKit",
    "QtWebEngineCore", "QtWebEngineWidgets", "QtWebEngineQuick", "QtWebChannel",
    "QtWebSockets", "Qt3DCore", "Qt3DRender", "Qt3DInput", "Qt3DLogic", "Qt3DAnimation",
    "Qt3DExtras", "QtMultimedia", "QtMultimediaWidgets", "QtCharts", "QtDataVisualization",
    "QtGraphs", "QtPdf", "QtPdfWidgets", "QtPositioning", "QtLocation", "QtBluetooth",
    "QtSerialPort", "QtSensors", "QtSpatialAudio", "QtTextToSpeech", "QtRemoteObjects",
    "QtScxml", "QtStateMachine", "QtHttpServer", "QtNfc", "QtAxContainer",
)]

# The headless solver must never pull in the GUI stack (solver/__init__ promises "never
# imports Qt"); excluding it here keeps cablegrasp-solver's archive small.
GUI_STACK = ["desktop", "PySide6", "shiboken6", "qtpy", "pyvista", "pyvistaqt", "vtk",
             "vtkmodules", "pyvista_validation", "scooby", "pooch",
             "matplotlib.backends.backend_qtagg", "matplotlib.backends.backend_qt"]

# Files dropped from the collected TOC after analysis (destination path prefixes, '/').
DROP_PREFIXES = (
    # Qt's own UI translations (~15 MB): the app is English-only (Linux / Windows layout)
    "PySide6/Qt/translations/", "PySide6/translations/",
    # Linux framebuffer / KMS / VNC platform plugins and their integration libraries: a
    # designer's desktop runs X11 (or Wayland via XWayland/xcb); keep xcb, wayland,
    # offscreen (used by --screenshot without a display) and minimal
    "PySide6/Qt/plugins/platforms/libqeglfs", "PySide6/Qt/plugins/platforms/libqlinuxfb",
    "PySide6/Qt/plugins/platforms/libqvnc", "PySide6/Qt/plugins/platforms/libqvkkhrdisplay",
    "PySide6/Qt/plugins/platforms/libqminimalegl", "PySide6/Qt/plugins/egldeviceintegrations/",
    # QML tooling, SQL drivers, network/TLS plugins: no QML, SQL or network access
    "PySide6/Qt/plugins/qmltooling/", "PySide6/Qt/plugins/sqldrivers/",
    "PySide6/Qt/plugins/tls/", "PySide6/Qt/plugins/networkinformation/",
    "PySide6/Qt/plugins/designer/",
    # the GTK3 platform theme would bundle the build machine's GTK/cairo/atk/pango (~25 MB)
    # and crash against a different host GTK theme engine; Qt's own Fusion style is used
    # instead (the xdg-desktop-portal theme, for native file dialogs, stays)
    "PySide6/Qt/plugins/platformthemes/libqgtk3",
)
DROP_NAMES = (
    # Qt libraries only the dropped plugins above need
    "libQt6EglFSDeviceIntegration", "libQt6EglFsKmsSupport", "libQt6EglFsKmsGbmSupport",
    "libQt6Qml", "libQt6Quick", "libQt6Sql", "libQt6Network", "libQt6Test",
    "libQt6Designer", "libQt6Help", "libQt6Pdf", "libQt6VirtualKeyboard",
)


def keep(entry) -> bool:
    dest = entry[0].replace("\\", "/")
    if dest.startswith(DROP_PREFIXES):
        return False
    name = dest.rsplit("/", 1)[-1]
    return not name.startswith(DROP_NAMES)


def prune_orphans(binaries: list) -> list:
    """Drop top-level system libraries that no remaining binary links against (Linux).

    PyInstaller resolves shared-library dependencies during Analysis, so the libraries a
    dropped plugin needed (libqgtk3 -> libgtk-3, libgdk, cairo, pango, atk, ...) are
    already in the TOC. Keep a top-level ``lib*.so*`` only if it is reachable through
    DT_NEEDED (as resolved by ldd) from what stays: extension modules, Qt libraries and
    plugins, package-local libraries (``numpy.libs/``, ``vtkmodules/`` ...) and libpython.
    """
    if sys.platform != "linux":
        return binaries
    from PyInstaller.depend.bindepend import get_imports

    def top_level_lib(dest: str) -> bool:
        return "/" not in dest and dest.startswith("lib") and ".cpython-" not in dest \
            and not dest.startswith("libpython")

    by_name = {e[0]: e for e in binaries if top_level_lib(e[0].replace("\\", "/"))}
    needed: set[str] = set()
    todo = [e for e in binaries if e[0] not in by_name]
    while todo:
        entry = todo.pop()
        for name, _path in get_imports(entry[1]):
            base = os.path.basename(name)
            if base in by_name and base not in needed:
                needed.add(base)
                todo.append(by_name[base])
    orphans = sorted(set(by_name) - needed)
    if orphans:
        print(f"cablegrasp.spec: dropping {len(orphans)} unreferenced system libraries: "
              + " ".join(orphans))
    return [e for e in binaries if e[0] not in by_name or e[0] in needed]


def lean(analysis) -> None:
    """Filter an Analysis' binaries and data in place (see DROP_PREFIXES / DROP_NAMES)."""
    analysis.binaries = prune_orphans([e for e in analysis.binaries if keep(e)])
    analysis.datas = [e for e in analysis.datas if keep(e)]


# The compiled kernels (numba, cache=True; contact and rod) need their source FILE: numba's cache
# is keyed on it and refuses to cache (the solver then compiles them in every process,
# tens of seconds) for a module that exists only inside the archive. Collected as .py
# files, they import from _internal/solver/contact/ and cache next to themselves (or in
# the user's cache folder when the bundle is read-only, solver/jit.py), so the
# compile time is paid once per installation.
def compiled_modules(root: Path) -> dict[str, str]:
    """Every solver module with cached numba kernels (they ask ``solver.jit.cache_enabled``
    whether their cache folder is writable), and solver.jit itself, collected as .py."""
    out = {"solver.jit": "py"}
    for path in sorted((root / "solver").rglob("*.py")):
        if "from solver.jit import cache_enabled" in path.read_text(encoding="utf-8"):
            out[".".join(path.relative_to(root).with_suffix("").parts)] = "py"
    return out


KERNELS = compiled_modules(ROOT)

COMMON = dict(
    pathex=[str(ROOT)],
    datas=DATAS,
    runtime_hooks=[],
    noarchive=False,
    module_collection_mode=KERNELS,
)

# --------------------------------------------------------------------------- solver
a_solver = Analysis(  # noqa: F821  (PyInstaller spec globals)
    [str(ROOT / "installer" / "entry_solver.py")],
    hiddenimports=SOLVER_HIDDEN,
    # the report's plots use Agg only (solver/plots.py: matplotlib.use("Agg"))
    hooksconfig={"matplotlib": {"backends": ["Agg"]}},
    excludes=NEVER_IMPORTED + GUI_STACK,
    **COMMON,
)
lean(a_solver)
pyz_solver = PYZ(a_solver.pure)  # noqa: F821
exe_solver = EXE(  # noqa: F821
    pyz_solver,
    a_solver.scripts,
    [],
    exclude_binaries=True,
    name="cablegrasp-solver",
    console=True,  # a command-line tool: keep stdout/stderr (also on Windows)
    strip=STRIP,
    upx=False,  # UPX-packed Qt/VTK libraries break or trigger virus scanners
)

# --------------------------------------------------------------------------- desktop
a_desktop = Analysis(  # noqa: F821
    [str(ROOT / "installer" / "entry_desktop.py")],
    hiddenimports=DESKTOP_HIDDEN,
    hooksconfig={"matplotlib": {"backends": ["Agg", "QtAgg"]}},
    excludes=NEVER_IMPORTED + QT_UNUSED,
    **COMMON,
)
lean(a_desktop)
pyz_desktop = PYZ(a_desktop.pure)  # noqa: F821
exe_desktop = EXE(  # noqa: F821
    pyz_desktop,
    a_desktop.scripts,
    [],
    exclude_binaries=True,
    name="cablegrasp",
    # Windows: a windowed app without a console window. --screenshot/--help output then
    # goes nowhere; use cablegrasp-solver for scripted runs. No effect on Linux.
    console=not IS_WIN,
    strip=STRIP,
    upx=False,
)

coll = COLLECT(  # noqa: F821
    exe_desktop,
    exe_solver,
    a_desktop.binaries,
    a_desktop.datas,
    a_solver.binaries,
    a_solver.datas,
    strip=STRIP,
    upx=False,
    name="cablegrasp",
)
