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


# ---------------------------------------------------------------------------------------
# Issue 15: each silent-wrong case now sees a warning or a refusal
def _edit(p: Path, old: str, new: str) -> Path:
    text = p.read_text()
    assert old in text, old
    p.write_text(text.replace(old, new, 1))
    return p


def _check_output(p: Path, capsys) -> tuple[int, str, str]:
    code = main(["check", str(p)])
    out, err = capsys.readouterr()
    return code, out, err


def test_cable_too_short_is_warned_by_check_and_marked_by_run(scenario_dir, capsys,
                                                             tmp_path):
    p = _edit(scenario_dir / "study.toml", 'length = "0.30 m"', 'length = "0.05 m"')
    code, out, _ = _check_output(p, capsys)
    assert code == 0
    assert "cables[0] 'cable 1'" in out and "more than the cable length 0.05 m" in out
    # run: CCIs held 0.3 m apart on a 0.295 m cable (strain 1.7 %): marked, not hidden
    p = tmp_path / "short.toml"
    p.write_text(SHORT_CABLE.replace("PLUG", (scenario_dir / "plug.stl").as_posix())
                 .replace("JAW", (scenario_dir / "sp1").as_posix()))
    code = main(["run", str(p), "--out", str(tmp_path / "out"), "--quiet"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "cable 'short': WP 1–2: overstretched" in out, out
    assert "[INVALID: WP 3*: overstretched]" in out, out
    assert "recommended: SP1  (rests on WP 3*: overstretched" in out, out


SHORT_CABLE = """
schema = "cablegrasp.scenario/1"
name = "short cable"
[settings]
elements = 6
gravity = ["0 m/s^2", "0 m/s^2", "0 m/s^2"]
[[plugs]]
name = "p"
mesh = "PLUG"
mesh_unit = "mm"
cci = { position = ["0 mm", "0 mm", "-50 mm"], rpy = ["180 deg", "0 deg", "0 deg"] }
[[plugs.surface_pairs]]
name = "SP1"
jaw_a = "JAW_a.stl"
jaw_b = "JAW_b.stl"
[[cables]]
name = "short"
type = "HV-50-Cu"
length = "0.295 m"
plug_a = "p"
[[cables.waypoints]]
end_a = { position = [0, 0, 0.1], rpy = ["180 deg", "0 deg", "0 deg"] }
end_b = { position = [0, 0, 0.45], rpy = ["180 deg", "0 deg", "0 deg"] }
[[cables.waypoints]]
end_a = { position = [0, 0, 0.1], rpy = ["180 deg", "0 deg", "0 deg"] }
end_b = { position = [0, 0, 0.45], rpy = ["180 deg", "0 deg", "0 deg"] }
"""


@pytest.mark.parametrize("old,new,field,reason", [
    ('delay = "0.08 s"', 'delay = "1e6 s"', "cables[0].delays[0].delay", "physical range"),
    ("friction = 0.5", "friction = 1e300", "settings.friction", "physical range"),
    ('"-75 N"', '"1e307 N"', "settings.mating_wrench[2]", "physical range"),
    ('mesh_unit = "mm"', 'mesh_unit = ""', "plugs[0].mesh_unit", "empty unit"),
])
def test_silent_wrong_inputs_are_refused(scenario_dir, capsys, old, new, field, reason):
    code, _, err = _check_output(_edit(scenario_dir / "study.toml", old, new), capsys)
    assert code == 2 and field in err and reason in err and err.count("\n") == 1, err


def test_wrench_table_1e307_is_refused(scenario_dir, capsys):
    t = scenario_dir / "wrenches.csv"
    t.write_text(t.read_text().replace("2,a,1,2,3", "2,a,1e307,2,3"))
    code, _, err = _check_output(scenario_dir / "study.toml", capsys)
    assert code == 2 and "wrenches.csv" in err and "line 4" in err and "Fx_N" in err, err


def test_mesh_unit_m_on_a_mm_mesh_is_warned_and_size_printed(scenario_dir, capsys):
    code, out, _ = _check_output(scenario_dir / "study.toml", capsys)
    assert code == 0 and "plug 'box plug': 12 triangles, 30 × 20 × 50 mm" in out
    p = _edit(scenario_dir / "study.toml", 'mesh_unit = "mm"', 'mesh_unit = "m"')
    _edit(p, '["0 mm", "0 mm", "-50 mm"]', '["0 mm", "0 mm", "-50 m"]')
    code, out, _ = _check_output(p, capsys)
    assert code == 0
    assert "3e+04 × 2e+04 × 5e+04 mm" in out and "implausible for a connector plug" in out


def test_non_normalised_quaternion_is_warned(scenario_dir, capsys):
    p = _edit(scenario_dir / "study.toml", "quat_wxyz = [0.7071067811865476, 0, "
              "-0.7071067811865476, 0]", "quat_wxyz = [1, 0, -1, 0]")
    code, out, _ = _check_output(p, capsys)
    assert code == 0
    assert "cables[0].end_b.supply.quat_wxyz: |q| = 1.41421356 is not 1" in out


def test_check_prints_the_work_estimate(scenario_dir, capsys):
    code, out, _ = _check_output(scenario_dir / "study.toml", capsys)
    assert code == 0 and "estimated run: ~" in out and "memory" in out


def test_step_errors_come_without_opencascades_own_output(capfd):
    case = ROOT / "tests" / "bad_inputs" / "cases" / "plug_mesh_bad_step.toml"
    assert main(["check", str(case)]) == 2
    out, err = capfd.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "bad.step" in lines[0], err


def test_bom_accepted_and_null_byte_path_refused(scenario_dir, capsys):
    p = scenario_dir / "study.toml"
    p.write_bytes(b"\xef\xbb\xbf" + p.read_bytes())
    assert main(["check", str(p)]) == 0
    capsys.readouterr()
    assert main(["check", str(p) + "\0x"]) == 2
    assert "null byte" in capsys.readouterr().err


def test_check_does_not_load_a_large_binary_stl(scenario_dir, capsys, monkeypatch):
    import numpy as np

    import solver.contact
    from solver.validation import LARGE_MESH_TRIANGLES

    n = LARGE_MESH_TRIANGLES + 1
    rec = np.zeros(n, dtype=[("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    rng = np.random.default_rng(0)
    rec["v"] = rng.uniform([-15, -10, -50], [15, 10, 0], size=(n, 3, 3))
    big = scenario_dir / "big.stl"
    with open(big, "wb") as fh:
        fh.write(b"big".ljust(80) + np.uint32(n).tobytes() + rec.tobytes())
    p = _edit(scenario_dir / "study.toml", 'mesh = "plug.stl"', 'mesh = "big.stl"')
    text = p.read_text()
    start = text.index('[[plugs.surface_pairs]]\nname = "SP2"')
    p.write_text(text[:start] + text[text.index("[[cables]]"):])  # no face-index pair
    real = solver.contact.load_mesh

    def refuse_big(path, *a, **k):
        assert Path(path).name != "big.stl", "check loaded the large plug mesh"
        return real(path, *a, **k)

    monkeypatch.setattr(solver.contact, "load_mesh", refuse_big)
    code, out, err = _check_output(p, capsys)
    assert code == 0, err
    assert f"plug 'box plug': {n} triangles" in out
    assert "check reads only its size" in out


def test_solve_error_exits_1_with_one_line_naming_cable_and_waypoint(monkeypatch, capsys):
    import solver.cli
    from solver.errors import SolveError

    def failing(args):
        raise SolveError("cable mechanics failed: Singular matrix", cable="cable 1", waypoint=3)

    monkeypatch.setattr(solver.cli, "_check", failing)
    assert main(["check", "x.toml"]) == 1
    err = capsys.readouterr().err
    assert err == "error: cable 'cable 1', WP 3: cable mechanics failed: Singular matrix\n"
