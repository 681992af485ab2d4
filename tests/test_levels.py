"""Overall levels (RMS, peak, peak-to-peak, crest factor, band RMS) against numpy, and
``vibelab levels`` / ``spectrum --scaling/--unit`` on files built here."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from vibelab import io as vio
from vibelab import spectral as sp
from vibelab.cli import main
from vibelab.errors import ParameterError
from vibelab.recording import Recording

G0 = 9.80665
FS = 5000.0


def sine(a, f, n=50000, fs=FS, phase=0.3, offset=0.0):
    return offset + a * np.sin(2 * np.pi * f * np.arange(n) / fs + phase)


def test_sine_levels_closed_form():
    x = sine(1.0, 123.4, offset=0.25)  # 1 g peak on a 0.25 g offset
    # closed forms of a sine A sin(...): RMS A / sqrt(2), peak A, p-p 2 A, crest sqrt(2);
    # 1234 whole-ish cycles: the sampled sine's extremes are within 1e-4 A of A
    assert sp.rms(x) == pytest.approx(1 / math.sqrt(2), rel=1e-4)
    assert sp.peak(x) == pytest.approx(1.0, rel=1e-4)
    assert sp.peak_to_peak(x) == pytest.approx(2.0, rel=1e-4)
    assert sp.crest_factor(x) == pytest.approx(math.sqrt(2), rel=1e-4)
    # about zero instead of the mean: numpy's own figures
    assert sp.rms(x, remove_mean=False) == pytest.approx(np.sqrt(np.mean(x**2)), rel=1e-12)
    assert sp.peak(x, remove_mean=False) == pytest.approx(np.max(np.abs(x)), rel=1e-12)
    assert sp.crest_factor(np.zeros(10)) != sp.crest_factor(np.zeros(10))  # nan
    assert sp.crest_factor(np.ones(10), remove_mean=False) == 1.0


@pytest.mark.parametrize("seed", [0, 1])
def test_random_signal_levels_equal_numpy(seed):
    x = np.random.default_rng(seed).standard_normal(20000) * 3.0 + 1.0
    xm = x - x.mean()
    assert sp.rms(x) == pytest.approx(np.std(x), rel=1e-12)
    assert sp.peak(x) == pytest.approx(np.max(np.abs(xm)), rel=1e-12)
    assert sp.peak_to_peak(x) == pytest.approx(np.ptp(x), rel=1e-12)
    assert sp.crest_factor(x) == pytest.approx(np.max(np.abs(xm)) / np.std(x), rel=1e-12)
    # the whole band holds the whole mean square (Parseval through the window): the
    # Hann-weighted record's mean square differs from the plain one by ~1 % for noise
    assert sp.band_rms(x, FS, (0, FS / 2)) == pytest.approx(np.std(x), rel=0.02)


@pytest.mark.parametrize("f, band", [(123.4, (100, 150)), (1000.0, (900, 1100)),
                                     (47.0, (20, 80))])
def test_band_rms_of_a_sine_in_noise_within_1_percent(f, band):
    rng = np.random.default_rng(7)
    s = sine(2.0, f)
    noise = 0.3 * rng.standard_normal(s.size)
    # the noise's own band power, from its plain periodogram (Parseval, no window)
    spec = np.fft.rfft(noise - noise.mean())
    fr = np.fft.rfftfreq(noise.size, 1 / FS)
    sel = (fr >= band[0]) & (fr <= band[1])
    noise_ms = 2 * np.sum(np.abs(spec[sel]) ** 2) / noise.size**2
    expected = math.sqrt(2.0**2 / 2 + noise_ms)
    got = sp.band_rms(s + noise, FS, band)
    assert got == pytest.approx(expected, rel=0.01)  # the 1 %
    # the sine alone reads A / sqrt(2) to the window's leakage (< 1e-4 for Hann)
    assert sp.band_rms(s, FS, band) == pytest.approx(2.0 / math.sqrt(2), rel=1e-4)


def test_level_errors():
    x = sine(1.0, 50.0, n=1000)
    with pytest.raises(ParameterError, match="band must satisfy 0 <= lo < hi"):
        sp.band_rms(x, FS, (100, 50))
    with pytest.raises(ParameterError, match="band must be \\(lo, hi\\)"):
        sp.band_rms(x, FS, 100)
    with pytest.raises(ParameterError, match="holds no frequency bin"):
        sp.band_rms(x, FS, (100.1, 100.2))
    with pytest.raises(ParameterError, match="NaN or inf"):
        sp.rms([1.0, np.nan])


# ----------------------------------------------------------------- the command
@pytest.fixture()
def run_file(tmp_path):
    a = sine(1.0 * G0, 123.4)  # 1 g peak, in m/s^2
    v = sine(0.5, 60.0) + 0.1
    rec = Recording(np.column_stack([a, v]), FS, ["accel_bearing_y", "cmd"], ["m/s^2", "V"],
                    meta={"source": "levels test"})
    path = tmp_path / "run.tdms"
    vio.write(rec, path)
    return path


def test_levels_json_in_g(run_file, capsys):
    assert main(["levels", str(run_file), "--channel", "accel_bearing_y", "--unit", "g",
                 "--band", "100:150", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert list(doc) == ["file", "channels", "skipped"] and doc["file"] == str(run_file)
    (ch,) = doc["channels"]
    assert list(ch) == ["name", "unit", "rms", "peak", "peak_to_peak", "crest_factor",
                        "band_rms", "true_peak", "derived_peak"]
    assert doc["skipped"] == []  # a channel named: nothing is left out silently
    assert ch["name"] == "accel_bearing_y" and ch["unit"] == "g"
    # the check: a 1 g-peak sine reads 0.7071 g RMS
    assert ch["rms"] == pytest.approx(0.70711, abs=5e-5)
    assert ch["peak"] == pytest.approx(1.0, rel=1e-4)
    assert ch["peak_to_peak"] == pytest.approx(2.0, rel=1e-4)
    assert ch["crest_factor"] == pytest.approx(math.sqrt(2), rel=1e-4)
    assert ch["band_rms"] == pytest.approx(0.70711, rel=1e-4)


def test_levels_text_default_channels_and_plot(run_file, capsys, tmp_path):
    png = tmp_path / "levels.png"
    assert main(["levels", str(run_file), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    # both vibration channels (m/s^2 and V), in their own units
    assert "accel_bearing_y" in out and "cmd" in out and "m/s^2" in out
    assert png.stat().st_size > 1000
    assert main(["levels", str(run_file), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    cmd = next(c for c in doc["channels"] if c["name"] == "cmd")
    assert cmd["unit"] == "V" and cmd["band_rms"] is None
    assert cmd["rms"] == pytest.approx(0.5 / math.sqrt(2), rel=1e-4)


@pytest.mark.parametrize("flags, match", [
    (["--band", "10-100"], "--band must be LO:HI in Hz"),
    (["--band", "10:3000"], "above the Nyquist frequency 2500 Hz"),
    (["--channel", "cmd", "--unit", "g"], "channel 'cmd' is in 'V'; --unit g needs an "
                                          "acceleration"),
])
def test_levels_errors(run_file, capsys, flags, match):
    assert main(["levels", str(run_file), *flags]) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1


def test_spectrum_scaling_and_unit(run_file, capsys):
    assert main(["spectrum", str(run_file), "--channel", "accel_bearing_y", "--unit", "g",
                 "--peaks", "1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["unit"] == "g" and doc["scaling"] == "peak"
    assert doc["peaks"][0]["amplitude"] == pytest.approx(1.0, rel=0.005)  # 1 g peak
    assert main(["spectrum", str(run_file), "--channel", "accel_bearing_y", "--unit", "g",
                 "--scaling", "rms", "--peaks", "1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["scaling"] == "rms"
    assert doc["peaks"][0]["amplitude"] == pytest.approx(1 / math.sqrt(2), rel=0.005)


def test_three_peaks_of_an_offset_sine_closed_form(tmp_path, capsys):
    # a 1 g-peak sine on a 0.25 g offset: peak about the mean A = 1 g, true peak about
    # zero A + offset = 1.25 g (InsightCM's TruePeak), derived peak sqrt(2) x RMS =
    # A = 1 g; a half-sine-pulse train (crest factor 2.8) tells derived from measured
    x = sine(1.0, 123.4, offset=0.25)
    t = np.arange(x.size) / FS
    pulses = np.where((t % 0.1) < 0.005, np.sin(np.pi * (t % 0.1) / 0.005), 0.0)
    rec = Recording(np.column_stack([x, pulses]), FS, ["accel_a", "accel_b"], ["g", "g"])
    path = tmp_path / "p.tdms"
    vio.write(rec, path)
    assert main(["levels", str(path), "--unit", "g", "--json"]) == 0  # read into m/s^2
    a, b = json.loads(capsys.readouterr().out)["channels"]
    # 1234 whole-ish cycles: the sampled extremes are within 1e-4 of the closed form
    assert a["peak"] == pytest.approx(1.0, rel=1e-4)
    assert a["true_peak"] == pytest.approx(1.25, rel=1e-4)
    assert a["derived_peak"] == pytest.approx(1.0, rel=1e-4)
    # the pulses: true peak and sqrt(2) x RMS as numpy computes them (g -> m/s^2 -> g
    # round trip: 1e-9)
    assert b["true_peak"] == pytest.approx(np.max(np.abs(pulses)), rel=1e-9)
    assert b["derived_peak"] == pytest.approx(math.sqrt(2) * np.std(pulses), rel=1e-9)
    assert b["derived_peak"] < 0.5 * b["true_peak"]
    assert main(["levels", str(path), "--unit", "g"]) == 0
    out = capsys.readouterr().out
    assert "true peak" in out and "derived pk" in out and "1.25" in out


def test_levels_lists_the_channels_it_leaves_out(tmp_path, capsys):
    # an accelerometer, a force channel and a temperature: only the first is a
    # vibration channel; the other two are listed, not dropped silently
    x = sine(1.0, 50.0, n=5000)
    rec = Recording(np.column_stack([x, x, x]), FS, ["Accel", "Force", "RTD"],
                    ["g", "N", "degC"])
    path = tmp_path / "three.tdms"
    vio.write(rec, path)
    assert main(["levels", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [c["name"] for c in doc["channels"]] == ["Accel"]
    assert [(s["name"], s["unit"]) for s in doc["skipped"]] == [("Force", "N"),
                                                                ("RTD", "degC")]
    assert all("--channel" in s["reason"] for s in doc["skipped"])
    assert main(["levels", str(path)]) == 0
    out = capsys.readouterr().out
    assert "skipped Force [N]: not in a vibration unit" in out
    assert "skipped RTD [degC]" in out
    # named, it is measured
    assert main(["levels", str(path), "--channel", "Force", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["channels"][0]["name"] == "Force"


def test_levels_escapes_a_skipped_channel_name_from_the_file(tmp_path, capsys):
    # a channel name is the file's text: a terminal escape in it is printed escaped, as
    # in the table of measured channels, never sent to the terminal
    x = sine(1.0, 50.0, n=5000)
    rec = Recording(np.column_stack([x, x]), FS, ["Accel", "F\x1b[2J"], ["g", "N"])
    path = tmp_path / "esc.tdms"
    vio.write(rec, path)
    assert main(["levels", str(path)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "skipped F\\x1b[2J [N]" in out
