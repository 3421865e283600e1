"""planner.io.jsonable: NumPy values become Python ones, non-finite floats become None / "inf" / "-inf",
recursively through dicts, lists and tuples; dumps() is that JSON with a final newline."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from planner.io.jsonable import dumps, jsonable


def test_jsonable_replaces_non_finite_floats():
    assert jsonable(math.nan) is None
    assert jsonable(math.inf) == "inf" and jsonable(-math.inf) == "-inf"
    assert jsonable(np.float32("nan")) is None and jsonable(np.float64("-inf")) == "-inf"
    assert jsonable(0.25) == 0.25 and jsonable(-0.0) == 0.0


def test_jsonable_gives_python_types_for_numpy_scalars_and_arrays():
    out = jsonable({"i": np.int64(3), "f": np.float32(0.5), "b": np.bool_(True), "a": np.array([[1.0, np.nan]])})
    assert out == {"i": 3, "f": 0.5, "b": True, "a": [[1.0, None]]}
    assert type(out["i"]) is int and type(out["f"]) is float and type(out["b"]) is bool
    assert type(out["a"][0][0]) is float


def test_jsonable_recurses_and_turns_tuples_and_paths_into_lists_and_strings():
    data = {"outer": ({"inner": [np.inf, (1, np.float64(2.0))]}, Path("params") / "a.toml"), "s": "inf", "n": None}
    assert jsonable(data) == {"outer": [{"inner": ["inf", [1, 2.0]]}, "params/a.toml"], "s": "inf", "n": None}


def test_jsonable_leaves_its_input_unchanged():
    data = {"x": [math.nan, np.arange(2)]}
    jsonable(data)
    assert math.isnan(data["x"][0]) and isinstance(data["x"][1], np.ndarray)


def test_dumps_is_strict_json_with_a_final_newline():
    text = dumps({"v": [np.float64(1.0), math.nan, math.inf]}, indent=None)
    assert text == '{"v": [1.0, null, "inf"]}\n'               # strict JSON: no NaN or Infinity literals
    assert dumps([1]) == "[\n  1\n]\n"                     # default indent 2
