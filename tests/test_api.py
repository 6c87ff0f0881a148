"""The study API: stages, plain picklable data, progress from work done, one Cancelled."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import multiprocessing
import pickle
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest

import solver
from solver import study
from solver.errors import Cancelled
from solver.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "samples" / "battery_modules" / "battery_modules_cu.toml"


@pytest.fixture(scope="module")
def reference():
    sc = load_scenario(REFERENCE)
    return sc, study.run_study(sc)


def numbers(cab: study.CableResult) -> dict:
    """Every number of a cable result, keyed for comparison."""
    out = {}
    for g, gr in cab.grippers.items():
        out[g, "wrench"] = gr.wrench_cci
        for pf in gr.pairs:
            out[g, pf.surface_pair] = np.concatenate([pf.forces, [pf.mating_only],
                                                      pf.forces_6dls, [pf.mating_only_6dls]])
    return out


def assert_same_numbers(a: study.CableResult, b: study.CableResult) -> None:
    na, nb = numbers(a), numbers(b)
    assert na.keys() == nb.keys()
    for k in na:
        np.testing.assert_array_equal(na[k], nb[k], err_msg=str(k))
    assert a.status == b.status


def test_public_entry_points():
    from solver import load_scenario as ls
    from solver import run_study as rs

    assert rs is study.run_study and ls is load_scenario
    assert {"load_scenario", "run_study", "prepare", "solve_cable", "Prepared",
            "StudyResult", "Cancelled", "InputError", "SolveError"} <= set(solver.__all__)
    with pytest.raises(AttributeError):
        _ = solver.no_such_thing


def test_result_pickles_to_the_same_bytes(reference):
    _, res = reference
    blob = pickle.dumps(res)
    back = pickle.loads(blob)
    assert pickle.dumps(back) == blob
    for a, b in zip(res.cables, back.cables, strict=True):
        assert_same_numbers(a, b)


def test_pickled_result_holds_no_path_of_this_machine(reference, tmp_path):
    """Pickled, the result's scenario names its files as the TOML does (relative to the
    scenario's folder); rebased below a copy of the sample folder they resolve there."""
    from solver.scenario import portable, rebased

    sc, res = reference
    back = pickle.loads(pickle.dumps(res)).scenario
    paths: list[Path] = []
    portable._map_paths(back, lambda p: paths.append(p) or p)
    assert len(paths) >= 4 and not any(p.is_absolute() for p in paths), paths
    assert back.path == Path(REFERENCE.name)
    assert back.plugs[0].mesh == Path("../../resources/plugs/hv50/plug.stl")
    assert back == dataclasses.replace(back, path=None)  # the rest compares equal ...
    moved = tmp_path / "samples" / "battery_modules"
    again = rebased(back, moved)
    assert again.path == moved / REFERENCE.name
    assert again.plugs[0].mesh == tmp_path / "resources" / "plugs" / "hv50" / "plug.stl"
    assert rebased(back, REFERENCE.parent) == sc  # ... to the scenario it came from


def test_prepared_pickles_to_the_same_bytes(reference):
    sc, _ = reference
    prep = study.prepare(sc)
    blob = pickle.dumps(prep)
    assert pickle.dumps(pickle.loads(blob)) == blob


def test_stages_compose_to_run_study(reference):
    sc, res = reference
    prep = study.prepare(sc)
    for cab in res.cables:
        assert_same_numbers(study.solve_cable(prep, cab.name), cab)


def test_prepare_reuses_contact_models_for_a_cable_variant(reference):
    """Changing a cable parameter rebuilds no contact model; only that cable changes."""
    sc, res = reference
    prep = study.prepare(sc)
    cable = sc.cables[0]
    stiffer = dataclasses.replace(cable, parameters={**cable.parameters,
                                                     "EI1": 2 * cable.parameters["EI1"]})
    variant = dataclasses.replace(sc, cables=(stiffer, *sc.cables[1:]))
    prep2 = study.prepare(variant)
    assert all(prep2.pair_models[k] is prep.pair_models[k] for k in prep.pair_models)
    changed = study.solve_cable(prep, stiffer)
    before = res.cable(cable.name).grippers["a"].pairs[0].forces
    after = changed.grippers["a"].pairs[0].forces
    assert not np.array_equal(before, after)
    # a friction change is a different contact model
    other = dataclasses.replace(sc, settings=dataclasses.replace(sc.settings, friction=0.4))
    assert study.model_key(other, sc.plugs[0], sc.plugs[0].surface_pairs[0]) != \
        study.model_key(sc, sc.plugs[0], sc.plugs[0].surface_pairs[0])


def _solve_in_worker(blob: bytes, cable: str) -> bytes:
    prep = pickle.loads(blob)
    return pickle.dumps(study.solve_cable(prep, cable))


def test_worker_process_solves_from_a_pickled_prepared_without_mesh_files(tmp_path):
    """A fresh process (spawned: no cache, no files) gives bit-identical numbers."""
    shutil.copytree(ROOT / "resources" / "plugs", tmp_path / "resources" / "plugs")
    shutil.copytree(REFERENCE.parent, tmp_path / "samples" / "battery_modules")
    sc = load_scenario(tmp_path / "samples" / "battery_modules" / REFERENCE.name)
    sc = dataclasses.replace(sc, cables=sc.cables[1:2],
                             settings=dataclasses.replace(sc.settings, waypoints=5))
    study.clear_model_cache()  # build the models from the copied files
    prep = study.prepare(sc)
    here = study.solve_cable(prep, "cable 2")
    blob = pickle.dumps(prep)
    shutil.rmtree(tmp_path / "resources")
    shutil.rmtree(tmp_path / "samples")
    assert not Path(sc.plugs[0].mesh).exists()
    ctx = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=ctx) as pool:
        out = pickle.loads(pool.submit(_solve_in_worker, blob, "cable 2").result(timeout=300))
    assert_same_numbers(out, here)
    assert out.n_waypoints == 5 and out.grippers["a"].pairs


def test_progress_counts_work_done(reference):
    sc, _ = reference
    small = dataclasses.replace(sc, cables=sc.cables[:1])
    study.prepare(small)  # contact models in the cache: no model-building units below
    seen: list[tuple[float, str]] = []
    study.run_study(small, progress=lambda f, m: seen.append((f, m)))
    fracs = [f for f, _ in seen]
    assert fracs == sorted(fracs) and fracs[-1] == 1.0
    rod = [(f, m) for f, m in seen if "cable mechanics" in m]
    # the phase announced before the first waypoint, then one report per waypoint solved
    assert rod[0][1].endswith(f"waypoint 0/{sc.settings.waypoints}")
    rod = [f for f, _ in rod[1:]]
    assert len(rod) == sc.settings.waypoints
    # one unit per waypoint solved and per force evaluation: the rod share is
    # N / (N + pairs * 2 * (N + 2)) of the cable's work (models came from the cache)
    n, pairs = sc.settings.waypoints, 8
    assert rod[-1] == pytest.approx(n / (n + pairs * 2 * (n + 2)))


@pytest.mark.parametrize("phase", ["contact model", "cable mechanics", "grasp forces"])
def test_cancel_in_each_phase_raises_the_one_cancelled(reference, phase):
    sc, _ = reference
    if phase == "contact model":
        study.clear_model_cache()
    state = {"armed": False}

    def progress(frac, msg):
        if phase in msg:
            state["armed"] = True

    def cancel():
        return state["armed"]

    with pytest.raises(Cancelled) as exc:
        study.run_study(sc, progress=progress, cancel=cancel)
    assert type(exc.value) is solver.errors.Cancelled
    assert state["armed"]


STRETCH_STUDY = """\
schema = "cablegrasp.scenario/1"
name = "stretch"

[settings]
elements = 20
gravity = [0, 0, 0]

[[plugs]]
name = "box plug"
mesh = "plug.stl"
mesh_unit = "mm"
cci = { position = ["0 mm", "0 mm", "-50 mm"], rpy = ["180 deg", "0 deg", "0 deg"] }

[[plugs.surface_pairs]]
name = "SP1"
jaw_a = "sp1_a.stl"
jaw_b = "sp1_b.stl"

[[cables]]
name = "pulled"
EA = "1 MN"
EI1 = "0.5 N*m^2"
EI2 = "0.5 N*m^2"
GJ = "0.35 N*m^2"
rho_L = "0.62 kg/m"
length = "0.3 m"
plug_a = "box plug"
"""


def test_status_marks_an_overstretched_waypoint(scenario_dir):
    """End B pulled 1.5 % beyond the cable length at WP 2: the CSV rows, the JSON and the
    governing summary say so; WP 1 (stress-free) is ok."""
    import csv
    import io
    import json

    from solver.governing import pair_summaries
    from solver.results_io import csv_text, results_json

    text = STRETCH_STUDY
    for z in (0.3, 0.3 * 1.015):  # end B's CCI (= EC, no plug) straight below CCI A
        text += ("\n[[cables.waypoints]]\nend_a = { position = [0, 0, 0], rpy = "
                 "[\"0 deg\", \"0 deg\", \"0 deg\"] }\n"
                 f"end_b = {{ position = [0, 0, {-0.05 - z!r}], rpy = "
                 "[\"0 deg\", \"0 deg\", \"0 deg\"] }\n")
    path = scenario_dir / "stretch.toml"
    path.write_text(text)
    res = study.run_study(load_scenario(path))
    cab = res.cable("pulled")
    assert cab.status[0] == "ok" and cab.status[1].startswith("overstretched")
    rows = list(csv.DictReader(io.StringIO(csv_text(res))))
    by = {(r["gripper"], r["surface_pair"], r["waypoint"]): r["status"] for r in rows}
    assert by["a", "SP1", "1"] == "ok"
    assert by["a", "SP1", "2"].startswith("overstretched")
    assert by["a", "SP1", "3*"].startswith("overstretched")  # rests on WP 2
    assert by["a", "SP1", "mating-only"] == "ok"
    assert by["b", "-", "2"].startswith("overstretched")
    doc = json.loads(results_json(res))
    assert doc["cables"][0]["status"] == cab.status
    s = next(x for x in pair_summaries(res) if x.gripper == "a")
    assert s.at in ("2", "3*") and not s.valid and "overstretched" in s.status
    assert s.invalid == ("2", "3*")


def test_solve_cable_without_the_6dls_companion(reference):
    sc, res = reference
    prep = study.prepare(sc)
    quick = study.solve_cable(prep, "cable 3", six_dls=False)
    full = res.cable("cable 3")
    for g in "ab":
        for a, b in zip(quick.grippers[g].pairs, full.grippers[g].pairs, strict=True):
            np.testing.assert_array_equal(a.forces, b.forces)
            assert np.isnan(a.forces_6dls).all() and np.isnan(a.mating_only_6dls)
            assert np.isfinite(b.forces_6dls).all()


def test_each_jaw_gets_its_own_friction(scenario_dir):
    """Planar box jaws (faces x = ±15 mm), F = 75 N along EC -z. Through the contact centre
    (WP 2) the moment about y forces equal friction shares, so the jaw with the smaller μ
    governs: f = F / (2 min μ). Applied at x = -5 mm (WP 1) the shares can be μ_A : μ_B,
    so f = F / (μ_A + μ_B) when μ = (0.2, 0.4); with equal μ the shares must then be
    25 N : 50 N, f = 50 N / μ. Hand-derived from the force and moment balance."""
    (scenario_dir / "table.csv").write_text(  # CCI frame (x_EC, -y_EC, -z_EC; 50 mm back)
        "waypoint,gripper,Fx_N,Fy_N,Fz_N,Tx_Nm,Ty_Nm,Tz_Nm\n"
        "1,a,0,0,75,0,0.375,0\n2,a,0,0,75,0,0,0\n")
    text = (scenario_dir / "study.toml").read_text()
    head, _, _ = text.partition("[[cables]]")
    head = head.replace('jaw_b = "sp1_b.stl"\n',
                        'jaw_b = "sp1_b.stl"\nfriction = [0.2, 0.4]\n', 1)
    head += textwrap.dedent("""\
        [[plugs.surface_pairs]]
        name = "SP1 same mu"
        jaw_a = "sp1_a.stl"
        jaw_b = "sp1_b.stl"
        friction = 0.25

        [[plugs.surface_pairs]]
        name = "SP1 default"
        jaw_a = "sp1_a.stl"
        jaw_b = "sp1_b.stl"

        [[cables]]
        name = "measured"
        type = "HV-50-Cu"
        length = "0.3 m"
        plug_a = "box plug"
        wrench_table = "table.csv"
        """)
    path = scenario_dir / "friction.toml"
    path.write_text(head)
    sc = load_scenario(path)
    assert sc.plugs[0].surface_pairs[0].friction == (0.2, 0.4)
    expected = {"SP1": (125.0, 187.5), "SP1 same mu": (200.0, 150.0),
                "SP1 default": (100.0, 75.0)}
    for method in ("exact", "exact-conic"):
        gr = study.run_study(sc, method=method).cable("measured").grippers["a"]
        for name, (wp1, wp2) in expected.items():
            got = gr.pair(name).forces[:2]
            assert got == pytest.approx([wp1, wp2], rel=1e-5), (method, name)
    model = study.prepare(sc).pair_models[("box plug", "SP1")]
    assert [j.mu for j in model.jaws] == [0.2, 0.4]
    from solver.scenario import dumps_scenario

    (scenario_dir / "again.toml").write_text(dumps_scenario(sc, scenario_dir))
    again = load_scenario(scenario_dir / "again.toml")
    assert [sp.friction for sp in again.plugs[0].surface_pairs] == \
        [sp.friction for sp in sc.plugs[0].surface_pairs] == [(0.2, 0.4), None, (0.25, 0.25),
                                                              None]


def test_a_breakdown_in_the_rod_solver_is_a_solve_error_naming_cable_and_waypoint(
        reference, monkeypatch):
    import solver.rod

    sc, _ = reference

    def breaks_at_wp3(props, elements, ca, cb, *, gravity, progress, cancel, options,
                      tip_mass, tip_offset):
        progress(1, len(ca))
        progress(2, len(ca))
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(solver.rod, "solve_path", breaks_at_wp3)
    with pytest.raises(solver.errors.SolveError) as exc:
        study.run_study(sc)
    err = exc.value
    assert (err.cable, err.waypoint) == ("cable 1", 3)
    assert str(err) == "cable 'cable 1', WP 3: cable mechanics failed: Singular matrix"


def test_cable_results_hold_no_path_of_this_machine(reference):
    """What a worker sends back, and the file hashes, name no absolute path; only the
    input echo (StudyResult.scenario) keeps the scenario as it was loaded."""
    import json

    from solver.results_io import results_json

    _, res = reference
    here = str(ROOT).encode()
    for cab in res.cables:
        assert here not in pickle.dumps(cab)
    assert res.inputs and not any(Path(k).is_absolute() for k in res.inputs)
    assert "battery_modules_cu.toml" in res.inputs
    assert "../../resources/plugs/hv50/plug.stl" in res.inputs
    doc = json.loads(results_json(res))
    assert doc["provenance"]["sha256"] == res.inputs
