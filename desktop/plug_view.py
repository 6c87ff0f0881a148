"""Plug view: the plug mesh, face picking with smooth-region growing, surface pairs."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pyvista as pv
import trimesh
from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QColor, QIcon, QPixmap
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QInputDialog,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QPushButton,
    QSlider,
    QSplitter,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)
from pyvistaqt import QtInteractor
from vtkmodules.vtkRenderingCore import vtkCellPicker

from desktop.document import ScenarioDocument
from desktop.meshes import grow_selection, load_metric_mesh, to_polydata
from desktop.trajectory_editor import PoseEditor
from desktop.widgets import INVALID_STYLE, QuantityEdit
from solver.errors import InputError
from solver.scenario import Plug, PoseSpec, SurfacePair
from solver.units import DIMENSIONLESS

PAIR_COLORS = ["#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"]
BASE_RGB = (200, 200, 200)
SELECTION_RGB = (255, 60, 60)
MESH_FILTER = "Meshes (*.stl *.obj *.ply *.STL *.OBJ *.PLY)"
MESH_UNITS = ("mm", "m", "cm", "in")
EDGE_LIMIT = 2000  # draw triangle edges only on meshes with at most this many faces
TRIAD_RGB = ("#d62728", "#2ca02c", "#1f77b4")  # CCI x, y, z
ZERO_AXIS = "the grasp axis must not be the zero vector"


def _rgb(hex_color: str, lighten: float = 0.0) -> tuple[int, int, int]:
    c = QColor(hex_color)
    rgb = np.array([c.red(), c.green(), c.blue()], float)
    rgb = rgb + (255 - rgb) * lighten
    return tuple(int(v) for v in rgb)


def pair_color(index: int) -> str:
    return PAIR_COLORS[index % len(PAIR_COLORS)]


class PlugView(QWidget):
    """Pick plug faces and build surface pairs (stored as jaw_a_faces / jaw_b_faces).

    Click selects the smooth region around the picked face (normal-angle threshold from
    the slider); shift+click adds to the selection, ctrl+click removes from it.
    """

    selection_changed = Signal(int)

    def __init__(self, doc: ScenarioDocument, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.doc = doc
        self.mesh: trimesh.Trimesh | None = None
        self.poly: pv.PolyData | None = None
        self.actor = None
        self.selection: set[int] = set()
        self.draft: dict[str, tuple[int, ...] | None] | None = None
        self._mesh_key: tuple[str, float] | None = None
        self._press: tuple[int, int] | None = None
        self.picker = vtkCellPicker()
        self.picker.SetTolerance(0.0005)

        # --- widgets
        self.plug_combo = QComboBox()
        self.plug_combo.currentIndexChanged.connect(lambda _i: self.refresh())
        self.load_button = QPushButton("Load mesh…")
        self.load_button.clicked.connect(self._load_mesh_dialog)
        self.unit_combo = QComboBox()
        self.unit_combo.addItems(MESH_UNITS)
        self.unit_combo.activated.connect(self._unit_changed)
        top = QHBoxLayout()
        top.addWidget(QLabel("Plug"))
        top.addWidget(self.plug_combo, 1)
        top.addWidget(QLabel("unit"))
        top.addWidget(self.unit_combo)
        top.addWidget(self.load_button)

        self.plotter = QtInteractor(self)
        self.plotter.set_background("white")
        iren = self.plotter.iren
        iren.add_observer("LeftButtonPressEvent", self._on_press)
        iren.add_observer("LeftButtonReleaseEvent", self._on_release)

        self.angle = QSlider(Qt.Orientation.Horizontal)
        self.angle.setRange(0, 90)
        self.angle.setValue(20)
        self.angle_label = QLabel()
        self.angle.valueChanged.connect(self._angle_changed)
        self._angle_changed(self.angle.value())
        self.sel_label = QLabel("no faces selected")
        self.clear_button = QPushButton("Clear selection")
        self.clear_button.clicked.connect(self.clear_selection)

        self.pair_list = QListWidget()
        self.pair_list.currentRowChanged.connect(lambda _r: self._show_pair_info())
        self.pair_list.currentRowChanged.connect(lambda _r: self._update_axis())
        self._axis_actor = None
        self.new_pair = QPushButton("New pair")
        self.new_pair.clicked.connect(self.start_pair)
        self.rename_pair = QPushButton("Rename…")
        self.rename_pair.clicked.connect(self._rename_dialog)
        self.delete_pair = QPushButton("Delete")
        self.delete_pair.clicked.connect(self.remove_pair)
        self.assign_a = QPushButton("Selection → jaw A")
        self.assign_a.clicked.connect(lambda: self.assign("a"))
        self.assign_b = QPushButton("Selection → jaw B")
        self.assign_b.clicked.connect(lambda: self.assign("b"))
        self.pair_info = QLabel("")
        self.pair_info.setWordWrap(True)
        self.pair_info.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)

        # CCI pose (EC frame) of the current plug
        self.cci_editor = PoseEditor()
        self.cci_editor.committed.connect(self.set_cci)
        cci_box = QGroupBox("CCI pose (in the EC frame)")
        QVBoxLayout(cci_box).addWidget(self.cci_editor)
        self.cci_box = cci_box

        # grasp axis of the current pair: from the patch normals, or given (EC frame)
        self.axis_auto = QCheckBox("from patch normals")
        self.axis_auto.setChecked(True)
        self.axis_auto.clicked.connect(self._axis_auto_clicked)
        self.axis_edits = [QuantityEdit(DIMENSIONLESS, "") for _ in range(3)]
        axis_row = QHBoxLayout()  # x, y, z of a given axis (below the checkbox row)
        for name, e in zip("xyz", self.axis_edits, strict=True):
            axis_row.addWidget(QLabel(name))
            axis_row.addWidget(e)
            e.committed.connect(lambda _v: self._axis_edited())

        sel_box = QGroupBox("Selection")
        sf = QFormLayout(sel_box)
        sf.addRow("smooth up to", self.angle_label)
        sf.addRow(self.angle)
        sf.addRow(self.sel_label)
        sf.addRow(self.clear_button)
        sf.addRow(QLabel("click: region · shift: add · ctrl: remove"))
        pair_box = QGroupBox("Surface pairs")
        pl = QVBoxLayout(pair_box)
        pl.addWidget(self.pair_list, 1)
        row = QHBoxLayout()
        row.addWidget(self.new_pair)
        row.addWidget(self.rename_pair)
        row.addWidget(self.delete_pair)
        pl.addLayout(row)
        row2 = QHBoxLayout()
        row2.addWidget(self.assign_a)
        row2.addWidget(self.assign_b)
        pl.addLayout(row2)
        axis_head = QHBoxLayout()
        axis_head.addWidget(QLabel("grasp axis (EC)"))
        axis_head.addWidget(self.axis_auto, 1)
        pl.addLayout(axis_head)
        pl.addLayout(axis_row)
        pl.addWidget(self.pair_info)
        # Two tabs keep the side panel narrow, so the 3-D view keeps most of the width.
        pairs_tab = QWidget()
        pt = QVBoxLayout(pairs_tab)
        pt.setContentsMargins(0, 0, 0, 0)
        pt.addWidget(sel_box)
        pt.addWidget(pair_box, 1)
        cci_tab = QWidget()
        ct = QVBoxLayout(cci_tab)
        ct.setContentsMargins(0, 0, 0, 0)
        ct.addWidget(cci_box)
        ct.addStretch(1)
        side = QTabWidget()
        side.addTab(pairs_tab, "Surface pairs")
        side.addTab(cci_tab, "CCI pose")
        self.side_tabs = side

        split = QSplitter()
        split.addWidget(self.plotter.interactor)
        split.addWidget(side)
        split.setStretchFactor(0, 3)
        split.setStretchFactor(1, 1)
        split.setSizes([600, 300])
        lay = QVBoxLayout(self)
        lay.setContentsMargins(2, 2, 2, 2)
        lay.addLayout(top)
        lay.addWidget(split, 1)
        doc.changed.connect(lambda _s: self.refresh())
        self.refresh()

    # ------------------------------------------------------------------ model access
    def plug(self) -> Plug | None:
        sc = self.doc.scenario
        i = self.plug_combo.currentIndex()
        if sc is None or not sc.plugs or i < 0 or i >= len(sc.plugs):
            return None
        return sc.plugs[i]

    def _replace_plug(self, new: Plug, text: str) -> None:
        sc = self.doc.scenario
        i = self.plug_combo.currentIndex()
        plugs = list(sc.plugs)
        old = plugs[i]
        plugs[i] = new
        cables = sc.cables
        if new.name != old.name:
            cables = tuple(dataclasses.replace(
                c, plug_a=new.name if c.plug_a == old.name else c.plug_a,
                plug_b=new.name if c.plug_b == old.name else c.plug_b) for c in sc.cables)
        self.doc.apply(dataclasses.replace(sc, plugs=tuple(plugs), cables=cables), text)

    # ------------------------------------------------------------------ refresh
    def refresh(self) -> None:
        """Re-read plugs and pairs from the document and redraw."""
        sc = self.doc.scenario
        names = [p.name for p in sc.plugs] if sc is not None else []
        current = self.plug_combo.currentText()
        self.plug_combo.blockSignals(True)
        self.plug_combo.clear()
        self.plug_combo.addItems(names)
        if current in names:
            self.plug_combo.setCurrentIndex(names.index(current))
        self.plug_combo.blockSignals(False)
        plug = self.plug()
        if plug is not None and plug.mesh_unit in MESH_UNITS:
            self.unit_combo.setCurrentText(plug.mesh_unit)
        self.cci_box.setEnabled(plug is not None)
        if plug is not None:
            self.cci_editor.set_pose(plug.cci)
        self._load_plug_mesh(plug)
        row = self.pair_list.currentRow()
        self.pair_list.blockSignals(True)
        self.pair_list.clear()
        if plug is not None:
            for j, sp in enumerate(plug.surface_pairs):
                kind = "faces" if sp.jaw_a_faces is not None else "patch files"
                item = QListWidgetItem(_icon(pair_color(j)), f"{sp.name}  ({kind})")
                self.pair_list.addItem(item)
        if self.draft is not None:
            item = QListWidgetItem(_icon("#000000"), f"{self.draft['name']}  (new, unfinished)")
            f = item.font()
            f.setItalic(True)
            item.setFont(f)
            self.pair_list.addItem(item)
        self.pair_list.blockSignals(False)
        if self.pair_list.count():
            self.pair_list.setCurrentRow(min(max(row, 0), self.pair_list.count() - 1))
        self.redraw()
        self._show_pair_info()

    def _load_plug_mesh(self, plug: Plug | None) -> None:
        key = None if plug is None else (str(plug.mesh), plug.mesh_scale)
        if key == self._mesh_key:
            return
        self._mesh_key = key
        self.selection.clear()
        self.mesh = self.poly = None
        if plug is None:
            return
        try:
            self.mesh = load_metric_mesh(plug.mesh, plug.mesh_scale)
        except InputError as exc:
            self.pair_info.setText(f"<span style='color:#b00'>{exc.one_line()}</span>")
            return
        self.poly = to_polydata(self.mesh)
        self.poly.cell_data["rgb"] = np.tile(np.array(BASE_RGB, np.uint8), (self.poly.n_cells, 1))
        self._first_view = True

    def _face_colors(self) -> np.ndarray:
        n = len(self.mesh.faces)
        rgb = np.tile(np.array(BASE_RGB, np.uint8), (n, 1))
        plug = self.plug()
        pairs = list(plug.surface_pairs) if plug is not None else []
        for j, sp in enumerate(pairs):
            for jaw, light in (("a", 0.0), ("b", 0.45)):
                faces = getattr(sp, f"jaw_{jaw}_faces")
                if faces:
                    idx = np.array([f for f in faces if 0 <= f < n], int)
                    rgb[idx] = _rgb(pair_color(j), light)
        if self.draft is not None:
            for jaw, light in (("a", 0.0), ("b", 0.45)):
                faces = self.draft.get(jaw)
                if faces:
                    rgb[np.array(faces, int)] = _rgb("#333333", light)
        if self.selection:
            rgb[np.array(sorted(self.selection), int)] = SELECTION_RGB
        return rgb

    def redraw(self) -> None:
        p = self.plotter
        camera = None if getattr(self, "_first_view", True) else p.camera_position
        p.clear()
        self.actor = None
        self._axis_actor = None
        if self.mesh is None:
            p.render()
            return
        self.poly.cell_data["rgb"] = self._face_colors()
        self.actor = p.add_mesh(self.poly, scalars="rgb", rgb=True,
                                show_edges=self.poly.n_cells <= EDGE_LIMIT,
                                edge_color="#707070", line_width=0.5, pickable=True)
        plug = self.plug()
        for j, sp in enumerate(plug.surface_pairs if plug else ()):
            for jaw, light in (("a", 0.0), ("b", 0.45)):
                f = getattr(sp, f"jaw_{jaw}")
                if f is not None:
                    try:
                        patch = to_polydata(load_metric_mesh(f, plug.mesh_scale))
                    except InputError:
                        continue
                    p.add_mesh(patch, color=_rgb(pair_color(j), light), opacity=0.85,
                               pickable=False)
        self._draw_axis()
        self._draw_cci(plug)
        p.add_axes(color="black")
        if camera is None:
            p.view_isometric()
            p.reset_camera()
            self._first_view = False
        else:
            p.camera_position = camera
        p.render()

    # ------------------------------------------------------------------ pair analysis
    def pair_geometry(self, sp: SurfacePair) -> dict:
        """Patches, triangle counts and grasp axis of a pair (via solver.contact)."""
        from solver.contact import Patch, default_grasp_axis

        plug = self.plug()
        patches = []
        for jaw in ("a", "b"):
            f = getattr(sp, f"jaw_{jaw}")
            if f is not None:
                patches.append(Patch.from_file(f, plug.mesh_scale, field=f"jaw_{jaw}"))
            else:
                patches.append(Patch.from_faces(self.mesh, np.array(getattr(
                    sp, f"jaw_{jaw}_faces")), field=f"jaw_{jaw}_faces"))
        pa, pb = patches
        if sp.grasp_axis is not None:
            axis = np.array(sp.grasp_axis, float)
        else:
            axis = default_grasp_axis(pa, pb)
        ca = pa.areas @ pa.centroids / pa.area
        cb = pb.areas @ pb.centroids / pb.area
        return {"a": pa, "b": pb, "axis": axis, "centre_a": ca, "centre_b": cb}

    def current_pair(self) -> SurfacePair | None:
        plug = self.plug()
        r = self.pair_list.currentRow()
        if plug is None or r < 0 or r >= len(plug.surface_pairs):
            return None
        return plug.surface_pairs[r]

    def _show_pair_info(self) -> None:
        sp = self.current_pair()
        self._show_axis(sp)
        if sp is None or self.mesh is None:
            if self.draft is not None:
                a = len(self.draft["a"] or ())
                b = len(self.draft["b"] or ())
                self.pair_info.setText(f"<b>{self.draft['name']}</b> (new): jaw A {a} faces, "
                                       f"jaw B {b} faces - assign both jaws to add the pair")
            elif self.mesh is not None:
                self.pair_info.setText("select faces, then “New pair” and assign jaw A / B")
            return
        try:
            g = self.pair_geometry(sp)
        except InputError as exc:
            self.pair_info.setText(f"<b>{sp.name}</b><br><span style='color:#b00'>"
                                   f"{exc.reason}</span>")
            return
        ax = ", ".join(f"{v:+.3f}" for v in g["axis"])
        given = "given" if sp.grasp_axis is not None else "from the patch normals"
        self.pair_info.setText(
            f"<b>{sp.name}</b><br>grasp axis ({given}, EC frame): [{ax}]<br>"
            f"jaw A: {g['a'].n_elements} triangles, {g['a'].area * 1e6:.1f} mm²<br>"
            f"jaw B: {g['b'].n_elements} triangles, {g['b'].area * 1e6:.1f} mm²")

    def _draw_axis(self) -> None:
        sp = self.current_pair()
        if sp is None:
            return
        try:
            g = self.pair_geometry(sp)
        except InputError:
            return
        length = float(np.linalg.norm(g["centre_b"] - g["centre_a"]))
        size = float(np.ptp(self.mesh.vertices, axis=0).max())
        length = max(length, 0.3 * size)
        mid = 0.5 * (g["centre_a"] + g["centre_b"])
        start = mid - 1.1 * length * g["axis"]
        arrow = pv.Arrow(start=start, direction=g["axis"], scale=2.2 * length, tip_length=0.1,
                         tip_radius=0.03, shaft_radius=0.008)
        self._axis_actor = self.plotter.add_mesh(arrow, color="black", pickable=False)

    def _update_axis(self) -> None:
        """Redraw only the grasp-axis arrow (another pair was selected)."""
        if self.mesh is None:
            return
        if self._axis_actor is not None:
            self.plotter.remove_actor(self._axis_actor)
            self._axis_actor = None
        self._draw_axis()
        self.plotter.render()

    def _draw_cci(self, plug: Plug | None) -> None:
        """The CCI frame as a small x/y/z triad (red/green/blue) in the EC frame."""
        if plug is None:
            return
        try:
            pose = plug.cci_pose()
        except (InputError, ValueError):
            return
        size = 0.2 * float(np.ptp(self.mesh.vertices, axis=0).max())
        origin = np.asarray(pose.position, float)
        for k, color in enumerate(TRIAD_RGB):
            arrow = pv.Arrow(start=origin, direction=pose.rotation[:, k], scale=size,
                             tip_length=0.25, tip_radius=0.06, shaft_radius=0.02)
            self.plotter.add_mesh(arrow, color=color, pickable=False)

    # ------------------------------------------------------------------ CCI and axis edits
    def set_cci(self, cci: PoseSpec) -> None:
        """Make ``cci`` (EC frame) the current plug's CCI pose (one undoable edit)."""
        plug = self.plug()
        if plug is None:
            return
        self._replace_plug(dataclasses.replace(plug, cci=cci), f"{plug.name}: CCI pose")

    def set_grasp_axis(self, axis) -> bool:
        """Give the current pair's grasp axis (EC frame, normalised when stored) or
        ``None`` (from the patch normals). A zero vector is refused: False."""
        plug = self.plug()
        sp = self.current_pair()
        if plug is None or sp is None:
            return False
        if axis is not None:
            v = np.asarray(axis, float).reshape(3)
            n = float(np.linalg.norm(v))
            if not np.isfinite(n) or n < 1e-12:
                return False
            axis = tuple(float(x) for x in v / n)
        if axis == sp.grasp_axis:
            return True
        new = dataclasses.replace(sp, grasp_axis=axis)
        pairs = tuple(new if p is sp else p for p in plug.surface_pairs)
        text = (f"{sp.name}: grasp axis from patch normals" if axis is None else
                f"{sp.name}: grasp axis [{', '.join(f'{x:.3g}' for x in axis)}]")
        self._replace_plug(dataclasses.replace(plug, surface_pairs=pairs), text)
        return True

    def _show_axis(self, sp: SurfacePair | None) -> None:
        self.axis_auto.setEnabled(sp is not None)
        self.axis_auto.setChecked(sp is None or sp.grasp_axis is None)
        axis = None
        if sp is not None and sp.grasp_axis is not None:
            axis = sp.grasp_axis
        elif sp is not None and self.mesh is not None:
            try:
                axis = tuple(self.pair_geometry(sp)["axis"])
            except InputError:
                axis = None
        for k, e in enumerate(self.axis_edits):
            e.setEnabled(sp is not None and sp.grasp_axis is not None)
            if axis is not None:
                e.set_value(float(axis[k]))
            else:
                e.clear()
                e.setStyleSheet("")
                e.setToolTip("")

    def _axis_auto_clicked(self, checked: bool) -> None:
        if checked:
            self.set_grasp_axis(None)
            return
        # given from now on: start from the axis shown (the one from the normals)
        vals = [e.value() for e in self.axis_edits]
        if any(v is None for v in vals) or not self.set_grasp_axis(vals):
            for e in self.axis_edits:
                e.setEnabled(True)

    def _axis_edited(self) -> None:
        vals = [e.value() for e in self.axis_edits]
        if any(v is None for v in vals):
            return
        if not self.set_grasp_axis(vals):
            for e in self.axis_edits:
                e.setStyleSheet(INVALID_STYLE)
                e.setToolTip(ZERO_AXIS)

    # ------------------------------------------------------------------ picking
    def _on_press(self, obj, _event) -> None:
        self._press = tuple(obj.GetEventPosition())

    def _on_release(self, obj, _event) -> None:
        pos = tuple(obj.GetEventPosition())
        if self._press is None or max(abs(pos[0] - self._press[0]),
                                      abs(pos[1] - self._press[1])) > 3:
            return
        mode = "add" if obj.GetShiftKey() else "remove" if obj.GetControlKey() else "replace"
        face = self.pick_at(*pos)
        if face is not None:
            self.select_face(face, mode)

    def pick_at(self, x: float, y: float) -> int | None:
        """Face index of the plug mesh under display point (x, y), or None."""
        if self.actor is None:
            return None
        self.picker.InitializePickList()
        self.picker.AddPickList(self.actor)
        self.picker.PickFromListOn()
        ok = self.picker.Pick(float(x), float(y), 0.0, self.plotter.renderer)
        cell = self.picker.GetCellId()
        if not ok or cell < 0 or self.picker.GetActor() is not self.actor:
            return None
        return int(cell)

    def display_point(self, face: int) -> tuple[float, float]:
        """Display coordinates of a face centre (for scripted picks)."""
        c = np.asarray(self.mesh.triangles_center[face], float)
        ren = self.plotter.renderer
        ren.SetWorldPoint(*c, 1.0)
        ren.WorldToDisplay()
        x, y, _ = ren.GetDisplayPoint()
        return x, y

    def select_face(self, face: int, mode: str = "replace") -> None:
        """Select the smooth region around ``face``: mode replace | add | remove."""
        region = grow_selection(self.mesh, face, float(self.angle.value()))
        if mode == "replace":
            self.selection = region
        elif mode == "add":
            self.selection |= region
        else:
            self.selection -= region
        self._selection_updated()

    def clear_selection(self) -> None:
        self.selection = set()
        self._selection_updated()

    def _selection_updated(self) -> None:
        n = len(self.selection)
        self.sel_label.setText(f"{n} face{'s' if n != 1 else ''} selected" if n
                               else "no faces selected")
        self.redraw()
        self.selection_changed.emit(n)

    def _angle_changed(self, v: int) -> None:
        self.angle_label.setText(f"{v}° between neighbouring faces")

    # ------------------------------------------------------------------ pair edits
    def start_pair(self) -> None:
        """Begin a new pair; it enters the scenario when both jaws are assigned."""
        plug = self.plug()
        if plug is None:
            return
        names = {sp.name for sp in plug.surface_pairs}
        k = len(plug.surface_pairs) + 1
        while f"SP{k}" in names:
            k += 1
        self.draft = {"name": f"SP{k}", "a": None, "b": None}
        self.refresh()
        self.pair_list.setCurrentRow(self.pair_list.count() - 1)

    def assign(self, jaw: str) -> None:
        """Assign the selection to jaw ``"a"`` or ``"b"`` of the current (or new) pair."""
        plug = self.plug()
        if plug is None or not self.selection:
            return
        faces = tuple(sorted(int(f) for f in self.selection))
        sp = self.current_pair()
        if sp is None:
            if self.draft is None:
                self.start_pair()
            self.draft[jaw] = faces
            self.selection = set()
            if self.draft["a"] and self.draft["b"]:
                new = SurfacePair(self.draft["name"], jaw_a_faces=self.draft["a"],
                                  jaw_b_faces=self.draft["b"])
                self.draft = None
                self._replace_plug(dataclasses.replace(
                    plug, surface_pairs=plug.surface_pairs + (new,)),
                    f"add surface pair {new.name}")
                self.pair_list.setCurrentRow(len(plug.surface_pairs))
            else:
                self.refresh()
            self._selection_updated()
            return
        new = dataclasses.replace(sp, **{f"jaw_{jaw}": None, f"jaw_{jaw}_faces": faces})
        pairs = tuple(new if p is sp else p for p in plug.surface_pairs)
        self.selection = set()
        self._replace_plug(dataclasses.replace(plug, surface_pairs=pairs),
                           f"{sp.name}: jaw {jaw.upper()} ← {len(faces)} faces")
        self._selection_updated()

    def remove_pair(self) -> None:
        plug = self.plug()
        sp = self.current_pair()
        if sp is None:
            if self.draft is not None:
                self.draft = None
                self.refresh()
            return
        pairs = tuple(p for p in plug.surface_pairs if p is not sp)
        self._replace_plug(dataclasses.replace(plug, surface_pairs=pairs),
                           f"delete surface pair {sp.name}")

    def _rename_dialog(self) -> None:
        sp = self.current_pair()
        if sp is None:
            return
        name, ok = QInputDialog.getText(self, "Rename surface pair", "Name:", text=sp.name)
        if ok and name.strip():
            self.rename(sp, name.strip())

    def rename(self, sp: SurfacePair, name: str) -> None:
        plug = self.plug()
        if name in {p.name for p in plug.surface_pairs if p is not sp}:
            return
        pairs = tuple(dataclasses.replace(p, name=name) if p is sp else p
                      for p in plug.surface_pairs)
        self._replace_plug(dataclasses.replace(plug, surface_pairs=pairs),
                           f"rename {sp.name} → {name}")

    # ------------------------------------------------------------------ meshes
    def _unit_changed(self, _i: int) -> None:
        plug = self.plug()
        unit = self.unit_combo.currentText()
        if plug is not None and unit != plug.mesh_unit:
            self._replace_plug(dataclasses.replace(plug, mesh_unit=unit),
                               f"{plug.name}: mesh unit {unit}")

    def _load_mesh_dialog(self) -> None:
        start = str(self.doc.path.parent) if self.doc.path else ""
        path, _ = QFileDialog.getOpenFileName(self, "Plug mesh", start, MESH_FILTER)
        if path:
            self.set_plug_mesh(Path(path))

    def set_plug_mesh(self, path: Path) -> None:
        """Use ``path`` as the current plug's mesh (or add a plug when there is none).

        Face-index pairs refer to the old mesh, so they are dropped with the change."""
        sc = self.doc.scenario
        unit = self.unit_combo.currentText()
        try:
            load_metric_mesh(path, 1.0)
        except InputError as exc:
            self.pair_info.setText(f"<span style='color:#b00'>{exc.one_line()}</span>")
            return
        plug = self.plug()
        if plug is None:
            new = Plug(name=path.stem, mesh=path.resolve(), mesh_unit=unit,
                       cci=PoseSpec((0.0, 0.0, 0.0), (np.pi, 0.0, 0.0)))
            self.doc.apply(dataclasses.replace(sc, plugs=sc.plugs + (new,)),
                           f"add plug {new.name}")
            return
        pairs = tuple(sp for sp in plug.surface_pairs if sp.jaw_a_faces is None
                      and sp.jaw_b_faces is None)
        self._replace_plug(dataclasses.replace(plug, mesh=path.resolve(), mesh_unit=unit,
                                               surface_pairs=pairs),
                           f"{plug.name}: mesh {path.name}")

    def close_view(self) -> None:
        self.plotter.close()


def _icon(color: str) -> QIcon:
    pm = QPixmap(14, 14)
    pm.fill(QColor(color))
    return QIcon(pm)
