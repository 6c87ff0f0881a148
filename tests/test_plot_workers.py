"""Plot worker processes of ``python -m solver run`` (solver/outputs/plot_workers.py): the
PNGs they send back are the bytes drawn in-process (after the warm-up, or a failed one), a
dead worker's cables are drawn in the calling process, a worker draws every cable before
wait() is called, and the number of workers follows CABLEGRASP_PLOT_WORKERS."""

from __future__ import annotations

import time

import numpy as np
import pytest

from solver.errors import InputError
from solver.outputs.plot_workers import WORKERS_ENV, PlotWorkers, worker_count
from solver.plot_data import PlotCable, PlotGripper, PlotPair, plot_path


def _cable(name: str, n: int = 6, scale: float = 1.0) -> PlotCable:
    x = np.arange(n + 1, dtype=float)  # waypoints 1..N and N+1*
    forces = scale * (10.0 + 5.0 * np.sin(x))
    forces[2] = np.inf  # "cannot hold" is marked, not drawn
    pairs = [PlotPair("SP1", forces, 4.0), PlotPair("SP2", 0.5 * forces, np.nan)]
    return PlotCable(name, n, [PlotGripper("a", pairs), PlotGripper("b", pairs[:1])])


def test_worker_pngs_are_the_in_process_bytes_and_a_dead_worker_is_replaced(tmp_path):
    from solver.plots import render_png

    cables = [_cable("c 1"), _cable("c/2", scale=3.0)]
    with PlotWorkers(1) as workers:
        workers.submit(cables)
        paths = workers.wait(tmp_path / "plots")
        assert paths == [plot_path(tmp_path / "plots", c.name) for c in cables]
        for cab, path in zip(cables, paths, strict=True):
            assert path.read_bytes() == render_png(cab)
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        # the worker dies: its next job is drawn here, with the same result
        proc = workers._workers[0].proc
        proc.kill()
        proc.join(5)
        workers.submit(cables[:1])
        again = workers.wait(tmp_path / "again")
        assert again[0].read_bytes() == render_png(cables[0])


def test_a_worker_draws_ahead_of_wait(tmp_path):
    # each PNG is received as it is drawn: the worker does not wait with the second for
    # wait() (a pipe holds about one), so all are drawn before wait() is called
    from solver.plots import render_png

    cables = [_cable(f"c{k}", n=20, scale=k + 1.0) for k in range(3)]
    with PlotWorkers(1, warm_up=None) as workers:
        workers.submit(cables)
        worker = workers._workers[0]
        deadline = time.monotonic() + 300
        while worker._received.qsize() < 3 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert worker._received.qsize() == 3
        paths = workers.wait(tmp_path)
    assert [p.read_bytes() for p in paths] == [render_png(c) for c in cables]


def test_a_failed_warm_up_leaves_the_worker_drawing(tmp_path):
    from solver.plots import render_png

    cab = _cable("after")
    with PlotWorkers(1, warm_up=(0, 3)) as workers:  # no figure has 0 panels: it raises
        workers.submit([cab])
        assert workers._workers[0].reply() == [render_png(cab)]  # drawn by the worker


def test_no_workers_draws_in_the_calling_process(tmp_path):
    from solver.plots import render_png

    cab = _cable("only")
    with PlotWorkers(0) as workers:
        workers.submit([cab])
        assert workers.submitted() == {"only"}
        (path,) = workers.wait(tmp_path)
        assert workers.submitted() == set()
    assert path.read_bytes() == render_png(cab)


def test_worker_count_follows_the_environment(monkeypatch):
    monkeypatch.setenv(WORKERS_ENV, "0")
    assert worker_count(3) == 0
    monkeypatch.setenv(WORKERS_ENV, "5")
    assert worker_count(3) == 3  # never more than figures
    monkeypatch.setenv(WORKERS_ENV, "two")
    with pytest.raises(InputError, match=WORKERS_ENV):
        worker_count(3)
    monkeypatch.delenv(WORKERS_ENV)
    assert worker_count(0) == 0
    assert 0 <= worker_count(3) <= 2


def test_the_warm_up_figure_has_the_first_figures_shape():
    """The workers warm up on the shape of the run's first PNG: its gripper panels and
    waypoints (the reference: 2 × 15; 1 panel with end B free; explicit waypoints)."""
    import dataclasses
    from pathlib import Path

    from solver.outputs.plot_workers import WARM_UP
    from solver.runner import warm_up_shape
    from solver.scenario import load_scenario

    samples = Path(__file__).resolve().parent.parent / "samples"
    sc = load_scenario(samples / "battery_modules" / "battery_modules_cu.toml")
    assert warm_up_shape(sc) == (2, 15)
    sc20 = dataclasses.replace(sc, settings=dataclasses.replace(sc.settings, waypoints=20))
    assert warm_up_shape(sc20) == (2, 20)
    free = dataclasses.replace(sc.cables[0], free_end_b=True, plug_b=None)
    assert warm_up_shape(dataclasses.replace(sc, cables=(free,))) == (1, 15)
    bare = dataclasses.replace(sc.cables[0], plug_a=None, plug_b=None)
    assert warm_up_shape(dataclasses.replace(sc, cables=(bare,))) == WARM_UP


def test_a_warm_up_asked_after_the_start_sends_no_reply(tmp_path):
    """Workers started before the figures' shape is known (as ``python -m solver run``
    starts them) get their warm-up later, a failing one too; the worker's replies are
    still the jobs' PNGs, in order."""
    from solver.plots import render_png

    cables = [_cable("x"), _cable("y", scale=2.0)]
    with PlotWorkers(1, warm_up=None) as workers:
        workers.warm_up((2, 6))
        workers.submit(cables[:1])
        workers.warm_up((0, 3))  # no figure has 0 panels: it raises in the worker
        workers.submit(cables[1:])
        worker = workers._workers[0]
        assert [worker.reply(), worker.reply()] == [[render_png(c)] for c in cables]


def test_run_starts_its_plot_worker_first_but_not_for_a_missing_scenario(tmp_path,
                                                                          monkeypatch):
    """``python -m solver run`` starts the plot worker before it imports the solver, with
    no warm-up shape yet; a scenario path naming no file is refused without one."""
    import solver.outputs.plot_workers as pw
    from solver.cli import main

    started = []

    class Recorded(PlotWorkers):
        def __init__(self, n, warm_up=pw.WARM_UP):
            started.append((n, warm_up))
            super().__init__(0)

    monkeypatch.setenv(WORKERS_ENV, "1")
    monkeypatch.setattr(pw, "PlotWorkers", Recorded)
    bad = tmp_path / "bad.toml"
    bad.write_text("this is = not [ toml\n")
    assert main(["run", str(bad), "--out", str(tmp_path / "out")]) == 2
    assert main(["run", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "out")]) == 2
    assert started == [(1, None), (0, None)]
