"""Small shared widgets: a quantity line edit validated with pint (solver.units)."""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtGui import QColor
from PySide6.QtWidgets import QLineEdit, QWidget

from solver.errors import InputError
from solver.units import Q_, Dimension, parse_quantity

INVALID_COLOR = QColor(255, 200, 200)
INVALID_STYLE = "QLineEdit { background: #ffc8c8; }"


def display_text(value_si: float, unit: str, digits: int = 6) -> str:
    """A short text of an SI value in ``unit`` (``digits`` significant digits)."""
    if not unit:
        return f"{value_si:.{digits}g}"
    factor = Q_(1.0, unit).to_base_units().magnitude
    return f"{value_si / factor:.{digits}g} {unit}"


def check_quantity(text: str, dim: Dimension, *, positive: bool = False,
                   nonneg: bool = False) -> tuple[float | None, str]:
    """Parse ``text`` as a quantity of ``dim``: (SI value, "") or (None, reason)."""
    try:
        value = parse_quantity(text, dim)
    except InputError as exc:
        return None, exc.reason
    if positive and value <= 0:
        return None, f"must be positive, got {text!r}"
    if nonneg and value < 0:
        return None, f"must not be negative, got {text!r}"
    return value, ""


class QuantityEdit(QLineEdit):
    """A line edit for one quantity with unit; emits :attr:`committed` (SI float) when a
    valid value is entered. An invalid text turns the field red with the reason as tooltip
    and is never committed."""

    committed = Signal(float)

    def __init__(self, dim: Dimension, unit: str, *, positive: bool = False,
                 nonneg: bool = False, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.dim = dim
        self.unit = unit
        self.positive = positive
        self.nonneg = nonneg
        self._value: float | None = None
        self._shown = ""
        self.setMinimumWidth(70)
        self.editingFinished.connect(self._on_finished)

    def set_value(self, value_si: float) -> None:
        """Show ``value_si`` in the display unit (no signal)."""
        self._value = float(value_si)
        self.blockSignals(True)
        self.setText(display_text(value_si, self.unit))
        self._shown = self.text()
        self.blockSignals(False)
        self._mark("")

    def value(self) -> float | None:
        """The last valid value (SI)."""
        return self._value

    def is_valid(self) -> bool:
        return not self.styleSheet()

    def _mark(self, reason: str) -> None:
        self.setStyleSheet(INVALID_STYLE if reason else "")
        self.setToolTip(reason)

    def _on_finished(self) -> None:
        if self.text() == self._shown and self._value is not None:
            self._mark("")
            return
        value, reason = check_quantity(self.text(), self.dim, positive=self.positive,
                                       nonneg=self.nonneg)
        self._mark(reason)
        if value is None:
            return
        if self._value is None or value != self._value:
            self._value = value
            self._shown = self.text()
            self.committed.emit(value)
