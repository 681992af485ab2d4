"""check_timing: rate, jitter, gaps, drift and backward steps of a time column, on clocks with known faults."""

import numpy as np
import pytest

from vibelab.errors import TimebaseError
from vibelab.io import check_timing


def test_uniform_clock():
    rep = check_timing(5.0 + np.arange(10_000) / 1000.0)
    assert rep.uniform
    # float seconds (no ticks): a least-squares fit of 10^4 stamps, each rounded to an ulp of
    # up to 15 s (1.8e-15 s); the fitted step is within ~1e-15 relative, 1e-12 leaves room
    # for numpy's summation order to change between versions
    assert rep.fs_hz == pytest.approx(1000.0, rel=1e-12)
    assert rep.gaps == () and rep.dropped_samples == 0 and rep.non_monotonic_steps == 0
    assert abs(rep.drift_ppm) < 1e-3  # 1e-3 ppm = 1e-9 relative: the same float-fit bound


def test_dropped_samples_are_gaps_and_do_not_bias_the_rate():
    t = np.arange(10_000) / 1000.0
    t = np.delete(t, [1000, 1001, 1002, 7000])  # 3 samples lost, then 1
    rep = check_timing(t)
    assert not rep.uniform
    assert rep.dropped_samples == 4
    assert [g[2] for g in rep.gaps] == [3, 1]
    # the gap's time is the stored stamp 1003 / 1000 (one division): default approx (1e-6)
    # is far above its rounding
    assert rep.gaps[0][0] == 1000 and rep.gaps[0][1] == pytest.approx(1.003)
    # slots are counted across gaps; a gap left uncounted would bias the rate by 4e-4
    # relative, a float fit is good to ~1e-15: 1e-9 tells the two apart
    assert rep.fs_hz == pytest.approx(1000.0, rel=1e-9)


def test_jitter_of_a_software_timed_loop():
    rng = np.random.default_rng(1)
    sigma = 50e-6  # 5 % of a 1 ms step: the thesis's 1 kHz logging trouble (section 5.1.1)
    t = np.arange(20_000) / 1000.0 + rng.normal(0.0, sigma, 20_000)
    rep = check_timing(t)
    assert not rep.uniform  # 1 % of a step is the default tolerance
    # The fit removes only 2 parameters from 20 000 residuals: the RMS is sigma within a few %.
    assert rep.jitter_rms_s == pytest.approx(sigma, rel=0.05)
    assert check_timing(t, atol=6 * sigma).uniform  # a tolerance above the jitter accepts it


def test_drift_against_the_nominal_rate():
    # A clock 100 ppm fast: 1000 Hz nominal, 1000.1 Hz real.
    t = np.arange(50_000) / 1000.1
    rep = check_timing(t, fs_nominal=1000.0)
    # 1000.1 / 1000 - 1 = 100 ppm exactly in reals; the float fit adds ~1e-15 relative to the
    # step, i.e. ~1e-11 relative to a 1e-4 drift: 1e-6 is loose for version changes
    assert rep.drift_ppm == pytest.approx(100.0, rel=1e-6)
    assert rep.uniform  # drift alone keeps the clock uniform


def test_backward_steps_are_counted():
    t = np.arange(100) / 10.0
    t[40] = t[38]
    rep = check_timing(t)
    assert rep.non_monotonic_steps == 1
    assert not rep.uniform
    assert "NOT uniform" in rep.summary()


def test_datetime64_timestamps():
    t = np.datetime64("2014-01-01T00:00:00", "ns") + np.arange(1000) * np.timedelta64(500, "us")
    # integer ns ticks: the rate is exact (rational span); exact equality is the contract
    assert check_timing(t).fs_hz == 2000.0


def test_to_dict_is_json_ready():
    import json

    t = np.delete(np.arange(100) / 10.0, [5])
    json.dumps(check_timing(t).to_dict())


@pytest.mark.parametrize(
    "t, match",
    [
        ([1.0], "at least 2 samples"),
        ([0.0, np.nan, 2.0], "non-finite"),
        ([1.0, 1.0, 1.0], "never increases"),
    ],
)
def test_bad_time_columns(t, match):
    with pytest.raises(TimebaseError, match=match):
        check_timing(np.array(t))


@pytest.mark.parametrize("fs, unit", [(1000.0, "us"), (3000.0, "us"), (3000.0, "ns"),
                                      (2.0**14, "ns"), (50_000.0, "ns")])
def test_ticked_clock_gives_the_exact_rate(fs, unit):
    """datetime64 timestamps are integers: a clock set to a round rate must give exactly
    that rate (a float fit of seconds is a few ulps off), even when the step is not a
    whole number of ticks (3 kHz in microseconds rounds each stamp to 1 us)."""
    per_s = {"us": 10**6, "ns": 10**9}[unit]
    ticks = np.rint(np.arange(5000) * per_s / fs).astype(np.int64)
    times = np.datetime64("2024-01-01T00:00:00", unit) + ticks.astype(f"timedelta64[{unit}]")
    rep = check_timing(times)
    assert rep.uniform
    assert rep.fs_hz == fs  # exact: integer arithmetic on the ticks, one rounding at the end


def test_ticked_clock_that_is_not_round_keeps_its_rate():
    """Snapping to the simplest rational never moves a rate by more than the timestamps
    resolve: a 999.9973 Hz clock stamped in ns over 10^5 samples stays within 1 ns of span."""
    fs = 999.9973
    ticks = np.rint(np.arange(100_000) * 1e9 / fs).astype(np.int64)
    rep = check_timing(np.datetime64("2024-01-01", "ns") + ticks.astype("timedelta64[ns]"))
    span_error = abs((ticks.size - 1) / rep.fs_hz - (ticks.size - 1) / fs)
    assert span_error <= 2e-9  # two ticks: the endpoints' rounding


def test_a_repeated_timestamp_is_not_a_backward_step():
    t = np.arange(100) / 10.0
    t[40] = t[39]  # written twice (a logger that stamps two rows with the same time)
    rep = check_timing(t)
    assert (rep.repeated_timestamps, rep.backward_steps, rep.non_monotonic_steps) == (1, 0, 1)
    assert "1 repeated timestamp(s), 0 backward step(s)" in rep.summary()
    t = np.arange(100) / 10.0
    t[40] = t[38]  # time going back
    rep = check_timing(t)
    assert (rep.repeated_timestamps, rep.backward_steps) == (0, 1)
    assert not rep.uniform


def test_drift_is_not_the_rounding_of_the_printed_median_step():
    # 25.6 kHz printed to 1 us: the steps read 39 or 40 us (true 39.0625 us), so the
    # median step is the rounding, 1600 ppm off the fitted step, with no drift at all
    fs = 25_600.0
    t = np.round(np.arange(20_000) / fs, 6)
    rep = check_timing(t, atol=0.5e-6)
    # the fit of timestamps rounded to +-0.5 us over 0.78 s: well within 1e-7 of the rate
    assert rep.uniform and rep.fs_hz == pytest.approx(fs, rel=1e-7)
    assert rep.drift_ppm == 0.0
    # each timestamp within r = jitter_max + 0.5 us of the clock: a step to 2 r
    r = rep.jitter_max_s + 0.5e-6
    assert rep.drift_limit_ppm == pytest.approx(2 * r * fs * 1e6, rel=1e-6)
    assert "drift below" in rep.summary()


def test_a_real_drift_against_the_nominal_rate_is_above_the_limit():
    # 100 ppm fast, printed to 1 us over 20 s: the fitted step is known to 2 r / m
    # (r about 1 us, m = 20,000 slots): 0.1 ppm, so the 100 ppm drift is reported
    t = np.round(np.arange(20_000) / 1000.1, 6)
    rep = check_timing(t, fs_nominal=1000.0, atol=0.5e-6)
    r = rep.jitter_max_s + 0.5e-6
    assert rep.drift_limit_ppm == pytest.approx(2 * r / 19_999 / 1e-3 * 1e6, rel=1e-3)
    assert rep.drift_ppm == pytest.approx(100.0, rel=1e-3)  # 1 us rounding over 20 s
