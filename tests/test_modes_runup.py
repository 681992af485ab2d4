"""``modes`` on a ramp up and down: the stepper's lines are tones, the resonance a mode.

The project's own ``data/example/run.tdms`` (``data/README.md``: a trapezoid 0 -> 60
rad/s -> 0 of a 200-step motor; the accelerometer at 5 kHz sees the full-step vibration
and a 760 Hz resonance excited when the step rate passes it; encoders at 1 kHz) and
synthetic records whose answers are known by construction.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from test_stored_spectrum import stored_fft

from vibelab.cli import main
from vibelab.errors import ParameterError
from vibelab.modal import decay
from vibelab.modal.estimate import drive_lines, line_envelope
from vibelab.recording import Recording, on_one_clock

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "data" / "example" / "run.tdms"
RIG = ROOT / "data" / "rig.toml"
# the full-step rate of a 200-step motor at the 60 rad/s hold, and its 2nd and 3rd
# harmonics folded by the 5 kHz sampling (3820 -> 1180 Hz, 5730 -> 730 Hz)
F_STEP = 200 * 60.0 / (2 * math.pi)
ALIASES = (F_STEP, 5000.0 - 2 * F_STEP, 3 * F_STEP - 5000.0)


def trapezoid(fs, f_res=760.0, steps=200):
    """A ramp 0 -> 60 rad/s in 2 s, 2 s hold, back in 2 s: step-rate vibration plus a
    resonance excited as the step rate passes f_res (the example's recipe)."""
    t = np.arange(int(6.0 * fs)) / fs
    omega = 60.0 * np.clip(np.minimum(t / 2.0, (6.0 - t) / 2.0), 0.0, 1.0)
    theta = np.cumsum(omega) / fs
    f_step = omega * steps / (2 * math.pi)
    x = 0.05 * (omega / 60.0) * np.sin(steps * theta)
    x += 0.4 * np.exp(-((f_step - f_res) / 120.0) ** 2) * np.sin(2 * math.pi * f_res * t)
    return t, theta, x + 0.01 * np.random.default_rng(1).standard_normal(t.size)


def test_a_ramp_up_and_down_is_not_a_free_decay():
    # the envelope peaks at the first pass (0.8 s, in the first third), falls by more
    # than 10 dB and rises again at the second pass: the no-rise rule refuses it
    _, _, x = trapezoid(5000.0)
    assert not decay.is_free_decay(x, 5000.0)
    # the same first pass, cut before the envelope rises again, is still a "decay"
    # by the other two rules: the no-rise rule is what tells them apart
    t = np.arange(int(3.0 * 5000)) / 5000.0
    ring = np.exp(-t / 0.3) * np.sin(2 * math.pi * 760 * t)
    assert decay.is_free_decay(ring + 1e-3 * np.random.default_rng(2).standard_normal(t.size),
                               5000.0)
    rerise = ring + np.where(t > 2.0, 0.5, 0.0) * np.sin(2 * math.pi * 300 * t)
    assert not decay.is_free_decay(rerise, 5000.0)


def test_drive_lines_fold_the_step_harmonics_at_the_held_speed():
    fs = 5000.0
    t, theta, _ = trapezoid(fs)
    lines = drive_lines(theta, fs, steps_per_rev=200)
    # one hold, at 60 rad/s (50 ms blocks of an exact angle: to 1e-6)
    assert lines.parameters["held_speeds_rad_s"] == pytest.approx([60.0], rel=1e-6)
    for f in ALIASES:
        label = lines.near(f, 0.01)
        assert label is not None and "full-step" in label
    assert "aliased from 3819.7 Hz" in lines.near(ALIASES[1], 0.01)
    # a pure ramp holds no speed: no lines
    assert drive_lines(0.5 * 30.0 * t[: 10000] ** 2, fs) is None


def test_a_held_line_a_burst_and_band_noise_are_told_apart():
    fs = 5000.0
    t = np.arange(int(6 * fs)) / fs
    noise = 0.01 * np.random.default_rng(3).standard_normal(t.size)
    held = np.where((t > 2) & (t < 4), 0.05, 0.0) * np.sin(2 * math.pi * 1910 * t)
    assert line_envelope(held + noise, fs, 1910.0, 2.44) == "steady"
    # the whole record long, and in a record shorter than 4 / resolution
    assert line_envelope(0.05 * np.sin(2 * math.pi * 50 * t[:2500]), fs, 50.0, 2.44) \
        == "steady"
    burst = 0.4 * np.exp(-((t - 0.8) / 0.126) ** 2) * np.sin(2 * math.pi * 760 * t)
    assert line_envelope(burst + noise, fs, 760.0, 2.44) == "transient"
    # white noise alone: its smoothed band envelope scatters by a few dB and stands
    # out nowhere, so a noise peak is never taken for a response met in passing
    for seed in range(5):
        white = np.random.default_rng(seed).standard_normal(t.size)
        assert line_envelope(white, fs, 760.0, 2.44) != "transient"


def test_on_one_clock_interpolates_the_slow_clock_at_the_fast_times():
    fast = Recording(np.zeros((5000, 1)), 5000.0, ["a"], ["m/s^2"],
                     meta={"group": "Analog", "start_time": "2014-03-12T14:05:00.25Z"})
    # the slow clock starts 0.1 s later: its ramp 2 t [rad] is read at the fast times
    slow_t = 0.1 + np.arange(800) / 1000.0
    slow = Recording((2.0 * slow_t)[:, None], 1000.0, ["angle"], ["rad"],
                     meta={"group": "Encoders", "start_time": "2014-03-12T14:05:00.35Z"},
                     t0=0.0)
    one = on_one_clock([slow, fast])
    assert one.fs == 5000.0 and one.channels == ("a", "angle")
    # the common span: 0.1 s (the slow start) to 0.899 s (its last sample)
    assert one.t0 == pytest.approx(0.1, abs=1e-12)
    assert one.time[-1] <= 0.899 + 1e-12
    # linear interpolation of a straight line is exact (to rounding)
    np.testing.assert_allclose(one["angle"], 2.0 * one.time, atol=1e-12)
    assert one.meta["resampled"]["interpolated"] == {"Encoders": 1000.0}
    with pytest.raises(ParameterError, match="are on more than one clock"):
        on_one_clock([fast, fast])
    late = Recording(np.zeros((10, 1)), 1000.0, ["b"], ["rad"], t0=5.0)
    with pytest.raises(ParameterError, match="time spans do not overlap"):
        on_one_clock([Recording(np.zeros((10, 1)), 5000.0, ["a"], ["V"]), late])


def test_modes_of_the_example_run_finds_the_760_hz_resonance(capsys):
    assert main(["modes", str(EXAMPLE), "--rig", str(RIG), "--json"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    # the resampling is stated
    assert "resampled for the analysis: Encoders (1000 Hz)" in captured.err
    assert doc["resampled"]["onto"] == "Analog"
    freqs = [m["frequency_hz"] for m in doc["modes"]]
    # the resonance: 760 Hz (data/README.md), within a Welch resolution (2.4 Hz)
    assert any(abs(f - 760.0) < 2.5 for f in freqs), freqs
    # no mode at the full-step rate or its aliases: they are tones at the held speed
    for f in ALIASES:
        assert all(abs(m - f) > 5.0 for m in freqs), (f, freqs)
        tone = min(doc["tones"], key=lambda t: abs(t["frequency_hz"] - f))
        assert abs(tone["frequency_hz"] - f) < 2.5 and "full-step" in tone["reason"]
        assert tone["unit"] == "(m/s^2)^2/Hz"
    # and the run-up puts it at the speed where 200 x the shaft speed is 760 Hz
    # (23.9 rad/s; the level maximum lags by the build-up, 3 % allowed)
    assert doc["resonant_velocities_rad_s"] == pytest.approx([760 * 2 * math.pi / 200],
                                                             rel=0.03)


def test_modes_of_the_analog_group_alone(capsys):
    # without the encoder the lines are told by their steady amplitude
    assert main(["modes", str(EXAMPLE), "--rig", str(RIG), "--group", "Analog"]) == 0
    out = capsys.readouterr().out
    mode_lines = [ln for ln in out.splitlines() if ln.startswith("    ") and " Hz " in ln]
    assert len(mode_lines) == 1 and "760.0" in mode_lines[0]
    assert "not of constant amplitude" in mode_lines[0]
    for f in ALIASES:
        assert f"tone {f:9.2f}"[:12] in out


def test_stored_spectrum_lines_are_not_called_tones(tmp_path, capsys):
    path = stored_fft(tmp_path)
    assert main(["modes", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    (line,) = doc["tones"]
    assert line["kind"] == "unresolved line"
    assert "no time envelope" in line["reason"] and "constant amplitude" not in line["reason"]
    assert main(["modes", str(path)]) == 0
    out = capsys.readouterr().out
    assert "1 unresolved line(s)" in out and "  line " in out and "  tone " not in out
