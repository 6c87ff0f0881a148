"""solver/plots.py: a figure drawn on the reused per-thread template is the PNG a fresh
figure gives, whatever was drawn before (other cables, 1 or 2 grippers, other waypoint
counts, other threads, the warm-up); the backdrop copied in gives the pixels of drawing
the figure in one pass; png_bytes writes the pixels and metadata of savefig's PNG; and
plot_gripper draws each pair's curve, N+1* star and marks."""

from __future__ import annotations

import io
import threading

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from solver import plots
from solver.plot_data import PlotCable, PlotGripper, PlotPair


def _cable(name: str, n: int, scale: float, n_grippers: int) -> PlotCable:
    x = np.arange(n + 1, dtype=float)  # waypoints 1..N and N+1*
    forces = scale * (10.0 + 5.0 * np.sin(x))
    forces[1] = np.inf  # "cannot hold": an x mark above the curve
    pairs = [PlotPair("SP1", forces, 4.0 * scale), PlotPair("SP2", 0.5 * forces, np.nan),
             PlotPair("SP3", 0.8 * forces, 2.0 * scale)]
    grippers = [PlotGripper("a", pairs), PlotGripper("b", pairs[:1])][:n_grippers]
    return PlotCable(name, n, grippers)


def _fresh(cab: PlotCable) -> bytes:
    """render_png on a new template (this thread's cache emptied first)."""
    plots._FIGURES.__dict__.clear()
    return plots.render_png(cab)


def test_reused_figures_give_the_fresh_figure_bytes():
    cables = [_cable("c1", 15, 5.0, 2), _cable("c2", 6, 1.0, 1), _cable("c3", 22, 300.0, 2),
              _cable("c4", 4, 0.2, 2), _cable("c5", 9, 40.0, 1)]
    fresh = {c.name: _fresh(c) for c in cables}
    assert len(set(fresh.values())) == len(cables)  # the cables do look different
    plots._FIGURES.__dict__.clear()
    for cab in [*cables, *reversed(cables), cables[0]]:
        assert plots.render_png(cab) == fresh[cab.name], cab.name


def _one_pass(cab: PlotCable) -> bytes:
    """The figure drawn on a new figure by one ``canvas.draw()`` (no backdrop)."""
    fig = plots._new_figure(len(cab.grippers))
    for ax, gr in zip(fig.axes, cab.grippers, strict=True):
        plots.plot_gripper(ax, cab, gr)
    fig.canvas.draw()
    return plots.png_bytes(np.asarray(fig.canvas.buffer_rgba()), plots.PNG_DPI)


def test_the_backdrop_gives_the_one_pass_pixels():
    # same waypoints in a row (the backdrop is copied in), others (drawn again), 1 and 2
    # panels, a long title over the neighbouring panel
    cables = [_cable("a", 15, 5.0, 2), _cable("b", 15, 80.0, 2), _cable("c", 15, 0.3, 2),
              _cable("d", 9, 5.0, 2), _cable("e", 9, 2.0, 1), _cable("f", 9, 7.0, 1),
              _cable("a long cable name " * 6, 15, 1.0, 2)]
    plots._FIGURES.__dict__.clear()
    for cab in cables:
        assert plots.render_png(cab) == _one_pass(cab), cab.name
    tpl = plots._template(2)
    assert tpl.backdrop_key is not None  # the backdrop was used, not a one-pass draw


def test_warm_up_leaves_the_fresh_figure_bytes():
    cab = _cable("w", 15, 4.0, 2)
    expected = _fresh(cab)
    plots._FIGURES.__dict__.clear()
    plots.warm_up(2, 15)
    key = plots._template(2).backdrop_key
    assert plots.render_png(cab) == expected
    assert plots._template(2).backdrop_key == key  # drawn on the warm-up's backdrop


def test_png_bytes_are_savefig_pixels_and_metadata():
    cab = _cable("p", 8, 2.0, 2)
    fig = plots._new_figure(2)
    for ax, gr in zip(fig.axes, cab.grippers, strict=True):
        plots.plot_gripper(ax, cab, gr)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=plots.PNG_DPI)
    ours = Image.open(io.BytesIO(plots.render_png(cab)))
    theirs = Image.open(buf)
    assert ours.mode == theirs.mode == "RGBA"
    assert ours.info == theirs.info  # dpi and the "Software" text
    assert np.array_equal(np.asarray(ours), np.asarray(theirs))
    # any image round-trips (not only a plot's runs of equal pixels)
    rgba = np.random.default_rng(7).integers(0, 256, (37, 53, 4), dtype=np.uint8)
    back = Image.open(io.BytesIO(plots.png_bytes(rgba, 72.0)))
    back.load()
    assert np.array_equal(np.asarray(back), rgba)
    assert back.info["dpi"] == (72.009, 72.009)  # 2835 px/m, Pillow's rounding


def test_another_thread_draws_the_same_bytes():
    cab = _cable("t", 12, 3.0, 2)
    expected = _fresh(cab)
    plots.render_png(_cable("other", 5, 9.0, 2))  # this thread's template now holds another
    got = []
    worker = threading.Thread(target=lambda: got.append(plots.render_png(cab)))
    worker.start()
    worker.join(60)
    assert got == [expected]
    assert plots.render_png(cab) == expected


def test_plot_gripper_draws_curves_stars_levels_and_marks():
    cab = _cable("g", 7, 1.0, 1)
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    plots.plot_gripper(ax, cab, cab.grippers[0])
    labelled = [ln for ln in ax.lines if not ln.get_label().startswith("_")]
    assert [ln.get_label() for ln in labelled] == ["SP1", "SP2", "SP3"]
    stars = [ln for ln in ax.lines if ln.get_marker() == "*"]
    assert len(stars) == 3
    for star, curve, pair in zip(stars, labelled, cab.grippers[0].pairs, strict=True):
        assert star.get_linestyle() == ":" and star.get_color() == curve.get_color()
        x, y = star.get_data()
        assert list(x) == [7, 8] and star.get_markevery() == [1]  # the star on N+1* only
        assert list(y) == [pair.forces[6], pair.forces[7]]
    levels = [ln for ln in ax.lines if ln.get_linestyle() == "--"]
    assert len(levels) == 2  # SP2 has no mating-only level
    marks = [ln for ln in ax.lines if ln.get_marker() == "x"]
    assert len(marks) == 3  # the infinite force at waypoint 2 of each pair
    assert [t.get_text() for t in ax.get_xticklabels()][-1] == "8*"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["SP1", "SP2", "SP3"]
