import math
import shutil

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from solver.errors import InputError
from solver.units import (
    ANGLE,
    AREA,
    BENDING_STIFFNESS,
    FORCE,
    LENGTH,
    format_quantity,
    parse_quantity,
    parse_vector,
)


def test_parses_units_to_si():
    assert parse_quantity("50 mm^2", AREA) == pytest.approx(50e-6, rel=1e-15)
    assert parse_quantity("0.35 m", LENGTH) == 0.35
    assert parse_quantity("1.2 N*m^2", BENDING_STIFFNESS) == pytest.approx(1.2)
    assert parse_quantity("75 N", FORCE) == 75.0
    assert parse_quantity("90 deg", ANGLE) == pytest.approx(math.pi / 2)
    assert parse_quantity("5 MN", FORCE) == pytest.approx(5e6)


def test_bare_number_is_si():
    assert parse_quantity(0.3, LENGTH) == 0.3
    assert parse_quantity("0.3", LENGTH) == 0.3


def test_wrong_dimension_names_field_value_and_dimension():
    with pytest.raises(InputError) as e:
        parse_quantity("3 N", BENDING_STIFFNESS, field="cables[1].EI1", file="s.toml")
    msg = str(e.value)
    assert "s.toml" in msg and "cables[1].EI1" in msg and "'3 N'" in msg
    assert "bending stiffness" in msg and "\n" not in msg


def test_angles_in_files_need_a_unit():
    with pytest.raises(InputError, match="must carry"):
        parse_quantity(90, ANGLE, field="rpy[0]", require_unit=True)
    with pytest.raises(InputError, match="must carry"):
        parse_quantity("1.5", ANGLE, field="rpy[0]", require_unit=True)


@pytest.mark.parametrize("bad", ["", "abc", "3 blarg", True, None, [1], "nan m", "inf m"])
def test_garbage_is_refused(bad):
    with pytest.raises(InputError):
        parse_quantity(bad, LENGTH, field="x")


def test_vector_length_checked():
    with pytest.raises(InputError, match="expected 3"):
        parse_vector(["1 m", "2 m"], LENGTH, 3, field="position")


@settings(deadline=None)  # the first example may import pint (loaded on first use)
@given(st.floats(min_value=-1e6, max_value=1e6, allow_nan=False))
def test_format_round_trips_exactly(x):
    for unit, dim in (("deg", ANGLE), ("mm", LENGTH), ("MN", FORCE), ("N*m^2",
                                                                       BENDING_STIFFNESS)):
        assert parse_quantity(format_quantity(x, unit), dim) == x


@pytest.mark.parametrize("text,reason", [
    ("10**400 m", "exponent 400"),
    ("9**9**9 m", "chained exponents"),
    ("(9)**9**9 m", "chained exponents"),
    ("m^(9**9)", "plain number"),
    ("1e400 m", "not a finite"),
    ("1e308*1e308 m", "not a finite"),
    ("m/0", "division by zero"),
    ("1" * 5000 + " m", "at most 200"),
])
def test_expressions_that_would_overflow_or_hang_are_refused_quickly(text, reason):
    import time

    t0 = time.perf_counter()
    with pytest.raises(InputError) as e:
        parse_quantity(text, LENGTH, field="cables[0].length", file="s.toml")
    assert time.perf_counter() - t0 < 1.0
    msg = e.value.one_line()
    assert reason in msg and "cables[0].length" in msg and "\n" not in msg and len(msg) < 300


def test_small_exponents_still_work():
    assert parse_quantity("50 mm^2", AREA) == pytest.approx(50e-6)
    assert parse_quantity("2**3 m", LENGTH) == pytest.approx(8.0)
    assert parse_quantity("1.2 N*m**2", BENDING_STIFFNESS) == pytest.approx(1.2)


def test_pint_cache_is_used_and_a_broken_one_is_survived(tmp_path):
    """The registry caches pint's parsed definitions per user; a corrupt cache (two starts
    writing at once) or an unusable cache folder still gives the right units."""
    import os
    import subprocess
    import sys

    # texts that only pint reads (unit names, not the symbols solver.units reads itself)
    probe = ("import solver.units as u; print(u.parse_quantity('3 millimeter', u.LENGTH), "
             "u.parse_quantity('90 degree', u.ANGLE))")
    # without the memo of pint's answers, which would spare later starts pint altogether
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path), CABLEGRASP_CACHE="0")

    def start() -> str:
        out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True,
                             text=True, check=True)
        return out.stdout.split()

    expected = ["0.003", repr(math.pi / 2)]
    assert start() == expected
    cache = tmp_path / "cablegrasp" / "pint"
    pickles = list(cache.glob("*.pickle"))
    assert pickles, "no cache written"
    for p in pickles:
        p.write_bytes(b"half-written")
    assert start() == expected
    assert start() == expected and list(cache.glob("*.pickle"))   # rebuilt
    shutil.rmtree(tmp_path / "cablegrasp")
    (tmp_path / "cablegrasp").write_text("not a folder")
    assert start() == expected


_MEMO_PROBE = """
import json, sys
import solver.units as u
out = [u.parse_quantity("3 mm", u.LENGTH), u.parse_quantity("90 deg", u.ANGLE),
       u.parse_quantity("1.2 N*m^2", u.BENDING_STIFFNESS), u.format_quantity(0.3, "mm"),
       u.format_quantity(math_pi := 3.141592653589793, "deg"),
       u.format_quantity(1e-3, "mm", 3, exact=False),
       u.parse_quantity("2 inch", u.LENGTH), u.format_quantity(0.0254, "inch"),
       u.format_quantity(0.0, "inch"), u.format_quantity(-0.0, "inch")]
try:
    u.parse_quantity("3 kg", u.LENGTH, field="plugs[0].size")
except Exception as exc:
    out.append(str(exc))
print(json.dumps({"out": out, "pint": "pint" in sys.modules}))
"""


def _memo_start(env) -> dict:
    import json
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", _MEMO_PROBE], env=env, capture_output=True,
                          text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_pints_answers_are_remembered_between_starts(tmp_path):
    """A start that meets only texts an earlier start parsed or formatted gets pint's very
    answers (values, texts, error messages) without importing pint; with the disk cache
    off (or another pint or units.py: another key) pint answers again."""
    import os

    env = {**os.environ, "CABLEGRASP_CACHE_DIR": str(tmp_path / "cache")}
    env.pop("CABLEGRASP_CACHE", None)
    first = _memo_start(env)
    assert first["pint"]
    assert first["out"][:3] == [0.003, math.pi / 2, 1.2]
    assert first["out"][6:8] == [pytest.approx(0.0508, rel=1e-15), "1 inch"]
    assert first["out"][8:10] == ["0 inch", "-0 inch"]   # a remembered 0 keeps its sign
    assert "plugs[0].size" in first["out"][-1] and "mass" in first["out"][-1]
    again = _memo_start(env)
    assert again == {"out": first["out"], "pint": False}
    off = _memo_start({**env, "CABLEGRASP_CACHE": "0"})
    assert off == {"out": first["out"], "pint": True}
    # a damaged entry is ignored: pint answers, and the entry is written again
    for p in (tmp_path / "cache" / "units").glob("*.pkl"):
        p.write_bytes(p.read_bytes()[:-7])
    assert _memo_start(env) == first
    assert _memo_start(env) == again
