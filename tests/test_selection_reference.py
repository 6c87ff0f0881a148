"""The battery-modules reference study with a [selection] block (issue 12, "done when").

Slow (the whole reference study plus the selection: about a minute alone), so skipped
unless asked for::

    CABLEGRASP_SLOW=1 python -m pytest -m slow tests/test_selection_reference.py -v
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest
from openpyxl import load_workbook

from solver.selection import SELECTION_CSV_HEADER

SAMPLE = (Path(__file__).resolve().parent.parent / "samples" / "battery_modules"
          / "battery_modules_selection.toml")

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(os.environ.get("CABLEGRASP_SLOW") != "1",
                                 reason="slow: set CABLEGRASP_SLOW=1")]


def test_reference_study_recommends_per_gripper_end(tmp_path):
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "solver", "run", str(SAMPLE), "--out",
                        str(out), "--quiet"], capture_output=True, text=True, timeout=1800)
    assert p.returncode == 0, p.stderr
    ends = [(c, g) for c in ("cable 1", "cable 2", "cable 3") for g in "ab"]
    lines = [ln for ln in p.stdout.splitlines()
             if ln.startswith(("Buy ", "No catalogue model for "))]
    assert len(lines) == len(ends)
    for (cable, g), line in zip(ends, lines, strict=True):
        assert f"for {cable}, gripper {g}" in line
    with open(out / "selection.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == SELECTION_CSV_HEADER
    assert len(rows) == 3 * 2 * 4 * 7                 # cables × ends × pairs × models
    for cable, g in ends:
        mine = [r for r in rows if (r["cable"], r["gripper"]) == (cable, g)]
        rec = [r for r in mine if r["recommended"] == "yes"]
        line = lines[ends.index((cable, g))]
        if line.startswith("Buy "):
            (r,) = rec
            assert r["passes"] == "yes" and f"surface pair {r['surface_pair']}" in line
            assert r["model"] in line and float(r["design_force_N"]) <= float(
                r["grip_force_N"])
            # nothing lighter passes
            lighter = [x for x in mine if x["passes"] == "yes"]
            assert all(float(x["grip_force_N"]) >= float(r["grip_force_N"]) or
                       x["model"] == r["model"] for x in lighter)
        else:
            assert rec == [] and all(r["limiting"] for r in mine)
    ws = load_workbook(out / "report.xlsx").worksheets[0]
    page1 = [ws.cell(r, 1).value for r in range(2, 2 + len(ends))]
    assert page1 == lines
