"""Selection panel: catalogue, selection settings with units, the candidates and the
recommendation per gripper end (SPEC 7). A view over solver.selection: every number in it
comes from :func:`solver.selection.select`, run off the GUI thread."""

from __future__ import annotations

import dataclasses
import math
import traceback
from pathlib import Path

from PySide6.QtCore import Qt, QThread, Signal
from PySide6.QtGui import QBrush, QColor
from PySide6.QtWidgets import (
    QAbstractItemView,
    QCheckBox,
    QComboBox,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from desktop.widgets import QuantityEdit, add_row
from solver.errors import InputError
from solver.grippers import Catalogue, default_dirs
from solver.scenario import limits
from solver.units import ACCELERATION, DIMENSIONLESS

PASS_COLOR = QColor(198, 239, 206)
FAIL_COLOR = QColor(255, 199, 206)
BEST_COLOR = QColor(120, 200, 120)
COLUMNS = ["Cable", "Gripper", "Pair", "Model", "Part number", "Mass [kg]", "F* [N]",
           "S·F* [N]", "Grip force [N]", "Permissible [N]", "Fz [N]", "Mx [N·m]", "My [N·m]",
           "Mz [N·m]", "Passes", "Limiting check", "Recommended"]
ALL = "all (shipped + user folders)"


class NumberItem(QTableWidgetItem):
    """A table cell that sorts by its number (inf last), shown with a few digits."""

    def __init__(self, value: float, digits: int = 2):
        text = "cannot hold" if math.isinf(value) else (
            "n/a" if math.isnan(value) else f"{value:.{digits}f}")
        super().__init__(text)
        self.value = value
        self.setTextAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)

    def __lt__(self, other):
        if isinstance(other, NumberItem):
            a, b = self.value, other.value
            return (math.isnan(b) and not math.isnan(a)) or a < b
        return super().__lt__(other)


class SelectionWorker(QThread):
    """Runs solver.selection.select in a thread; ``done(SelectionResult)`` or
    ``failed(str)``."""

    done = Signal(object)
    failed = Signal(str)

    def __init__(self, result, settings, catalogue):
        super().__init__()
        self.args = (result, settings, catalogue)

    def run(self) -> None:
        from solver.selection import select

        try:
            self.done.emit(select(*self.args))
        except InputError as exc:
            self.failed.emit(exc.one_line())
        except Exception:  # shown, never swallowed: the panel is a view
            self.failed.emit(f"internal error: {traceback.format_exc(limit=3)}")


class SelectionPanel(QWidget):
    """Catalogue picker, selection settings and the candidates table.

    :meth:`set_result` (after a run) fills the settings from the scenario's
    ``[selection]`` and runs the selection; :attr:`selection_done` carries the result.
    """

    selection_done = Signal(object)
    selection_failed = Signal(str)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.result = None
        self.selection = None
        self.worker: SelectionWorker | None = None
        self.base_settings = None

        self.catalogue = QComboBox()
        self.catalogue.addItem(ALL, "all")
        for d in default_dirs():
            if Path(d).is_dir():
                for f in sorted(Path(d).glob("*.toml")):
                    self.catalogue.addItem(f.name, str(f))
        browse = QPushButton("Other file…")
        browse.clicked.connect(self._browse)
        self.safety = QuantityEdit(DIMENSIONLESS, "", limit=limits.SAFETY_FACTOR)
        self.safety.set_value(2.0)
        self.use_friction_min = QCheckBox("select at friction")
        self.friction_min = QuantityEdit(DIMENSIONLESS, "", limit=limits.FRICTION)
        self.friction_min.set_value(0.3)
        self.acceleration = QuantityEdit(ACCELERATION, "m/s^2",
                                         limit=limits.ROBOT_ACCELERATION)
        self.acceleration.set_value(0.0)
        self.run_button = QPushButton("Select gripper")
        self.run_button.clicked.connect(self.run_selection)
        self.status = QLabel("Run a study first.")
        self.status.setWordWrap(True)
        self.lines = QLabel("")
        self.lines.setWordWrap(True)
        self.lines.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)

        self.table = QTableWidget(0, len(COLUMNS))
        self.table.setHorizontalHeaderLabels(COLUMNS)
        self.table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.table.setSortingEnabled(True)
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.
                                                           ResizeToContents)

        cat_row = QHBoxLayout()
        cat_row.addWidget(self.catalogue, 1)
        cat_row.addWidget(browse)
        fric_row = QHBoxLayout()
        fric_row.addWidget(self.use_friction_min)
        fric_row.addWidget(self.friction_min)
        form = QFormLayout()
        form.addRow("Catalogue", cat_row)
        add_row(form, "Safety factor S", self.safety, [self.safety])
        add_row(form, "Friction lower bound", fric_row, [self.friction_min])
        add_row(form, "Robot acceleration (0 = none)", self.acceleration, [self.acceleration])
        top = QVBoxLayout(self)
        top.addLayout(form)
        top.addWidget(self.run_button)
        top.addWidget(self.status)
        top.addWidget(self.lines)
        top.addWidget(self.table, 1)

    # ------------------------------------------------------------------ inputs
    def _browse(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Gripper catalogue", "",
                                              "Gripper catalogues (*.toml)")
        if path:
            self.add_catalogue_file(path)

    def add_catalogue_file(self, path: str | Path) -> None:
        """Add a catalogue file to the picker and choose it."""
        self.catalogue.addItem(Path(path).name, str(path))
        self.catalogue.setCurrentIndex(self.catalogue.count() - 1)

    def set_result(self, result, run: bool = True) -> None:
        """A new study result: take the scenario's selection settings, then select."""
        from solver.selection import settings_from_scenario

        self.result = result
        self.selection = None
        self.table.setRowCount(0)
        self.lines.setText("")
        try:
            st = settings_from_scenario(result.scenario)
        except InputError as exc:
            self._fail(exc.one_line())
            return
        if st is None:
            self.base_settings = None
            self.status.setText("The scenario has no [selection] table (and no finger "
                                "lengths): nothing to select.")
            return
        self.base_settings = st
        self.safety.set_value(st.safety_factor)
        self.use_friction_min.setChecked(st.friction_min is not None)
        if st.friction_min is not None:
            self.friction_min.set_value(st.friction_min)
        self.acceleration.set_value(st.robot_acceleration or 0.0)
        if st.catalogue != "all":
            for f in st.catalogue:
                self.add_catalogue_file(f)
        else:
            self.catalogue.setCurrentIndex(0)
        if run:
            self.run_selection()

    def settings(self):
        """The SelectionSettings the controls describe (InputError if a field is bad)."""
        if self.base_settings is None:
            raise InputError("run a study of a scenario with a [selection] table first")
        edits = [(self.safety, "safety factor"), (self.acceleration, "robot acceleration")]
        if self.use_friction_min.isChecked():
            edits.append((self.friction_min, "friction lower bound"))
        for edit, name in edits:
            if not edit.is_valid() or edit.value() is None:
                raise InputError(f"{edit.text()!r}: {edit.toolTip() or 'invalid value'}",
                                 field=name)
        fmin = self.friction_min.value() if self.use_friction_min.isChecked() else None
        acc = self.acceleration.value()
        choice = self.catalogue.currentData()
        return dataclasses.replace(self.base_settings, safety_factor=self.safety.value(),
                                   friction_min=fmin, robot_acceleration=acc or None,
                                   catalogue="all" if choice == "all" else (Path(choice),))

    # ------------------------------------------------------------------ running
    def run_selection(self) -> None:
        if self.worker is not None and self.worker.isRunning():
            return
        try:
            st = self.settings()
            cat = Catalogue.from_choice(st.catalogue)
        except InputError as exc:
            self._fail(exc.one_line())
            return
        self.status.setText("selecting…")
        self.run_button.setEnabled(False)
        self.worker = SelectionWorker(self.result, st, cat)
        self.worker.done.connect(self._done)
        self.worker.failed.connect(self._fail)
        self.worker.start()

    def _fail(self, message: str) -> None:
        self.run_button.setEnabled(True)
        self.status.setText(f"error: {message}")
        self.selection_failed.emit(message)

    def _done(self, sel) -> None:
        self.run_button.setEnabled(True)
        self.selection = sel
        note = " — ILLUSTRATIVE catalogue values, not a vendor's datasheet" \
            if sel.illustrative else ""
        self.status.setText(f"{len(sel.candidates)} candidates checked{note}")
        self.lines.setText("\n".join(sel.lines()))
        self.fill_table(sel)
        self.selection_done.emit(sel)

    def fill_table(self, sel) -> None:
        self.table.setSortingEnabled(False)
        self.table.setRowCount(len(sel.candidates))
        for r, c in enumerate(sel.candidates):
            g = c.guide_max
            items = [QTableWidgetItem(c.cable), QTableWidgetItem(c.gripper),
                     QTableWidgetItem(c.surface_pair), QTableWidgetItem(f"{c.vendor} "
                                                                        f"{c.model}"),
                     QTableWidgetItem(c.part_number), NumberItem(c.mass),
                     NumberItem(c.required_force, 1), NumberItem(c.design_force, 1),
                     NumberItem(c.grip_force, 1), NumberItem(c.permissible_force, 1),
                     NumberItem(g["Fz"]), NumberItem(g["Mx"], 3), NumberItem(g["My"], 3),
                     NumberItem(g["Mz"], 3), QTableWidgetItem("yes" if c.passes else "no"),
                     QTableWidgetItem(c.limiting),
                     QTableWidgetItem("yes" if c.recommended else "")]
            color = BEST_COLOR if c.recommended else (PASS_COLOR if c.passes else FAIL_COLOR)
            for j, it in enumerate(items):
                it.setBackground(QBrush(color))
                self.table.setItem(r, j, it)
        self.table.setSortingEnabled(True)

    def column(self, name: str) -> int:
        return COLUMNS.index(name)
