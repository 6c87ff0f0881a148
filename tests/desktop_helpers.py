"""Helpers of the desktop tests: a small, quick scenario folder; the main window on a
scenario."""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path

import pytest

# how long a test waits for a study run in the window: on a fresh installation the first
# run also compiles the numba kernels (over a minute of CPU on a busy 2-core machine)
STUDY_TIMEOUT_MS = 300_000

SMALL_SCENARIO = """\
schema = "cablegrasp.scenario/1"
name = "desktop test"

[settings]
waypoints = 4
elements = 20
gravity = ["0 m/s^2", "0 m/s^2", "-9.81 m/s^2"]
friction = 0.5
pressure = "uniform"
twists = 300
ls_vertices = 40

[[plugs]]
name = "box plug"
mesh = "plug.stl"
mesh_unit = "mm"
cci = { position = ["0 mm", "0 mm", "-50 mm"], rpy = ["180 deg", "0 deg", "0 deg"] }

[[plugs.surface_pairs]]
name = "SP1"
jaw_a = "sp1_a.stl"
jaw_b = "sp1_b.stl"

[[cables]]
name = "cable 1"
type = "HV-50-Cu"
length = "0.30 m"
plug_a = "box plug"
plug_b = "box plug"

[cables.end_a]
supply = { position = ["0.40 m", "0 m", "0.02 m"], rpy = ["0 deg", "90 deg", "0 deg"] }
mating = { position = ["0.41 m", "0.1 m", "0.15 m"], rpy = ["0 deg", "90 deg", "0 deg"] }
removal_height = "60 mm"
pre_pose_distance = "30 mm"

[cables.end_b]
supply = { position = ["0 m", "0 m", "0.02 m"], rpy = ["0 deg", "90 deg", "180 deg"] }
mating = { position = ["0.02 m", "0.1 m", "0.15 m"], rpy = ["0 deg", "90 deg", "180 deg"] }
"""


def write_small_scenario(folder: Path) -> Path:
    """Box plug (30 × 20 × 50 mm, 12 faces), one patch-file pair, one automatic cable
    with 4 waypoints and 20 elements (solves in a few seconds)."""
    import trimesh

    folder.mkdir(parents=True, exist_ok=True)
    box = trimesh.creation.box(extents=(30.0, 20.0, 50.0))
    box.apply_translation([0, 0, -25.0])
    box.export(folder / "plug.stl")
    box = trimesh.load(folder / "plug.stl")
    n = box.face_normals
    box.submesh([n[:, 0] > 0.99], append=True).export(folder / "sp1_a.stl")
    box.submesh([n[:, 0] < -0.99], append=True).export(folder / "sp1_b.stl")
    path = folder / "study.toml"
    path.write_text(SMALL_SCENARIO, encoding="utf-8")
    return path


def has_display() -> bool:
    """True when Qt renders OpenGL for real (xcb on an X server such as Xvfb)."""
    platform = os.environ.get("QT_QPA_PLATFORM", "")
    return bool(os.environ.get("DISPLAY")) and platform in ("", "xcb")


needs_display = pytest.mark.skipif(not has_display(), reason="needs an X server (Xvfb) and "
                                   "the xcb platform for the OpenGL view")


def filleted_prism(half_x: float = 12.0, half_y: float = 7.0, height: float = 50.0,
                   radius: float = 3.0, segments: int = 8, max_edge: float | None = None):
    """A plug-like body (mm): a rounded rectangle (fillets of ``segments`` facets per 90°)
    extruded from z = -height to 0, optionally subdivided to ``max_edge``. Flat walls,
    flat caps, finely faceted fillets — what a CAD export of a connector looks like."""
    import numpy as np
    import trimesh

    ring = []
    for cx, cy, a0 in ((half_x - radius, half_y - radius, 0.0),
                       (-half_x + radius, half_y - radius, 90.0),
                       (-half_x + radius, -half_y + radius, 180.0),
                       (half_x - radius, -half_y + radius, 270.0)):
        for k in range(segments + 1):
            a = np.radians(a0 + 90.0 * k / segments)
            ring.append((cx + radius * np.cos(a), cy + radius * np.sin(a)))
    ring = np.array(ring)
    m = len(ring)
    verts = np.vstack([np.c_[ring, np.full(m, -height)], np.c_[ring, np.zeros(m)],
                       [[0.0, 0.0, -height], [0.0, 0.0, 0.0]]])
    faces = []
    for i in range(m):
        j = (i + 1) % m
        faces += [[i, j, m + j], [i, m + j, m + i]]  # wall (outward: ring is CCW)
        faces += [[2 * m, j, i], [2 * m + 1, m + i, m + j]]  # bottom (-z), top (+z)
    body = trimesh.Trimesh(verts, np.array(faces), process=True)
    if max_edge is not None:
        v, f = trimesh.remesh.subdivide_to_size(body.vertices, body.faces, max_edge=max_edge)
        body = trimesh.Trimesh(v, f, process=True)
    return body


def when_open(get_dialog, action, *, every_ms: int = 20, tries: int = 500) -> None:
    """Run ``action(dialog)`` as soon as ``get_dialog()`` returns the (modal) dialog a
    call is about to open — from the dialog's own event loop, as a user would."""
    from PySide6.QtCore import QTimer

    def attempt(n: int = 0) -> None:
        dlg = get_dialog()
        if dlg is not None and dlg.isVisible():
            action(dlg)
        elif n < tries:
            QTimer.singleShot(every_ms, lambda: attempt(n + 1))

    QTimer.singleShot(0, attempt)


@contextmanager
def open_main_window(qtbot, tmp_path: Path, monkeypatch, scenario: Path, *,
                     active: bool = False):
    """The main window shown at 1400 x 900 with ``scenario`` open, the user's data and
    autosave folders below ``tmp_path`` (Qt's test mode). ``active``: wait until it is the
    active window (so that keyboard shortcuts reach it). On leaving: the study cancelled,
    its threads drained, the autosave discarded."""
    from PySide6.QtCore import QStandardPaths

    from desktop.document import ScenarioDocument
    from desktop.main_window import MainWindow

    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("CABLEGRASP_AUTOSAVE_DIR", str(tmp_path / "autosave"))
    QStandardPaths.setTestModeEnabled(True)
    w = MainWindow(ScenarioDocument(), ask=False)
    qtbot.addWidget(w)
    w.resize(1400, 900)
    w.show()
    assert w.open_file(scenario), w.status.text()
    if active:
        w.activateWindow()
        qtbot.waitUntil(w.isActiveWindow)
    try:
        yield w
    finally:
        w.cancel_study()
        for t in list(w._draining):
            t.wait(60_000)
        w.doc.discard_autosave()
