"""`python -m solver run` with a [selection] block: recommendation lines, selection.csv,
report page 1; bad selection inputs exit 2 with one line naming file, key and reason."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest
from openpyxl import load_workbook
from selection_cases import CATALOGUE, flat_jaw_files

from solver.selection import SELECTION_CSV_HEADER

PLUG = 'permissible_pressure = "0.9 MPa"'


def _run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "solver", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_run_writes_selection_and_prints_the_recommendation(tmp_path):
    scen = flat_jaw_files(tmp_path / "case", plug_keys=PLUG)
    out = tmp_path / "out"
    p = _run("run", scen, "--out", out, "--quiet")
    assert p.returncode == 0, p.stderr
    assert ("Buy Test GOOD (T-5) for cable X, gripper a, surface pair SP1: needs 30.0 N per "
            "jaw (×2 = 60.0 N), has 100.0 N; limiting margin: Mx 25 %") in p.stdout
    with open(out / "selection.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == SELECTION_CSV_HEADER
    by_model = {r[3]: dict(zip(rows[0], r, strict=True)) for r in rows[1:]}
    assert by_model["Test SOFTGUIDE"]["limiting"] == "Mx 0.75 N*m > 0.5 N*m"
    assert by_model["Test GOOD"]["recommended"] == "yes"
    assert [r["recommended"] for r in by_model.values()].count("yes") == 1
    doc = json.loads((out / "results.json").read_text(encoding="utf-8"))["selection"]
    (rec,) = doc["recommendations"]
    assert rec["model"] == "Test GOOD" and rec["surface_pair"] == "SP1"
    assert rec["line"].startswith("Buy Test GOOD (T-5) for cable X")
    assert len(doc["candidates"]) == 6 and doc["illustrative_catalogue"] is True
    ws = load_workbook(out / "report.xlsx").worksheets[0]
    assert ws["A2"].value.startswith("Buy Test GOOD (T-5) for cable X, gripper a")
    texts = [c.value for c in ws["A"] if isinstance(c.value, str)]
    assert any("ILLUSTRATIVE" in t for t in texts)          # the catalogue says so


BAD = [
    # (what, scenario edits, expected file suffix, key path, words of the reason)
    ("approach along the explicit grasp axis",
     {"pair_keys": 'approach = [1, 0, 0]\nfinger_length = "50 mm"'},
     "flat.toml", "plugs[0].surface_pairs[0].approach", "perpendicular"),
    ("negative finger length",
     {"pair_keys": 'approach = [0, 0, 1]\nfinger_length = "-5 mm"'},
     "flat.toml", "plugs[0].surface_pairs[0].finger_length", "outside the physical range"),
    ("missing catalogue",
     {"selection": 'catalogue = "no_such_grippers.toml"'},
     "flat.toml", "selection.catalogue", "not found"),
    ("friction lower bound above the study's friction",
     {"selection": 'catalogue = "grippers.toml"\nfriction_min = 0.6'},
     "flat.toml", "selection.friction_min", "above settings.friction"),
    ("model without grip force",
     {"catalogue": CATALOGUE.replace('grip_force = "50 N"\n', "", 1)},
     "grippers.toml", "models[0].grip_force", "missing"),
]


@pytest.mark.parametrize("what,edits,file,key,reason", BAD, ids=[b[0] for b in BAD])
def test_bad_selection_input_exits_2(tmp_path, what, edits, file, key, reason):
    scen = flat_jaw_files(tmp_path / "case", **edits)
    p = _run("run", scen, "--out", tmp_path / "out", "--quiet")
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert file in lines[0] and key in lines[0] and reason in lines[0].lower(), lines[0]
    assert not (tmp_path / "out" / "selection.csv").exists()


def test_approach_against_a_derived_grasp_axis_exits_2(tmp_path):
    """Without an explicit grasp_axis the axis comes from the patches: the selection checks
    the approach against it (after the contact models exist)."""
    scen = flat_jaw_files(tmp_path / "case",
                          pair_keys='approach = [1, 0, 0.001]\nfinger_length = "50 mm"')
    scen.write_text(scen.read_text().replace("grasp_axis = [1, 0, 0]\n", ""))
    p = _run("run", scen, "--out", tmp_path / "out", "--quiet")
    assert p.returncode == 2, (p.stdout, p.stderr)
    line = p.stderr.strip()
    assert "flat.toml" in line and "plugs[0].surface_pairs[0].approach" in line
    assert "perpendicular" in line


def test_check_reads_the_catalogue(tmp_path):
    good = _run("check", flat_jaw_files(tmp_path / "ok"))
    assert good.returncode == 0 and "Selection: 6 gripper models from grippers.toml" in \
        good.stdout
    bad = flat_jaw_files(tmp_path / "bad", catalogue=CATALOGUE.replace('mass = "0.3 kg"\n',
                                                                       "", 1))
    p = _run("check", bad)
    assert p.returncode == 2
    assert "grippers.toml: models[2].mass: missing required key" in p.stderr
