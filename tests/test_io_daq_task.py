"""One clock for one DAQ task: an NI multi-channel task on a multiplexed ADC (the USB-6341)
stamps each channel's wf_start_time with its own first conversion, a few microseconds
after the previous channel's; those channels share the task's sample clock."""

from __future__ import annotations

import json

import numpy as np
import pytest
from nptdms import ChannelObject, GroupObject, TdmsWriter

from vibelab import io
from vibelab.cli import main
from vibelab.errors import TimebaseError

FS = 10_000.0
START = np.datetime64("2014-03-12T10:15:00.000000000", "ns")


def daq_task(path, skews_us, *, fs=FS, n=4000, lengths=None, rates=None):
    """Channels ai0.. of group Dev1, channel k starting ``skews_us[k]`` after the task;
    each a sine whose phase says when it was sampled (ai_k = sin(2 pi 50 (t + skew_k)))."""
    chans = []
    for k, skew in enumerate(skews_us):
        rate = fs if rates is None else rates[k]
        m = n if lengths is None else lengths[k]
        t = np.arange(m) / rate + skew * 1e-6
        chans.append(ChannelObject("Dev1", f"ai{k}", np.sin(2 * np.pi * 50.0 * t), properties={
            "wf_increment": 1.0 / rate, "wf_start_offset": 0.0, "unit_string": "Volts",
            "wf_start_time": START + np.timedelta64(int(round(skew * 1000)), "ns"),
            "NI_ChannelName": f"ai{k}"}))
    with TdmsWriter(path) as w:
        w.write_segment([GroupObject("Dev1")] + chans)
    return path


def test_channels_of_one_task_are_one_clock_with_their_skew(tmp_path):
    # a 4-channel task converted 4 us apart (250 kS/s convert clock), at 10 kS/s
    path = daq_task(tmp_path / "task.tdms", [0.0, 4.0, 8.0, 12.0])
    rec = io.read(path, channels=["ai0", "ai2"])
    assert rec.channels == ("ai0", "ai2") and rec.fs == FS
    assert rec.meta["start_time"] == "2014-03-12T10:15:00Z"
    skew = rec.meta["channel_skew_s"]
    # skews come from integer-ns start times: exact to 1 ns
    assert skew["ai0"] == 0.0 and skew["ai2"] == pytest.approx(8e-6, abs=1e-9)
    # the data are as written (nothing shifted): ai2 at t + 8 us
    t = rec.time
    np.testing.assert_allclose(rec["ai2"], np.sin(2 * np.pi * 50 * (t + 8e-6)), atol=1e-12)
    assert set(io.read_all(path)) == {"Dev1"}


def test_info_shows_one_clock_and_the_skew(tmp_path, capsys):
    path = daq_task(tmp_path / "task.tdms", [0.0, 4.0])
    assert main(["info", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["recordings"]) == 1
    skews = [c["skew_s"] for c in doc["recordings"][0]["channels"]]
    assert skews[0] == 0.0 and skews[1] == pytest.approx(4e-6, abs=1e-9)
    assert main(["info", str(path)]) == 0
    text = capsys.readouterr().out
    assert "1 clock(s))" in text and "skew +4 us" in text


def test_levels_of_two_channels_of_one_task(tmp_path, capsys):
    path = daq_task(tmp_path / "task.tdms", [0.0, 3.5])
    assert main(["levels", str(path), "--channel", "ai0", "--channel", "ai1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["channels"]) == 2


def test_starts_a_sample_period_apart_stay_two_clocks(tmp_path):
    # 100 us = one period at 10 kS/s: not one task's conversion skew
    path = daq_task(tmp_path / "two.tdms", [0.0, 100.0])
    assert len(io.read_all(path)) == 2
    with pytest.raises(TimebaseError, match=r"holds 2 clocks"):
        io.read(path, group="Dev1")
    # other rates or lengths stay apart, however close the starts
    path = daq_task(tmp_path / "rates.tdms", [0.0, 4.0], rates=[FS, FS / 2])
    assert len(io.read_all(path)) == 2
    path = daq_task(tmp_path / "lengths.tdms", [0.0, 4.0], lengths=[4000, 3999])
    assert len(io.read_all(path)) == 2


def test_a_task_clock_spans_less_than_a_period(tmp_path):
    # 0, 60, 120 us at 10 kS/s: each neighbour within a period, the three not: the first
    # two are one clock, the third its own
    path = daq_task(tmp_path / "chain.tdms", [0.0, 60.0, 120.0])
    recs = io.read_all(path)
    assert sorted(len(r.channels) for r in recs.values()) == [1, 2]


def test_the_skew_is_not_written_back_as_meta(tmp_path):
    path = daq_task(tmp_path / "task.tdms", [0.0, 4.0])
    rec = io.read(path)
    back = io.read(io.write(rec, tmp_path / "copy.tdms"))
    # written on one clock: the copy's channels start together
    assert "channel_skew_s" not in back.meta
