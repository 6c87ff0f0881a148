"""Quantities with units: one pint registry for the whole program.

Every quantity a user types or a file holds may carry a unit (``"50 mm^2"``,
``"1.2 N*m^2"``, ``"90 deg"``). A bare number means SI, except angles read from files,
which must carry a unit. Everything returned is a plain SI float.

pint is the authority on units, but importing it and building its registry cost ~0.3 s of
CPU (0.15-0.25 s import, 0.05-0.07 s registry with its definition cache), on the serial
path of every first run, for texts that are nearly all "<number> <unit>". So the plain
texts — a number, or a number and a product/quotient of the symbols of :data:`_SYMBOLS`
(m, mm, N, MN, N*m^2, kg/m, deg, rad/s, GPa...) with small integer exponents — are read
and formatted here without pint, by pint's very float operations on a copy of pint's own
definitions, so the results are pint's bit for bit (tests/test_units_plain.py compares
them), when the installed pint is one whose code this repeats (:data:`PINT_VERIFIED`).
Every other text, any error and anything in doubt goes to pint, unchanged: its values
and messages. pint loads on first such use, and what it answered is remembered per user
in the disk cache (:mod:`solver.cache`, keyed by pint's installed files and this
module's source), so a later start that meets only texts it has seen before does not
import pint either. ``ureg`` and ``Q_`` (pint's registry and its Quantity) are module
attributes that load pint when read.
"""

from __future__ import annotations

import atexit
import importlib.util
import itertools
import math
import os
import re
import sys
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache, lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

from solver.errors import InputError
from solver.jit import user_cache_root

if TYPE_CHECKING:
    import pint

#: optional packages pint imports when they are installed, for features CableGrasp does not
#: use: dask (our [dask] extra, for sweeps) only gives pint Quantity.compute()/persist()
#: of dask arrays, and importing dask.base costs 0.1-0.3 s of CPU at every start
PINT_SKIPS = ("dask",)
_PINT_LOCK = threading.RLock()


def _import_pint():
    """pint, imported without the optional packages in :data:`PINT_SKIPS`.

    While pint is imported, a ``None`` entry in ``sys.modules`` makes those packages look
    absent (``importlib.util.find_spec`` returns None for them, which is how pint.compat
    decides); the entries are removed right after, so the packages import as usual later
    (``python -m solver sweep --dask``). A package already imported is left alone.
    """
    blocked = [name for name in PINT_SKIPS if name not in sys.modules]
    for name in blocked:
        sys.modules[name] = None
    try:
        import pint
    finally:
        for name in blocked:
            if sys.modules.get(name, ...) is None:
                del sys.modules[name]
    return pint


def _registry(pint) -> pint.UnitRegistry:
    """pint's registry, its parsed definitions cached per user (~10× faster start).

    pint writes that cache without a lock, so a start that meets a half-written or
    unreadable cache (several processes starting at once, a read-only home) uses an
    uncached registry instead — the same units, only slower — and removes the bad cache
    so that a later start rebuilds it."""
    folder = user_cache_root() / "pint"
    try:
        return pint.UnitRegistry(autoconvert_offset_to_baseunit=True, cache_folder=folder)
    except Exception:  # noqa: BLE001 - whatever the cache did, the uncached registry is right
        import shutil

        shutil.rmtree(folder, ignore_errors=True)
        return pint.UnitRegistry(autoconvert_offset_to_baseunit=True)


_PINT: dict[str, object] = {}


def _pint():
    """The pint module and, made with it, the program's registry (once, thread-safe)."""
    with _PINT_LOCK:
        if not _PINT:
            module = _import_pint()
            _PINT["ureg"] = _registry(module)
            _PINT["pint"] = module
        return _PINT["pint"]


def _ureg() -> pint.UnitRegistry:
    _pint()
    return _PINT["ureg"]


def _quantity(*args, **kwargs):
    return _ureg().Quantity(*args, **kwargs)


def __getattr__(name: str):
    """``ureg``, ``Q_`` and ``pint``: loaded on first use (see the module doc)."""
    if name == "ureg":
        return _ureg()
    if name == "Q_":
        return _ureg().Quantity
    if name == "pint":
        return _pint()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class _Memo:
    """What pint answered, kept between starts: ``kind`` ("parse", "format") → arguments →
    result, one entry of the disk cache (:class:`solver.cache.DiskCache`, kind "units"),
    read on first use and written back at exit when it has grown. Off with the disk cache
    (``CABLEGRASP_CACHE=0``); a missing, corrupt or unwritable entry only means pint is
    asked again."""

    #: at most this many results are kept (a scenario has a few hundred texts)
    MAX_ITEMS = 20_000

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._table: dict[str, dict] | None = None
        self._disk = self._key = None
        self._dirty = False

    def _load(self) -> dict[str, dict]:
        if self._table is None:
            from solver import cache

            self._table = {"parse": {}, "format": {}}
            self._disk = cache.default_cache()
            if self._disk is not None:
                self._key = cache.entry_key("units", (cache.library_stamp("pint"),
                                                      cache.file_part(Path(__file__))))
                stored = self._disk.load("units", self._key)
                if isinstance(stored, dict) and set(stored) == set(self._table):
                    self._table = stored
        return self._table

    def get(self, kind: str, args: tuple):
        with self._lock:
            return self._load()[kind].get(args)

    def put(self, kind: str, args: tuple, result) -> None:
        with self._lock:
            table = self._load()
            if self._disk is None or sum(map(len, table.values())) >= self.MAX_ITEMS:
                return
            table[kind][args] = result
            if not self._dirty:
                self._dirty = True
                atexit.register(self.flush)

    def flush(self) -> None:
        """Write the table back if it has grown (at exit; also callable any time)."""
        with self._lock:
            if self._dirty and self._disk is not None:
                self._dirty = False
                self._disk.store("units", self._key, self._table)


_MEMO = _Memo()


@dataclass(frozen=True)
class Dimension:
    """An expected physical dimension: its name for messages and its SI unit."""

    name: str
    si_unit: str

    @property
    def dimensionality(self):
        return _dimensionality(self.si_unit)


@cache
def _dimensionality(unit: str):
    return _ureg().parse_units(unit).dimensionality


LENGTH = Dimension("length", "m")
AREA = Dimension("area", "m^2")
ANGLE = Dimension("angle", "rad")
TIME = Dimension("time", "s")
FORCE = Dimension("force", "N")
TORQUE = Dimension("torque", "N*m")
BENDING_STIFFNESS = Dimension("bending stiffness", "N*m^2")
LINEAR_DENSITY = Dimension("mass per length", "kg/m")
ACCELERATION = Dimension("acceleration", "m/s^2")
VELOCITY = Dimension("velocity", "m/s")
ANGULAR_VELOCITY = Dimension("angular velocity", "rad/s")
MASS = Dimension("mass", "kg")
PRESSURE = Dimension("pressure", "Pa")
DIMENSIONLESS = Dimension("dimensionless", "")


MAX_TEXT = 200  # characters of one quantity: "0.35 m", "1.2 N*m^2", never a program
MAX_EXPONENT = 12  # |n| in "m^n" / "10**n": larger powers only build huge numbers


# ------------------------------------------------------------------ texts read without pint
# (why: the module doc) pint's arithmetic, the same float operations in the same order
# (its _convert, _get_conversion_factor, _get_root_units), on pint's definitions copied
# below; pint is asked for any other form, any unit not below, any error. Before the memo:
# the 69 texts of the reference read here in ~1 ms of CPU, the memo's first read alone
# costs ~6 ms (the disk cache's key: pint's files, this file's digest).

#: pint 0.25's definitions (its default_en.txt) of the units read without pint: name →
#: (scale, reference); the unit is ``scale`` × the product of the reference's units to
#: their powers, in pint's order. ``scale`` None: one of pint's base units, whose reference
#: is its dimension ("" for the radian, which pint makes dimensionless). A prefixed unit
#: (millimeter) is its prefix's scale × the unit, as pint defines it on first use.
#: tests/test_units_plain.py checks each entry against pint's registry (value, type,
#: order).
_DEFINITIONS: dict[str, tuple[float | None, tuple[tuple[str, int], ...] | str]] = {
    "meter": (None, "[length]"),
    "second": (None, "[time]"),
    "gram": (None, "[mass]"),  # pint's base of mass; the kilogram is kilo + gram
    "radian": (None, ""),
    "π": (3.141592653589793, ()),  # "pi = 3.14159...", part of the degree
    "newton": (1.0, (("kilogram", 1), ("meter", 1), ("second", -2))),
    "pascal": (1.0, (("newton", 1), ("meter", -2))),
    "degree": (0.005555555555555556, (("π", 1), ("radian", 1))),  # π / 180 * radian
}
#: pint's prefixes of the symbols below: name → scale
_PREFIXES = {"nano": 1e-09, "micro": 1e-06, "milli": 0.001, "centi": 0.01, "kilo": 1000.0,
             "mega": 1000000.0, "giga": 1000000000.0}
#: the unit symbols read without pint: symbol → (prefix, unit); what scenarios, the cable
#: library, the docs, the GUI's fields and the writer's UNIT_CHOICES use: lengths (mesh
#: units, positions, sizes, element sizes), times, masses (kg/m, g/m), forces (N, the
#: stiffnesses N*m^2, N*m), pressures (moduli) and angles. No "µm" (pint also reads the
#: micro sign; "um" is what the files use), no "min" (pint reads it as minute or milli-inch)
_SYMBOLS = {
    "m": ("", "meter"), "mm": ("milli", "meter"), "cm": ("centi", "meter"),
    "um": ("micro", "meter"), "nm": ("nano", "meter"), "km": ("kilo", "meter"),
    "s": ("", "second"), "ms": ("milli", "second"),
    "g": ("", "gram"), "kg": ("kilo", "gram"),
    "N": ("", "newton"), "mN": ("milli", "newton"), "kN": ("kilo", "newton"),
    "MN": ("mega", "newton"),
    "Pa": ("", "pascal"), "kPa": ("kilo", "pascal"), "MPa": ("mega", "pascal"),
    "GPa": ("giga", "pascal"),
    "rad": ("", "radian"), "deg": ("", "degree"),
}


def _unit_table():
    """pint's name of each symbol and the definitions of all units met (prefixed ones
    included, e.g. the kilogram of the newton)."""
    names = {sym: prefix + unit for sym, (prefix, unit) in _SYMBOLS.items()}
    defs = dict(_DEFINITIONS)
    for prefix, unit in [*_SYMBOLS.values(), ("kilo", "gram")]:
        if prefix:
            defs[prefix + unit] = (_PREFIXES[prefix], ((unit, 1),))
    return names, defs


_NAMES, _UNIT_DEFS = _unit_table()
#: the pint versions whose conversion code the plain route repeats (read, and tested by
#: tests/test_units_plain.py); with any other pint installed every text goes to pint
PINT_VERIFIED = ("0.25.3",)


@cache
def _plain_route_on() -> bool:
    """Whether the installed pint is one of :data:`PINT_VERIFIED`, known from the name of
    its metadata folder beside the package (``pint-0.25.3.dist-info``) without importing
    pint or importlib.metadata (30-50 ms); ~0.5 ms, once. Anything unclear: off."""
    try:
        spec = importlib.util.find_spec("pint")
        names = os.listdir(Path(spec.origin).parent.parent)
    except (ImportError, ValueError, AttributeError, TypeError, OSError):
        return False
    infos = [n for n in names if n.startswith("pint-") and n.endswith(".dist-info")]
    return len(infos) == 1 and infos[0].removeprefix("pint-").removesuffix(
        ".dist-info") in PINT_VERIFIED


#: pint's base units of the default system (mks) where they differ from its root units
_SYSTEM_BASE = {"gram": "kilogram"}
_NUMBER = r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
_FACTOR = r"[A-Za-z]+(?:(?:\^|\*\*)[1-9][0-9]?)?"
_UNIT_EXPR = rf"{_FACTOR}(?: *[*/] *{_FACTOR})*"
_PLAIN_TEXT = re.compile(rf"({_NUMBER})(?: +({_UNIT_EXPR}))?")
_UNIT_TEXT = re.compile(_UNIT_EXPR)
# (_UNIT_TOKEN splits a text that _UNIT_TEXT has matched whole, so it can be looser)
_UNIT_TOKEN = re.compile(r" *([*/]?) *([A-Za-z]+)(?:(?:\^|\*\*)([0-9]+))?")
_MAX_NUMBER = 30  # characters of a number read without pint (more: pint, for its errors)


@lru_cache(maxsize=256)
def _plain_units(expr: str) -> tuple[tuple[str, int], ...] | None:
    """The units of a unit expression as pint orders them ((name, exponent), in order of
    first appearance, a unit whose exponent sums to 0 dropped: pint's UnitsContainer
    products, left to right), or None if it is not a product/quotient of symbols of
    :data:`_SYMBOLS` with exponents 1..MAX_EXPONENT."""
    if not _UNIT_TEXT.fullmatch(expr):
        return None
    units: dict[str, int] = {}
    for op, symbol, power in _UNIT_TOKEN.findall(expr):
        name = _NAMES.get(symbol)
        exp = int(power or 1)
        if name is None or exp > MAX_EXPONENT:
            return None
        units[name] = units.get(name, 0) + (-exp if op == "/" else exp)
        if units[name] == 0:
            del units[name]
    return tuple(units.items())


def _root_units(units, exp, roots: dict, numerator: dict, denominator: dict) -> None:
    """pint's ``_get_root_units_recurse``: the scales met, with their summed exponents,
    by value, in order of first appearance; the base units' exponents into ``roots``."""
    for name, e in units:
        exp2 = exp * e
        scale, reference = _UNIT_DEFS[name]
        if scale is None:
            roots[name] = roots.get(name, 0) + exp2
            continue
        if exp2 < 0:
            denominator[scale] = denominator.get(scale, 0) - exp2
        else:
            numerator[scale] = numerator.get(scale, 0) + exp2
        _root_units(reference, exp2, roots, numerator, denominator)


def _root_factor(units) -> float | None:
    """pint's ``_get_root_units(units)`` factor: the scales cancelled between numerator
    and denominator as pint cancels them, then multiplied in pint's order, starting from
    the integer 1. None (ask pint) when another order of the same terms would give
    another float: pint caches factors by units regardless of their order, so its answer
    could then depend on what it converted before."""
    numerator: dict = {}
    denominator: dict = {}
    _root_units(units, 1, {}, numerator, denominator)
    for scale in [s for s in numerator if s in denominator]:
        if numerator[scale] >= denominator[scale]:
            numerator[scale] -= denominator.pop(scale)
        else:
            denominator[scale] -= numerator.pop(scale)
    terms = [s**e for s, e in numerator.items() if e != 0]
    terms += [s**-e for s, e in denominator.items() if e != 0]
    factor = _product(terms)
    nontrivial = [t for t in terms if t != 1]  # x * 1.0 is x: those never change it
    if len(nontrivial) > 5 or len(nontrivial) > 2 and len(
            {_product(p) for p in itertools.permutations(nontrivial)}) > 1:
        return None
    return factor


def _product(terms) -> float:
    factor = 1
    for t in terms:
        factor *= t
    return factor


def _roots(units) -> dict[str, int]:
    """pint's root units of a unit expression (base unit → nonzero exponent)."""
    roots: dict[str, int] = {}
    _root_units(units, 1, roots, {}, {})
    return {name: e for name, e in roots.items() if e != 0}


def _dimensions(units) -> dict[str, int]:
    """The dimension of a unit expression: exponent per base dimension."""
    dims: dict[str, int] = {}
    for name, e in _roots(units).items():
        dim = _UNIT_DEFS[name][1]
        if dim and e:
            dims[dim] = dims.get(dim, 0) + e
    return {d: e for d, e in dims.items() if e != 0}


def _divided(src, dst) -> tuple[tuple[str, int], ...]:
    """pint's ``src / dst`` of UnitsContainers (src's order, then dst's new units)."""
    out = dict(src)
    for name, e in dst:
        out[name] = out.get(name, 0) - e
        if out[name] == 0:
            del out[name]
    return tuple(out.items())


@lru_cache(maxsize=1024)
def _factor(src, dst) -> float | None:
    """What pint's ``convert`` multiplies a float in ``src`` by to have it in ``dst``: the
    root factor of ``src / dst``, or 1 when the units are equal (pint returns the value
    itself, and x * 1 is x, bit for bit); None (ask pint) for other dimensions or a factor
    that depends on pint's history (:func:`_root_factor`)."""
    if dict(src) == dict(dst):
        return 1
    if _dimensions(src) != _dimensions(dst):
        return None
    return _root_factor(_divided(src, dst))


def _parse_plain(value: str, dim: Dimension, require_unit: bool) -> float | None:
    """:func:`_parse_with_pint`'s SI value of a plain text — a number, or a number, spaces
    and a unit expression of :data:`_SYMBOLS` (``"50 mm^2"``, ``"1.2 N*m^2"``,
    ``"-90 deg"``) — computed as pint computes it; None for any other text, a text pint
    would refuse or anything in doubt (pint answers those)."""
    text = value.strip()
    m = _PLAIN_TEXT.fullmatch(text) if len(text) <= MAX_TEXT else None
    if m is None or len(m.group(1)) > _MAX_NUMBER:
        return None
    number = m.group(1).lstrip("+")
    negative = number.startswith("-")
    digits = number.lstrip("-")
    if digits[0] == "0" and digits[1:2].isdigit():
        return None  # Python's tokenizer (pint's) splits "012" into two numbers
    try:  # pint's numbers: int if the text is one, else float; its unary minus is x * -1
        mag = int(digits)
    except ValueError:
        mag = float(digits)
    if negative:
        mag = mag * -1
    mag = float(mag)
    if not math.isfinite(mag):
        return None
    if m.group(2) is None:  # a bare number: SI, unless a unit is required
        return None if require_unit and dim is not DIMENSIONLESS else mag
    src = _plain_units(m.group(2))
    dst = _plain_units(dim.si_unit) if dim.si_unit else ()
    if src is None or dst is None or not _roots(src):
        # no unit, or units whose root units cancel ("1 m/m", "1 MN/mN"): pint calls
        # those unitless and returns their magnitude unconverted; its rules, its answer
        return None
    factor = _factor(src, dst)
    if factor is None or not math.isfinite(mag * factor):
        return None
    return mag * factor


@lru_cache(maxsize=256)
def _si_units(units) -> tuple[tuple[str, int], ...]:
    """The units of :func:`_si_for`'s text of ``units`` as pint reads that text back: the
    root units, the gram replaced by the mks system's kilogram, written by pint's
    formatter (numerator then denominator, each sorted by name)."""
    base: dict[str, int] = {}
    for name, e in _roots(units).items():
        name = _SYSTEM_BASE.get(name, name)
        base[name] = base.get(name, 0) + e
    return tuple(sorted((u, e) for u, e in base.items() if e > 0)) + tuple(
        sorted((u, e) for u, e in base.items() if e < 0))


def _format_plain(value_si: float, unit: str, digits: int, exact: bool) -> str | None:
    """:func:`_format_with_pint`'s text for a unit expression of :data:`_SYMBOLS`, by the
    same conversions (to the unit's SI base units as pint writes them: the mks system's,
    numerator then denominator, each sorted by name); None: ask pint (another unit, a
    value that is not finite, or no float that converts back exactly)."""
    units = _plain_units(unit)
    if not units or not _roots(units) or not math.isfinite(value_si):
        return None
    si = _si_units(units)
    to_unit, to_si = _factor(si, units), _factor(units, si)
    if to_unit is None or to_si is None:
        return None
    number = _number_text(value_si, value_si * to_unit, lambda x: x * to_si, digits, exact)
    return None if number is None else f"{number} {unit}"


def parse_quantity(value: object, dim: Dimension, *, field: str | None = None,
                   file: str | None = None, require_unit: bool = False) -> float:
    """Parse ``value`` (a number or a string with a unit) to an SI float of ``dim``.

    Plain texts are read without pint, as pint reads them (see the module doc); others
    by pint. ``require_unit`` refuses bare numbers (used for angles in files).
    Raises InputError naming the field, the value and the expected dimension.
    """
    if isinstance(value, bool):
        raise InputError(f"expected {_a(dim.name)}, got the boolean {value!r}", file=file,
                         field=field)
    if isinstance(value, int | float):
        if require_unit and dim is not DIMENSIONLESS:
            raise InputError(
                f"the number {value!r} has no unit; {_a(dim.name)} here must carry one "
                f"(e.g. \"{value} {'deg' if dim is ANGLE else dim.si_unit}\")",
                file=file, field=field)
        result = float(value)
    elif isinstance(value, str):
        result, why = _parse_text(value, dim, require_unit)
        if why:
            raise InputError(why, file=file, field=field)
    else:
        raise InputError(f"expected {_a(dim.name)} as a number or a string with a unit, got "
                         f"{type(value).__name__} {value!r}", file=file, field=field)
    if not math.isfinite(result):
        raise InputError(f"{value!r} is not a finite {dim.name}", file=file, field=field)
    return result


@lru_cache(maxsize=8192)
def _parse_text(value: str, dim: Dimension, require_unit: bool) -> tuple[float, str]:
    """(SI value, "") or (nan, the reason it cannot be read) for a quantity text; cached,
    since a scenario repeats its texts. A plain text (:func:`_parse_plain`) is read
    without pint; any other is pint's, remembered between starts (:class:`_Memo`)."""
    plain = _parse_plain(value, dim, require_unit) if _plain_route_on() else None
    if plain is not None:
        return plain, ""
    # what the answer depends on: the dimension's name (in messages) and whether it is
    # DIMENSIONLESS itself (compared by identity below), not only its unit
    args = (value, dim.name, dim.si_unit, dim is DIMENSIONLESS, require_unit)
    known = _MEMO.get("parse", args)
    if known is None:
        known = _parse_with_pint(value, dim, require_unit)
        _MEMO.put("parse", args, known)
    return known


def _parse_with_pint(value: str, dim: Dimension, require_unit: bool) -> tuple[float, str]:
    pint = _pint()
    Q_ = _quantity
    text = value.strip()
    if not text:
        return math.nan, f"empty value, expected {_a(dim.name)}"
    why = _unsafe_expression(text)
    if why:
        return math.nan, f"cannot read {_clip(value)} as {_a(dim.name)}: {why}"
    try:
        q = Q_(text)
    except Exception as exc:  # noqa: BLE001 - pint raises several unrelated error types
        return math.nan, f"cannot read {_clip(value)} as {_a(dim.name)}: {_clip(exc)}"
    try:
        if not isinstance(q, pint.Quantity):
            q = Q_(float(q), "")
        if q.dimensionless and dim is not DIMENSIONLESS and q.unitless:
            if require_unit:
                return math.nan, f"{value!r} has no unit; {_a(dim.name)} here must carry one"
            return float(q.magnitude), ""
        if q.dimensionality != dim.dimensionality:
            return math.nan, (f"{_clip(value)} is a {_describe_dimensionality(q)}, expected "
                              f"{_a(dim.name)} (e.g. in {dim.si_unit or '1'})")
        return float(q.to(dim.si_unit or "").magnitude), ""
    except (OverflowError, ValueError, TypeError, ZeroDivisionError):
        return math.nan, f"{_clip(value)} is not a finite {dim.name}"


_POWER = re.compile(r"\*\*|\^")
_EXPONENT = re.compile(r"\s*[-+]?\s*(\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)")


def _unsafe_expression(text: str) -> str | None:
    """Why pint should not evaluate ``text``, or None.

    pint evaluates arithmetic, so ``"9**9**9 m"`` would compute an integer with ~370
    million digits (minutes, gigabytes) and ``"10**400 m"`` one no float can hold. Only
    plain number exponents of at most MAX_EXPONENT, not chained, are let through.
    """
    if len(text) > MAX_TEXT:
        return f"{len(text)} characters; a quantity is at most {MAX_TEXT}"
    for m in _POWER.finditer(text):
        e = _EXPONENT.match(text, m.end())
        if e is None:
            return "an exponent must be a plain number (e.g. m^2)"
        if abs(float(e.group(1))) > MAX_EXPONENT:
            return (f"exponent {e.group(1)} is larger than {MAX_EXPONENT} (write a large "
                    "number as 1e15)")
        if _POWER.match(text[e.end():].lstrip()):
            return "chained exponents (a**b**c) are not allowed"
    return None


def same_quantity(a: str, b: str) -> bool:
    """Whether two quantity texts mean the very same SI value ("0.30 m", "300 mm")."""
    if _unsafe_expression(a) or _unsafe_expression(b):
        return False
    pint, Q_ = _pint(), _quantity
    try:
        qa, qb = Q_(a), Q_(b)
        if not (isinstance(qa, pint.Quantity) and isinstance(qb, pint.Quantity)):
            return False
        if qa.dimensionality != qb.dimensionality or qa.unitless != qb.unitless:
            return False
        return float(qa.to_base_units().magnitude) == float(qb.to_base_units().magnitude)
    except Exception:  # noqa: BLE001 - pint raises several unrelated error types
        return False


def _clip(value: object, n: int = 60) -> str:
    text = repr(value) if not isinstance(value, Exception) else str(value)
    return text if len(text) <= n else text[: n - 1] + "…"


def _a(noun: str) -> str:
    return ("an " if noun[0] in "aeiou" else "a ") + noun


def _describe_dimensionality(q: pint.Quantity) -> str:
    dims = {
        "length": LENGTH, "area": AREA, "force": FORCE, "torque or energy": TORQUE,
        "time": TIME, "bending stiffness": BENDING_STIFFNESS, "mass per length": LINEAR_DENSITY,
        "acceleration": ACCELERATION, "velocity": VELOCITY, "mass": MASS,
        "pressure": PRESSURE,
    }
    for name, d in dims.items():
        if q.dimensionality == d.dimensionality:
            return f"{name} ({q.units:~})"
    if q.dimensionless:
        return f"dimensionless quantity ({q.units:~})"
    return f"quantity of dimension {q.dimensionality}"


def parse_vector(value: object, dim: Dimension, n: int, *, field: str | None = None,
                 file: str | None = None, require_unit: bool = False) -> tuple[float, ...]:
    """Parse a list of ``n`` quantities of one dimension into SI floats."""
    if not isinstance(value, Sequence) or isinstance(value, str):
        raise InputError(f"expected a list of {n} values ({dim.name}), got {value!r}",
                         file=file, field=field)
    if len(value) != n:
        raise InputError(f"expected {n} values ({dim.name}), got {len(value)}", file=file,
                         field=field)
    return tuple(parse_quantity(v, dim, field=f"{field}[{i}]" if field else f"[{i}]",
                                file=file, require_unit=require_unit)
                 for i, v in enumerate(value))


def format_quantity(value_si: float, unit: str, digits: int = 6, *, exact: bool = True) -> str:
    """Format an SI value in ``unit`` with ``digits`` significant digits.

    With ``exact`` (files) the text reads back to the very same float: more digits are
    written where needed. Without it (display) the short form is kept. A unit of the
    plain symbols is formatted without pint, as pint would (see the module doc).
    """
    if not unit:
        return repr(float(value_si))
    args = (float(value_si), unit, digits, exact)
    plain = _format_plain(*args) if _plain_route_on() else None
    if plain is not None:
        return plain
    # the value by its repr: -0.0 == 0.0 as a key, but its text keeps the sign
    key = (repr(args[0]), *args[1:])
    known = _MEMO.get("format", key)
    if known is None:
        known = _format_with_pint(*args)
        _MEMO.put("format", key, known)
    return known


def _format_with_pint(value_si: float, unit: str, digits: int, exact: bool) -> str:
    Q_ = _quantity
    si = _ureg().parse_units(_si_for(unit))
    number = _number_text(value_si, float(Q_(value_si, si).to(unit).magnitude),
                          lambda x: float(Q_(x, unit).to(si).magnitude), digits, exact)
    return f"{float(value_si)!r} {si}" if number is None else f"{number} {unit}"


def _number_text(value_si: float, mag: float, back, digits: int, exact: bool) -> str | None:
    """The number of :func:`format_quantity`'s text: ``mag`` (``value_si`` in the unit)
    with ``digits`` significant digits; with ``exact``, one that ``back`` (unit → SI)
    turns into ``value_si`` again, or None when no float near ``mag`` does."""
    text = f"{mag:.{digits}g}"
    if exact and back(float(text)) != float(value_si):
        # Search the neighbouring floats for one that converts back exactly (deg ↔ rad).
        for direction in (math.inf, -math.inf):
            x = mag
            for _ in range(4):
                if back(x) == float(value_si):
                    return repr(x)
                x = math.nextafter(x, direction)
        return None
    return text


@cache
def _si_for(unit: str) -> str:
    """The SI (base-unit) expression of ``unit``: values in it equal our SI floats."""
    return str(_quantity(1.0, unit).to_base_units().units)
