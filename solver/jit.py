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

import os
import sys
import tempfile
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


def cache_enabled(module_file: str) -> bool:
    """Whether the kernels of ``module_file`` can use numba's cache (see module doc)."""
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
