"""Cable-wrench tables (SPEC section 5): wrenches measured or exported elsewhere, CCI frame."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from solver.errors import InputError
from solver.scenario import limits

WRENCH_TABLE_HEADER = ["waypoint", "gripper", "Fx_N", "Fy_N", "Fz_N", "Tx_Nm", "Ty_Nm", "Tz_Nm"]


def read_wrench_table(path: Path, field: str = "wrench_table"
                      ) -> dict[tuple[int, str], np.ndarray]:
    """Read a cable-wrench CSV (SPEC section 5): {(waypoint, gripper): wrench in CCI frame}."""
    out: dict[tuple[int, str], np.ndarray] = {}
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:  # -sig: Excel's BOM
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise InputError(f"cannot read the wrench table: {exc.strerror}", file=path,
                         field=field) from None
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text ({exc.reason} at byte {exc.start}); save the table "
                         "as CSV UTF-8", file=path, field=field) from None
    except csv.Error as exc:
        raise InputError(f"not a readable CSV file: {exc}", file=path, field=field) from None
    if not rows or [h.strip() for h in rows[0]] != WRENCH_TABLE_HEADER:
        raise InputError(f"the header must be exactly {','.join(WRENCH_TABLE_HEADER)}",
                         file=path, field=f"{field} line 1")
    if len(rows) - 1 > limits.WRENCH_TABLE_ROWS:
        raise InputError(f"{len(rows) - 1} rows; at most {limits.WRENCH_TABLE_ROWS:g} "
                         f"({limits.WAYPOINTS.hi:g} waypoints × 2 grippers)", file=path,
                         field=field)
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        where = f"{field} line {lineno}"
        if len(row) != len(WRENCH_TABLE_HEADER):
            raise InputError(f"expected {len(WRENCH_TABLE_HEADER)} columns, got {len(row)}",
                             file=path, field=where)
        try:
            wp = int(row[0])
        except ValueError:
            raise InputError(f"waypoint {row[0]!r} is not an integer", file=path,
                             field=where) from None
        if not 1 <= wp <= limits.WAYPOINTS.hi:
            raise InputError(f"waypoint must be 1 … {limits.WAYPOINTS.hi:g}, got {wp}",
                             file=path, field=where)
        gripper = row[1].strip()
        if gripper not in ("a", "b"):
            raise InputError(f"gripper must be 'a' or 'b', got {gripper!r}", file=path,
                             field=where)
        try:
            w = np.array([float(c) for c in row[2:]])
        except ValueError:
            raise InputError("wrench values must be numbers (N, N·m)", file=path,
                             field=where) from None
        if not np.all(np.isfinite(w)):
            raise InputError("wrench values must be finite", file=path, field=where)
        for col, value in zip(WRENCH_TABLE_HEADER[2:], w, strict=True):
            why = (limits.FORCE_COMPONENT if col.startswith("F")
                   else limits.TORQUE_COMPONENT).violation(float(value))
            if why:
                raise InputError(f"{col} {why}", file=path, field=where)
        if (wp, gripper) in out:
            raise InputError(f"duplicate row for waypoint {wp}, gripper {gripper}", file=path,
                             field=where)
        out[(wp, gripper)] = w
    if not out:
        raise InputError("the wrench table has no rows", file=path, field=field)
    wps = sorted({k[0] for k in out})
    if wps != list(range(1, wps[-1] + 1)):
        raise InputError(f"waypoints must run 1…N without gaps, got {wps}", file=path,
                         field=field)
    grippers = {k[1] for k in out}
    for g in grippers:
        for wp in wps:
            if (wp, g) not in out:
                raise InputError(f"gripper {g} has no row for waypoint {wp}", file=path,
                                 field=field)
    return out
