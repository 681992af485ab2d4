"""The fast TDMS path and nptdms's private API (``vibelab/io/_nptdms_fast.py``).

The fast path reads nptdms 1.x's parsed segment index. These tests fail, with a message
saying what moved, when an installed nptdms no longer has an attribute it reads
(:func:`internals_problem`); and they check that reading still gives nptdms's own
values through its public API when one does move (each attribute hidden in turn, as a
rename in a new nptdms would).
"""

from __future__ import annotations

import sys
import tomllib
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest
from nptdms import ChannelObject, TdmsFile, TdmsWriter
from packaging.requirements import Requirement

from vibelab import io
from vibelab.io import _nptdms_fast

ROOT = Path(__file__).resolve().parents[1]


def _classes():
    from nptdms import reader, tdms, tdms_segment

    return {"TdmsFile": tdms.TdmsFile, "TdmsChannel": tdms.TdmsChannel,
            "TdmsReader": reader.TdmsReader, "TdmsSegment": tdms_segment.TdmsSegment,
            "TdmsSegmentObject": tdms_segment.TdmsSegmentObject}


def hide_from_vibelab(monkeypatch, cls, name):
    """Make ``cls.name`` raise AttributeError when vibelab's code reads it, while nptdms
    keeps using it: what vibelab sees of a new nptdms that renamed it."""
    owner = next((k for k in cls.__mro__ if name in k.__dict__), None)
    original = None if owner is None else owner.__dict__[name]

    def get(obj):
        if original is None:  # an instance attribute, kept in the instance's __dict__
            try:
                return obj.__dict__[name]
            except KeyError:
                raise AttributeError(name) from None
        return original.__get__(obj, type(obj))

    def put(obj, value):
        if original is None:
            obj.__dict__[name] = value
        else:
            original.__set__(obj, value)

    def fget(obj):
        if sys._getframe(1).f_globals.get("__name__", "").startswith("vibelab"):
            raise AttributeError(f"{cls.__name__}.{name} (hidden by the test)")
        return get(obj)

    monkeypatch.setattr(cls, name, property(fget, put), raising=False)


def _multi_segment_file(path: Path) -> np.ndarray:
    """Three float64 channels in 5 segments, one of them int32: the fast path's case."""
    rng = np.random.default_rng(3)
    data = rng.standard_normal((500, 3))
    ints = rng.integers(-1000, 1000, 500).astype(np.int32)
    with TdmsWriter(path) as w:
        for s in range(5):
            a, b = s * 100, (s + 1) * 100
            props = {"wf_increment": 1e-3, "unit_string": "V"} if s == 0 else None
            w.write_segment([ChannelObject("g", f"c{j}", data[a:b, j], props)
                             for j in range(3)]
                            + [ChannelObject("g", "i", ints[a:b], props)])
    return np.column_stack([data, ints.astype(np.float64)])


def test_the_installed_nptdms_has_what_the_fast_path_reads():
    # the message says which attribute moved and what to update
    problem = _nptdms_fast.internals_problem()
    assert problem is None, problem


def test_the_fast_path_is_what_reads_a_plain_file(tmp_path, monkeypatch):
    # with the internals there, no channel of a plain file goes to nptdms's reader
    path = tmp_path / "plain.tdms"
    expected = _multi_segment_file(path)
    from vibelab.io import tdms as vtdms

    def no_public_reader(*args, **kwargs):
        raise AssertionError("a plain channel was read through nptdms's public API")

    monkeypatch.setattr(vtdms._fastread, "_read_through_nptdms", no_public_reader)
    monkeypatch.setattr(vtdms._fastread, "_read_group_through_nptdms", no_public_reader)
    rec = io.read(path)
    np.testing.assert_array_equal(rec.data, expected)


@pytest.mark.parametrize("cls_name,attr", _nptdms_fast.INTERNALS,
                         ids=[f"{c}.{a}" for c, a in _nptdms_fast.INTERNALS])
def test_a_moved_internal_is_named_and_reading_falls_back(tmp_path, monkeypatch, cls_name,
                                                          attr):
    path = tmp_path / "plain.tdms"
    expected = _multi_segment_file(path)
    hide_from_vibelab(monkeypatch, _classes()[cls_name], attr)
    problem = _nptdms_fast.internals_problem()
    assert problem is not None and f"{cls_name}.{attr}" in problem
    assert "public API" in problem and "_nptdms_fast.py" in problem
    # the public API gives the same values, bit for bit (float64 and int32 are exact)
    rec = io.read(path)
    np.testing.assert_array_equal(rec.data, expected)
    chunks = list(io.iter_chunks(path, ["c1", "i"], chunk_samples=130))
    np.testing.assert_array_equal(np.vstack([c.data for c in chunks]), expected[:, [1, 3]])
    with TdmsFile.open(path) as f:  # nptdms itself is untouched by the hiding
        np.testing.assert_array_equal(f["g"]["c0"][:], expected[:, 0])


def test_a_renamed_segment_object_class_is_reported(monkeypatch):
    from nptdms import tdms_segment

    class Renamed(tdms_segment.TdmsSegmentObject):
        __slots__ = []

    monkeypatch.setattr(tdms_segment, "TdmsSegmentObject", Renamed)
    problem = _nptdms_fast.internals_problem()
    assert problem is not None and "TdmsSegmentObject" in problem


def test_nptdms_is_pinned_to_the_major_version_the_fast_path_was_written_for():
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    req = next(Requirement(d) for d in deps if Requirement(d).name.lower() == "nptdms")
    assert req.specifier.contains(version("nptdms"))
    assert "1.7" in req.specifier and "1.99" in req.specifier
    assert "2.0" not in req.specifier and "1.6" not in req.specifier
