"""`Run` (``vibelab/io/run.py``): what :func:`vibelab.io.read_all` returns, and
:func:`vibelab.recording.on_clock`, which puts a run's clocks on one clock.

Independent answers: the rig file read on its own (the specs), the Recordings of each
clock read one by one with ``io.read(group=...)``, closed forms (a ramp, sines) for the
resampling, and the alias a tone above the new Nyquist frequency would make.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pytest

from vibelab import io
from vibelab.errors import ChannelError, ParameterError, TimebaseError
from vibelab.io import Run
from vibelab.recording import Recording, on_clock

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "data" / "example" / "run.tdms"
RIG = ROOT / "data" / "rig.toml"


@pytest.fixture(scope="module")
def run() -> Run:
    return io.read_all(EXAMPLE, rig=RIG)


def test_read_all_is_a_read_only_dict_of_its_clocks(run):
    assert isinstance(run, Run) and isinstance(run, dict) and isinstance(run, Mapping)
    assert run.clocks == ("Encoders", "Analog") == tuple(run)
    for key in run:  # the same Recordings io.read gives clock by clock
        one = io.read(EXAMPLE, rig=RIG, group=key)
        np.testing.assert_array_equal(run[key].data, one.data)
        assert run[key].channels == one.channels
    assert dict(run) == {k: run[k] for k in run} and len(run) == 2
    with pytest.raises(TypeError, match="a Run is read-only"):
        run["x"] = run["Analog"]
    with pytest.raises(TypeError, match="a Run is read-only"):
        run.pop("Analog")
    with pytest.raises(ChannelError, match="the run has no clock 'Encoder'"):
        run["Encoder"]
    assert run.path == str(EXAMPLE) and run.format == "tdms"
    assert "Encoders" in repr(run) and len(repr(run)) < 200  # a line, not arrays


def test_specs_are_the_rigs_and_direct_without_one(run):
    rig = io.load_rig(RIG)
    for name in run.channels:
        assert run.spec(name) == rig.channels[name]
    assert run.spec("motor_angle").counts_per_rev == rig.channels["motor_angle"].counts_per_rev
    bare = io.read_all(EXAMPLE)
    for name in bare.channels:
        spec = bare.spec(name)
        assert spec.kind == "direct" and spec.unit == bare.channel(name).units[0]
        assert spec.source == bare[bare.clock_of(name)].meta["channel_sources"][name]
    with pytest.raises(ChannelError, match=r"the run has no channel \['motor_angel'\]"):
        run.spec("motor_angel")


def test_file_properties_are_the_files(run):
    assert dict(run.file_properties) == dict(run["Encoders"].meta["file_properties"])
    assert run.file_properties  # the example file has some
    with pytest.raises(TypeError):
        run.file_properties["x"] = 1


def test_channel_and_recording_pick_the_clock(run):
    ch = run.channel("accel_bearing_y")
    assert ch.channels == ("accel_bearing_y",) and ch.fs == run["Analog"].fs
    np.testing.assert_array_equal(ch.data[:, 0], run["Analog"]["accel_bearing_y"])
    two = run.recording(["screw_angle", "motor_angle"])
    assert two.channels == ("screw_angle", "motor_angle") and two.fs == run["Encoders"].fs
    assert run.recording(list(run["Analog"].channels)) is run["Analog"]
    with pytest.raises(TimebaseError, match="are on different clocks"):
        run.recording(["motor_angle", "accel_bearing_y"])
    with pytest.raises(TimebaseError, match="the run has 2 clocks"):
        run.recording()
    with pytest.raises(ChannelError, match="no channel"):
        run.recording(["nope"])
    with pytest.raises(ParameterError, match="channels= is empty"):
        run.recording([])


def test_select_keeps_clocks_and_channels(run):
    sub = run.select(["accel_bearing_y", "motor_angle"])
    assert isinstance(sub, Run) and sub.clocks == ("Encoders", "Analog")
    assert sub["Encoders"].channels == ("motor_angle",)
    assert sub.spec("motor_angle") == run.spec("motor_angle")
    only = run.select(clocks="Analog")
    assert only.clocks == ("Analog",) and only.recording() is run["Analog"]
    with pytest.raises(ChannelError, match="no channel"):
        run.select(["nope"])
    with pytest.raises(ChannelError, match="no clock"):
        run.select(clocks=["Nope"])
    with pytest.raises(ParameterError, match="clocks= is empty"):
        run.select(clocks=[])


def test_a_name_on_two_clocks_asks_for_the_clock():
    a = Recording(np.zeros((10, 1)), fs=10.0, channels=["x"], units=["V"], meta={"group": "a"})
    b = Recording(np.ones((5, 1)), fs=5.0, channels=["x"], units=["V"], meta={"group": "b"})
    r = Run({"a": a, "b": b})
    with pytest.raises(TimebaseError, match=r"channel 'x' is on 2 clocks"):
        r.channel("x")
    with pytest.raises(TimebaseError, match="on 2 clocks"):
        r.recording(["x"])
    with pytest.raises(ParameterError, match=r"channels \['x'\] are on more than one clock"):
        r.resample_to(5.0)
    with pytest.raises(ParameterError, match="a Run holds Recordings"):
        Run({"a": np.zeros(3)})


# ============================================================================ on one clock
def _two_clocks(offset_s=0.0005):
    """A at 10 kHz: a 50 Hz sine and a 4.5 kHz tone; B at 1 kHz, starting ``offset_s``
    later: an encoder ramp 3 rad/s and a 20 Hz sine. [SI]"""
    fa, fb = 10_000.0, 1_000.0
    ta = np.arange(20_000) / fa
    tb = offset_s + np.arange(2_000) / fb
    a = Recording(np.column_stack([np.sin(2 * np.pi * 50 * ta),
                                   np.sin(2 * np.pi * 4500 * ta)]), fs=fa,
                  channels=["accel", "hiss"], units=["m/s^2", "m/s^2"], meta={"group": "A"})
    b = Recording(np.column_stack([3.0 * tb, np.sin(2 * np.pi * 20 * tb)]), fs=fb,
                  channels=["angle", "slow"], units=["rad", "m/s^2"], t0=offset_s,
                  meta={"group": "B"})
    return Run({"A": a, "B": b})


def test_resample_to_matches_the_closed_forms():
    r = _two_clocks()
    out = r.resample_to(2000.0)
    t = out.time
    assert out.fs == 2000.0 and out.t0 == pytest.approx(0.0005)
    assert t[-1] <= 1.9995 + 1e-12  # within both spans
    inner = slice(50, -50)  # the decimating FIR's edge transient (10 * down = 50 samples)
    # linear interpolation of a ramp is exact (rounding only)
    np.testing.assert_allclose(out["angle"], 3.0 * t, rtol=0, atol=1e-12)
    # decimated 50 Hz (its samples fall on the new instants: A starts one new sample
    # before B): the error is the Kaiser (beta 5) FIR's passband ripple, ~1e-3 at most
    # -> tolerance 2e-3 of the unit amplitude (measured 7e-4)
    np.testing.assert_allclose(out["accel"][inner], np.sin(2 * np.pi * 50 * t[inner]),
                               rtol=0, atol=2e-3)
    # B (1 kHz) upsampled: linear interpolation of a 20 Hz sine sampled at 1 kHz errs by
    # at most (2 pi 20 / 1000)^2 / 8 = 2e-3
    np.testing.assert_allclose(out["slow"], np.sin(2 * np.pi * 20 * t), rtol=0, atol=2.1e-3)
    assert out.meta["resampled"]["decimated"] == {"A": [1, 5]}
    assert out.meta["resampled"]["clocks"] == {"A": 10_000.0, "B": 1_000.0}
    assert "on_clock(2000 Hz" in out.history[-1]


def test_resample_to_does_not_fold_a_tone_above_the_new_nyquist():
    # 4.5 kHz at 2 kHz sampling: taking every 5th sample would give a full-amplitude
    # 500 Hz alias (RMS 0.707); the anti-aliasing filter leaves < 1 % of it
    r = _two_clocks()
    naive = r["A"]["hiss"][::5]
    assert np.sqrt(np.mean(naive ** 2)) > 0.7
    out = r.resample_to(2000.0)
    assert np.sqrt(np.mean(out["hiss"][50:-50] ** 2)) < 0.01


def test_a_clock_already_on_the_new_instants_is_taken_as_sampled():
    r = _two_clocks(offset_s=0.0)
    out = r.select(clocks="B").resample_to(1000.0)
    assert out.data.tobytes() == np.ascontiguousarray(r["B"].data).tobytes()
    both = r.resample_to(1000.0)  # B on the instants, A decimated by 10
    np.testing.assert_array_equal(both["angle"], r["B"]["angle"][:both.n_samples])
    assert both.meta["resampled"]["decimated"] == {"A": [1, 10]}


def test_on_clock_refuses_what_it_cannot_do():
    r = _two_clocks()
    with pytest.raises(ParameterError, match="fs=.* is not a sample rate"):
        r.resample_to("fast")
    with pytest.raises(ParameterError, match="needs at least one recording"):
        on_clock([], 10.0)
    late = Recording(np.zeros((10, 1)), fs=10.0, channels=["z"], units=["V"], t0=100.0)
    with pytest.raises(ParameterError, match="do not overlap"):
        on_clock([r["A"], late], 100.0)


def test_on_one_clock_and_on_clock_share_one_alignment():
    """Both put clocks on a common span from one rule: the offset of each clock is its
    ``start_time`` minus the fastest clock's (all 0 unless every clock has one), the span
    the latest first sample to the earliest last sample. Closed form: a 1 kHz clock from
    t0 = 0.013 s (1000 samples, last at 1.012 s) and a 100 Hz one starting 50.5 ms later
    (130 samples, last 1.29 s after its own start); tolerance 1e-12 s (round-off of the
    ns -> s conversion and the sums)."""
    from vibelab.recording import _aligned_spans, on_one_clock

    fast = Recording(np.zeros((1000, 1)), 1000.0, ["a"], ["g"], t0=0.013,
                     meta={"start_time": "2024-01-01T00:00:00.000Z"})
    slow = Recording(np.zeros((130, 1)), 100.0, ["c"], ["rad"],
                     meta={"start_time": "2024-01-01T00:00:00.0505Z"})
    got, offset, lo, hi = _aligned_spans([slow, fast])
    assert got is fast
    assert offset[1] == 0.0 and abs(offset[0] - 0.0505) < 1e-12
    assert abs(lo - 0.0505) < 1e-12 and abs(hi - 1.012) < 1e-12
    # without a start time on every clock, the clocks are aligned by t0 alone
    bare = Recording(np.zeros((130, 1)), 100.0, ["c"], ["rad"], t0=0.2)
    _, offset, lo, hi = _aligned_spans([fast, bare])
    assert offset == [0.0, 0.0] and lo == 0.2 and abs(hi - 1.012) < 1e-12
    # both callers cut the same span
    one = on_one_clock([fast, slow])
    new = on_clock([fast, slow], 1000.0)
    assert one.t0 >= 0.0505 - 1e-12 and abs(new.t0 - 0.0505) < 1e-12
    assert abs(one.t0 + (one.n_samples - 1) / one.fs - 1.012) < 1e-9
    assert abs(new.t0 + (new.n_samples - 1) / new.fs - 1.012) < 1e-3


def test_both_clock_mergers_refuse_a_channel_on_two_clocks_with_their_own_hint():
    """One check of repeated names serves on_one_clock and on_clock; each keeps its hint."""
    from vibelab.recording import on_one_clock

    a = Recording(np.zeros((10, 2)), 10.0, ["x", "y"], ["g", "g"])
    b = Recording(np.zeros((5, 1)), 5.0, ["x"], ["g"])
    with pytest.raises(ParameterError, match=r"channels \['x'\] .*read one clock \(group\)"):
        on_one_clock([a, b])
    with pytest.raises(ParameterError, match=r"channels \['x'\] .*select one clock's"):
        on_clock([a, b], 10.0)


@pytest.mark.parametrize("slow_t0, later_ms", [(0.0, 37), (0.0, 50), (0.0, 87), (0.037, 50)])
def test_on_one_clock_when_the_slow_clock_starts_on_a_fast_sample(slow_t0, later_ms):
    """A slow clock whose absolute start lands exactly on a fast-clock sample: the common
    span starts there, and the first fast instant (rounded within 1e-9 of a sample) may
    come out an ulp before it. The slow channel (a ramp of 1 per slow sample) reads 0
    there and rises by fs_slow / fs_fast per fast sample."""
    from vibelab.recording import on_one_clock

    ns0 = 1_700_000_000_000_000_000
    fast = Recording(np.zeros((1000, 1)), 1000.0, ["a"], ["V"], t0=0.013,
                     meta={"start_time": np.datetime64(ns0, "ns"), "group": "f"})
    slow = Recording(np.arange(50.0)[:, None], 100.0, ["b"], ["V"], t0=slow_t0,
                     meta={"start_time": np.datetime64(ns0 + later_ms * 1_000_000, "ns"),
                           "group": "s"})
    got = on_one_clock([fast, slow])
    assert got.t0 == pytest.approx(slow_t0 + later_ms * 1e-3, abs=1e-12)
    # linear interpolation of a ramp is exact up to rounding of the sample times
    np.testing.assert_allclose(got.data[:5, 1], np.arange(5) * 0.1, atol=1e-9)
