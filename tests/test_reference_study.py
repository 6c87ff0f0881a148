"""The paper's findings (section 4), reproduced on the battery-module reference scene."""

from pathlib import Path

import numpy as np
import pytest

from solver.scenario import load_scenario
from solver.study import run_study

SAMPLES = Path(__file__).resolve().parent.parent / "samples" / "battery_modules"


@pytest.fixture(scope="module")
def studies():
    return {v: run_study(load_scenario(SAMPLES / f"battery_modules_{v}.toml"))
            for v in ("cu", "al", "adapted")}


def forces(res, cable, gripper, pair) -> np.ndarray:
    """WPs 1..15 and 16*."""
    return np.asarray(res.cable(cable).grippers[gripper].pair(pair).forces)


def cable_max(res, cable) -> float:
    c = res.cable(cable)
    return max(pf.forces.max() for g in c.grippers.values() for pf in g.pairs)


CABLES = ("cable 1", "cable 2", "cable 3")


def test_every_waypoint_converged(studies):
    for res in studies.values():
        for c in res.cables:
            assert all(s.converged and not s.overstretch for s in c.rod), c.name
            for g in c.grippers.values():
                for pf in g.pairs:
                    assert np.all(np.isfinite(pf.forces)), (c.name, pf.surface_pair)


def test_removal_waypoints_need_no_force(studies):
    res = studies["cu"]
    for cable in CABLES:
        early = max(forces(res, cable, g, p)[:4].max() for g in "ab"
                    for p in ("SP1", "SP2", "SP3", "SP4"))
        assert early < 0.01 * cable_max(res, cable)


def test_shorter_cable_needs_clearly_more(studies):
    res = studies["cu"]
    assert cable_max(res, "cable 1") > 1.5 * cable_max(res, "cable 2")


@pytest.mark.parametrize("better,worse", [("SP2", "SP1"), ("SP4", "SP3"), ("SP3", "SP1"),
                                          ("SP4", "SP2")])
def test_pair_ranking_for_most_waypoints(studies, better, worse):
    """Non-planar below its planar twin, near-CCI below far, for most loaded waypoints."""
    res = studies["cu"]
    wins = []
    for cable in CABLES:
        for g in "ab":
            wins.append(forces(res, cable, g, better)[4:] < forces(res, cable, g, worse)[4:])
    assert np.mean(np.concatenate(wins)) > 0.6


def test_mating(studies):
    res = studies["cu"]
    for cable in CABLES:
        for g in "ab":
            gr = res.cable(cable).grippers[g]
            for pf in gr.pairs:
                assert pf.forces[-1] >= pf.mating_only - 1e-9
            assert gr.pair("SP1").mating_only == pytest.approx(75.0, rel=1e-6)
            assert gr.pair("SP3").mating_only == pytest.approx(75.0, rel=1e-6)


def test_cable_3_grippers_differ(studies):
    res = studies["cu"]
    diffs = [abs(forces(res, "cable 3", "a", p).max() - forces(res, "cable 3", "b", p).max())
             / forces(res, "cable 3", "a", p).max() for p in ("SP1", "SP2", "SP3", "SP4")]
    assert max(diffs) > 0.05
    # cable 1 is mirror-symmetric: its grippers agree
    for p in ("SP1", "SP2"):
        np.testing.assert_allclose(forces(res, "cable 1", "a", p), forces(res, "cable 1", "b", p),
                                   rtol=1e-3, atol=1e-3)


def test_adapted_trajectory_lowers_cable_1_peak(studies):
    for p in ("SP1", "SP2"):
        ref = forces(studies["cu"], "cable 1", "a", p)[4:12].max()
        adapted = forces(studies["adapted"], "cable 1", "a", p)[4:12].max()
        assert adapted < 0.9 * ref


def test_copper_and_aluminium_similar_where_bending_dominates(studies):
    for cable in ("cable 1", "cable 2"):
        for g in "ab":
            for p in ("SP1", "SP2", "SP3", "SP4"):
                cu = forces(studies["cu"], cable, g, p)
                al = forces(studies["al"], cable, g, p)
                assert np.max(np.abs(al - cu)) < 0.2 * cu.max()
