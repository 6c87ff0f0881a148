"""Where the compiled kernels (numba, ``cache=True``) keep their machine code.

numba caches next to the module (``__pycache__``) when that folder is writable, else in
``NUMBA_CACHE_DIR``, else in its user-wide cache folder; if none is usable, decorating a
function with ``cache=True`` raises. :func:`cache_enabled` makes the choice up front:

1. ``NUMBA_CACHE_DIR`` set by the user: numba uses it.
2. The module's source file exists and its folder is writable: in-tree (a checkout, a
   user install, the one-folder bundle, whose installer/cablegrasp.spec ships the kernel
   sources as files for this).
3. Otherwise a per-user folder (``$XDG_CACHE_HOME`` or ``~/.cache`` on Linux,
   ``%LOCALAPPDATA%`` on Windows, ``~/Library/Caches`` on macOS) + ``cablegrasp/numba``,
   set as ``NUMBA_CACHE_DIR`` for this process.
4. No writable place or no source file: no cache (the kernels compile once per process).

So the compile time (tens of seconds) is paid once per installation and user, not per run.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
import sys
import tempfile
import threading
from pathlib import Path


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
        return True
    except OSError:
        return False


def user_cache_root() -> Path:
    """CableGrasp's per-user cache folder (compiled kernels, pint's parsed units)."""
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "cablegrasp"


def user_cache_dir() -> Path:
    """The per-user cache folder of CableGrasp's compiled kernels."""
    return user_cache_root() / "numba"


#: SciPy's compiled tables of BLAS and LAPACK function pointers, which numba imports
#: (numba.np.linalg ``ensure_blas``/``ensure_lapack``): when it first compiles or loads a
#: function from its cache, its array-math registry checks that BLAS is there
_SCIPY_TABLES = ("scipy.linalg.cython_blas", "scipy.linalg.cython_lapack")
_TABLES_LOCK = threading.Lock()


def load_scipy_tables() -> None:
    """Load :data:`_SCIPY_TABLES` alone (~10 ms) and register them in ``sys.modules``.

    Importing ``scipy.linalg.cython_blas`` the usual way first imports the package
    ``scipy.linalg`` (~0.5 s of CPU, more than any other import of a run whose contact
    models come from the disk cache), of which numba uses nothing; numba then finds the
    tables registered. The package itself imports as usual when something uses it (the
    tables are then reached with ``from scipy.linalg import cython_blas`` or through
    ``sys.modules``, not as attributes of the package). Nothing happens where SciPy or
    the tables are missing or the package is already imported."""
    with _TABLES_LOCK:
        if "scipy.linalg" in sys.modules or all(n in sys.modules for n in _SCIPY_TABLES):
            return
        try:
            package = importlib.util.find_spec("scipy.linalg")
        except (ImportError, ValueError):
            return
        if package is None or not package.submodule_search_locations:
            return
        for name in _SCIPY_TABLES:
            spec = importlib.machinery.PathFinder.find_spec(
                name, list(package.submodule_search_locations))
            if spec is None or spec.loader is None or name in sys.modules:
                continue
            module = importlib.util.module_from_spec(spec)
            sys.modules[name] = module
            try:
                spec.loader.exec_module(module)
            except ImportError:
                del sys.modules[name]


_LOADER_LOCK = threading.Lock()


def load_cached_without_refresh() -> None:
    """Make numba load a cached kernel without first refreshing its whole compiler.

    numba's ``Cache.load_overload`` begins with ``target_context.refresh()``: on the first
    load of a process that imports ~40 of numba's implementation modules and installs
    their lowering and typing registries (~0.3-0.4 s of CPU, the largest part of loading
    a run's 19 kernels), none of which a cached kernel uses: its machine code is linked
    against numba's runtime (NRT) and C helpers only. This replaces the method with one
    that initialises the runtime (``rtsys.initialize``, as the refresh does first) and
    then loads exactly as numba does. A cache miss still compiles as before, and numba's
    compiler refreshes the contexts itself (``CompilerBase.__init__``), so a compile
    never sees them uninstalled. Other targets than the CPU keep numba's method. Done
    once per process; nothing happens where numba lacks the methods this relies on.
    ``tests/test_jit.py`` checks loads, misses and results in fresh processes."""
    from numba.core import caching

    with _LOADER_LOCK:
        original = caching.Cache.load_overload
        if getattr(original, "without_refresh", False) or not all(
                hasattr(caching.Cache, n)
                for n in ("_load_overload", "_guard_against_spurious_io_errors")):
            return
        from numba.core.cpu import CPUContext
        from numba.core.runtime import rtsys

        def load_overload(self, sig, target_context):
            if not isinstance(target_context, CPUContext):
                return original(self, sig, target_context)
            rtsys.initialize(target_context)
            with self._guard_against_spurious_io_errors():
                return self._load_overload(sig, target_context)

        load_overload.without_refresh = True
        load_overload.numbas = original  # numba's own method (tests compare the two)
        load_overload.__doc__ = original.__doc__
        caching.Cache.load_overload = load_overload


def cache_enabled(module_file: str) -> bool:
    """Whether the kernels of ``module_file`` can use numba's cache (see module doc)."""
    # every kernel module asks this before its first compile or cache load: the moment to
    # give numba SciPy's tables without SciPy's package, and its lighter cache loader
    load_scipy_tables()
    load_cached_without_refresh()
    if os.environ.get("NUMBA_CACHE_DIR"):
        return True
    source = Path(module_file)
    if not source.is_file():
        return False
    if _writable(source.parent / "__pycache__"):
        return True
    folder = user_cache_dir()
    if not _writable(folder):
        return False
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    import numba

    numba.config.CACHE_DIR = str(folder)
    return True
