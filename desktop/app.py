"""Entry point: ``python -m desktop [SCENARIO] [--run] [--screenshot FILE.png]``."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("QT_API", "pyside6")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="cablegrasp", description="CableGrasp desktop application")
    p.add_argument("scenario", nargs="?", help="scenario file (*.toml) to open")
    p.add_argument("--run", action="store_true", help="run the study after opening")
    p.add_argument("--screenshot", metavar="FILE.png",
                   help="render the window (after --run: with results), save it and quit")
    p.add_argument("--waypoint", type=int, default=None,
                   help="waypoint shown in the 3-D scene (default: the last)")
    p.add_argument("--size", default="1600x1000", help="window size for --screenshot")
    p.add_argument("--no-recovery", action="store_true",
                   help="do not offer autosaved scenarios for recovery")
    return p.parse_args(argv)


def offer_recovery(window) -> None:
    """Offer the autosave files of a crashed session; recovered edits stay unsaved."""
    from PySide6.QtWidgets import QMessageBox

    from desktop.document import pending_recoveries, remove_recovery
    from solver.errors import InputError
    from solver.scenario import load_scenario
    from solver.validation import resolve_mesh_defaults

    for path, meta in pending_recoveries():
        orig = meta.get("original") or "an unsaved scenario"
        r = QMessageBox.question(window, "Recover unsaved changes",
                                 f"CableGrasp did not close cleanly. Recover the autosaved "
                                 f"changes of {orig}?",
                                 QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No)
        if r == QMessageBox.StandardButton.Yes:
            try:
                sc = resolve_mesh_defaults(load_scenario(path))
            except InputError as exc:
                window.show_message(f"recovery failed: {exc.one_line()}", error=True)
                remove_recovery(path)
                continue
            target = Path(orig) if meta.get("original") else None
            window.doc.load(sc, target)
            window.doc.undo_stack.resetClean()  # recovered edits count as unsaved
            remove_recovery(path)
            return
        remove_recovery(path)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    if args.screenshot and not os.environ.get("QT_QPA_PLATFORM") and not os.environ.get(
            "DISPLAY"):
        os.environ["QT_QPA_PLATFORM"] = "offscreen"
    from PySide6.QtCore import QTimer
    from PySide6.QtWidgets import QApplication

    from desktop.document import ScenarioDocument
    from desktop.main_window import MainWindow

    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setOrganizationName("CableGrasp")
    app.setApplicationName("CableGrasp")
    scripted = bool(args.screenshot)
    window = MainWindow(ScenarioDocument(), ask=not scripted)
    if scripted:
        w, h = (int(v) for v in args.size.lower().split("x"))
        window.resize(w, h)
    window.show()
    if not scripted and not args.no_recovery:
        offer_recovery(window)
    if args.scenario and not window.open_file(args.scenario):
        if scripted:
            print(window.status.text(), file=sys.stderr)
            return 2
    status = {"code": 0}

    def shoot() -> None:
        if args.waypoint is not None:
            window.scene.set_waypoint(args.waypoint)
        elif window.result is not None:
            window.scene.set_waypoint(window.scene.slider.maximum())
        for _ in range(5):
            app.processEvents()
        pm = window.grab_with_gl()
        out = Path(args.screenshot)
        out.parent.mkdir(parents=True, exist_ok=True)
        if not pm.save(str(out)):
            print(f"cannot write {out}", file=sys.stderr)
            status["code"] = 1
        else:
            print(f"wrote {out}")
        window.close()
        app.quit()

    def failed(msg: str) -> None:
        print(msg.splitlines()[0], file=sys.stderr)
        status["code"] = 1
        if scripted:
            shoot()

    if args.run:
        window.study_failed.connect(failed)
        if scripted:
            window.study_finished.connect(lambda _r: QTimer.singleShot(300, shoot))
        QTimer.singleShot(200, window.run_study)
    elif scripted:
        QTimer.singleShot(500, shoot)
    code = app.exec()
    return status["code"] or code
