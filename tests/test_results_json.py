"""results.json's text (:func:`solver.results_io.json_text`) is byte for byte
``json.dumps(doc, indent=1, allow_nan=False)``, and fails as it does: on the reference
study's document, on edge cases and on random nested documents."""

from __future__ import annotations

import enum
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from solver.results_io import json_text, results_document, results_json

REFERENCE = (Path(__file__).resolve().parent.parent / "samples" / "battery_modules"
             / "battery_modules_cu.toml")


def _json(doc) -> str:
    return json.dumps(doc, indent=1, allow_nan=False)


def _expected(doc) -> str:
    """What json.dumps(doc, indent=1, allow_nan=False) returns (also while it is refused)."""
    return json.JSONEncoder(indent=1, allow_nan=False).encode(doc)


def _refuse(*args, **kwargs):
    raise AssertionError("json_text handed the document to json.dumps")


@pytest.fixture
def no_fallback(monkeypatch):
    """Make json.dumps fail: json_text must then encode the document itself."""
    monkeypatch.setattr(json, "dumps", _refuse)


@pytest.fixture(scope="module")
def reference():
    """The reference study's result and its results.json document."""
    from solver.scenario import load_scenario
    from solver.study import run_study

    res = run_study(load_scenario(REFERENCE))
    return res, results_document(res)


def test_reference_document_is_json_dumps_byte_for_byte(reference, no_fallback):
    _, doc = reference
    expected = _expected(doc)
    assert len(expected) > 100_000  # centre lines and the rest, not a stub
    assert json_text(doc) == expected


def test_results_json_is_json_text_of_the_document(reference):
    res, doc = reference
    no_date = re.compile(r'"date": "[^"]*"')  # provenance: the second it was written
    assert no_date.sub("", results_json(res)) == no_date.sub("", _json(doc))


EDGE_FLOATS = [0.0, -0.0, 1e-320, 5e-324, -2.2250738585072014e-308, 1e16, 1e15, 9.999e15,
               1.7976931348623157e308, 1e-5, 1e-4, 0.1, 1 / 3, -123456789.125, 2.0**53 + 2]
EDGE_INTS = [0, -1, 2**53 + 1, -(2**63), 10**40]
TEXTS = ["", "plain", "é ü ß", "日本語", "emoji 🙂", "quote \" back\\slash /", "\x00\x01\x1f\x7f",
         "tab\tnew\nline\r", "\u2028\u2029", "\ud800 lone surrogate"]


def test_edge_cases_through_the_fast_walk(no_fallback):
    doc = {
        "floats": EDGE_FLOATS, "ints": EDGE_INTS, "mixed": [1, 2.5, -0.0, 10**30],
        "with bools": [1.0, True, 0, False, None], "tuple": (1.5, 2), "rows": [[1, 2.0]] * 3,
        "ragged": [[1.0], [2.0, 3.0], []], "tuple rows": ((0.5, -0.0), (1e16, 3)),
        "empty rows": [[], []], "empty": [[], {}, ()], "empty dict": {}, "texts": TEXTS,
        "numpy": [np.float64(0.1), np.float64(-0.0), np.float64(1e16)],
        "numpy scalar": np.float64(2.5), "nested": {"a": [{"b": [[[1.25]]]}]},
        1: "int key", 2.5: "float key", -0.0: "negative zero key", None: "None key",
        10**20: "big key", np.float64(0.5): "numpy key", "ключ \x07": [None, True, False],
    }
    keys = {True: 1, False: 0, 1e-320: [], 1e16: 1, "\ud83d": {}}  # True == 1: a dict apart
    for d in (doc, keys):
        assert json_text(d) == _expected(d)
    for scalar in [None, True, False, 0, -0.0, 1e-320, "x\ny", (), [], {}, np.float64(1.5)]:
        assert json_text(scalar) == _expected(scalar)


def _outcome(fn, doc) -> tuple:
    """("text", text) or (error type, message) of ``fn(doc)``."""
    try:
        return ("text", fn(doc))
    except (ValueError, TypeError) as err:
        return (type(err), str(err))


class _Repr(float):
    """A float whose repr is not float's (json writes float.__repr__)."""

    def __repr__(self) -> str:
        return "not a number"


class _Level(enum.IntEnum):
    """An int whose repr is not int's (json writes int.__repr__)."""

    LOW = 1
    HIGH = 10**20


BAD = [math.nan, math.inf, -math.inf, np.float64("nan"), np.float64("-inf"), object(),
       np.int64(3), np.float32(1.5), {1, 2}, b"bytes", 1j]


@pytest.mark.parametrize("bad", BAD, ids=lambda b: type(b).__name__ + ":" + repr(b)[:12])
@pytest.mark.parametrize("where", ["top", "number list", "rows", "dict value", "mixed list"])
def test_fails_as_json_does(bad, where):
    doc = {"top": bad, "number list": [1.0, 2, bad], "rows": [[1.0, 2.0], [bad, 3.0]],
           "dict value": {"a": {"b": bad}}, "mixed list": ["s", None, bad]}[where]
    expected = _outcome(_json, doc)
    assert expected[0] in (ValueError, TypeError)
    assert _outcome(json_text, doc) == expected


@pytest.mark.parametrize("key", [math.nan, math.inf, -math.inf, (1, 2), b"k", np.int64(1),
                                 frozenset()], ids=repr)
def test_bad_keys_fail_as_json_does(key):
    doc = {"ok": [1.0], "inner": {key: 1}}
    expected = _outcome(_json, doc)
    assert expected[0] in (ValueError, TypeError)
    assert _outcome(json_text, doc) == expected


def test_circular_and_deep_documents_fail_as_json_does():
    loop: list = [1.0]
    loop.append({"back": loop})
    assert _outcome(json_text, loop) == _outcome(_json, loop) == (
        ValueError, "Circular reference detected")
    deep: list = [0.5]
    for _ in range(10_000):
        deep = [deep]
    with pytest.raises(RecursionError):
        _json(deep)
    with pytest.raises(RecursionError):
        json_text(deep)


def test_subclass_reprs_are_not_used(no_fallback):
    doc = {"x": _Repr(1.5), "list": [_Repr(0.25), 1], "rows": [[_Repr(2.0)]],
           "level": _Level.HIGH, "levels": [_Level.LOW, 2], _Level.HIGH: "key"}
    text = json_text(doc)
    assert text == _expected(doc)
    assert "not a number" not in text and "Level" not in text


def test_a_huge_int_fails_as_json_does():
    doc = {"ints": [1, 10**5000]}
    assert _outcome(json_text, doc) == _outcome(_json, doc)


finite = st.floats(allow_nan=False, allow_infinity=False) | st.sampled_from(EDGE_FLOATS)
ints = st.integers() | st.sampled_from(EDGE_INTS)
number = finite | ints
unusual = st.sampled_from([math.nan, math.inf, -math.inf, np.float64("nan"), object(),
                           np.int64(1)])
scalar = (st.none() | st.booleans() | number | st.text() | st.sampled_from(TEXTS)
          | finite.map(np.float64) | finite.map(_Repr) | st.sampled_from(_Level))
key = (st.text() | st.sampled_from(TEXTS) | ints | finite | st.booleans() | st.none()
       | st.sampled_from(_Level))
number_list = st.lists(number, max_size=8) | st.lists(number | st.booleans(), max_size=5)


@st.composite
def rows(draw, cell=number):
    """A list of equally long lists (or tuples) of numbers: a centre line."""
    n = draw(st.integers(0, 4))
    row = st.lists(cell, min_size=n, max_size=n)
    return draw(st.lists(row.map(tuple) if draw(st.booleans()) else row, max_size=5))


def _documents(leaf):
    return st.recursive(
        leaf | number_list | rows(),
        lambda inner: (st.lists(inner, max_size=5) | st.lists(inner, max_size=3).map(tuple)
                       | st.dictionaries(key, inner, max_size=5)),
        max_leaves=30)


@settings(max_examples=300, deadline=None)
@given(_documents(scalar))
def test_random_documents_are_json_dumps_byte_for_byte(doc):
    assert json_text(doc) == _json(doc)


@settings(max_examples=150, deadline=None)
@given(_documents(scalar | unusual | rows(number | unusual)))
def test_random_documents_with_unusual_values_fail_as_json_does(doc):
    assert _outcome(json_text, doc) == _outcome(_json, doc)
