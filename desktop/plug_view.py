"""Plug view: the plug mesh, face picking with smooth-region growing, surface pairs."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyvista as pv
from PySide6.QtCore import QEvent, QObject, QPoint, Qt, Signal
from PySide6.QtGui import QColor, QIcon, QKeySequence, QPainter, QPixmap, QShortcut
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDialog,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QPushButton,
    QScrollArea,
    QSizePolicy,
    QSplitter,
    QTabWidget,
    QToolButton,
    QVBoxLayout,
    QWidget,
)
from vtkmodules.vtkRenderingCore import vtkCellPicker

from desktop.document import ScenarioDocument
from desktop.meshes import (
    GROW_MODES,
    FaceGraph,
    GrowRule,
    compact_ranges,
    load_metric_mesh,
    to_polydata,
)
from desktop.plug_dialogs import FaceSelectDialog, MeshChangeDialog
from desktop.render import display_to_qt, make_plotter, one_render, qt_to_display
from desktop.render import world_to_display as _world_to_display
from desktop.trajectory_editor import POSE_PARTS, PoseEditor
from desktop.widgets import INVALID_STYLE, FieldNote, QuantityEdit
from solver.errors import InputError
from solver.scenario import Plug, PoseSpec, SurfacePair
from solver.scenario import default_cci as scenario_default_cci
from solver.units import DIMENSIONLESS

if TYPE_CHECKING:  # trimesh loads in ~1 s: only when a mesh is read
    import trimesh

# (jaw A, jaw B) colours per pair: two different hues, so the jaws are told apart too
PAIR_COLORS = [("#d62728", "#1f77b4"), ("#ff7f0e", "#17becf"), ("#9467bd", "#2ca02c"),
               ("#8c564b", "#e377c2"), ("#bcbd22", "#393b79")]
DRAFT_COLORS = ("#444444", "#999999")
BASE_RGB = (205, 205, 205)
SELECTION_RGB = (255, 215, 0)
MESH_FILTER = "Meshes (*.stl *.obj *.ply *.STL *.OBJ *.PLY)"
MESH_UNITS = ("mm", "m", "cm", "in")
EDGE_LIMIT = 2000  # draw triangle edges only on meshes with at most this many faces
TRIAD_RGB = ("#d62728", "#2ca02c", "#1f77b4")  # CCI x, y, z
APPROACH_COLOR = "#e6007e"  # the gripper of the selected pair: approach, fingers, guides
ZERO_AXIS = "the grasp axis must not be the zero vector"
CLICK_SLOP_PX = 3  # a press and release further apart than this is a drag (rotates)
STANDARD_VIEWS = {"front": "view_xz", "top": "view_xy", "side": "view_yz",
                  "iso": "view_isometric"}
SIDE_PANEL_MAX_PX = 330
SIDE_PANEL_MIN_PX = 180  # narrower windows scroll the panel instead of squeezing the view


def _rgb(hex_color: str) -> tuple[int, int, int]:
    c = QColor(hex_color)
    return c.red(), c.green(), c.blue()


class _MouseFilter(QObject):
    """Left clicks on the VTK widget → PlugView; the event still reaches VTK, so a drag
    rotates the camera as before."""

    def __init__(self, view: PlugView) -> None:
        super().__init__(view)
        self.view = view
        self.press: QPoint | None = None

    def eventFilter(self, obj, event) -> bool:  # noqa: N802 - Qt API
        t = event.type()
        if t == QEvent.Type.MouseButtonPress and event.button() == Qt.MouseButton.LeftButton:
            self.press = event.position().toPoint()
        elif (t == QEvent.Type.MouseButtonRelease
              and event.button() == Qt.MouseButton.LeftButton and self.press is not None):
            pos = event.position().toPoint()
            moved = (pos - self.press).manhattanLength()
            self.press = None
            if moved <= CLICK_SLOP_PX:
                self.view.clicked(pos, event.modifiers())
        return False


class PlugView(QWidget):
    """Pick plug faces and build surface pairs (stored as jaw_a_faces / jaw_b_faces).

    A left click selects the smooth region around the face under the cursor (rules in
    the "Selection" box); shift+click adds to the selection, ctrl+click removes from it,
    a drag rotates. ``error(str)`` carries messages the main window shows as errors.
    """

    selection_changed = Signal(int)
    error = Signal(str)
    panel_toggled = Signal(bool)

    def __init__(self, doc: ScenarioDocument, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.doc = doc
        self.mesh: trimesh.Trimesh | None = None
        self.graph: FaceGraph | None = None
        self.poly: pv.PolyData | None = None
        self.actor = None
        self.selection: set[int] = set()
        self.draft: dict[str, tuple[int, ...] | None] | None = None
        self._mesh_key: tuple[str, float] | None = None
        self._colour_slots: dict[tuple[str, str], int] = {}
        self._geometry: dict[tuple, dict] = {}
        self._patches: dict[tuple[str, float], pv.PolyData | None] = {}
        self._axis_actor = None
        self._approach_actors: dict[str, object] = {}  # "arrow", "fingers", "guides"
        self.approach_geometry: dict | None = None  # what the approach actors show
        self._measure_actors: list = []
        self.measure_points: list[np.ndarray] = []
        self.measured_mm: float | None = None
        self.face_dialog: FaceSelectDialog | None = None  # while open (tests reach it)
        self.mesh_dialog: MeshChangeDialog | None = None
        self.picker = vtkCellPicker()
        self.picker.SetTolerance(0.0005)
        self.plotter = make_plotter(self)
        self.plotter.add_axes(color="black")
        self._mouse = _MouseFilter(self)
        self.plotter.interactor.installEventFilter(self._mouse)

        top = self._build_top_bar()
        views = self._build_view_bar()
        side = self._build_side_panel()
        left = QWidget()
        ll = QVBoxLayout(left)
        ll.setContentsMargins(0, 0, 0, 0)
        ll.addLayout(views)
        ll.addWidget(self.plotter.interactor, 1)
        self.split = QSplitter()
        self.split.addWidget(left)
        self.split.addWidget(side)
        self.split.setStretchFactor(0, 1)
        self.split.setStretchFactor(1, 0)
        self.split.setCollapsible(0, False)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(2, 2, 2, 2)
        lay.addLayout(top)
        lay.addWidget(self.split, 1)
        self._shown_inputs: tuple | None = None  # what the view shows of the scenario
        doc.changed.connect(lambda _s: self._doc_changed())
        self.refresh()

    # ------------------------------------------------------------------ widgets
    def _build_top_bar(self) -> QHBoxLayout:
        self.plug_combo = QComboBox()
        self.plug_combo.setToolTip("the plug whose mesh and surface pairs are shown")
        self.plug_combo.currentIndexChanged.connect(lambda _i: self.refresh())
        self.load_button = QPushButton("Load mesh…")
        self.load_button.setToolTip("give the current plug another mesh (STL, OBJ, PLY)")
        self.load_button.clicked.connect(self._load_mesh_dialog)
        self.unit_combo = QComboBox()
        self.unit_combo.addItems(MESH_UNITS)
        self.unit_combo.setToolTip("length unit of the numbers in the mesh file")
        self.unit_combo.activated.connect(self._unit_changed)
        top = QHBoxLayout()
        top.addWidget(QLabel("Plug"))
        top.addWidget(self.plug_combo, 1)
        top.addWidget(QLabel("unit"))
        top.addWidget(self.unit_combo)
        top.addWidget(self.load_button)
        return top

    def _build_view_bar(self) -> QHBoxLayout:
        bar = QHBoxLayout()
        bar.setSpacing(2)
        self.view_buttons: dict[str, QToolButton] = {}
        for name in (*STANDARD_VIEWS, "fit"):
            b = QToolButton()
            b.setText(name)
            b.setToolTip("fit the plug into the view" if name == "fit" else
                         f"look at the plug from the {name} (EC frame)")
            b.clicked.connect(lambda _c=False, n=name: self.set_view(n))
            bar.addWidget(b)
            self.view_buttons[name] = b
        self.grid_box = QCheckBox("grid")
        self.grid_box.setToolTip("bounding grid with labels in millimetres")
        self.grid_box.setChecked(True)
        self.grid_box.toggled.connect(lambda _on: self._rebuild())
        self.approach_box = QCheckBox("approach")
        self.approach_box.setToolTip(
            "the selected pair's gripper: an arrow from the grasp centre along −approach "
            "over the finger length to the jaw guide, and each finger from its jaw's "
            "pressure centre to its jaw guide point (SPEC 7.2; dashed length when the pair "
            "has no finger_length)")
        self.approach_box.setChecked(True)
        self.approach_box.toggled.connect(lambda _on: self._update_axis())
        self.measure_button = QToolButton()
        self.measure_button.setText("measure")
        self.measure_button.setCheckable(True)
        self.measure_button.setToolTip("click two points on the plug: their distance in mm")
        self.measure_button.toggled.connect(self._measure_toggled)
        self.measure_label = QLabel("")
        self.measure_label.setSizePolicy(QSizePolicy.Policy.Ignored,
                                         QSizePolicy.Policy.Preferred)
        self.panel_button = QToolButton()
        self.panel_button.setText("panel ▸")
        self.panel_button.setCheckable(True)
        self.panel_button.setChecked(True)
        self.panel_button.setToolTip("show or hide the surface-pair / CCI panel")
        self.panel_button.toggled.connect(self._panel_toggled)
        bar.addSpacing(8)
        bar.addWidget(self.grid_box)
        bar.addWidget(self.approach_box)
        bar.addWidget(self.measure_button)
        bar.addWidget(self.measure_label, 1)
        bar.addWidget(self.panel_button)
        return bar

    def _spin(self, value: float, tip: str, top: float = 90.0) -> QDoubleSpinBox:
        s = QDoubleSpinBox()
        s.setRange(0.0, top)
        s.setDecimals(1)
        s.setSuffix(" °")
        s.setValue(value)
        s.setToolTip(tip)
        return s

    def _build_side_panel(self) -> QTabWidget:
        rule = GrowRule()
        self.mode_combo = QComboBox()
        self.mode_combo.addItems(["flat surface", "curved surface"])
        self.mode_combo.setToolTip("flat: faces close to the clicked face's normal; curved: "
                                   "faces whose normals stay in a band around the "
                                   "surface's axis (cylinders, cones)")
        self.mode_combo.currentIndexChanged.connect(self._mode_changed)
        self.neighbour_spin = self._spin(rule.neighbour_deg, "largest angle between the "
                                         "normals of two neighbouring faces")
        self.seed_spin = self._spin(rule.seed_deg, "flat: largest angle between a face's "
                                    "normal and the clicked face's normal", 180.0)
        self.band_spin = self._spin(rule.band_deg, "curved: largest angle between a face's "
                                    "normal and the plane perpendicular to the axis")
        self.sweep_spin = self._spin(rule.sweep_deg, "curved: largest angle between a "
                                     "face's normal and the clicked face's normal "
                                     "(90° = half a cylinder)", 180.0)
        self.sel_label = QLabel("no faces selected")
        self.sel_label.setWordWrap(True)
        self.clear_button = QPushButton("Clear")
        self.clear_button.setToolTip("clear the selection")
        self.clear_button.clicked.connect(self.clear_selection)
        self.select_button = QPushButton("By index / normal…")
        self.select_button.setToolTip("select faces from the keyboard (Ctrl+I)")
        self.select_button.clicked.connect(self.select_dialog)
        QShortcut(QKeySequence("Ctrl+I"), self, self.select_dialog)

        sel_box = QGroupBox("Selection")
        sf = QFormLayout(sel_box)
        sf.addRow("grow", self.mode_combo)
        sf.addRow("neighbours ≤", self.neighbour_spin)
        self._seed_row = QLabel("from clicked ≤")
        sf.addRow(self._seed_row, self.seed_spin)
        self._band_row = QLabel("band around axis ≤")
        sf.addRow(self._band_row, self.band_spin)
        self._sweep_row = QLabel("sweep ≤")
        sf.addRow(self._sweep_row, self.sweep_spin)
        row = QHBoxLayout()
        row.addWidget(self.select_button)
        row.addWidget(self.clear_button)
        sf.addRow(row)
        sf.addRow(self.sel_label)
        hint = QLabel("click: region · shift: add · ctrl: remove · drag: rotate")
        hint.setWordWrap(True)
        hint.setStyleSheet("color: #555;")
        sf.addRow(hint)
        self._mode_changed(0)

        self.pair_list = QListWidget()
        self.pair_list.setToolTip("surface pairs of this plug (F2 renames, Delete deletes)")
        self.pair_list.currentRowChanged.connect(lambda _r: self._pair_row_changed())
        self.pair_list.itemChanged.connect(self._item_renamed)
        QShortcut(QKeySequence(Qt.Key.Key_Delete), self.pair_list, self.remove_pair,
                  context=Qt.ShortcutContext.WidgetShortcut)
        self.new_pair = QPushButton("New pair")
        self.new_pair.setToolTip("start a pair; it is added when jaw A and jaw B have faces")
        self.new_pair.clicked.connect(self.start_pair)
        self.rename_pair = QPushButton("Rename")
        self.rename_pair.setToolTip("rename the pair (F2)")
        self.rename_pair.clicked.connect(self._rename_current)
        self.delete_pair = QPushButton("Delete")
        self.delete_pair.setToolTip("delete the pair (Delete)")
        self.delete_pair.clicked.connect(self.remove_pair)
        self.assign_a = QPushButton("Selection → jaw A")
        self.assign_a.setToolTip("the selected faces become jaw A's contact patch")
        self.assign_a.clicked.connect(lambda: self.assign("a"))
        self.assign_b = QPushButton("Selection → jaw B")
        self.assign_b.setToolTip("the selected faces become jaw B's contact patch")
        self.assign_b.clicked.connect(lambda: self.assign("b"))
        self.pair_info = QLabel("")
        self.pair_info.setWordWrap(True)
        self.pair_info.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)

        self.cci_editor = PoseEditor()
        self.cci_editor.committed.connect(self.set_cci)
        cci_box = QGroupBox("CCI pose (in the EC frame)")
        cl = QVBoxLayout(cci_box)
        cl.addWidget(self.cci_editor)
        cl.addWidget(FieldNote("CCI pose", self.cci_editor.edits(), POSE_PARTS))
        self.cci_box = cci_box

        self.axis_auto = QCheckBox("from patch normals")
        self.axis_auto.setChecked(True)
        self.axis_auto.setToolTip("grasp axis from the jaw patches' normals, or given (EC)")
        self.axis_auto.clicked.connect(self._axis_auto_clicked)
        self.axis_edits = [QuantityEdit(DIMENSIONLESS, "") for _ in range(3)]
        axis_row = QHBoxLayout()
        for name, e in zip("xyz", self.axis_edits, strict=True):
            e.setToolTip(f"grasp axis {name} component (EC frame, any length)")
            axis_row.addWidget(QLabel(name))
            axis_row.addWidget(e)
            e.committed.connect(lambda _v: self._axis_edited())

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
        pl.addWidget(FieldNote("grasp axis", self.axis_edits, ("x", "y", "z")))
        pl.addWidget(self.pair_info)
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
        side.addTab(_scrolling(pairs_tab), "Surface pairs")
        side.addTab(_scrolling(cci_tab), "CCI pose")
        side.setMaximumWidth(SIDE_PANEL_MAX_PX)
        side.setMinimumWidth(SIDE_PANEL_MIN_PX)
        self.side_tabs = side
        return side

    def _panel_toggled(self, on: bool) -> None:
        self.side_tabs.setVisible(on)
        self.panel_button.setText("panel ▸" if on else "◂ panel")
        self.panel_toggled.emit(on)

    def _mode_changed(self, index: int) -> None:
        curved = GROW_MODES[index] == "curved"
        for w in (self._seed_row, self.seed_spin):
            w.setVisible(not curved)
        for w in (self._band_row, self.band_spin, self._sweep_row, self.sweep_spin):
            w.setVisible(curved)

    def grow_rule(self) -> GrowRule:
        """The region-growing rule set in the "Selection" box."""
        return GrowRule(neighbour_deg=self.neighbour_spin.value(),
                        seed_deg=self.seed_spin.value(),
                        mode=GROW_MODES[self.mode_combo.currentIndex()],
                        band_deg=self.band_spin.value(), sweep_deg=self.sweep_spin.value())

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
            self.plug_combo.blockSignals(True)
            self.plug_combo.setItemText(i, new.name)
            self.plug_combo.blockSignals(False)
        self.doc.apply(dataclasses.replace(sc, plugs=tuple(plugs), cables=cables), text)

    def pair_colors(self, name: str) -> tuple[str, str]:
        """(jaw A, jaw B) colours of a pair of the current plug; a pair keeps its colours
        while others are added or deleted."""
        plug = self.plug()
        key = (plug.name if plug else "", name)
        if key not in self._colour_slots:
            used = {v for (p, _n), v in self._colour_slots.items() if p == key[0]}
            self._colour_slots[key] = next(k for k in range(len(used) + 1) if k not in used)
        return PAIR_COLORS[self._colour_slots[key] % len(PAIR_COLORS)]

    def _forget_colours(self, plug: Plug | None) -> None:
        if plug is None:
            return
        names = {sp.name for sp in plug.surface_pairs}
        for key in [k for k in self._colour_slots if k[0] == plug.name and k[1] not in names]:
            del self._colour_slots[key]

    # ------------------------------------------------------------------ refresh
    def _inputs(self) -> tuple | None:
        """The part of the scenario this view shows: plugs (meshes, CCI, pairs) and the
        pressure model (the pairs' pressure centres)."""
        sc = self.doc.scenario
        return None if sc is None else (sc.plugs, sc.settings.pressure)

    def _doc_changed(self) -> None:
        """An edit elsewhere (a cable, a setting) leaves the plug view as it is: no
        rebuild, no render."""
        if self._inputs() != self._shown_inputs:
            self.refresh()

    def refresh(self) -> None:
        """Re-read plugs and pairs from the document and redraw (one render)."""
        sc = self.doc.scenario
        self._shown_inputs = self._inputs()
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
        self._forget_colours(plug)
        self._fill_pair_list(plug)
        self._rebuild()
        self._show_pair_info()

    def _fill_pair_list(self, plug: Plug | None) -> None:
        row = self.pair_list.currentRow()
        self.pair_list.blockSignals(True)
        self.pair_list.clear()
        if plug is not None:
            for sp in plug.surface_pairs:
                item = QListWidgetItem(_icon(*self.pair_colors(sp.name)), sp.name)
                item.setFlags(item.flags() | Qt.ItemFlag.ItemIsEditable)
                item.setData(Qt.ItemDataRole.UserRole, sp.name)
                item.setToolTip(self._pair_tooltip(sp))
                self.pair_list.addItem(item)
        if self.draft is not None:
            item = QListWidgetItem(_icon(*DRAFT_COLORS), f"{self.draft['name']} (new)")
            f = item.font()
            f.setItalic(True)
            item.setFont(f)
            item.setToolTip("unfinished: assign faces to jaw A and jaw B")
            self.pair_list.addItem(item)
        if self.pair_list.count():
            self.pair_list.setCurrentRow(min(max(row, 0), self.pair_list.count() - 1))
        self.pair_list.blockSignals(False)

    @staticmethod
    def _pair_tooltip(sp: SurfacePair) -> str:
        parts = []
        for jaw in ("a", "b"):
            faces = getattr(sp, f"jaw_{jaw}_faces")
            f = getattr(sp, f"jaw_{jaw}")
            parts.append(f"jaw {jaw.upper()}: " + (f"faces {compact_ranges(faces)}" if faces
                                                   else f"patch file {Path(f).name}"))
        return "\n".join(parts)

    def _load_plug_mesh(self, plug: Plug | None) -> None:
        key = None if plug is None else (str(plug.mesh), plug.mesh_scale)
        if key == self._mesh_key:
            return
        self._mesh_key = key
        self.selection.clear()
        self._geometry.clear()
        self._clear_measure()
        self.mesh = self.poly = self.graph = None
        if plug is None:
            return
        try:
            self.mesh = load_metric_mesh(plug.mesh, plug.mesh_scale)
        except InputError as exc:
            self.pair_info.setText(f"<span style='color:#b00'>{exc.one_line()}</span>")
            self.error.emit(exc.one_line())
            return
        self.graph = FaceGraph(self.mesh)
        self.poly = to_polydata(self.mesh)
        self.poly.cell_data["rgb"] = np.tile(np.array(BASE_RGB, np.uint8), (self.poly.n_cells, 1))
        self._first_view = True

    def _face_colors(self) -> np.ndarray:
        n = len(self.mesh.faces)
        rgb = np.tile(np.array(BASE_RGB, np.uint8), (n, 1))
        plug = self.plug()
        for sp in plug.surface_pairs if plug is not None else ():
            for faces, color in zip((sp.jaw_a_faces, sp.jaw_b_faces), self.pair_colors(sp.name),
                                    strict=True):
                if faces:
                    rgb[np.array([f for f in faces if 0 <= f < n], int)] = _rgb(color)
        if self.draft is not None:
            for jaw, color in zip("ab", DRAFT_COLORS, strict=True):
                if self.draft.get(jaw):
                    rgb[np.array(self.draft[jaw], int)] = _rgb(color)
        if self.selection:
            rgb[np.array(sorted(self.selection), int)] = SELECTION_RGB
        return rgb

    def redraw(self) -> None:
        """Rebuild the plug scene (one render)."""
        self._rebuild()

    def _rebuild(self) -> None:
        p = self.plotter
        with one_render(p):
            camera = None if getattr(self, "_first_view", True) else p.camera_position
            p.clear_actors()
            p.remove_bounds_axes()
            self.actor = None
            self._axis_actor = None
            self._approach_actors = {}
            self._measure_actors = []
            if self.mesh is None:
                return
            self.poly.cell_data["rgb"] = self._face_colors()
            self.actor = p.add_mesh(self.poly, scalars="rgb", rgb=True,
                                    show_edges=self.poly.n_cells <= EDGE_LIMIT,
                                    edge_color="#707070", line_width=0.5, pickable=True,
                                    reset_camera=False)
            plug = self.plug()
            self._draw_patch_files(plug)
            self._draw_axis()
            self._draw_cci(plug)
            self._draw_measure()
            if self.grid_box.isChecked():
                self._draw_grid()
            if camera is None:
                p.view_isometric()
                p.reset_camera()
                self._first_view = False
            else:
                p.camera_position = camera

    def _draw_patch_files(self, plug: Plug | None) -> None:
        for sp in plug.surface_pairs if plug else ():
            for f, color in zip((sp.jaw_a, sp.jaw_b), self.pair_colors(sp.name), strict=True):
                if f is not None:
                    patch = self._patch_polydata(f, plug.mesh_scale)
                    if patch is None:
                        continue
                    actor = self.plotter.add_mesh(patch, color=color, pickable=False,
                                                  reset_camera=False)
                    # drawn over the coplanar plug faces instead of fighting them
                    actor.mapper.SetResolveCoincidentTopologyToPolygonOffset()
                    actor.mapper.SetRelativeCoincidentTopologyPolygonOffsetParameters(-2, -2)

    def _patch_polydata(self, path: Path, scale: float) -> pv.PolyData | None:
        """A jaw patch file as drawn (read once per file and unit)."""
        key = (str(path), scale)
        if key not in self._patches:
            try:
                self._patches[key] = to_polydata(load_metric_mesh(path, scale))
            except InputError:
                self._patches[key] = None
        return self._patches[key]

    def _draw_grid(self) -> None:
        b = np.asarray(self.mesh.bounds, float)  # metres
        mm = (b * 1000.0).T.ravel()  # xmin, xmax, ymin, ymax, zmin, zmax in mm
        self.plotter.show_grid(bounds=b.T.ravel(), axes_ranges=mm, xtitle="x [mm]",
                               ytitle="y [mm]", ztitle="z [mm]", color="#555555",
                               font_size=9, n_xlabels=3, n_ylabels=3, n_zlabels=3,
                               fmt="%.0f")

    def set_view(self, name: str) -> None:
        """A standard view (front, top, side, iso; EC frame) or "fit" (one render)."""
        p = self.plotter
        with one_render(p):
            if name != "fit":
                getattr(p, STANDARD_VIEWS[name])(render=False)
            p.reset_camera(render=False)

    def _recolor(self) -> None:
        """New face colours only (selection or pair change without new geometry)."""
        if self.poly is None or self.actor is None:
            return
        with one_render(self.plotter):
            data = self.actor.mapper.dataset
            data.cell_data["rgb"] = self._face_colors()
            data.Modified()

    # ------------------------------------------------------------------ pair analysis
    def pair_geometry(self, sp: SurfacePair) -> dict:
        """Patches, triangle counts and grasp axis of a pair (via solver.contact)."""
        key = (sp, self._mesh_key)
        try:
            return self._geometry[key]
        except KeyError:
            pass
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
        axis = (np.array(sp.grasp_axis, float) if sp.grasp_axis is not None
                else default_grasp_axis(pa, pb))
        ca = pa.areas @ pa.centroids / pa.area
        cb = pb.areas @ pb.centroids / pb.area
        out = {"a": pa, "b": pb, "axis": axis, "centre_a": ca, "centre_b": cb,
               "frame": self._gripper_frame(sp, pa, pb)}
        self._geometry[key] = out
        return out

    def _gripper_frame(self, sp: SurfacePair, pa, pb):
        """The pair's gripper frame G and jaw guide points (solver.selection.checks), or
        None when the jaws do not face each other or the approach is refused."""
        from types import SimpleNamespace

        from solver.contact.pair import build_jaws
        from solver.selection.checks import gripper_frame

        sc = self.doc.scenario
        try:
            g, ja, jb = build_jaws(pa, pb, 0.0, sc.settings.pressure if sc else "uniform",
                                   sp.grasp_axis)
            return gripper_frame(SimpleNamespace(grasp_axis=g, jaws=(ja, jb)),
                                 sp.finger_length or 0.0, sp.approach)
        except (InputError, ValueError, ZeroDivisionError):
            return None

    def pair_error(self, sp: SurfacePair, exc: InputError) -> str:
        """An error of a pair's geometry, naming the plug and the pair."""
        plug = self.plug()
        where = exc.field.replace("jaw_a", "jaw A").replace("jaw_b", "jaw B") if exc.field \
            else ""
        return (f"plug “{plug.name if plug else '?'}”, surface pair “{sp.name}”"
                f"{', ' + where if where else ''}: {exc.reason}")

    def current_pair(self) -> SurfacePair | None:
        plug = self.plug()
        r = self.pair_list.currentRow()
        if plug is None or r < 0 or r >= len(plug.surface_pairs):
            return None
        return plug.surface_pairs[r]

    def _pair_row_changed(self) -> None:
        self._show_pair_info()
        self._update_axis()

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
            self.pair_info.setText(f"<span style='color:#b00'>{self.pair_error(sp, exc)}"
                                   "</span>")
            return
        ax = ", ".join(f"{_clean(v):+.3f}" for v in g["axis"])
        given = "given" if sp.grasp_axis is not None else "from the patch normals"
        ca, cb = self.pair_colors(sp.name)
        self.pair_info.setText(
            f"<b>{sp.name}</b><br>grasp axis ({given}, EC frame): [{ax}]<br>"
            f"<span style='color:{ca}'>■</span> jaw A: {g['a'].n_elements} triangles, "
            f"{g['a'].area * 1e6:.1f} mm²<br>"
            f"<span style='color:{cb}'>■</span> jaw B: {g['b'].n_elements} triangles, "
            f"{g['b'].area * 1e6:.1f} mm²" + self._approach_text(sp, g))

    @staticmethod
    def _approach_text(sp: SurfacePair, g: dict) -> str:
        frame = g.get("frame")
        if frame is None:
            return ""
        z = ", ".join(f"{_clean(v):+.3f}" for v in frame.rotation[:, 2])
        given = "given" if sp.approach is not None else "default"
        fl = (f"{sp.finger_length * 1e3:.4g} mm" if sp.finger_length is not None
              else "not given")
        return (f"<br><span style='color:{APPROACH_COLOR}'>━</span> approach ({given}, EC): "
                f"[{z}], finger length {fl}")

    def _draw_axis(self) -> None:
        sp = self.current_pair()
        if sp is None or self.mesh is None:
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
        self._axis_actor = self.plotter.add_mesh(arrow, color="black", pickable=False,
                                                 reset_camera=False)
        self._draw_approach(sp, g, size)

    def _draw_approach(self, sp: SurfacePair, g: dict, size: float) -> None:
        """The gripper of the pair (SPEC 7.2, EC frame): arrow c → c − L·z_G, fingers
        c_j → Q_j = c_j − L·z_G, guide points. Frame from solver.selection (pressure
        centres of the contact model's jaws); L = 0.4 × plug size when not given."""
        self.approach_geometry = None
        if not self.approach_box.isChecked():
            return
        frame = g.get("frame")
        if frame is None:
            return
        z = frame.rotation[:, 2]
        length = frame.finger_length
        c = frame.centre
        shown = length if length > 0 else 0.4 * size
        arrow = pv.Arrow(start=c, direction=-z, scale=shown, tip_length=0.15,
                         tip_radius=0.04, shaft_radius=0.012)
        guides = frame.pressure_centres - shown * z
        fingers = pv.PolyData(np.vstack([frame.pressure_centres, guides]),
                              lines=np.array([2, 0, 2, 2, 1, 3]))
        add = self.plotter.add_mesh
        self._approach_actors = {
            "arrow": add(arrow, color=APPROACH_COLOR, pickable=False, reset_camera=False),
            "fingers": add(fingers, color=APPROACH_COLOR, line_width=3, pickable=False,
                           reset_camera=False),
            "guides": add(pv.PolyData(guides), color=APPROACH_COLOR, point_size=10,
                          render_points_as_spheres=True, pickable=False, reset_camera=False),
        }
        if not length > 0:
            self._approach_actors["fingers"].prop.line_stipple_pattern = 0x0F0F
            self._approach_actors["arrow"].prop.opacity = 0.5
        self.approach_geometry = {"centre": c, "direction": -z, "length": shown,
                                  "finger_length": sp.finger_length,
                                  "pressure_centres": frame.pressure_centres,
                                  "guide_points": guides}

    def _update_axis(self) -> None:
        """Redraw only the grasp-axis arrow (another pair was selected): one render."""
        if self.mesh is None:
            return
        with one_render(self.plotter):
            for actor in [self._axis_actor, *self._approach_actors.values()]:
                if actor is not None:
                    self.plotter.remove_actor(actor, render=False)
            self._axis_actor = None
            self._approach_actors = {}
            self.approach_geometry = None
            self._draw_axis()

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
            self.plotter.add_mesh(arrow, color=color, pickable=False, reset_camera=False)

    # ------------------------------------------------------------------ CCI and axis edits
    def set_cci(self, cci: PoseSpec) -> None:
        """Make ``cci`` (EC frame) the current plug's CCI pose (one undoable edit)."""
        plug = self.plug()
        if plug is None:
            return
        i = self.doc.scenario.plugs.index(plug)
        self.doc.note_units(self.cci_editor.typed_units(f"plugs[{i}].cci"))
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
                e.set_value(_clean(float(axis[k])))
            else:
                e.clear()
                e.setStyleSheet("")
                e.setToolTip("")

    def _axis_auto_clicked(self, checked: bool) -> None:
        if checked:
            self.set_grasp_axis(None)
            return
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
    def clicked(self, pos: QPoint, modifiers) -> None:
        """A left click (not a drag) at widget position ``pos``."""
        x, y = qt_to_display(self.plotter.interactor, pos)
        if self.measure_button.isChecked():
            self.measure_at(x, y)
            return
        face = self.pick_at(x, y)
        if face is None:
            return
        if modifiers & Qt.KeyboardModifier.ShiftModifier:
            mode = "add"
        elif modifiers & Qt.KeyboardModifier.ControlModifier:
            mode = "remove"
        else:
            mode = "replace"
        self.select_face(face, mode)

    def _pick(self, x: float, y: float) -> tuple[int, np.ndarray] | None:
        if self.actor is None:
            return None
        self.picker.InitializePickList()
        self.picker.AddPickList(self.actor)
        self.picker.PickFromListOn()
        ok = self.picker.Pick(float(x), float(y), 0.0, self.plotter.renderer)
        cell = self.picker.GetCellId()
        if not ok or cell < 0 or self.picker.GetActor() is not self.actor:
            return None
        return int(cell), np.array(self.picker.GetPickPosition(), float)

    def pick_at(self, x: float, y: float) -> int | None:
        """Face index of the plug mesh under display point (x, y), or None."""
        hit = self._pick(x, y)
        return None if hit is None else hit[0]

    def display_point(self, face: int) -> tuple[float, float]:
        """Display coordinates (VTK pixels) of a face centre."""
        return _world_to_display(self.plotter.renderer, self.mesh.triangles_center[face])

    def widget_point(self, face: int) -> QPoint:
        """Position in the VTK widget (Qt coordinates) of a face centre: where a user
        would click to pick it."""
        return display_to_qt(self.plotter.interactor, *self.display_point(face))

    def select_face(self, face: int, mode: str = "replace") -> None:
        """Select the smooth region around ``face``: mode replace | add | remove."""
        self.select_faces(self.graph.region(face, self.grow_rule()), mode)

    def select_faces(self, faces: set[int], mode: str = "replace") -> None:
        """Change the selection by ``faces``: mode replace | add | remove (one render)."""
        if mode == "replace":
            self.selection = set(faces)
        elif mode == "add":
            self.selection |= set(faces)
        else:
            self.selection -= set(faces)
        self._selection_updated()

    def select_dialog(self) -> None:
        """The keyboard alternative: faces by index or by normal direction."""
        if self.graph is None:
            return
        dlg = FaceSelectDialog(self.graph, self._selection_normal(), self)
        self.face_dialog = dlg  # reachable for tests while it is open
        if dlg.exec() == QDialog.DialogCode.Accepted:
            self.select_faces(dlg.faces, dlg.mode())
        self.face_dialog = None

    def _selection_normal(self) -> np.ndarray:
        if not self.selection:
            return np.array([0.0, 0.0, 1.0])
        idx = np.array(sorted(self.selection))
        n = self.graph.areas[idx] @ self.graph.normals[idx]
        norm = np.linalg.norm(n)
        return n / norm if norm > 1e-12 else np.array([0.0, 0.0, 1.0])

    def clear_selection(self) -> None:
        self.select_faces(set())

    def _selection_label(self) -> None:
        n = len(self.selection)
        text = "no faces selected"
        if n:
            text = f"{n} face{'s' if n != 1 else ''} selected: {compact_ranges(self.selection)}"
            if len(text) > 90:
                text = text[:87] + "…"
        self.sel_label.setText(text)

    def _selection_updated(self) -> None:
        self._selection_label()
        self._recolor()
        self.selection_changed.emit(len(self.selection))

    # ------------------------------------------------------------------ measuring
    def _measure_toggled(self, on: bool) -> None:
        self._clear_measure()
        self.measure_label.setText("click two points on the plug" if on else "")
        if not on:
            self._rebuild()

    def _clear_measure(self) -> None:
        self.measure_points = []
        self.measured_mm = None

    def measure_at(self, x: float, y: float) -> None:
        """Measure mode: pick a surface point; the second one gives the distance."""
        hit = self._pick(x, y)
        if hit is None:
            return
        if len(self.measure_points) >= 2:
            self.measure_points = []
        self.measure_points.append(hit[1])
        if len(self.measure_points) == 2:
            self.measured_mm = 1000.0 * float(np.linalg.norm(
                self.measure_points[1] - self.measure_points[0]))
            self.measure_label.setText(f"distance {self.measured_mm:.2f} mm")
        else:
            self.measured_mm = None
            self.measure_label.setText("click the second point")
        with one_render(self.plotter):
            for a in self._measure_actors:
                self.plotter.remove_actor(a, render=False)
            self._measure_actors = []
            self._draw_measure()

    def _draw_measure(self) -> None:
        if not self.measure_points or self.mesh is None:
            return
        size = float(np.ptp(self.mesh.vertices, axis=0).max())
        pts = np.array(self.measure_points)
        self._measure_actors.append(self.plotter.add_mesh(
            pv.PolyData(pts), color="#000000", point_size=10,
            render_points_as_spheres=True, pickable=False, reset_camera=False))
        if len(pts) == 2:
            self._measure_actors.append(self.plotter.add_mesh(
                pv.Line(pts[0], pts[1]), color="#000000", line_width=3, pickable=False,
                reset_camera=False))
            self._measure_actors.append(self.plotter.add_point_labels(
                [pts.mean(axis=0) + 0.02 * size], [f"{self.measured_mm:.2f} mm"],
                font_size=12, point_size=1, shape_opacity=0.7, render=False,
                reset_camera=False))

    # ------------------------------------------------------------------ pair edits
    def start_pair(self) -> None:
        """Begin a new pair; it enters the scenario when both jaws are assigned."""
        plug = self.plug()
        if plug is None:
            return
        self.draft = {"name": self._free_name(plug), "a": None, "b": None}
        self.refresh()
        self.pair_list.setCurrentRow(self.pair_list.count() - 1)

    def assign(self, jaw: str) -> None:
        """Assign the selection to jaw ``"a"`` or ``"b"`` of the current (or new) pair."""
        plug = self.plug()
        if plug is None or not self.selection:
            return
        faces = tuple(sorted(int(f) for f in self.selection))
        self.selection = set()
        self._selection_label()
        sp = self.current_pair()
        if sp is None:
            if self.draft is None:
                self.draft = {"name": self._free_name(plug), "a": None, "b": None}
            self.draft[jaw] = faces
            if self.draft["a"] and self.draft["b"]:
                new = SurfacePair(self.draft["name"], jaw_a_faces=self.draft["a"],
                                  jaw_b_faces=self.draft["b"])
                self.draft = None
                self.pair_list.blockSignals(True)
                self._replace_plug(dataclasses.replace(
                    plug, surface_pairs=plug.surface_pairs + (new,)),
                    f"add surface pair {new.name}")
                self.pair_list.blockSignals(False)
                self.pair_list.setCurrentRow(len(plug.surface_pairs))
            else:
                self.refresh()
                self.pair_list.setCurrentRow(self.pair_list.count() - 1)
            self.selection_changed.emit(0)
            return
        new = dataclasses.replace(sp, **{f"jaw_{jaw}": None, f"jaw_{jaw}_faces": faces})
        pairs = tuple(new if p is sp else p for p in plug.surface_pairs)
        self._replace_plug(dataclasses.replace(plug, surface_pairs=pairs),
                           f"{sp.name}: jaw {jaw.upper()} ← {len(faces)} faces")
        self.selection_changed.emit(0)

    @staticmethod
    def _free_name(plug: Plug) -> str:
        names = {sp.name for sp in plug.surface_pairs}
        k = len(plug.surface_pairs) + 1
        while f"SP{k}" in names:
            k += 1
        return f"SP{k}"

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

    def _rename_current(self) -> None:
        item = self.pair_list.currentItem()
        if item is not None and self.current_pair() is not None:
            self.pair_list.editItem(item)

    def _item_renamed(self, item: QListWidgetItem) -> None:
        old = item.data(Qt.ItemDataRole.UserRole)
        plug = self.plug()
        sp = next((p for p in plug.surface_pairs if p.name == old), None) if plug else None
        name = item.text().strip()
        if sp is None or name == old:
            return
        if not name or not self.rename(sp, name):
            self.pair_list.blockSignals(True)
            item.setText(old)
            self.pair_list.blockSignals(False)
            self.error.emit(f"surface pair name {name!r} is empty or already used")

    def rename(self, sp: SurfacePair, name: str) -> bool:
        """Rename a pair of the current plug (one undoable edit); False if taken."""
        plug = self.plug()
        if name in {p.name for p in plug.surface_pairs if p is not sp}:
            return False
        slot = self._colour_slots.pop((plug.name, sp.name), None)
        if slot is not None:
            self._colour_slots[(plug.name, name)] = slot
        pairs = tuple(dataclasses.replace(p, name=name) if p is sp else p
                      for p in plug.surface_pairs)
        self._replace_plug(dataclasses.replace(plug, surface_pairs=pairs),
                           f"rename {sp.name} → {name}")
        return True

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

    def set_plug_mesh(self, path: Path) -> bool:
        """Use ``path`` as the current plug's mesh (or add a plug when there is none).

        Pairs that select faces of the old mesh by index, the plug's name and its CCI
        pose are settled in a question (:class:`MeshChangeDialog`). False: not changed."""
        sc = self.doc.scenario
        unit = self.unit_combo.currentText()
        scale = dataclasses.replace(Plug("x", path), mesh_unit=unit).mesh_scale
        try:
            mesh = load_metric_mesh(path, scale)
        except InputError as exc:
            self.error.emit(exc.one_line())
            return False
        default_cci = scenario_default_cci(float(mesh.bounds[0][2]))  # SPEC section 3
        plug = self.plug()
        if plug is None:
            new = Plug(name=path.stem, mesh=path.resolve(), mesh_unit=unit, cci=default_cci)
            self.doc.apply(dataclasses.replace(sc, plugs=sc.plugs + (new,)),
                           f"add plug {new.name}")
            return True
        index_pairs = [sp for sp in plug.surface_pairs
                       if sp.jaw_a_faces is not None or sp.jaw_b_faces is not None]
        dlg = MeshChangeDialog(plug.name, path.stem, [sp.name for sp in index_pairs], self)
        self.mesh_dialog = dlg  # reachable for tests while it is open
        accepted = dlg.exec() == QDialog.DialogCode.Accepted
        self.mesh_dialog = None
        if not accepted:
            return False
        keep = [sp for sp in plug.surface_pairs if sp not in index_pairs]
        dropped = [sp.name for sp in index_pairs]
        if dlg.keep_valid.isChecked():
            ok = [sp for sp in index_pairs if _faces_fit(sp, mesh)]
            keep = [sp for sp in plug.surface_pairs if sp in keep or sp in ok]
            dropped = [sp.name for sp in index_pairs if sp not in ok]
        new = dataclasses.replace(
            plug, mesh=path.resolve(), mesh_unit=unit, surface_pairs=tuple(keep),
            name=path.stem if dlg.rename.isChecked() else plug.name,
            cci=default_cci if dlg.reset_cci.isChecked() else plug.cci)
        self._replace_plug(new, f"{plug.name}: mesh {path.name}")
        if dropped:
            self.error.emit(f"removed surface pairs {', '.join(dropped)}: their faces are not "
                            f"on the new mesh {path.name}")
        return True

    def close_view(self) -> None:
        self.plotter.close()


def _faces_fit(sp: SurfacePair, mesh: trimesh.Trimesh) -> bool:
    """True when every face index of the pair exists on ``mesh`` and makes a patch."""
    from solver.contact import Patch

    for jaw in ("a", "b"):
        faces = getattr(sp, f"jaw_{jaw}_faces")
        if faces is None:
            continue
        if max(faces) >= len(mesh.faces):
            return False
        try:
            Patch.from_faces(mesh, np.array(faces), field=f"jaw_{jaw}_faces")
        except InputError:
            return False
    return True


def _scrolling(content: QWidget) -> QScrollArea:
    """``content`` in a scroll area that fills the width (scrolls when too narrow)."""
    area = QScrollArea()
    area.setWidget(content)
    area.setWidgetResizable(True)
    area.setFrameShape(QScrollArea.Shape.NoFrame)
    return area


def _clean(v: float) -> float:
    """Round-off noise (|v| < 1e-12 of a unit vector) shown as 0."""
    return 0.0 if abs(v) < 1e-12 else v


def _icon(color_a: str, color_b: str) -> QIcon:
    """A two-coloured square: jaw A left, jaw B right."""
    pm = QPixmap(16, 16)
    pm.fill(QColor(color_a))
    painter = QPainter(pm)
    painter.fillRect(8, 0, 8, 16, QColor(color_b))
    painter.end()
    return QIcon(pm)
