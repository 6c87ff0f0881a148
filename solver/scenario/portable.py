"""A scenario's file paths made relative to its own folder, and back.

In memory a :class:`~solver.scenario.model.Scenario` holds absolute paths (the reader
resolves them against the scenario file). A result that leaves the process (pickled to a
worker, stored by a sweep) must not carry paths that only this machine has, so it holds
the scenario with every path relative to the scenario file's folder and ``path`` reduced
to the file's name — what the TOML file itself says. :func:`rebased` turns such a
scenario back into absolute paths below a folder.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from pathlib import Path, PurePath
from typing import Any


def _map_paths(obj: Any, fn: Callable[[Path], Path]) -> Any:
    """``obj`` with ``fn`` applied to every path inside its dataclasses and tuples."""
    if isinstance(obj, PurePath):
        return fn(Path(obj))
    if isinstance(obj, tuple):
        return tuple(_map_paths(v, fn) for v in obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        changes = {}
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            new = _map_paths(value, fn)
            if new is not value:
                changes[f.name] = new
        return dataclasses.replace(obj, **changes) if changes else obj
    return obj


def relative_paths(sc):
    """``sc`` with every path relative to its file's folder (POSIX separators) and
    ``sc.path`` = the file's name. Without ``sc.path`` paths are taken relative to the
    current folder. A path that cannot be made relative (another drive) stays absolute.
    Idempotent: a scenario that is already relative comes back unchanged."""
    base = Path(sc.path).parent if sc.path else Path.cwd()

    def rel(p: Path) -> Path:
        if not p.is_absolute():
            return p
        try:
            return Path(Path(os.path.relpath(p, base)).as_posix())
        except ValueError:  # Windows: another drive
            return p

    out = _map_paths(dataclasses.replace(sc, path=None), rel)
    return dataclasses.replace(out, path=Path(Path(sc.path).name) if sc.path else None)


def rebased(sc, folder: str | Path):
    """A scenario whose paths are relative (:func:`relative_paths`) with absolute paths
    below ``folder`` again (``sc.path`` too); absolute paths are kept as they are."""
    folder = Path(folder).resolve()

    def absolute(p: Path) -> Path:
        return p if p.is_absolute() else Path(os.path.normpath(folder / p))

    return _map_paths(sc, absolute)
