"""Results: required-force curves, the waypoint table and the grasp wrench space view."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.backends.backend_qtagg import FigureCanvasQTAgg
from matplotlib.figure import Figure
from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QBrush, QColor, QFont
from PySide6.QtWidgets import (
    QComboBox,
    QFrame,
    QHBoxLayout,
    QLabel,
    QTableWidget,
    QTableWidgetItem,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from desktop.formatting import column_scale, eng
from desktop.summary_strip import SummaryStrip, governing
from solver.governing import pair_summaries
from solver.plots import plot_gripper
from solver.study import CableResult, StudyResult

GWS_METHODS = ("hull", "exact")
CURRENT_ROW = "#dbe9ff"
INVALID_TEXT = "#b00000"
SF_COLOR = "#d62728"
#: left, right, bottom, top margin and the gap between panels of the curves, pixels:
#: room for the y label and its ticks, the waypoint labels + x label, the title
CURVE_MARGINS_PX = (68, 10, 40, 26, 68)
NARROW_PANEL_PX = 300  # narrower panels get the short titles and labels
NARROW_BOTTOM_PX = 24  # their bottom margin: waypoint labels only, no x label
WAYPOINT_LABEL_PX = 20  # width one waypoint label needs at 8 pt
MAX_LABEL_GID = "governing-max"  # the label of the circled governing maximum
MAX_LABEL_GAP_PT = 9.0  # its offset from the circle, beside it, pt
MAX_LABEL_ABOVE_PT = 13.0  # ... and above or below it where neither side fits, pt


class ResultsView(QWidget):
    """Curves per cable and gripper (solver.plots.plot_gripper), waypoint table, GWS.

    ``waypoint_clicked(int)`` (1-based) when a waypoint on a curve is clicked.
    """

    waypoint_clicked = Signal(int)
    safety_factor_edited = Signal(float)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.result: StudyResult | None = None
        self.current_wp = 1
        self.cable_combo = QComboBox()
        self.cable_combo.currentIndexChanged.connect(lambda _i: self.refresh())
        self.stale = QLabel("")
        self.stale.setStyleSheet("color: #b06000;")
        top = QHBoxLayout()
        top.addWidget(QLabel("Cable"))
        top.addWidget(self.cable_combo, 1)
        top.addWidget(self.stale)

        self.summary = SummaryStrip()
        self.summary.safety_factor_edited.connect(self._sf_edited)
        self.summaries = []  # solver.governing.PairSummary of the result
        self.envelope = []  # solver.sweep.envelope.EnvelopeRow of a sweep, if shown
        # fixed margins in pixels (CURVE_MARGINS_PX), not the constrained layout: that
        # measures every text of the figure before each draw (about half a draw's cost)
        self.figure = Figure(figsize=(8, 3.2))
        self.canvas = FigureCanvasQTAgg(self.figure)
        self.canvas.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.canvas.setToolTip("required grasp force per jaw over the waypoints; N+1* = the "
                               "plug mounted plus the mating wrench, dashed: mating only; "
                               "dash-dot: the governing maximum times the safety factor. "
                               "Click a waypoint to show it; ←/→ step through them")
        self.canvas.mpl_connect("key_press_event", self._on_key)
        self.canvas.mpl_connect("button_press_event", self._on_click)
        self.canvas.mpl_connect("draw_event", self._after_draw)
        self.canvas.mpl_connect("resize_event", lambda _e: self._fit_margins())
        self._markers: list[QFrame] = []  # current-waypoint markers over the curves
        self._curve_layout: tuple | None = None  # (cable, grippers, waypoints) of the axes
        self._curve_names: list[tuple] = []  # (cable, gripper, waypoint labels) per panel
        self.table = QTableWidget(0, 0)
        self.table.setTabKeyNavigation(False)  # Tab leaves the table
        self.table.setEditTriggers(QTableWidget.EditTrigger.NoEditTriggers)
        self._current_row: int | None = None
        self.gws_pair = QComboBox()
        self.gws_pair.currentIndexChanged.connect(lambda _i: self.draw_gws())
        self.gws_method = QComboBox()
        self.gws_method.addItems(GWS_METHODS)
        self.gws_method.currentIndexChanged.connect(lambda _i: self.draw_gws())
        self.gws_figure = Figure(figsize=(8, 3.4), layout="constrained")
        self.gws_canvas = FigureCanvasQTAgg(self.gws_figure)
        gws = QWidget()
        gl = QVBoxLayout(gws)
        gl.setContentsMargins(0, 0, 0, 0)
        row = QHBoxLayout()
        row.addWidget(QLabel("Surface pair"))
        row.addWidget(self.gws_pair, 1)
        row.addWidget(QLabel("points"))
        row.addWidget(self.gws_method)
        gl.addLayout(row)
        gl.addWidget(self.gws_canvas, 1)
        self.tabs = QTabWidget()
        self.tabs.addTab(self.canvas, "Required grasp force")
        self.tabs.addTab(self.table, "Waypoint table")
        self.tabs.addTab(gws, "Grasp wrench space")
        self.tabs.currentChanged.connect(lambda _i: self._draw_current_tab())
        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addLayout(top)
        lay.addWidget(self.summary)
        lay.addWidget(self.tabs, 1)
        self._gws_dirty = True
        self.refresh()

    # ------------------------------------------------------------------ data
    def set_result(self, result: StudyResult | None) -> None:
        self.result = result
        self.summaries = pair_summaries(result) if result is not None else []
        self.stale.setText("")
        self.cable_combo.blockSignals(True)
        self.cable_combo.clear()
        if result is not None:
            self.cable_combo.addItems([c.name for c in result.cables])
        self.cable_combo.blockSignals(False)
        self.gws_pair.blockSignals(True)
        self.gws_pair.clear()
        if result is not None:
            for plug, pair in result.pair_models:
                self.gws_pair.addItem(f"{plug} / {pair}", (plug, pair))
        self.gws_pair.blockSignals(False)
        self.refresh()

    def mark_stale(self, stale: bool) -> None:
        self.stale.setText("results out of date - run again" if stale else "")

    def cable_result(self) -> CableResult | None:
        if self.result is None or self.cable_combo.currentIndex() < 0:
            return None
        return self.result.cables[self.cable_combo.currentIndex()]

    def set_waypoint(self, k: int) -> None:
        """Mark waypoint ``k`` (1-based) on the curves and in the GWS view."""
        self.current_wp = int(k)
        self._gws_dirty = True
        self._place_markers()  # a widget moves; the curves are not redrawn
        self._mark_current_row()
        if self.tabs.currentIndex() == 2:
            self.draw_gws()

    def set_safety_factor(self, sf: float) -> None:
        """The scenario's safety factor (shown in the strip and on the curves)."""
        if sf != self.summary.sf.value():
            self.summary.set_safety_factor(sf)
            self.draw_curves()

    def _sf_edited(self, sf: float) -> None:
        self.draw_curves()
        self.safety_factor_edited.emit(sf)

    def refresh(self) -> None:
        self._gws_dirty = True
        cab = self.cable_result()
        self.summary.show_cable(self.summaries, cab.name if cab else "")
        self.draw_curves()
        self.fill_table()
        self._draw_current_tab()

    def _draw_current_tab(self) -> None:
        if self.tabs.currentIndex() == 2 and self._gws_dirty:
            self.draw_gws()

    # ------------------------------------------------------------------ curves
    def draw_curves(self) -> None:
        """The required-force curves of the selected cable. When the panels stay the same
        (same cable, grippers and waypoints: a re-run, a safety-factor edit) their axes
        are kept and only the curves replaced — a fresh figure costs more than the
        curves (tick layout)."""
        fig = self.figure
        cab = self.cable_result()
        grs = [g for g in cab.grippers.values() if g.pairs] if cab is not None else []
        layout = (cab.name, tuple(g.gripper for g in grs), cab.n_waypoints) if grs else None
        if layout is not None and layout == self._curve_layout \
                and len(fig.axes) == len(grs):
            axes = list(fig.axes)
            for ax in axes:
                _clear_curves(ax)
        else:
            fig.clear()
            self._curve_layout = layout
            self._curve_names = []
            if cab is None or not grs:
                ax = fig.add_subplot(1, 1, 1)
                text = ("no results yet - Study ▸ Run" if cab is None
                        else f"{cab.name}: no surface pairs at either end")
                ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes,
                        color="#777")
                ax.set_axis_off()
                self.canvas.draw_idle()
                return
            axes = [fig.add_subplot(1, len(grs), i + 1) for i in range(len(grs))]
        for ax, gr in zip(axes, grs, strict=True):
            plot_gripper(ax, cab, gr)
            ax.set_xlabel(f"waypoint ({cab.labels()[-1]}: mounted + mating)", fontsize=8)
            self._draw_envelope(ax, cab, gr.gripper)
            self._mark_governing(ax, cab, gr.gripper)
        self._curve_names = [(cab.name, gr.gripper, cab.labels()) for gr in grs]
        self._fit_margins()
        self.canvas.draw_idle()

    def _fit_margins(self) -> None:
        """Margins and the gap between the panels of the curves, fixed in pixels."""
        fig = self.figure
        w, h = fig.get_size_inches() * fig.dpi
        n = len(fig.axes)
        left, right, bottom, top, gap = CURVE_MARGINS_PX
        if n == 0 or w < 3 * (left + right) or h < 2 * (bottom + top):
            return
        panel = (w - left - right - (n - 1) * gap) / n
        if panel < NARROW_PANEL_PX:
            bottom = NARROW_BOTTOM_PX
        fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=bottom / h,
                            top=1 - top / h, wspace=gap / panel if n > 1 else 0.2)
        if len(self._curve_names) == n:
            self._fit_labels(panel)

    def _fit_labels(self, panel_px: float) -> None:
        """Titles, y label and waypoint labels that fit a panel ``panel_px`` wide: in a
        narrow window the short forms and every k-th waypoint label (N+1* always)."""
        narrow = panel_px < NARROW_PANEL_PX
        for i, (ax, (cable, gripper, labels)) in enumerate(
                zip(self.figure.axes, self._curve_names, strict=True)):
            ax.set_title(f"gripper {gripper}" if narrow else f"{cable} — gripper {gripper}",
                         fontsize=10 if narrow else 12)
            ax.set_ylabel("force per jaw [N]" if narrow
                          else "required grasp force per jaw [N]", fontsize=9)
            step = max(1, math.ceil(len(labels) * WAYPOINT_LABEL_PX / panel_px))
            last = len(labels) - 1  # N+1*, always labelled; no label crowding it
            ax.set_xticklabels([lab if k == last or (k % step == 0 and last - k >= step)
                                else "" for k, lab in enumerate(labels)], fontsize=8)
            ax.xaxis.label.set_visible(not narrow)  # N+1* is explained in the tooltip
            ax.tick_params(axis="y", labelsize=8 if narrow else 10)
            for text in ax.texts:  # the maximum and safety-factor marks
                text.set_fontsize(7 if narrow else 8)
                if text.get_gid() == MAX_LABEL_GID:
                    text.set_text(max_label_text(governing(self.summaries, cable, gripper),
                                                 narrow))
            _keep_max_label_inside(ax, self.canvas.get_renderer())
            legend = ax.get_legend()
            if legend is not None and narrow:
                if i > 0:  # the same pairs and colours as the first panel
                    legend.remove()
                else:
                    ax.legend(fontsize=7, ncol=2, handlelength=1.2, columnspacing=0.8,
                              borderpad=0.3, labelspacing=0.2, framealpha=0.7)

    def _after_draw(self, _event) -> None:
        """After a full draw the axes may have moved: place the markers again."""
        self._place_markers()

    def _place_markers(self) -> None:
        """The current-waypoint marker of each curve: a thin Qt line over the canvas, so
        a waypoint step moves a widget instead of redrawing the figure."""
        axes = [a for a in self.figure.axes if a.get_visible() and a.lines]
        cab = self.cable_result()
        while len(self._markers) < len(axes):
            m = QFrame(self.canvas)
            m.setStyleSheet("background: rgba(40, 40, 40, 150);")
            m.setAttribute(Qt.WidgetAttribute.WA_TransparentForMouseEvents)
            self._markers.append(m)
        ratio = self.canvas.device_pixel_ratio or 1.0
        height = self.canvas.height()
        for i, m in enumerate(self._markers):
            if cab is None or i >= len(axes) or not 1 <= self.current_wp <= cab.n_waypoints + 1:
                m.hide()
                continue
            ax = axes[i]
            x = ax.transData.transform((self.current_wp, 0.0))[0] / ratio
            y0, y1 = ax.bbox.y0 / ratio, ax.bbox.y1 / ratio
            m.setGeometry(round(x), round(height - y1), 2, max(round(y1 - y0), 1))
            m.show()

    def marker_x(self) -> list[int]:
        """Widget x of each visible marker (for tests)."""
        return [m.x() for m in self._markers if m.isVisible()]

    def set_sweep(self, folder) -> None:
        """Show a sweep's envelope (``folder/envelope.csv``) around the curves."""
        from pathlib import Path

        from solver.sweep.envelope import read_envelope

        self.envelope = read_envelope(Path(folder) / "envelope.csv")
        self.draw_curves()

    def _draw_envelope(self, ax, cab: CableResult, gripper: str) -> None:
        rows = [r for r in self.envelope if r.cable == cab.name and r.gripper == gripper]
        if not rows:
            return
        from solver.sweep.plots import draw_bands

        draw_bands(ax, rows, colors={ln.get_label(): ln.get_color() for ln in ax.get_lines()})

    def _mark_governing(self, ax, cab: CableResult, gripper: str) -> None:
        """Circle the governing maximum; draw the force with the safety factor."""
        s = governing(self.summaries, cab.name, gripper)
        if s is None or not np.isfinite(s.max_force):
            return
        x = cab.labels().index(s.at) + 1
        color = SF_COLOR if s.valid else INVALID_TEXT
        ax.plot([x], [s.max_force], marker="o", ms=13, mfc="none", mec=color, mew=1.6,
                ls="none")
        ax.annotate(max_label_text(s, narrow=False), (x, s.max_force),
                    textcoords="offset points", ha="right", fontsize=8, color=color,
                    xytext=(-MAX_LABEL_GAP_PT, MAX_LABEL_GAP_PT), gid=MAX_LABEL_GID)
        sf = self.summary.sf.value()
        ax.axhline(sf * s.max_force, color=SF_COLOR, lw=1.2, ls="-.")
        ax.text(0.01, sf * s.max_force, f" S = {sf:g}: {eng(sf * s.max_force, 'N', 3)}",
                transform=ax.get_yaxis_transform(), va="bottom", fontsize=8, color=SF_COLOR)
        ax.set_ylim(top=max(ax.get_ylim()[1], 1.12 * sf * s.max_force))

    def _on_key(self, event) -> None:
        cab = self.cable_result()
        if cab is None or event.key not in ("left", "right", "home", "end"):
            return
        k = {"left": self.current_wp - 1, "right": self.current_wp + 1, "home": 1,
             "end": cab.n_waypoints}[event.key]
        self.waypoint_clicked.emit(min(max(k, 1), cab.n_waypoints))

    def _on_click(self, event) -> None:
        cab = self.cable_result()
        if cab is None or event.inaxes is None or event.xdata is None:
            return
        k = int(round(event.xdata))
        if 1 <= k <= cab.n_waypoints + 1 and abs(event.xdata - k) < 0.4:
            self.waypoint_clicked.emit(min(k, cab.n_waypoints))

    def waypoint_at_click(self, ax_index: int, k: int) -> None:
        """Simulate a click on waypoint ``k`` of the ``ax_index``-th curve (scripting)."""
        ax = self.figure.axes[ax_index]
        x, y = ax.transData.transform((k, sum(ax.get_ylim()) / 2))
        from matplotlib.backend_bases import MouseEvent

        ev = MouseEvent("button_press_event", self.canvas, x, y, button=1)
        self._on_click(ev)

    # ------------------------------------------------------------------ table
    def fill_table(self) -> None:
        """One row per waypoint (N+1* and mating-only last): time, status, the cable
        wrench per gripper, the required force per surface pair. Engineering notation;
        rows outside the model's validity in red with the reason; the maximum of each
        pair in bold; the current waypoint's row highlighted."""
        t = self.table
        cab = self.cable_result()
        t.clear()
        self._current_row = None
        if cab is None:
            t.setRowCount(0)
            t.setColumnCount(0)
            return
        n = cab.n_waypoints
        labels = cab.labels() + ["mating only"]
        columns: list[tuple[str, str, str, list]] = [
            ("time", "s", "time of the waypoint along the trajectory",
             [float(cab.times[r]) if cab.times is not None and r < n else None
              for r in range(len(labels))])]
        for g, gr in cab.grippers.items():
            W = np.asarray(gr.wrench_cci, float)
            columns.append((f"{g}: |F|", "N", f"magnitude of the cable force on plug {g} "
                            "(CCI frame)", [float(np.linalg.norm(W[r, :3])) if r < n
                                            else None for r in range(len(labels))]))
            columns.append((f"{g}: |T|", "N·m", f"magnitude of the cable torque on plug {g} "
                            "about the CCI origin", [float(np.linalg.norm(W[r, 3:])) if r < n
                                                     else None for r in range(len(labels))]))
            for pf in gr.pairs:
                vals = [float(pf.forces[r]) if r <= n else float(pf.mating_only)
                        for r in range(len(labels))]
                columns.append((f"{g}: {pf.surface_pair}", "N",
                                f"required grasp force per jaw, gripper {g}, surface pair "
                                f"{pf.surface_pair} (N+1*: mounted plus mating wrench)", vals))
        status = [cab.status_of(lab) if r <= n else "ok" for r, lab in enumerate(labels)]
        t.setColumnCount(2 + len(columns))
        t.setRowCount(len(labels))
        heads = [("waypoint", "waypoint label (N+1* = the last waypoint with the plug mounted "
                  "and the mating wrench)"), ("status", "ok, or why the waypoint's numbers "
                                              "are outside the model's validity")]
        heads += [(f"{name} [{unit}]", tip) for name, unit, tip, _v in columns]
        for c, (text, tip) in enumerate(heads):
            item = QTableWidgetItem(text)
            item.setToolTip(tip)
            t.setHorizontalHeaderItem(c, item)
        bold = QFont()
        bold.setBold(True)
        for c, (_name, unit, _tip, vals) in enumerate(columns, start=2):
            scale = column_scale(vals)
            finite = [v if v is not None and np.isfinite(v) else -np.inf for v in vals[:n + 1]]
            k_max = int(np.argmax(finite)) if any(np.isfinite(finite)) else -1
            for r, v in enumerate(vals):
                item = QTableWidgetItem("" if v is None else eng(v, unit, scale=scale))
                item.setTextAlignment(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter)
                if r == k_max and unit == "N" and ":" in _name and "|" not in _name:
                    item.setFont(bold)
                    item.setToolTip("maximum over the trajectory")
                t.setItem(r, c, item)
        for r, lab in enumerate(labels):
            t.setItem(r, 0, QTableWidgetItem(lab))
            t.setItem(r, 1, QTableWidgetItem(status[r]))
            if status[r] != "ok":
                reason = self._reason(cab, r) or status[r]
                for c in range(t.columnCount()):
                    item = t.item(r, c)
                    if item is not None:
                        item.setForeground(QColor(INVALID_TEXT))
                        item.setToolTip(f"outside the model's validity: {reason}")
        t.resizeColumnsToContents()
        self._mark_current_row()

    def _mark_current_row(self) -> None:
        """Highlight the current waypoint's row (background; selection untouched)."""
        t = self.table
        cab = self.cable_result()
        if cab is None or t.rowCount() == 0:
            return
        row = min(max(self.current_wp, 1), cab.n_waypoints) - 1
        for r, color in ((self._current_row, None), (row, CURRENT_ROW)):
            if r is None:
                continue
            for c in range(t.columnCount()):
                item = t.item(r, c)
                if item is not None:
                    item.setBackground(QColor(color) if color else QBrush())
        self._current_row = row

    @staticmethod
    def _reason(cab: CableResult, r: int) -> str:
        for gr in cab.grippers.values():
            for pf in gr.pairs:
                if r < len(pf.reasons) and pf.reasons[r]:
                    return pf.reasons[r]
        return ""

    # ------------------------------------------------------------------ GWS
    def draw_gws(self) -> None:
        """Paper figure 6: GWS at 1 N projected onto force and torque components."""
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # only for this tab
        from scipy.spatial import ConvexHull, QhullError

        self._gws_dirty = False
        fig = self.gws_figure
        fig.clear()
        key = self.gws_pair.currentData()
        if self.result is None or key is None:
            ax = fig.add_subplot(1, 1, 1)
            ax.text(0.5, 0.5, "no surface pair models yet", ha="center", va="center",
                    transform=ax.transAxes, color="#777")
            ax.set_axis_off()
            self.gws_canvas.draw_idle()
            return
        model = self.result.pair_models[key]
        method = self.gws_method.currentText()
        pts = np.asarray(model.gws_points(method), float)
        loads = self._loads_at_waypoint(key)
        for j, (sl, names, unit) in enumerate(((slice(0, 3), ("Fx", "Fy", "Fz"), "N"),
                                                (slice(3, 6), ("Tx", "Ty", "Tz"), "N·m"))):
            ax = fig.add_subplot(1, 2, j + 1, projection="3d")
            p = pts[:, sl]
            ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=3, color="#1f77b4", alpha=0.35)
            try:
                hull = ConvexHull(p)
                tris = p[hull.simplices]
                ax.add_collection3d(Poly3DCollection(tris, alpha=0.15, facecolor="#1f77b4",
                                                     edgecolor="#1f77b4", linewidths=0.1))
            except (QhullError, ValueError):
                pass
            for label, w, color in loads:
                q = w[sl]
                ax.scatter([q[0]], [q[1]], [q[2]], s=40, color=color, marker="*",
                           label=label, depthshade=False)
            ax.set_xlabel(f"{names[0]} [{unit}]", fontsize=8)
            ax.set_ylabel(f"{names[1]} [{unit}]", fontsize=8)
            ax.set_zlabel(f"{names[2]} [{unit}]", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.set_title(("forces" if j == 0 else "torques") + f" of the GWS at 1 N ({method})",
                         fontsize=9)
            if loads and j == 0:
                ax.legend(fontsize=7, loc="upper left")
        self.gws_canvas.draw_idle()

    def _loads_at_waypoint(self, key: tuple[str, str]) -> list[tuple[str, np.ndarray, str]]:
        """Opposite of the external wrench scaled to 1 N (−w/f) at the current waypoint,
        for the grippers of the selected cable holding this plug (on the GWS boundary)."""
        cab = self.cable_result()
        out = []
        if cab is None:
            return out
        k = min(max(self.current_wp, 1), cab.n_waypoints) - 1
        for g, gr in cab.grippers.items():
            if gr.plug != key[0] or gr.wrench_ec is None:
                continue
            try:
                pf = gr.pair(key[1])
            except KeyError:
                continue
            f = float(pf.forces[k])
            w = gr.wrench_ec[k]
            if math.isfinite(f) and f > 0 and np.all(np.isfinite(w)):
                out.append((f"−load/f, gripper {g}, WP {k + 1}", -w / f,
                            "#d62728" if g == "a" else "#ff7f0e"))
        return out


def max_label_text(s, narrow: bool) -> str:
    """Label of the circled governing maximum of :class:`solver.governing.PairSummary`
    ``s``: force and surface pair, and for a value outside the model's validity the first
    reason of its status ("WP 3: bifurcation"; the whole status is in the table); in a
    narrow panel the reason alone on a second line."""
    text = f"max {eng(s.max_force, 'N', 3)} ({s.surface_pair})"
    if s.valid:
        return text
    where, _, reason = s.status.partition(": ")
    reason = reason.split("; ")[0].split(":")[0].removesuffix(f" at {where}")
    if narrow:  # the circle is at that waypoint
        return f"{text}\n[{reason}]"
    return f"{text} [{where}: {reason}]"


def _keep_max_label_inside(ax, renderer) -> None:
    """Place the governing-maximum label of ``ax`` where it fits in the panel: left of
    its circle, else right of it, else above or below it, shifted sideways into the
    panel (narrow windows)."""
    labels = [t for t in ax.texts if t.get_gid() == MAX_LABEL_GID]
    if not labels:
        return
    label = labels[0]
    panel = ax.get_window_extent(renderer)
    x, y = ax.transData.transform(label.xy)
    pt = ax.figure.dpi / 72.0                      # pixels per point
    box = label.get_window_extent(renderer)
    width, height = box.width, box.height
    gap, above = MAX_LABEL_GAP_PT * pt, MAX_LABEL_ABOVE_PT * pt
    centred = min(max(x - 0.5 * width, panel.x0), max(panel.x1 - width, panel.x0))
    places = [(x - gap - width, y + gap), (x + gap, y + gap),
              (centred, y + above), (centred, y - above - height)]
    label.set_horizontalalignment("left")
    label.set_verticalalignment("bottom")
    for left, bottom in places:
        if (panel.x0 <= left and left + width <= panel.x1
                and panel.y0 <= bottom and bottom + height <= panel.y1):
            break
    label.xyann = ((left - x) / pt, (bottom - y) / pt)


def _clear_curves(ax) -> None:
    """Remove what :func:`solver.plots.plot_gripper` and the marks drew on ``ax`` (lines,
    fills, texts, legend), keeping the axes and their ticks; autoscaling on again."""
    for artist in [*ax.lines, *ax.collections, *ax.texts, *ax.patches]:
        artist.remove()
    legend = ax.get_legend()
    if legend is not None:
        legend.remove()
    ax.relim()
    ax.set_autoscale_on(True)
