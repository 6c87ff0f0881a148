"""The built-in discretisation check (``settings.verify``, ``run --verify``; solver.verify).

Cases: cable 1 of the reference study (HV-50-Cu, 0.3 m, the paper's 180° bend) at its
100 elements changes by 0.03 % at 2× elements and sub-steps (no flag, ≤ 1 %); at 6
elements by 7–9 % (flagged, the status says how much). The measure converges at second
order (the element's order): the ratio of the changes at 6 and 100 elements is
(100/6)² within a factor 1.5.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from solver.errors import InputError
from solver.library import SAMPLES
from solver.scenario import load_scenario, save_scenario
from solver.study import prepare, solve_cable
from solver.verify import (
    FLOOR_FRACTION,
    THRESHOLD,
    compare_solutions,
    refined_options,
    wrench_change,
)

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = SAMPLES / "battery_modules" / "battery_modules_cu.toml"
FLAG = re.compile(r"discretisation: wrench on end ([ab]) changes ([0-9.]+) % at 2× elements "
                  r"and sub-steps")


def reference_cable_1(elements: int, pairs: bool = False, verify: bool = True):
    """The reference scenario reduced to cable 1 (surface pairs dropped unless ``pairs``:
    the check is about the rod)."""
    sc = load_scenario(REFERENCE)
    plugs = sc.plugs if pairs else tuple(dataclasses.replace(p, surface_pairs=())
                                         for p in sc.plugs)
    return dataclasses.replace(sc, settings=dataclasses.replace(
        sc.settings, elements=elements, verify=verify), plugs=plugs, cables=sc.cables[:1])


@pytest.fixture(scope="module")
def checked():
    """cable 1 solved with the check at 100 (the study's count) and at 6 elements."""
    return {n: solve_cable(prepare(reference_cable_1(n)), "cable 1") for n in (100, 6)}


def test_reference_cable_at_its_elements_passes(checked):
    cab = checked[100]
    d = cab.discretisation
    assert (d.elements, d.elements_fine, d.substep_factor) == (100, 200, 2)
    assert set(d.change) == {"a", "b"}
    for g in "ab":
        assert np.all(np.isfinite(d.change[g]))
        assert d.change[g].max() <= THRESHOLD  # measured 2.9e-4
    assert d.flags == [""] * cab.n_waypoints
    assert cab.status == ["ok"] * cab.n_waypoints
    # the refined solve took at least as many sub-steps at every waypoint, more in total
    assert all(f >= c for c, f in zip(d.substeps, d.substeps_fine, strict=True))
    assert sum(d.substeps_fine) > sum(d.substeps)
    assert "verify_s" in cab.timings


def test_few_elements_are_flagged_with_the_change(checked):
    cab = checked[6]
    d = cab.discretisation
    worst = np.maximum(d.change["a"], d.change["b"])
    flagged = [k for k in range(cab.n_waypoints) if worst[k] > THRESHOLD]
    assert len(flagged) >= cab.n_waypoints // 2  # measured: WP 5-15, 7.1-9.0 %
    for k in range(cab.n_waypoints):
        m = FLAG.search(cab.status[k])
        if k in flagged:
            assert m is not None, cab.status[k]
            g, pct = m.group(1), float(m.group(2))
            assert pct == pytest.approx(100 * worst[k], rel=5e-3)  # printed to 3 digits
            assert d.change[g][k] == worst[k]
        else:
            assert m is None and cab.status[k] == "ok"
    # second order: the change falls with (elements)^2
    ratio = checked[6].discretisation.max_change / checked[100].discretisation.max_change
    assert (100 / 6) ** 2 / 1.5 < ratio < 1.5 * (100 / 6) ** 2


def test_change_is_the_refined_solve_s(checked):
    """The stored change is |Δw|_L / |w_fine|_L of an independent refined solve."""
    from solver.rod import RodProperties, solve_path

    sc = reference_cable_1(6)
    prep = prepare(sc)
    plan = prep.plan("cable 1")
    cab = plan.cable
    p = cab.parameters
    props = RodProperties(p["EA"], p["EI1"], p["EI2"], p["GJ"], p["rho_L"], cab.length)
    fine = solve_path(props, 12, *plan.clamps, gravity=sc.settings.gravity,
                      options=refined_options())
    k = int(np.argmax(checked[6].discretisation.change["a"]))
    coarse = checked[6].rod[k]
    scale = np.r_[np.ones(3), np.ones(3) / cab.length]
    expect = np.linalg.norm((coarse.wrench_a - fine[k].wrench_a) * scale) / np.linalg.norm(
        fine[k].wrench_a * scale)
    assert checked[6].discretisation.change["a"][k] == pytest.approx(expect, rel=1e-9)


def test_verify_off_by_default():
    sc = load_scenario(REFERENCE)
    assert sc.settings.verify is False
    assert sc.cables[0].grippers == ("a", "b")


def test_settings_verify_is_read(tmp_path):
    path = tmp_path / "v.toml"
    path.write_text('''schema = "cablegrasp.scenario/1"
name = "v"
[settings]
verify = true
[[cables]]
name = "c"
type = "HV-50-Cu"
length = "0.3 m"
[[cables.waypoints]]
end_a = { position = [0, 0, 0], rpy = ["0 deg", "0 deg", "0 deg"] }
end_b = { position = [0, 0, 0.3], rpy = ["180 deg", "0 deg", "0 deg"] }
''')
    assert load_scenario(path).settings.verify is True
    path.write_text(path.read_text().replace("verify = true", "verify = 1"))
    with pytest.raises(InputError, match="expected true or false") as exc:
        load_scenario(path)
    assert exc.value.field == "settings.verify"


# ------------------------------------------------------------------------------ measure
def test_wrench_change_scales_torque_by_length_and_has_a_floor():
    L = 0.5
    # a torque counts as the force pair across the length: 1 N·m at L = 0.5 m ~ 2 N
    assert wrench_change([0, 0, 0, 1.0, 0, 0], [0, 0, 0, 1.1, 0, 0], L, 1e-6) == \
        pytest.approx(0.1 / 1.1)
    assert wrench_change([2.0, 0, 0, 1.0, 0, 0], [2.0, 0, 0, 0, 0, 0], L, 1e-6) == \
        pytest.approx(2.0 / 2.0)
    # an unloaded end: the difference is measured against the floor, not divided by zero
    assert wrench_change(np.zeros(6), np.zeros(6), L, 1e-3) == 0.0
    assert wrench_change([1e-6, 0, 0, 0, 0, 0], np.zeros(6), L, 1e-3) == pytest.approx(1e-3)
    assert math.isnan(wrench_change(None, np.zeros(6), L, 1e-3))
    assert math.isnan(wrench_change(np.full(6, np.nan), np.zeros(6), L, 1e-3))
    assert FLOOR_FRACTION <= 1e-2


def _sol(converged: bool, w_a, w_b=None, reason=""):
    return SimpleNamespace(converged=converged, reason=reason, wrench_a=np.asarray(w_a, float),
                           wrench_b=None if w_b is None else np.asarray(w_b, float))


def test_compare_flags_changes_and_unchecked_waypoints():
    w = [1.0, 0, 0, 0, 0, 0]
    coarse = [_sol(True, w, w), _sol(True, [1.03, 0, 0, 0, 0, 0], w), _sol(True, w, w),
              _sol(False, np.full(6, np.nan), np.full(6, np.nan), "x")]
    fine = [_sol(True, w, w), _sol(True, w, [1.0, 0, 0, 0, 0, 0.2]),
            _sol(False, np.full(6, np.nan), np.full(6, np.nan), "no equilibrium"), _sol(True, w, w)]
    change, flags = compare_solutions(coarse, fine, ("a", "b"), 1.0, 1e-6)
    assert flags[0] == ""
    # end b changed 0.2 N·m / |(1 N, 0.2 N·m)| = 19.6 %: the larger of the two ends is named
    assert flags[1] == "discretisation: wrench on end b changes 19.6 % at 2× elements and " \
                       "sub-steps"
    assert change["a"][1] == pytest.approx(0.03)
    assert flags[2].startswith("discretisation: not checked") and "no equilibrium" in flags[2]
    assert flags[3] == ""  # the study's own solve failed: its status says so already
    free = compare_solutions(coarse[:2], fine[:2], ("a",), 1.0, 1e-6)
    assert set(free[0]) == {"a"} and free[1][1].startswith("discretisation: wrench on end a")


# ------------------------------------------------------------------------------ CLI
def test_run_verify_flag_puts_the_flag_into_the_outputs(tmp_path):
    sc = reference_cable_1(6, pairs=True, verify=False)
    plug = dataclasses.replace(sc.plugs[0], surface_pairs=sc.plugs[0].surface_pairs[:1])
    path = save_scenario(dataclasses.replace(sc, plugs=(plug,)), tmp_path / "ref6.toml",
                         backup=False)
    assert load_scenario(path).settings.verify is False
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "solver", "run", str(path), "--out", str(out),
                           "--verify", "--quiet"], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    with open(out / "grasp_forces.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    by_wp = {(r["gripper"], r["waypoint"]): r["status"] for r in rows}
    assert by_wp[("a", "1")] == "ok"
    assert FLAG.search(by_wp[("a", "15")]) and FLAG.search(by_wp[("b", "16*")])
    assert by_wp[("a", "mating-only")] == "ok"
    doc = json.loads((out / "results.json").read_text())
    d = doc["cables"][0]["discretisation"]
    assert d["elements"] == 6 and d["elements_fine"] == 12
    assert len(d["relative_change"]["a"]) == 15 and d["max_relative_change"] > THRESHOLD
    assert doc["cables"][0]["status"][14] == by_wp[("a", "15")]
    assert doc["input"]["settings"]["verify"] is True
    assert "discretisation: wrench on end" in proc.stdout  # the run's warnings


def test_checked_result_pickles_canonically(checked):
    import pickle

    blob = pickle.dumps(checked[6])
    again = pickle.loads(blob)
    assert pickle.dumps(again) == blob
    assert again.discretisation.flags == checked[6].discretisation.flags
