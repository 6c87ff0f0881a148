"""Reading a TOML input file (scenario, sweep, cable type, gripper catalogue) with the
errors every reader gives: one :class:`~solver.errors.InputError` naming the file and why.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from solver.errors import InputError


def read_toml(path: str | Path, what: str = "file", max_bytes: int | None = None,
              too_large_hint: str = "") -> dict:
    """The TOML document of ``path`` (UTF-8, an editor's BOM accepted).

    ``what`` names the file in "… not found"; ``max_bytes``: refuse larger files (a person
    writes these; ``too_large_hint`` says where the bulk belongs).
    """
    file = Path(path)
    try:
        raw = file.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{what} not found", file=file) from None
    except OSError as exc:
        raise InputError(f"cannot read the file: {exc.strerror}", file=file) from None
    if max_bytes is not None and len(raw) > max_bytes:
        raise InputError(f"the file has {len(raw)} bytes; a {what} is at most {max_bytes}"
                         f"{too_large_hint}", file=file)
    try:
        return tomllib.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text ({exc.reason} at byte {exc.start})",
                         file=file) from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"TOML syntax error: {exc}", file=file) from None
    except RecursionError:
        raise InputError("arrays or tables are nested too deeply", file=file) from None
