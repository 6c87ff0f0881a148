import subprocess
import sys
from pathlib import Path

import pytest

from solver import __version__
from solver.cli import main

ROOT = Path(__file__).resolve().parent.parent


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "solver", *args], capture_output=True,
                          text=True, cwd=ROOT, timeout=300)


def test_help_and_version():
    r = run_cli("--help")
    assert r.returncode == 0 and "check" in r.stdout and "run" in r.stdout
    r = run_cli("--version")
    assert r.returncode == 0 and __version__ in r.stdout


def test_check_prints_summary(scenario_dir, capsys):
    assert main(["check", str(scenario_dir / "study.toml")]) == 0
    out = capsys.readouterr().out
    for text in ("box plug", "surface pair SP1", "cable 1", "HV-50-Cu", "EI1 = 0.5 N*m^2",
                 "automatic, 15 waypoints", "explicit, 2 waypoints",
                 "cable wrenches from table wrenches.csv",
                 "OK: scenario is valid"):
        assert text in out, text


@pytest.mark.parametrize("old,new,field", [
    ('EI1 = "0.4 N*m^2"', 'EI1 = "3 N"', "cables[1].EI1"),
    ('jaw_b = "sp1_b.stl"', 'jaw_b = "missing.stl"', "plugs[0].surface_pairs[0].jaw_b"),
    ("friction = 0.5", "fricton = 0.5", "settings.fricton"),
    ('name = "test study"', 'name = "test study', "line 2"),
])
def test_bad_input_exit_2_one_line(scenario_dir, old, new, field):
    p = scenario_dir / "study.toml"
    p.write_text(p.read_text().replace(old, new, 1))
    r = run_cli("check", str(p))
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert str(p) in lines[0] and field in lines[0]
    assert "Traceback" not in r.stderr


def test_no_qt_imported_by_solver(scenario_dir):
    code = ("import sys, solver.cli, solver.study, solver.report, solver.plots;"
            "solver.cli.main(['check', sys.argv[1]]);"
            "bad=[m for m in sys.modules if m.startswith(('PySide6','PyQt','pyvistaqt','qtpy'))];"
            "print('QT', bad)")
    r = subprocess.run([sys.executable, "-c", code, str(scenario_dir / "study.toml")],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert "QT []" in r.stdout, r.stdout + r.stderr
