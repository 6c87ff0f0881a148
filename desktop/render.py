"""Rendering discipline for the pyvista views: one render per user action.

Software OpenGL (Mesa llvmpipe on a VM or a remote desktop) needs ~90 ms per render of
a plug view, so every change is made with rendering suppressed and rendered once.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from PySide6.QtCore import QPoint


def make_plotter(parent):
    """A Qt pyvista view that renders only when asked (no 5 Hz idle re-render timer) and
    without multisampling (8× MSAA triples a render's cost on software OpenGL)."""
    from pyvistaqt import QtInteractor

    plotter = QtInteractor(parent, auto_update=False, multi_samples=0)
    plotter.set_background("white")
    return plotter


@contextmanager
def one_render(plotter) -> Iterator[None]:
    """Make changes to ``plotter`` without rendering; render once at the end.

    Nested blocks render only when the outermost one ends."""
    outer = not plotter.suppress_rendering
    plotter.suppress_rendering = True
    try:
        yield
    finally:
        if outer:
            plotter.suppress_rendering = False
            plotter.render()


class RenderCounter:
    """Counts the renders of a plotter's render window (for tests and the bench)."""

    def __init__(self, plotter) -> None:
        self.count = 0
        self._window = plotter.render_window
        self._tag = self._window.AddObserver("EndEvent", self._tick)

    def _tick(self, _obj, _event) -> None:
        self.count += 1

    def take(self) -> int:
        """Renders since the last call."""
        n, self.count = self.count, 0
        return n

    def close(self) -> None:
        self._window.RemoveObserver(self._tag)


def qt_to_display(widget, pos: QPoint) -> tuple[float, float]:
    """VTK display coordinates (pixels, origin bottom left) of a Qt widget position."""
    ratio = widget.devicePixelRatioF()
    return pos.x() * ratio, (widget.height() - 1 - pos.y()) * ratio


def display_to_qt(widget, x: float, y: float) -> QPoint:
    """The Qt widget position of VTK display coordinates (inverse of qt_to_display)."""
    ratio = widget.devicePixelRatioF()
    return QPoint(round(x / ratio), round(widget.height() - 1 - y / ratio))


def world_to_display(renderer, point) -> tuple[float, float]:
    """Display coordinates of a world point (metres) in ``renderer``."""
    renderer.SetWorldPoint(float(point[0]), float(point[1]), float(point[2]), 1.0)
    renderer.WorldToDisplay()
    x, y, _ = renderer.GetDisplayPoint()
    return x, y
