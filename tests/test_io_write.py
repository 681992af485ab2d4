"""Writing: exact write -> read round trips (TDMS, CSV and NumPy .npz), atomic writes, refusals."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from vibelab import io
from vibelab.errors import FileFormatError, ParameterError
from vibelab.recording import Recording

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "data" / "example" / "run.tdms"

META = {
    "run_id": "maxvel_01",
    "run_number": 3,
    "ok": True,
    "gain": 0.125,
    "params": {"start_velocity_rad_s": 30.0, "steps": [1, 2, 3], "note": None},
    "start_time": "2024-05-01T12:00:00.123456789Z",
    "file_properties": {"operator": "JC", "setpoint_velocity_rad_s": 60.0},
}


def _rec(n=257, fs=1000.0 / 3.0, t0=-0.125, meta=META):
    rng = np.random.default_rng(5)
    data = rng.standard_normal((n, 3)) * np.array([1e-3, 1.0, 1e6])
    data[0, 0] = -0.0
    data[1, 1] = np.nan
    data[2, 2] = np.inf
    data[3, 0] = 5e-324  # smallest subnormal
    return Recording(data, fs=fs, channels=["motor_angle", "accel_bearing_y", "x"],
                     units=["rad", "m/s^2", "furlongs"], t0=t0, meta=meta,
                     history=("simulate(seed=5)",))


def _same(a: Recording, b: Recording):
    # exact: same bits (NaN in the same places, -0.0 kept)
    assert a.data.tobytes() == np.ascontiguousarray(b.data).tobytes() or (
        np.array_equal(a.data, b.data, equal_nan=True)
        and np.array_equal(np.signbit(a.data), np.signbit(b.data)))
    assert a.fs == b.fs and a.t0 == b.t0
    assert a.channels == b.channels and a.units == b.units


@pytest.mark.parametrize("suffix", [".tdms", ".csv", ".npz"])
def test_round_trip_exact(tmp_path, suffix):
    rec = _rec()
    path = io.write(rec, tmp_path / f"out{suffix}")
    back = io.read(path)
    _same(back, rec)
    for key in ("run_id", "run_number", "ok", "gain", "params", "start_time"):
        assert back.meta[key] == rec.meta[key], key
    assert back.meta["file_properties"] == rec.meta["file_properties"]
    assert back.history[:-1] == rec.history
    assert back.meta["unknown_units"] == {"x": "furlongs"}


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    data=arrays(np.float64, st.tuples(st.integers(1, 40), st.integers(1, 3)),
                elements=st.floats(allow_nan=False, width=64)),
    fs=st.floats(1e-3, 1e7, allow_nan=False),
    t0=st.floats(-1e6, 1e6, allow_nan=False),
    suffix=st.sampled_from([".tdms", ".csv", ".npz"]),
)
def test_round_trip_property(data, fs, t0, suffix):
    rec = Recording(data, fs=fs, channels=[f"c{i}" for i in range(data.shape[1])],
                    units=["V"] * data.shape[1], t0=t0, meta={"k": [fs, t0]})
    with tempfile.TemporaryDirectory() as d:
        back = io.read(io.write(rec, Path(d) / f"r{suffix}"))
    np.testing.assert_array_equal(back.data, rec.data)
    assert back.fs == rec.fs and back.t0 == rec.t0 and back.meta["k"] == [fs, t0]


def test_rewrite_of_a_read_run_keeps_its_properties(tmp_path):
    enc = io.read(EXAMPLE, group="Encoders")
    out = io.write(enc, tmp_path / "copy.tdms")
    back = io.read(out)
    assert back.meta["file_properties"] == enc.meta["file_properties"]
    assert back.meta["start_time"] == enc.meta["start_time"]
    assert back.meta["group"] == "Encoders"
    assert back.meta["channel_properties"]["Motor Encoder"]["NI_ChannelName"] == "Dev1/ctr0"
    np.testing.assert_array_equal(back.data, enc.data)


def test_write_in_many_segments(tmp_path):
    rec = _rec(n=1000)
    path = io.tdms.write_tdms(rec, tmp_path / "seg.tdms", segment_samples=64)
    assert io.tdms.scan_segments(path).segments == 16
    _same(io.read(path), rec)


def test_refuses_to_overwrite_the_source(tmp_path):
    src = io.write(_rec(), tmp_path / "a.tdms")
    rec = io.read(src)
    before = src.read_bytes()
    with pytest.raises(ParameterError, match="refusing to overwrite the file"):
        io.write(rec, src)
    with pytest.raises(ParameterError, match="refusing to overwrite the file"):
        io.write(rec, tmp_path / "." / "a.tdms")
    assert src.read_bytes() == before


def test_atomic_write_leaves_old_file_on_failure(tmp_path, monkeypatch):
    target = io.write(_rec(n=10), tmp_path / "b.tdms")
    before = target.read_bytes()
    import nptdms

    def fail(self, *a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(nptdms.TdmsWriter, "write_segment", fail)
    with pytest.raises(RuntimeError, match="disk full"):
        io.write(_rec(n=20), target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.tdms"]


def test_write_errors(tmp_path):
    with pytest.raises(ParameterError, match="cannot tell the format"):
        io.write(_rec(), tmp_path / "x.lvm")
    with pytest.raises(ParameterError, match="needs a Recording"):
        io.write(np.zeros(3), tmp_path / "x.tdms")
    with pytest.raises(ParameterError, match="folder to write into does not exist"):
        io.write(_rec(), tmp_path / "nope" / "x.tdms")
    bad = Recording(np.zeros((2, 1)), fs=1.0, channels=["a,b"], units=["V"])
    with pytest.raises(FileFormatError, match="cannot be a CSV column name"):
        io.write(bad, tmp_path / "x.csv")
    with pytest.raises(ParameterError, match="not an ISO 8601 time"):
        io.write(_rec(meta={"start_time": "yesterday"}), tmp_path / "y.tdms")


def test_csv_layout_is_documented_plain_csv(tmp_path):
    import pandas as pd

    rec = _rec(n=5, fs=4.0, t0=0.0, meta={})
    path = io.write(rec, tmp_path / "p.csv")
    text = path.read_text()
    assert text.startswith("# vibelab CSV 1\n# fs_hz: 4.0\n# t0_s: 0.0\n")
    df = pd.read_csv(path, comment="#")
    assert list(df.columns) == ["time_s", "motor_angle [rad]", "accel_bearing_y [m/s^2]",
                                "x [furlongs]"]
    np.testing.assert_array_equal(df["time_s"], [0.0, 0.25, 0.5, 0.75, 1.0])


def test_written_file_has_the_usual_mode(tmp_path):
    import os

    umask = os.umask(0)
    os.umask(umask)
    path = io.write(_rec(n=4), tmp_path / "m.csv")
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask


@pytest.mark.parametrize("text", [
    "2024-01-01T05:30:00+05:30", "2024-01-01T05:30:00+0530", "2024-01-01T05:00:00+05",
    "2023-12-31T19:00:00-05:00", "2023-12-31T19:00:00-0500", "2024-01-01 00:00:00Z",
    "2024-01-01T00:00:00", "2024-01-01T00:00:00.000000000z",
])
def test_iso_times_with_every_utc_offset_form(text):
    """ISO 8601 allows +hh:mm, +hhmm and +hh; all name the same instant (2024-01-01 UTC)."""
    from vibelab.io._common import iso_to_ns, ns_to_iso

    assert ns_to_iso(iso_to_ns(text)) == "2024-01-01T00:00:00Z"


def test_iso_time_with_an_impossible_offset_is_refused():
    from vibelab.io._common import iso_to_ns

    with pytest.raises(ParameterError, match="UTC offset out of range"):
        iso_to_ns("2024-01-01T00:00:00+2500")


@pytest.mark.parametrize("suffix", [".tdms", ".csv"])
def test_round_trip_of_awkward_names_and_units(tmp_path, suffix):
    """Separators of other CSV dialects, parentheses, unicode, an empty name.

    (An empty unit reads back as "1": the readers normalise units, and "" is dimensionless.)
    """
    names = ["a;b", "a\tb", "Force (N)", "é/ü'x µ", ""]
    units = ["V", "count", "N", "m/s^2", "1"]
    rec = Recording(np.arange(15.0).reshape(5, 3).repeat([2, 2, 1], axis=1), fs=8.0,
                    channels=names, units=units)
    back = io.read(io.write(rec, tmp_path / f"n{suffix}"))
    assert back.channels == tuple(names) and back.units == tuple(units)
    np.testing.assert_array_equal(back.data, rec.data)


@pytest.mark.parametrize("name, unit, match", [
    (" pad", "V", "channel name ' pad' cannot be a CSV column name"),
    ("time_s", "s", "channel name 'time_s' cannot be a CSV column name"),
    ('say "x"', "V", "cannot be a CSV column name"),
    ("c", "V,x", "unit 'V,x' of channel 'c' cannot be written"),
    ("c", "a]b", "unit 'a]b' of channel 'c' cannot be written"),
])
def test_csv_refuses_names_it_cannot_give_back(tmp_path, name, unit, match):
    rec = Recording(np.zeros((2, 1)), fs=1.0, channels=[name], units=[unit])
    with pytest.raises(FileFormatError, match=match):
        io.write(rec, tmp_path / "x.csv")
    assert list(tmp_path.iterdir()) == []  # refused before any temporary file


@pytest.mark.parametrize("suffix", [".tdms", ".csv"])
def test_empty_recording_is_refused(tmp_path, suffix):
    rec = Recording(np.empty((0, 2)), fs=2.0, channels=["a", "b"], units=["V", "V"])
    with pytest.raises(ParameterError, match="has no samples"):
        io.write(rec, tmp_path / f"e{suffix}")


def test_format_argument_is_case_blind(tmp_path):
    path = io.write(_rec(n=4), tmp_path / "x.dat", format="TDMS")
    assert path.read_bytes()[:4] == b"TDSm"


def test_csv_name_with_parentheses_and_no_unit_keeps_its_name(tmp_path):
    rec = Recording(np.arange(3.0), fs=1.0, channels=["Gain (V)"], units=[""])
    back = io.read(io.write(rec, tmp_path / "g.csv"))
    assert back.channels == ("Gain (V)",) and back.units == ("1",)


def test_write_over_a_folder_or_into_a_read_only_one(tmp_path, monkeypatch):
    (tmp_path / "x.tdms").mkdir()
    with pytest.raises(ParameterError, match="is a folder; cannot write a file over it"):
        io.write(_rec(n=4), tmp_path / "x.tdms")

    def denied(*a, **k):  # tests run as root, where a chmod'ed folder is still writable
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkstemp", denied)
    with pytest.raises(ParameterError, match=r"cannot write into the folder \(Permission denied"):
        io.write(_rec(n=4), tmp_path / "y.csv")


def test_rewrite_of_a_scaled_file_is_not_scaled_again(tmp_path):
    """The data is written scaled, so no NI scale may follow it into the new file (on the
    channel, the group or the file: nptdms would apply it on reading)."""
    import tdms_scenarios as S

    src, expected = S.scaled_int(tmp_path)
    rec = io.read(src)
    back = io.read(io.write(rec, tmp_path / "copy.tdms"))
    for name, (values, _unit) in expected["G"].channels.items():
        # (raw * slope + intercept) * 1e-3 on both sides, in the same order: exact
        np.testing.assert_array_equal(back[name], values)
    assert not any(k.startswith("NI_Scal") for k in back.meta["group_properties"])
