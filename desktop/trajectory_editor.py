"""Trajectory editor (supply/mating poses, removal height, pre-pose distance, delays) and
study settings (waypoints, elements, friction, pressure model, mating wrench, gravity)."""

from __future__ import annotations

import dataclasses

from PySide6.QtCore import Signal
from PySide6.QtGui import QBrush
from PySide6.QtWidgets import (
    QComboBox,
    QFormLayout,
    QGridLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QScrollArea,
    QSpinBox,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from desktop.document import ScenarioDocument
from desktop.widgets import INVALID_COLOR, QuantityEdit, add_row, check_quantity
from solver.scenario import CONTACT_METHODS, PRESSURE_MODELS, Cable, EndSpec, PoseSpec, limits
from solver.trajectory import Delay
from solver.units import (
    ACCELERATION,
    ANGLE,
    DIMENSIONLESS,
    FORCE,
    LENGTH,
    TIME,
    TORQUE,
)

POSE_PARTS = ("x", "y", "z", "roll", "pitch", "yaw")  # the fields of a PoseEditor
VECTOR_PARTS = ("x", "y", "z")


class PoseEditor(QWidget):
    """x, y, z (mm) and roll, pitch, yaw (deg); emits ``committed(PoseSpec)``."""

    committed = Signal(object)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        grid = QGridLayout(self)
        grid.setContentsMargins(0, 0, 0, 0)
        self.pos = [QuantityEdit(LENGTH, "mm") for _ in range(3)]
        self.rot = [QuantityEdit(ANGLE, "deg") for _ in range(3)]
        for j, (name, e) in enumerate(zip(("x", "y", "z"), self.pos, strict=True)):
            grid.addWidget(QLabel(name), 0, 2 * j)
            grid.addWidget(e, 0, 2 * j + 1)
            e.committed.connect(self._emit)
        for j, (name, e) in enumerate(zip(("roll", "pitch", "yaw"), self.rot, strict=True)):
            grid.addWidget(QLabel(name), 1, 2 * j)
            grid.addWidget(e, 1, 2 * j + 1)
            e.committed.connect(self._emit)

    def edits(self) -> list[QuantityEdit]:
        """x, y, z, roll, pitch, yaw (the order of POSE_PARTS)."""
        return self.pos + self.rot

    def typed_units(self, prefix: str) -> dict[str, str | None]:
        """The units typed in the fields since the last set_pose, by TOML key path."""
        return typed_units({f"{prefix}.position[{j}]": e for j, e in enumerate(self.pos)}
                           | {f"{prefix}.rpy[{j}]": e for j, e in enumerate(self.rot)})

    def set_pose(self, ps: PoseSpec) -> None:
        rpy = ps.pose().rpy() if ps.rpy is None else ps.rpy
        for e, v in zip(self.pos, ps.position, strict=True):
            e.set_value(v)
        for e, v in zip(self.rot, rpy, strict=True):
            e.set_value(float(v))

    def _emit(self, _v: float) -> None:
        vals = [e.value() for e in self.pos + self.rot]
        if any(v is None for v in vals):
            return
        self.committed.emit(PoseSpec(tuple(vals[:3]), tuple(vals[3:]), None))


class EndEditor(QGroupBox):
    """Automatic-trajectory input of one cable end; emits ``committed(EndSpec)``."""

    committed = Signal(object)

    def __init__(self, title: str, parent: QWidget | None = None) -> None:
        super().__init__(title, parent)
        self.supply = PoseEditor()
        self.mating = PoseEditor()
        self.removal = QuantityEdit(LENGTH, "mm", limit=limits.APPROACH_DISTANCE)
        self.pre_pose = QuantityEdit(LENGTH, "mm", limit=limits.APPROACH_DISTANCE)
        form = QFormLayout(self)
        add_row(form, "supply pose (EC, world)", self.supply, self.supply.edits(), POSE_PARTS)
        add_row(form, "mating pose (EC, world)", self.mating, self.mating.edits(), POSE_PARTS)
        add_row(form, "removal height", self.removal, [self.removal])
        add_row(form, "pre-pose distance", self.pre_pose, [self.pre_pose])
        self._end: EndSpec | None = None
        self.supply.committed.connect(lambda p: self._emit(supply=p))
        self.mating.committed.connect(lambda p: self._emit(mating=p))
        self.removal.committed.connect(lambda v: self._emit(removal_height=v))
        self.pre_pose.committed.connect(lambda v: self._emit(pre_pose_distance=v))

    def set_end(self, end: EndSpec | None) -> None:
        self._end = end
        self.setEnabled(end is not None)
        if end is None:
            return
        self.supply.set_pose(end.supply)
        self.mating.set_pose(end.mating)
        self.removal.set_value(end.removal_height)
        self.pre_pose.set_value(end.pre_pose_distance)

    def typed_units(self, prefix: str) -> dict[str, str | None]:
        """The units typed in this end's fields, by TOML key path under ``prefix``."""
        return (self.supply.typed_units(f"{prefix}.supply")
                | self.mating.typed_units(f"{prefix}.mating")
                | typed_units({f"{prefix}.removal_height": self.removal,
                               f"{prefix}.pre_pose_distance": self.pre_pose}))

    def _emit(self, **changes) -> None:
        if self._end is not None:
            self.committed.emit(dataclasses.replace(self._end, **changes))


class TrajectoryEditor(QWidget):
    """Per-cable trajectory input and the study settings."""

    def __init__(self, doc: ScenarioDocument, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.doc = doc
        self._updating = False
        self.cable_combo = QComboBox()
        self.cable_combo.currentIndexChanged.connect(lambda _i: self.refresh())
        self.kind_label = QLabel()
        self.end_a = EndEditor("End A (gripper a)")
        self.end_b = EndEditor("End B (gripper b)")
        self.end_a.committed.connect(lambda e: self._set_cable(end_a=e))
        self.end_b.committed.connect(lambda e: self._set_cable(end_b=e))

        self.delays = QTableWidget(0, 4)
        self.delays.setHorizontalHeaderLabels(["gripper", "from WP", "to WP", "delay"])
        self.delays.horizontalHeader().setStretchLastSection(True)
        self.delays.itemChanged.connect(self._delay_changed)
        self.add_delay = QPushButton("Add delay")
        self.add_delay.clicked.connect(self._add_delay)
        self.remove_delay = QPushButton("Remove delay")
        self.remove_delay.clicked.connect(self._remove_delay)
        delay_box = QGroupBox("Delays (user adaptation of the automatic trajectory)")
        dl = QVBoxLayout(delay_box)
        dl.addWidget(self.delays)
        row = QHBoxLayout()
        row.addWidget(self.add_delay)
        row.addWidget(self.remove_delay)
        row.addStretch(1)
        dl.addLayout(row)

        # settings
        self.waypoints = QSpinBox()
        self.waypoints.setRange(2, 1000)
        self.waypoints.editingFinished.connect(
            lambda: self._set_settings(waypoints=self.waypoints.value()))
        self.elements = QSpinBox()
        self.elements.setRange(2, 2000)
        self.elements.editingFinished.connect(
            lambda: self._set_settings(elements=self.elements.value()))
        self.friction = QuantityEdit(DIMENSIONLESS, "", limit=limits.FRICTION)
        self.friction.committed.connect(lambda v: self._set_settings(friction=v))
        self.pressure = QComboBox()
        self.pressure.addItems(PRESSURE_MODELS)
        self.pressure.activated.connect(
            lambda _i: self._set_settings(pressure=self.pressure.currentText()))
        self.method = QComboBox()
        self.method.addItems(CONTACT_METHODS)
        self.method.activated.connect(
            lambda _i: self._set_settings(contact_method=self.method.currentText()))
        self.mating_wrench = [QuantityEdit(FORCE, "N", limit=limits.FORCE_COMPONENT)
                              for _ in range(3)] + \
            [QuantityEdit(TORQUE, "N*m", limit=limits.TORQUE_COMPONENT) for _ in range(3)]
        for e in self.mating_wrench:
            e.committed.connect(lambda _v: self._set_vector("mating_wrench", self.mating_wrench))
        self.gravity = [QuantityEdit(ACCELERATION, "m/s^2", limit=limits.GRAVITY)
                        for _ in range(3)]
        for e in self.gravity:
            e.committed.connect(lambda _v: self._set_vector("gravity", self.gravity))
        settings_box = QGroupBox("Settings")
        sf = QFormLayout(settings_box)
        sf.addRow("waypoints", self.waypoints)
        sf.addRow("rod elements per cable", self.elements)
        add_row(sf, "friction coefficient μ", self.friction, [self.friction])
        sf.addRow("pressure model", self.pressure)
        sf.addRow("contact method", self.method)
        add_row(sf, "mating wrench F (EC)", _row(self.mating_wrench[:3]),
                self.mating_wrench[:3], VECTOR_PARTS)
        add_row(sf, "mating wrench T (EC)", _row(self.mating_wrench[3:]),
                self.mating_wrench[3:], VECTOR_PARTS)
        add_row(sf, "gravity (world)", _row(self.gravity), self.gravity, VECTOR_PARTS)

        inner = QWidget()
        lay = QVBoxLayout(inner)
        top = QHBoxLayout()
        top.addWidget(QLabel("Cable"))
        top.addWidget(self.cable_combo, 1)
        top.addWidget(self.kind_label)
        lay.addLayout(top)
        lay.addWidget(self.end_a)
        lay.addWidget(self.end_b)
        lay.addWidget(delay_box)
        lay.addWidget(settings_box)
        lay.addStretch(1)
        scroll = QScrollArea()
        scroll.setWidgetResizable(True)
        scroll.setWidget(inner)
        outer = QVBoxLayout(self)
        outer.setContentsMargins(0, 0, 0, 0)
        outer.addWidget(scroll)
        doc.changed.connect(lambda _s: self.refresh())
        self.refresh()

    # ------------------------------------------------------------------ view
    def cable(self) -> Cable | None:
        sc = self.doc.scenario
        i = self.cable_combo.currentIndex()
        if sc is None or i < 0 or i >= len(sc.cables):
            return None
        return sc.cables[i]

    def refresh(self) -> None:
        sc = self.doc.scenario
        if sc is None:
            return
        self._updating = True
        try:
            names = [c.name for c in sc.cables]
            i = max(self.cable_combo.currentIndex(), 0)
            self.cable_combo.blockSignals(True)
            self.cable_combo.clear()
            self.cable_combo.addItems(names)
            self.cable_combo.setCurrentIndex(min(i, len(names) - 1))
            self.cable_combo.blockSignals(False)
            c = self.cable()
            self.kind_label.setText(f"trajectory: {c.trajectory_kind}" if c else "")
            self.end_a.set_end(c.end_a if c else None)
            self.end_b.set_end(c.end_b if c else None)
            self.delays.setRowCount(0)
            auto = c is not None and c.end_a is not None
            for w in (self.delays, self.add_delay, self.remove_delay):
                w.setEnabled(auto)
            if c is not None:
                self.delays.setRowCount(len(c.delays))
                for r, d in enumerate(c.delays):
                    for col, text in enumerate((d.gripper, str(d.from_waypoint),
                                                str(d.to_waypoint), f"{d.delay:g} s")):
                        self.delays.setItem(r, col, QTableWidgetItem(text))
            s = sc.settings
            self.waypoints.setValue(s.waypoints)
            self.elements.setValue(s.elements)
            self.friction.set_value(s.friction)
            self.pressure.setCurrentText(s.pressure)
            self.method.setCurrentText(s.contact_method)
            for e, v in zip(self.mating_wrench, s.mating_wrench, strict=True):
                e.set_value(v)
            for e, v in zip(self.gravity, s.gravity, strict=True):
                e.set_value(v)
        finally:
            self._updating = False

    # ------------------------------------------------------------------ edits
    def _set_cable(self, **changes) -> None:
        c = self.cable()
        if c is None:
            return
        sc = self.doc.scenario
        i = sc.cables.index(c)
        for key, editor in (("end_a", self.end_a), ("end_b", self.end_b)):
            if key in changes:
                self.doc.note_units(editor.typed_units(f"cables[{i}].{key}"))
        new = dataclasses.replace(c, **changes)
        cables = tuple(new if x is c else x for x in sc.cables)
        self.doc.apply(dataclasses.replace(sc, cables=cables),
                       f"{c.name}: {', '.join(changes)}")

    def _set_settings(self, **changes) -> None:
        sc = self.doc.scenario
        if sc is None or self._updating:
            return
        new = dataclasses.replace(sc.settings, **changes)
        if new != sc.settings:
            self.doc.apply(dataclasses.replace(sc, settings=new),
                           f"settings: {', '.join(changes)}")

    def _set_vector(self, key: str, edits: list[QuantityEdit]) -> None:
        vals = [e.value() for e in edits]
        self.doc.note_units(typed_units({f"settings.{key}[{j}]": e
                                         for j, e in enumerate(edits)}))
        if not any(v is None for v in vals):
            self._set_settings(**{key: tuple(float(v) for v in vals)})

    def _delay_changed(self, item: QTableWidgetItem) -> None:
        if self._updating:
            return
        delays = []
        ok = True
        n = self.doc.scenario.settings.waypoints
        for r in range(self.delays.rowCount()):
            cells = [self.delays.item(r, col) for col in range(4)]
            texts = [c.text().strip() if c else "" for c in cells]
            reasons = ["", "", "", ""]
            g = texts[0]
            if g not in ("a", "b"):
                reasons[0] = "gripper must be a or b"
            nums = []
            for col in (1, 2):
                try:
                    v = int(texts[col])
                    if not 1 <= v <= n:
                        reasons[col] = f"waypoint must be in 1 … {n}"
                except ValueError:
                    v = 0
                    reasons[col] = f"{texts[col]!r} is not a whole number"
                nums.append(v)
            if not reasons[1] and not reasons[2] and nums[1] < nums[0]:
                reasons[2] = "to WP is before from WP"
            dv, why = check_quantity(texts[3], TIME, limit=limits.DELAY)
            reasons[3] = why
            for c, why_c in zip(cells, reasons, strict=True):
                if c is not None:
                    self._updating = True
                    c.setBackground(QBrush(INVALID_COLOR) if why_c else QBrush())
                    c.setToolTip(why_c)
                    self._updating = False
            if any(reasons):
                ok = False
            else:
                delays.append(Delay(g, nums[0], nums[1], float(dv)))
        if ok:
            self._set_cable(delays=tuple(delays))

    def _add_delay(self) -> None:
        c = self.cable()
        if c is None or c.end_a is None:
            return
        n = self.doc.scenario.settings.waypoints
        self._set_cable(delays=c.delays + (Delay("a", 1, max(1, n // 2), 0.0),))

    def _remove_delay(self) -> None:
        c = self.cable()
        r = self.delays.currentRow()
        if c is None or r < 0 or r >= len(c.delays):
            return
        self._set_cable(delays=tuple(d for i, d in enumerate(c.delays) if i != r))


def typed_units(edits: dict[str, QuantityEdit]) -> dict[str, str | None]:
    """Key path → unit typed, for the fields the user committed since they were set."""
    return {key: e.typed_unit for key, e in edits.items() if e.typed_unit is not None}


def _row(widgets: list[QWidget]) -> QWidget:
    w = QWidget()
    lay = QHBoxLayout(w)
    lay.setContentsMargins(0, 0, 0, 0)
    for x in widgets:
        lay.addWidget(x)
    return w


