"""The notebook API: a Recording and a channel name in, names and units out; short reprs.

Every Recording call is checked against the array call it stands for (and that, where
it is cheap, against scipy), so the convenience changes no number.
"""

import importlib
import math
import sys
import warnings

import numpy as np
import pytest
from modal_scenarios import multimode_response, runup_recording, stepped_sweep_recording
from scipy import signal as ss

from vibelab import Recording, io, kinematics, spectral
from vibelab.drive import experiments as ex
from vibelab.errors import ChannelError, ParameterError
from vibelab.identify import analyse_run as identify_run
from vibelab.io import thesis_rig
from vibelab.modal import decay, estimate
from vibelab.modal.predict import drive_modes

FS = 1000.0


@pytest.fixture(scope="module")
def rec():
    """Two accelerometers and a motor torque: modes at known frequencies."""
    force, y = multimode_response(0, fs=FS, duration=30.0)
    return Recording(np.column_stack([y, 0.5 * y + 0.01 * force, force]), FS,
                     ["accel_carriage_x", "accel_bearing_y", "motor_torque"],
                     ["m/s^2", "m/s^2", "N m"], meta={"source": "synthetic"})


# --------------------------------------------------------------------------- spectra
def test_welch_psd_of_a_recording_carries_the_channel_name_and_unit(rec):
    psd = spectral.welch_psd(rec, "accel_bearing_y")
    assert psd.channel == "accel_bearing_y" and psd.unit == "(m/s^2)^2/Hz"
    assert psd.parameters["signal_unit"] == "m/s^2"
    # the same numbers as scipy's Welch of the column (rounding only)
    f, p = ss.welch(rec["accel_bearing_y"], FS, nperseg=psd.parameters["nperseg"])
    np.testing.assert_allclose(psd.values, p, rtol=1e-10)
    np.testing.assert_array_equal(psd.frequencies, f)
    same = spectral.welch_psd(rec, channel="accel_bearing_y")
    np.testing.assert_array_equal(same.values, psd.values)


@pytest.mark.parametrize("fn", [spectral.amplitude_spectrum, spectral.spectrogram])
def test_other_spectra_of_a_recording_equal_the_array_call(rec, fn):
    got = fn(rec, "accel_carriage_x")
    ref = fn(rec["accel_carriage_x"], FS, channel="accel_carriage_x", unit="m/s^2")
    assert (got.channel, got.unit) == ("accel_carriage_x", ref.unit)
    np.testing.assert_array_equal(got.values, ref.values)


def test_envelope_spectrum_and_levels_of_a_recording(rec):
    got = spectral.envelope_spectrum(rec, "accel_bearing_y", (100.0, 300.0))
    assert got.channel == "accel_bearing_y" and got.unit == "m/s^2"
    y = rec["accel_bearing_y"]
    assert spectral.rms(rec, "accel_bearing_y") == pytest.approx(np.std(y), rel=1e-12)
    assert spectral.peak_to_peak(rec, "accel_bearing_y") == np.ptp(y)
    assert spectral.crest_factor(rec, "accel_bearing_y") == pytest.approx(
        np.max(np.abs(y - y.mean())) / np.std(y), rel=1e-12)
    assert spectral.band_rms(rec, "accel_bearing_y", (0.0, FS / 2)) == pytest.approx(
        spectral.band_rms(y, FS, (0.0, FS / 2)), rel=1e-12)


def test_frf_of_a_recording_names_input_and_output(rec):
    h = spectral.frf(rec, "motor_torque", "accel_carriage_x")
    assert h.channel == "accel_carriage_x/motor_torque" and h.unit == "(m/s^2)/(N m)"
    ref = spectral.frf(rec["motor_torque"], rec["accel_carriage_x"], FS)
    np.testing.assert_array_equal(h.values, ref.values)
    with pytest.raises(ParameterError, match="frf of arrays needs"):
        spectral.frf(rec["motor_torque"], rec["accel_carriage_x"])


def test_bad_recording_arguments_are_refused_with_the_fix(rec):
    with pytest.raises(ParameterError, match="no sample rate fs was given"):
        spectral.welch_psd(rec["accel_bearing_y"])
    with pytest.raises(ParameterError, match="channel name 'accel_bearing_y' given with an"):
        spectral.welch_psd(rec["accel_bearing_y"], "accel_bearing_y")
    with pytest.raises(ParameterError, match="has its own sample rate"):
        spectral.welch_psd(rec, 1000.0)
    with pytest.raises(ParameterError, match="has 3 channels; name the channel"):
        spectral.welch_psd(rec)
    with pytest.raises(ParameterError, match="unit='g' given for channel"):
        spectral.welch_psd(rec, "accel_bearing_y", unit="g")
    with pytest.raises(ParameterError, match="two channel names given"):
        spectral.welch_psd(rec, "accel_bearing_y", channel="accel_carriage_x")
    with pytest.raises(ChannelError, match="no channel 'accel_x'"):
        spectral.welch_psd(rec, "accel_x")
    with pytest.raises(ParameterError, match="named by a string"):
        spectral.rms(rec, 3)
    with pytest.raises(ParameterError, match="names a channel of a Recording, and x is an"):
        spectral.rms(rec["accel_bearing_y"], "accel_bearing_y")
    with pytest.raises(ParameterError, match="angle='screw_angle' names a channel"):
        spectral.order_analysis(rec["accel_bearing_y"], "screw_angle", FS)
    # a Recording of one channel needs no name
    one = rec.select("accel_bearing_y")
    assert spectral.welch_psd(one).channel == "accel_bearing_y"


def test_order_analysis_of_a_recording():
    r = runup_recording(0, duration=20.0)
    got = spectral.order_analysis(r, "screw_angle", channel="accel_bearing_y")
    ref = spectral.order_analysis(r["accel_bearing_y"], r["screw_angle"], r.fs)
    assert got.channel == "accel_bearing_y" and got.unit == "m/s^2"
    np.testing.assert_array_equal(got.amplitudes, ref.amplitudes)


# --------------------------------------------------------------------------- modal
def test_estimate_modes_of_a_recording_names_the_modes(rec):
    est = estimate.estimate_modes(rec, "accel_carriage_x")
    ref = estimate.estimate_modes(rec["accel_carriage_x"], FS)
    assert est.spectrum.channel == "accel_carriage_x" and est.spectrum.unit == "(m/s^2)^2/Hz"
    assert est.modes and all(m.channel == "accel_carriage_x" for m in est.modes)
    np.testing.assert_array_equal(est.frequencies_hz, ref.frequencies_hz)
    frf = estimate.estimate_modes(rec, "accel_carriage_x", excitation="motor_torque")
    assert frf.spectrum.unit == "(m/s^2)/(N m)" and frf.parameters["source"] == "frf"


def test_runup_and_sweep_of_a_recording_keep_the_channel():
    r = runup_recording(0, duration=30.0)
    got = estimate.runup_resonances(r, "screw_angle", channel="accel_bearing_y")
    ref = estimate.runup_resonances(r["accel_bearing_y"], r["screw_angle"], r.fs)
    assert got.unit == "m/s^2" and got.parameters["channel"] == "accel_bearing_y"
    np.testing.assert_array_equal(got.resonant_velocities_rad_s,
                                  ref.resonant_velocities_rad_s)
    s = stepped_sweep_recording(0)
    sw = estimate.sweep_resonances(s, "screw_angle", channel="accel_bearing_y")
    ref = estimate.sweep_resonances(s["accel_bearing_y"], s["screw_angle"],
                                    s["command_velocity"], s.fs)
    np.testing.assert_array_equal(sw.level, ref.level)
    assert sw.parameters["channel"] == "accel_bearing_y"


def test_free_decay_and_drive_lines_of_a_recording():
    t = np.arange(4000) / 2000.0
    x = np.exp(-2 * math.pi * 0.01 * 80.0 * t) * np.cos(2 * math.pi * 80.0 * t)
    r = Recording(np.column_stack([x, 3.0 * t]), 2000.0, ["accel_x", "motor_angle"],
                  ["m/s^2", "rad"])
    fd = decay.free_decay_modes(r, "accel_x")
    assert fd.spectrum.channel == "accel_x" and fd.modes[0].frequency_hz == pytest.approx(
        80.0, rel=1e-3)  # a noiseless decay: the fit is exact to rounding
    lines = estimate.drive_lines(r, "motor_angle")
    ref = estimate.drive_lines(r["motor_angle"], r.fs)
    np.testing.assert_array_equal(lines.frequencies, ref.frequencies)


# --------------------------------------------------------------------------- reprs
def test_reprs_are_short_tables_not_arrays(rec):
    est = estimate.estimate_modes(rec, "accel_carriage_x")
    text = repr(est)
    assert "array(" not in text and len(text) < 2000, len(text)
    assert text.startswith("ModalEstimate of accel_carriage_x")
    for m in est.modes:  # one row per mode, its frequency to 4 figures
        assert f"{m.frequency_hz:.4g}" in text
    html = est._repr_html_()
    assert "<table>" in html and html.count("<tr>") == 1 + len(est.modes) + len(est.tones)
    r = runup_recording(0, duration=30.0)
    ana = estimate.analyse_run(r)
    objects = [est.spectrum, est.peaks, ana, ana.runup,
               estimate.excitation_lines(50.0),
               spectral.order_analysis(r, "screw_angle", channel="accel_bearing_y"),
               kinematics.velocity(r, "screw_angle"),
               kinematics.velocity(r, "screw_angle").parameters["cutoff_selection"],
               drive_modes(thesis_rig()),
               estimate.modes_vs_position([0.1, 0.2], [est, est])]
    for obj in objects:
        text, html = repr(obj), obj._repr_html_()
        assert "array(" not in text and len(text) < 3000, (type(obj).__name__, len(text))
        assert text.startswith(type(obj).__name__)
        assert html.startswith("<p><b>") and "array(" not in html
    assert "rad/s" in repr(ana.runup) and "accel_bearing_y" in repr(ana)


def test_every_result_takes_its_repr_from_one_mixin():
    """The summary repr has one home, ``_display.Summarised``: every class that uses it
    keeps it (a dataclass declared without ``repr=False`` would put its generated
    ``__repr__`` of every field, arrays in full, in front of it)."""
    import vibelab.identify  # noqa: F401  (registers the result classes)
    from vibelab._display import Summarised

    def subclasses(cls):
        for c in cls.__subclasses__():
            yield c
            yield from subclasses(c)

    found = {c.__qualname__ for c in subclasses(Summarised)}
    assert {"Spectrum", "Peaks", "ModalEstimate", "RunAnalysis", "RunupResult",
            "FreeDecay", "DriveModes", "VelocityEstimate", "CutoffSelection",
            "OrderResult", "ExcitationLines", "ModesVsPosition", "KeyedResult",
            "SystemSummary"} <= found
    for c in subclasses(Summarised):
        assert c.__repr__ is Summarised.__repr__, c
        assert c._repr_html_ is Summarised._repr_html_, c


# --------------------------------------------------------------------------- analyse_run
def test_analyse_run_takes_option_objects_and_warns_on_the_old_keywords():
    r = stepped_sweep_recording(0)
    new = estimate.analyse_run(r, criteria=estimate.ResonanceCriteria(threshold_db=8.0,
                                                                      tolerance=0.2))
    with pytest.warns(DeprecationWarning, match=r"threshold_db=.*removed in vibelab 0\.2"):
        old = estimate.analyse_run(r, threshold_db=8.0, tolerance=0.2)
    assert new.to_dict() == old.to_dict()
    assert new.parameters["threshold_db"] == 8.0 and new.parameters["tolerance"] == 0.2
    band = estimate.analyse_run(r, peak_criteria=estimate.MODE_CRITERIA.__class__(
        fmin=40.0))
    assert all(m.frequency_hz >= 40.0 for m in band.modes)
    with pytest.warns(DeprecationWarning, match="peak_criteria=PeakCriteria"):
        old = estimate.analyse_run(r, fmin=40.0)
    assert old.to_dict() == band.to_dict()
    with pytest.raises(ParameterError, match="given with criteria="):
        estimate.analyse_run(r, None, estimate.ResonanceCriteria(), threshold_db=6.0)
    with pytest.raises(TypeError, match="unexpected keyword"):
        estimate.analyse_run(r, threshold=6.0)
    with pytest.raises(ParameterError, match="rig must be a vibelab.rig.Rig"):
        estimate.analyse_run(r, estimate.ResonanceCriteria())


def test_analyse_run_adds_the_step_order_to_a_ramp_unless_asked_not_to():
    r = runup_recording(0, duration=30.0)
    on = estimate.analyse_run(r)
    off = estimate.analyse_run(r, step_order=False)
    assert 200.0 in on.runup.orders and tuple(off.runup.orders) == (1.0, 2.0)
    with pytest.warns(DeprecationWarning):
        old = estimate.analyse_run(r, orders=(1, 2))
    np.testing.assert_array_equal(old.runup.orders, off.runup.orders)


def test_modal_theory_warns_that_it_goes_in_0_2():
    sys.modules.pop("vibelab.modal.theory", None)
    with pytest.warns(DeprecationWarning, match=r"modal.theory is deprecated .* 0\.2"):
        mod = importlib.import_module("vibelab.modal.theory")
    assert mod.drive_modes is drive_modes
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        importlib.reload(importlib.import_module("vibelab.modal"))  # no warning itself


# --------------------------------------------------------------------------- simulated runs
def test_a_simulated_run_measured_is_what_reading_its_file_gives(tmp_path):
    rig = thesis_rig()
    run = ex.daq_validation(rig, "motor", seed=1, daq_rate_hz=333.3, duration_s=2.0)
    with pytest.raises(ChannelError):  # the raw channels under the rig's source names
        identify_run(run.recording, experiment="daq_validation", system="motor",
                     params=run.params, rig=rig)
    got = identify_run(run.measured(rig), experiment="daq_validation", system="motor",
                       params=run.params, rig=rig)
    read = io.read(run.write(tmp_path / "daq.tdms"), rig=rig)
    ref = identify_run(read, experiment="daq_validation", system="motor",
                       params=run.params, rig=rig)
    assert got.to_dict()["result"] == ref.to_dict()["result"]
    m = run.measured(rig)
    assert m.channels == read.channels and m.units == read.units
    np.testing.assert_allclose(m.data, read.data, rtol=0, atol=0)
    with pytest.raises(ParameterError, match="takes the run's rig"):
        run.measured("data/rig.toml")


def test_the_encoder_resolution_is_kept_after_reading(tmp_path):
    rig = thesis_rig()
    run = ex.daq_validation(rig, "motor", seed=1, daq_rate_hz=333.3, duration_s=2.0)
    read = io.read(run.write(tmp_path / "run.tdms"), rig=rig)
    cpr = rig.channels["motor_angle"].counts_per_rev
    assert read.meta["counts_per_rev"] == {"motor_angle": cpr}
    # written again and read without the rig, the file still says it
    again = io.read(io.write(read, tmp_path / "again.tdms"))
    assert again.meta["counts_per_rev"] == {"motor_angle": cpr}
    v = kinematics.velocity(read, "motor_angle", method="encoder")
    ref = kinematics.velocity(read["motor_angle"], read.fs, "encoder", counts_per_rev=cpr)
    assert v.counts_per_rev == cpr and v.parameters["channel"] == "motor_angle"
    np.testing.assert_array_equal(v.values, ref.values)


# --------------------------------------------------------------------------- plot package
def test_plot_methods_delegate_to_the_plot_package(rec):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from vibelab.plot import modes, spectra, velocity

    est = estimate.estimate_modes(rec, "accel_carriage_x")
    r = runup_recording(0, duration=30.0)
    v = kinematics.velocity(r, "screw_angle")
    pairs = [(est.spectrum.plot, spectra.spectrum_plot, est.spectrum),
             (est.peaks.plot, spectra.peaks_plot, est.peaks),
             (est.plot, modes.modal_estimate_plot, est),
             (v.plot, velocity.velocity_plot, v),
             (v.parameters["cutoff_selection"].plot, velocity.cutoff_plot,
              v.parameters["cutoff_selection"])]
    for method, fn, obj in pairs:
        a, b = Figure().subplots(), Figure().subplots()
        assert method(ax=a) is a and fn(obj, ax=b) is b
        # the same drawing: the same lines with the same data, the same labels
        assert [ln.get_label() for ln in a.lines] == [ln.get_label() for ln in b.lines]
        for la, lb in zip(a.lines, b.lines, strict=True):
            np.testing.assert_array_equal(la.get_xydata(), lb.get_xydata())
        assert [t.get_text() for t in a.texts] == [t.get_text() for t in b.texts]
    fig = estimate.analyse_run(r).figure()
    assert len(fig.axes) == 2  # spectra with modes, level against speed


# --------------------------------------------------------------------------- arrays with axis=
@pytest.mark.parametrize("fn", [spectral.welch_psd, spectral.amplitude_spectrum,
                                spectral.spectrogram])
def test_arrays_with_axis_give_one_named_spectrum_per_channel(rec, fn):
    out = fn(rec.data, rec.fs, axis=0, channel=rec.channels, unit=rec.units)
    assert isinstance(out, tuple) and len(out) == 3
    for spec, name in zip(out, rec.channels, strict=True):
        ref = fn(rec, name)  # the channel on its own
        assert (spec.channel, spec.unit) == (ref.channel, ref.unit)
        np.testing.assert_array_equal(spec.values, ref.values)
    # the transposed array along axis 1 (or -1) is the same; one name gets an index
    tr = fn(rec.data.T, rec.fs, axis=-1, channel="acc", unit="m/s^2")
    assert [s.channel for s in tr] == ["acc[0]", "acc[1]", "acc[2]"]
    np.testing.assert_array_equal(tr[1].values, out[1].values)


def test_envelope_with_axis_and_its_errors(rec):
    out = spectral.envelope_spectrum(rec.data[:, :2], FS, (100.0, 300.0), axis=0,
                                     channel=["x", "y"], unit="m/s^2")
    ref = spectral.envelope_spectrum(rec.data[:, 1], FS, (100.0, 300.0))
    np.testing.assert_array_equal(out[1].values, ref.values)
    with pytest.raises(ParameterError, match="2 channels for 3 channels along axis 0"):
        spectral.welch_psd(rec.data, FS, axis=0, channel=["a", "b"])
    with pytest.raises(ParameterError, match="axis 2 is out of range"):
        spectral.welch_psd(rec.data, FS, axis=2)
    with pytest.raises(ParameterError, match="axis= is for arrays"):
        spectral.welch_psd(rec, axis=0)
    with pytest.raises(ParameterError, match="single number"):
        spectral.welch_psd(3.0, FS, axis=0)


def test_summary_cuts_long_cells_and_counts_the_rows_left_out():
    from vibelab._display import Summary, fmt

    s = Summary("T", [("n", 3)], ("a", "note"), [(1.23456789, "x" * 60)] * 15, max_rows=12)
    text = s.text()
    assert text.splitlines()[0] == "T (n 3)"
    assert ("x" * 37 + "...") in text and "x" * 41 not in text
    assert text.splitlines()[-1].strip() == "... 3 more" and "1.235" in text
    assert "x" * 60 in s.html() and s.html().count("<tr>") == 1 + 12
    assert (fmt(None), fmt(float("nan")), fmt(True), fmt(7), fmt(0.000123456)) == (
        "-", "-", "True", "7", "0.0001235")
