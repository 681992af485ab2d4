"""Envelope spectrum and bearing defect frequencies: a synthetic impulsive bearing signal
with a known repetition rate, and the published geometry of a 6205-2RS."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from vibelab import io as vio
from vibelab import spectral as sp
from vibelab.cli import main
from vibelab.errors import ParameterError
from vibelab.mechanics.bearing import defect_frequencies
from vibelab.recording import Recording

FS = 12000.0  # the CWRU drive-end rate
# 6205-2RS JEM SKF (CWRU bearing data centre): 9 balls, 7.94 mm, pitch 39.04 mm, 0 deg
GEOMETRY = (9, 7.94e-3, 39.04e-3, 0.0)


def impacts(rate_hz, fs=FS, duration=2.0, f_res=3000.0, zeta=0.05, snr_db=-6.0, seed=0):
    """Impacts at ``rate_hz`` each ringing a resonance, buried in white noise (the
    impacts' RMS ``snr_db`` over the noise's: invisible in the ordinary spectrum)."""
    rng = np.random.default_rng(seed)
    n = int(duration * fs)
    t = np.arange(n) / fs
    x = np.zeros(n)
    wn = 2 * math.pi * f_res
    ring = np.exp(-zeta * wn * t[: int(0.01 * fs)]) * np.sin(wn * t[: int(0.01 * fs)])
    for t_k in np.arange(0.0, duration, 1.0 / rate_hz):
        k = int(round(t_k * fs))
        m = min(ring.size, n - k)
        x[k:k + m] += ring[:m]
    noise = rng.standard_normal(n) * np.sqrt(np.mean(x**2)) / 10 ** (snr_db / 20)
    return x + noise


def test_6205_defect_frequencies_match_the_published_table():
    # CWRU table, multiples of running speed: inner ring 5.4152, outer ring 3.5848,
    # cage 0.39828, rolling element 4.7135 (a ball defect strikes both races: twice the
    # spin frequency); to the table's 4-5 digits, 1e-4 relative
    d = defect_frequencies(2 * math.pi, *GEOMETRY)  # 1 rev/s
    assert d.shaft_hz == pytest.approx(1.0)
    assert d.bpfi_hz == pytest.approx(5.4152, rel=1e-4)
    assert d.bpfo_hz == pytest.approx(3.5848, rel=1e-4)
    assert d.ftf_hz == pytest.approx(0.39828, rel=1e-4)
    assert 2 * d.bsf_hz == pytest.approx(4.7135, rel=1e-4)
    # properties: BPFO + BPFI = n f_r; FTF = BPFO / n
    assert d.bpfo_hz + d.bpfi_hz == pytest.approx(9.0)
    assert d.ftf_hz == pytest.approx(d.bpfo_hz / 9)


@pytest.mark.parametrize("args, match", [
    ((0, 7.94e-3, 39e-3), "n_elements must be a whole number >= 1"),
    ((9, 40e-3, 39e-3), "must be below pitch_diameter_m"),
    ((9, -1.0, 39e-3), "element_diameter_m"),
    ((9, 7.94e-3, 39e-3, 2.0), r"contact_angle_rad must be within \[0, 1.5708\]"),
])
def test_defect_frequency_errors(args, match):
    with pytest.raises(ParameterError, match=match):
        defect_frequencies(100.0, *args)


def test_envelope_spectrum_finds_the_repetition_rate_within_one_bin():
    rate = 107.3
    x = impacts(rate)
    env = sp.envelope_spectrum(x, FS, (2000.0, 4000.0))
    top = sp.find_peaks(env, sp.PeakCriteria(fmin=20.0, fmax=1000.0))[0]
    assert abs(top.frequency_hz - rate) <= env.resolution
    # the ordinary spectrum of the same record does not show it (the impacts are
    # 6 dB under the noise and their energy is at 3 kHz)
    plain = sp.find_peaks(sp.amplitude_spectrum(x, FS), sp.PeakCriteria(fmin=20.0,
                                                                         fmax=1000.0))
    assert all(abs(p.frequency_hz - rate) > 1.0 for p in plain)
    with pytest.raises(ParameterError, match="must satisfy 0 < lo < hi < fs / 2"):
        sp.envelope_spectrum(x, FS, (4000.0, 7000.0))


def test_spectrum_envelope_and_bearing_flags(tmp_path, capsys):
    rpm = 1797.0  # CWRU's 0 hp speed
    bpfi = defect_frequencies(rpm * 2 * math.pi / 60, *GEOMETRY).bpfi_hz  # 162.2 Hz
    x = impacts(bpfi, seed=1)
    path = tmp_path / "inner_race.tdms"
    vio.write(Recording(x[:, None], FS, ["DE_time"], ["g"]), path)
    png = tmp_path / "env.png"
    flags = ["spectrum", str(path), "--channel", "DE_time", "--envelope", "2000:4000",
             "--bearing", "9:7.94:39.04", "--shaft-rpm", str(rpm), "--fmax", "1000"]
    assert main([*flags, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["envelope_band_hz"] == [2000.0, 4000.0]
    assert doc["bearing_defect_frequencies_hz"]["BPFI"] == pytest.approx(bpfi)
    assert doc["shaft_frequency_hz"] == pytest.approx(rpm / 60)
    assert abs(doc["peaks"][0]["frequency_hz"] - bpfi) <= doc["resolution_hz"]
    assert main([*flags, "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "envelope spectrum of 2000-4000 Hz" in out and "(BPFI x1)" in out
    assert f"written: {png}" in out and png.stat().st_size > 1000


@pytest.mark.parametrize("extra, match", [
    (["--envelope", "4000"], "--envelope must be LO:HI in Hz"),
    (["--envelope", "3000:2000"], "--envelope 3000:2000 must have 0 < LO < HI"),
    (["--envelope", "2000:7000"], "must satisfy 0 < lo < hi < fs / 2"),
    (["--bearing", "9:7.94:39.04"], "--bearing needs the shaft speed"),
    (["--bearing", "9:7.94", "--shaft-rpm", "1797"], "--bearing must be N:D_BALL_MM"),
    (["--bearing", "9:40:39.04", "--shaft-rpm", "1797"], "--bearing 9:40:39.04: "
                                                         "element_diameter_m"),
    (["--shaft-rpm", "1797"], "--shaft-speed / --shaft-rpm are for --bearing"),
])
def test_spectrum_envelope_errors(tmp_path, capsys, extra, match):
    path = tmp_path / "x.tdms"
    vio.write(Recording(impacts(100.0, duration=0.5)[:, None], FS, ["a"], ["g"]), path)
    assert main(["spectrum", str(path), "--channel", "a", *extra]) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1
