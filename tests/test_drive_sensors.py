"""Sensors and DAQ: encoder counts, accelerometer volts, ADC, DAQ clock, raw Recording."""

import math

import numpy as np
import pytest

from vibelab.drive.sensors import (
    DAQ_GROUP,
    SensorModel,
    accelerometer_volts,
    adc_quantise,
    build_recording,
    daq_sample_times,
    encoder_counts,
    recorded_channels,
    sample_at,
)
from vibelab.errors import ParameterError
from vibelab.io.manifests import thesis_rig


def test_encoder_counts_quantise_to_the_thesis_resolution():
    # 600 PPR in X4: 2400 counts/rev, a resolution of 2 pi / 2400 = 0.00262 rad (thesis 4.1.4)
    q = 2 * math.pi / 2400
    assert q == pytest.approx(0.00262, abs=5e-6)
    angle = np.array([0.0, 0.4 * q, 0.999 * q, q, 2 * math.pi, -0.5 * q, -q])
    np.testing.assert_array_equal(encoder_counts(angle, 2400), [0, 0, 0, 1, 2400, -1, -1])
    assert encoder_counts(0.0, 2400, offset_counts=7) == 7
    with pytest.raises(ParameterError, match="counts_per_rev"):
        encoder_counts(0.0, 0)
    # the reading never differs from the angle by more than one count, and lags it
    x = np.linspace(-10, 10, 10001)
    err = x - encoder_counts(x, 2400) * q
    assert np.all((err >= -1e-9 * q) & (err < q))


def test_accelerometer_volts_use_the_sensitivity_and_noise():
    g = 9.80665
    assert accelerometer_volts(g, 0.00977) == pytest.approx(0.00977)
    rng = np.random.default_rng(0)
    v = accelerometer_volts(np.zeros(20000), 0.00977, noise_v_rms=1e-3, rng=rng)
    # standard error of an RMS estimate from 20000 samples is 1/sqrt(2 * 20000) = 0.5 %
    assert np.std(v) == pytest.approx(1e-3, rel=0.02)
    with pytest.raises(ParameterError, match="random generator"):
        accelerometer_volts([0.0], 0.00977, noise_v_rms=1e-3)
    with pytest.raises(ParameterError, match="sensitivity_v_per_g"):
        accelerometer_volts([0.0], 0.0)


def test_adc_quantise_uses_the_daqmx_scale_and_clips():
    lsb = 10.0 / 32767  # DAQmx linear scale slope for +/-10 V, 16 bit (npTDMS raw1.tdms)
    v = np.linspace(-9.9, 9.9, 100001)
    q = adc_quantise(v, 10.0, 16)
    codes = q / lsb
    np.testing.assert_allclose(codes, np.round(codes), atol=1e-6)
    assert np.max(np.abs(q - v)) <= lsb / 2 + 1e-12
    np.testing.assert_allclose(adc_quantise([20.0, -20.0], 10.0, 16), [10.0, -32768 * lsb])
    with pytest.raises(ParameterError, match="range_v"):
        adc_quantise([0.0], 0.0, 16)


def test_daq_sample_times_exact_grid_and_losses():
    t = daq_sample_times(1000, 1000.0)
    np.testing.assert_array_equal(t, np.arange(1000) / 1000.0)
    # throughput limit: 333 of every 1000 samples survive at 1 kHz with a 333 Hz logger
    kept = daq_sample_times(3000, 1000.0, SensorModel(throughput_limit_hz=333.0))
    assert kept.size == 999
    assert daq_sample_times(300, 166.7, SensorModel(throughput_limit_hz=333.0)).size == 300
    rng = np.random.default_rng(1)
    dropped = daq_sample_times(100000, 1000.0, SensorModel(drop_fraction=0.1), rng=rng)
    # binomial: sd of the kept count is sqrt(1e5 * 0.1 * 0.9) = 95, so +/- 500 is 5 sd
    assert abs(dropped.size - 90000) < 500
    jit = daq_sample_times(10000, 1000.0, SensorModel(jitter_rms_s=1e-4),
                           rng=np.random.default_rng(2))
    dev = jit - np.arange(10000) / 1000.0
    # the jitter is clipped to +/- 0.45 / fs (0.45 ms) so the samples keep their order
    assert np.all(np.diff(jit) > 0) and np.max(np.abs(dev)) <= 0.45e-3
    # the clip sits at 4.5 sigma (removes < 1e-4 of the variance); the standard error of
    # an RMS from 10000 samples is 1/sqrt(2e4) = 0.7 %, so 5 % is 7 standard errors
    assert np.std(dev) == pytest.approx(1e-4, rel=0.05)
    with pytest.raises(ParameterError, match="random generator"):
        daq_sample_times(10, 1000.0, SensorModel(jitter_rms_s=1e-4))
    with pytest.raises(ParameterError, match="fs must be > 0"):
        daq_sample_times(10, 0.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"drop_fraction": 1.0}, "below 1"),
        ({"jitter_rms_s": -1.0}, "jitter_rms_s"),
        ({"throughput_limit_hz": 0.0}, "throughput_limit_hz"),
    ],
)
def test_sensor_model_errors(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        SensorModel(**kwargs)


def test_sample_at_is_exact_on_the_source_grid():
    ts = np.arange(0, 1, 1e-4)
    xs = np.sin(2 * np.pi * 7 * ts) + 1e-3 * np.cos(ts * 1e4)
    t = np.arange(0, 1, 1e-3)
    np.testing.assert_array_equal(sample_at(ts, xs, t), xs[::10])
    mid = sample_at(ts, xs, ts[:-1] + 5e-5)
    # linear interpolation half-way: the mean of the neighbours, up to the rounding of
    # the fraction (5e-5 / 1e-4 from arange times: ~1e-12 relative)
    np.testing.assert_allclose(mid, 0.5 * (xs[:-1] + xs[1:]), rtol=1e-9, atol=1e-12)


def test_recorded_channels_depend_on_the_system():
    rig = thesis_rig()
    assert set(recorded_channels(rig, "motor")) == {"motor_angle", "accel_bearing_y",
                                                     "command_velocity"}
    assert set(recorded_channels(rig, "motor", has_accel=False)) == {"motor_angle",
                                                                     "command_velocity"}
    assert set(recorded_channels(rig, "drive")) == {
        "motor_angle", "screw_angle", "accel_bearing_y", "command_velocity"}


def test_build_recording_uses_rig_sources_and_raw_units_and_rig_apply_inverts_it():
    rig = thesis_rig()
    fs = 1000.0
    t = np.arange(500) / fs
    truth = {"motor_angle": 3.0 * t, "screw_angle": 2.9 * t, "accel": 9.80665 * np.sin(t * 50)}
    rec = build_recording(rig, "drive", fs, t, truth, np.full(t.size, 3.0),
                          extra={"command_steps": (np.floor(3 * t / (2 * np.pi / 200)), "step")},
                          model=SensorModel.exact(), meta={"file_properties": {"a": 1}},
                          include_truth=True)
    assert rec.channels == ("Motor Encoder", "Screw Encoder", "Dev1/ai0", "Velocity Setpoint",
                            "command_steps", "true_motor_angle", "true_screw_angle",
                            "true_accel")
    assert rec.units[:4] == ("counts", "counts", "V", "rad/s")
    assert rec.meta["group"] == DAQ_GROUP and rec.fs == fs
    np.testing.assert_array_equal(rec["Motor Encoder"], np.floor(3.0 * t * 2400 / (2 * np.pi)
                                                                 + 1e-9))
    # the rig's own conversion (vibelab.rig.Rig.apply) takes the raw channels back to SI
    si = rig.apply(rec.select(["Motor Encoder", "Dev1/ai0", "Velocity Setpoint"]))
    assert si.channels == ("motor_angle", "accel_bearing_y", "command_velocity")
    q = 2 * np.pi / 2400
    err = truth["motor_angle"] - si["motor_angle"]
    assert np.all((err > -1e-9) & (err < q))  # within one count, lagging
    # one ADC code of +/-10 V at 9.77 mV/g is 0.0313 g = 0.307 m/s^2; half of it is the bound
    lsb_ms2 = 10 / 32767 / 0.00977 * 9.80665
    assert np.max(np.abs(si["accel_bearing_y"] - truth["accel"])) <= lsb_ms2 / 2 + 1e-9
    np.testing.assert_array_equal(si["command_velocity"], 3.0)
    motor_only = build_recording(rig, "motor", fs, t, {"motor_angle": truth["motor_angle"]},
                                 np.zeros(t.size))
    assert motor_only.channels == ("Motor Encoder", "Velocity Setpoint")
