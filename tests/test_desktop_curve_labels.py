"""The label of the circled governing maximum stays inside its panel at every window
width (at 1024 x 640 it used to run off the left of the panel into the y axis), and a
value outside the model's validity says why in a few words."""

from __future__ import annotations

import dataclasses
import os

import pytest

os.environ.setdefault("QT_API", "pyside6")
pytest.importorskip("pyvistaqt")

from desktop_helpers import write_small_scenario  # noqa: E402

pytestmark = pytest.mark.gui


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    from solver import load_scenario, run_study

    path = write_small_scenario(tmp_path_factory.mktemp("labels") / "study")
    return run_study(load_scenario(path))


def _label_and_panel(view):
    from desktop.results_view import MAX_LABEL_GID

    view.canvas.draw()
    renderer = view.canvas.get_renderer()
    out = []
    for ax in view.figure.axes:
        labels = [t for t in ax.texts if t.get_gid() == MAX_LABEL_GID]
        assert len(labels) == 1, "one governing-maximum label per panel"
        out.append((labels[0].get_window_extent(renderer), ax.get_window_extent(renderer)))
    return out


#: a status outside the model's validity, as the rod reports it (docs/rod.md, "Flags")
FLAGGED = ("WP 3: bifurcation at WP 3: branch chosen by the symmetry rule (mid-span "
           "towards +d1, else +d2, of clamp A)")


def _flagged(summaries):
    return [dataclasses.replace(s, status=FLAGGED) for s in summaries]


@pytest.mark.parametrize("valid", [True, False])
@pytest.mark.parametrize("width", [330, 420, 700, 1400])
def test_maximum_label_inside_its_panel(qtbot, study, width, valid):
    from desktop.results_view import ResultsView

    view = ResultsView()
    qtbot.addWidget(view)
    view.resize(width, 360)
    view.show()
    qtbot.waitExposed(view)
    view.set_result(study)
    if not valid:  # the same curves with the maximum outside the model's validity
        view.summaries = _flagged(view.summaries)
        view.draw_curves()
    boxes = _label_and_panel(view)
    assert boxes
    for label, panel in boxes:
        assert label.width < panel.width, "the label fits the panel at all"
        assert panel.x0 - 0.5 <= label.x0 and label.x1 <= panel.x1 + 0.5, (width, label, panel)
        assert panel.y0 <= label.y0 and label.y1 <= panel.y1 + 0.5


def test_invalid_maximum_label_names_the_reason(study):
    from desktop.results_view import max_label_text
    from solver.governing import pair_summaries

    s = next(x for x in _flagged(pair_summaries(study)) if x.gripper == "a")
    assert not s.valid
    assert max_label_text(s, narrow=False).endswith("(SP1) [WP 3: bifurcation]")
    assert max_label_text(s, narrow=True).endswith("(SP1)\n[bifurcation]")
