"""Gripper catalogue (SPEC 7.1): files, sources, search folders, grip-force curves, errors."""

from __future__ import annotations

import pytest

from solver.errors import InputError
from solver.grippers import Catalogue, load_gripper_file

ONE = """schema = "cablegrasp.grippers/1"
vendor = "V"
source = "illustrative"

[[models]]
model = "M1"
part_number = "P-1"
grip_force = "80 N"
max_finger_length = "80 mm"
Fz_max = "200 N"
Mx_max = "2 N*m"
My_max = { value = "1.5 N*m", source = "datasheet X rev. 2, table 3" }
Mz_max = "2 N*m"
mass = "600 g"
grip_force_curve = [["0 mm", "80 N"], ["80 mm", "60 N"]]
"""


def _write(folder, name, text):
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / name
    p.write_text(text)
    return p


def test_values_units_sources_and_curve(tmp_path):
    (m,) = load_gripper_file(_write(tmp_path, "v.toml", ONE))
    assert (m.grip_force, m.max_finger_length, m.Fz_max, m.My_max, m.mass) == (
        80.0, 0.08, 200.0, 1.5, 0.6)
    assert m.sources["My_max"] == "datasheet X rev. 2, table 3"
    assert m.sources["grip_force"] == "illustrative" and m.illustrative
    assert m.grip_force_at(0.04) == pytest.approx(70.0)        # linear in between
    assert m.grip_force_at(0.12) == pytest.approx(60.0)        # held at the end value


def test_shipped_catalogue_spans_50_to_2500_N_and_says_illustrative():
    cat = Catalogue.from_choice("all")
    forces = sorted(m.grip_force for m in cat.models if m.vendor == "Illustrative")
    assert forces[0] == 50.0 and forces[-1] == 2500.0
    assert cat.illustrative


def test_user_folders_override_by_vendor_and_model(tmp_path, monkeypatch):
    user = tmp_path / "mine"
    _write(user, "v.toml", ONE.replace('vendor = "V"', 'vendor = "Illustrative"').replace(
        'model = "M1"', 'model = "PG-50"').replace('"80 N"', '"55 N"', 1))
    monkeypatch.setenv("CABLEGRASP_GRIPPERS", str(user))
    cat = Catalogue.from_choice("all")
    pg50 = [m for m in cat.models if m.model == "PG-50"]
    assert len(pg50) == 1 and pg50[0].grip_force == 55.0


@pytest.mark.parametrize("edit,key,reason", [
    (lambda t: t.replace('grip_force = "80 N"\n', ""), "models[0].grip_force", "missing"),
    (lambda t: t.replace('"2 N*m"', '"2 N"', 1), "models[0].Mx_max", "torque"),
    (lambda t: t.replace('["80 mm", "60 N"]', '["0 mm", "60 N"]'),
     "models[0].grip_force_curve[1][0]", "increase"),
    (lambda t: t.replace('source = "illustrative"\n', ""), "models[0].source", "no source"),
    (lambda t: t.replace('schema = "cablegrasp.grippers/1"', 'schema = "x"'), "schema",
     "expected schema"),
    (lambda t: t.replace('mass = "600 g"', 'mass = "-1 kg"'), "models[0].mass", "positive"),
    (lambda t: t + '\n[[models]]\nmodel = "M1"\n', "models[1]", ""),
])
def test_bad_catalogue_names_file_key_and_reason(tmp_path, edit, key, reason):
    p = _write(tmp_path, "bad.toml", edit(ONE))
    with pytest.raises(InputError) as err:
        load_gripper_file(p)
    line = err.value.one_line()
    assert "bad.toml" in line and key in line and reason in line, line


def test_missing_or_empty_catalogue(tmp_path, monkeypatch):
    with pytest.raises(InputError) as err:
        Catalogue.from_choice([tmp_path / "nope.toml"], file=tmp_path / "s.toml")
    assert "s.toml: selection.catalogue: gripper catalogue file not found" in \
        err.value.one_line()
    import solver.grippers

    empty = tmp_path / "empty"
    empty.mkdir()
    monkeypatch.setattr(solver.grippers, "default_dirs", lambda: [empty])
    with pytest.raises(InputError, match="the gripper catalogue is empty"):
        Catalogue.from_choice("all", file=tmp_path / "s.toml")
