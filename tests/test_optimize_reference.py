"""Issue 14's goals on the reference study (slow: about 2 min on 2 free cores).

Skipped unless ``CABLEGRASP_SLOW=1``:
``CABLEGRASP_SLOW=1 python3 -m pytest -q tests/test_optimize_reference.py``.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from collections import defaultdict

import pytest

from tests.conftest import ROOT

SAMPLES = ROOT / "samples" / "battery_modules"


def _table(path):
    """{(cable, gripper, pair): {waypoint label: force}} from a grasp_forces.csv."""
    out: dict = defaultdict(dict)
    for r in csv.DictReader(path.open()):
        if r["required_force_N"]:
            out[(r["cable"], r["gripper"], r["surface_pair"])][r["waypoint"]] = \
                float(r["required_force_N"])
    return out


def _peak(curve: dict) -> float:
    return max(v for k, v in curve.items() if k.isdigit())


@pytest.mark.slow
@pytest.mark.skipif(os.environ.get("CABLEGRASP_SLOW") != "1", reason="set CABLEGRASP_SLOW=1")
def test_reference_goals(tmp_path):
    run = [sys.executable, "-m", "solver"]
    for name, out in (("battery_modules_cu.toml", "straight"),
                      ("battery_modules_adapted.toml", "adapted")):
        subprocess.run([*run, "run", str(SAMPLES / name), "--out", str(tmp_path / out),
                        "--quiet"], check=True, cwd=ROOT, capture_output=True)
    p = subprocess.run([*run, "optimize", str(SAMPLES / "battery_modules_cu.toml"), "--out",
                        str(tmp_path / "opt"), "--workers", "2", "--quiet"], cwd=ROOT,
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    straight, adapted = _table(tmp_path / "straight" / "grasp_forces.csv"), \
        _table(tmp_path / "adapted" / "grasp_forces.csv")
    opt = _table(tmp_path / "opt" / "grasp_forces.csv")
    assert set(opt) == set(straight)
    for key, curve in opt.items():
        bound = max(1.25 * curve["15"], 0.5 * _peak(straight[key]))
        assert _peak(curve) <= bound, (key, _peak(curve), bound)
    for key in (k for k in opt if k[0] == "cable 1"):
        assert _peak(opt[key]) < _peak(adapted[key])
    # a plain run of the optimised scenario reproduces the reported forces
    subprocess.run([*run, "run", str(tmp_path / "opt" / "optimized.toml"), "--out",
                    str(tmp_path / "rerun"), "--quiet"], check=True, cwd=ROOT,
                   capture_output=True)
    rerun = _table(tmp_path / "rerun" / "grasp_forces.csv")
    for key, curve in opt.items():
        for wp, v in curve.items():
            assert rerun[key][wp] == pytest.approx(v, rel=1e-9, abs=1e-6)
