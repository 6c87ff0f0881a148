"""Sweep files (SPEC 8.1): key paths, variants, sampling, and bad files → exit 2 naming the
file, the parameter and the reason. No solving here (see test_sweep_run.py)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_sweep_fixtures import write_tiny

from solver.cli import main
from solver.sweep import load_sweep

HEAD = 'schema = "cablegrasp.sweep/1"\nscenario = "study.toml"\n'


def _sweep(tmp_path, body: str, head: str = HEAD):
    return write_tiny(tmp_path, head + textwrap.dedent(body))


def test_grid_order_units_and_with_keys(tmp_path):
    spec = load_sweep(_sweep(tmp_path, """
        [[vary]]
        key = "settings.friction"
        values = [0.3, 0.5, 0.7]
        [[vary]]
        key = "cables.EI1"
        range = ["150 mN*m^2", "0.5 N*m^2"]
        count = 3
        with = ["cables[cable 1].EI2"]
        """))
    assert [p.column for p in spec.parameters] == ["settings.friction [-]", "cables.EI1 [mN*m^2]"]
    v = spec.variants()
    assert len(v) == 9
    # row-major, the last entry fastest (SPEC 8.1)
    assert [x.values for x in v[:4]] == [(0.3, 150.0), (0.3, 325.0), (0.3, 500.0), (0.5, 150.0)]
    sc = spec.scenario(v[1])
    assert sc.settings.friction == 0.3
    assert sc.cables[0].parameters["EI1"] == pytest.approx(0.325, rel=1e-15)
    assert sc.cables[0].parameters["EI2"] == pytest.approx(0.325, rel=1e-15)
    assert len(spec.check()) == 9


def test_pose_offsets_move_in_the_pose_frame(tmp_path):
    spec = load_sweep(_sweep(tmp_path, """
        [[vary]]
        key = "cables[cable 1].end_a.mating.dz"
        values = ["0 mm", "2 mm"]
        [[vary]]
        key = "cables.end_b.mating.rx"
        values = ["0 deg", "3 deg"]
        """))
    v = spec.variants()
    base, moved = spec.scenario(v[0]), spec.scenario(v[3])
    a0, a1 = base.cables[0].end_a.mating.pose(), moved.cables[0].end_a.mating.pose()
    # EC z of end A's mating pose (rpy 180°, 0, 0) points down in world: +2 mm along it
    np.testing.assert_allclose(a1.position - a0.position, a0.rotation @ [0, 0, 0.002],
                               atol=1e-15)
    b0, b1 = base.cables[0].end_b.mating.pose(), moved.cables[0].end_b.mating.pose()
    rel = Rotation.from_matrix(b0.rotation.T @ b1.rotation).as_rotvec()
    np.testing.assert_allclose(rel, [np.radians(3), 0, 0], atol=1e-12)
    # a zero offset leaves the pose table exactly as written
    assert spec.document(v[0])["cables"][0]["end_a"] == spec.base["cables"][0]["end_a"]


def test_latin_sampling_is_seeded_and_stratified(tmp_path):
    body = """
        [sampling]
        mode = "latin"
        n = 20
        seed = 7
        [[vary]]
        key = "settings.friction"
        range = [0.3, 0.7]
        [[vary]]
        key = "cables.EI1"
        distribution = "normal"
        mean = "0.3 N*m^2"
        std = "0.02 N*m^2"
        """
    a = load_sweep(_sweep(tmp_path, body)).variants()
    b = load_sweep(_sweep(tmp_path, body)).variants()
    assert a == b and len(a) == 20
    mu = np.array([x.values[0] for x in a])
    assert mu.min() >= 0.3 and mu.max() < 0.7
    # one sample per stratum of width 0.02
    assert sorted(np.floor((mu - 0.3) / 0.02).astype(int)) == list(range(20))
    ei = np.array([x.values[1] for x in a])
    assert abs(np.median(ei) - 0.3) < 0.02


BAD = [
    # (sweep file body, head, fragments of the one-line message)
    ('[[vary]]\nkey = "settings.friction"\nvalues = [0.3]\n', 'schema = "cablegrasp.sweep/1"\n'
     'scenarios = "study.toml"\n', ["scenarios", "did you mean 'scenario'"]),
    ('[[vary]]\nkey = "settings.friction"\nvalues = [0.3]\n',
     'schema = "cablegrasp.sweep/2"\nscenario = "study.toml"\n', ["schema", "cablegrasp.sweep/1"]),
    ('[[vary]]\nkey = "settings.friction"\nvalues = [0.3]\n',
     'schema = "cablegrasp.sweep/1"\nscenario = "nothere.toml"\n', ["scenario", "not found"]),
    ('[[vary]]\nkey = "settings.frictoin"\nvalues = [0.3]\n', HEAD,
     ["vary[0].key", "settings.frictoin", "did you mean 'friction'"]),
    ('[[vary]]\nkey = "cables[cable 9].length"\nvalues = ["0.3 m"]\n', HEAD,
     ["vary[0].key", "cable 9", "did you mean 'cable 1'"]),
    ('[[vary]]\nkey = "settings.friction"\nvalue = [0.3]\n', HEAD,
     ["vary[0].value", "did you mean 'values'"]),
    ('[[vary]]\nkey = "settings.friction"\nrange = [0.3, 0.7]\n', HEAD,
     ["vary[0].count", "count"]),
    ('[[vary]]\nkey = "cables.EI1"\nvalues = ["0.2 N", "0.3 N"]\n', HEAD,
     ["vary[0]", "cables.EI1", "bending stiffness"]),
    ('[[vary]]\nkey = "settings.friction"\nvalues = [0.3, -0.1]\n', HEAD,
     ["vary[0]", "settings.friction = -0.1", "must not be negative"]),
    ('[[vary]]\nkey = "cables.end_a.dz"\nvalues = ["1 mm"]\n', HEAD,
     ["vary[0].key", "pose offset", "not a pose"]),
    ('[[vary]]\nkey = "cables.end_a.mating.rx"\nvalues = [1, 2]\n', HEAD,
     ["vary[0]", "rx", "unit"]),
    ('[sampling]\nmode = "latin"\n[[vary]]\nkey = "settings.friction"\nrange = [0.3, 0.7]\n',
     HEAD, ["sampling.n", "n ≥ 1"]),
    ('[[vary]]\nkey = "settings.friction"\ndistribution = "normal"\nmean = 0.5\nstd = 0.1\n',
     HEAD, ["vary[0].distribution", "sampling"]),
    ('[[vary]]\nkey = "cables.EI1"\nvalues = ["0.2 N*m^2"]\n[[vary]]\nkey = "cables.EI2"\n'
     'values = ["0.3 N*m^2"]\nwith = ["cables[cable 1].EI1"]\n', HEAD,
     ["vary[0]", "more than one"]),
    ('[[vary]]\nkey = "settings.pressure"\nvalues = ["uniform", "hretz"]\n', HEAD,
     ["vary[0]", "hretz", "did you mean 'hertz'"]),
    ('[[vary]]\nkey = "cables.EI1"\nvalues = ["0.2 N*m^2", 0.3]\n', HEAD,
     ["vary[0].values[1]", "no unit"]),
]


@pytest.mark.parametrize("body,head,fragments", BAD, ids=[f"bad{i}" for i in range(len(BAD))])
def test_bad_sweep_file_exit_2(tmp_path, capsys, body, head, fragments):
    path = write_tiny(tmp_path, head + body)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err
    assert err.startswith("error: ") and str(path) in err, err
    for frag in fragments:
        assert frag in err, (frag, err)


def test_check_subprocess_ok_and_bad(tmp_path):
    good = write_tiny(tmp_path / "good")
    r = subprocess.run([sys.executable, "-m", "solver", "check", str(good)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "4 variant(s)" in r.stdout and "OK: sweep is valid." in r.stdout
    bad = write_tiny(tmp_path / "bad", HEAD + '[[vary]]\nkey = "setings.friction"\n'
                                              'values = [0.3]\n')
    r = subprocess.run([sys.executable, "-m", "solver", "check", str(bad)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "vary[0].key" in r.stderr and "did you mean 'settings'" in r.stderr


def _square_but_die_once(item):
    """Kill this worker process the first time item 2 comes (marker file), else square."""
    import os
    import signal
    from pathlib import Path

    marker, i = item
    if i == 2 and not Path(marker).exists():
        Path(marker).write_text("died")
        os.kill(os.getpid(), signal.SIGKILL)
    return i * i


def test_pool_replaces_a_killed_worker_and_loses_nothing(tmp_path):
    from solver.sweep.executor import PoolExecutor

    seen = []
    with PoolExecutor(2) as ex:
        out = list(ex.map(_square_but_die_once, [(str(tmp_path / "m"), i) for i in range(6)],
                          progress=lambda d, n: seen.append((d, n))))
    assert (tmp_path / "m").exists()  # a worker did die
    assert sorted(out) == [(i, i * i) for i in range(6)]  # every item once
    assert seen[-1] == (6, 6)


def test_cancel_stops_the_map(tmp_path):
    from solver.errors import Cancelled
    from solver.sweep.executor import SerialExecutor

    got = []
    with pytest.raises(Cancelled):
        for i, r in SerialExecutor().map(abs, range(10), cancel=lambda: len(got) >= 3):
            got.append((i, r))
    assert got == [(0, 0), (1, 1), (2, 2)]


def test_store_ignores_half_written_variants(tmp_path):
    from solver.sweep.store import SweepStore

    spec = load_sweep(write_tiny(tmp_path))
    store = SweepStore(tmp_path / "out", spec, 4)
    store.open()
    (store.variants / ".tmp-0003-x").mkdir()  # a write interrupted before its rename
    (store.variants / ".tmp-0003-x" / "grasp_forces.csv").write_text("cable,")
    (store.variants / "0002").mkdir()  # not written by the sweep (no outcome.json)
    store.open()  # resume
    assert not (store.variants / ".tmp-0003-x").exists()
    assert store.completed() == {}


def _cand(model, mass, grip, req, passes, limiting, fz=1.0):
    return {"cable": "c", "gripper": "a", "surface_pair": "SP1", "vendor": "V",
            "model": model, "part_number": "", "mass": mass, "required_force": req,
            "design_force": 2 * req, "grip_force": grip, "permissible_force": float("inf"),
            "guide_max": {"Fz": fz, "Mx": 0.1, "My": 0.0, "Mz": 0.0}, "passes": passes,
            "limiting": limiting, "margins": {"grip": (grip - 2 * req) / grip * 100},
            "recommended": False}


def test_selection_uses_the_worst_variant():
    from solver.sweep.selection import combine
    from solver.sweep.task import VariantOutcome

    outcomes = {
        1: VariantOutcome(1, None, candidates=[_cand("small", 0.3, 50, 20, True, "grip 20 %"),
                                               _cand("big", 0.9, 200, 20, True, "grip 80 %")]),
        2: VariantOutcome(2, None, candidates=[
            _cand("small", 0.3, 50, 30, False, "grip 60 N > 50 N", fz=5.0),
            _cand("big", 0.9, 200, 30, True, "grip 70 %", fz=5.0)]),
    }
    sel = combine(outcomes)
    small, big = sel.candidates
    assert (small.passes, big.passes) == (False, True)
    assert small.limiting == "variant 2: grip 60 N > 50 N"
    assert big.required_force == 30 and big.design_force == 60 and big.guide_max["Fz"] == 5.0
    assert big.recommended and not small.recommended
    assert big.limiting == "variant 2: grip 70 %"  # the smallest margin
    assert sel.lines[0].startswith("Buy V big for cable c, gripper a, surface pair SP1: worst "
                                   "case over the variants 30.0 N")
    # a failed variant leaves no model certified
    outcomes[3] = VariantOutcome(3, "rod failed")
    sel = combine(outcomes)
    assert not any(c.passes for c in sel.candidates)
    assert sel.lines[0].startswith("No catalogue model passes in every variant")


def test_progress_bar_on_a_terminal_and_lines_per_10_percent_otherwise():
    import io

    from solver.sweep.command import Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    tty = Terminal()
    p = Progress(stream=tty)
    for k in range(0, 21):
        p(k, 20)
    p.close()
    assert "20/20" in tty.getvalue() and "variant" in tty.getvalue()
    pipe = io.StringIO()
    p = Progress(stream=pipe)
    for k in (4, 5, 6, 13, 20):  # resumed at 4 of 20; then 3 results, a jump, the end
        p(k, 20)
    lines = pipe.getvalue().splitlines()
    assert [line.split("%")[0].split()[-1] for line in lines] == ["30", "60", "100"]
    assert all("ETA" in line for line in lines)
