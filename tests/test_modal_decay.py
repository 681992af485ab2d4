"""Free decays: modes from the time-domain fit, through the library, ``spectrum`` and ``modes``.

Every record is synthesised from its modes (closed form ``A exp(-zeta w_n t)
sin(w_d t)``) plus seeded white noise at a stated SNR (over the whole record), so the
answers are known exactly.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import signal as ss

from vibelab import io as vio
from vibelab import spectral as sp
from vibelab.cli import main
from vibelab.errors import ParameterError
from vibelab.modal import decay
from vibelab.modal.estimate import estimate_modes
from vibelab.recording import Recording


def free_decay(modes, fs, duration, snr_db, seed):
    """Sum of decaying sines (f_n [Hz], zeta, A) plus white noise at snr_db over the record."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * fs)) / fs
    x = np.zeros_like(t)
    for f, z, a in modes:
        wn = 2 * np.pi * f
        x += a * np.exp(-z * wn * t) * np.sin(wn * math.sqrt(1 - z * z) * t)
    return x + rng.standard_normal(t.size) * np.sqrt(np.mean(x**2)) / 10 ** (snr_db / 20)


def tau(f, z):
    """Decay constant 1 / (zeta w_n) [s]."""
    return 1.0 / (z * 2 * math.pi * f)


# (modes, fs, duration, SNR dB): 1 to 4 modes, zeta 0.002 .. 0.05, SNR 20 .. 60 dB, records
# from 20 decay constants of the slowest mode to 2000 of the fastest
CASES = {
    # the example: 4 s at 5 kHz, 1 % noise (40 dB)
    "three-issue": ([(35.0, 0.02, 1.0), (138.0, 0.01, 1.0), (412.0, 0.005, 1.0)], 5000.0, 4.0,
                    40.0),
    "one-light-20tau-20dB": ([(50.0, 0.002, 1.0)], 2000.0, 20 * tau(50.0, 0.002), 20.0),
    "one-heavy-2000tau": ([(80.0, 0.05, 1.0)], 1000.0, 2000 * tau(80.0, 0.05), 30.0),
    "four-60dB": ([(30.0, 0.01, 1.0), (95.0, 0.02, 1.0), (260.0, 0.005, 0.5), (600.0, 0.05, 3.0)],
                  4000.0, 22 * tau(30.0, 0.01), 60.0),
    "two-close-20dB": ([(120.0, 0.002, 1.0), (131.0, 0.004, 1.0)], 2000.0,
                       20 * tau(120.0, 0.002), 20.0),
}


def check(modes_found, truth):
    assert len(modes_found) == len(truth), [(m.frequency_hz, m.damping_ratio)
                                            for m in modes_found]
    for f, z, _ in truth:
        m = min(modes_found, key=lambda m: abs(m.frequency_hz - f))
        # the acceptance: frequency within 0.5 %, damping within 10 %
        assert m.frequency_hz == pytest.approx(f, rel=0.005)
        assert m.damping_ratio == pytest.approx(z, rel=0.10)


@pytest.mark.parametrize("name", sorted(CASES))
def test_free_decay_modes_within_tolerance_with_honest_uncertainty(name):
    modes, fs, duration, snr, = CASES[name]
    x = free_decay(modes, fs, duration, snr, seed=3)
    assert decay.is_free_decay(x, fs)
    est = estimate_modes(x, fs, channel="accel")
    assert est.parameters["source"] == "free decay" and est.tones == ()
    check(est.modes, modes)
    for f, z, a in modes:
        m = min(est.modes, key=lambda m: abs(m.frequency_hz - f))
        assert m.method == "free decay" and m.channel == "accel"
        # one-sigma uncertainties (least-squares covariance, inflated for the band
        # noise's correlation) cover the noise: seeded runs at 20-30 dB put |error| /
        # sigma at an RMS of 0.8-1.0, so 5 sigma is a bound a calibrated estimate keeps.
        # At 60 dB the band filter's leakage (a bias of up to 0.4 % in zeta, 0.005 % in
        # f measured over 6 seeds) dominates; it is added as a systematic floor
        assert abs(m.damping_ratio - z) <= 5 * m.damping_std + 0.005 * z
        assert abs(m.frequency_hz - f) <= 5 * m.frequency_std_hz + 1e-4 * f
        # the initial amplitude: the fit's, grown back to t = 0 (the band filter's
        # gain removed); 5 % covers the noise at 20 dB
        assert m.amplitude == pytest.approx(a, rel=0.05)
        if m.damping_ratio_logdec is not None:
            # a lone mode in its band: the log decrement agrees with the fit (a straight
            # line through ln|envelope| over 20 dB: a few % at 20 dB SNR)
            assert m.damping_ratio_logdec == pytest.approx(m.damping_ratio, rel=0.05)
    if len(modes) == 1:  # alone in its band: the cross-check is always there
        assert est.modes[0].damping_ratio_logdec is not None


def test_stationary_random_response_through_half_power_agrees():
    # three modes driven by white noise, through half-power on a Welch PSD: the modes of the spectral tests, resolution 0.1 Hz (6 bins in the
    # narrowest half-power band, 0.6 Hz), 1000 s (~190 averages, per-bin scatter ~7 %)
    modes = [(60.0, 0.005, 1.0), (125.0, 0.02, 1.0), (205.0, 0.05, 1.0)]
    fs = 1000.0
    rng = np.random.default_rng(0)
    n = int(1000 * fs)
    u = rng.standard_normal(n)
    y = np.zeros(n)
    for f, z, a in modes:
        wn = 2 * np.pi * f
        b, den, _ = ss.cont2discrete(([a * wn**2], [1, 2 * z * wn, wn**2]), 1 / fs,
                                     method="zoh")  # poles kept exactly: z = exp(s T)
        y += ss.lfilter(b.ravel(), den, u)
    y += rng.standard_normal(n) * y.std() / 10
    assert not decay.is_free_decay(y, fs)
    rand = sp.find_peaks(sp.welch_psd(y, fs, resolution_hz=0.1),
                         sp.PeakCriteria(fmin=10, fmax=450))
    # the same modes ringing down: 20 decay constants of the slowest, 30 dB
    x = free_decay(modes, fs, 20 * tau(60.0, 0.005), 30.0, seed=1)
    ring = estimate_modes(x, fs)
    assert ring.parameters["source"] == "free decay"
    check(ring.modes, modes)
    for f, _, _ in modes:
        r = min(rand, key=lambda m: abs(m.frequency_hz - f))
        d = min(ring.modes, key=lambda m: abs(m.frequency_hz - f))
        # random response: the spectral tests' 0.5 % and 15 % (PSD scatter); the free
        # decay is within 0.5 % and 10 % of the truth, so they agree to about that
        assert r.frequency_hz == pytest.approx(d.frequency_hz, rel=0.005)
        assert r.damping_ratio == pytest.approx(d.damping_ratio, rel=0.15)


@pytest.mark.parametrize("kind", ["white", "tone", "runup"])
def test_stationary_records_are_not_free_decays(kind):
    rng = np.random.default_rng(5)
    fs, n = 1000.0, 60000
    t = np.arange(n) / fs
    x = rng.standard_normal(n)
    if kind == "tone":
        x = x * 0.01 + np.sin(2 * np.pi * 50 * t)
    elif kind == "runup":
        x = x * t
    assert not decay.is_free_decay(x, fs)


def test_a_constant_tone_in_a_ring_down_is_set_apart_not_a_mode():
    fs = 2000.0
    x = free_decay([(60.0, 0.01, 1.0)], fs, 3.0, 40.0, seed=2)
    t = np.arange(x.size) / fs
    x = x + 0.02 * np.sin(2 * np.pi * 177.0 * t)  # mains-like line under the decay
    fd = decay.free_decay_modes(x, fs)
    assert [round(m.frequency_hz) for m in fd.modes] == [60]
    assert len(fd.tones) == 1 and fd.tones[0][0] == pytest.approx(177.0, rel=1e-4)
    # amplitude: the line's 0.02 (band filter gain removed); 2 % for the noise
    assert fd.tones[0][1] == pytest.approx(0.02, rel=0.02)
    assert fd.tones[0][2] == "constant amplitude"
    est = estimate_modes(x, fs, channel="a")
    assert [m.note for m in est.tones] == ["constant amplitude"]


def test_overdamped_candidates_are_refused():
    fs = 2000.0
    x = free_decay([(60.0, 0.01, 1.0), (300.0, 0.3, 30.0)], fs, 3.0, 50.0, seed=2)
    fd = decay.free_decay_modes(x, fs, max_damping=0.2)
    assert [round(m.frequency_hz) for m in fd.modes] == [60]


def test_free_decay_errors():
    x = free_decay([(60.0, 0.01, 1.0)], 1000.0, 2.0, 40.0, seed=0)
    with pytest.raises(ParameterError, match="max_damping must be in"):
        decay.free_decay_modes(x, 1000.0, max_damping=1.5)
    with pytest.raises(ParameterError, match="max_damping must be in"):
        estimate_modes(x, 1000.0, max_damping=0.0)
    with pytest.raises(ParameterError, match="without an excitation channel"):
        estimate_modes(x, 1000.0, excitation=x, transient=True)


@pytest.mark.parametrize("n", [32, 40, 63, 64, 1000])
def test_decay_envelope_blocks_hold_at_least_8_samples(n):
    x = np.sin(np.arange(n))
    times, lev = decay.decay_envelope_db(x, 1000.0)
    nb = times.size
    assert 4 <= nb <= 32 and n / nb >= 8 and np.all(np.isfinite(lev))
    assert nb == min(32, n // 8)


def test_decay_envelope_refuses_what_cannot_hold_4_blocks_of_8():
    with pytest.raises(ParameterError, match="at least 32 samples \\(4 blocks of 8\\)"):
        decay.decay_envelope_db(np.ones(31), 1000.0)
    with pytest.raises(ParameterError, match="at least 32 samples"):
        decay.decay_envelope_db(np.ones((8, 8)), 1000.0)
    with pytest.raises(ParameterError, match="n_blocks must be a whole number >= 4"):
        decay.decay_envelope_db(np.ones(64), 1000.0, n_blocks=2)
    # a short record is still "not a free decay", not an error
    assert decay.is_free_decay(np.ones(31), 1000.0) is False


# ----------------------------------------------------------------- through the commands
@pytest.fixture(scope="module")
def decay_files(tmp_path_factory):
    out = {}
    for name in ("three-issue", "four-60dB"):
        modes, fs, duration, snr = CASES[name]
        x = free_decay(modes, fs, duration, snr, seed=4)
        rec = Recording(x[:, None], fs, ["Acceleratio"], ["m/s^2"], meta={"source": name})
        path = tmp_path_factory.mktemp("decay") / f"{name}.tdms"
        vio.write(rec, path)
        out[name] = (path, modes)
    return out


@pytest.mark.parametrize("name", ["three-issue", "four-60dB"])
def test_spectrum_peaks_of_a_free_decay_carry_the_fit_damping(decay_files, capsys, name):
    path, modes = decay_files[name]
    assert main(["spectrum", str(path), "--channel", "Acceleratio", "--peaks", "6",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    check([_P(p) for p in doc["peaks"]], modes)
    assert main(["spectrum", str(path), "--channel", "Acceleratio", "--peaks", "6"]) == 0
    assert "a free decay: frequency and damping ratio from a time-domain fit" in \
        capsys.readouterr().out


@pytest.mark.parametrize("name", ["three-issue", "four-60dB"])
def test_modes_of_a_free_decay_are_modes_not_tones(decay_files, capsys, name):
    path, modes = decay_files[name]
    assert main(["modes", str(path), "--channel", "Acceleratio", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    check([_P(m) for m in doc["modes"]], modes)
    assert doc["tones"] == []
    assert all(m["channel"] == "Acceleratio" and m["method"] == "free decay"
               for m in doc["modes"])
    assert main(["modes", str(path), "--channel", "Acceleratio"]) == 0
    out = capsys.readouterr().out
    assert f"{len(modes)} mode(s), 0 tone(s) set apart" in out and "Acceleratio" in out


class _P:
    """A JSON peak/mode as an object with frequency_hz and damping_ratio."""

    def __init__(self, d):
        self.frequency_hz = d["frequency_hz"]
        self.damping_ratio = d["damping_ratio"]
