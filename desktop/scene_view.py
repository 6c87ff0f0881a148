"""3-D scene: scene objects, plugs and cables at a chosen waypoint, gripper paths.

The scene is built once per scenario or result (:meth:`SceneView.show`); a waypoint step
only moves the plug actors (their user matrix) and replaces the cable's tube in place,
then renders once — a step costs one render, also with software OpenGL.
"""

from __future__ import annotations

from dataclasses import dataclass, field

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

from desktop.meshes import load_metric_mesh, pose_matrix, to_polydata
from desktop.render import make_plotter, one_render
from solver.errors import InputError
from solver.frames import Pose
from solver.library import default_library
from solver.scenario import Scenario
from solver.study import StudyResult, cable_trajectory, clamp_poses, hanging_plug_pose
from solver.trajectory import poses_at
from solver.units import LENGTH, parse_quantity

GRIPPER_COLORS = {"a": "#d62728", "b": "#1f77b4"}
DEFAULT_CABLE_RADIUS = 0.005  # m, when the library gives no outer diameter
PLAY_INTERVAL_MS = 150  # ≥ 5 waypoints per second while playing; no timer otherwise
TUBE_SIDES = 12


@dataclass
class _CableActors:
    """The actors of one cable that change with the waypoint."""

    plugs: dict[str, object] = field(default_factory=dict)  # gripper → plug actor
    glyphs: dict[str, object] = field(default_factory=dict)  # gripper → EC axes actor
    tube: pv.PolyData | None = None  # the cable's geometry, replaced in place
    tube_actor: object | None = None
    tube_scalars: str | None = None  # the array the tube is coloured by (None: grey line)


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
        self._actors: dict[str, _CableActors] = {}
        self._curv_max = 0.0
        self.messages: list[str] = []

        self.plotter = make_plotter(self)
        self.plotter.add_axes(color="black")
        self.slider = QSlider(Qt.Orientation.Horizontal)
        self.slider.setMinimum(1)
        self.slider.setMaximum(1)
        self.slider.setToolTip("waypoint shown in the scene (←/→ step, Home/End)")
        self.slider.valueChanged.connect(self._on_slider)
        self.play = QPushButton("▶ Play")
        self.play.setCheckable(True)
        self.play.setToolTip("play the trajectory waypoint by waypoint")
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
        self._built: tuple | None = None  # the layout key of the actors built
        # (bounds framed, camera then) of the automatic framing; None once the user moved it
        self._framed: tuple[tuple[float, ...], np.ndarray] | None = None

    # ------------------------------------------------------------------ data
    def show_study(self, scenario: Scenario | None, result: StudyResult | None) -> None:
        """Show a scenario and (if not stale) its result: one rebuild, one render."""
        self.scenario = scenario
        self.result = result
        self._paths.clear()
        self._traj.clear()
        self.messages = []
        solved = {cab.name for cab in result.cables if cab.poses_ec is not None} \
            if result is not None else set()
        if scenario is not None:
            for cable in scenario.cables:
                if cable.name in solved:
                    continue  # the result's own poses are shown
                try:
                    traj, poses = cable_trajectory(scenario, cable)
                except (InputError, ValueError) as exc:
                    self.messages.append(f"{cable.name}: {exc}")
                    continue
                if poses is not None:
                    self._paths[cable.name] = poses
                    self._traj[cable.name] = traj
        if result is not None:
            for cab in result.cables:
                if cab.poses_ec is not None:
                    self._paths[cab.name] = cab.poses_ec
                    self._traj[cab.name] = cab.trajectory
        self._update_range()
        self.redraw()

    def set_scenario(self, scenario: Scenario | None) -> None:
        """Show a scenario without results."""
        self.show_study(scenario, None)

    def set_result(self, result: StudyResult | None) -> None:
        """Show the cables' centre lines of a solved study (of the current scenario)."""
        self.show_study(self.scenario if result is None else result.scenario, result)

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
        self.show_waypoint()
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

    def _layout_key(self) -> tuple | None:
        """What the scene's fixed actors show: scene objects, each cable's plugs, the
        gripper paths (positions, phase times). Equal keys: only the cables change."""
        sc = self.scenario
        if sc is None:
            return None
        paths = []
        for name, poses in self._paths.items():
            traj = self._traj.get(name)
            times = tuple(np.asarray(getattr(traj, "phase_times", ()), float).ravel())
            paths.append((name, times, tuple(
                (g, np.asarray([q.position for q in poses[g]], float).tobytes())
                for g in sorted(poses))))
        return (sc.scene, tuple((c.name, c.plug_a, c.plug_b, c.free_end_b) for c in sc.cables),
                tuple((pl.name, pl.mesh, pl.mesh_scale) for pl in sc.plugs), tuple(paths))

    def redraw(self) -> None:
        """Show the scene at the slider's waypoint (one render): when only the cables'
        shapes changed (a re-run, an edit of a cable parameter), the fixed actors are
        kept and the tubes replaced; otherwise the whole scene is rebuilt."""
        key = self._layout_key()
        if key is not None and key == self._built and self._actors and not self._first:
            self._refresh_cables()
            return
        self._built = key
        p = self.plotter
        with one_render(p):
            camera = None if self._first else p.camera_position
            p.clear_actors()
            for title in list(p.scalar_bars.keys()):
                p.remove_scalar_bar(title, render=False)
            self._actors = {}
            sc = self.scenario
            if sc is None:
                self.label.setText("WP 1 / 1")
                return
            for obj in sc.scene:
                mesh = self._mesh(obj.mesh, parse_quantity(f"1 {obj.mesh_unit}", LENGTH))
                if mesh is not None:
                    p.add_mesh(mesh, color=obj.color or "#b8b8b8", opacity=0.6,
                               smooth_shading=False, reset_camera=False)
            self._curv_max = self._curvature_max()
            for cable in sc.cables:
                if cable.name in self._paths:
                    self._draw_paths(cable.name, self._paths[cable.name])
                    self._actors[cable.name] = self._cable_actors(cable)
            self.show_waypoint()
            mapper = self._any_tube_mapper()
            if self.result is not None and self._curv_max > 0 and mapper is not None:
                self._add_scalar_bar(mapper)
            used = {g for cable in sc.cables for g in cable.grippers}
            for row, g in enumerate(g for g in ("a", "b") if g in used):
                p.add_text("\n" * row + f"gripper {g}", position="upper_left", font_size=9,
                           color=GRIPPER_COLORS[g], name=f"legend gripper {g}")
            if camera is None:
                self._frame(isometric=True)
                self._first = False
            else:
                p.camera_position = camera
                self._reframe_if_untouched()
            self.info.setText("; ".join(self.messages[-2:]))

    def _refresh_cables(self) -> None:
        """New cable shapes and curvature scale on the kept actors (one render)."""
        p = self.plotter
        with one_render(p):
            self._curv_max = self._curvature_max()
            for actors in self._actors.values():
                if actors.tube_actor is not None and actors.tube_scalars is not None:
                    actors.tube_actor.mapper.scalar_range = (0.0, max(self._curv_max, 1e-9))
            self.show_waypoint()
            mapper = self._any_tube_mapper()
            want = self.result is not None and self._curv_max > 0 and mapper is not None
            for title in list(p.scalar_bars.keys()):
                p.remove_scalar_bar(title, render=False)
            if want:
                self._add_scalar_bar(mapper)
            self._reframe_if_untouched()
            self.info.setText("; ".join(self.messages[-2:]))

    def _add_scalar_bar(self, mapper) -> None:
        # Horizontal along the bottom right: a vertical bar's title and labels ran past
        # the view's right edge at every width below ~1 600 px.
        self.plotter.add_scalar_bar(title="curvature [1/m]", n_labels=4, vertical=False,
                                    position_x=0.5, position_y=0.02, width=0.45,
                                    height=0.12, color="black", mapper=mapper,
                                    title_font_size=11, label_font_size=10, fmt="%.3g")

    def _any_tube_mapper(self):
        for a in self._actors.values():
            if a.tube_actor is not None and a.tube_scalars is not None:
                return a.tube_actor.mapper
        return None

    def _cable_actors(self, cable) -> _CableActors:
        """Plug, EC-axes and cable actors of one cable (placed by :meth:`show_waypoint`)."""
        sc = self.scenario
        out = _CableActors()
        for g, plug_name in (("a", cable.plug_a), ("b", cable.plug_b)):
            plug = sc.plug(plug_name) if plug_name else None
            if plug is not None:
                mesh = self._mesh(plug.mesh, plug.mesh_scale)
                if mesh is not None:
                    out.plugs[g] = self.plotter.add_mesh(mesh, color="#e0c060",
                                                         smooth_shading=False,
                                                         reset_camera=False)
            if g in cable.grippers:
                out.glyphs[g] = self.plotter.add_mesh(_axes_glyph(0.02),
                                                      color=GRIPPER_COLORS[g],
                                                      line_width=3, reset_camera=False)
        out.tube = pv.PolyData()
        return out

    def show_waypoint(self) -> None:
        """Place every cable at the slider's waypoint (one render)."""
        k = self.slider.value()
        self.label.setText(f"WP {k} / {self.slider.maximum()}")
        if self.scenario is None:
            return
        with one_render(self.plotter):
            for cable in self.scenario.cables:
                actors = self._actors.get(cable.name)
                poses = self._paths.get(cable.name)
                if actors is None or poses is None:
                    continue
                i = min(k, len(poses["a"])) - 1
                for g in cable.grippers:  # ("a",) when end B hangs free
                    m = pose_matrix(poses[g][i])
                    if g in actors.plugs:
                        actors.plugs[g].user_matrix = m
                    actors.glyphs[g].user_matrix = m
                if "b" in actors.plugs and "b" not in cable.grippers:
                    self._place_hanging_plug(cable, actors.plugs["b"], i)
                self._place_cable(cable, actors, poses, i)

    def _cable_result(self, cable):
        """The study's :class:`solver.study.CableResult` of ``cable``, None without one."""
        if self.result is None:
            return None
        try:
            return self.result.cable(cable.name)
        except KeyError:
            return None

    def _place_hanging_plug(self, cable, actor, i: int) -> None:
        """Plug B dangling on a free end B, where the rod's end is at waypoint i (hidden
        without a converged rod solution there: its pose comes from the rod alone)."""
        cab = self._cable_result(cable)
        sol = cab.rod[i] if cab is not None and cab.rod and i < len(cab.rod) else None
        pose = hanging_plug_pose(self.scenario, cable, sol)
        actor.SetVisibility(pose is not None)
        if pose is not None:
            actor.user_matrix = pose_matrix(pose)

    def _place_cable(self, cable, actors: _CableActors, poses, i: int) -> None:
        tube = self._tube(cable, poses, i)
        if tube is None:
            if actors.tube_actor is not None:  # nothing to show at this waypoint
                self.plotter.remove_actor(actors.tube_actor, render=False)
                actors.tube_actor = actors.tube_scalars = None
            return
        scalars = "curvature [1/m]" if "curvature [1/m]" in tube.point_data else None
        if actors.tube_actor is None or actors.tube_scalars != scalars:
            if actors.tube_actor is not None:
                self.plotter.remove_actor(actors.tube_actor, render=False)
            actors.tube.copy_from(tube)
            kw = ({"scalars": scalars, "cmap": "viridis", "clim": (0.0, max(self._curv_max,
                                                                             1e-9)),
                   "show_scalar_bar": False} if scalars else
                  {"color": "#888888", "line_width": 2, "opacity": 0.6})
            actors.tube_actor = self.plotter.add_mesh(actors.tube, reset_camera=False, **kw)
            actors.tube_scalars = scalars
        else:
            actors.tube.copy_from(tube)

    def _tube(self, cable, poses, i: int) -> pv.PolyData | None:
        """The cable at waypoint i: the rod's centre line as a tube coloured by curvature,
        or (no result) a grey straight line between the clamp points."""
        cab = self._cable_result(cable)
        if cab is not None and cab.rod and i < len(cab.rod) and cab.rod[i].converged:
            sol = cab.rod[i]
            line = pv.lines_from_points(np.asarray(sol.centerline, float))
            line.point_data["curvature [1/m]"] = np.asarray(sol.curvature, float)
            return line.tube(radius=self._radius(cable), n_sides=TUBE_SIDES)
        try:
            ca, cb = clamp_poses(self.scenario, cable, {"a": [poses["a"][i]],
                                                        "b": [poses["b"][i]]})
        except (InputError, KeyError):  # also a free end B: no straight stand-in
            return None
        return pv.Line(ca[0][0], cb[0][0])

    @staticmethod
    def _radius(cable) -> float:
        if cable.type and cable.type in default_library():
            od = default_library().get(cable.type).outer_diameter
            if od:
                return od / 2
        return DEFAULT_CABLE_RADIUS

    def reset_camera(self) -> None:
        with one_render(self.plotter):
            self._frame(isometric=True)

    def content_bounds(self) -> tuple[float, ...]:
        """(xmin, xmax, ymin, ymax, zmin, zmax) in m of what the scene shows at any
        waypoint: the actors in place now and every converged rod centre line of the
        result (a hanging cable and its plug can swing below the grippers' paths)."""
        b = np.asarray(self.plotter.bounds, float).reshape(3, 2)
        lines = [np.asarray(s.centerline, float) for c in (self.result.cables if self.result
                                                           else ()) if c.rod
                 for s in c.rod if s.converged]
        if lines:
            pts = np.vstack(lines)
            b[:, 0] = np.minimum(b[:, 0], pts.min(axis=0))
            b[:, 1] = np.maximum(b[:, 1], pts.max(axis=0))
        return tuple(b.ravel())

    def _frame(self, isometric: bool) -> None:
        """Point the camera at :meth:`content_bounds` (no render) and remember it as the
        automatic framing, which a new result may widen until the user moves the view."""
        bounds = self.content_bounds()
        if isometric:
            self.plotter.view_isometric(render=False, bounds=bounds)
        self.plotter.reset_camera(render=False, bounds=bounds)
        self._framed = (bounds, self._camera_now())

    def _camera_now(self) -> np.ndarray:
        """Position, focal point, view-up, view angle and parallel scale: all a user's
        rotate, pan, dolly or zoom can change."""
        cam = self.plotter.camera
        return np.append(np.ravel(self.plotter.camera_position.to_list()),
                         (cam.view_angle, cam.parallel_scale)).astype(float)

    def _reframe_if_untouched(self) -> None:
        """Widen the automatic framing when a result shows more than it frames (a cable
        hanging below the view) and the user has not moved the camera since."""
        if self._framed is None:
            return
        framed, camera = self._framed
        if not np.allclose(self._camera_now(), camera, rtol=0.0, atol=1e-9):
            self._framed = None  # the user's view from now on
            return
        now = np.asarray(self.content_bounds()).reshape(3, 2)
        old = np.asarray(framed).reshape(3, 2)
        tol = 1e-6 * max(float(np.ptp(old)), 1e-9)
        if (now[:, 0] < old[:, 0] - tol).any() or (now[:, 1] > old[:, 1] + tol).any():
            self._frame(isometric=False)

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
            if g not in poses:  # a free end B has no gripper path
                continue
            pts = np.array([q.position for q in poses[g]])
            if traj is not None and cable is not None and cable.end_a is not None:
                end = (cable.end_a if g == "a" else cable.end_b).motion()
                taus = np.linspace(0.0, traj.duration, 120)
                line = np.array([q.position for q in poses_at(end, traj.phase_times, taus)])
            else:
                line = pts
            if len(line) >= 2:
                self.plotter.add_mesh(pv.lines_from_points(line), color=GRIPPER_COLORS[g],
                                      line_width=2, opacity=0.8, reset_camera=False)
            self.plotter.add_mesh(pv.PolyData(pts), color=GRIPPER_COLORS[g], point_size=7,
                                  render_points_as_spheres=True, reset_camera=False)

    # ------------------------------------------------------------------ output
    def screenshot(self) -> np.ndarray:
        """The rendered view as an RGB array (VTK render window)."""
        self.plotter.render()
        return self.plotter.screenshot(return_img=True)

    def close_view(self) -> None:
        self.timer.stop()
        self.plotter.close()


def _axes_glyph(size: float) -> pv.PolyData:
    """Three short lines along x, y, z of a frame at the origin (placed by user matrix)."""
    out = pv.Line((0, 0, 0), (size, 0, 0))
    for end in ((0, size, 0), (0, 0, size)):
        out = out.merge(pv.Line((0, 0, 0), end))
    return out
