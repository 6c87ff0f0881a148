"""Quantities with units: one pint registry for the whole program.

Every quantity a user types or a file holds may carry a unit (``"50 mm^2"``,
``"1.2 N*m^2"``, ``"90 deg"``). A bare number means SI, except angles read from files,
which must carry a unit. Everything returned is a plain SI float.

pint and its registry (~0.4 s of CPU, a tenth of a run) load on first use, and what pint
answered for :func:`parse_quantity`'s texts and :func:`format_quantity` is remembered per
user in the disk cache (:mod:`solver.cache`, keyed by pint's installed files and this
module's source), so a start that meets only texts it has seen before does not import
pint at all. ``ureg`` and ``Q_`` (pint's registry and its Quantity) are module attributes
that load pint when read.
"""

from __future__ import annotations

import atexit
import math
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


def parse_quantity(value: object, dim: Dimension, *, field: str | None = None,
                   file: str | None = None, require_unit: bool = False) -> float:
    """Parse ``value`` (a number or a string with a unit) to an SI float of ``dim``.

    ``require_unit`` refuses bare numbers (used for angles in files).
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
    since a scenario repeats its texts and pint's parser dominates reading a file, and
    remembered between starts (:class:`_Memo`)."""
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


MAX_TEXT = 200  # characters of one quantity: "0.35 m", "1.2 N*m^2", never a program
MAX_EXPONENT = 12  # |n| in "m^n" / "10**n": larger powers only build huge numbers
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
    written where needed. Without it (display) the short form is kept.
    """
    if not unit:
        return repr(float(value_si))
    args = (float(value_si), unit, digits, exact)
    known = _MEMO.get("format", args)
    if known is None:
        known = _format_with_pint(*args)
        _MEMO.put("format", args, known)
    return known


def _format_with_pint(value_si: float, unit: str, digits: int, exact: bool) -> str:
    Q_ = _quantity
    si = _ureg().parse_units(_si_for(unit))
    mag = float(Q_(value_si, si).to(unit).magnitude)

    def back(x: float) -> float:
        return float(Q_(x, unit).to(si).magnitude)

    text = f"{mag:.{digits}g}"
    if exact and back(float(text)) != float(value_si):
        # Search the neighbouring floats for one that converts back exactly (deg ↔ rad).
        text = repr(mag)
        for direction in (math.inf, -math.inf):
            x = mag
            for _ in range(4):
                if back(x) == float(value_si):
                    text = repr(x)
                    break
                x = math.nextafter(x, direction)
            else:
                continue
            break
        else:
            return f"{float(value_si)!r} {si}"
    return f"{text} {unit}"


@cache
def _si_for(unit: str) -> str:
    """The SI (base-unit) expression of ``unit``: values in it equal our SI floats."""
    return str(_quantity(1.0, unit).to_base_units().units)
