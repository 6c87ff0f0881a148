"""The quantity texts solver.units reads without pint (its "plain" route) against pint.

Every answer of the plain route must be pint's very answer (the same float, bit for bit,
-0.0 included; the same text), every text it does not read must go to pint, and a cold
run of the reference scenario must not import pint at all.
"""

import itertools
import json
import math
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import solver.units as u

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "samples" / "battery_modules" / "battery_modules_cu.toml"
DIMENSIONS = [v for v in vars(u).values() if isinstance(v, u.Dimension)]
SYMBOLS = sorted(u._SYMBOLS)


def same(a: float, b: float) -> bool:
    """Bit-identical floats (so 0.0 is not -0.0)."""
    return type(a) is type(b) and repr(a) == repr(b)


def pint_parse(text: str, dim: u.Dimension, require_unit: bool = False):
    return u._parse_with_pint(text, dim, require_unit)


def check_parse(text: str, dim: u.Dimension, require_unit: bool = False) -> float | None:
    """The plain route's value of ``text`` (None: it refused), checked against pint's."""
    plain = u._parse_plain(text, dim, require_unit)
    if plain is not None:
        value, why = pint_parse(text, dim, require_unit)
        assert why == "" and same(plain, value), (text, dim, require_unit, plain, value, why)
    return plain


def check_format(value: float, unit: str, digits: int, exact: bool) -> str | None:
    plain = u._format_plain(value, unit, digits, exact)
    if plain is not None:
        assert plain == u._format_with_pint(value, unit, digits, exact), (value, unit)
    return plain


# ------------------------------------------------------------------ the table is pint's
@pytest.mark.parametrize("symbol", SYMBOLS)
def test_each_symbol_is_the_unit_pint_reads(symbol):
    ureg = u.ureg
    assert ureg.get_name(symbol) == u._NAMES[symbol]
    # one reading only (pint takes the first of several, e.g. "min": minute, milli-inch)
    assert symbol in ureg._units or len(ureg.parse_unit_name(symbol)) == 1


@pytest.mark.parametrize("name", sorted(u._UNIT_DEFS))
def test_each_definition_is_pints(name):
    """Scale (value and type: the factors are products of them), reference (in order:
    the products' order) and base units as pint 0.25's registry has them."""
    ureg = u.ureg
    ureg.get_name(name)  # pint defines a prefixed unit on first use
    d = ureg._units[name]
    scale, reference = u._UNIT_DEFS[name]
    assert d.converter.is_multiplicative
    if scale is None:
        assert d.is_base
        assert dict(d.reference) == {reference or "[]": 1}
    else:
        assert not d.is_base
        assert same(d.converter.scale, scale)
        assert list(d.reference.items()) == list(reference)


def test_prefixes_and_system_base_are_pints():
    ureg = u.ureg
    for name, scale in u._PREFIXES.items():
        assert same(ureg._prefixes[name].converter.scale, scale)
    mks = ureg.get_system("mks").base_units
    for root, base in u._SYSTEM_BASE.items():
        assert dict(mks[root]) == {base: 1}
    # every other root unit of the table is its own mks base unit
    roots = {n for n, (scale, _) in u._UNIT_DEFS.items() if scale is None}
    assert all(n not in mks or dict(mks[n]) == {n: 1} for n in roots - set(u._SYSTEM_BASE))


def test_the_installed_pint_is_one_the_plain_route_repeats():
    """The route is on with a verified pint. Another pint (a newer one than the project was
    verified with) turns it off, safely, and this test says so: then run these tests with
    the new pint (its definitions and conversion code may differ) and, if they pass, add
    it to PINT_VERIFIED."""
    import pint

    if pint.__version__ not in u.PINT_VERIFIED:
        pytest.skip(f"pint {pint.__version__} is not in PINT_VERIFIED {u.PINT_VERIFIED}: "
                    "every text goes to pint (see the docstring)")
    assert u._plain_route_on()


def test_with_another_pint_every_text_goes_to_pint(monkeypatch):
    def refuse(*args):
        raise AssertionError("the plain route was used")

    monkeypatch.setattr(u, "PINT_VERIFIED", ("0.0",))
    monkeypatch.setattr(u, "_parse_plain", refuse)
    monkeypatch.setattr(u, "_format_plain", refuse)
    caches = (u._plain_route_on, u._parse_text)
    for c in caches:
        c.cache_clear()
    try:
        assert u.parse_quantity("3.25 mm", u.LENGTH) == pint_parse("3.25 mm", u.LENGTH)[0]
        assert u.format_quantity(0.3, "mm") == u._format_with_pint(0.3, "mm", 6, True) == "300 mm"
    finally:
        for c in caches:
            c.cache_clear()


# ------------------------------------------------------------------ every text in use
#: a quoted (or, in the docs, back-quoted) number with or without a unit
_TEXT = re.compile(r"""["'`]([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*[^\W\d_][^"'`\n]{0,40}|"""
                   r"""[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)["'`]""")


def _strings(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _strings(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _strings(v)
    elif isinstance(obj, str):
        yield obj


def _toml_texts(folder: str) -> set[str]:
    out = set()
    for path in (ROOT / folder).rglob("*.toml"):
        try:
            if path.stat().st_size < 200_000:
                out.update(_strings(tomllib.loads(path.read_text(encoding="utf-8"))))
        except (ValueError, OSError, RecursionError):
            pass  # the deliberately broken files of tests/bad_inputs
    return {t for t in out if t.strip() and t.strip()[0] in "+-.0123456789"}


def _quoted_texts() -> set[str]:
    files = [*(ROOT / "docs").glob("*.md"), *(ROOT / "samples").rglob("*.md"),
             ROOT / "README.md", *(ROOT / "solver").rglob("*.py"),
             *(ROOT / "desktop").glob("*.py"), *(ROOT / "tests").glob("*.py")]
    return {m.group(1) for f in files for m in _TEXT.finditer(f.read_text(encoding="utf-8"))}


FILE_TEXTS = sorted(_toml_texts("samples") | _toml_texts("resources"))
ALL_TEXTS = sorted(set(FILE_TEXTS) | _toml_texts("tests") | _toml_texts("docs")
                   | _quoted_texts())


def test_the_corpus_is_found():
    """The collectors find the texts (else the tests below would pass on nothing)."""
    assert {"50 mm^2", "1.2 N*m^2", "90 deg", "0.62 kg/m", "1.6 MN"} <= set(FILE_TEXTS)
    assert len(ALL_TEXTS) > 200


def test_every_text_in_use_reads_as_pint_reads_it():
    """Each text of the samples, the cable library, the docs, the code and the tests, in
    every dimension, with and without a required unit: the plain route's value is pint's
    or the plain route refuses."""
    accepted = 0
    for text in ALL_TEXTS:
        for dim in DIMENSIONS:
            for require_unit in (False, True):
                accepted += check_parse(text, dim, require_unit) is not None
    assert accepted > 300


def test_every_text_of_the_files_is_read_without_pint():
    """Every text of samples/ and the cable library that pint reads as a quantity is read
    by the plain route too (in its dimension)."""
    missed = []
    for text in FILE_TEXTS:
        for dim in DIMENSIONS:
            value, why = pint_parse(text, dim)
            if not why and check_parse(text, dim) is None:
                missed.append((text, dim.name))
    assert not missed


# ------------------------------------------------------------------ generated texts
_NUMBERS = st.one_of(
    st.integers(-10**6, 10**6).map(str),
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.floats(-1e6, 1e6, allow_nan=False).map(lambda x: f"{x:.4g}"),
    st.floats(-1e6, 1e6, allow_nan=False).map(lambda x: f"{x:.3e}"),
    st.sampled_from(["0", "-0", "0.0", "-0.0", "+5", ".5", "5.", "1e-400", "1E3", "-1e+2",
                     "9007199254740993", "123456789012345678901234567"]))
_FACTORS = st.tuples(st.sampled_from(SYMBOLS), st.integers(1, 3),
                     st.sampled_from(["^", "**"]))
_OPS = st.sampled_from(["*", "/", " * ", " / "])


def _factor_text(f) -> str:
    symbol, exp, power = f
    return symbol if exp == 1 else f"{symbol}{power}{exp}"


@st.composite
def _unit_exprs(draw, max_factors=3):
    factors = draw(st.lists(_FACTORS, min_size=1, max_size=max_factors))
    text = _factor_text(factors[0])
    for f in factors[1:]:
        text += draw(_OPS) + _factor_text(f)
    return text


@settings(max_examples=400, deadline=None)
@given(number=_NUMBERS, symbol=st.sampled_from(SYMBOLS), exp=st.integers(1, 3))
@example(number="-0.0", symbol="mm", exp=1)
@example(number="-0", symbol="deg", exp=1)
def test_number_times_each_unit_is_pints(number, symbol, exp):
    """A number in each unit of the table (and its powers), in each dimension: pint's
    value; and read without pint in its own dimension (when pint reads it)."""
    unit = _factor_text((symbol, exp, "^"))
    text = f"{number} {unit}"
    for dim in [*DIMENSIONS, u.Dimension("own", unit)]:
        plain = check_parse(text, dim)
        value, why = pint_parse(text, dim)
        if not why and math.isfinite(value) and len(number) <= u._MAX_NUMBER:
            assert plain is not None, (text, dim)


@settings(max_examples=400, deadline=None)
@given(number=_NUMBERS, expr=_unit_exprs(), target=_unit_exprs(2))
def test_number_times_unit_expressions_is_pints(number, expr, target):
    """Products and quotients of the table's units, to other such expressions and to
    the program's dimensions: pint's value whenever the plain route answers."""
    text = f"{number} {expr}"
    for dim in [*DIMENSIONS, u.Dimension("target", target)]:
        check_parse(text, dim)


@settings(max_examples=300, deadline=None)
@given(value=st.floats(allow_nan=False, allow_infinity=False), unit=_unit_exprs(2),
       digits=st.integers(1, 17), exact=st.booleans())
@example(value=-0.0, unit="mm", digits=6, exact=True)
@example(value=math.pi / 2, unit="deg", digits=6, exact=True)
@example(value=5e6, unit="MN", digits=9, exact=True)
def test_format_is_pints(value, unit, digits, exact):
    """format_quantity's text of any float in table units: pint's whenever the plain
    route answers, and it answers unless pint itself falls back to SI."""
    units = u._plain_units(unit)
    if check_format(value, unit, digits, exact) is None and units and u._roots(units):
        si = u._si_units(units)
        order_dependent = u._factor(si, units) is None or u._factor(units, si) is None
        assert order_dependent or (u._format_with_pint(value, unit, digits, exact)
                                   == f"{value!r} {u._si_for(unit)}")


@settings(max_examples=200, deadline=None)
@given(unit=_unit_exprs())
def test_si_units_are_pints(unit):
    """The SI units a format converts through: :func:`solver.units._si_for`'s text as
    pint reads it back (its units in order)."""
    units = u._plain_units(unit)
    if units:
        pint_si = u.ureg.parse_units(u._si_for(unit))._units
        assert list(u._si_units(units)) == list(pint_si.items())


@pytest.mark.parametrize("expr", ["m", "N*m^2", "kg/m", "m/s^2", "rad/s", "N*mm^2",
                                  "kg*m/s^2", "MPa", "deg/ms", "N / mm * s^2", "g/m"])
def test_unit_order_is_pints(expr):
    """The plain route's units of a text are in pint's order, both as pint evaluates a
    quantity text and as it parses a unit text (the order of the float products)."""
    units = list(u._plain_units(expr))
    assert units == list(u.ureg.Quantity(f"1 {expr}")._units.items())
    assert units == list(u.ureg.parse_units_as_container(expr).items())


# ------------------------------------------------------------------ what goes to pint
@pytest.mark.parametrize("text", [
    "1 inch", "3 mm + 2 mm", "1e400 m", "1 m**13", "1 m^13", "(1 m)", "1 (m)", "2 (mm)^2",
    "1 µm", "1 μm", "1,5 mm", "1_000 m", "012 m", "5mm", "1 N m", "1 m/m", "1 m^0",
    "0x10 m", "1 min", "2**3 m", "1 m^-2", "1 mm ** 2", "m", "1 meter", "1 millimeter",
    "1 degree", "90°", "1 m per s", "1 sq m", "1 mm squared", "10 %", "nan m", "inf m",
    "1 M", "1 Mm", "1 mg", "1 dm", "1 kgf", "1 lbf", "1 deg C", "1 degC", "−1 m",
    "1 m*", "1 */m", "- 1 m", "--1 m", "1j m", "1" * 31 + " m", "1 m " + "*m" * 120,
])
def test_other_texts_go_to_pint(text):
    """Texts outside the plain forms (other units, arithmetic, parentheses, unicode,
    separators pint strips, offset units...) are pint's: the plain route refuses them and
    parse_quantity answers what pint answers (value or message)."""
    for dim in (u.LENGTH, u.AREA, u.DIMENSIONLESS):
        assert u._parse_plain(text, dim, False) is None
        value, why = pint_parse(text, dim)
        try:
            got = u.parse_quantity(text, dim, field="f")
        except u.InputError as exc:
            assert why or not math.isfinite(value)
            assert not why or exc.reason == why
        else:
            assert not why and same(got, value)


@pytest.mark.parametrize("text,dim,require_unit", [
    ("3 N", u.BENDING_STIFFNESS, False), ("1.5", u.ANGLE, True), ("90", u.ANGLE, True),
    ("1 rad", u.LENGTH, False), ("2 s", u.LENGTH, False), ("1 MN/mN", u.FORCE, True),
    ("1 deg/deg", u.ANGLE, True), ("1e300 GPa", u.PRESSURE, False),
    ("3 kg", u.LENGTH, False),
])
def test_errors_are_pints(text, dim, require_unit):
    """Wrong dimensions, missing units, overflows: the plain route leaves them to pint,
    whose message parse_quantity gives."""
    assert u._parse_plain(text, dim, require_unit) is None
    value, why = pint_parse(text, dim, require_unit)
    with pytest.raises(u.InputError) as e:
        u.parse_quantity(text, dim, field="f", require_unit=require_unit)
    assert e.value.reason == (why or f"{text!r} is not a finite {dim.name}")


def test_a_target_unit_outside_the_table_goes_to_pint():
    assert u._parse_plain("1 mm", u.Dimension("odd", "inch"), False) is None
    assert same(u.parse_quantity("1 mm", u.Dimension("odd", "inch")),
                pint_parse("1 mm", u.Dimension("odd", "inch"))[0])


def test_order_dependent_factors_go_to_pint():
    """A conversion factor of three terms or more whose float product depends on their
    order (pint caches factors regardless of the units' order, so its answer could depend
    on what it converted before) is left to pint; pint still answers."""
    found = []
    si = {"deg": "rad", "mm": "m", "kN": "N", "ms": "s", "cm": "m", "um": "m", "g": "kg",
          "MPa": "Pa"}
    for a, b, c in itertools.product(si, repeat=3):
        expr, target = f"{a}*{b}/{c}", f"{si[a]}*{si[b]}/{si[c]}"
        src, dst = u._plain_units(expr), u._plain_units(target)
        if (src and dst and dict(src) != dict(dst)
                and u._root_factor(u._divided(src, dst)) is None):
            found.append((expr, target))
    assert len(found) > 10, "no order-dependent factor here: the test tests nothing"
    for expr, target in found[:20]:
        dim = u.Dimension("target", target)
        assert u._parse_plain(f"1.7 {expr}", dim, False) is None
        assert same(u.parse_quantity(f"1.7 {expr}", dim), pint_parse(f"1.7 {expr}", dim)[0])


# ------------------------------------------------------------------ whole processes
_COLD_RUN = """
import json, sys
from solver.cli import main
rc = main(["run", sys.argv[1], "--out", sys.argv[2], "--quiet"])
print("PINT " + json.dumps({"rc": rc, "pint": sorted(m for m in sys.modules
                                                       if m == "pint" or m.startswith("pint."))}))
"""


def _run(code: str, *args: str, env: dict) -> dict:
    proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True,
                          text=True, env=env, cwd=ROOT, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = [x for x in proc.stdout.splitlines() if x.startswith("PINT ")][-1]
    return json.loads(line.removeprefix("PINT "))


def test_a_cold_run_of_the_reference_does_not_import_pint(tmp_path):
    """``python -m solver run`` of the reference with an empty cache (no memo of pint's
    answers): every text it reads or writes is plain, so pint is never imported."""
    env = {**os.environ, "CABLEGRASP_CACHE_DIR": str(tmp_path / "cache")}
    env.pop("CABLEGRASP_CACHE", None)
    out = _run(_COLD_RUN, str(REFERENCE), str(tmp_path / "out"), env=env)
    assert out == {"rc": 0, "pint": []}
    assert (tmp_path / "out").is_dir() and any((tmp_path / "out").iterdir())


_NEEDS_PINT = """
import json, sys
import solver.units as u
before = [u.parse_quantity("3 mm", u.LENGTH), u.format_quantity(0.3, "mm"),
          "pint" in sys.modules]
after = [u.parse_quantity("1 inch", u.LENGTH), u.parse_quantity("3 millimeter", u.LENGTH),
         "pint" in sys.modules]
print("PINT " + json.dumps({"before": before, "after": after}))
"""


def test_a_text_needing_pint_still_imports_it(tmp_path):
    env = {**os.environ, "CABLEGRASP_CACHE": "0", "XDG_CACHE_HOME": str(tmp_path)}
    out = _run(_NEEDS_PINT, env=env)
    assert out["before"] == [0.003, "300 mm", False]
    assert out["after"] == [pytest.approx(0.0254, rel=1e-15), 0.003, True]
