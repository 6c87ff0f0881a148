"""The open study: the current scenario, its undo stack, its file and the autosave.

The scenario dataclasses are frozen, so every edit replaces the whole scenario (built
with :func:`dataclasses.replace`); the undo stack holds (before, after) snapshots.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
from pathlib import Path

from PySide6.QtCore import QObject, QStandardPaths, QTimer, Signal
from PySide6.QtGui import QUndoCommand, QUndoStack

from solver.scenario import Scenario, atomic_write, dumps_scenario, load_scenario, save_scenario
from solver.validation import resolve_mesh_defaults

AUTOSAVE_INTERVAL_MS = 60_000
AUTOSAVE_ENV = "CABLEGRASP_AUTOSAVE_DIR"  # overrides the autosave folder (tests, kiosks)


def autosave_dir() -> Path:
    """Folder of autosave files: $CABLEGRASP_AUTOSAVE_DIR, else QStandardPaths
    AppDataLocation / autosave."""
    if os.environ.get(AUTOSAVE_ENV):
        return Path(os.environ[AUTOSAVE_ENV])
    base = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.AppDataLocation)
    if not base:
        base = str(Path.home() / ".local" / "share" / "cablegrasp")
    return Path(base) / "autosave"


class ReplaceScenario(QUndoCommand):
    """One edit: replace the document's scenario by another snapshot."""

    def __init__(self, doc: ScenarioDocument, before: Scenario, after: Scenario,
                 text: str) -> None:
        super().__init__(text)
        self.doc = doc
        self.before = before
        self.after = after

    def redo(self) -> None:
        self.doc._set(self.after)

    def undo(self) -> None:
        self.doc._set(self.before)


class ScenarioDocument(QObject):
    """Scenario + file path + undo stack + periodic autosave.

    Signals: ``changed(Scenario)`` after every edit, undo, redo or load;
    ``path_changed(str)`` when the file changes; ``dirty_changed(bool)``.
    """

    changed = Signal(object)
    path_changed = Signal(str)
    dirty_changed = Signal(bool)

    def __init__(self, scenario: Scenario | None = None, parent: QObject | None = None,
                 autosave_ms: int = AUTOSAVE_INTERVAL_MS) -> None:
        super().__init__(parent)
        self.scenario: Scenario | None = scenario
        self.path: Path | None = scenario.path if scenario is not None else None
        #: the unit the user typed per TOML key path ("cables[0].length" → "mm"): the
        #: file spells those values in it (solver.scenario.save_scenario ``units``)
        self.typed_units: dict[str, str] = {}
        self.undo_stack = QUndoStack(self)
        self.undo_stack.cleanChanged.connect(self._clean_changed)
        self._autosaved_index = 0
        self._session = f"{int(time.time())}-{id(self):x}"
        self.timer = QTimer(self)
        self.timer.setInterval(autosave_ms)
        self.timer.timeout.connect(self.autosave)
        self.timer.start()

    def _clean_changed(self, clean: bool) -> None:
        self.dirty_changed.emit(not clean)

    # ------------------------------------------------------------------ edits
    def apply(self, scenario: Scenario, text: str) -> None:
        """Replace the scenario by ``scenario`` as one undoable edit named ``text``."""
        if self.scenario is None or scenario == self.scenario:
            if self.scenario is None:
                self._set(scenario)
            return
        self.undo_stack.push(ReplaceScenario(self, self.scenario, scenario, text))

    def note_units(self, units: dict[str, str | None]) -> None:
        """Remember the units typed per key path (None: a bare SI number was typed)."""
        for key, unit in units.items():
            if unit:
                self.typed_units[key] = unit
            else:
                self.typed_units.pop(key, None)

    def _set(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.changed.emit(scenario)

    @property
    def dirty(self) -> bool:
        return not self.undo_stack.isClean()

    # ------------------------------------------------------------------ files
    def open(self, path: str | Path) -> Scenario:
        """Load a scenario file (raises solver.errors.InputError); clears the undo stack."""
        sc = resolve_mesh_defaults(load_scenario(path))
        self.load(sc, Path(path).resolve())
        return sc

    def load(self, scenario: Scenario, path: Path | None) -> None:
        """Make ``scenario`` the document (e.g. a recovered autosave), not undoable."""
        self.undo_stack.clear()
        self.typed_units = {}
        self.path = path
        self._set(scenario)
        self.undo_stack.setClean()
        self.path_changed.emit(str(path) if path else "")
        self.dirty_changed.emit(False)

    def save(self, path: str | Path | None = None) -> Path:
        """Save atomically (previous file kept as .bak); returns the path written."""
        if self.scenario is None:
            raise RuntimeError("no scenario to save")
        target = Path(path).resolve() if path is not None else self.path
        if target is None:
            raise RuntimeError("no file name: use save as")
        written = save_scenario(self.scenario, target, units=self.typed_units)
        self.discard_autosave()  # under the old name: Save As must not leave it behind
        if written != self.path:
            self.path = written
            self.path_changed.emit(str(written))
        self.scenario = dataclasses.replace(self.scenario, path=written)
        self.undo_stack.setClean()
        self.discard_autosave()
        return written

    # ------------------------------------------------------------------ autosave
    def autosave_path(self) -> Path:
        key = str(self.path) if self.path else self._session
        digest = hashlib.sha1(key.encode("utf-8")).hexdigest()[:12]
        return autosave_dir() / f"autosave-{digest}.toml"

    def autosave(self) -> Path | None:
        """Write the scenario to the autosave file if it has unsaved changes."""
        if self.scenario is None or not self.dirty:
            return None
        if self.undo_stack.index() == self._autosaved_index and self.autosave_path().exists():
            return self.autosave_path()
        target = self.autosave_path()
        text = dumps_scenario(self.scenario, target.parent, self.typed_units)
        atomic_write(target, text.encode("utf-8"))
        meta = {"original": str(self.path) if self.path else None, "time": time.time(),
                "name": self.scenario.name}
        atomic_write(target.with_suffix(".json"), json.dumps(meta).encode("utf-8"))
        self._autosaved_index = self.undo_stack.index()
        return target

    def discard_autosave(self) -> None:
        p = self.autosave_path()
        p.unlink(missing_ok=True)
        p.with_suffix(".json").unlink(missing_ok=True)


def pending_recoveries() -> list[tuple[Path, dict]]:
    """Autosave files left behind by a session that did not end cleanly."""
    d = autosave_dir()
    out = []
    if d.is_dir():
        for f in sorted(d.glob("autosave-*.toml")):
            meta_file = f.with_suffix(".json")
            try:
                meta = json.loads(meta_file.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                meta = {}
            out.append((f, meta))
    return out


def remove_recovery(path: Path) -> None:
    path.unlink(missing_ok=True)
    path.with_suffix(".json").unlink(missing_ok=True)
