"""3-D scene: scene objects, plugs and cables at a chosen waypoint, gripper paths."""

from __future__ import annotations

import numpy as np
import pyvista as pv
from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtWidgets import (
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSlider,
    QVBoxLayout,
    QWidget,
)
from pyvistaqt import QtInteractor

from desktop.meshes import load_metric_mesh, pose_matrix, to_polydata
from solver.errors import InputError
from solver.frames import Pose
from solver.library import default_library
from solver.scenario import Scenario
from solver.study import StudyResult, cable_trajectory, clamp_poses
from solver.trajectory import poses_at
from solver.units import LENGTH, parse_quantity

GRIPPER_COLORS = {"a": "#d62728", "b": "#1f77b4"}
DEFAULT_CABLE_RADIUS = 0.005  # m, when the library gives no outer diameter
PLAY_INTERVAL_MS = 400


class SceneView(QWidget):
    """Scene at one waypoint with a waypoint slider and a play button.

    ``waypoint_changed(int)`` (1-based) when the slider moves.
    """

    waypoint_changed = Signal(int)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.scenario: Scenario | None = None
        self.result: StudyResult | None = None
        self._mesh_cache: dict[tuple[str, float], pv.PolyData] = {}
        self._paths: dict[str, dict[str, list[Pose]]] = {}
        self._traj: dict[str, object] = {}
        self.messages: list[str] = []

        self.plotter = QtInteractor(self)
        self.plotter.set_background("white")
        self.slider = QSlider(Qt.Orientation.Horizontal)
        self.slider.setMinimum(1)
        self.slider.setMaximum(1)
        self.slider.valueChanged.connect(self._on_slider)
        self.play = QPushButton("▶ Play")
        self.play.setCheckable(True)
        self.play.toggled.connect(self._on_play)
        self.label = QLabel("WP 1 / 1")
        self.info = QLabel("")
        self.info.setStyleSheet("color: #555;")
        self.timer = QTimer(self)
        self.timer.setInterval(PLAY_INTERVAL_MS)
        self.timer.timeout.connect(self._tick)

        bar = QHBoxLayout()
        bar.addWidget(self.play)
        bar.addWidget(QLabel("Waypoint"))
        bar.addWidget(self.slider, 1)
        bar.addWidget(self.label)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.plotter.interactor, 1)
        lay.addLayout(bar)
        lay.addWidget(self.info)
        self._first = True

    # ------------------------------------------------------------------ data
    def set_scenario(self, scenario: Scenario | None) -> None:
        """Show a scenario (trajectories computed from it; results cleared when stale)."""
        self.scenario = scenario
        self._paths.clear()
        self._traj.clear()
        self.messages = []
        if scenario is not None:
            for cable in scenario.cables:
                try:
                    traj, poses = cable_trajectory(scenario, cable)
                except (InputError, ValueError) as exc:
                    self.messages.append(f"{cable.name}: {exc}")
                    continue
                if poses is not None:
                    self._paths[cable.name] = poses
                    self._traj[cable.name] = traj
        self._update_range()
        self.redraw()

    def set_result(self, result: StudyResult | None) -> None:
        """Show the cables' centre lines of a solved study."""
        self.result = result
        if result is not None:
            for cab in result.cables:
                if cab.poses_ec is not None:
                    self._paths[cab.name] = cab.poses_ec
                    self._traj[cab.name] = cab.trajectory
        self._update_range()
        self.redraw()

    def n_waypoints(self) -> int:
        counts = [len(p["a"]) for p in self._paths.values()]
        return max(counts) if counts else 1

    def waypoint(self) -> int:
        return self.slider.value()

    def set_waypoint(self, k: int) -> None:
        """Move the scene to waypoint ``k`` (1-based; clipped)."""
        self.slider.setValue(max(1, min(int(k), self.slider.maximum())))

    def _update_range(self) -> None:
        n = self.n_waypoints()
        self.slider.blockSignals(True)
        self.slider.setMaximum(n)
        self.slider.setValue(min(self.slider.value(), n))
        self.slider.blockSignals(False)

    # ------------------------------------------------------------------ playing
    def _on_slider(self, k: int) -> None:
        self.redraw()
        self.waypoint_changed.emit(k)

    def _on_play(self, on: bool) -> None:
        self.play.setText("⏸ Pause" if on else "▶ Play")
        if on:
            if self.slider.value() >= self.slider.maximum():
                self.slider.setValue(1)
            self.timer.start()
        else:
            self.timer.stop()

    def _tick(self) -> None:
        if self.slider.value() >= self.slider.maximum():
            self.play.setChecked(False)
            return
        self.slider.setValue(self.slider.value() + 1)

    # ------------------------------------------------------------------ drawing
    def _mesh(self, path, unit_scale: float) -> pv.PolyData | None:
        key = (str(path), float(unit_scale))
        if key not in self._mesh_cache:
            try:
                self._mesh_cache[key] = to_polydata(load_metric_mesh(path, unit_scale))
            except InputError as exc:
                self.messages.append(exc.one_line())
                return None
        return self._mesh_cache[key]

    def redraw(self) -> None:
        """Rebuild the scene at the slider's waypoint."""
        p = self.plotter
        camera = None if self._first else p.camera_position
        p.clear()
        sc = self.scenario
        k = self.slider.value()
        self.label.setText(f"WP {k} / {self.slider.maximum()}")
        if sc is None:
            p.render()
            return
        for obj in sc.scene:
            mesh = self._mesh(obj.mesh, parse_quantity(f"1 {obj.mesh_unit}", LENGTH))
            if mesh is not None:
                p.add_mesh(mesh, color=obj.color or "#b8b8b8", opacity=0.6, name=None,
                           smooth_shading=False)
        curv_max = self._curvature_max()
        for cable in sc.cables:
            poses = self._paths.get(cable.name)
            if poses is None:
                continue
            i = min(k, len(poses["a"])) - 1
            self._draw_paths(cable.name, poses)
            for g, plug_name in (("a", cable.plug_a), ("b", cable.plug_b)):
                pose = poses[g][i]
                plug = sc.plug(plug_name) if plug_name else None
                if plug is not None:
                    mesh = self._mesh(plug.mesh, plug.mesh_scale)
                    if mesh is not None:
                        placed = mesh.transform(pose_matrix(pose), inplace=False)
                        p.add_mesh(placed, color="#e0c060", smooth_shading=False)
                p.add_mesh(_axes_glyph(pose, 0.02), color=GRIPPER_COLORS[g],
                           line_width=3)
            self._draw_cable(cable, poses, i, curv_max)
        if self.result is not None and curv_max > 0:
            p.add_scalar_bar(title="curvature [1/m]", n_labels=4, vertical=True,
                             position_x=0.88, position_y=0.1, width=0.06, height=0.6,
                             color="black")
        p.add_text("gripper a", position="upper_left", font_size=9,
                   color=GRIPPER_COLORS["a"])
        p.add_text("\ngripper b", position="upper_left", font_size=9,
                   color=GRIPPER_COLORS["b"])
        p.add_axes(color="black")
        if camera is None:
            p.view_isometric()
            p.reset_camera()
            self._first = False
        else:
            p.camera_position = camera
        self.info.setText("; ".join(self.messages[-2:]))
        p.render()

    def reset_camera(self) -> None:
        self.plotter.view_isometric()
        self.plotter.reset_camera()
        self.plotter.render()

    def _curvature_max(self) -> float:
        if self.result is None:
            return 0.0
        vals = [float(np.nanmax(s.curvature)) for c in self.result.cables if c.rod
                for s in c.rod if s.converged and np.isfinite(s.curvature).any()]
        return max(vals) if vals else 0.0

    def _draw_paths(self, name: str, poses: dict[str, list[Pose]]) -> None:
        traj = self._traj.get(name)
        cable = next((c for c in self.scenario.cables if c.name == name), None)
        for g in ("a", "b"):
            pts = np.array([q.position for q in poses[g]])
            if traj is not None and cable is not None and cable.end_a is not None:
                end = (cable.end_a if g == "a" else cable.end_b).motion()
                taus = np.linspace(0.0, traj.duration, 120)
                line = np.array([q.position for q in poses_at(end, traj.phase_times, taus)])
            else:
                line = pts
            if len(line) >= 2:
                self.plotter.add_mesh(pv.lines_from_points(line), color=GRIPPER_COLORS[g],
                                      line_width=2, opacity=0.8)
            self.plotter.add_mesh(pv.PolyData(pts), color=GRIPPER_COLORS[g], point_size=7,
                                  render_points_as_spheres=True)

    def _draw_cable(self, cable, poses: dict[str, list[Pose]], i: int,
                    curv_max: float) -> None:
        radius = DEFAULT_CABLE_RADIUS
        if cable.type and cable.type in default_library():
            od = default_library().get(cable.type).outer_diameter
            if od:
                radius = od / 2
        cab = None
        if self.result is not None:
            try:
                cab = self.result.cable(cable.name)
            except KeyError:
                cab = None
        if cab is not None and cab.rod and i < len(cab.rod) and cab.rod[i].converged:
            sol = cab.rod[i]
            line = pv.lines_from_points(np.asarray(sol.centerline, float))
            line.point_data["curvature [1/m]"] = np.asarray(sol.curvature, float)
            tube = line.tube(radius=radius, n_sides=16)
            self.plotter.add_mesh(tube, scalars="curvature [1/m]", cmap="viridis",
                                  clim=(0.0, max(curv_max, 1e-9)), show_scalar_bar=False)
            return
        try:
            ca, cb = clamp_poses(self.scenario, cable, {"a": [poses["a"][i]],
                                                        "b": [poses["b"][i]]})
        except (InputError, KeyError):
            return
        line = pv.Line(ca[0][0], cb[0][0])
        self.plotter.add_mesh(line, color="#888888", line_width=2, opacity=0.6)

    # ------------------------------------------------------------------ output
    def screenshot(self) -> np.ndarray:
        """The rendered view as an RGB array (VTK render window)."""
        self.plotter.render()
        return self.plotter.screenshot(return_img=True)

    def close_view(self) -> None:
        self.timer.stop()
        self.plotter.close()


def _axes_glyph(pose: Pose, size: float) -> pv.PolyData:
    """Three short lines along the frame's axes (the EC frame of a plug)."""
    o = pose.position
    pts = [o + size * pose.rotation[:, j] for j in range(3)]
    lines = [pv.Line(o, q) for q in pts]
    out = lines[0]
    for ln in lines[1:]:
        out = out.merge(ln)
    return out
