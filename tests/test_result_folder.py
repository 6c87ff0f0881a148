"""The result folder is written atomically: kills at every step, a second writer, --out "".

The fault test kills a writer (SIGKILL, from inside, at the k-th numbered moment of
`solver.outputs.folder`) at every moment of three kinds of write, and checks that the
folder always holds a complete old or a complete new result and that the next write
leaves no orphans. Writers are forked from this process, which solved the study once.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from solver.errors import InputError
from solver.outputs import folder
from solver.outputs.folder import FAULT_ENV, MARKER, FolderLock, lock_path, previous_of

FILES = ("grasp_forces.csv", "results.json", "report.xlsx")


def _fast_scenario(d: Path, friction: float = 0.5) -> Path:
    """One plug with one flat pair, one cable from a 2-row wrench table: solves fast."""
    from conftest import write_box_plug

    write_box_plug(d, ("a.stl", "b.stl"))
    (d / "w.csv").write_text("waypoint,gripper,Fx_N,Fy_N,Fz_N,Tx_Nm,Ty_Nm,Tz_Nm\n"
                             "1,a,0,1,0,0,0,0\n2,a,0,2,1,0,0,0\n")
    (d / "s.toml").write_text(textwrap.dedent(f'''\
        schema = "cablegrasp.scenario/1"
        name = "fast"
        [settings]
        friction = {friction}
        [[plugs]]
        name = "p"
        mesh = "plug.stl"
        mesh_unit = "mm"
        cci = {{ position = ["0 mm", "0 mm", "-50 mm"], rpy = ["180 deg", "0 deg", "0 deg"] }}
        [[plugs.surface_pairs]]
        name = "SP1"
        jaw_a = "a.stl"
        jaw_b = "b.stl"
        [[cables]]
        name = "c1"
        type = "HV-50-Cu"
        length = "0.3 m"
        plug_a = "p"
        wrench_table = "w.csv"
        '''))
    return d / "s.toml"


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """Two different solved studies (friction 0.5 and 0.25) and their file bytes."""
    from solver.results_io import csv_text
    from solver.scenario import load_scenario
    from solver.study import run_study

    d = tmp_path_factory.mktemp("fast")
    old = run_study(load_scenario(_fast_scenario(d / "old", 0.5)))
    new = run_study(load_scenario(_fast_scenario(d / "new", 0.25)))
    assert csv_text(old) != csv_text(new)
    return {"old": old, "new": new, "dir": d}


def _kind(out: Path, results) -> str | None:
    """"old" / "new" when ``out`` holds that complete result, else None."""
    from solver.results_io import csv_text

    if not out.is_dir() or not (out / MARKER).is_file():
        return None
    if not all((out / f).is_file() and (out / f).stat().st_size > 0 for f in FILES):
        return None
    text = (out / "grasp_forces.csv").read_text()
    for kind in ("old", "new"):
        if text == csv_text(results[kind]):
            return kind
    return None


def _write_in_child(res, out: Path, fault_at: int, *, no_exchange: bool = False) -> int:
    """Fork a writer that kills itself at its ``fault_at``-th moment; its wait status."""
    from solver.runner import write_outputs

    pid = os.fork()
    if pid == 0:  # the child: never returns into pytest
        code = 0
        try:
            os.environ[FAULT_ENV] = str(fault_at)
            folder._faults[0] = 0
            if no_exchange:
                folder._exchange = lambda a, b: False
            write_outputs(res, out, plots=False)
        except BaseException:
            code = 3
        os._exit(code)
    _, status = os.waitpid(pid, 0)
    return status


def _no_orphans(out: Path) -> None:
    assert not previous_of(out).exists()
    assert not lock_path(out).exists()
    leftovers = [p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.")]
    assert leftovers == []
    assert not list(out.glob(".cablegrasp-*"))


def _copy_write(src: Path, out: Path) -> None:
    """A complete atomic write (lock, repair, swap) whose files are copies of ``src``."""
    import shutil

    folder.write_folder(out, lambda tmp: [shutil.copy2(src / f, tmp / f) for f in FILES])


def test_kill_at_every_moment_leaves_a_complete_old_or_new_result(results, tmp_path):
    """≥ 30 kill moments over three kinds of write; after each, the next write repairs."""
    import shutil

    from solver.runner import write_outputs

    ref = {k: tmp_path / f"ref_{k}" for k in ("old", "new")}
    for k, p in ref.items():
        write_outputs(results[k], p, plots=False)
    killed = {}
    for case in ("first write", "replace (exchange)", "replace (two renames)"):
        out = tmp_path / case.split()[0] / "res"
        out.parent.mkdir(exist_ok=True)
        killed[case] = 0
        for k in range(1, 60):
            if out.exists():
                shutil.rmtree(out)
            if case != "first write":
                _copy_write(ref["old"], out)
                (out / "notes.txt").write_text("the user's own file")
            status = _write_in_child(results["new"], out, k,
                                     no_exchange=case == "replace (two renames)")
            if os.WIFEXITED(status):  # k is past the last moment: the write completed
                assert os.WEXITSTATUS(status) == 0
                assert _kind(out, results) == "new"
                break
            assert os.WTERMSIG(status) == signal.SIGKILL
            killed[case] += 1
            kind = _kind(out, results)
            if case == "first write":
                assert kind == "new" or not out.exists(), (k, kind)
            elif kind is None:  # only between the two renames of the fallback
                assert case == "replace (two renames)" and not out.exists(), (case, k)
                assert _kind(previous_of(out), results) == "old"
            # the next write repairs and cleans whatever the kill left
            _copy_write(ref["new"], out)
            assert _kind(out, results) == "new"
            _no_orphans(out)
            if case != "first write":
                assert (out / "notes.txt").read_text() == "the user's own file"
        else:
            pytest.fail(f"{case}: the write never completed")
    assert sum(killed.values()) >= 30, killed
    assert min(killed.values()) >= 8, killed


def test_old_plots_of_removed_cables_disappear(results, tmp_path):
    from solver.runner import write_outputs

    out = tmp_path / "res"
    write_outputs(results["old"], out, plots=False)
    (out / "plots").mkdir()
    (out / "plots" / "cable_gone.png").write_bytes(b"old plot")
    write_outputs(results["new"], out, plots=False)
    assert not (out / "plots").exists()


def test_second_writer_is_refused_with_the_holders_pid(results, tmp_path):
    from solver.runner import write_outputs

    out = tmp_path / "res"
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        with FolderLock(out):
            os.write(w, b"x")
            time.sleep(30)
        os._exit(0)
    try:
        os.read(r, 1)
        with pytest.raises(InputError) as e:
            write_outputs(results["new"], out, plots=False)
        assert f"is being written by process {pid}" in str(e.value)
        # the same through the CLI, as a user sees it: exit 2, one line
        scenario = _fast_scenario(tmp_path / "sc")
        p = subprocess.run([sys.executable, "-m", "solver", "run", str(scenario), "--out",
                            str(out), "--quiet"], capture_output=True, text=True, timeout=120)
        assert p.returncode == 2, p.stderr
        assert p.stderr.strip().count("\n") == 0
        assert f"{out} is being written by process {pid}" in p.stderr
    finally:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
    # the killed holder's lock is released by the kernel: the next write goes ahead
    write_outputs(results["new"], out, plots=False)
    assert _kind(out, results) == "new"
    _no_orphans(out)


@pytest.mark.parametrize("bad", ["", "  ", ".", ".."])
def test_out_that_is_not_a_folder_of_its_own_is_refused(bad, capsys):
    from solver.cli import main

    with pytest.raises(InputError):
        folder.check_out_path(bad)
    assert main(["run", "nonexistent.toml", "--out", bad]) == 2
    assert "--out" in capsys.readouterr().err


def test_a_folder_of_other_files_is_not_swapped(results, tmp_path):
    from solver.runner import check_output_folder, write_outputs

    home = tmp_path / "Documents"
    home.mkdir()
    (home / "thesis.docx").write_text("years of work")
    for call in (lambda: check_output_folder(home),
                 lambda: write_outputs(results["new"], home, plots=False)):
        with pytest.raises(InputError) as e:
            call()
        assert "not a CableGrasp result (thesis.docx)" in str(e.value)
    assert (home / "thesis.docx").read_text() == "years of work"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["Documents"]


def test_extra_files_appear_with_the_result(results, tmp_path):
    from solver.runner import write_outputs

    out = tmp_path / "res"
    write_outputs(results["new"], out, plots=False,
                  extra=lambda tmp: (tmp / "optimized.toml").write_text("x"))
    assert (out / "optimized.toml").read_text() == "x" and _kind(out, results) == "new"


def test_a_real_run_killed_while_writing_keeps_the_old_result(results, tmp_path):
    """`python -m solver run` as a user starts it, SIGKILLed (by the fault hook) just
    after writing its CSV into the new folder: DIR still holds the old result; the next
    run replaces it and leaves nothing behind."""
    scenario = _fast_scenario(tmp_path / "sc", 0.5)
    out = tmp_path / "res"
    _copy_write(_ref_folder(results, tmp_path, "new"), out)  # "new" = friction 0.25
    cmd = [sys.executable, "-m", "solver", "run", str(scenario), "--out", str(out), "--quiet"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300,
                       env={**os.environ, FAULT_ENV: "2"})
    assert p.returncode == -signal.SIGKILL, p.stderr
    assert _kind(out, results) == "new"
    assert [q.name for q in tmp_path.iterdir() if q.name.startswith(".res.new-")]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert _kind(out, results) == "old"  # friction 0.5 again
    _no_orphans(out)


def _ref_folder(results, tmp_path: Path, kind: str) -> Path:
    from solver.runner import write_outputs

    ref = tmp_path / f"ref_{kind}"
    write_outputs(results[kind], ref, plots=False)
    return ref
