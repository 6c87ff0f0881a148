"""The sweep file (SPEC 8.1, schema ``cablegrasp.sweep/1``): parameters and variants.

A sweep names a base scenario and ``[[vary]]`` entries, each a key path into the
scenario's TOML document (see :mod:`solver.sweep.keypath`) with its values:

- ``values = [...]`` — a list (numbers, strings with units, text such as ``"hertz"``,
  or whole TOML values such as a table of delays);
- ``range = [low, high]`` with ``count`` — evenly spaced, both ends included (grid);
- for sampling (``[sampling] mode = "random" | "latin"``): ``range`` with
  ``distribution = "uniform"`` (default) or ``"triangular"`` (+ ``mode``), or
  ``distribution = "normal"`` with ``mean`` and ``std``; a ``values`` list is drawn
  uniformly.

Numbers are handled in the unit the entry writes (``"0.15 N*m^2"`` → N*m^2), which is
also the unit of the entry's column in ``sweep.csv``. Every variant is checked by the
scenario reader itself, so a sweep can only produce scenarios that ``run`` accepts;
errors name the sweep file, the ``[[vary]]`` entry and the reason.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from solver import units
from solver.errors import InputError
from solver.scenario import Scenario, scenario_from_dict
from solver.sweep import keypath
from solver.sweep.keypath import KeyPathError, Target
from solver.tomlfile import read_toml

SCHEMA = "cablegrasp.sweep/1"
MODES = ("grid", "random", "latin")
DISTRIBUTIONS = ("uniform", "normal", "triangular")
TOP_KEYS = ("schema", "name", "scenario", "vary", "sampling")
VARY_KEYS = ("key", "values", "range", "count", "with", "distribution", "mean", "std", "mode")
SAMPLING_KEYS = ("mode", "n", "seed")
#: Per-parameter distinct values tried alone against the base scenario in `check`.
MAX_CHECKED_VALUES = 50

_NUMBER_TEXT = re.compile(r"\s*[-+]?(\d|\.\d)")


@dataclass(frozen=True)
class Parameter:
    """One ``[[vary]]`` entry. Numeric values are magnitudes in ``unit`` ("" = as is)."""

    index: int
    key: str
    targets: tuple[Target, ...]  # the key and its ``with`` keys, resolved in the base
    unit: str = ""
    values: tuple | None = None  # a list (grid, or drawn uniformly when sampling)
    distribution: str | None = None  # sampled ranges / normal
    low: float | None = None
    high: float | None = None
    peak: float | None = None  # triangular mode
    mean: float | None = None
    std: float | None = None

    @property
    def column(self) -> str:
        """The sweep.csv column: ``key [unit]`` (``[-]`` for a number without unit)."""
        if self.unit:
            return f"{self.key} [{self.unit}]"
        numeric = self.values is None or all(_is_number(v) for v in self.values)
        return f"{self.key} [-]" if numeric else self.key

    def toml_value(self, x):
        """The value written into the scenario document."""
        if self.unit and _is_number(x):
            return f"{float(x)!r} {self.unit}"
        return x

    def draw(self, u: np.ndarray) -> list:
        """Values for uniform deviates ``u`` in [0, 1) (inverse distribution functions)."""
        from scipy import stats

        if self.values is not None:
            idx = np.minimum((u * len(self.values)).astype(int), len(self.values) - 1)
            return [self.values[i] for i in idx]
        if self.distribution == "normal":
            x = stats.norm.ppf(u, loc=self.mean, scale=self.std)
        elif self.distribution == "triangular":
            c = (self.peak - self.low) / (self.high - self.low)
            x = stats.triang.ppf(u, c, loc=self.low, scale=self.high - self.low)
        else:
            x = self.low + u * (self.high - self.low)
        return [float(v) for v in x]

    def numeric(self, x) -> float:
        """A number for correlations: the value, or its index in a text ``values`` list."""
        if _is_number(x):
            return float(x)
        return float(self.values.index(x)) if self.values and x in self.values else math.nan


@dataclass(frozen=True)
class Variant:
    number: int  # 1-based, SPEC 8.1 order
    values: tuple  # one per parameter, as in Parameter.values / draw()


@dataclass(frozen=True)
class SweepSpec:
    path: Path
    name: str
    scenario_path: Path
    base: dict = field(repr=False)  # the base scenario's TOML document
    parameters: tuple[Parameter, ...]
    mode: str = "grid"
    n: int | None = None
    seed: int = 1

    # --- variants -------------------------------------------------------------------
    def variants(self) -> list[Variant]:
        if self.mode == "grid":
            combos = itertools.product(*(p.values for p in self.parameters))
            return [Variant(k + 1, tuple(c)) for k, c in enumerate(combos)]
        d = len(self.parameters)
        rng = np.random.default_rng(self.seed)
        if self.mode == "latin":
            from scipy.stats import qmc

            u = qmc.LatinHypercube(d=d, seed=rng).random(self.n)
        else:
            u = rng.random((self.n, d))
        cols = [p.draw(u[:, j]) for j, p in enumerate(self.parameters)]
        return [Variant(k + 1, tuple(c[k] for c in cols)) for k in range(self.n)]

    def document(self, variant: Variant) -> dict:
        """The variant's scenario TOML document (paths still relative to the scenario)."""
        doc = copy.deepcopy(self.base)
        for p, x in zip(self.parameters, variant.values, strict=True):
            self._apply(doc, p, x)
        return doc

    def _apply(self, doc: dict, p: Parameter, x) -> None:
        try:
            for t in p.targets:
                keypath.set_value(doc, t, p.toml_value(x))
        except InputError as exc:  # e.g. a pose offset without its unit
            raise InputError(f"{p.key} = {_show(x, p.unit)}: {_inner(exc)}", file=self.path,
                             field=f"vary[{p.index}]") from None

    def scenario(self, variant: Variant) -> Scenario:
        """The variant's parsed scenario; InputError names the sweep file and variant."""
        try:
            return scenario_from_dict(self.document(variant), self.scenario_path)
        except InputError as exc:
            vals = ", ".join(f"{p.key} = {_show(x, p.unit)}"
                             for p, x in zip(self.parameters, variant.values, strict=True))
            raise InputError(f"variant {variant.number} ({vals}) is not a valid scenario: "
                             f"{_inner(exc)}", file=self.path, field="vary") from None

    def fingerprint(self, variant: Variant) -> str:
        """A hash of the variant's inputs: a resumed sweep only reuses matching results."""
        text = json.dumps(self.document(variant), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    # --- validation -----------------------------------------------------------------
    def check(self) -> list[Scenario]:
        """Check every parameter alone against the base, then every variant; returns the
        variants' scenarios. Raises InputError (file, ``[[vary]]`` entry, reason)."""
        base = scenario_from_dict(copy.deepcopy(self.base), self.scenario_path)
        del base
        variants = self.variants()
        for p in self.parameters:
            self._check_alone(p, variants)
        return [self.scenario(v) for v in variants]

    def _check_alone(self, p: Parameter, variants: list[Variant]) -> None:
        j = self.parameters.index(p)
        seen: list = []
        for v in variants:
            x = v.values[j]
            if any(_same(x, s) for s in seen):
                continue
            seen.append(x)
            if len(seen) > MAX_CHECKED_VALUES:
                break
            doc = copy.deepcopy(self.base)
            self._apply(doc, p, x)
            try:
                scenario_from_dict(doc, self.scenario_path)
            except InputError as exc:
                where = f"vary[{p.index}]"
                if exc.reason.startswith("unknown key"):
                    raise InputError(f"{p.key!r} is not a scenario key ({_inner(exc)})",
                                     file=self.path, field=f"{where}.key") from None
                raise InputError(f"{p.key} = {_show(x, p.unit)} is not valid in the scenario "
                                 f"({_inner(exc)})", file=self.path, field=where) from None


# --------------------------------------------------------------------------------------
def _is_number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _same(a, b) -> bool:
    return type(a) is type(b) and a == b


def _show(x, unit: str) -> str:
    if _is_number(x):
        return f"{x:.6g} {unit}".strip()
    return json.dumps(x) if not isinstance(x, str) else repr(x)


def _inner(exc: InputError) -> str:
    where = ": ".join(s for s in (Path(exc.file).name if exc.file else None, exc.field) if s)
    return f"{where}: {exc.reason}" if where else exc.reason


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check the structure of a sweep file and its base scenario's TOML (the
    variants are checked by :meth:`SweepSpec.check`)."""
    file = Path(path).resolve()
    return sweep_from_dict(read_toml(file, "sweep file"), file)


def sweep_from_dict(data: dict, file: Path, base: dict | None = None) -> SweepSpec:
    """A sweep from its TOML document; ``file`` names it in errors and anchors the
    scenario path. ``base``: the scenario's document if already in memory (the desktop
    sweeps the open scenario), else it is read from ``scenario``."""
    r = _Errors(file)
    for key in data:
        if key not in TOP_KEYS:
            raise r.unknown("", key, TOP_KEYS)
    for key in ("schema", "scenario", "vary"):
        if key not in data:
            raise r(key, "missing required key")
    if data["schema"] != SCHEMA:
        raise r("schema", f"expected {SCHEMA!r}, got {data['schema']!r}")
    name = data.get("name", file.stem)
    if not isinstance(name, str):
        raise r("name", f"expected a string, got {name!r}")
    if not isinstance(data["scenario"], str) or not data["scenario"].strip():
        raise r("scenario", f"expected the scenario file's path, got {data['scenario']!r}")
    scenario_path = (file.parent / data["scenario"]).resolve()
    if base is None:
        if not scenario_path.is_file():
            raise r("scenario", f"file not found: {data['scenario']!r} (looked for "
                    f"{scenario_path})")
        base = read_toml(scenario_path, "scenario file")
    mode, n, seed = _read_sampling(r, data.get("sampling", {}))
    vary = data["vary"]
    if not isinstance(vary, list) or not all(isinstance(v, dict) for v in vary):
        raise r("vary", "expected an array of tables ([[vary]])")
    if not vary:
        raise r("vary", "a sweep needs at least one [[vary]] entry")
    params = tuple(_read_parameter(r, v, i, base, mode) for i, v in enumerate(vary))
    keys = [t.label() for p in params for t in p.targets]
    for i, k in enumerate(keys):
        if keys.index(k) != i:
            owner = next(p for p in params if any(t.label() == k for t in p.targets))
            raise r(f"vary[{owner.index}]", f"{k} is set by more than one [[vary]] entry")
    return SweepSpec(file, name, scenario_path, base, params, mode, n, seed)


class _Errors:
    """InputErrors about the sweep file."""

    def __init__(self, file: Path):
        self.file = file

    def __call__(self, field_: str, reason: str) -> InputError:
        return InputError(reason, file=self.file, field=field_)

    def unknown(self, path: str, key: str, allowed) -> InputError:
        import difflib

        close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.5)
        hint = f"; did you mean {close[0]!r}?" if close else f"; allowed: {', '.join(allowed)}"
        return self(f"{path}.{key}" if path else key, f"unknown key {key!r}{hint}")


def _read_sampling(r: _Errors, s) -> tuple[str, int | None, int]:
    if not isinstance(s, dict):
        raise r("sampling", "expected a table [sampling]")
    for key in s:
        if key not in SAMPLING_KEYS:
            raise r.unknown("sampling", key, SAMPLING_KEYS)
    mode = s.get("mode", "grid")
    if mode not in MODES:
        raise r("sampling.mode", f"{mode!r} is not one of {', '.join(MODES)}")
    n = s.get("n")
    if mode == "grid":
        if n is not None:
            raise r("sampling.n", "n is for random / latin sampling; a grid has every "
                    "combination of the [[vary]] values")
    elif not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise r("sampling.n", f"{mode} sampling needs the number of variants n ≥ 1, got {n!r}")
    seed = s.get("seed", 1)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise r("sampling.seed", f"expected a non-negative integer, got {seed!r}")
    return mode, n, seed


def _read_parameter(r: _Errors, v: dict, i: int, base: dict, mode: str) -> Parameter:
    where = f"vary[{i}]"
    for key in v:
        if key not in VARY_KEYS:
            raise r.unknown(where, key, VARY_KEYS)
    if "key" not in v:
        raise r(f"{where}.key", "missing required key (the key path into the scenario)")
    key = v["key"]
    also = v.get("with", [])
    if not isinstance(also, list) or not all(isinstance(k, str) for k in also):
        raise r(f"{where}.with", "expected a list of key paths")
    tg: list[Target] = []
    for j, k in enumerate([key, *also]):
        try:
            tg += keypath.targets(base, k)
        except KeyPathError as exc:
            raise r(f"{where}.key" if j == 0 else f"{where}.with[{j - 1}]",
                    f"{k!r}: {exc}") from None
    has = [k for k in ("values", "range", "mean") if k in v]
    sampled = mode != "grid"
    if not sampled:
        for k in ("distribution", "mean", "std", "mode"):
            if k in v:
                raise r(f"{where}.{k}", f"{k} is for sampling (set [sampling] mode = "
                        "\"random\" or \"latin\"); a grid takes values or range + count")
    if len(has) != 1:
        raise r(where, "give the values exactly one way: values = [...], range = [low, high]"
                + (" with count" if not sampled else ", or mean + std (normal)")
                + (f"; found {', '.join(has)}" if has else ""))
    if "values" in v:
        if "count" in v:
            raise r(f"{where}.count", "count goes with range, not with values")
        if "distribution" in v and v["distribution"] != "uniform":
            raise r(f"{where}.distribution", "a values list is drawn uniformly; "
                    "use range or mean + std for other distributions")
        unit, values = _read_values(r, v["values"], f"{where}.values")
        return Parameter(i, key, tuple(tg), unit, values)
    if "range" in v:
        unit, (lo, hi) = _read_numbers(r, v["range"], f"{where}.range", 2)
        if not lo < hi:
            raise r(f"{where}.range", f"expected low < high, got {v['range']!r}")
        if not sampled:
            count = v.get("count")
            if not isinstance(count, int) or isinstance(count, bool) or count < 2:
                raise r(f"{where}.count", f"a range needs count ≥ 2 (evenly spaced values, "
                        f"ends included), got {count!r}")
            # 12 significant digits: 0.6, not 0.6000000000000001 (values a user can retype)
            vals = [float(f"{x:.12g}") for x in np.linspace(lo, hi, count)]
            if all(isinstance(x, int) for x in v["range"]) and all(float(x).is_integer()
                                                                   for x in vals):
                vals = [int(x) for x in vals]
            return Parameter(i, key, tuple(tg), unit, tuple(vals))
        if "count" in v:
            raise r(f"{where}.count", "count is for grids; sampling draws [sampling] n variants")
        dist = v.get("distribution", "uniform")
        if dist not in ("uniform", "triangular"):
            raise r(f"{where}.distribution", f"{dist!r} with range: expected uniform or "
                    "triangular" + ("; normal takes mean + std" if dist == "normal" else ""))
        peak = None
        if dist == "triangular":
            if "mode" not in v:
                raise r(f"{where}.mode", "a triangular distribution needs its mode (peak)")
            peak = _read_numbers(r, [v["mode"]], f"{where}.mode", 1, unit)[1][0]
            if not lo <= peak <= hi:
                raise r(f"{where}.mode", f"the mode must lie within the range {v['range']!r}")
        elif "mode" in v:
            raise r(f"{where}.mode", "mode is the peak of a triangular distribution")
        return Parameter(i, key, tuple(tg), unit, None, dist, lo, hi, peak)
    if v.get("distribution", "normal") != "normal":
        raise r(f"{where}.distribution", "mean + std describe a normal distribution")
    if "std" not in v:
        raise r(f"{where}.std", "a normal distribution needs std")
    unit, (mean,) = _read_numbers(r, [v["mean"]], f"{where}.mean", 1)
    std = _read_numbers(r, [v["std"]], f"{where}.std", 1, unit)[1][0]
    if not std > 0:
        raise r(f"{where}.std", f"must be positive, got {v['std']!r}")
    return Parameter(i, key, tuple(tg), unit, None, "normal", mean=mean, std=std)


def _read_values(r: _Errors, values, where: str) -> tuple[str, tuple]:
    if not isinstance(values, list) or not values:
        raise r(where, "expected a non-empty list of values")
    numeric = [x for x in values if _is_number(x) or _is_quantity_text(x)]
    if numeric and len(numeric) == len(values) and any(isinstance(x, str) for x in values):
        return _read_numbers(r, values, where, len(values))
    return "", tuple(values)


def _is_quantity_text(x) -> bool:
    return isinstance(x, str) and _NUMBER_TEXT.match(x) is not None


def _read_numbers(r: _Errors, values, where: str, n: int, unit: str | None = None
                  ) -> tuple[str, tuple[float, ...]]:
    """Numbers or quantity strings → magnitudes in one unit (the first value's)."""
    if not isinstance(values, list) or len(values) != n:
        raise r(where, f"expected {n} values, got {values!r}")
    out = []
    for k, x in enumerate(values):
        at = f"{where}[{k}]" if n > 1 else where
        if _is_number(x):
            if unit:
                raise r(at, f"{x!r} has no unit; the other values are in {unit}")
            unit = ""
            out.append(float(x))
            continue
        if not _is_quantity_text(x):
            raise r(at, f"expected a number or a quantity such as \"0.2 N*m^2\", got {x!r}")
        try:
            q = units.Q_(x.strip())
        except Exception as exc:  # pint raises several unrelated error types
            raise r(at, f"cannot read {x!r} as a quantity: {exc}") from None
        if unit is None:
            unit = _unit_text(x)
        try:
            out.append(float(q.to(unit).magnitude) if unit else float(q.to("").magnitude))
        except Exception:
            raise r(at, f"{x!r} does not have the dimension of {unit or 'a pure number'}"
                    ) from None
    return unit or "", tuple(out)


def _unit_text(x: str) -> str:
    """The unit as written after the number: ``"0.15 N*m^2"`` → ``"N*m^2"``."""
    m = re.match(r"\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*", x)
    return x[m.end():].strip() if m else ""
