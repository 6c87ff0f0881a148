"""End to end through `python -m solver run`: files, formats, exact answers, errors."""

import csv
import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from openpyxl import load_workbook

from solver.cli import main
from solver.results_io import CSV_HEADER

ROOT = Path(__file__).resolve().parent.parent

BOX_STUDY = """\
    schema = "cablegrasp.scenario/1"
    name = '{name}'

    [settings]
    friction = 0.5
    elements = 20
    gravity = [0, 0, 0]

    [[plugs]]
    name = "box"
    mesh = "plug.stl"
    mesh_unit = "mm"
    cci = {{ position = ["0 mm", "0 mm", "-50 mm"], rpy = ["180 deg", "0 deg", "0 deg"] }}

    [[plugs.surface_pairs]]
    name = "SP1"
    jaw_a = "sp1_a.stl"
    jaw_b = "sp1_b.stl"

    [[cables]]
    name = "measured"
    type = "HV-50-Cu"
    length = "0.3 m"
    plug_a = "box"
    wrench_table = "table.csv"

    [[cables]]
    name = "free cable"
    EA = "5 MN"
    EI1 = "0.5 N*m^2"
    EI2 = "0.5 N*m^2"
    GJ = "0.35 N*m^2"
    rho_L = "0.62 kg/m"
    length = "0.5 m"
{waypoints}
"""


def u_bend_waypoints(n: int = 6, L: float = 0.5) -> str:
    """End B swung from straight into a 180° U (ends facing the same way) in n steps."""
    out = []
    for k in range(n):
        phi = math.pi * k / (n - 1)  # total bend angle
        if phi == 0:
            pb = (0.0, 0.0, L)
        else:
            r = L / phi
            pb = (r * (1 - math.cos(phi)), 0.0, r * math.sin(phi))
        # EC_B: CCI_B = EC_B (no plug); material frame at s=L is CCI_B·Rot_x(π):
        # d3 at the end of an arc bent about y by phi is (sin phi, 0, cos phi).
        roll_pitch = (180.0, math.degrees(phi), 0.0)
        out.append(textwrap.dedent(f"""\
            [[cables.waypoints]]
            end_a = {{ position = [0, 0, 0], rpy = ["0 deg", "0 deg", "0 deg"] }}
            end_b = {{ position = [{pb[0]!r}, 0, {pb[2]!r}], rpy = ["{roll_pitch[0]} deg", \
"{roll_pitch[1]!r} deg", "0 deg"] }}
            """))
    return "\n".join(out)


@pytest.fixture
def box_study(scenario_dir: Path) -> Path:
    # cable wrenches in the CCI frame: 75 N along the jaw planes through the contact centre
    # (0, 0, -25 mm) in EC, once along EC z and once along EC y (a couple 75 N × 25 mm).
    (scenario_dir / "table.csv").write_text(
        "waypoint,gripper,Fx_N,Fy_N,Fz_N,Tx_Nm,Ty_Nm,Tz_Nm\n"
        "1,a,0,0,0,0,0,0\n"
        "2,a,0,0,75,0,0,0\n"
        "3,a,0,75,0,1.875,0,0\n"
        "4,a,0,0,0,0,0,0.5\n")
    text = textwrap.dedent(BOX_STUDY).format(name="=HYPERLINK(\"x\")", waypoints=u_bend_waypoints())
    path = scenario_dir / "box.toml"
    path.write_text(text)
    return path


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == CSV_HEADER
    return [dict(zip(rows[0], r, strict=True)) for r in rows[1:]]


def test_run_writes_every_file_with_exact_answers(box_study, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(box_study), "--out", str(out), "--quiet"]) == 0
    stdout = capsys.readouterr().out
    assert "recommended: SP1" in stdout
    rows = read_csv(out / "grasp_forces.csv")
    meas = {r["waypoint"]: r for r in rows if r["cable"] == "measured"}
    assert set(meas) == {"1", "2", "3", "4", "5*", "mating-only"}
    f = {k: float(v["required_force_N"]) for k, v in meas.items()}
    assert f["1"] == 0.0
    assert f["2"] == pytest.approx(75.0, rel=1e-4)  # F/(2μ)
    assert f["3"] == pytest.approx(75.0, rel=1e-4)
    assert f["mating-only"] == pytest.approx(75.0, rel=1e-4)
    assert f["4"] > 0
    # N+1*: cable wrench at N plus the mating wrench moved into the CCI frame (CCI z = -EC z)
    w5 = [float(meas["5*"][c]) for c in CSV_HEADER[5:11]]
    np.testing.assert_allclose(w5, [0, 0, 75, 0, 0, 0.5], atol=1e-9)
    wm = [float(meas["mating-only"][c]) for c in CSV_HEADER[5:11]]
    np.testing.assert_allclose(wm, [0, 0, 75, 0, 0, 0], atol=1e-9)
    # the end without a plug: surface pair '-', empty force, one row per waypoint
    free = [r for r in rows if r["cable"] == "free cable"]
    assert {r["surface_pair"] for r in free} == {"-"}
    assert {r["required_force_N"] for r in free} == {""}
    assert [r["waypoint"] for r in free if r["gripper"] == "a"] == [str(i) for i in range(1, 7)]
    # U-bend of a free cable (no plugs): the end moment at the final 180° arc is EI·π/L
    last = [r for r in free if r["gripper"] == "a" and r["waypoint"] == "6"][0]
    T = np.array([float(last[c]) for c in ("Tx_Nm", "Ty_Nm", "Tz_Nm")])
    F = np.array([float(last[c]) for c in ("Fx_N", "Fy_N", "Fz_N")])
    assert np.linalg.norm(T) == pytest.approx(0.5 * math.pi / 0.5, rel=1e-3)
    assert np.linalg.norm(F) < 1e-3

    doc = json.loads((out / "results.json").read_text())
    assert doc["method"] == "exact"
    rod = doc["cables"][1]["rod"]
    assert len(rod) == 6 and all(r["converged"] for r in rod)
    assert len(rod[-1]["centerline_m"]) == 21
    sp = doc["cables"][0]["grippers"]["a"]["surface_pairs"]["SP1"]
    assert sp["required_force_N"][1] == pytest.approx(75.0, rel=1e-4)
    assert "SP1" in doc["contact_models"]["box"]
    assert doc["provenance"]["sha256"]

    wb = load_workbook(out / "report.xlsx")
    assert wb.sheetnames[:2] == ["Summary", "Inputs"]
    assert {"Assumptions", "Provenance"} <= set(wb.sheetnames)
    summary = wb["Summary"]
    assert summary["B2"].value == '=HYPERLINK("x")' and summary["B2"].data_type == "s"
    assert (out / "plots" / "measured.png").stat().st_size > 10_000


def test_report_open_elsewhere_is_not_overwritten(box_study, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.xlsx").write_bytes(b"user's open report")
    (out / ".~lock.report.xlsx#").write_text("lock")
    assert main(["run", str(box_study), "--out", str(out), "--quiet"]) == 2
    assert "open in another program" in capsys.readouterr().err
    assert (out / "report.xlsx").read_bytes() == b"user's open report"
    assert main(["run", str(box_study), "--out", str(out), "--quiet", "--force"]) == 0
    assert (out / "report.xlsx").read_bytes() != b"user's open report"


def test_failure_leaves_nothing_half_written(box_study, tmp_path, monkeypatch, capsys):
    import solver.report

    def boom(*a, **k):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(solver.report, "write_report", boom)
    out = tmp_path / "out"
    assert main(["run", str(box_study), "--out", str(out), "--quiet"]) == 1
    assert "internal error" in capsys.readouterr().err
    # the result folder appears atomically (solver/outputs/folder.py): no folder, or empty
    assert not out.exists() or list(out.iterdir()) == []


def test_bad_input_in_run_exit_2(box_study, tmp_path):
    text = box_study.read_text().replace('name = "SP1"', 'name = "SP1"\ngrasp_axis = [0, 0, 1]')
    box_study.write_text(text)
    r = subprocess.run([sys.executable, "-m", "solver", "run", str(box_study), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, cwd=ROOT,
                       timeout=300)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert "plugs[0].surface_pairs[0]" in r.stderr


def test_out_path_that_is_a_file_fails_before_solving(box_study, tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(["run", str(box_study), "--out", str(afile), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "not a folder" in err


def test_plug_without_pairs_keeps_the_cable_wrench_rows(box_study, tmp_path):
    text = box_study.read_text()
    start = text.index("[[plugs.surface_pairs]]")
    end = text.index("[[cables]]")
    box_study.write_text(text[:start] + text[end:])
    out = tmp_path / "out"
    assert main(["run", str(box_study), "--out", str(out), "--quiet"]) == 0
    rows = [r for r in read_csv(out / "grasp_forces.csv") if r["cable"] == "measured"]
    assert [r["waypoint"] for r in rows] == ["1", "2", "3", "4"]
    assert {r["surface_pair"] for r in rows} == {"-"} and rows[1]["Fz_N"] == "75"


def test_summary_gives_no_number_when_a_waypoint_has_none(box_study, tmp_path):
    from solver.governing import pair_summaries
    from solver.scenario import load_scenario
    from solver.study import run_study

    res = run_study(load_scenario(box_study))
    pf = res.cable("measured").grippers["a"].pairs[0]
    pf.forces[1] = np.nan  # as for a waypoint whose rod solution did not converge
    s = [x for x in pair_summaries(res) if x.cable == "measured"][0]
    assert math.isnan(s.max_force) and s.unavailable == 1 and not s.recommended


def test_study_threads_give_the_same_bytes_and_a_steady_progress(box_study, monkeypatch):
    """One cable's grasp forces beside the next cable's rod (2 threads) give the bytes of
    one cable after the other (1 thread); the progress never goes back."""
    from solver.results_io import csv_text
    from solver.scenario import load_scenario
    from solver.study import THREADS_ENV, run_study

    texts = {}
    for threads in ("1", "2"):
        monkeypatch.setenv(THREADS_ENV, threads)
        seen: list[float] = []
        res = run_study(load_scenario(box_study), progress=lambda f, m, s=seen: s.append(f))
        texts[threads] = csv_text(res)
        assert seen == sorted(seen) and seen[-1] == 1.0
    assert texts["1"] == texts["2"]


def test_with_two_threads_the_error_is_the_one_met_first_in_order(box_study, monkeypatch):
    """The first cable's grasp forces fail in the worker thread while the second cable's
    rod fails in this one: the first cable's error is raised, as one after the other."""
    import solver.study as study
    from solver.errors import SolveError
    from solver.scenario import load_scenario

    def grasp_fails(stage):
        raise SolveError("grasp forces failed", cable=stage.plan.cable.name)

    def rod_fails(sc, cab, *args, **kwargs):
        raise SolveError("rod failed", cable=cab.name)

    monkeypatch.setenv(study.THREADS_ENV, "2")
    monkeypatch.setattr(study, "_grasp_stage", grasp_fails)
    monkeypatch.setattr(study, "_solve_rod", rod_fails)
    with pytest.raises(SolveError, match="grasp forces failed") as err:
        study.run_study(load_scenario(box_study))
    assert err.value.cable == "measured"


@pytest.mark.parametrize("threads", ["1", "2"])
def test_a_contact_model_error_comes_before_a_rod_error(box_study, monkeypatch, threads):
    """With 2 threads the contact models are built in the worker thread while this one
    solves the cables' rods (they do not need them): when both fail, the models' error is
    raised, as in the sequential order, which builds the models first."""
    import solver.study as study
    from solver.errors import InputError, SolveError
    from solver.scenario import load_scenario

    def models_fail(*args, **kwargs):
        raise InputError("bad contact model", field="plugs[0].surface_pairs[0]")

    def rod_fails(sc, cab, *args, **kwargs):
        raise SolveError("rod failed", cable=cab.name)

    monkeypatch.setenv(study.THREADS_ENV, threads)
    monkeypatch.setattr(study, "build_pair_models", models_fail)
    monkeypatch.setattr(study, "_solve_rod", rod_fails)
    with pytest.raises(InputError, match="bad contact model"):
        study.run_study(load_scenario(box_study))


@pytest.mark.parametrize("threads", ["1", "2"])
def test_each_cable_result_is_handed_over_in_order_as_it_is_solved(box_study, monkeypatch,
                                                                   threads):
    """``on_cable`` gets every cable's result, in order (the run sends each cable's figure
    to the plot worker then); ``meanwhile`` runs once, beside the last grasp forces, with
    two threads only."""
    from solver.scenario import load_scenario
    from solver.study import THREADS_ENV, run_study

    monkeypatch.setenv(THREADS_ENV, threads)
    seen, calls = [], []
    res = run_study(load_scenario(box_study), on_cable=seen.append,
                    meanwhile=lambda: calls.append(1))
    assert len(seen) == len(res.cables) == 2
    assert all(a is b for a, b in zip(seen, res.cables, strict=True))
    assert len(calls) == (1 if threads == "2" else 0)


def test_study_threads_setting_is_checked(monkeypatch):
    from solver.errors import InputError
    from solver.study import THREADS_ENV, study_threads

    monkeypatch.setenv(THREADS_ENV, "3")
    with pytest.raises(InputError, match="1 or 2"):
        study_threads()
    monkeypatch.delenv(THREADS_ENV)
    assert study_threads() in (1, 2)


def test_with_two_threads_the_rods_never_wait_for_a_grasp_stage(monkeypatch):
    """The third cable's rod starts while the first cable's grasp forces are still being
    solved (the worker runs the grasp stages in order, this thread goes on), and the
    results come back in cable order."""
    import dataclasses
    import threading

    import solver.study as study

    @dataclasses.dataclass
    class Stage:
        prepared: object
        name: str

    third_rod = threading.Event()
    seen = []

    def rod(prepared, name, *args):
        seen.append(f"rod {name}")
        if name == "c3":
            third_rod.set()
        return Stage(prepared, name)

    def grasp(stage):
        if stage.name == "c1":
            seen.append(f"c1 grasp saw the third rod: {third_rod.wait(timeout=60)}")
        return f"result {stage.name} with {stage.prepared}"

    monkeypatch.setenv(study.THREADS_ENV, "2")
    monkeypatch.setattr(study, "_rod_stage", rod)
    monkeypatch.setattr(study, "_grasp_stage", grasp)
    parts = study._ProgressParts(None, [1, 1, 1, 1])
    prep, results = study._solve_cables(lambda: "models", None, ["c1", "c2", "c3"], parts,
                                        None)
    assert prep == "models"
    assert results == [f"result c{i} with models" for i in (1, 2, 3)]
    assert "c1 grasp saw the third rod: True" in seen
