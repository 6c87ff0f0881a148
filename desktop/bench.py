"""GUI benchmark: ``python -m desktop.bench [SCENARIO] [--size WxH] [--repeat N]``.

Drives the real main window on the current display (run it under Xvfb for the software
OpenGL of a VM or remote desktop: ``xvfb-run -a -s "-screen 0 1920x1080x24" python -m
desktop.bench``) and prints, for the reference sample by default:

- opening the scenario (after start-up, until the views are drawn),
- loading a 5 000-triangle plug mesh,
- the study run, and the re-run after one cable's length changed (unchanged cables and
  contact models reused),
- one waypoint step with results (slider → scene, curves): median of all waypoints,
- Play: waypoints per second,
- renders per action, and renders while idle (should be 0).

Times are wall-clock medians of ``--repeat`` runs where repeated; the machine's load
matters, so take the best of a few invocations.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("QT_API", "pyside6")

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "samples" / "battery_modules" / "battery_modules_cu.toml"


def _args(argv):
    p = argparse.ArgumentParser(prog="python -m desktop.bench", description=__doc__.split(
        "\n")[0])
    p.add_argument("scenario", nargs="?", default=str(SAMPLE))
    p.add_argument("--size", default="1600x1000", help="window size (default 1600x1000)")
    p.add_argument("--repeat", type=int, default=3, help="repetitions of the quick actions")
    return p.parse_args(argv)


def _wait(app, cond, timeout_s: float) -> bool:
    end = time.perf_counter() + timeout_s
    while not cond():
        if time.perf_counter() > end:
            return False
        app.processEvents()
        time.sleep(0.002)
    return True


def _settle(app) -> None:
    for _ in range(3):
        app.processEvents()


def _test_mesh(folder: Path) -> Path:
    """A closed plug-like mesh of 5 120 triangles (mm)."""
    import trimesh

    body = trimesh.creation.icosphere(subdivisions=4, radius=12.0)  # 5 120 faces
    body.apply_scale([1.0, 0.7, 2.0])
    body.apply_translation([0, 0, -24.0])
    path = folder / "bench_plug.stl"
    body.export(path)
    return path


def main(argv: list[str] | None = None) -> int:
    args = _args(sys.argv[1:] if argv is None else argv)
    t_start = time.perf_counter()
    from PySide6.QtCore import QStandardPaths, QTimer
    from PySide6.QtWidgets import QApplication

    from desktop.document import ScenarioDocument
    from desktop.main_window import MainWindow
    from desktop.render import RenderCounter

    QStandardPaths.setTestModeEnabled(True)  # no recent-files / autosave side effects
    app = QApplication.instance() or QApplication(sys.argv[:1])
    w = MainWindow(ScenarioDocument(), ask=False)
    width, height = (int(v) for v in args.size.lower().split("x"))
    w.resize(width, height)
    w.show()
    _settle(app)
    t_ready = time.perf_counter()
    scene_r = RenderCounter(w.scene.plotter)
    plug_r = RenderCounter(w.plug_view.plotter)
    rows: list[tuple[str, str]] = [("start-up (window shown)", f"{t_ready - t_start:.2f} s")]
    from desktop.main_window import preload_solver

    preload_solver().join()  # what a user does in the first seconds: choose a file
    t_loaded = time.perf_counter() - t_start
    rows.append(("solver stack loaded in the background by", f"{t_loaded:.2f} s after start"))

    t0 = time.perf_counter()
    if not w.open_file(args.scenario):
        print(w.status.text(), file=sys.stderr)
        return 2
    _settle(app)
    rows.append(("open the scenario", f"{time.perf_counter() - t0:.2f} s "
                 f"({scene_r.take()} + {plug_r.take()} renders: scene + plug view)"))

    finished = []
    w.study_finished.connect(finished.append)
    t0 = time.perf_counter()
    w.run_study()
    if not _wait(app, lambda: finished and w.worker is None, 600):
        print("the study did not finish", file=sys.stderr)
        return 1
    rows.append(("run the study", f"{time.perf_counter() - t0:.2f} s"))
    scene_r.take()
    plug_r.take()

    # one waypoint step with results: the slider moves the scene and the curves' marker
    n = w.scene.slider.maximum()
    steps = []
    renders = []
    for _ in range(args.repeat):
        for k in list(range(2, n + 1)) + [1]:
            t0 = time.perf_counter()
            w.scene.set_waypoint(k)
            _settle(app)
            steps.append(time.perf_counter() - t0)
            renders.append(scene_r.take())
    rows.append(("waypoint step with results", f"{1000 * statistics.median(steps):.0f} ms "
                 f"median, {1000 * max(steps):.0f} ms max ({max(renders)} render per step)"))

    w.scene.set_waypoint(1)
    _settle(app)
    t0 = time.perf_counter()
    w.scene.play.setChecked(True)
    _wait(app, lambda: not w.scene.play.isChecked(), 120)
    rate = (n - 1) / (time.perf_counter() - t0)
    rows.append(("Play", f"{rate:.1f} waypoints/s"))

    scene_r.take()
    plug_r.take()
    t0 = time.perf_counter()
    _wait(app, lambda: False, 2.0)
    rows.append(("renders while idle for 2 s", f"{scene_r.take() + plug_r.take()}"))

    # re-run after one cable parameter changed (its mass per length +10 %)
    sc = w.doc.scenario
    cable = sc.cables[0]
    rho = cable.parameters["rho_L"] * 1.1
    changed = dataclasses.replace(
        cable, parameters={**cable.parameters, "rho_L": rho},
        overrides=tuple((k, v) for k, v in cable.overrides if k != "rho_L") + (("rho_L", rho),))
    w.doc.apply(dataclasses.replace(sc, cables=(changed,) + sc.cables[1:]), "bench edit")
    finished.clear()
    t0 = time.perf_counter()
    w.run_study()
    _wait(app, lambda: finished and w.worker is None, 600)
    total = time.perf_counter() - t0
    solved = finished[-1].timings.get("total_s", 0.0) if finished else 0.0
    rows.append((f"re-run after changing {cable.name}'s mass per length",
                 f"{total:.2f} s: solver {solved:.2f} s + GUI {total - solved:.2f} s "
                 f"({w.status.text()})"))

    # a 5 000-triangle plug mesh
    with tempfile.TemporaryDirectory() as tmp:
        mesh = _test_mesh(Path(tmp))
        w.editors.setCurrentWidget(w.plug_view)
        _settle(app)
        loads = []
        faces = 0
        for _ in range(args.repeat):
            QTimer.singleShot(0, lambda: w.plug_view.mesh_dialog.accept())
            plug_r.take()
            t0 = time.perf_counter()
            w.plug_view.set_plug_mesh(mesh)
            _settle(app)
            loads.append(time.perf_counter() - t0)
            faces = len(w.plug_view.mesh.faces)
            w.doc.undo_stack.undo()
            _settle(app)
        rows.append((f"load a {faces}-triangle plug mesh",
                     f"{1000 * statistics.median(loads):.0f} ms median"))
    w.doc.undo_stack.clear()
    w.doc.undo_stack.setClean()
    w.close()

    import vtkmodules.vtkRenderingCore  # noqa: F401 - the GL info below needs a window

    print(f"CableGrasp GUI bench: {Path(args.scenario).name}, window {args.size}, "
          f"QT_QPA_PLATFORM={os.environ.get('QT_QPA_PLATFORM', '(default)')}")
    wid = max(len(a) for a, _ in rows)
    for a, b in rows:
        print(f"  {a:<{wid}}  {b}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
