"""vibelab.spectral against closed forms, scipy as a second implementation, and seeded scenarios."""

import math

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal as ss

from vibelab import spectral as sp
from vibelab.errors import ParameterError
from vibelab.modal.excitation import excitation_lines


def tone(f, a, fs, n, phase=0.3):
    t = np.arange(n) / fs
    return a * np.sin(2 * np.pi * f * t + phase)


# ----------------------------------------------------------------- amplitude spectrum
@pytest.mark.parametrize("window", ["hann", "boxcar", "flattop", "blackmanharris"])
def test_sine_on_a_bin_reads_its_amplitude_peak_and_rms(window):
    fs, n, a = 1000.0, 4000, 2.5
    f = 125.0  # bin 500 exactly (df = 0.25 Hz)
    x = tone(f, a, fs, n)
    pk = sp.amplitude_spectrum(x, fs, window=window, scaling="peak")
    rms = sp.amplitude_spectrum(x, fs, window=window, scaling="rms")
    k = int(round(f / pk.resolution))
    # on a bin the coherent-gain correction is exact up to the other lobe's leakage
    # (a tiny fraction for these windows at bin 500): 1e-6 relative
    assert pk.values[k] == pytest.approx(a, rel=1e-6)
    assert rms.values[k] == pytest.approx(a / math.sqrt(2), rel=1e-6)
    assert pk.scaling == "peak" and rms.scaling == "rms" and pk.kind == "amplitude"
    assert pk.resolution == fs / n


def test_dc_reads_the_mean_in_both_scalings():
    x = np.full(1000, 3.0) + tone(50.0, 1.0, 1000.0, 1000)
    for scaling in ("peak", "rms"):
        s = sp.amplitude_spectrum(x, 1000.0, scaling=scaling, detrend=None)
        assert s.values[0] == pytest.approx(3.0, rel=1e-9)


def test_between_bins_hann_scalloping_and_interpolated_peak():
    fs, n, a = 1000.0, 4000, 1.7
    f = 125.125  # half a bin off
    x = tone(f, a, fs, n)
    s = sp.amplitude_spectrum(x, fs)
    k = int(f / s.resolution)
    # closed-form Hann scalloping at half a bin: sinc(1/2) / (1 - 1/4) = 0.8488
    assert s.values[k] == pytest.approx(a * (2 / math.pi) / 0.75, rel=2e-3)
    p = sp.find_peaks(s, n_peaks=1)[0]
    # Grandke's Hann estimator is exact for one sine up to the negative-frequency
    # lobe (~1e-5 at bin 500): 1e-4 relative amplitude, 1e-3 bin in frequency
    assert p.amplitude == pytest.approx(a, rel=1e-4)
    assert p.frequency_hz == pytest.approx(f, abs=1e-3 * s.resolution)


def test_between_bins_flattop_reads_amplitude_without_interpolation():
    fs, n, a = 1000.0, 4000, 1.0
    x = tone(125.125, a, fs, n)
    s = sp.amplitude_spectrum(x, fs, window="flattop", scaling="rms")
    # flat-top scalloping loss is below 0.01 dB (Harris 1978): 0.2 %
    assert s.values.max() == pytest.approx(a / math.sqrt(2), rel=2e-3)


def test_amplitude_spectrum_rejects_bad_arguments():
    x = np.zeros(100)
    with pytest.raises(ParameterError, match="scaling must be"):
        sp.amplitude_spectrum(x, 100.0, scaling="power")
    with pytest.raises(ParameterError, match="nfft"):
        sp.amplitude_spectrum(x, 100.0, nfft=50)
    with pytest.raises(ParameterError, match="unknown window"):
        sp.amplitude_spectrum(x, 100.0, window="nope")
    with pytest.raises(ParameterError, match="NaN"):
        sp.amplitude_spectrum(np.array([1.0, np.nan, 2.0]), 100.0)
    with pytest.raises(ParameterError, match="1-D"):
        sp.amplitude_spectrum(np.zeros((10, 2)), 100.0)
    with pytest.raises(ParameterError, match="fs must be"):
        sp.amplitude_spectrum(x, -1.0)


# ----------------------------------------------------------------- Welch
def test_welch_equals_scipy_welch():
    rng = np.random.default_rng(1)
    x = rng.standard_normal(50_000)
    for detrend in ("constant", "linear"):
        ours = sp.welch_psd(x, 500.0, nperseg=1024, detrend=detrend, block_samples=5000)
        f, p = ss.welch(x, 500.0, nperseg=1024, detrend=detrend)
        np.testing.assert_allclose(ours.frequencies, f)
        np.testing.assert_allclose(ours.values, p, rtol=1e-10)
    assert ours.unit == "1/Hz" and ours.scaling == "density" and ours.kind == "psd"


def test_parseval_exact_for_one_boxcar_segment():
    rng = np.random.default_rng(2)
    x = rng.standard_normal(4096) * 3.0 + 1.0
    s = sp.welch_psd(x, 200.0, nperseg=x.size, window="boxcar", unit="m/s^2")
    # one segment, boxcar, mean removed: sum(P) df is the variance exactly
    assert np.sum(s.values) * s.resolution == pytest.approx(np.var(x), rel=1e-12)
    assert s.unit == "(m/s^2)^2/Hz"


def test_parseval_holds_for_averaged_hann_psd_of_white_noise():
    rng = np.random.default_rng(3)
    x = rng.standard_normal(2**18) * 0.5
    s = sp.welch_psd(x, 1000.0, nperseg=1024)
    # ~500 segments: the mean power estimate scatters ~ 1/sqrt(2^18) = 0.2 %; 2 % margin
    assert np.sum(s.values) * s.resolution == pytest.approx(np.var(x), rel=0.02)
    # white noise PSD level sigma^2 / (fs/2)
    assert np.median(s.values[5:-5]) == pytest.approx(0.25 / 500.0, rel=0.05)


def test_welch_resolution_and_errors():
    x = np.random.default_rng(0).standard_normal(10_000)
    s = sp.welch_psd(x, 1000.0, resolution_hz=1.0)
    assert s.parameters["nperseg"] == 1000 and s.resolution == 1.0
    with pytest.raises(ParameterError, match="not both"):
        sp.welch_psd(x, 1000.0, nperseg=100, resolution_hz=1.0)
    with pytest.raises(ParameterError, match="longer than the signal"):
        sp.welch_psd(x, 1000.0, nperseg=20_000)
    with pytest.raises(ParameterError, match="noverlap"):
        sp.welch_psd(x, 1000.0, nperseg=100, noverlap=100)
    with pytest.raises(ParameterError, match="detrend"):
        sp.welch_psd(x, 1000.0, detrend="quadratic")
    with pytest.raises(ParameterError, match="resolution_hz must be"):
        sp.welch_psd(x, 1000.0, resolution_hz=-1)
    with pytest.raises(ParameterError, match="nperseg must be"):
        sp.welch_psd(x, 1000.0, nperseg=1)


def test_spectrogram_columns_average_to_welch():
    rng = np.random.default_rng(4)
    x = rng.standard_normal(64_000)
    sg = sp.spectrogram(x, 1000.0, nperseg=512)
    w = sp.welch_psd(x, 1000.0, nperseg=512)
    assert sg.values.shape == (257, sg.times.size)
    # same segments, same scaling: the time average of the columns is Welch's mean
    np.testing.assert_allclose(sg.values.mean(axis=1), w.values, rtol=1e-10)
    df = sg.to_frame()
    assert df.shape == sg.values.shape


# ----------------------------------------------------------------- FRF
def test_frf_h1_matches_the_known_filter_and_h2_is_biased_by_output_noise():
    rng = np.random.default_rng(5)
    fs = 1000.0
    b, a = ss.butter(2, 100.0, fs=fs)
    x = rng.standard_normal(200_000)
    y = ss.lfilter(b, a, x)
    h = sp.frf(x, y, fs, nperseg=1024)
    _, ref = ss.freqz(b, a, worN=h.frequencies, fs=fs)
    band = h.frequencies < 150
    # 390 averages, coherence ~1: H1 within 2 % of the true response
    np.testing.assert_allclose(np.abs(h.values[band]), np.abs(ref[band]), rtol=0.02)
    assert np.all(h.coherence[band] > 0.99)
    noisy = y + rng.standard_normal(y.size) * 0.2
    h1 = sp.frf(x, noisy, fs, nperseg=1024)
    h2 = sp.frf(x, noisy, fs, nperseg=1024, estimator="H2")
    hi = (h.frequencies > 120) & (h.frequencies < 300)
    # output noise: H1 stays unbiased (median ratio within 3 %; single bins scatter by
    # sqrt(1 - coh) / sqrt(2 K coh), up to 20 % here), H2 = Gyy/Gyx is too high
    assert np.median(np.abs(h1.values[hi]) / np.abs(ref[hi])) == pytest.approx(1.0, abs=0.03)
    assert np.median(np.abs(h2.values[hi]) / np.abs(ref[hi])) > 1.2
    assert np.median(h1.coherence[hi]) < 0.9
    df = h1.to_frame()
    assert list(df.columns) == ["magnitude", "phase_rad", "coherence"]
    with pytest.raises(ParameterError, match="estimator"):
        sp.frf(x, y, fs, estimator="H3")
    with pytest.raises(ParameterError, match="must match"):
        sp.frf(x, y[:-1], fs)
    # scipy's bare ValueErrors (no VibelabError: a traceback from the CLI) named here
    with pytest.raises(ParameterError, match="noverlap must be"):
        sp.frf(x, y, fs, nperseg=100, noverlap=200)
    with pytest.raises(ParameterError, match="detrend must be"):
        sp.frf(x, y, fs, detrend="cubic")
    with pytest.raises(ParameterError, match="detrend must be"):
        sp.spectrogram(x, fs, detrend="cubic")


# ----------------------------------------------------------------- peaks: modes
def free_decay(modes, fs, duration, snr_db, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * fs)) / fs
    x = np.zeros_like(t)
    for f, z, a in modes:
        wn = 2 * np.pi * f
        x += a * np.exp(-z * wn * t) * np.sin(wn * math.sqrt(1 - z * z) * t)
    noise = rng.standard_normal(t.size) * np.sqrt(np.mean(x**2)) / 10 ** (snr_db / 20)
    return x + noise


def noise_driven(modes, fs, duration, snr_db, seed):
    rng = np.random.default_rng(seed)
    n = int(duration * fs)
    u = rng.standard_normal(n)
    y = np.zeros(n)
    for f, z, a in modes:
        wn = 2 * np.pi * f
        # zero-order hold keeps the poles exactly (z = exp(s T)), so f and zeta are exact
        b, den, _ = ss.cont2discrete(([a * wn**2], [1, 2 * z * wn, wn**2]), 1 / fs, method="zoh")
        y += ss.lfilter(b.ravel(), den, u)
    return y + rng.standard_normal(n) * y.std() / 10 ** (snr_db / 20)


def check_modes(peaks, modes):
    assert len(peaks) == len(modes), [(p.frequency_hz, p.damping_ratio) for p in peaks]
    for f, z, _ in modes:
        p = min(peaks, key=lambda p: abs(p.frequency_hz - f))
        # required: frequencies within 0.5 %, damping within 15 %
        assert p.frequency_hz == pytest.approx(f, rel=0.005)
        assert p.damping_ratio is not None
        assert p.damping_ratio == pytest.approx(z, rel=0.15)


@pytest.mark.parametrize("seed", [11, 12])
def test_free_decay_modes_frequencies_and_damping_at_20_db(seed):
    # three well separated modes, zeta 0.005 .. 0.05; amplitudes make the spectral peaks
    # of similar height (a ~ zeta f); 20 dB SNR over the whole record. The 6 s record
    # lets the slowest mode decay to 1e-8, so a boxcar window does not truncate it,
    # and its resolution (1/6 Hz) puts 6 bins in the narrowest half-power band (1 Hz).
    modes = [(100.0, 0.005, 1.0), (300.0, 0.02, 3.0), (700.0, 0.05, 8.0)]
    fs = 4000.0
    x = free_decay(modes, fs, 6.0, 20.0, seed=seed)
    spec = sp.amplitude_spectrum(x, fs, window="boxcar", nfft=2**17, detrend=None)
    peaks = sp.find_peaks(spec, sp.PeakCriteria(fmin=20, fmax=1500))
    check_modes(peaks, modes)


def test_noise_driven_modes_from_welch_psd_at_20_db():
    # resolution 0.1 Hz puts 6 bins in the narrowest half-power band (0.6 Hz);
    # 1000 s gives ~190 equivalent averages (per-bin scatter ~7 %).
    modes = [(60.0, 0.005, 1.0), (125.0, 0.02, 1.0), (205.0, 0.05, 1.0)]
    fs = 1000.0
    y = noise_driven(modes, fs, 1000.0, 20.0, seed=0)
    psd = sp.welch_psd(y, fs, resolution_hz=0.1)
    peaks = sp.find_peaks(psd, sp.PeakCriteria(fmin=10, fmax=450))
    check_modes(peaks, modes)
    # half power of a PSD is peak/2: the same data in amplitude (sqrt) must agree
    amp = sp.peaks_from_arrays(psd.frequencies, np.sqrt(psd.values),
                               sp.PeakCriteria(fmin=10, fmax=450), power=False,
                               resolution_hz=psd.resolution,
                               averages=psd.parameters["averages"],
                               kernel_var_bins2=psd.parameters["kernel_variance_bins2"])[0]
    for p, q in zip(sorted(peaks, key=lambda p: p.frequency_hz),
                    sorted(amp, key=lambda p: p.frequency_hz), strict=True):
        assert q.damping_ratio == pytest.approx(p.damping_ratio, rel=1e-9)


def test_peaks_strongest_first_and_n_peaks():
    fs, n = 1000.0, 8000
    x = tone(50.0, 1.0, fs, n) + tone(130.0, 3.0, fs, n) + tone(310.0, 2.0, fs, n)
    peaks = sp.find_peaks(sp.amplitude_spectrum(x, fs))
    assert [round(p.frequency_hz) for p in peaks] == [130, 310, 50]
    assert len(sp.find_peaks(sp.amplitude_spectrum(x, fs), n_peaks=2)) == 2
    # the 50 Hz tone is within 100 Hz of the stronger 130 Hz one: dropped
    sep = sp.find_peaks(sp.amplitude_spectrum(x, fs), sp.PeakCriteria(min_separation_hz=100.0))
    assert [round(p.frequency_hz) for p in sep] == [130, 310]


def test_tone_damping_is_none_because_not_resolved():
    x = tone(100.0, 1.0, 1000.0, 4000)
    p = sp.find_peaks(sp.amplitude_spectrum(x, 1000.0), n_peaks=1)[0]
    # a pure tone's width is the window's (~1.4 bins), below 4 resolutions
    assert p.damping_ratio is None and p.bandwidth_hz is None


@pytest.mark.parametrize("seed", range(5))
def test_white_noise_gives_no_modes(seed):
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(20_000)
    # the default thresholds aim at 1 % false peaks per spectrum; 5 seeds x 2 spectra
    assert len(sp.find_peaks(sp.amplitude_spectrum(x, 1000.0))) == 0
    assert len(sp.find_peaks(sp.welch_psd(x, 1000.0, nperseg=1000))) == 0


def test_snr_threshold_closed_form_for_one_average():
    # K = 1: exponential power; P(X > x) = exp(-x); median ln 2
    n, pfa = 1000, 0.01
    x = -math.log(pfa / n)
    assert sp.snr_threshold_db(n, 1.0, pfa) == pytest.approx(10 * math.log10(x / math.log(2)))


def test_peak_search_errors():
    s = sp.amplitude_spectrum(tone(100.0, 1.0, 1000.0, 1000), 1000.0)
    with pytest.raises(ParameterError, match="fewer than 3 bins"):
        sp.find_peaks(s, sp.PeakCriteria(fmin=100.0, fmax=100.5))
    with pytest.raises(ParameterError, match="needs a Spectrum"):
        sp.find_peaks(np.zeros(10))
    with pytest.raises(ParameterError, match="spectrogram"):
        sp.find_peaks(sp.spectrogram(np.random.default_rng(0).standard_normal(4000), 1000.0))
    with pytest.raises(ParameterError, match="same length"):
        sp.peaks_from_arrays(np.arange(10.0), np.ones(9), power=True)
    with pytest.raises(ParameterError, match="at least 3"):
        sp.peaks_from_arrays(np.arange(2.0), np.ones(2), power=True)
    with pytest.raises(ParameterError, match="interpolation"):
        sp.PeakCriteria(interpolation="cubic")
    with pytest.raises(ParameterError, match="damping_method"):
        sp.PeakCriteria(damping_method="circle")
    with pytest.raises(ParameterError, match="n_peaks"):
        sp.find_peaks(s, n_peaks=0)


# ----------------------------------------------------------------- excitation lines
def test_drive_lines_are_left_out_of_the_modes():
    fs, n = 4000.0, 40_000
    speed = 2 * np.pi * 2.0  # 2 rev/s: full-step 400 Hz, electrical 100 Hz
    rng = np.random.default_rng(7)
    x = (tone(400.0, 2.0, fs, n) + tone(100.0, 1.0, fs, n) + tone(733.0, 1.5, fs, n)
         + 0.01 * rng.standard_normal(n))
    spec = sp.amplitude_spectrum(x, fs)
    peaks = sp.find_peaks(spec, sp.PeakCriteria(exclude=excitation_lines(speed)))
    assert [round(p.frequency_hz) for p in peaks] == [733]
    assert sorted(p.label for p in peaks.excluded) == ["electrical", "full-step"]
    df = peaks.to_frame(include_excluded=True)
    assert df["excluded"].sum() == 2
    plain = sp.find_peaks(spec, sp.PeakCriteria(exclude=[400.0]))
    assert sorted(round(p.frequency_hz) for p in plain) == [100, 733]


# ----------------------------------------------------------------- order analysis
def run_up(fs=5000.0, duration=20.0, n0=2.0, n1=40.0, counts=2400, seed=1):
    t = np.arange(int(duration * fs)) / fs
    rev = n0 * t + 0.5 * (n1 - n0) / duration * t**2
    theta = 2 * np.pi * rev
    q = 2 * np.pi / counts
    angle = np.floor(theta / q) * q  # quantised encoder as tachometer
    rng = np.random.default_rng(seed)
    x = (1.0 * np.sin(theta) + 0.5 * np.sin(3 * theta + 0.3)
         + 0.01 * rng.standard_normal(t.size))
    speed = lambda tt: 2 * np.pi * (n0 + (n1 - n0) / duration * tt)  # noqa: E731
    return x, angle, fs, speed


def test_order_analysis_recovers_order_amplitudes_and_speed():
    x, angle, fs, speed = run_up()
    r = sp.order_analysis(x, angle, fs, orders=(1, 2, 3), channel="accel", unit="m/s^2")
    # block speed is the mean over 8 revolutions of a linear ramp: equals the speed at
    # the block's centre time to 2nd order; 0.1 %
    np.testing.assert_allclose(r.speed, speed(r.time), rtol=1e-3)
    # computed order tracking with a cubic spline: 1 % on the amplitudes
    np.testing.assert_allclose(r.amplitudes[:, 0], 1.0, rtol=0.01)
    np.testing.assert_allclose(r.amplitudes[:, 2], 0.5, rtol=0.01)
    assert np.all(r.amplitudes[:, 1] < 0.01)
    # overall RMS of 1 sin + 0.5 sin: sqrt(1.25 / 2); 1 %
    np.testing.assert_allclose(r.overall, math.sqrt(1.25 / 2), rtol=0.01)
    df = r.to_frame()
    assert list(df.columns) == ["time_s", "speed_rad_s", "overall", "order_1", "order_2",
                                "order_3"]
    assert r.order_axis[8] == 1.0


def test_order_analysis_runs_backwards_and_rejects_bad_orders():
    x, angle, fs, _ = run_up(duration=8.0, n1=20.0)
    r = sp.order_analysis(x, -angle, fs, orders=(1,))
    assert np.all(r.speed < 0)
    np.testing.assert_allclose(r.amplitudes[:, 0], 1.0, rtol=0.01)
    with pytest.raises(ParameterError, match="multiples of 1/revs_per_block"):
        sp.order_analysis(x, angle, fs, orders=(1.3,))
    with pytest.raises(ParameterError, match="must match"):
        sp.order_analysis(x, angle[:-1], fs)
    with pytest.raises(ParameterError, match="a block needs"):
        sp.order_analysis(x[:5000], angle[:5000], fs, revs_per_block=64)
    with pytest.raises(ParameterError, match="overlap"):
        sp.order_analysis(x, angle, fs, overlap=1.0)
    with pytest.raises(ParameterError, match="samples_per_rev"):
        sp.order_analysis(x, angle, fs, orders=(3,), samples_per_rev=4)
    with pytest.raises(ParameterError, match="min_speed"):
        sp.order_analysis(x, angle, fs, min_speed=-1.0)
    with pytest.raises(ParameterError, match="no block reaches"):
        sp.order_analysis(x, angle, fs, min_speed=1e6)


# ----------------------------------------------------------------- result objects
def test_results_plot_and_frame(tmp_path):
    fs = 1000.0
    x = tone(100.0, 1.0, fs, 4000)
    s = sp.amplitude_spectrum(x, fs, channel="accel_bearing_y", unit="m/s^2")
    df = s.to_frame()
    assert df.index.name == "frequency_hz" and df.attrs["scaling"] == "peak"
    assert df.attrs["unit"] == "m/s^2"
    for obj in (s, sp.welch_psd(x, fs), sp.spectrogram(x, fs),
                sp.find_peaks(s), excitation_lines(10.0)):
        ax = obj.plot()
        assert ax is not None
    ax = s.plot(db=True)
    ax.figure.savefig(tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 0
    xo, angle, fso, _ = run_up(duration=8.0, n1=20.0)
    assert sp.order_analysis(xo, angle, fso).plot() is not None
    assert sp.frf(x, x, fs).plot() is not None
    with pytest.raises(ValueError, match="read-only"):
        s.values[0] = 1.0


finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=40, deadline=None)
@given(st.lists(finite, min_size=16, max_size=400))
def test_spectra_and_peaks_are_finite_for_finite_input(values):
    x = np.array(values)
    for spec in (sp.amplitude_spectrum(x, 100.0), sp.welch_psd(x, 100.0, nperseg=16)):
        assert np.all(np.isfinite(spec.values))
        for p in sp.find_peaks(spec):
            assert math.isfinite(p.frequency_hz) and math.isfinite(p.amplitude)
            assert p.damping_ratio is None or p.damping_ratio > 0


@settings(max_examples=40, deadline=None)
@given(st.floats(-0.5, 0.5), st.floats(0.01, 100.0), st.floats(0, 2 * math.pi))
def test_hann_interpolation_anywhere_between_bins(offset, amp, phase):
    fs, n = 1000.0, 4000
    f = (500 + offset) * fs / n  # bin 500 + offset
    s = sp.amplitude_spectrum(tone(f, amp, fs, n, phase), fs)
    p = sp.find_peaks(s, n_peaks=1)[0]
    # Grandke's estimator is exact for one sine up to the other lobe's leakage (~1e-5
    # at bin 500): 1e-3 bin, 1e-4 relative amplitude
    assert p.frequency_hz == pytest.approx(f, abs=1e-3 * s.resolution)
    assert p.amplitude == pytest.approx(amp, rel=1e-4)


@settings(max_examples=30, deadline=None)
@given(st.floats(-0.5, 0.5), st.floats(0.01, 100.0), st.floats(0, 2 * math.pi))
def test_boxcar_interpolation_anywhere_between_bins(offset, amp, phase):
    # the parabola on log power was biased by up to 0.17 bin and -2.7 dB for a sine
    # under a boxcar; Grandke's rectangular estimator is exact up to the image lobe at
    # -f, whose 1/f sidelobe is ~1/(2 pi 500) = 3e-4 of the peak at bin 500: 2e-3 bin
    # and 0.2 % amplitude
    fs, n = 1000.0, 4000
    f = (500 + offset) * fs / n
    s = sp.amplitude_spectrum(tone(f, amp, fs, n, phase), fs, window="boxcar")
    p = sp.find_peaks(s, n_peaks=1)[0]
    assert p.frequency_hz == pytest.approx(f, abs=2e-3 * s.resolution)
    assert p.amplitude == pytest.approx(amp, rel=2e-3)


@pytest.mark.parametrize("n", [2, 3, 8, 1001, 4096, 100_003])
def test_amplitude_spectrum_hann_is_scipys_window_to_the_bit(n):
    # vibelab builds the Hann window in one cosine pass; the reference is the plain
    # recipe with scipy's window: the same floats, so no tolerance
    from scipy.signal import get_window

    x = np.random.default_rng(n).standard_normal(n)
    spec = sp.amplitude_spectrum(x, 1000.0)
    w = get_window("hann", n)
    ref = np.abs(np.fft.rfft((x - x.mean()) * w)) / w.sum()
    ref[1 : (n + 1) // 2] *= 2.0
    assert np.array_equal(spec.magnitude, ref)
    assert spec.parameters["enbw_bins"] == n * np.sum(w**2) / np.sum(w) ** 2
    assert spec.parameters["coherent_gain"] == w.sum() / n
