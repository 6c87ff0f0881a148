"""Small dialogs of the plug view: select faces from the keyboard, load a new plug mesh."""

from __future__ import annotations

import numpy as np
from PySide6.QtWidgets import (
    QButtonGroup,
    QCheckBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QRadioButton,
    QVBoxLayout,
    QWidget,
)

from desktop.meshes import FaceGraph, parse_face_list

SELECT_MODES = ("replace", "add", "remove")


class FaceSelectDialog(QDialog):
    """Select faces without the mouse: by face index (``"0-3, 7"``) or every face whose
    normal is within θ of a given direction (EC frame)."""

    def __init__(self, graph: FaceGraph, normal, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("Select faces")
        self.graph = graph
        self.faces: set[int] = set()
        self.by_index = QRadioButton("face indices")
        self.by_normal = QRadioButton("all faces within θ of a normal")
        self.by_index.setChecked(True)
        self.indices = QLineEdit()
        self.indices.setPlaceholderText(f"e.g. 0-3, 7   (0 … {graph.n_faces - 1})")
        self.indices.setToolTip("face indices of the plug mesh, 0-based; ranges a-b inclusive")
        self.normal = [QDoubleSpinBox() for _ in range(3)]
        for box, v in zip(self.normal, normal, strict=True):
            box.setRange(-1.0, 1.0)
            box.setDecimals(3)
            box.setSingleStep(0.1)
            box.setValue(float(v))
            box.setToolTip("normal direction in the EC frame (normalised when used)")
        self.theta = QDoubleSpinBox()
        self.theta.setRange(0.0, 180.0)
        self.theta.setValue(5.0)
        self.theta.setSuffix(" °")
        self.theta.setToolTip("largest angle between a face normal and the direction")
        self.mode_group = QButtonGroup(self)
        mode_row = QHBoxLayout()
        for k, m in enumerate(SELECT_MODES):
            rb = QRadioButton(m)
            rb.setChecked(k == 0)
            self.mode_group.addButton(rb, k)
            mode_row.addWidget(rb)
        self.message = QLabel("")
        self.message.setStyleSheet("color: #b00000;")
        normal_row = QHBoxLayout()
        for name, box in zip("xyz", self.normal, strict=True):
            normal_row.addWidget(QLabel(name))
            normal_row.addWidget(box)
        form = QFormLayout()
        form.addRow(self.by_index)
        form.addRow("faces", self.indices)
        form.addRow(self.by_normal)
        form.addRow("normal (EC)", normal_row)
        form.addRow("within", self.theta)
        form.addRow("selection", mode_row)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok
                                   | QDialogButtonBox.StandardButton.Cancel)
        buttons.accepted.connect(self._accept)
        buttons.rejected.connect(self.reject)
        lay = QVBoxLayout(self)
        lay.addLayout(form)
        lay.addWidget(self.message)
        lay.addWidget(buttons)
        self.indices.textEdited.connect(lambda _t: self.by_index.setChecked(True))
        for box in (*self.normal, self.theta):
            box.valueChanged.connect(lambda _v: self.by_normal.setChecked(True))

    def mode(self) -> str:
        return SELECT_MODES[self.mode_group.checkedId()]

    def _accept(self) -> None:
        if self.by_index.isChecked():
            try:
                self.faces = set(parse_face_list(self.indices.text(), self.graph.n_faces))
            except ValueError as exc:
                self.message.setText(str(exc))
                return
        else:
            n = np.array([b.value() for b in self.normal])
            if np.linalg.norm(n) < 1e-9:
                self.message.setText("the normal must not be the zero vector")
                return
            self.faces = self.graph.within(n, self.theta.value())
            if not self.faces:
                self.message.setText("no face has a normal that close")
                return
        self.accept()


class MeshChangeDialog(QDialog):
    """Asked before a plug gets another mesh: what happens to pairs that select faces of
    the old mesh by index, to the plug's name and to its CCI pose."""

    def __init__(self, plug_name: str, new_stem: str, index_pairs: list[str],
                 parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("Load a new plug mesh")
        lay = QVBoxLayout(self)
        text = QLabel(
            f"Plug <b>{plug_name}</b> gets the mesh <b>{new_stem}</b>.<br>"
            + (f"Surface pairs {', '.join(index_pairs)} select faces of the old mesh by "
               "index; the new mesh numbers its faces differently." if index_pairs else
               "No surface pair refers to faces of the old mesh."))
        text.setWordWrap(True)
        lay.addWidget(text)
        self.remove_pairs = QRadioButton("remove those surface pairs")
        self.keep_valid = QRadioButton("keep those whose faces still exist on the new mesh")
        self.remove_pairs.setChecked(True)
        if index_pairs:
            lay.addWidget(self.remove_pairs)
            lay.addWidget(self.keep_valid)
        self.rename = QCheckBox(f"rename the plug to “{new_stem}”")
        self.rename.setChecked(plug_name != new_stem)
        self.rename.setVisible(plug_name != new_stem)
        self.reset_cci = QCheckBox("reset the CCI pose to the default of the new mesh "
                                   "(back face, +z away from the plug)")
        self.reset_cci.setChecked(True)
        lay.addWidget(self.rename)
        lay.addWidget(self.reset_cci)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok
                                   | QDialogButtonBox.StandardButton.Cancel)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        lay.addWidget(buttons)
