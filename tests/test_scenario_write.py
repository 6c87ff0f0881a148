"""The scenario writer's texts: every quantity reads back to the very same float and is
the shortest decimal in the unit it was typed in; long face lists are compact arrays."""

from __future__ import annotations

import dataclasses
import random
import tomllib

import pytest

from solver.scenario import load_scenario, save_scenario
from solver.scenario.write import (
    ARRAY_WIDTH,
    UNIT_CHOICES,
    _significant,
    dumps_scenario,
    quantity_text,
)
from solver.units import parse_quantity


def _back(text: str, unit: str) -> float:
    return parse_quantity(text, UNIT_CHOICES[unit][0])


@pytest.mark.parametrize("unit", sorted(UNIT_CHOICES))
def test_random_values_read_back_exactly(unit):
    """400 random floats over 24 decades per unit family (5 600 in all), both signs: the
    text is exact and never has more significant digits than repr() of the SI float."""
    rng = random.Random(f"round trip {unit}")
    for _ in range(400):
        v = rng.choice((-1, 1)) * 10 ** rng.uniform(-12, 12) * rng.random()
        text = quantity_text(v, unit)
        assert _back(text, unit) == v, (v, text)
        assert _significant(text.split()[0]) <= _significant(repr(v)), (v, text)


@pytest.mark.parametrize("unit", sorted(UNIT_CHOICES))
def test_typed_values_come_back_as_typed(unit):
    """A value typed with up to 6 significant digits in any unit of the family (what the
    GUI's unit-checked fields accept) is written with at most that many digits."""
    dim, choices = UNIT_CHOICES[unit]
    rng = random.Random(f"typed {unit}")
    for _ in range(150):
        typed_unit = rng.choice(choices)
        digits = rng.randint(1, 6)
        mantissa = rng.randint(10 ** (digits - 1), 10 ** digits - 1)
        typed = f"{mantissa}e{rng.randint(-6, 4)} {typed_unit}"
        v = parse_quantity(typed, dim)
        text = quantity_text(v, unit)
        assert _back(text, unit) == v, (typed, text)
        assert _significant(text.split()[0]) <= _significant(str(mantissa)), (typed, text)


def test_the_cases_of_the_issue():
    assert quantity_text(parse_quantity("350 mm", UNIT_CHOICES["m"][0]), "m") == "350 mm"
    assert quantity_text(0.35, "m") == "0.35 m"  # display unit first on a tie
    assert quantity_text(0.35000000000000003, "m") == "350 mm"
    assert quantity_text(1.5, "deg/s") == "1.5 rad/s"  # the default rotation speed
    assert quantity_text(0.0, "N") == "0 N"
    assert quantity_text(-0.06, "m") == "-0.06 m"
    assert quantity_text(0.3, "m", "mm") == "300 mm"  # the file's unit, when as short


def test_changed_value_keeps_the_files_unit_and_faces_are_compact(scenario_dir):
    """Saving into an existing file: a changed length is written in the unit the file
    used ("mm"), shortest; a 3000-face selection is a compact array of ≤ 88-column
    lines that reads back to the same indices."""
    path = scenario_dir / "study.toml"
    text = path.read_text()
    assert 'length = "0.3 m"' in text or 'length = "0.30 m"' in text
    path.write_text(text.replace('length = "0.30 m"', 'length = "300 mm"', 1)
                    .replace('length = "0.3 m"', 'length = "300 mm"', 1))
    sc = load_scenario(path)
    c0 = sc.cables[0]
    assert c0.length == pytest.approx(0.3)
    new_len = parse_quantity("35 cm", UNIT_CHOICES["m"][0])  # 0.35000000000000003
    assert repr(new_len) == "0.35000000000000003"
    faces = tuple(range(0, 6000, 2))
    plug = sc.plugs[0]
    pair = dataclasses.replace(plug.surface_pairs[1], jaw_a_faces=faces)
    sc = dataclasses.replace(
        sc, cables=(dataclasses.replace(c0, length=new_len), *sc.cables[1:]),
        plugs=(dataclasses.replace(plug, surface_pairs=(plug.surface_pairs[0], pair)),
               *sc.plugs[1:]))
    save_scenario(sc, path)
    out = path.read_text()
    assert 'length = "350 mm"' in out
    assert "0000000" not in out
    lines = out.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("jaw_a_faces = ["))
    end = lines.index("]", start)
    assert end - start - 1 == pytest.approx(len(faces) * 6 / (ARRAY_WIDTH - 4), rel=0.1)
    assert all(len(ln) <= ARRAY_WIDTH for ln in lines[start:end])
    again = load_scenario(path)
    assert again.plugs[0].surface_pairs[1].jaw_a_faces == faces
    assert again.cables[0].length == new_len
    assert again == dataclasses.replace(sc, path=again.path, warnings=again.warnings)


def test_fresh_document_is_compact_and_exact(scenario_dir, tmp_path):
    sc = load_scenario(scenario_dir / "study.toml")
    text = dumps_scenario(sc, scenario_dir)
    data = tomllib.loads(text)
    assert isinstance(data["settings"]["gravity"], list)
    assert 'gravity = ["' in text  # vectors on one line, not one element per line
    out = tmp_path / "fresh.toml"
    save_scenario(sc, out)
    assert load_scenario(out) == dataclasses.replace(sc, path=out.resolve(),
                                                     warnings=load_scenario(out).warnings)


def test_units_the_user_typed_are_kept(scenario_dir):
    """``units`` (what the GUI records per key path) wins a tie against the file's and
    the display unit, also for a unit outside the usual choices; a vector component has
    its own."""
    from solver.units import LENGTH, VELOCITY

    path = scenario_dir / "study.toml"
    sc = load_scenario(path)
    c0 = sc.cables[0]
    length = parse_quantity("13.7 in", LENGTH)
    speed = parse_quantity("150 mm/s", VELOCITY)
    assert speed == 0.15  # also "0.15 m/s": the tie goes to the typed unit
    g = (0.0, 0.0, parse_quantity("-981 cm/s^2", UNIT_CHOICES["m/s^2"][0]))
    sc = dataclasses.replace(
        sc, cables=(dataclasses.replace(c0, length=length), *sc.cables[1:]),
        settings=dataclasses.replace(sc.settings, gravity=g, motion=dataclasses.replace(
            sc.settings.motion, transfer_speed=speed)))
    save_scenario(sc, path, units={"cables[0].length": "in",
                                   "settings.motion.transfer_speed": "mm/s",
                                   "settings.gravity[2]": "cm/s^2"})
    data = tomllib.loads(path.read_text())
    assert data["cables"][0]["length"] == "13.7 in"
    assert data["settings"]["motion"]["transfer_speed"] == "150 mm/s"
    assert data["settings"]["gravity"][2] == "-981 cm/s^2"
    again = load_scenario(path)
    assert again.cables[0].length == length and again.settings.gravity == g


def test_free_end_b_is_written(scenario_dir, tmp_path):
    """A cable whose end B hangs free (one-sided grasp) is written as end_b = "free"."""
    sc = load_scenario(scenario_dir / "study.toml")
    c0 = sc.cables[0]
    free = dataclasses.replace(c0, end_b=None, free_end_b=True, plug_b=None,
                               delays=tuple(d for d in c0.delays if d.gripper == "a"))
    sc = dataclasses.replace(sc, cables=(free, *sc.cables[1:]), settings=dataclasses.replace(
        sc.settings, gravity=(0.0, 0.0, -9.81), verify=True))
    out = scenario_dir / "free.toml"
    save_scenario(sc, out)
    data = tomllib.loads(out.read_text())
    assert data["cables"][0]["end_b"] == "free" and data["settings"]["verify"] is True
    again = load_scenario(out)
    assert again.cables[0].free_end_b and again.settings.verify
    assert again.cables[0] == free
