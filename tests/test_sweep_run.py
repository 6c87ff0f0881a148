"""Running sweeps (SPEC 8.2): identical results on every executor, each variant equal to a
plain ``run`` of its scenario, resume after SIGKILL, a lost Dask worker, failed variants.

One tiny scenario (one cable, 4 waypoints, 24 elements, 4 variants); the reference sweep
is solved once per module (in-process) and every other run is compared with it.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_sweep_fixtures import TINY_SWEEP, write_tiny

from solver.sweep import load_sweep
from solver.sweep.envelope import ENVELOPE_HEADER
from solver.sweep.executor import DaskExecutor, SerialExecutor
from solver.sweep.run import run_sweep
from solver.sweep.sensitivity import SENSITIVITY_HEADER

SPEC_HEADER = ("variant,settings.friction [-],cables.EI1 [N*m^2],cable,gripper,surface_pair,"
               "governing_force_N,governing_waypoint,status")


def _cli(*args, timeout=300, **kw):
    return subprocess.run([sys.executable, "-m", "solver", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, **kw)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny sweep solved in this process: (sweep file, output folder, result)."""
    folder = tmp_path_factory.mktemp("tiny")
    path = write_tiny(folder)
    out = folder / "ref"
    res = run_sweep(load_sweep(path), out, SerialExecutor())
    return path, out, res


def _variant_dirs(out: Path) -> list[str]:
    return sorted(d.name for d in (out / "variants").iterdir())


def test_outputs_follow_spec_8_2(reference):
    path, out, res = reference
    text = (out / "sweep.csv").read_text()
    assert text.splitlines()[0] == SPEC_HEADER
    rows = list(csv.DictReader(text.splitlines()))
    assert [r["variant"] for r in rows] == ["1", "1", "2", "2", "3", "3", "4", "4"]
    assert all(r["status"] == "ok" for r in rows)
    assert _variant_dirs(out) == ["0001", "0002", "0003", "0004"]
    gf = (out / "variants" / "0001" / "grasp_forces.csv").read_text().splitlines()
    assert gf[0] == ("cable,gripper,surface_pair,waypoint,time_s,Fx_N,Fy_N,Fz_N,Tx_Nm,Ty_Nm,"
                     "Tz_Nm,required_force_N,status")
    env = list(csv.reader((out / "envelope.csv").read_text().splitlines()))
    assert env[0] == ENVELOPE_HEADER
    assert [r[3] for r in env[1:6]] == ["1", "2", "3", "4", "5*"]
    sens = list(csv.reader((out / "sensitivity.csv").read_text().splitlines()))
    assert sens[0] == SENSITIVITY_HEADER and len(sens) == 1 + 2 * 2
    # envelope max at each waypoint = the largest variant value there (from the variants)
    forces = {}
    for d in _variant_dirs(out):
        for r in csv.DictReader((out / "variants" / d / "grasp_forces.csv").open()):
            f = float(r["required_force_N"])
            forces.setdefault((r["gripper"], r["waypoint"]), []).append(f)
    for r in env[1:]:
        vals = forces[(r[1], r[3])]
        assert float(r[4]) == pytest.approx(min(vals), rel=1e-8)
        assert float(r[8]) == pytest.approx(max(vals), rel=1e-8)
    # governing force = the largest over 1..N, N+1* of that variant's curve
    for r in rows:
        d = f"{int(r['variant']):04d}"
        vals = [float(x["required_force_N"]) for x in
                csv.DictReader((out / "variants" / d / "grasp_forces.csv").open())
                if x["gripper"] == r["gripper"] and x["waypoint"] != "mating-only"]
        assert float(r["governing_force_N"]) == pytest.approx(max(vals), rel=1e-8)
    # friction halves the force of a planar pair under the same wrench: a sensitivity > 0
    assert all(float(s[4]) > 0 for s in sens[1:])
    for f in ("report.xlsx", "plots/envelope_cable_1.png", "plots/tornado_cable_1.png"):
        assert (out / f).stat().st_size > 1000, f
    from openpyxl import load_workbook

    wb = load_workbook(out / "report.xlsx")
    assert wb.sheetnames[:3] == ["Summary", "Envelope", "Sensitivity"]
    assert len(wb["Envelope"]._charts) == 2
    worst = max(res.worst(), key=lambda w: w.force)
    assert worst.variant == max(range(1, 5), key=lambda n: max(
        r.force for r in res.outcomes[n].rows))


def test_variants_equal_plain_runs(reference, tmp_path):
    path, out, _ = reference
    for n in ("0002", "0003"):
        r = _cli("run", out / "variants" / n / "scenario.toml", "--out", tmp_path / n, "--quiet")
        assert r.returncode == 0, r.stderr
        assert (tmp_path / n / "grasp_forces.csv").read_text() == \
            (out / "variants" / n / "grasp_forces.csv").read_text()


def test_workers_2_and_dask_local_give_identical_sweep_csv(reference, tmp_path):
    path, out, _ = reference
    want = (out / "sweep.csv").read_text()
    # --no-plots: the plots are not what is compared (the CLI draws them in the resume test)
    r = _cli("sweep", path, "--out", tmp_path / "pool", "--workers", 2, "--no-plots")
    assert r.returncode == 0, r.stderr
    assert "sweep: 100 %" in r.stderr  # one line per 10 % when not on a terminal
    assert (tmp_path / "pool" / "sweep.csv").read_text() == want
    assert (tmp_path / "pool" / "envelope.csv").read_text() == (out / "envelope.csv").read_text()
    r = _cli("sweep", path, "--out", tmp_path / "dask", "--dask", "local", "--workers", 2,
             "--no-plots")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "dask" / "sweep.csv").read_text() == want


def test_sigkill_then_resume(reference, tmp_path):
    path, out, _ = reference
    dest = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "solver", "sweep", str(path), "--out",
                             str(dest), "--workers", "1", "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 240
        while time.time() < deadline and not (dest / "variants" / "0002").exists():
            time.sleep(0.05)
        assert (dest / "variants" / "0002").exists(), "the sweep did not get going"
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    done = [d for d in _variant_dirs(dest) if d.isdigit()]
    assert 2 <= len(done) < 4
    for d in done:  # every folder counted as done is complete
        assert json.loads((dest / "variants" / d / "outcome.json").read_text())["error"] is None
    r = _cli("sweep", path, "--out", dest, "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert f"resuming: {len(done)} of 4" in r.stderr
    assert _variant_dirs(dest) == ["0001", "0002", "0003", "0004"]  # no leftovers, no twins
    assert (dest / "sweep.csv").read_text() == (out / "sweep.csv").read_text()


def test_lost_dask_worker_is_retried(reference, tmp_path):
    path, out, _ = reference
    ex = DaskExecutor("local", workers=2)
    killed = []

    def progress(done, total):
        if done == 1 and not killed:  # one result in: kill a worker that is busy
            busy = [w for w, tasks in ex.client.processing().items() if tasks]
            pids = ex.client.run(os.getpid, workers=busy[:1])
            for pid in pids.values():
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

    try:
        res = run_sweep(load_sweep(path), tmp_path / "d", ex, progress=progress, plots=False)
    finally:
        ex.close()
    assert killed
    assert sorted(res.outcomes) == [1, 2, 3, 4] and not res.failed
    assert (tmp_path / "d" / "sweep.csv").read_text() == (out / "sweep.csv").read_text()


def test_invalid_variant_is_marked(tmp_path):
    # a cable of 0.01 m cannot span its plugs: its numbers are outside the model's validity
    path = write_tiny(tmp_path, TINY_SWEEP.replace(
        'key = "settings.friction"\n    values = [0.3, 0.6]',
        'key = "cables[cable 1].length"\n    values = ["0.01 m", "0.3 m"]'))
    r = _cli("sweep", path, "--out", tmp_path / "o", "--workers", 1, "--no-plots")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((tmp_path / "o" / "sweep.csv").open()))
    status = {r["variant"]: r["status"] for r in rows}
    assert status["3"] == status["4"] == "ok"
    assert status["1"].startswith("failed: ") and status["2"].startswith("failed: ")
    env = list(csv.DictReader((tmp_path / "o" / "envelope.csv").open()))
    assert any(e["max_N"] == "nan" for e in env)  # never an envelope over a subset


def test_failed_variant_is_recorded_and_the_sweep_goes_on(tmp_path, monkeypatch):
    from solver.errors import SolveError
    from solver.sweep import task

    real = task.solve_cable

    def flaky(prepared, cable, **kw):
        sc = prepared.scenario
        if sc.settings.friction == 0.6 and sc.cables[0].parameters["EI1"] == 0.15:
            raise SolveError("Newton did not converge", cable=cable, waypoint=3)
        return real(prepared, cable, **kw)

    monkeypatch.setattr(task, "solve_cable", flaky)
    path = write_tiny(tmp_path)
    res = run_sweep(load_sweep(path), tmp_path / "o", SerialExecutor(), plots=False)
    assert [o.number for o in res.failed] == [3]
    rows = list(csv.DictReader((tmp_path / "o" / "sweep.csv").open()))
    bad = [r for r in rows if r["variant"] == "3"]
    assert len(bad) == 2 and all(r["governing_force_N"] == "" for r in bad)
    assert all(r["status"] == "failed: cable 'cable 1', WP 3: Newton did not converge"
               for r in bad)
    assert all(r["status"] == "ok" for r in rows if r["variant"] != "3")
    # the envelope is over the solved variants; the failure is in the report
    env = list(csv.DictReader((tmp_path / "o" / "envelope.csv").open()))
    assert all(e["max_N"] != "nan" for e in env)
    from openpyxl import load_workbook

    assert "Failed" in load_workbook(tmp_path / "o" / "report.xlsx").sheetnames
