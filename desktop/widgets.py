"""Small shared widgets: a quantity line edit validated with pint (solver.units) and the
note beneath a row of such fields that says why a value was refused."""

from __future__ import annotations

from PySide6.QtCore import QPoint, QRect, QSize, Qt, Signal
from PySide6.QtGui import QColor
from PySide6.QtWidgets import QFormLayout, QLabel, QLayout, QLineEdit, QWidget

from solver.errors import InputError
from solver.scenario.limits import Limit
from solver.scenario.write import unit_of
from solver.units import Dimension, format_quantity, parse_quantity

INVALID_COLOR = QColor(255, 200, 200)
INVALID_STYLE = "QLineEdit { background: #ffc8c8; }"
NOTE_STYLE = "color: #b00000;"  # the reason under a refused field or table


def display_text(value_si: float, unit: str, digits: int = 6) -> str:
    """A short text of an SI value in ``unit`` (``digits`` significant digits; plain units
    without importing pint: :func:`solver.units.format_quantity`)."""
    if not unit:
        return f"{value_si:.{digits}g}"
    return format_quantity(value_si, unit, digits, exact=False)


def check_quantity(text: str, dim: Dimension, *, positive: bool = False,
                   nonneg: bool = False, limit: Limit | None = None
                   ) -> tuple[float | None, str]:
    """Parse ``text`` as a quantity of ``dim``: (SI value, "") or (None, reason).

    ``limit``: the scenario reader's physical range of the value (solver.scenario.limits),
    so that the GUI refuses what the file would."""
    try:
        value = parse_quantity(text, dim)
    except InputError as exc:
        return None, exc.reason
    if positive and value <= 0:
        return None, f"must be positive, got {text!r}"
    if nonneg and value < 0:
        return None, f"must not be negative, got {text!r}"
    why = limit.violation(value) if limit is not None else None
    if why:
        return None, why
    return value, ""


class QuantityEdit(QLineEdit):
    """A line edit for one quantity with unit; emits :attr:`committed` (SI float) when a
    valid value is entered. An invalid text turns the field red, is never committed, and
    its reason goes to the tooltip and to :attr:`reason_changed` (str, "" when valid
    again), which a :class:`FieldNote` beneath the field and the status bar show."""

    committed = Signal(float)
    reason_changed = Signal(str)

    def __init__(self, dim: Dimension, unit: str, *, positive: bool = False,
                 nonneg: bool = False, limit: Limit | None = None, digits: int = 6,
                 parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.digits = digits  # significant digits shown (what is typed is kept exact)
        self.dim = dim
        self.unit = unit
        self.positive = positive
        self.nonneg = nonneg
        self.limit = limit
        self.reason = ""
        self.typed_unit: str | None = None  # the unit of the text the user committed
        self._value: float | None = None
        self._shown = ""
        self._tip: str | None = None  # the field's own tooltip, kept beside a reason
        self.setMinimumWidth(70)
        self.editingFinished.connect(self._on_finished)

    def set_value(self, value_si: float) -> None:
        """Show ``value_si`` in the display unit (no signal)."""
        self._value = float(value_si)
        self.typed_unit = None
        self.blockSignals(True)
        self.setText(display_text(value_si, self.unit, self.digits))
        self.setCursorPosition(0)  # the start of a long value, not its unit
        self._shown = self.text()
        self.blockSignals(False)
        self._mark("")

    def value(self) -> float | None:
        """The last valid value (SI)."""
        return self._value

    def is_valid(self) -> bool:
        return not self.styleSheet()

    def _mark(self, reason: str) -> None:
        if self._tip is None:
            self._tip = self.toolTip()
        self.setStyleSheet(INVALID_STYLE if reason else "")
        self.setToolTip("\n".join(t for t in (reason, self._tip) if t))
        if reason != self.reason:
            self.reason = reason
            self.reason_changed.emit(reason)

    def _on_finished(self) -> None:
        if self.text() == self._shown and self._value is not None:
            self._mark("")
            return
        value, reason = check_quantity(self.text(), self.dim, positive=self.positive,
                                       nonneg=self.nonneg, limit=self.limit)
        self._mark(reason)
        if value is None:
            return
        if self._value is None or value != self._value:
            self._value = value
            self._shown = self.text()
            self.typed_unit = unit_of(self.text())
            self.committed.emit(value)


class FieldNote(QLabel):
    """The reason a field of a row was refused, shown in red directly beneath the row and
    hidden while every field is valid; ``feedback(text, is_error)`` carries the same text
    to the status bar ("" when the row is valid again).

    ``name`` names the row ("removal height"); ``parts`` the fields of a vector row
    ("x", "y", "z") so that the note says which component is wrong.
    """

    feedback = Signal(str, bool)

    def __init__(self, name: str, edits: list[QuantityEdit], parts: tuple[str, ...] = (),
                 parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.name = name
        self.edits = list(edits)
        self.parts = parts
        self.setStyleSheet(NOTE_STYLE)
        self.setWordWrap(True)
        self.setVisible(False)
        for e in self.edits:
            e.reason_changed.connect(lambda _r: self._update())

    def _update(self) -> None:
        bad = [(self.parts[i] if i < len(self.parts) else "", e.reason)
               for i, e in enumerate(self.edits) if e.reason]
        text = "; ".join(f"{' '.join(w for w in (self.name, part) if w)}: {why}"
                         for part, why in bad)
        if text == self.text():
            return
        self.setText(text)
        self.setVisible(bool(text))
        self.feedback.emit(text, bool(text))


def add_row(form: QFormLayout, label: str, field: QWidget | object, edits: list[QuantityEdit],
            parts: tuple[str, ...] = ()) -> FieldNote:
    """A form row ``label: field`` (a widget or layout) and, directly beneath it, the
    note that says why one of its quantity fields was refused (hidden while valid)."""
    form.addRow(label, field)
    note = FieldNote(label, edits, parts)
    form.addRow(note)
    return note


class FlowLayout(QLayout):
    """Lays its items out left to right and wraps them onto the next line where the
    width runs out (Qt's flow-layout example): a row of fields that fits a narrow
    window in two or three lines and a wide one in one."""

    def __init__(self, parent: QWidget | None = None, spacing: int = 6) -> None:
        super().__init__(parent)
        self._items: list = []
        self.setSpacing(spacing)
        self.setContentsMargins(0, 0, 0, 0)

    def addItem(self, item) -> None:  # noqa: N802 - Qt API
        self._items.append(item)

    def count(self) -> int:
        return len(self._items)

    def itemAt(self, index: int):  # noqa: N802 - Qt API
        return self._items[index] if 0 <= index < len(self._items) else None

    def takeAt(self, index: int):  # noqa: N802 - Qt API
        return self._items.pop(index) if 0 <= index < len(self._items) else None

    def expandingDirections(self):  # noqa: N802 - Qt API
        return Qt.Orientation(0)

    def hasHeightForWidth(self) -> bool:  # noqa: N802 - Qt API
        return True

    def heightForWidth(self, width: int) -> int:  # noqa: N802 - Qt API
        return self._place(QRect(0, 0, width, 0), move=False)

    def setGeometry(self, rect: QRect) -> None:  # noqa: N802 - Qt API
        super().setGeometry(rect)
        self._place(rect, move=True)

    def sizeHint(self) -> QSize:  # noqa: N802 - Qt API
        return self.minimumSize()

    def minimumSize(self) -> QSize:  # noqa: N802 - Qt API
        size = QSize()
        for item in self._items:
            size = size.expandedTo(item.minimumSize())
        m = self.contentsMargins()
        return size + QSize(m.left() + m.right(), m.top() + m.bottom())

    def _place(self, rect: QRect, *, move: bool) -> int:
        m = self.contentsMargins()
        r = rect.adjusted(m.left(), m.top(), -m.right(), -m.bottom())
        x, y, line = r.x(), r.y(), 0
        gap = self.spacing()
        for item in self._items:
            if item.widget() is not None and item.widget().isHidden():
                continue
            hint = item.sizeHint()
            if x + hint.width() > r.right() + 1 and line > 0:
                x, y, line = r.x(), y + line + gap, 0
            if move:
                item.setGeometry(QRect(QPoint(x, y), hint))
            x += hint.width() + gap
            line = max(line, hint.height())
        return y + line - rect.y() + m.bottom()
