"""The persistent cache of derived contact data (solver/cache.py): hits, misses on any
changed byte or parameter, corrupt entries, disabling, concurrent writers, pruning, and
that a run gives the same bytes with and without it."""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

from solver import cache, study
from solver.cache import DiskCache
from solver.cli import main
from solver.scenario import load_scenario


@pytest.fixture
def folder(tmp_path, monkeypatch) -> Path:
    """An empty cache folder, used by every default cache of this test."""
    path = tmp_path / "cache"
    monkeypatch.setenv(cache.DIR_ENV, str(path))
    monkeypatch.delenv(cache.ENV, raising=False)
    study.clear_model_cache()  # the in-process caches would hide the disk's
    yield path
    study.clear_model_cache()


@pytest.fixture
def table_dir(scenario_dir) -> Path:
    """``scenario_dir`` with only its wrench-table cable: the cached data are the plug's and
    the surface pairs', which its rod cables do not change (their rods alone cost ~20 s of
    CPU per study)."""
    path = scenario_dir / "study.toml"
    head, *cables = path.read_text().split("[[cables]]")
    kept = [c for c in cables if 'name = "measured"' in c]
    assert len(kept) == 1
    path.write_text(head + "[[cables]]" + kept[0])
    return scenario_dir


def _entries(path: Path) -> list[Path]:
    return sorted(p for p in path.glob("*/*.pkl") if not p.name.startswith(".tmp-"))


def test_hit_returns_the_stored_value_and_counts(folder):
    disk = DiskCache()
    key = cache.entry_key("demo", ("a", 1.5, None, (2, 3)))
    value = {"x": np.arange(6.0).reshape(2, 3), "name": "SP1"}
    assert disk.load("demo", key) is None and disk.stats.misses == 1
    disk.store("demo", key, value)
    got = DiskCache().load("demo", key)
    np.testing.assert_array_equal(got["x"], value["x"])
    assert got["x"].flags.writeable and got["name"] == "SP1"
    assert disk.stats.writes == 1 and _entries(folder) == [folder / "demo" / f"{key}.pkl"]


def test_keys_differ_for_any_changed_part_and_code():
    base = ("plugs[0]", ("abc", ".stl", 0.001), (1, 2), 0.5)
    key = cache.entry_key("model", base)
    assert cache.entry_key("model", base) == key
    assert cache.entry_key("patches", base) != key  # kind
    assert cache.entry_key("model", base[:3] + (0.5000000000000001,)) != key
    assert cache.entry_key("model", (base[0], ("abc", ".stl", 0.0010000000000000002))
                           + base[2:]) != key
    assert cache.entry_key("model", base[:2] + ((1, 3),) + base[3:]) != key
    assert cache.entry_key("model", base + (cache.NO_FILE,)) is None  # unreadable file


def test_code_of_a_bundle_is_its_executable_and_missing_sources_disable_the_cache(
        monkeypatch, tmp_path):
    """A frozen bundle keeps the solver's modules inside its executable (installer/): the
    executable's stamp identifies the code, and another build gives other keys. Where a
    source is missing otherwise, nothing is cached (entry_key None, so no store)."""
    exe = tmp_path / "cablegrasp-solver"
    exe.write_bytes(b"build 1")
    monkeypatch.setattr(cache.sys, "frozen", True, raising=False)
    monkeypatch.setattr(cache.sys, "executable", str(exe))
    monkeypatch.setattr(cache, "_SOLVER", tmp_path / "no-sources")
    monkeypatch.setattr(cache, "_CODE", [])
    first = cache.entry_key("model", ("x",))
    assert first is not None and cache.entry_key("model", ("x",)) == first
    exe.write_bytes(b"build 2, another size")
    monkeypatch.setattr(cache, "_CODE", [])
    assert cache.entry_key("model", ("x",)) not in (None, first)
    monkeypatch.delattr(cache.sys, "frozen")
    monkeypatch.setattr(cache, "_CODE", [])
    assert cache.code_digest() is None and cache.entry_key("model", ("x",)) is None
    disk = DiskCache(tmp_path / "c")
    disk.store("model", None, 1)
    assert not (tmp_path / "c").exists()
    monkeypatch.setattr(cache, "_CODE", [])


def test_code_digest_covers_the_contact_sources(monkeypatch):
    key = cache.entry_key("model", ("x",))
    monkeypatch.setattr(cache, "_CODE", ["another version of the code"])
    assert cache.entry_key("model", ("x",)) != key
    monkeypatch.setattr(cache, "_CODE", [])
    assert cache.code_digest() == cache.code_digest()
    names = {f.name for name in cache.CODE_FILES for f in
             ((cache._SOLVER / name).rglob("*.py") if (cache._SOLVER / name).is_dir()
              else [cache._SOLVER / name])}
    assert {"pair.py", "patches.py", "mesh.py", "limit_surface.py", "study.py",
            "validation.py", "cache.py"} <= names


def test_file_digest_changes_with_one_byte(tmp_path):
    f = tmp_path / "jaw.stl"
    f.write_bytes(b"solid x\n" + bytes(100))
    before = cache.file_digest(f)
    data = bytearray(f.read_bytes())
    data[50] ^= 1
    st = f.stat()
    f.write_bytes(bytes(data))
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns))  # same size and mtime: content counts
    assert cache.file_digest(f) != before
    assert cache.file_digest(tmp_path / "missing.stl") is None
    assert cache.file_part(tmp_path / "missing.stl") is cache.NO_FILE


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage", "empty", "bad pickle"])
def test_a_corrupt_entry_is_ignored_removed_and_rebuilt(folder, damage):
    disk = DiskCache()
    key = cache.entry_key("demo", ("corrupt", damage))
    disk.store("demo", key, list(range(1000)))
    path = folder / "demo" / f"{key}.pkl"
    blob = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(blob[:-7])
    elif damage == "flip":
        path.write_bytes(blob[:-3] + bytes([blob[-3] ^ 0xFF]) + blob[-2:])
    elif damage == "garbage":
        path.write_bytes(b"not a cache entry at all")
    elif damage == "empty":
        path.write_bytes(b"")
    else:  # a valid checksum over bytes that do not unpickle
        import hashlib

        payload = b"\x80\x05not a pickle"
        path.write_bytes(cache.MAGIC + hashlib.sha256(payload).digest() + payload)
    assert disk.load("demo", key) is None
    assert disk.stats.corrupt == 1 and not path.exists()
    disk.store("demo", key, [1, 2])
    assert disk.load("demo", key) == [1, 2]


def test_disabled_by_the_environment(monkeypatch):
    for off in ("0", "off", "No", "false"):
        monkeypatch.setenv(cache.ENV, off)
        assert not cache.enabled() and cache.default_cache() is None
    monkeypatch.setenv(cache.ENV, "1")
    assert cache.default_cache() is not None


def test_an_unwritable_folder_is_skipped(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    disk = DiskCache(blocker / "cache")  # a folder below a file cannot be made
    disk.store("demo", "k", 1)
    assert disk.load("demo", "k") is None and disk.stats.writes == 0


def _write_many(args) -> int:
    folder, key, seed = args
    disk = DiskCache(folder)
    value = np.full(200_000, float(seed % 3))  # ~1.6 MB: writes take a while
    for _ in range(15):
        disk.store("demo", key, value)
    return disk.stats.writes


def _read_many(args) -> tuple[int, int]:
    folder, key, _ = args
    disk = DiskCache(folder)
    seen = 0
    for _ in range(300):
        got = disk.load("demo", key)
        if got is not None:
            assert got.shape == (200_000,) and np.all(got == got[0])  # one writer's whole value
            seen += 1
    return seen, disk.stats.corrupt


def test_concurrent_writers_and_readers_never_see_a_partial_entry(tmp_path):
    key = cache.entry_key("demo", ("concurrent",))
    ctx = multiprocessing.get_context("spawn" if os.name == "nt" else "fork")
    with ctx.Pool(4) as pool:
        writers = pool.map_async(_write_many, [(tmp_path, key, s) for s in range(3)])
        seen, corrupt = _read_many((tmp_path, key, None))
        assert sum(writers.get(timeout=300)) == 45
    assert corrupt == 0
    assert DiskCache(tmp_path).load("demo", key).shape == (200_000,)
    assert not list((tmp_path / "demo").glob(".tmp-*"))  # no left-over temporary files


def test_pruning_keeps_the_folder_below_its_cap_least_recently_used_first(tmp_path):
    disk = DiskCache(tmp_path, max_size=5_000)
    keys = [cache.entry_key("demo", (k,)) for k in range(8)]
    for k, key in enumerate(keys):
        disk.store("demo", key, bytes(1_000))
        os.utime(tmp_path / "demo" / f"{key}.pkl", (1e9 + k, 1e9 + k))  # distinct ages
        if k == 2:
            assert disk.load("demo", keys[0]) is not None  # used: now the newest
            os.utime(tmp_path / "demo" / f"{keys[0]}.pkl", (1e9 + 2.5, 1e9 + 2.5))
    total = sum(p.stat().st_size for p in _entries(tmp_path))
    assert total <= 5_000 and disk.stats.pruned > 0
    assert disk.load("demo", keys[-1]) is not None  # the newest stays
    assert disk.load("demo", keys[1]) is None  # the oldest unused went first


# ------------------------------------------------------------------ in the study and the run
def _pair(sc):
    plug = sc.plugs[0]
    return plug, plug.surface_pairs[0]


def test_study_keys_follow_file_contents_and_settings(scenario_dir, folder):
    sc = load_scenario(scenario_dir / "study.toml")
    plug, sp = _pair(sc)
    model_key = study.disk_model_key(sc, plug, sp)
    patches_key = study.disk_patches_key(sc, plug, sp)
    assert model_key != patches_key
    other = dataclasses.replace(sc, settings=dataclasses.replace(sc.settings, twists=601))
    assert study.disk_model_key(other, plug, sp) != model_key
    assert study.disk_patches_key(other, plug, sp) == patches_key  # twists: model only
    other = dataclasses.replace(sc, settings=dataclasses.replace(sc.settings, friction=0.51))
    assert study.disk_model_key(other, plug, sp) != model_key
    jaw = Path(sp.jaw_a)
    data = bytearray(jaw.read_bytes())
    data[-10] ^= 1  # one byte of a vertex coordinate
    jaw.write_bytes(bytes(data))
    assert study.disk_patches_key(sc, plug, sp) != patches_key
    assert study.disk_model_key(sc, plug, sp) != model_key
    plug_key = study.plug_facts_key(plug)
    shutil.copy(plug.mesh, scenario_dir / "copy.stl")
    moved = dataclasses.replace(plug, mesh=scenario_dir / "copy.stl")
    assert study.plug_facts_key(moved) == plug_key  # the content counts, not the name
    assert study.plug_facts_key(dataclasses.replace(plug, mesh_unit="m")) != plug_key


def test_a_hit_loads_no_mesh_and_gives_the_same_forces(table_dir, folder, monkeypatch):
    from solver.validation import resolve_mesh_defaults, validate_geometry

    path = table_dir / "study.toml"
    cold = DiskCache()
    sc = resolve_mesh_defaults(load_scenario(path), cold)
    warn_cold = validate_geometry(sc, cold)
    res_cold = study.run_study(sc, disk=cold)
    assert cold.stats.hits == 0 and cold.stats.writes == 1 + 2 + 2  # plug, patches, models
    study.clear_model_cache()

    import solver.contact

    def no_mesh(*args, **kwargs):
        raise AssertionError("a mesh was loaded on a cache hit")

    monkeypatch.setattr(solver.contact, "load_mesh", no_mesh)
    warm = DiskCache()
    sc = resolve_mesh_defaults(load_scenario(path), warm)
    assert validate_geometry(sc, warm) == warn_cold
    res_warm = study.run_study(sc, disk=warm)
    assert warm.stats.hits == 1 + 2 + 2 and warm.stats.writes == 0
    for a, b in zip(res_cold.cables, res_warm.cables, strict=True):
        for g in a.grippers:
            for pa, pb in zip(a.grippers[g].pairs, b.grippers[g].pairs, strict=True):
                assert pickle.dumps((pa.forces, pa.forces_6dls, pa.mating_only)) == \
                    pickle.dumps((pb.forces, pb.forces_6dls, pb.mating_only))


def test_a_changed_patch_file_is_checked_again(scenario_dir, folder):
    """A patch that no longer lies on the plug fails the run's check even though the old
    one is in the cache (its key changed)."""
    from solver.errors import InputError
    from solver.validation import validate_geometry

    disk = DiskCache()
    sc = load_scenario(scenario_dir / "study.toml")
    validate_geometry(sc, disk)
    study.clear_model_cache()
    import trimesh

    jaw = trimesh.load(scenario_dir / "sp1_a.stl")
    jaw.apply_translation([5.0, 0, 0])  # 5 mm off the plug's face
    jaw.export(scenario_dir / "sp1_a.stl")
    with pytest.raises(InputError, match="plug"):
        validate_geometry(load_scenario(scenario_dir / "study.toml"), DiskCache())


def test_run_output_is_byte_identical_with_cold_warm_and_no_cache(table_dir, folder,
                                                                  monkeypatch, capsys):
    monkeypatch.setenv("CABLEGRASP_PLOT_WORKERS", "0")
    scenario_dir = table_dir
    scenario = str(scenario_dir / "study.toml")
    outs = {}
    for name, extra in (("off", ["--no-cache"]), ("cold", []), ("warm", [])):
        study.clear_model_cache()
        out = scenario_dir / f"out_{name}"
        assert main(["run", scenario, "--out", str(out), "--quiet", *extra]) == 0
        outs[name] = out
        if name == "off":
            assert not folder.exists() or not _entries(folder)  # nothing read or written
    assert _entries(folder)
    for name in ("cold", "warm"):
        for rel in ("grasp_forces.csv", *(f"plots/{p.name}" for p in
                                          (outs["off"] / "plots").glob("*.png"))):
            assert (outs[name] / rel).read_bytes() == (outs["off"] / rel).read_bytes(), rel
    text = capsys.readouterr().out
    assert text.count("wrote") == 3


def test_check_does_not_use_the_cache(scenario_dir, folder, capsys):
    assert main(["check", str(scenario_dir / "study.toml")]) == 0
    assert not folder.exists() or not _entries(folder)

