"""Walking a TOML table with key paths: the checks every scenario key shares.

Every error is an `InputError` naming the file, the key path (``cables[1].EI1``) and the
reason.
"""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import Any

import numpy as np

from solver.errors import InputError
from solver.scenario import limits
from solver.scenario.limits import Limit
from solver.scenario.model import PoseSpec
from solver.units import ANGLE, DIMENSIONLESS, LENGTH, Dimension, parse_quantity, parse_vector


class TableReader:
    """Walks a TOML table, tracking the key path and refusing unknown keys."""

    def __init__(self, file: Path, base: Path):
        self.file = file
        self.base = base
        self.warnings: list[str] = []  # allowed but worth a look; `check` prints them

    def warn(self, field_: str, text: str) -> None:
        self.warnings.append(f"{field_}: {text}")

    def bounded(self, value: float, path: str, limit: Limit | None) -> float:
        """``value`` if it lies in ``limit`` (None: no limit), else an InputError."""
        if limit is not None:
            why = limit.violation(value)
            if why:
                raise self.err(path, why)
        return value

    def err(self, field_: str, reason: str) -> InputError:
        return InputError(reason, file=self.file, field=field_)

    def table(self, data: Any, path: str, allowed: set[str], required: set[str] = frozenset()
              ) -> dict:
        if not isinstance(data, dict):
            raise self.err(path, f"expected a table, got {type(data).__name__}")
        for key in data:
            if key not in allowed:
                hint = difflib.get_close_matches(key, sorted(allowed), n=1, cutoff=0.5)
                reason = f"unknown key {key!r}"
                reason += f"; did you mean {hint[0]!r}?" if hint else (
                    f"; allowed keys: {', '.join(sorted(allowed))}")
                raise self.err(_join(path, key), reason)
        for key in sorted(required):
            if key not in data:
                raise self.err(_join(path, key), "missing required key")
        return data

    def qty(self, data: dict, key: str, path: str, dim: Dimension, default=None, *,
            require_unit: bool = False, positive: bool = False, nonneg: bool = False,
            limit: Limit | None = None):
        if key not in data:
            return default
        p = _join(path, key)
        v = parse_quantity(data[key], dim, field=p, file=str(self.file),
                           require_unit=require_unit)
        if positive and v <= 0:
            raise self.err(p, f"must be positive, got {data[key]!r}")
        if nonneg and v < 0:
            raise self.err(p, f"must not be negative, got {data[key]!r}")
        return self.bounded(v, p, limit)

    def vec(self, data: dict, key: str, path: str, dim: Dimension, n: int, default=None, *,
            require_unit: bool = False, limit: Limit | None = None):
        """A list of ``n`` quantities; ``limit`` bounds each component."""
        if key not in data:
            return default
        p = _join(path, key)
        v = parse_vector(data[key], dim, n, field=p, file=str(self.file),
                         require_unit=require_unit)
        for i, x in enumerate(v):
            self.bounded(x, f"{p}[{i}]", limit)
        return v

    def string(self, data: dict, key: str, path: str, default=None, choices=None):
        if key not in data:
            return default
        v = data[key]
        if not isinstance(v, str):
            raise self.err(_join(path, key), f"expected a string, got {v!r}")
        bad = [c for c in v if ord(c) < 32 and c not in "\t"]
        if bad:
            raise self.err(_join(path, key), f"contains the control character {bad[0]!r}")
        if choices is not None and v not in choices:
            hint = difflib.get_close_matches(v, choices, n=1)
            raise self.err(_join(path, key), f"{v!r} is not one of {', '.join(choices)}"
                           + (f"; did you mean {hint[0]!r}?" if hint else ""))
        return v

    def boolean(self, data: dict, key: str, path: str, default: bool = False) -> bool:
        """A TOML ``true`` / ``false`` (a string "true" or a number is refused)."""
        if key not in data:
            return default
        v = data[key]
        if not isinstance(v, bool):
            raise self.err(_join(path, key), f"expected true or false, got {_short(v)}")
        return v

    def integer(self, data: dict, key: str, path: str, default=None, minimum=None,
                limit: Limit | None = None):
        if key not in data:
            return default
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.err(_join(path, key), f"expected an integer, got {_short(v)}")
        if minimum is not None and v < minimum:
            raise self.err(_join(path, key), f"must be at least {minimum}, got {v}")
        if limit is not None and not limit.lo <= v <= limit.hi:
            raise self.err(_join(path, key), f"{v} is outside the range "
                           f"{limit.lo:g} … {limit.hi:g}")
        return v

    def file_path(self, data: dict, key: str, path: str, suffixes=None) -> Path | None:
        if key not in data:
            return None
        return self.path_value(data[key], _join(path, key), suffixes)

    def path_value(self, v: Any, field_: str, suffixes=None) -> Path:
        """The file a path text ``v`` (relative to the scenario's folder) names."""
        if not isinstance(v, str) or not v.strip():
            raise self.err(field_, f"expected a file path, got {_short(v)}")
        bad = [c for c in v if ord(c) < 32]
        if bad:
            raise self.err(field_, f"contains the control character {bad[0]!r}")
        return existing_file(self.base / v, v, suffixes, file=self.file, field=field_)

    def pose(self, data: Any, path: str) -> PoseSpec:
        d = self.table(data, path, {"position", "rpy", "quat_wxyz"}, {"position"})
        pos = self.vec(d, "position", path, LENGTH, 3, limit=limits.POSITION)
        if "rpy" in d and "quat_wxyz" in d:
            raise self.err(path, "give either rpy or quat_wxyz, not both")
        if "quat_wxyz" in d:
            q = self.vec(d, "quat_wxyz", path, DIMENSIONLESS, 4, limit=limits.QUATERNION)
            norm = float(np.linalg.norm(q))
            if norm < 1e-12:
                raise self.err(_join(path, "quat_wxyz"), "quaternion has zero length")
            if abs(norm - 1.0) > limits.QUAT_NORM_TOLERANCE:
                self.warn(_join(path, "quat_wxyz"), f"|q| = {norm:.9g} is not 1; the "
                          "quaternion is normalised")
            return PoseSpec(pos, None, q)
        rpy = self.vec(d, "rpy", path, ANGLE, 3, default=(0.0, 0.0, 0.0), require_unit=True,
                       limit=limits.ANGLE)
        return PoseSpec(pos, rpy, None)


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _short(value: Any, n: int = 60) -> str:
    """``repr(value)`` cut to ``n`` characters (a 1000-deep array stays one short line)."""
    text = repr(value) if not isinstance(value, list | dict) else type(value).__name__
    return text if len(text) <= n else text[: n - 1] + "…"


def existing_file(path: Path, written: str, suffixes=None, *, file: Path,
                  field: str) -> Path:
    """``path`` resolved, of one of ``suffixes``, an existing regular file; or InputError.

    A symlink loop, a name too long for the system or a folder are refused by name.
    """
    try:
        p = path.resolve()
        ok = p.is_file()
    except (OSError, RuntimeError, ValueError) as exc:  # RuntimeError: symlink loop
        reason = getattr(exc, "strerror", None) or str(exc)
        raise InputError(f"{written!r}: cannot open the file: {reason}", file=file,
                         field=field) from None
    if suffixes and p.suffix.lower() not in suffixes:
        raise InputError(f"{written!r}: unsupported file type {p.suffix!r} "
                         f"(expected one of {', '.join(suffixes)})", file=file, field=field)
    if not ok:
        raise InputError(f"file not found: {written!r} (looked for {p})", file=file,
                         field=field)
    return p


def array(r: TableReader, data: dict, key: str, path: str) -> list:
    v = data.get(key, [])
    if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
        raise r.err(_join(path, key), f"expected an array of tables ([[{key}]])")
    return v

