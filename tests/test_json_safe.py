"""One JSON sanitiser (:func:`vibelab._json.json_safe`) behind every JSON vibelab writes:
``identify`` results, the campaign's files (``pipeline``), ``vibelab info --json``
and a mode's ``to_dict``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from vibelab import pipeline
from vibelab._json import json_safe
from vibelab.commands import info
from vibelab.identify import _base
from vibelab.modal.modes import Mode

#: A nested value with every kind the analysis returns, and its JSON form by hand.
NESTED = {
    "nan": float("nan"), "inf": -math.inf, "f64": np.float64(2.5), "f32": np.float32(0.25),
    "i64": np.int64(-7), "u8": np.uint8(200), "b": np.bool_(False), "t": True,
    "arr": np.array([[1.0, np.nan], [np.inf, 4.0]]), "int_arr": np.arange(3),
    "scalar_arr": np.array(3.5), "tuple": (1, (np.float64(np.nan), "x")), "none": None,
    "path": Path("runs") / "a.tdms", "str": "ok", 7: "int key", "set": {np.int64(5)},
    "nested": {"deeper": [{"z": np.float64(-np.inf)}]},
}
EXPECTED = {
    "nan": None, "inf": None, "f64": 2.5, "f32": 0.25, "i64": -7, "u8": 200, "b": False,
    "t": True, "arr": [[1.0, None], [None, 4.0]], "int_arr": [0, 1, 2], "scalar_arr": 3.5,
    "tuple": [1, [None, "x"]], "none": None, "path": str(Path("runs") / "a.tdms"),
    "str": "ok", "7": "int key", "set": [5], "nested": {"deeper": [{"z": None}]},
}


def test_json_safe_gives_plain_json_types():
    out = json_safe(NESTED)
    assert out == EXPECTED
    # exact Python types (a numpy scalar equal to its value would pass ==)
    assert type(out["i64"]) is int and type(out["f32"]) is float and type(out["b"]) is bool
    assert type(out["int_arr"][0]) is int and type(out["scalar_arr"]) is float
    # and strict JSON accepts it (no NaN, no numpy type)
    assert json.loads(json.dumps(out, allow_nan=False)) == EXPECTED


def test_json_safe_leaves_the_input_alone_and_str_of_the_unknown():
    arr = np.array([np.nan, 1.0])
    json_safe({"a": arr})
    assert np.isnan(arr[0])
    assert json_safe(object) == str(object)


def test_every_caller_is_the_one_sanitiser():
    with pytest.warns(DeprecationWarning, match=r"pipeline\.jsonable is deprecated"):
        assert pipeline.jsonable is json_safe
    assert _base.json_safe is json_safe
    assert info.json_safe is json_safe


def test_a_modes_dict_has_none_for_what_is_not_known():
    m = Mode(12.5, float("nan"), np.float64(3.0), frequency_std_hz=np.float64(np.inf),
             damping_std=None, damping_ratio_logdec=np.float32(0.5))
    d = m.to_dict()
    assert d["damping_ratio"] is None and d["frequency_std_hz"] is None
    assert d["damping_std"] is None
    assert d["damping_ratio_logdec"] == 0.5 and type(d["damping_ratio_logdec"]) is float
    assert json.dumps(d, allow_nan=False)


@pytest.mark.parametrize("value", [3, np.int64(3)])
def test_a_modes_optional_number_is_a_float(value):
    # an integer uncertainty is written as a float (3.0), as before
    assert json.dumps(Mode(1.0, value, 1.0).to_dict()["damping_ratio"]) == "3.0"
