"""The trajectory optimiser on a small scene (solver.optimize, issue 14)."""

from __future__ import annotations

import csv
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from solver.errors import Cancelled
from solver.optimize import OptimizeOptions, optimize, write_optimize_outputs
from solver.optimize.search import nelder_mead
from solver.scenario import dumps_scenario, load_scenario
from tests.conftest import ROOT
from tests.optimize_scene import write_scene

OPTS = OptimizeOptions(max_duration=1.6, evaluations=12, samples=3)


@pytest.fixture(scope="module")
def optimised(tmp_path_factory):
    folder = tmp_path_factory.mktemp("opt")
    sc = load_scenario(write_scene(folder / "scene"))
    out = folder / "out"
    res = optimize(sc, out, OPTS, workers=1)
    write_optimize_outputs(res, out)
    return sc, res, out


def test_lowers_the_peak_and_respects_every_constraint(optimised):
    sc, res, _ = optimised
    before, after = res.before.cables[0], res.after.cables[0]
    n = after.n_waypoints
    peak_b = max(np.max(p.forces[:n]) for g in before.grippers.values() for p in g.pairs)
    peak_a = max(np.max(p.forces[:n]) for g in after.grippers.values() for p in g.pairs)
    assert peak_a < 0.6 * peak_b
    cab = res.optimized.cables[0]
    assert cab.trajectory.kind in ("relaxed", "straight") and not cab.trajectory.is_default
    assert cab.delays == ()
    orig = sc.cables[0]
    assert cab.end_a == orig.end_a and cab.end_b == orig.end_b  # supply, mating, heights
    tr = after.trajectory
    assert tr.poses_a[0].is_close(orig.end_a.supply.pose(), 1e-12)
    assert tr.poses_b[-1].is_close(orig.end_b.mating.pose(), 1e-12)
    assert np.array_equal(tr.taus_a, tr.taus_b)  # both grippers finish mating together
    assert tr.duration <= OPTS.max_duration * before.trajectory.duration * (1 + 1e-12)
    assert after.status == ["ok"] * n  # converged, axial strain < 1 %, no branch flags
    strains = [np.max(np.abs(np.einsum("ei,ei->e", s.section_forces, s.frames[:, :, 2])))
               / orig.parameters["EA"] for s in after.rod]
    assert max(strains) < 0.01
    # the floor (N+1*) is reported and the peak cannot be below WP N
    for row in res.pair_rows():
        assert row.after >= row.at_n and row.floor > 0
    s = res.searches[cab.name]
    assert len(s.history) == OPTS.evaluations and s.original.stage == "original"
    assert s.best.objective < s.original.objective


def test_outputs_and_round_trip(optimised):
    sc, res, out = optimised
    names = {p.name for p in out.iterdir()}
    assert {"optimized.toml", "optimization.csv", "grasp_forces.csv", "results.json",
            "report.xlsx"} <= names
    text = (out / "optimized.toml").read_text()
    assert "[cables.trajectory]" in text and "kind = " in text
    again = load_scenario(out / "optimized.toml")
    assert again == res.optimized
    assert dumps_scenario(again, out) == text
    rows = list(csv.DictReader((out / "optimization.csv").open()))
    assert len(rows) == OPTS.evaluations
    assert [int(r["iteration"]) for r in rows] == list(range(1, OPTS.evaluations + 1))
    best = min(float(r["objective"]) for r in rows)
    assert best == pytest.approx(res.searches["cable 1"].best.objective)
    from openpyxl import load_workbook

    wb = load_workbook(out / "report.xlsx")
    ws = wb["Before - after"]
    assert ws._charts, "native line chart"
    # a plain `run` of optimized.toml (the user's path) reproduces the reported numbers
    rerun = out.parent / "rerun"
    p = subprocess.run([sys.executable, "-m", "solver", "run", str(out / "optimized.toml"),
                        "--out", str(rerun), "--quiet"], capture_output=True, text=True,
                       cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    mine = list(csv.DictReader((out / "grasp_forces.csv").open()))
    theirs = list(csv.DictReader((rerun / "grasp_forces.csv").open()))
    assert len(mine) == len(theirs) > 0
    for x, y in zip(mine, theirs, strict=True):
        assert x["waypoint"] == y["waypoint"] and x["status"] == y["status"]
        if x["required_force_N"]:
            assert float(y["required_force_N"]) == pytest.approx(float(x["required_force_N"]),
                                                                 rel=1e-9, abs=1e-9)
    for row in res.pair_rows():  # the reported peaks are those of the file's rows
        forces = [float(r["required_force_N"]) for r in theirs
                  if r["gripper"] == row.gripper and r["surface_pair"] == row.surface_pair
                  and r["waypoint"].isdigit()]
        # the CSV holds 9 significant digits (solver.formats.csv_number): half a unit of the
        # 9th digit is at most 5e-9 of the value
        assert max(forces) == pytest.approx(row.after, rel=6e-9)


def test_cancel(tmp_path):
    sc = load_scenario(write_scene(tmp_path / "scene"))
    calls = []

    def cancel() -> bool:
        calls.append(1)
        return len(calls) > 1

    with pytest.raises(Cancelled):
        optimize(sc, tmp_path / "out", OPTS, workers=1, cancel=cancel)
    assert not (tmp_path / "out" / "optimized.toml").exists()


def test_nelder_mead_finds_a_quadratic_minimum():
    target = np.array([0.3, 0.7, 0.5])
    f = lambda x: float(np.sum((x - target) ** 2))  # noqa: E731
    x0 = np.array([0.9, 0.1, 0.2])
    gen = nelder_mead(x0, f(x0), step=0.2, xtol=1e-6, ftol=1e-12)
    x = next(gen)
    best = (f(x0), x0)
    try:
        for _ in range(500):
            v = f(x)
            best = min(best, (v, x), key=lambda t: t[0])
            x = gen.send(v)
    except StopIteration:
        pass
    assert np.allclose(best[1], target, atol=1e-3)


@pytest.mark.parametrize("args, needle", [
    (["--max-duration", "0.5"], "--max-duration"),
    (["--evaluations", "2"], "--evaluations"),
    (["--workers", "0"], "--workers"),
    (["--objective", "fastest"], "invalid choice"),
    (["--workers", "2", "--dask", "local"], "not allowed with"),
])
def test_bad_options_exit_2(tmp_path, args, needle):
    scene = write_scene(tmp_path / "scene")
    p = subprocess.run([sys.executable, "-m", "solver", "optimize", str(scene), "--out",
                        str(tmp_path / "out"), *args], capture_output=True, text=True,
                       cwd=ROOT, timeout=120)
    assert p.returncode == 2, p.stderr
    assert needle in p.stderr
    assert not (tmp_path / "out" / "optimized.toml").exists()


def test_bad_scenario_exit_2(tmp_path):
    scene = write_scene(tmp_path / "scene")
    data = scene.read_text().replace('name = "cable 1"',
                                     'name = "cable 1"\ntrajectory = { kind = "bendy" }')
    scene.write_text(data)
    assert "bendy" in tomllib.loads(data)["cables"][0]["trajectory"]["kind"]
    p = subprocess.run([sys.executable, "-m", "solver", "optimize", str(scene), "--out",
                        str(tmp_path / "out")], capture_output=True, text=True, cwd=ROOT,
                       timeout=120)
    assert p.returncode == 2
    assert "cables[0].trajectory.kind" in p.stderr and p.stderr.count("\n") == 1
