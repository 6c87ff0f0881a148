"""The one error hierarchy of CableGrasp.

- :class:`CableGraspError` — the base of every error the solver raises on purpose.
- :class:`InputError` — bad user input: names the file, the field (a key path such as
  ``cables[1].EI1``) and the reason; the CLI prints it on one line, exit status 2.
- :class:`Cancelled` — the user (or a caller's ``cancel()``) stopped a running solve.
  There is exactly one such class: every stage raises this one.
- :class:`SolveError` — a solve that cannot be completed although the input is valid;
  the message names the cable, the waypoint and what failed; exit status 1.
"""

from __future__ import annotations

from pathlib import Path


class CableGraspError(Exception):
    """Base class of every error CableGrasp raises on purpose."""


class InputError(CableGraspError, ValueError):
    """Bad user input: names the file, the field (key path) and the reason."""

    def __init__(self, reason: str, *, file: str | Path | None = None, field: str | None = None):
        self.reason = reason
        self.file = str(file) if file is not None else None
        self.field = field
        super().__init__(self.one_line())

    def one_line(self) -> str:
        parts = []
        if self.file:
            parts.append(self.file)
        if self.field:
            parts.append(self.field)
        where = ": ".join(parts)
        text = f"{where}: {self.reason}" if where else self.reason
        return " ".join(text.split())

    def with_context(self, *, file: str | Path | None = None, field: str | None = None,
                     prefix: str | None = None) -> InputError:
        """A copy with file/field filled in where they were missing (or prefixed)."""
        new_field = self.field
        if prefix:
            new_field = f"{prefix}.{self.field}" if self.field else prefix
        elif field and not self.field:
            new_field = field
        return InputError(self.reason, file=self.file or file, field=new_field)


class Cancelled(CableGraspError):
    """A running solve was cancelled (``cancel()`` returned True)."""


class SolveError(CableGraspError, RuntimeError):
    """A solve that cannot be completed although the input is valid (exit status 1).

    ``cable`` and ``waypoint`` (1-based) say where, ``what`` what failed.
    """

    def __init__(self, what: str, *, cable: str | None = None, waypoint: int | None = None):
        self.what = what
        self.cable = cable
        self.waypoint = waypoint
        super().__init__(self.one_line())

    def one_line(self) -> str:
        where = []
        if self.cable is not None:
            where.append(f"cable {self.cable!r}")
        if self.waypoint is not None:
            where.append(f"WP {self.waypoint}")
        text = f"{', '.join(where)}: {self.what}" if where else self.what
        return " ".join(text.split())
