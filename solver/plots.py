"""PNG plots in the style of the paper's figure 9: required force over the waypoints,
one line per surface pair, the mated evaluation N+1* marked. Headless (Agg).

The drawing needs only :class:`~solver.plot_data.PlotCable` (names, labels and
force rows, a few kB), so that `solver.outputs.plot_workers` can draw in other processes.
Each thread keeps its figures between cables, with the backdrop of their x axes
(:func:`_draw`), and writes the PNG itself (:func:`png_bytes`): a later figure costs about
0.3 s of CPU on the 2-core benchmark machine instead of 0.55 s, with the same pixels.
"""

from __future__ import annotations

import struct
import threading
import zlib
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from solver.plot_data import (
    PlotCable,
    PlotGripper,
    PlotPair,
    _safe,  # noqa: F401 - solver.sweep.plots names its files with it
    plot_data,
    plot_path,
)

__all__ = ["PlotCable", "PlotGripper", "PlotPair", "plot_data", "plot_gripper", "plot_path",
           "png_bytes", "render_png", "warm_up", "write_plots"]

if TYPE_CHECKING:  # the study is not imported at run time: the plot workers need no solver
    from solver.study import CableResult, GripperResult, StudyResult

FIG_HEIGHT_IN = 4.2
MARGINS_IN = (0.82, 0.1, 0.55, 0.3)   # left, right, bottom, top: room for the axis labels
#: resolution of the PNGs [dots per inch]
PNG_DPI = 110
#: zlib level of the PNGs (of 0-9; rows unfiltered, see :func:`png_bytes`)
PNG_COMPRESS_LEVEL = 3
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def plot_gripper(ax, cab: CableResult | PlotCable, gr: GripperResult | PlotGripper, *,
                 mating_level: bool = True) -> None:
    """Draw one gripper's curves on ``ax`` (shared with the desktop results view)."""
    n = cab.n_waypoints
    x = np.arange(1, n + 2)
    labels = cab.labels()
    for pf in gr.pairs:
        f = np.asarray(pf.forces, float)
        finite = np.where(np.isfinite(f), f, np.nan)
        (line,) = ax.plot(x[:n], finite[:n], marker="o", ms=4, label=pf.surface_pair)
        # the dotted step to N+1* and its star in one artist (the star on the last point)
        ax.plot(x[n - 1:], finite[n - 1:], ls=":", marker="*", ms=11, markevery=[1],
                color=line.get_color())
        if mating_level and np.isfinite(pf.mating_only):
            ax.axhline(pf.mating_only, color=line.get_color(), lw=0.6, ls="--", alpha=0.5)
        bad = ~np.isfinite(f)
        if bad.any():
            top = np.nanmax(finite) if np.isfinite(finite).any() else 1.0
            ax.plot(x[bad], np.full(bad.sum(), top * 1.05), "x", color=line.get_color())
    ax.set_xticks(x)
    ax.set_xticklabels(labels, fontsize=8)
    ax.set_xlabel(f"waypoint ({labels[-1]} = mounted + mating force; dashed: mating only)")
    ax.set_ylabel("required grasp force per jaw [N]")
    ax.set_title(f"{cab.name} — gripper {gr.gripper}")
    ax.grid(True, alpha=0.3)
    ax.set_ylim(bottom=0)
    if gr.pairs:
        ax.legend(fontsize=8)


def write_plots(res: StudyResult, folder: Path) -> list[Path]:
    """One PNG per cable with surface pairs (:func:`plot_path`), drawn in this process."""
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for cab in plot_data(res):
        path = plot_path(folder, cab.name)
        path.write_bytes(render_png(cab))
        out.append(path)
    return out


def render_png(cab: PlotCable) -> bytes:
    """The PNG file of one cable's figure (one panel per gripper with surface pairs)."""
    tpl = _template(len(cab.grippers))
    for ax, gr in zip(tpl.fig.axes, cab.grippers, strict=True):
        plot_gripper(ax, cab, gr)
    _draw(tpl)
    return png_bytes(np.asarray(tpl.fig.canvas.buffer_rgba()), PNG_DPI)


def png_bytes(rgba: np.ndarray, dpi: float) -> bytes:
    """The PNG file of an (height, width, 4) uint8 RGBA image, with the pixels, chunks and
    metadata (dpi, "Software") that ``Figure.savefig(format="png")`` writes, faster.

    Pillow, which savefig uses, tries all five PNG filters on every row to pick one: most
    of its time (~60 ms for a 1430 × 462 figure even uncompressed). A plot is mostly runs
    of equal pixels, which zlib packs as well unfiltered (filter 0 on every row): a third
    of the time, files a few % smaller.
    """
    h, w, _ = rgba.shape
    rows = np.empty((h, 1 + 4 * w), np.uint8)
    rows[:, 0] = 0  # each row's filter type: None
    rows[:, 1:] = rgba.reshape(h, 4 * w)
    ppm = int(dpi / 0.0254 + 0.5)  # pixels per metre, rounded as Pillow does
    software = f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/"
    chunks = [(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)),  # 8-bit RGBA
              (b"tEXt", b"Software\0" + software.encode("latin-1")),
              (b"pHYs", struct.pack(">IIB", ppm, ppm, 1)),  # unit 1: metre
              (b"IDAT", zlib.compress(rows.tobytes(), PNG_COMPRESS_LEVEL)),
              (b"IEND", b"")]
    return PNG_SIGNATURE + b"".join(
        struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        for kind, data in chunks)


def warm_up(n_panels: int, n_waypoints: int) -> None:
    """Prepare this thread's template of ``n_panels`` gripper panels for figures over
    ``n_waypoints`` waypoints, so that the first such figure is drawn warm: its axes and
    ticks exist, its backdrop (:func:`_draw`) is drawn and the fonts and text measures
    are loaded (a first figure costs about twice a later one). Only the backdrop of a
    made-up figure is drawn: the rest of it would load nothing more (its curves, legend
    and y axis use the same fonts) and cost as much again. A plot worker does this while
    it waits for the study's first cable."""
    x = np.linspace(0.0, np.pi, n_waypoints + 1)
    pairs = [PlotPair(f"SP{k}", 1000.0 * np.sin(x) / k, 70.0) for k in range(1, 5)]
    cab = PlotCable("warm-up", n_waypoints, [PlotGripper(f"g{k}", pairs)
                                              for k in range(n_panels)])
    tpl = _template(n_panels)
    for ax, gr in zip(tpl.fig.axes, cab.grippers, strict=True):
        plot_gripper(ax, cab, gr)
    _backdrop(tpl)


@dataclass
class _Template:
    """A figure reused between the cables of one thread, and its backdrop: the canvas
    after drawing only the figure's and the axes' backgrounds and the x axes (ticks,
    labels, grid lines), which are the same for every cable with as many waypoints."""

    fig: Figure
    backdrop_key: tuple | None = None
    backdrop: object = None  # BufferRegion of the whole canvas


#: this thread's templates by number of panels, kept between calls (:func:`_template`)
_FIGURES = threading.local()


def _template(n_panels: int) -> _Template:
    """The template of ``n_panels`` gripper panels, reused between the calls of one
    thread: creating the axes' ticks and texts is about a third of a figure's time, and a
    plot worker draws several cables. Each call empties the panels to their fresh state
    (no curves, legend or marks, autoscaling on, colour cycle from the start)."""
    templates = _FIGURES.__dict__.setdefault("by_panels", {})
    tpl = templates.get(n_panels)
    if tpl is None:
        tpl = templates[n_panels] = _Template(_new_figure(n_panels))
        return tpl
    for ax in tpl.fig.axes:
        for artist in [*ax.lines, *ax.collections, *ax.texts, *ax.patches]:
            artist.remove()
        if ax.get_legend() is not None:
            ax.get_legend().remove()
        ax.set_prop_cycle(None)
        ax.relim()
        ax.set_autoscale_on(True)
    return tpl


def _draw(tpl: _Template) -> None:
    """Draw the template's figure on its canvas, the pixels of ``canvas.draw()``: the
    backdrop is drawn when the x axes differ from the last cable's (else copied in), then
    everything else on top of it (half the time of a figure goes into its x axes).

    Agg paints the artists in turn, so this is the one-pass result as long as nothing of
    a panel drawn over the backdrop reaches into another panel's backdrop: curves and
    marks are clipped to their panel, the legend is inside it, the title above it, the y
    axis left of it, and the panels are 0.18 of a panel's width apart.
    """
    fig = tpl.fig
    renderer = fig.canvas.get_renderer()
    renderer.restore_region(_backdrop(tpl))
    with _hidden(_backdrop_artists(fig)):
        fig.draw(renderer)


def _backdrop_artists(fig: Figure) -> list:
    """What the backdrop shows: the figure's and the axes' backgrounds and the x axes."""
    return [fig.patch, *(a for ax in fig.axes for a in (ax.patch, ax.xaxis))]


def _backdrop(tpl: _Template):
    """The template's backdrop for its panels' current x axes (a BufferRegion of the whole
    canvas), drawn when they differ from the last one's."""
    fig = tpl.fig
    key = _backdrop_key(fig)
    if key != tpl.backdrop_key:
        keep = set(_backdrop_artists(fig))
        rest = [a for a in [*fig.get_children(), *(c for ax in fig.axes for c in
                                                   ax.get_children())]
                if a not in keep and a not in fig.axes]
        with _hidden(rest):
            fig.canvas.draw()
        tpl.backdrop = fig.canvas.get_renderer().copy_from_bbox(fig.bbox)
        tpl.backdrop_key = key
    return tpl.backdrop


def _backdrop_key(fig: Figure) -> tuple:
    """What the backdrop depends on besides the template's fixed styling: each panel's
    place, x range, x ticks and their labels and the x axis label."""
    return tuple((ax.get_position().bounds, ax.get_xlim(), tuple(ax.get_xticks()),
                  tuple(t.get_text() for t in ax.get_xticklabels()), ax.get_xlabel())
                 for ax in fig.axes)


@contextmanager
def _hidden(artists: list):
    """``artists`` invisible within the block, as visible as before after it."""
    shown = [a for a in artists if a.get_visible()]
    for a in shown:
        a.set_visible(False)
    try:
        yield
    finally:
        for a in shown:
            a.set_visible(True)


def _new_figure(n_panels: int) -> Figure:
    """A bare Figure on the Agg canvas (no pyplot, its import and figure managers), with
    ``n_panels`` axes side by side, 6.5 in wide each and ``FIG_HEIGHT_IN`` high, at the
    PNGs' resolution."""
    width = 6.5 * n_panels
    fig = Figure(figsize=(width, FIG_HEIGHT_IN), dpi=PNG_DPI)
    FigureCanvasAgg(fig)
    fig.subplots(1, n_panels, squeeze=False)
    # fixed margins (inches) instead of tight_layout, which draws the figure an
    # extra time to measure it (a third of the plotting time)
    fig.subplots_adjust(left=MARGINS_IN[0] / width, right=1 - MARGINS_IN[1] / width,
                        bottom=MARGINS_IN[2] / FIG_HEIGHT_IN,
                        top=1 - MARGINS_IN[3] / FIG_HEIGHT_IN, wspace=0.18)
    return fig
