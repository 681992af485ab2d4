"""Reading TDMS: generated scenarios with known answers, nptdms as second implementation,
error paths, truncation, chunked and subset reading, rig mapping."""

from __future__ import annotations

import math
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest
import tdms_scenarios as S
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nptdms import ChannelObject, TdmsFile, TdmsWriter

from vibelab import io
from vibelab.errors import ChannelError, FileFormatError, ParameterError, TimebaseError
from vibelab.io import _nptdms_fast
from vibelab.io import tdms as vtdms
from vibelab.io.manifests import THESIS_RIG_TOML, thesis_rig

ROOT = Path(__file__).resolve().parents[1]
_RPM = 2 * math.pi / 60
EXAMPLE = ROOT / "data" / "example" / "run.tdms"
RIG = ROOT / "data" / "rig.toml"


def _check(rec, exp: S.Expected):
    assert rec.fs == exp.fs
    assert rec.t0 == exp.t0
    assert rec.meta["start_time"] == exp.start_time
    assert set(exp.skipped) <= set(rec.meta["skipped_channels"])
    assert rec.meta["unknown_units"] == exp.unknown_units
    assert list(rec.channels) == list(exp.channels)
    for name, (values, unit) in exp.channels.items():
        assert rec.unit(name) == unit
        # unit conversion is one float multiplication on both sides: exact
        np.testing.assert_array_equal(rec[name], values)


@pytest.mark.parametrize("name", sorted(S.SCENARIOS))
def test_scenarios_read_all(tmp_path, name):
    path, expected = S.SCENARIOS[name](tmp_path)
    timed = {k: e for k, e in expected.items() if e.fs is not None}
    recs = io.read_all(path)
    assert set(recs) == set(timed)
    for key, exp in timed.items():
        _check(recs[key], exp)
        _check(io.read(path, group=key), exp)


@pytest.mark.parametrize("name", sorted(S.SCENARIOS))
def test_fast_reader_matches_nptdms_reader(tmp_path, name, monkeypatch):
    """The direct byte reader and nptdms's read_data path give identical arrays."""
    path, expected = S.SCENARIOS[name](tmp_path)
    fast = io.read_all(path)
    asked = []

    def all_fallback(group, names):
        asked.extend(names)
        return dict.fromkeys(names, vtdms._FALLBACK)

    # patched where _read_columns looks it up (the package re-exports it)
    monkeypatch.setattr(vtdms._fastread, "_group_plans", all_fallback)
    slow = io.read_all(path)
    assert sorted(asked) == sorted(c for r in fast.values() for c in r.channels)
    for key in fast:
        np.testing.assert_array_equal(fast[key].data, slow[key].data)


@pytest.mark.parametrize("name", sorted(S.SCENARIOS))
def test_against_nptdms_read(tmp_path, name):
    """Second implementation: nptdms's TdmsFile.read + channel[:] (times the unit factor)."""
    path, _ = S.SCENARIOS[name](tmp_path)
    ref = TdmsFile.read(path)
    for rec in io.read_all(path).values():
        for name_ in rec.channels:
            raw = np.asarray(ref[rec.meta["group"]][name_][:], dtype=np.float64)
            factor = io.core.normalize_unit(
                rec.meta["channel_properties"][name_].get("unit_string")).factor
            np.testing.assert_array_equal(rec[name_], raw * factor)


def test_fast_path_is_used_for_plain_segments(tmp_path, monkeypatch):
    path, _ = S.fragmented(tmp_path)
    calls = []
    real = vtdms._group_plans

    def spy(group, names):
        out = real(group, names)
        calls.append({n: p is not vtdms._FALLBACK for n, p in out.items()})
        return out

    monkeypatch.setattr(vtdms._fastread, "_group_plans", spy)
    io.read(path)
    assert len(calls) == 1 and list(calls[0].values()) == [True, True]


def test_daqmx_goes_through_nptdms_scaling(tmp_path):
    path, _ = S.daqmx_raw(tmp_path)
    with TdmsFile.open(path) as f:
        assert vtdms._group_plans(f["Dev"], ["ai0"]) == {"ai0": vtdms._FALLBACK}
    rec = io.read(path)
    assert rec.meta["channel_properties"]["ai0"]["NI_ChannelName"] == "Dev1/ai0"
    # 1 / 2e-5 is 49999.99999999999 in float64; 50000 reproduces wf_increment exactly
    assert rec.fs == 50000.0


def test_several_clocks_need_a_group(tmp_path):
    path, _ = S.two_groups_rates_units(tmp_path)
    with pytest.raises(TimebaseError, match=r"2 clocks \(groups \['Fast', 'Slow'\]\)"):
        io.read(path)
    # channels that are all in one group choose it
    assert io.read(path, channels=["speed"]).meta["group"] == "Slow"


def test_group_with_several_clocks_needs_the_clock_key(tmp_path):
    path, _ = S.mixed_rates_in_group(tmp_path)
    with pytest.raises(TimebaseError, match=r"holds 2 clocks.*G \(10 Hz\)"):
        io.read(path, group="G")
    assert io.read(path, group="G", channels=["b"]).fs == 5.0  # 1 / 0.2: one IEEE division


def test_unknown_group_and_channel(tmp_path):
    path, _ = S.two_groups_rates_units(tmp_path)
    with pytest.raises(ChannelError, match=r"no group 'Nope'.*groups are \['Fast', 'Slow'\]"):
        io.read(path, group="Nope")
    with pytest.raises(ChannelError, match=r"has no channel \['nope'\].*channels are"):
        io.read(path, group="Fast", channels=["nope"])


def test_group_without_time_base_needs_fs(tmp_path):
    path, expected = S.no_time_base(tmp_path)
    with pytest.raises(TimebaseError, match=r"'Untimed' has no time base.*fs=.*--fs"):
        io.read(path, group="Untimed")
    with pytest.raises(TimebaseError, match="'Untimed' has no time base"):
        io.read_all(path)
    rec = io.read(path, group="Untimed", fs=4.0)
    assert rec.fs == 4.0 and rec.meta["fs_source"] == "given (fs=)"
    np.testing.assert_array_equal(rec["b"], expected["Untimed"].channels["b"][0])
    both = io.read_all(path, fs=4.0)
    assert both["Timed"].fs == 10.0 and both["Untimed"].fs == 4.0


def test_fs_overrides_the_file_with_a_warning_when_they_disagree(tmp_path):
    """fs= means one thing everywhere: the rate of the clock read. It overrode nothing
    before (read refused it, describe ignored it); a file's time base may be wrong."""
    path, _ = S.no_time_base(tmp_path)
    with pytest.warns(io.TimingWarning, match=r"'Timed': using fs=11 Hz as given; the file's "
                                              r"time base \(wf_increment\) says 10 Hz"):
        rec = io.read(path, group="Timed", fs=11.0)
    assert rec.fs == 11.0 and rec.meta["fs_source"] == "given (fs=)"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # agreeing rates: no note
        assert io.read(path, group="Timed", fs=10.0).fs == 10.0


def test_non_uniform_timestamps_are_refused(tmp_path):
    path, _ = S.timestamp_clock(tmp_path, jitter=True)
    with pytest.raises(TimebaseError, match=r"not uniform.*vibelab\.signal\.resample"):
        io.read(path)
    info = io.describe(path)
    assert info.recordings[0].fs_hz is None
    assert info.recordings[0].timing["uniform"] is False


def test_truncated_file_reads_complete_segments_with_a_warning(tmp_path):
    path, expected = S.truncated(tmp_path)
    with pytest.warns(io.TruncatedFileWarning, match="ends 20 bytes short.*2 complete"):
        rec = io.read(path)
    _check(rec, expected["G"])


def test_unknown_length_segment_is_left_out(tmp_path):
    x = np.arange(4.0)
    wf = {"wf_increment": 1.0}
    seg1 = S.segment(S.TOC_META | S.TOC_RAW | S.TOC_NEW_OBJ,
                     [S.obj("/", S.no_data()), S.obj(S.grp("G"), S.no_data()),
                      S.obj(S.ch("G", "x"), S.raw_index(S.T_DOUBLE, 4), wf)], x.tobytes())
    seg2 = S.segment(S.TOC_RAW, None, (x + 4).tobytes(), unknown_length=True)
    path = tmp_path / "crash.tdms"
    path.write_bytes(seg1 + seg2)
    with pytest.warns(io.TruncatedFileWarning, match="unknown length"):
        rec = io.read(path)
    np.testing.assert_array_equal(rec["x"], x)


def test_file_without_a_complete_segment(tmp_path):
    path, _ = S.truncated(tmp_path)
    path.write_bytes(path.read_bytes()[:40])
    with pytest.raises(FileFormatError, match="no complete TDMS segment"):
        io.read(path)
    path.write_bytes(b"TDSm")
    with pytest.raises(FileFormatError, match="no complete TDMS segment"):
        io.read(path)


def test_not_tdms(tmp_path):
    bad = tmp_path / "x.tdms"
    bad.write_bytes(b"hello world, not tdms at all....")
    with pytest.raises(FileFormatError, match="not a TDMS file"):
        io.read(bad)
    index = tmp_path / "x.tdms_index"
    index.write_bytes(b"TDSh" + bytes(24))
    with pytest.raises(FileFormatError, match="index file"):
        io.read(index)
    path, _ = S.fragmented(tmp_path, 3)
    data = bytearray(path.read_bytes())
    second = data.index(b"TDSm", 4)
    data[second:second + 4] = b"XXXX"
    path.write_bytes(bytes(data))
    # a damaged region after complete segments: those are read, the rest left out
    with pytest.warns(io.TruncatedFileWarning, match=r"segment 2 at byte \d+ does not start "
                                                     r"with 'TDSm'.*first 1 complete"):
        assert io.read(path).n_samples == 17


def test_missing_file():
    with pytest.raises(FileFormatError, match="file not found"):
        io.read("/nonexistent/run.tdms")


def test_iter_chunks_bounded_and_complete(tmp_path):
    path, expected = S.fragmented(tmp_path)
    chunks = list(io.iter_chunks(path, ["y"], 1000))
    assert [len(c) for c in chunks] == [1000] * 5 + [100]
    for i, c in enumerate(chunks):
        assert c.channels == ("y",)
        assert c.t0 == i * 1000 / 100.0
    np.testing.assert_array_equal(np.concatenate([c["y"] for c in chunks]),
                                  expected["G"].channels["y"][0])


def test_iter_chunks_rejects_bad_size(tmp_path):
    path, _ = S.fragmented(tmp_path, 2)
    with pytest.raises(io.core.ParameterError, match="chunk_samples must be >= 1"):
        next(io.iter_chunks(path, None, 0))


def test_channel_subset_reads_only_those_channels(tmp_path, monkeypatch):
    path, _ = S.two_groups_rates_units(tmp_path)
    read = []
    real = vtdms._group_plans

    def spy(group, names):
        read.extend(names)
        return real(group, names)

    monkeypatch.setattr(vtdms._fastread, "_group_plans", spy)
    rec = io.read(path, channels=["odd", "disp"])
    assert read == ["odd", "disp"] and rec.channels == ("odd", "disp")


def test_describe_reads_no_sample_data(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("sample data read")

    monkeypatch.setattr(vtdms.reader, "_read_columns", boom)
    info = io.describe(EXAMPLE, rig=RIG)
    assert [r.group for r in info.recordings] == ["Encoders", "Analog"]


# ----------------------------------------------------------------------------- example + rig
def test_data_rig_toml_is_the_thesis_rig():
    assert RIG.read_text(encoding="utf-8") == THESIS_RIG_TOML


def test_example_with_rig_gives_canonical_si_channels():
    enc = io.read(EXAMPLE, rig=RIG, channels=["motor_angle", "screw_angle", "command_velocity"])
    ref = TdmsFile.read(EXAMPLE)
    counts = ref["Encoders"]["Motor Encoder"][:].astype(float)
    np.testing.assert_array_equal(enc["motor_angle"], counts * (2 * math.pi / 2400))
    assert enc.units == ("rad", "rad", "rad/s") and enc.fs == 1000.0
    assert enc.meta["channel_sources"]["motor_angle"] == "Encoders/Motor Encoder"
    acc = io.read(EXAMPLE, rig=thesis_rig(), channels=["accel_bearing_y"])  # via NI_ChannelName
    volts = ref["Analog"]["Accel Bearing Y"][:]
    # one multiplication by 9.80665 / 0.00977 each side (in either order): 1 ulp
    np.testing.assert_allclose(acc["accel_bearing_y"], volts * 9.80665 / 0.00977,
                               rtol=2e-16 * 4, atol=0)
    assert acc.fs == 5000.0 and acc.meta["start_time"] == "2014-03-12T14:05:00.25Z"


def test_rig_channel_missing_from_file_lists_the_file_channels():
    with pytest.raises(ChannelError, match=r"no channel 'carriage_position'.*Encoders/Motor"):
        io.read(EXAMPLE, rig=RIG, channels=["carriage_position"])


def test_rig_channels_on_two_clocks(tmp_path):
    with pytest.raises(TimebaseError, match="on different clocks"):
        io.read(EXAMPLE, rig=RIG, channels=["motor_angle", "accel_bearing_y"])


def test_read_all_with_rig_and_iter_chunks_with_rig():
    recs = io.read_all(EXAMPLE, rig=RIG)
    assert set(recs["Encoders"].channels) == {"motor_angle", "screw_angle", "command_velocity"}
    pieces = list(io.iter_chunks(EXAMPLE, ["accel_bearing_y"], 7000, rig=RIG))
    np.testing.assert_array_equal(np.concatenate([p["accel_bearing_y"] for p in pieces]),
                                  recs["Analog"]["accel_bearing_y"])


def test_nptdms_logging_stays_quiet(tmp_path, caplog):
    """nptdms logs a warning for segments it has to guess at; we never hand it such bytes."""
    path, _ = S.truncated(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        io.read(path)
    assert not [r for r in caplog.records if r.name.startswith("nptdms")]


def test_writer_made_files_with_many_segments_and_int_types(tmp_path):
    path = tmp_path / "ints.tdms"
    k = np.arange(5000, dtype=np.uint32)
    with TdmsWriter(path) as w:
        for i in range(5):
            w.write_segment([ChannelObject("G", "k", k[i * 1000:(i + 1) * 1000],
                                           {"wf_increment": 0.5} if i == 0 else None)])
    np.testing.assert_array_equal(io.read(path)["k"], k.astype(float))


def test_describe_to_frame_lists_every_channel():
    df = io.describe(EXAMPLE, rig=RIG).to_frame()
    assert list(df["name"]) == ["motor_angle", "screw_angle", "command_velocity",
                                "accel_bearing_y"]
    assert list(df["fs_hz"]) == [1000.0, 1000.0, 1000.0, 5000.0]


@pytest.fixture(scope="module")
def fragmented_file(tmp_path_factory):
    return S.fragmented(tmp_path_factory.mktemp("frag"), 40)


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(start=st.integers(0, 700), length=st.integers(0, 700))
def test_any_sample_range_matches_the_whole_read(fragmented_file, start, length):
    """Ranges that start and end anywhere inside 17-sample segments read the right samples."""
    path, expected = fragmented_file
    whole = expected["G"].channels["y"][0]
    rec = vtdms.read_tdms(path, channels=["y"], start=start, stop=start + length)
    np.testing.assert_array_equal(rec["y"], whole[start:start + length])
    assert rec.t0 == min(start, len(whole)) / 100.0


# 1e-308 Hz made every duration infinite ("duration inf s"), 1e300 Hz every step 0:
# neither is a rate anything samples at (the limits are io's FS_MIN_HZ/FS_MAX_HZ).
@pytest.mark.parametrize("bad", [0, -4.0, float("nan"), float("inf"), "fast", True, 1e-308,
                                 5e-7, 2e12, 1e300])
def test_fs_that_is_not_a_rate_is_refused_at_the_boundary(tmp_path, bad):
    path, _ = S.no_time_base(tmp_path)
    match = r"fs=.* is not a sample rate.*samples per second, between 1e-06 and 1e\+12 Hz"
    with pytest.raises(ParameterError, match=match):
        io.read(path, group="Untimed", fs=bad)
    with pytest.raises(ParameterError, match=match):
        io.read_all(path, fs=bad)
    with pytest.raises(ParameterError, match=match):
        next(io.iter_chunks(path, group="Untimed", fs=bad))
    with pytest.raises(ParameterError, match=match):  # was a ZeroDivisionError for 0
        io.describe(path, fs=bad)


def test_unreadable_file_is_a_file_error_not_a_crash(tmp_path, monkeypatch):
    """Tests run as root (CI), where chmod 000 does not stop reading: make open() fail."""
    path, _ = S.fragmented(tmp_path, 2)

    def denied(*a, **k):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(io.formats, "open", denied, raising=False)
    with pytest.raises(FileFormatError, match=r"cannot open the file \(Permission denied\)"):
        io.read(path)
    with pytest.raises(FileFormatError, match="cannot open the file"):
        io.describe(path)


def test_empty_tdms_file_says_it_is_empty(tmp_path):
    path = tmp_path / "empty.tdms"
    path.write_bytes(b"")
    with pytest.raises(FileFormatError, match=r"no complete TDMS segment \(the file is empty\)"):
        io.read(path)


def test_missing_channel_in_a_file_of_several_clocks_is_a_channel_error(tmp_path):
    path, _ = S.two_groups_rates_units(tmp_path)
    with pytest.raises(ChannelError, match=r"no channel \['nope'\].*'Fast/disp'.*'Slow/speed'"):
        io.read(path, channels=["disp", "nope"])


def test_read_all_fs_is_only_for_clocks_without_any_time_base(tmp_path):
    """fs= fills in a group without time base; it must not be forced on a group whose clock
    comes from its timestamp channel."""
    path = tmp_path / "mixed_bases.tdms"
    n = 50
    times = np.datetime64("2022-02-02T02:02:02", "us") + np.arange(n) * np.timedelta64(1000, "us")
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject("Stamped", "time", times, {}),
                         ChannelObject("Stamped", "v", np.arange(n, dtype=float), {}),
                         ChannelObject("Untimed", "b", np.arange(7.0), {})])
    recs = io.read_all(path, fs=4.0)
    # exact: the rate of integer 2^-64 s ticks is rational arithmetic, rounded once
    assert recs["Stamped"].fs == 1000.0 and recs["Untimed"].fs == 4.0
    assert recs["Stamped"].meta["start_time"] == "2022-02-02T02:02:02Z"


# Every scenario function in tdms_scenarios, with how to read it: (make, fs for untimed
# groups, whether vibelab truncates). The jittered timestamp file is refused (checked above).
ALL_SCENARIOS = {
    **{name: (make, None) for name, make in S.SCENARIOS.items()},
    "no_time_base": (S.no_time_base, 4.0),
    "truncated": (S.truncated, None),
}


def _numeric(channel) -> bool:
    from nptdms import types

    dt = channel.data_type
    if len(channel) == 0 or dt in (types.String, types.TimeStamp):
        return False
    return dt is types.DaqMxRawData or (dt.nptype is not None and dt.nptype.kind in "biuf")


@pytest.mark.parametrize("name", sorted(ALL_SCENARIOS))
def test_every_scenario_against_plain_nptdms(tmp_path, name):
    """Second implementation: TdmsFile.read + channel[:] * unit factor, and nptdms's own
    time_track, on every scenario; no numeric channel may be dropped or read twice."""
    make, fs = ALL_SCENARIOS[name]
    path, _ = make(tmp_path)
    scan = vtdms.scan_segments(path)
    ref_path = path
    if scan.truncated:  # nptdms reads a partial last chunk; compare the complete part
        ref_path = tmp_path / "complete_part.tdms"
        ref_path.write_bytes(path.read_bytes()[:scan.complete_end])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", io.TruncatedFileWarning)
        recs = io.read_all(path, fs=fs)
    ref = TdmsFile.read(ref_path)
    seen = {}
    for key, rec in recs.items():
        group = rec.meta["group"]
        for ch_name in rec.channels:
            assert (group, ch_name) not in seen, f"{group}/{ch_name} in {key} and {seen}"
            seen[(group, ch_name)] = key
            ch = ref[group][ch_name]
            unit = ch.properties.get("unit_string")
            want = np.asarray(ch[:], dtype=np.float64) * io.core.normalize_unit(unit).factor
            # one float multiplication on each side: exact
            np.testing.assert_array_equal(rec[ch_name], want)
            inc = ch.properties.get("wf_increment")
            if inc is not None:
                # the rate vibelab keeps is 1/wf_increment up to its rounding to float64
                assert math.isclose(1.0 / rec.fs, inc, rel_tol=2**-52)
                assert rec.t0 == ch.properties.get("wf_start_offset", 0.0)
                track = ch.time_track() if "wf_start_offset" in ch.properties else None
                if track is not None:
                    # time_track is a linspace, rec.time t0 + k/fs: a few ulps of the span
                    np.testing.assert_allclose(rec.time, track, rtol=0,
                                               atol=8 * np.spacing(max(abs(track[-1]), 1.0)))
                if "wf_start_time" in ch.properties and track is not None:
                    first = ch.time_track(absolute_time=True, accuracy="ns")[0]
                    start = np.datetime64(rec.meta["start_time"].rstrip("Z"), "ns")
                    assert start + np.timedelta64(round(rec.t0 * 1e9), "ns") == first
            elif fs is not None and group in ("Untimed",):
                assert rec.fs == fs
    for group in ref.groups():
        for ch in group.channels():
            if _numeric(ch):
                assert (group.name, ch.name) in seen, f"{group.name}/{ch.name} dropped"
            else:
                skipped = [r.meta["skipped_channels"] for r in recs.values()
                           if r.meta["group"] == group.name]
                assert any(ch.name in s for s in skipped), f"{ch.name} neither read nor noted"


def _rpm_file(tmp_path, unit_string):
    path = tmp_path / f"rpm_{unit_string or 'none'}.tdms"
    props = {"wf_increment": 0.5, **({"unit_string": unit_string} if unit_string else {})}
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject("G", "vel", np.array([60.0, 120.0]), props)])
    rig = io.manifests.parse_rig('[rig]\nname = "t"\n[channels.command_velocity]\n'
                           'source = "G/vel"\nkind = "direct"\nunit = "rpm"\n')
    return path, rig


def test_direct_rig_channel_without_file_unit_is_converted_once(tmp_path):
    path, rig = _rpm_file(tmp_path, None)
    rec = io.read(path, rig=rig)
    # 60 rpm = 2 pi rad/s; one multiplication by 2 pi / 60 on each side: exact
    np.testing.assert_array_equal(rec["command_velocity"], np.array([60.0, 120.0]) * _RPM)


def test_direct_rig_channel_with_the_same_file_unit_is_converted_once(tmp_path):
    path, rig = _rpm_file(tmp_path, "rpm")
    rec = io.read(path, rig=rig)
    np.testing.assert_array_equal(rec["command_velocity"], np.array([60.0, 120.0]) * _RPM)


def test_more_tdms_error_paths(tmp_path, monkeypatch):
    import io as pyio

    # metadata that nptdms cannot parse inside a complete segment
    bad_meta = S.segment(S.TOC_META | S.TOC_RAW | S.TOC_NEW_OBJ,
                         [S.obj(S.ch("G", "x"), struct.pack("<I", 12345))], b"")
    path = tmp_path / "meta.tdms"
    path.write_bytes(bad_meta)
    with pytest.raises(FileFormatError, match=r"segment 1 at byte 0: the metadata ends "
                                              r"inside an object.*the first segment is "
                                              r"damaged"):
        io.read(path)
    # the bytes of a contiguous channel end early (the fast reader's own check)
    with pytest.raises(FileFormatError, match="the data ends 8 bytes early"):
        _nptdms_fast.readinto_exact(pyio.BytesIO(bytes(8)), memoryview(bytearray(16)), path)
    # nptdms gives fewer values than asked (DAQmx data goes through nptdms)
    daqmx, _ = S.daqmx_raw(tmp_path)
    import nptdms

    real = nptdms.TdmsChannel.read_data
    monkeypatch.setattr(nptdms.TdmsChannel, "read_data",
                        lambda self, *a, **k: real(self, *a, **k)[:-1])
    with pytest.raises(FileFormatError, match=r"channel 'ai0' gave 3 of 4 samples at 0"):
        io.read(daqmx, channels=["ai0"])  # one channel: nptdms's read_data
    # whole channels of a group go through nptdms's data_chunks in one pass
    real_chunks = nptdms.TdmsFile.data_chunks

    def first_chunk_only(self):
        yield next(iter(real_chunks(self)))

    monkeypatch.setattr(nptdms.TdmsFile, "data_chunks", first_chunk_only)
    monkeypatch.setattr(vtdms._fastread, "_group_plans",
                        lambda group, names: dict.fromkeys(names, vtdms._FALLBACK))
    frag, _ = S.fragmented(tmp_path, 3)
    with pytest.raises(FileFormatError, match=r"channel 'G/x' gave 17 of 51 samples"):
        io.read(frag)


def test_files_without_numbers_folders_and_empty_channel_lists(tmp_path):
    path = tmp_path / "words.tdms"
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject("G", "label", np.array(["a", "b"]), {})])
    with pytest.raises(FileFormatError, match="holds no numeric channel with samples"):
        io.read(path)
    with pytest.raises(FileFormatError, match="holds no numeric channel with samples"):
        io.read_all(path)
    with pytest.raises(FileFormatError, match="is a folder, not a data file"):
        io.read(tmp_path)
    with pytest.raises(ParameterError, match="channels= is empty"):
        io.read(EXAMPLE, channels=[])
    with pytest.raises(ParameterError, match=r"channels= names \['Motor Encoder'\] more than"):
        io.read(EXAMPLE, channels=["Motor Encoder", "Motor Encoder"])


def test_what_nptdms_raises_on_damaged_files_is_a_file_error(tmp_path):
    """nptdms raises KeyError, NotImplementedError, OSError ... on damaged files; the user
    gets one FileFormatError naming the file and what could not be read."""
    # a DAQmx channel whose linear scale lost its slope
    path, _ = S.daqmx_raw(tmp_path)
    data = path.read_bytes()
    name = b"NI_Scale[1]_Linear_Slope"
    path.write_bytes(data.replace(name, b"NI_Scale[1]_Linear_Slopf", 1))
    with pytest.raises(FileFormatError, match=r"cannot read channel 'Dev/ai0' \(KeyError"):
        io.read_all(path)
    # a property whose type byte nptdms does not know (Void)
    bad = S.segment(S.TOC_META | S.TOC_NEW_OBJ,
                    [S.obj("/", S.no_data()), S.obj(S.grp("G"), S.no_data())
                     + b""], b"")
    bad = bad[:-4] + struct.pack("<I", 1) + S._s("p", "<") + struct.pack("<I", 0)
    bad = bad[:12] + struct.pack("<QQ", len(bad) - 28, len(bad) - 28) + bad[28:]
    p2 = tmp_path / "void.tdms"
    p2.write_bytes(bad)
    with pytest.raises(FileFormatError, match=r"cannot read the TDMS metadata \(\w+Error"):
        io.describe(p2)


def test_a_timestamp_channel_that_cannot_be_a_clock_is_skipped_and_fs_works(tmp_path):
    """A DAQmx digital-line log whose Time channel is constant was refused ("never
    increases") even with fs=; it is skipped with a note, and fs= gives the clock."""
    path = tmp_path / "frozen.tdms"
    times = np.full(5, np.datetime64("2022-02-02T02:02:02", "us"))
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject("G", "time", times, {}),
                         ChannelObject("G", "v", np.arange(5.0), {})])
    info = io.describe(path)
    assert info.recordings[0].skipped["time"].startswith(
        "timestamp channel that cannot be a clock (the time column never increases")
    with pytest.raises(TimebaseError, match=r"frozen\.tdms: 'G': timestamp channel 'time' "
                                            r"cannot be a clock: .*never increases.*--fs HZ"):
        io.read(path)
    rec = io.read(path, fs=100.0)
    assert rec.fs == 100.0 and rec.channels == ("v",)
    np.testing.assert_array_equal(rec["v"], np.arange(5.0))
    assert io.describe(path, fs=100.0).recordings[0].fs_hz == 100.0


# ----------------------------------------------------------------------------- wide groups
def _wide_interleaved(path, n_channels, n_samples, segments=2):
    """``n_channels`` float64 channels in interleaved segments (as DAQmx logs them)."""
    data = np.arange(n_samples * n_channels, dtype="<f8").reshape(n_samples, n_channels)
    per = n_samples // segments
    segs = []
    for s in range(segments):
        block = data[s * per:(s + 1) * per]
        objs = [S.obj(S.ch("W", f"c{j}"), S.raw_index(S.T_DOUBLE, per),
                      {"wf_increment": 0.001} if s == 0 else None) for j in range(n_channels)]
        segs.append(S.segment(S.TOC_META | S.TOC_RAW | S.TOC_NEW_OBJ | S.TOC_INTERLEAVED,
                              objs, block.tobytes()))
    path.write_bytes(b"".join(segs))
    return data


def test_wide_interleaved_group_is_read_in_one_pass_without_nptdms_decoding(
        tmp_path, monkeypatch):
    """A wide interleaved group was decoded by nptdms once per channel (m passes over the
    file for m channels: 200 s for 1,011 channels); its rows are now read once for all."""
    import nptdms

    path = tmp_path / "wide.tdms"
    data = _wide_interleaved(path, 40, 60)

    def boom(*a, **k):
        raise AssertionError("nptdms decoded the interleaved data")

    monkeypatch.setattr(nptdms.TdmsChannel, "read_data", boom)
    monkeypatch.setattr(nptdms.TdmsFile, "data_chunks", boom)
    rec = io.read(path)
    np.testing.assert_array_equal(rec.data, data)  # exact: the same float64 bytes
    sub = io.read(path, channels=["c7", "c3"])
    np.testing.assert_array_equal(sub.data, data[:, [7, 3]])
    parts = list(io.iter_chunks(path, ["c5"], 7))
    np.testing.assert_array_equal(np.concatenate([p["c5"] for p in parts]), data[:, 5])


def test_channels_nptdms_must_decode_are_read_in_one_pass(tmp_path, monkeypatch):
    """Scaled/DAQmx channels of a group: ONE pass over nptdms's data chunks, not one per
    channel."""
    import nptdms

    path, expected = S.scaled_int(tmp_path)
    passes = []
    real = nptdms.TdmsFile.data_chunks

    def counting(self):
        passes.append(1)
        yield from real(self)

    monkeypatch.setattr(nptdms.TdmsFile, "data_chunks", counting)
    monkeypatch.setattr(nptdms.TdmsChannel, "read_data",
                        lambda *a, **k: (_ for _ in ()).throw(AssertionError("per channel")))
    recs = io.read_all(path)
    assert len(passes) == len(recs) == 1
    (key, exp), = expected.items()
    for name, (values, _unit) in exp.channels.items():
        np.testing.assert_allclose(recs[key][name], values, rtol=1e-15, atol=0)  # scale: 1 op


# ----------------------------------------------------------------------------- the package
#: Every name the single module ``vibelab/io/tdms.py`` defined (or bound from
#: ``io._nptdms_fast``) before it became a package, and the submodule that holds it now.
_FORMER_NAMES = {
    "scan": ("TruncatedFileWarning", "TdmsScan", "scan_segments", "_LEAD_IN",
             "_UNKNOWN_LENGTH", "_TYPE_SIZES", "_TYPE_STRING", "_U32", "_metadata_problem",
             "_LimitedFile", "_nptdms_errors", "_NptdmsLogFilter", "_LOG_FILTER",
             "_nptdms_logging", "_opened", "_opened_quietly", "_TOC_BIG_ENDIAN",
             "_TOC_META", "_oversized_segment"),
    "metadata": ("tdms_clocks", "_FS_PROPERTY", "_HISTORY_PROPERTY", "_JSON_KEYS_PROPERTY",
                 "_META_PREFIX", "_plain_props", "_strip_vibelab", "_skip_reason",
                 "_scale_flag", "_check_declared_length", "_prop", "_start_ns", "_rate",
                 "_timestamps_seconds", "_one_clock_per_task", "_after", "_same_task",
                 "_group_clocks", "_file_meta"),
    "_fastread": ("_read_through_nptdms", "_read_group_through_nptdms", "_read_columns",
                  "_VERIFIED_WARNINGS", "_verified_library_warnings", "_BLOCK", "_FALLBACK",
                  "_group_plans", "_plan_of", "_read_blocks", "_read_extents", "_read_rows"),
    "reader": ("read_tdms", "read_tdms_all", "iter_tdms", "_read_range", "_file_clocks",
               "_open_clock"),
    "writer": ("write_tdms", "_WAVEFORM_PROPS", "_property_value", "_is_scaling"),
}


@pytest.mark.parametrize("module", sorted(_FORMER_NAMES))
def test_every_former_name_is_still_importable_from_vibelab_io_tdms(module):
    import importlib

    sub = importlib.import_module(f"vibelab.io.tdms.{module}")
    for name in _FORMER_NAMES[module]:
        assert getattr(vtdms, name) is getattr(sub, name), name


def test_the_public_surface_of_vibelab_io_tdms_is_unchanged():
    assert sorted(vtdms.__all__) == sorted([
        "TruncatedFileWarning", "TdmsScan", "scan_segments", "tdms_clocks", "read_tdms",
        "read_tdms_all", "iter_tdms", "write_tdms"])
    from vibelab.io.tdms import read_tdms, write_tdms  # noqa: F401
