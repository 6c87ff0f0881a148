"""Error types shared by every part of the solver.

`InputError` is the one error a user sees for bad input: it names the file, the field
(a key path such as ``cables[1].EI1``) and the reason, and the CLI turns it into a
one-line message with exit status 2.
"""

from __future__ import annotations

from pathlib import Path


class InputError(ValueError):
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


class SolverError(RuntimeError):
    """A numerical failure inside the solver that is not the user's fault."""
