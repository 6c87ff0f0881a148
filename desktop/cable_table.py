"""Cable table: name, library type, length and rod parameters, each cell a quantity."""

from __future__ import annotations

import dataclasses

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QBrush, QColor, QPalette
from PySide6.QtWidgets import (
    QComboBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QPushButton,
    QStyledItemDelegate,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from desktop.document import ScenarioDocument
from desktop.widgets import INVALID_COLOR, check_quantity, display_text
from solver.library import DISPLAY_UNITS, PARAMETERS, default_library
from solver.scenario import Cable
from solver.scenario.write import unit_of
from solver.units import LENGTH

INLINE = "(inline values)"
NO_PLUG = "(none)"
COLUMNS = ["name", "type", "length", *PARAMETERS, "plug A", "plug B", "trajectory"]
QUANTITY_COLUMNS = {"length": (LENGTH, "m"),
                    **{k: (dim, DISPLAY_UNITS[k]) for k, dim in PARAMETERS.items()}}
MEANINGS = {
    "name": "the cable's name (unique)",
    "type": "cable type from the library (fills the parameters) or inline values",
    "length": "cable length between the two clamps",
    "EA": "axial stiffness E·A",
    "EI1": "bending stiffness about the first cross-section axis",
    "EI2": "bending stiffness about the second cross-section axis",
    "GJ": "torsional stiffness G·J",
    "rho_L": "mass per unit length",
    "plug A": "plug held by gripper a (at s = 0)",
    "plug B": "plug held by gripper b (at s = L)",
    "trajectory": "automatic (from supply and mating poses), explicit waypoints or a "
                  "wrench table",
}
INVALID_ROLE = Qt.ItemDataRole.UserRole + 1  # the reason a cell was refused
OVERRIDE_COLOR = QColor("#fff1bf")  # a value that replaces the library type's


class _InvalidDelegate(QStyledItemDelegate):
    """Paints refused cells red also while they are selected."""

    def initStyleOption(self, option, index) -> None:  # noqa: N802 - Qt API
        super().initStyleOption(option, index)
        if index.data(INVALID_ROLE):
            option.palette.setColor(QPalette.ColorRole.Highlight, QColor("#c62828"))
            option.palette.setColor(QPalette.ColorRole.HighlightedText, QColor("#ffffff"))


class CableTable(QWidget):
    """Edits the scenario's cables. Every quantity cell is validated with pint; an invalid
    cell turns red (also while selected) with the reason as tooltip, below the table and
    in ``feedback(text, is_error)`` (the main window's status bar), and never reaches the
    scenario. Values that override the library type's are marked."""

    feedback = Signal(str, bool)

    def __init__(self, doc: ScenarioDocument, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.doc = doc
        self.library = default_library()
        self.table = QTableWidget(0, len(COLUMNS))
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Interactive)
        self.table.horizontalHeader().setStretchLastSection(True)
        self.table.itemChanged.connect(self._item_changed)
        self.table.setItemDelegate(_InvalidDelegate(self.table))
        for c, key in enumerate(COLUMNS):
            unit = QUANTITY_COLUMNS[key][1] if key in QUANTITY_COLUMNS else ""
            head = QTableWidgetItem(f"{key} [{unit}]" if unit else key)
            head.setToolTip(MEANINGS.get(key, key) + (f", in {unit} (any unit of the same "
                                                      "kind may be typed)" if unit else ""))
            self.table.setHorizontalHeaderItem(c, head)
        self.message = QLabel("")
        self.message.setWordWrap(True)
        self.message.setStyleSheet("color: #b00000;")
        self.add_button = QPushButton("Add cable")
        self.add_button.clicked.connect(self.add_cable)
        self.remove_button = QPushButton("Remove cable")
        self.remove_button.clicked.connect(self.remove_cable)
        row = QHBoxLayout()
        row.addWidget(self.add_button)
        row.addWidget(self.remove_button)
        row.addStretch(1)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(2, 2, 2, 2)
        lay.addWidget(self.table, 1)
        lay.addWidget(self.message)
        lay.addLayout(row)
        self._updating = False
        doc.changed.connect(lambda _s: self.refresh())
        self.refresh()

    # ------------------------------------------------------------------ view
    def refresh(self) -> None:
        sc = self.doc.scenario
        self._updating = True
        try:
            self.table.setRowCount(0)
            if sc is None:
                return
            self.table.setRowCount(len(sc.cables))
            plugs = [NO_PLUG] + [p.name for p in sc.plugs]
            for r, c in enumerate(sc.cables):
                self.table.setItem(r, 0, QTableWidgetItem(c.name))
                combo = QComboBox()
                combo.addItems([INLINE, *self.library.names()])
                combo.setCurrentText(c.type if c.type else INLINE)
                combo.currentTextChanged.connect(lambda t, row=r: self.set_type(row, t))
                self.table.setCellWidget(r, 1, combo)
                self.table.setItem(r, 1, QTableWidgetItem(""))
                for col, key in enumerate(COLUMNS[2:2 + len(QUANTITY_COLUMNS)], start=2):
                    dim, unit = QUANTITY_COLUMNS[key]
                    v = c.length if key == "length" else c.parameters.get(key)
                    item = QTableWidgetItem("" if v is None else display_text(v, unit, 5))
                    self._mark_source(item, c, key, unit)
                    self.table.setItem(r, col, item)
                for col, key in ((8, "plug_a"), (9, "plug_b")):
                    pc = QComboBox()
                    pc.addItems(plugs)
                    pc.setCurrentText(getattr(c, key) or NO_PLUG)
                    pc.currentTextChanged.connect(lambda t, row=r, k=key: self.set_plug(row, k, t))
                    self.table.setCellWidget(r, col, pc)
                    self.table.setItem(r, col, QTableWidgetItem(""))
                kind = QTableWidgetItem(c.trajectory_kind)
                kind.setFlags(kind.flags() & ~Qt.ItemFlag.ItemIsEditable)
                self.table.setItem(r, 10, kind)
            self.table.resizeColumnsToContents()
        finally:
            self._updating = False

    def cell_text(self, row: int, key: str) -> str:
        return self.table.item(row, COLUMNS.index(key)).text()

    def set_cell(self, row: int, key: str, text: str) -> None:
        """Type ``text`` into a cell as a user would (validation and edit follow)."""
        self.table.item(row, COLUMNS.index(key)).setText(text)

    def cell_error(self, row: int, key: str) -> str:
        """The reason a cell was refused ("" when valid)."""
        return self.table.item(row, COLUMNS.index(key)).data(INVALID_ROLE) or ""

    def _mark_source(self, item: QTableWidgetItem, c: Cable, key: str, unit: str) -> None:
        """Library values say where they come from; overrides are marked."""
        if key == "length" or not c.type:
            item.setToolTip(f"{MEANINGS[key]} [{unit}]")
            return
        if key in dict(c.overrides):
            lib = self.library.get(c.type).parameters().get(key)
            item.setBackground(QBrush(OVERRIDE_COLOR))
            f = item.font()
            f.setBold(True)
            item.setFont(f)
            item.setToolTip(f"overrides the library value of {c.type}"
                            + (f" ({display_text(lib, unit, 5)})" if lib is not None else ""))
        else:
            item.setToolTip(f"from the library type {c.type}")

    # ------------------------------------------------------------------ edits
    def _cable(self, row: int) -> Cable:
        return self.doc.scenario.cables[row]

    def _replace(self, row: int, cable: Cable, text: str) -> None:
        sc = self.doc.scenario
        cables = list(sc.cables)
        old = cables[row]
        cables[row] = cable
        self.doc.apply(dataclasses.replace(sc, cables=tuple(cables)),
                       f"{old.name}: {text}")

    def _item_changed(self, item: QTableWidgetItem) -> None:
        if self._updating:
            return
        row, col = item.row(), item.column()
        key = COLUMNS[col]
        cable = self._cable(row)
        text = item.text().strip()
        if key == "name":
            names = [c.name for i, c in enumerate(self.doc.scenario.cables) if i != row]
            reason = ("empty name" if not text else
                      f"another cable is named {text!r}" if text in names else "")
            if reason:
                self._mark(item, reason)
                return
            self._mark(item, "")
            if text != cable.name:
                self._replace(row, dataclasses.replace(cable, name=text), f"rename to {text}")
            return
        if key not in QUANTITY_COLUMNS:
            return
        dim, _unit = QUANTITY_COLUMNS[key]
        value, reason = check_quantity(text, dim, positive=True)
        if value is None:
            self._mark(item, f"{key}: {reason}")
            return
        self._mark(item, "")
        self.doc.note_units({f"cables[{row}].{key}": unit_of(text)})
        if key == "length":
            if value != cable.length:
                self._replace(row, dataclasses.replace(cable, length=value),
                              f"length {text}")
            return
        if value == cable.parameters.get(key):
            return
        overrides = dict(cable.overrides)
        overrides[key] = value
        params = dict(cable.parameters)
        params[key] = value
        self._replace(row, dataclasses.replace(
            cable, overrides=tuple((k, overrides[k]) for k in PARAMETERS if k in overrides),
            parameters=params), f"{key} = {text}")

    def _mark(self, item: QTableWidgetItem, reason: str) -> None:
        """Red with the reason (tooltip, below the table, status bar) or back to normal."""
        self._updating = True
        try:
            item.setBackground(QBrush(INVALID_COLOR) if reason else QBrush())
            item.setToolTip(reason)
            item.setData(INVALID_ROLE, reason or None)
        finally:
            self._updating = False
        where = f"{self.table.item(item.row(), 0).text()}: " if reason else ""
        self.message.setText(f"{where}{reason}")
        self.feedback.emit(f"{where}{reason}" if reason else "", bool(reason))

    def set_type(self, row: int, type_name: str) -> None:
        """Choose a library type (fills the parameters) or inline values."""
        cable = self._cable(row)
        if type_name == INLINE:
            if cable.type is None:
                return
            params = dict(cable.parameters)
            new = dataclasses.replace(cable, type=None, parameters=params,
                                      overrides=tuple((k, params[k]) for k in PARAMETERS))
        else:
            if type_name == cable.type and not cable.overrides:
                return
            params = self.library.get(type_name).parameters()
            new = dataclasses.replace(cable, type=type_name, overrides=(), parameters=params)
        self._replace(row, new, f"type {type_name}")

    def set_plug(self, row: int, key: str, name: str) -> None:
        cable = self._cable(row)
        value = None if name == NO_PLUG else name
        if getattr(cable, key) != value:
            self._replace(row, dataclasses.replace(cable, **{key: value}), f"{key} {name}")

    def add_cable(self) -> None:
        sc = self.doc.scenario
        if sc is None or not sc.cables:
            return
        base = sc.cables[self.table.currentRow()] if self.table.currentRow() >= 0 \
            else sc.cables[-1]
        names = {c.name for c in sc.cables}
        k = len(sc.cables) + 1
        while f"cable {k}" in names:
            k += 1
        new = dataclasses.replace(base, name=f"cable {k}")
        self.doc.apply(dataclasses.replace(sc, cables=sc.cables + (new,)), f"add {new.name}")

    def remove_cable(self) -> None:
        sc = self.doc.scenario
        row = self.table.currentRow()
        if sc is None or len(sc.cables) < 2 or row < 0:
            return
        name = sc.cables[row].name
        self.doc.apply(dataclasses.replace(
            sc, cables=tuple(c for i, c in enumerate(sc.cables) if i != row)),
            f"remove {name}")
