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
from solver.scenario.model import PoseSpec
from solver.units import ANGLE, DIMENSIONLESS, LENGTH, Dimension, parse_quantity, parse_vector


class TableReader:
    """Walks a TOML table, tracking the key path and refusing unknown keys."""

    def __init__(self, file: Path, base: Path):
        self.file = file
        self.base = base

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
            require_unit: bool = False, positive: bool = False, nonneg: bool = False):
        if key not in data:
            return default
        p = _join(path, key)
        v = parse_quantity(data[key], dim, field=p, file=str(self.file),
                           require_unit=require_unit)
        if positive and v <= 0:
            raise self.err(p, f"must be positive, got {data[key]!r}")
        if nonneg and v < 0:
            raise self.err(p, f"must not be negative, got {data[key]!r}")
        return v

    def vec(self, data: dict, key: str, path: str, dim: Dimension, n: int, default=None, *,
            require_unit: bool = False):
        if key not in data:
            return default
        return parse_vector(data[key], dim, n, field=_join(path, key), file=str(self.file),
                            require_unit=require_unit)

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

    def integer(self, data: dict, key: str, path: str, default=None, minimum=None):
        if key not in data:
            return default
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.err(_join(path, key), f"expected an integer, got {v!r}")
        if minimum is not None and v < minimum:
            raise self.err(_join(path, key), f"must be at least {minimum}, got {v}")
        return v

    def file_path(self, data: dict, key: str, path: str, suffixes=None) -> Path | None:
        if key not in data:
            return None
        v = data[key]
        if not isinstance(v, str) or not v.strip():
            raise self.err(_join(path, key), f"expected a file path, got {v!r}")
        p = (self.base / v).resolve()
        if suffixes and p.suffix.lower() not in suffixes:
            raise self.err(_join(path, key), f"{v!r}: unsupported file type {p.suffix!r} "
                           f"(expected one of {', '.join(suffixes)})")
        if not p.is_file():
            raise self.err(_join(path, key), f"file not found: {v!r} (looked for {p})")
        return p

    def pose(self, data: Any, path: str) -> PoseSpec:
        d = self.table(data, path, {"position", "rpy", "quat_wxyz"}, {"position"})
        pos = self.vec(d, "position", path, LENGTH, 3)
        if "rpy" in d and "quat_wxyz" in d:
            raise self.err(path, "give either rpy or quat_wxyz, not both")
        if "quat_wxyz" in d:
            q = self.vec(d, "quat_wxyz", path, DIMENSIONLESS, 4)
            if np.linalg.norm(q) < 1e-12:
                raise self.err(_join(path, "quat_wxyz"), "quaternion has zero length")
            return PoseSpec(pos, None, q)
        rpy = self.vec(d, "rpy", path, ANGLE, 3, default=(0.0, 0.0, 0.0), require_unit=True)
        return PoseSpec(pos, rpy, None)


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key



def array(r: TableReader, data: dict, key: str, path: str) -> list:
    v = data.get(key, [])
    if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
        raise r.err(_join(path, key), f"expected an array of tables ([[{key}]])")
    return v

