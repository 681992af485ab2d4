"""Analysis the ``spectrum`` command did itself, now in the library: a stored spectrum
(:func:`vibelab.spectral.stored_spectrum`), g <-> m/s^2
(:func:`vibelab.signal.convert_acceleration`) and the peaks of a free decay
(:func:`vibelab.modal.decay.free_decay_peaks`)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from test_cli_signal import write_lvm

from vibelab import Recording, io
from vibelab.errors import ChannelError, ParameterError
from vibelab.modal.decay import free_decay_peaks
from vibelab.signal import convert_acceleration
from vibelab.spectral import Peak, Spectrum, amplitude_spectrum, find_peaks, stored_spectrum


# --------------------------------------------------------------------------- stored spectrum
def _fft_lvm(tmp_path, df=0.25, n=400, x_dimension="Frequency"):
    """An LVM whose X axis is frequency: bin k holds k + 1."""
    mag = np.arange(1.0, n + 1.0)
    path = write_lvm(tmp_path / "fft.lvm", [mag], ["acc"], ["g"], df)
    path.write_text(path.read_text(encoding="utf-8").replace(
        "X_Dimension\tTime", f"X_Dimension\t{x_dimension}"), encoding="utf-8")
    return path, mag


def test_stored_spectrum_bins_are_x0_plus_k_delta_x(tmp_path):
    path, mag = _fft_lvm(tmp_path)
    rec = io.read(path)
    spec = stored_spectrum(rec, "acc")
    assert isinstance(spec, Spectrum)
    # the bins are k * Delta_X (X0 = 0 in the file) to the float64 rounding of 1 / fs
    np.testing.assert_allclose(spec.frequencies, 0.25 * np.arange(400), rtol=1e-12, atol=1e-12)
    # the values as written (6 decimals, whole numbers here), g to m/s^2 by the reader
    np.testing.assert_allclose(spec.magnitude, mag * 9.80665, rtol=1e-15)
    assert (spec.kind, spec.scaling, spec.window, spec.unit, spec.channel) == (
        "amplitude", "peak", "stored", "m/s^2", "acc")
    assert spec.resolution == pytest.approx(0.25, rel=1e-12)
    assert spec.parameters["fs"] == pytest.approx(2 * 0.25 * 399, rel=1e-12)


def test_stored_spectrum_takes_the_start_bin_and_given_values():
    # a Recording made by hand: X0 = 10 Hz (t0), Delta_X = 0.5 Hz (1 / fs)
    rec = Recording(np.arange(5.0)[:, None], 2.0, ("a",), ("g",), t0=10.0,
                    meta={"x_dimension": "frequency"})
    spec = stored_spectrum(rec, "a", values=-3.0 * np.arange(5.0), unit="m/s^2")
    np.testing.assert_array_equal(spec.frequencies, [10.0, 10.5, 11.0, 11.5, 12.0])
    np.testing.assert_array_equal(spec.magnitude, [0.0, 3.0, 6.0, 9.0, 12.0])
    assert spec.unit == "m/s^2"


def test_stored_spectrum_is_none_for_a_time_series_and_x_unit_overrides(tmp_path):
    path, _ = _fft_lvm(tmp_path, x_dimension="Time")
    rec = io.read(path)
    assert stored_spectrum(rec, "acc") is None
    assert stored_spectrum(rec, "acc", "Hz") is not None
    (tmp_path / "f").mkdir()
    spath, _ = _fft_lvm(tmp_path / "f", x_dimension="Frequency")
    assert stored_spectrum(io.read(spath), "acc", "s") is None


def test_stored_spectrum_refuses_an_unknown_x_unit():
    rec = Recording(np.zeros((4, 1)), 1.0, ("a",), ("g",))
    with pytest.raises(ParameterError, match="x_unit must be None, 'Hz' or 's'"):
        stored_spectrum(rec, "a", "kHz")


# --------------------------------------------------------------------------- g <-> m/s^2
def test_convert_acceleration_uses_standard_gravity():
    # g_n = 9.80665 m/s^2 exactly (CGPM 1901): 2 g is 19.6133 m/s^2
    x, unit = convert_acceleration(np.array([2.0, -0.5]), "g", "m/s^2")
    assert unit == "m/s^2"
    np.testing.assert_allclose(x, [19.6133, -4.903325], rtol=1e-15)
    y, unit = convert_acceleration(x, "m/s^2", "g")
    assert unit == "g"
    np.testing.assert_allclose(y, [2.0, -0.5], rtol=1e-15)


def test_convert_acceleration_leaves_the_same_unit_alone():
    x = np.array([1.0, 2.0])
    assert convert_acceleration(x, "V", None)[0] is x
    assert convert_acceleration(x, "g", "g") == (x, "g")


@pytest.mark.parametrize("unit, to", [("V", "g"), ("m/s", "m/s^2"), ("g", "V")])
def test_convert_acceleration_refuses_what_is_not_an_acceleration(unit, to):
    with pytest.raises(ChannelError, match=re.escape(
            f"channel 'acc' is in '{unit}'; converting it to '{to}' needs both units to be "
            "accelerations (m/s^2 or g)")):
        convert_acceleration(np.ones(3), unit, to, channel="acc")


# --------------------------------------------------------------------------- free decay
FS = 2000.0
MODES = ((37.0, 0.015, 3.0), (121.0, 0.03, 1.5))  # f_n [Hz], zeta [1], amplitude


def _decay(n=4000, noise=1e-3):
    t = np.arange(n) / FS
    x = np.zeros(n)
    for f, z, a in MODES:
        wn = 2 * np.pi * f
        x += a * np.exp(-z * wn * t) * np.sin(wn * np.sqrt(1 - z * z) * t)
    return x + noise * np.random.default_rng(1).standard_normal(n)


def test_free_decay_peaks_give_the_modes_of_a_synthetic_ring_down():
    x = _decay()
    spec = amplitude_spectrum(x, FS)
    found = free_decay_peaks(x, FS, spec, list(find_peaks(spec)))
    fitted = [p for p in found if p.label == "free decay"]
    assert len(fitted) == 2
    for p, (f, z, _) in zip(sorted(fitted, key=lambda p: p.frequency_hz), MODES, strict=True):
        # noise 1e-3 against amplitudes of 1.5-3 (60+ dB): the fit is within 0.1 % in f
        # and 3 % in zeta (the band-pass bias the fit's docstring states is up to ~2 %)
        assert p.frequency_hz == pytest.approx(f, rel=1e-3)
        assert p.damping_ratio == pytest.approx(z, rel=0.03)
        assert p.bandwidth_hz == pytest.approx(2 * p.damping_ratio * p.frequency_hz, rel=1e-12)
        k = int(round(p.frequency_hz / spec.resolution))
        assert p.amplitude == np.max(spec.magnitude[k - 2:k + 3])
    amps = [p.amplitude for p in found]
    assert amps == sorted(amps, reverse=True)


def test_free_decay_peaks_keep_unexplained_peaks_without_damping_and_cut_to_n():
    x = _decay()
    spec = amplitude_spectrum(x, FS)
    far = Peak(600.0, 1e3, 0.01, 12.0, 30.0, 20.0, 2400)  # no mode near 600 Hz
    near = Peak(37.2, 1e3, 0.01, 0.7, 30.0, 20.0, 74)  # within 2 resolutions of 37 Hz
    found = free_decay_peaks(x, FS, spec, [far, near])
    kept = [p for p in found if p.label != "free decay"]
    assert [(p.frequency_hz, p.damping_ratio, p.bandwidth_hz) for p in kept] == [
        (600.0, None, None)]
    assert found[0] is not far and found[0].frequency_hz == 600.0  # strongest first
    assert len(free_decay_peaks(x, FS, spec, [far, near], n_peaks=2)) == 2


def test_free_decay_peaks_are_none_on_a_stationary_record():
    t = np.arange(4000) / FS
    x = np.sin(2 * np.pi * 50.0 * t)
    spec = amplitude_spectrum(x, FS)
    assert free_decay_peaks(x, FS, spec, list(find_peaks(spec))) is None
