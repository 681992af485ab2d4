"""Bad and odd inputs the readers met on real files: each is a one-line VibelabError (or a
read with a warning that says what was left out), never a traceback, a hang or a silent
wrong answer. Every file is built here, synthetically."""

from __future__ import annotations

import os
import struct
import warnings

import numpy as np
import pytest
import tdms_scenarios as S

from vibelab import io
from vibelab.errors import ChannelError, ConfigError, FileFormatError, ParameterError, TimebaseError


def _csv(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


# ----------------------------------------------------------------------------- paths
def test_a_fifo_is_refused_before_open_blocks(tmp_path):
    """open() of a FIFO with no writer blocks forever; vibelab refuses it from stat()."""
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    for call in (io.read, io.read_all, io.describe, lambda p: next(io.iter_chunks(p))):
        with pytest.raises(FileFormatError, match=r"is a FIFO \(named pipe\), not a data file"):
            call(fifo)
    with pytest.raises(ConfigError, match="is a FIFO"):
        io.load_rig(fifo)
    with pytest.raises(ConfigError, match="is a FIFO"):
        io.load_runs(fifo)


def test_a_device_is_refused():
    with pytest.raises(FileFormatError, match="is a device, not a data file"):
        io.describe("/dev/zero")  # would stream zeros forever


def test_a_rig_that_is_not_utf8_is_a_config_error(tmp_path):
    rig = tmp_path / "rig.toml"
    rig.write_bytes('[rig]\nname = "Prüfstand"\n'.encode("latin-1"))
    with pytest.raises(ConfigError, match=r"not UTF-8 text \(byte 0xfc at offset 16, line 2\)"):
        io.load_rig(rig)
    runs = tmp_path / "runs.toml"
    runs.write_bytes("\xff\xfe[".encode("latin-1"))
    with pytest.raises(ConfigError, match="runs.toml is not UTF-8"):
        io.load_runs(runs)


# ----------------------------------------------------------------------------- time columns
def _ms_log(tmp_path, head, rate_hz=200.0, n=50, name="log.csv"):
    """A microcontroller log: millis() time stamps at ``rate_hz``, and a 10 Hz sine."""
    t_ms = np.arange(n) * (1000.0 / rate_hz)
    v = np.sin(2 * np.pi * 10.0 * t_ms / 1000.0)
    rows = "\n".join(f"{int(a)},{float(b)!r}" for a, b in zip(t_ms, v, strict=True))
    return _csv(tmp_path, name, f"{head},v\n{rows}\n"), v


@pytest.mark.parametrize("head", ["time_ms", "t [ms]", "Time (ms)", "timestamp_ms", "t_ms"])
def test_a_time_column_in_ms_is_read_from_its_header(tmp_path, head):
    """Was read as seconds: 0.2 Hz for a 200 Hz log (velocities 1000x small)."""
    p, v = _ms_log(tmp_path, head)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rec = io.read(p)
    assert rec.fs == 200.0  # exact: 5 ms steps printed as integers, 1 / 0.005 rounds to 200
    np.testing.assert_array_equal(rec["v"], v)
    assert io.describe(p).recordings[0].fs_hz == 200.0


def test_a_unitless_time_column_in_ms_warns_and_time_unit_reads_it(tmp_path):
    p, _ = _ms_log(tmp_path, "time")
    with pytest.warns(io.TimingWarning, match=r"'time' has no unit; read as seconds it gives "
                                              r"0.2 Hz.*time_unit='ms'.*for 200 Hz"):
        assert io.read(p).fs == 0.2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert io.read(p, time_unit="ms").fs == 200.0
        assert io.read_all(p, time_unit="ms")["log"].fs == 200.0
        assert io.describe(p, time_unit="ms").recordings[0].fs_hz == 200.0
        assert next(io.iter_chunks(p, time_unit="ms")).fs == 200.0
    us = _csv(tmp_path, "us.csv", "time,v\n0,1\n250,2\n500,3\n")
    assert io.read(us, time_unit="us").fs == 4000.0  # exact: 250 us steps


def test_time_unit_that_disagrees_with_the_header_wins_with_a_warning(tmp_path):
    p, _ = _ms_log(tmp_path, "time_ms")
    with pytest.warns(io.TimingWarning, match=r"says 'ms' but time_unit='us' was given"):
        assert io.read(p, time_unit="us").fs == 200000.0


def test_time_unit_is_checked_and_refused_for_tdms(tmp_path):
    p, _ = _ms_log(tmp_path, "time")
    with pytest.raises(ParameterError, match=r"time_unit='min' is not a time unit.*s, ms, us, ns"):
        io.read(p, time_unit="min")
    tdms, _ = S.fragmented(tmp_path, 2)
    with pytest.raises(ParameterError, match="a TDMS file gives its times in seconds"):
        io.read(tdms, time_unit="ms")
    assert io.read(tdms, time_unit="s").fs == 100.0  # seconds are what TDMS holds


def test_lvm_x_column_with_time_unit(tmp_path):
    p = tmp_path / "ms.lvm"
    p.write_text("LabVIEW Measurement\nSeparator\tTab\nX_Columns\tOne\n***End_of_Header***\n"
                 "\nChannels\t1\n***End_of_Header***\nX_Value\tv\n"
                 + "".join(f"{k * 5}\t{k}\n" for k in range(8)))
    assert io.read(p, time_unit="ms").fs == 200.0


def test_fs_overrides_a_wrong_time_column_and_says_so(tmp_path):
    """`info --fs 200` was ignored and `velocity --fs 200` refused on a ms log read as s."""
    p, _ = _ms_log(tmp_path, "time")
    with pytest.warns(io.TimingWarning) as got:
        rec = io.read(p, fs=200.0)
    # one note: the override (not also "has no unit": the rate is given)
    assert [str(w.message).split(": ", 1)[1] for w in got] == [
        "'log': using fs=200 Hz as given; the file's time base (time column 'time') says "
        "0.2 Hz"]
    assert rec.fs == 200.0 and rec.meta["fs_source"] == "given (fs=)"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert io.read_all(p, fs=200.0)["log"].fs == 200.0
        assert io.describe(p, fs=200.0).recordings[0].fs_hz == 200.0


def test_fs_in_read_all_keeps_the_rates_of_several_timed_clocks(tmp_path):
    path, _ = S.two_groups_rates_units(tmp_path)
    recs = io.read_all(path, fs=5.0)
    assert sorted(r.fs for r in recs.values()) == [250.0, 1000.0]


# ----------------------------------------------------------------------------- bad time cells
def test_a_time_cell_of_1e400_is_a_timebase_error(tmp_path):
    """OverflowError in the printed-resolution estimate before."""
    p = _csv(tmp_path, "big.csv", "time_s,v\n0,1\n1e400,2\n2,3\n")
    with pytest.raises(TimebaseError, match=r"'big': time column 'time_s' cannot be a clock: "
                                            r"the time column holds 1 non-finite value"):
        io.read(p)
    assert io.read(p, fs=1.0).fs == 1.0  # the data is fine; fs= gives the clock
    lvm = tmp_path / "big.lvm"
    lvm.write_text("LabVIEW Measurement\nSeparator\tTab\n***End_of_Header***\n\n"
                   "Channels\t1\n***End_of_Header***\nX_Value\tv\n0\t1\n1e400\t2\n2\t3\n")
    with pytest.raises(TimebaseError, match="X_Value column cannot be a clock"):
        io.read(lvm)


@pytest.mark.parametrize("times", [
    "0,1e-300,2e-300,1e308",     # inf steps of the median step: int(inf) before
    "0,1,2,3,1e308,1.5e308",     # ~1e308 missing samples
    "-1e308,0,1e308",            # a step that overflows float64
])
def test_a_gap_of_1e308_is_a_timebase_error(tmp_path, times):
    rows = "\n".join(f"{t},{k}" for k, t in enumerate(times.split(",")))
    p = _csv(tmp_path, "gap.csv", f"time_s,v\n{rows}\n")
    with pytest.raises(TimebaseError, match=r"cannot be a clock: the time column('s values are "
                                            r"too large| jumps by)"):
        io.read(p)
    assert io.read(p, fs=2.0).fs == 2.0


def test_a_time_column_giving_a_rate_no_clock_has_is_refused(tmp_path):
    p = _csv(tmp_path, "tiny.csv", "time_s,v\n0,1\n1e-300,2\n2e-300,3\n")
    with pytest.raises(TimebaseError, match=r"gives 1e\+300 Hz, not a physical sample rate"):
        io.read(p)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", io.TimingWarning)
        assert io.read(p, fs=3.0).fs == 3.0


# ----------------------------------------------------------------------------- names and rigs
RIG_TEXT = """
[rig]
name = "typo bench"

[channels.motor_angle]
source = "{source}"
kind = "encoder"
counts_per_rev = 2400
"""


def _padded_file(tmp_path):
    from nptdms import ChannelObject, TdmsWriter

    path = tmp_path / "padded.tdms"
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject(" traj_000 ", " Motor Encoder ", np.arange(4.0),
                                       {"wf_increment": 0.5, "unit_string": "counts"})])
    return path


def test_a_rig_that_matches_nothing_warns_once_with_the_files_names(tmp_path):
    path, _ = S.two_groups_rates_units(tmp_path)
    rig = tmp_path / "rig.toml"
    rig.write_text(RIG_TEXT.format(source="Fast/dsip"))  # a typo
    with pytest.warns(io.RigMatchWarning) as got:
        recs = io.read_all(path, rig=rig)
    assert len(got) == 1
    assert "none of the rig's channels (sources ['Fast/dsip']) is in this file" in str(
        got[0].message)
    assert "'Fast/disp'" in str(got[0].message) and "'Slow/speed'" in str(got[0].message)
    assert set(recs["Fast"].channels) == {"disp", "accel", "counts", "odd"}
    with pytest.warns(io.RigMatchWarning, match="none of the rig's channels"):
        io.read(path, rig=rig, group="Fast")
    info = io.describe(path, rig=rig)
    assert info.rig_missing == {"motor_angle": "Fast/dsip"}
    assert any("none of the rig's channels" in n for n in info.notes)
    with pytest.raises(ChannelError, match=r"near the name\(s\) asked for: "
                                           r"\['Fast/disp',"):
        io.read(path, rig=rig, channels=["motor_angle"])


def test_a_rig_that_matches_some_lists_the_rest_without_warning(tmp_path):
    path, _ = S.two_groups_rates_units(tmp_path)
    rig = tmp_path / "rig.toml"
    rig.write_text(RIG_TEXT.format(source="Fast/counts") + """
[channels.screw_angle]
source = "Fast/screw"
kind = "encoder"
counts_per_rev = 2400
""")
    with warnings.catch_warnings():
        warnings.simplefilter("error", io.RigMatchWarning)
        io.read_all(path, rig=rig)
    assert io.describe(path, rig=rig).rig_missing == {"screw_angle": "Fast/screw"}


def test_padded_group_and_channel_names_match_after_trimming(tmp_path):
    """`--group traj_000` failed for a group named " traj_000 "."""
    path = _padded_file(tmp_path)
    rec = io.read(path, group="traj_000", channels=["Motor Encoder"])
    assert rec.channels == (" Motor Encoder ",) and rec.fs == 2.0
    rig = tmp_path / "rig.toml"
    rig.write_text(RIG_TEXT.format(source="traj_000/Motor Encoder"))
    rec = io.read(path, rig=rig, channels=["motor_angle"])
    np.testing.assert_allclose(rec["motor_angle"], np.arange(4.0) * 2 * np.pi / 2400,
                               rtol=1e-15)  # one multiplication by 2 pi / 2400


def test_unknown_names_list_the_near_ones(tmp_path):
    path = _padded_file(tmp_path)
    with pytest.raises(ChannelError, match=r"no group 'traj_00' .*near the name\(s\) "
                                                   r"asked for: \[' traj_000 '\]"):
        io.read(path, group="traj_00")
    with pytest.raises(ChannelError, match=r"no channel \['Motor Encodr'\].*near.*"
                                                   r"' Motor Encoder '"):
        io.read(path, channels=["Motor Encodr"])


def test_trimming_is_not_used_when_it_is_ambiguous(tmp_path):
    from nptdms import ChannelObject, TdmsWriter

    path = tmp_path / "twice.tdms"
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject("G", " a", np.arange(3.0), {"wf_increment": 1.0}),
                         ChannelObject("G", "a ", np.arange(3.0), {"wf_increment": 1.0})])
    with pytest.raises(ChannelError, match=r"no channel \['a'\]"):
        io.read(path, channels=["a"])


# ----------------------------------------------------------------------------- TDMS oddities
def test_an_inf_daqmx_scale_flags_the_channel_in_meta_and_info(tmp_path, capsys):
    """A scale property of inf made a real channel all NaN without a word."""
    path, _ = S.daqmx_raw(tmp_path)
    data = path.read_bytes()
    slope = struct.pack("<d", 10.0 / 32767)
    first = data.index(slope)  # ai0's slope (ai1 keeps its own)
    path.write_bytes(data[:first] + struct.pack("<d", float("inf")) + data[first + 8:])
    with pytest.warns(io.FileFormatWarning, match=r"channel 'Dev/ai0': scale property "
                                                  r"NI_Scale\[1\]_Linear_Slope is inf"):
        rec = io.read(path)
    assert rec.meta["channel_flags"] == {
        "ai0": "scale property NI_Scale[1]_Linear_Slope is inf: its values are not finite "
               "numbers"}
    assert np.isfinite(rec["ai1"]).all()
    chans = io.describe(path).recordings[0].channels
    assert chans[0]["flag"].startswith("scale property") and chans[1]["flag"] is None
    from vibelab.cli import main

    assert main(["info", str(path)]) == 0
    assert "FLAG: scale property NI_Scale[1]_Linear_Slope is inf" in capsys.readouterr().out


def test_an_invalid_tdms_version_says_why_nothing_was_read(tmp_path):
    """It printed '0 clock(s)' and exited 0."""
    meta = struct.pack("<I", 0)  # metadata of no object
    lead = b"TDSm" + struct.pack("<iiQQ", S.TOC_META, 99, len(meta), len(meta))
    path = tmp_path / "version.tdms"
    path.write_bytes(lead + meta)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", io.FileFormatWarning)  # nptdms: "Unrecognised ..."
        with pytest.raises(FileFormatError, match=r"nothing was read: its 1 segment\(s\) hold "
                                                  r"no group or channel; it declares TDMS "
                                                  r"version 99, not 4712 or 4713"):
            io.describe(path)
        with pytest.raises(FileFormatError, match="no numeric channel"):
            io.read_all(path)
        # a version nptdms cannot even parse the metadata of: the error names the version
        path.write_bytes(b"TDSm" + struct.pack("<iiQQ", 0, 99, 0, 0))
        with pytest.raises(FileFormatError, match=r"cannot read the TDMS metadata \(TDMS "
                                                  r"version 99, not 4712 or 4713; ValueError"):
            io.describe(path)


def test_nptdms_log_lines_become_warnings_not_stderr(tmp_path, capfd):
    path, _ = S.fragmented(tmp_path, 2)
    data = bytearray(path.read_bytes())
    data[8:12] = struct.pack("<i", 1234)  # nptdms logs "Unrecognised version number"
    path.write_bytes(bytes(data))
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        io.read_all(path)
    texts = [str(w.message) for w in got if issubclass(w.category, io.FileFormatWarning)]
    assert any(t.endswith("fragmented.tdms: nptdms: Unrecognised version number: 1234")
               for t in texts), texts
    assert any("nptdms: Segment version mismatch, 4712 != 1234" in t for t in texts)
    assert "nptdms" not in capfd.readouterr().err
    import logging

    # outside vibelab's reading nptdms logs as it always does
    assert logging.getLogger("nptdms.reader").filter(
        logging.LogRecord("nptdms.reader", logging.WARNING, "", 0, "x", (), None))


# ----------------------------------------------------------------------------- damaged TDMS
def test_a_zero_filled_region_after_complete_segments_reads_them_with_a_warning(tmp_path):
    """It refused entirely ("the file is damaged") although 9 complete segments preceded."""
    path, expected = S.fragmented(tmp_path, 12)
    data = bytearray(path.read_bytes())
    starts = [i for i in range(len(data)) if data[i:i + 4] == b"TDSm"]
    cut = starts[9]
    data[cut:cut + 300] = bytes(300)  # zeros over the 10th segment and beyond
    path.write_bytes(bytes(data))
    with pytest.warns(io.TruncatedFileWarning,
                      match=rf"segment 10 at byte {cut} does not start with 'TDSm' \(the file "
                            rf"is damaged from there\); read the first 9 complete segment\(s\) "
                            rf"and left out the last {len(data) - cut} byte\(s\)"):
        rec = io.read(path)
    np.testing.assert_array_equal(rec["y"], expected["G"].channels["y"][0][:9 * 17])


def _raw_index_offset(data: bytes, name: bytes) -> int:
    """Byte of the number of values (<Q) in the raw data index after an object path."""
    at = data.index(name) + len(name)
    return at + 4 + 4 + 4  # index length, data type, dimension


def test_a_damaged_value_count_is_refused_before_anything_allocates(tmp_path):
    """A length field of 2^40 values made nptdms allocate GiBs (MemoryError after minutes).
    Run under an address-space limit: any GiB allocation would fail the test."""
    import resource
    import subprocess
    import sys
    import textwrap

    path, _ = S.fragmented(tmp_path, 4)
    data = bytearray(path.read_bytes())
    second = data.index(b"TDSm", 4)
    at = _raw_index_offset(bytes(data[second:]), b"/'G'/'x'") + second
    if struct.unpack("<Q", data[at:at + 8])[0] != 17:  # only new segments repeat the index
        pytest.skip("the writer did not repeat the raw data index")
    data[at:at + 8] = struct.pack("<Q", 1 << 40)
    path.write_bytes(bytes(data))
    code = textwrap.dedent(f"""
        import resource, warnings
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
        from vibelab import io
        with warnings.catch_warnings(record=True) as got:
            warnings.simplefilter("always")
            rec = io.read({str(path)!r})
        print(rec.n_samples, [str(w.message) for w in got])
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
                         timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.startswith("17 ")
    assert "segment 2 at byte" in out.stdout and "bytes of data per chunk but holds" in out.stdout
    del resource


# ----------------------------------------------------------------------------- LVM comments
_LVM_HEAD = ("LabVIEW Measurement\t\nWriter_Version\t2\nSeparator\tTab\nDecimal_Separator\t.\n"
             "X_Columns\tOne\n***End_of_Header***\t\n\n")


def _lvm_segment(samples="4", date="2020/01/01"):
    cells = lambda v: "\t".join([v] * 5)  # noqa: E731
    return (f"Channels\t5\nSamples\t{cells(samples)}\nDate\t{cells(date)}\n"
            f"Y_Unit_Label\t{cells('V')}\nX0\t{cells('0')}\nDelta_X\t{cells('0.001')}\n"
            "***End_of_Header***\n" "X_Value\tA\tB\tC\tD\tE\tComment\n")


def test_lvm_channels_holding_data_are_not_called_empty(tmp_path):
    """A header that says Samples 0 (or the 1903 never-written date) over columns full of
    data called all 5 channels "empty channel (no samples)"."""
    rows = "".join(f"{k / 1000!r}\t{k}\t{2 * k}\t{-k}\t{k % 2}\t{k * k}"
                   + ("\tnote\n" if k % 3 == 0 else "\n") for k in range(6))
    p = tmp_path / "uneven.lvm"
    p.write_text(_LVM_HEAD + _lvm_segment(samples="0") + rows)
    rec = io.read(p)
    assert rec.channels == ("A", "B", "C", "D", "E") and rec.fs == 1000.0
    np.testing.assert_array_equal(rec["E"], np.arange(6.0) ** 2)
    assert rec.meta["comments"] == {0: "note", 3: "note"}
    # a never-written channel (one fill value) is still empty
    fill = "".join(f"{k / 1000!r}\t0\t0\t0\t0\t0\n" for k in range(6))
    p.write_text(_LVM_HEAD + _lvm_segment(date="1903/12/31") + fill)
    with pytest.raises(FileFormatError, match="no numeric channel"):
        io.read_all(p)
    assert set(io.describe(p).recordings[0].skipped) == {"A", "B", "C", "D", "E"}


def test_a_comment_line_among_lvm_rows_does_not_end_the_data(tmp_path):
    """Every row after a typed comment line was taken for a segment header (data lost)."""
    rows = [f"{k / 1000!r}\t{k}\t{k}\t{k}\t{k}\t{k}" for k in range(6)]
    rows.insert(2, "operator bumped the table")
    p = tmp_path / "comment.lvm"
    p.write_text(_LVM_HEAD + _lvm_segment() + "\n".join(rows) + "\n")
    rec = io.read(p)
    np.testing.assert_array_equal(rec["A"], np.arange(6.0))
    assert rec.meta["comments"] == {2: "operator bumped the table"}


def test_a_file_cut_at_a_segment_boundary_warns_from_wf_samples(tmp_path):
    """It read as complete with no word."""
    from vibelab.io.tdms import write_tdms
    from vibelab.recording import Recording

    rec = Recording(np.arange(40.0)[:, None], fs=10.0, channels=["x"], units=["m"])
    path = write_tdms(rec, tmp_path / "cut.tdms", segment_samples=10)
    data = path.read_bytes()
    starts = [i for i in range(len(data)) if data[i:i + 4] == b"TDSm"]
    path.write_bytes(data[:starts[3]])  # three whole segments of four
    with pytest.warns(io.TruncatedFileWarning, match=r"group 'data': the writer stored "
                                                     r"wf_samples = 40 but the file holds 30"):
        got = io.read(path)
    np.testing.assert_array_equal(got["x"], np.arange(30.0))
    assert any("wf_samples = 40" in n for n in io.describe(path).notes)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the whole file: no warning
        io.read(write_tdms(rec, tmp_path / "whole.tdms", segment_samples=10))


def test_a_zero_tdms_timestamp_is_no_start_time(tmp_path):
    """1904-01-01 (the TDMS epoch, a zero timestamp) was shown as a real start date."""
    from nptdms import ChannelObject, TdmsWriter
    from nptdms.timestamp import TdmsTimestamp

    path = tmp_path / "epoch.tdms"
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject("G", "x", np.arange(3.0), {
            "wf_increment": 0.1, "wf_start_time": TdmsTimestamp(0, 0)})])
    assert io.read(path).meta["start_time"] is None
    assert io.describe(path).recordings[0].start_time is None


def test_a_damaged_daqmx_width_count_is_refused_before_nptdms_allocates(tmp_path):
    """Found by the fuzz test: a raw-data-width count of 2^32 - 1 made nptdms allocate a
    16 GiB array while reading the metadata (MemoryError under a memory limit)."""
    path, _ = S.daqmx_raw(tmp_path)
    data = bytearray(path.read_bytes())
    # DAQmx index: 0x1269, type, dimension, values <Q, scaler count, one 20-byte scaler,
    # then the raw data width count (0x1269 is also the version, 4713, in the lead-in)
    width_count = data.index(struct.pack("<I", 0x1269), 28) + 4 + 4 + 4 + 8 + 4 + 20
    assert struct.unpack_from("<II", data, width_count) == (1, 4)
    data[width_count:width_count + 4] = struct.pack("<I", 2**32 - 1)
    path.write_bytes(bytes(data))
    with pytest.raises(FileFormatError, match=r"segment 1 at byte 0: a DAQmx raw data width "
                                              r"list declares 4294967295 x 4 bytes but \d+ "
                                              r"are left in the metadata"):
        io.describe(path)


def test_a_damaged_scale_count_skips_the_channel(tmp_path):
    """Found by the fuzz test: NI_Number_Of_Scales of 2^31 made nptdms build a list of
    that many scales (MemoryError)."""
    from nptdms import ChannelObject, TdmsWriter

    path = tmp_path / "scales.tdms"
    with TdmsWriter(path) as w:
        w.write_segment([
            ChannelObject("G", "bad", np.arange(3, dtype=np.int16), {
                "wf_increment": 1.0, "NI_Number_Of_Scales": 2**31 - 1}),
            ChannelObject("G", "good", np.arange(3.0), {"wf_increment": 1.0})])
    rec = io.read(path)
    assert rec.channels == ("good",)
    assert rec.meta["skipped_channels"]["bad"].startswith(
        "NI_Number_Of_Scales is 2147483647, more scales than the")


def test_a_file_already_in_canonical_names_does_not_warn_with_a_rig(tmp_path):
    from vibelab.recording import Recording

    rec = Recording(np.zeros((4, 1)), fs=10.0, channels=["motor_angle"], units=["rad"])
    path = io.write(rec, tmp_path / "canon.tdms")
    with warnings.catch_warnings():
        warnings.simplefilter("error", io.RigMatchWarning)
        io.read(path, rig=io.thesis_rig())
    assert "motor_angle" not in io.describe(path, rig=io.thesis_rig()).rig_missing


def test_metadata_longer_than_its_segment_is_damage(tmp_path):
    path, _ = S.fragmented(tmp_path, 2)
    data = bytearray(path.read_bytes())
    next_offset = struct.unpack_from("<Q", data, 12)[0]
    struct.pack_into("<Q", data, 20, next_offset + 1)  # raw data offset past the segment
    path.write_bytes(bytes(data))
    with pytest.raises(FileFormatError, match=r"segment 1 at byte 0 declares \d+ bytes of "
                                              r"metadata in a segment of \d+.*first segment "
                                              r"is damaged"):
        io.read(path)


def test_a_first_segment_holding_less_than_one_chunk_is_refused(tmp_path):
    path, _ = S.fragmented(tmp_path, 2)
    data = bytearray(path.read_bytes())
    at = _raw_index_offset(bytes(data), b"/'G'/'x'")
    data[at:at + 8] = struct.pack("<Q", 1 << 40)
    path.write_bytes(bytes(data))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", io.FileFormatWarning)  # nptdms: "Data size 272 ..."
        with pytest.raises(FileFormatError, match=r"segment 1 declares \d+ bytes of data per "
                                                  r"chunk but holds \d+"):
            io.read(path)


def test_a_rig_that_cannot_be_read_is_a_config_error(tmp_path, monkeypatch):
    """Tests run as root, where chmod does not stop reading: make the read fail."""
    from pathlib import Path

    rig = tmp_path / "rig.toml"
    rig.write_text('[rig]\nname = "r"\n')

    real_open = os.open

    def denied(path, *args, **kwargs):  # the reader opens with os.open (O_NONBLOCK)
        if Path(path) == rig:
            raise PermissionError(13, "Permission denied")
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(os, "open", denied)
    with pytest.raises(ConfigError, match=r"cannot read the rig.toml \(Permission denied\)"):
        io.load_rig(rig)
