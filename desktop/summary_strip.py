"""The answer on screen: per gripper end of a cable the governing required grasp force,
the recommended surface pair and the force with the (editable) safety factor, and the
(editable) motion speeds of the automatic trajectories.

The numbers come from :func:`solver.governing.pair_summaries` — the same ones the
report and the command line print; a maximum that rests on a waypoint outside the
model's validity says so instead of looking like an answer.
"""

from __future__ import annotations

import dataclasses
import math

from PySide6.QtCore import Signal
from PySide6.QtWidgets import QDoubleSpinBox, QHBoxLayout, QLabel, QVBoxLayout, QWidget

from desktop.formatting import eng
from desktop.widgets import FieldNote, FlowLayout, QuantityEdit
from solver.governing import PairSummary
from solver.scenario import Motion, limits
from solver.units import ANGULAR_VELOCITY, VELOCITY

SAFETY_RANGE = (limits.SAFETY_FACTOR.lo, limits.SAFETY_FACTOR.hi)  # settings.safety_factor
#: The editable speeds of settings.motion: field, label, dimension, display unit, range.
SPEEDS = (
    ("removal_speed", "removal", VELOCITY, "mm/s", limits.SPEED,
     "lifting the plug out of its supply and the last approach, 3-D speed"),
    ("transfer_speed", "transfer", VELOCITY, "mm/s", limits.SPEED,
     "straight transfer between supply and mating pre-poses"),
    ("rotation_speed", "rotation", ANGULAR_VELOCITY, "deg/s", limits.ROTATION_SPEED,
     "turning rate of the plug during the transfer"),
    ("mating_speed", "mating", VELOCITY, "mm/s", limits.SPEED,
     "pushing the plug into its mating socket"),
)


def governing(summaries: list[PairSummary], cable: str, gripper: str) -> PairSummary | None:
    """The recommended pair's summary of one gripper end (None when there is none)."""
    for s in summaries:
        if s.cable == cable and s.gripper == gripper and s.recommended:
            return s
    return None


def end_text(summaries: list[PairSummary], cable: str, gripper: str, sf: float) -> str:
    """One gripper end's answer as rich text."""
    rows = [s for s in summaries if s.cable == cable and s.gripper == gripper]
    if not rows:
        return ""
    s = governing(summaries, cable, gripper)
    head = f"<b>{gripper}</b>: "
    if s is None:
        reasons = "; ".join(sorted({r.status for r in rows if not r.valid})) or \
            "no surface pair holds the plug"
        return head + f"<span style='color:#b00000'>no answer ({reasons})</span>"
    if math.isinf(s.max_force):
        return head + "<span style='color:#b00000'>no surface pair can hold the plug</span>"
    text = (f"{head}{eng(s.max_force, 'N')} ({s.surface_pair}, WP {s.at}) × {sf:g} = "
            f"<b>{eng(sf * s.max_force, 'N')}</b>")
    if not s.valid:
        text += f" <span style='color:#b00000'>[{s.status}]</span>"
    return text


class SummaryStrip(QWidget):
    """The answer above the curves; ``safety_factor_edited(float)`` and
    ``motion_edited(Motion)`` when the user changes the safety factor or a motion speed
    (the main window makes each an undoable scenario edit)."""

    safety_factor_edited = Signal(float)
    motion_edited = Signal(object)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.summaries: list[PairSummary] = []
        self.cable = ""
        self.recommendation = ""  # the gripper selection's recommendation, when run
        self.label = QLabel("")
        self.label.setWordWrap(True)
        self.label.setToolTip("governing required grasp force per jaw of each gripper end: "
                              "the recommended surface pair's maximum over the trajectory "
                              "(N+1* = mounted plus the mating wrench), then times the "
                              "safety factor S")
        self.sf = QDoubleSpinBox()
        self.sf.setRange(*SAFETY_RANGE)
        self.sf.setDecimals(2)
        self.sf.setSingleStep(0.1)
        self.sf.setPrefix("S = ")
        self.sf.setToolTip("safety factor applied to the required grasp force "
                           "(settings.safety_factor, 1 … 100)")
        self.sf.setKeyboardTracking(False)
        self.sf.valueChanged.connect(self._sf_changed)
        self.motion = Motion()
        self.speeds: dict[str, QuantityEdit] = {}
        row = FlowLayout(spacing=4)  # one line when wide, wrapped in a narrow window
        row.addWidget(self.sf)
        for key, name, dim, unit, limit, meaning in SPEEDS:
            e = QuantityEdit(dim, unit, limit=limit, digits=4)
            e.setMinimumWidth(58)
            e.setFixedWidth(80)
            e.setToolTip(f"{name} speed [{unit}]: {meaning} (settings.motion.{key}, "
                         f"{limit.describe()})")
            e.committed.connect(lambda v, k=key: self._speed_changed(k, v))
            label = QLabel(f"speeds: {name}" if not self.speeds else name)
            label.setToolTip(e.toolTip())
            label.setBuddy(e)
            pair = QWidget()
            pl = QHBoxLayout(pair)
            pl.setContentsMargins(0, 0, 0, 0)
            pl.setSpacing(3)
            pl.addWidget(label)
            pl.addWidget(e)
            row.addWidget(pair)
            self.speeds[key] = e
        self.note = FieldNote("", list(self.speeds.values()),
                              tuple(f"{name} speed" for _k, name, *_ in SPEEDS))
        lay = QVBoxLayout(self)
        lay.setContentsMargins(4, 2, 4, 2)
        lay.setSpacing(2)
        lay.addWidget(self.label)
        lay.addLayout(row)
        lay.addWidget(self.note)
        self.set_motion(self.motion)

    def set_motion(self, motion: Motion) -> None:
        """Show the scenario's motion speeds (no signal)."""
        self.motion = motion
        for key, e in self.speeds.items():
            e.set_value(getattr(motion, key))

    def _speed_changed(self, key: str, value: float) -> None:
        new = dataclasses.replace(self.motion, **{key: float(value)})
        if new != self.motion:
            self.motion = new
            self.motion_edited.emit(new)

    def set_safety_factor(self, sf: float) -> None:
        self.sf.blockSignals(True)
        self.sf.setValue(sf)
        self.sf.blockSignals(False)
        self.refresh()

    def show_cable(self, summaries: list[PairSummary], cable: str) -> None:
        self.summaries = summaries
        self.cable = cable
        self.refresh()

    def refresh(self) -> None:
        if not self.summaries:
            self.label.setText("<span style='color:#777'>no results yet - Study ▸ Run (F5)"
                               "</span>")
            return
        parts = [end_text(self.summaries, self.cable, g, self.sf.value()) for g in "ab"]
        text = "required force per jaw, gripper " + " &nbsp;·&nbsp; ".join(
            p for p in parts if p)
        if self.recommendation:
            text += f"<br>gripper: {self.recommendation}"
        self.label.setText(text)

    def set_recommendation(self, text: str) -> None:
        """The gripper selection's recommendation (solver.selection), "" for none."""
        self.recommendation = text
        self.refresh()

    def _sf_changed(self, v: float) -> None:
        self.refresh()
        self.safety_factor_edited.emit(float(v))
