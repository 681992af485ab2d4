"""DAQ timing, displacement and velocity validation, and the vibration sweep, round trips."""

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

from vibelab.drive import experiments as ex
from vibelab.drive.firmware import achieved_velocity
from vibelab.errors import ParameterError
from vibelab.identify import analyse_run
from vibelab.identify.validation import (
    displacement_bands,
    largest_clean_rate,
    steady_window,
    velocity_shortfall_fit,
)
from vibelab.io import read_all, thesis_rig
from vibelab.recording import Recording

ALPHA = 2 * math.pi / 200
RIG = thesis_rig()


def _analyse(run, tmp_path, name, **kw):
    return analyse_run(read_all(run.write(tmp_path / name), rig=RIG), experiment=None,
                       system=None, rig=RIG, **kw)


def test_daq_validation_clean_and_fast_files(tmp_path):
    out = []
    for fs in (333.3, 1000.0):
        run = ex.daq_validation(RIG, "motor", seed=1, daq_rate_hz=fs, duration_s=2.0)
        out.append(_analyse(run, tmp_path, f"daq{fs}.tdms").to_dict())
    slow, fast = (o["result"] for o in out)
    assert slow["clean"] and not fast["clean"]
    # the logger keeps 500 of the 1000 samples a second it claims: the file runs twice
    # as fast, intervals look halved (-50 %), to two samples of the step's placement
    assert fast["timing_error_percent"] == pytest.approx(-50.0, abs=100 * 2 / 1000 / 0.5)
    assert abs(slow["measured_interval_s"] - 0.5) <= 2 / 333.3
    assert largest_clean_rate(out) == 333.3
    assert largest_clean_rate([]) is None


def test_daq_validation_needs_the_interval():
    rec = Recording(np.zeros((100, 1)), 100.0, ["motor_angle"], ["rad"])
    with pytest.raises(ParameterError, match="needs the parameter step_interval_s"):
        analyse_run(rec, experiment="daq_validation", system="motor", params={})
    with pytest.raises(ParameterError, match="shows no step"):
        analyse_run(rec, experiment="daq_validation", system="motor",
                    params={"step_interval_s": 0.2})


@pytest.mark.parametrize("v, outcome", [(1.0, "perfect"), (45.0, "fails")])
def test_displacement_validation_against_the_true_angle(v, outcome, tmp_path):
    run = ex.displacement_validation(RIG, "motor", seed=2, velocity_rad_s=v, steps=40)
    r = _analyse(run, tmp_path, "d.tdms").result
    true_err = (run.truth["motor_angle"][-1] - 40 * ALPHA) / ALPHA
    # the encoder reads the true angle to a count (2.6 mrad = 0.08 full step) and the
    # rotor has settled by the end of the 0.5 s settle
    assert r["error_steps"] == pytest.approx(true_err, abs=0.1)
    assert r["outcome"] == outcome
    assert r["velocity_rad_s"] == v


def test_displacement_bands_rule():
    b = displacement_bands([1, 10, 20, 25, 30, 40], ["perfect", "perfect", "perfect", "fails",
                                                     "perfect", "fails"])
    assert b["perfect_below_rad_s"] == 20 and b["fails_above_rad_s"] == 40
    assert b["unreliable_rad_s"] == [20, 40]
    assert displacement_bands([1, 2], ["perfect", "perfect"])["fails_above_rad_s"] is None
    assert displacement_bands([1, 2], ["fails", "fails"])["perfect_below_rad_s"] is None
    assert displacement_bands([], [])["rule"] == "no runs"


@pytest.mark.parametrize("v", [10.0, 30.0])
def test_velocity_validation_against_the_firmware_timing(v, tmp_path):
    run = ex.velocity_validation(RIG, "motor", seed=3, velocity_rad_s=v, hold_s=0.6)
    a = _analyse(run, tmp_path, "v.tdms")
    r = a.result
    t0, t1 = r["window_s"]
    # the window is steady: it starts after the ramp's end
    assert t0 > 0.05 + v / 200.0
    # measured = the rate the firmware's timing realises (18 us overhead, 4 us timer:
    # firmware.achieved_velocity, computed on its own). The mean over the window errs by
    # one encoder count plus the swing of the rotor's true lag behind the pulses at the
    # window's ends (it rings about its load angle), over the window's length
    tt = np.asarray(run.truth["t"])
    sel = (tt >= t0) & (tt <= t1)
    lag = np.asarray(run.truth["commanded_angle"])[sel] - np.asarray(run.truth["motor_angle"])[sel]
    tol = (2 * math.pi / 2400 + np.ptp(lag)) / (t1 - t0)
    assert r["measured_velocity_rad_s"] == pytest.approx(float(achieved_velocity(v, ALPHA)),
                                                         abs=tol)
    assert r["shortfall_rad_s"] == pytest.approx(v - r["measured_velocity_rad_s"])


def test_a_stalled_velocity_validation_is_not_in_step_and_left_out_of_the_fit(tmp_path):
    """40 rad/s is above this rig's stall (37 rad/s): the rotor vibrates about a low mean.
    Its shortfall measures the stall, not the firmware, so the system summary's fit must
    not bend to it (it did: a cubic through 40 rad/s of 'shortfall')."""
    from vibelab.identify import summarise_system

    dicts = []
    for i, v in enumerate((5.0, 10.0, 20.0, 30.0, 40.0)):
        run = ex.velocity_validation(RIG, "motor", seed=3, velocity_rad_s=v, hold_s=0.6)
        dicts.append(_analyse(run, tmp_path, f"v{i}.tdms").to_dict())
    stalled = dicts[-1]
    assert stalled["result"]["in_step"] is False and stalled["warnings"]
    assert all(d["result"]["in_step"] for d in dicts[:-1])
    fit = summarise_system("motor", dicts, rig=RIG).to_dict()["velocity_fit"]
    # the in-step shortfalls are the firmware's timing loss, under 3 % of the set-point
    # (thesis Table 5-1); a fit through the stalled run predicts tens of rad/s at 30
    c = np.asarray(fit["coefficients"])
    predicted_at_30 = float(sum(ck * 30.0 ** (k + 1) for k, ck in enumerate(c)))
    assert abs(predicted_at_30) < 0.03 * 30.0


def test_steady_window_on_a_noisy_logged_setpoint():
    # a ramp to 20 rad/s at 200 rad/s^2, then 0.5 s at 20 with 0.1 % set-point noise;
    # after the ramp the rotor wobbles (20 mrad at 35 Hz, decaying with 0.1 s)
    fs = 1000.0
    t = np.arange(int(0.6 * fs)) / fs
    sp = np.minimum(200 * t, 20.0) * (1 + 1e-3 * np.random.default_rng(0).standard_normal(t.size))
    th = np.cumsum(np.minimum(200 * t, 20.0)) / fs
    th += 0.02 * np.exp(-(t - 0.1) / 0.1) * np.sin(2 * np.pi * 35 * (t - 0.1)) * (t > 0.1)
    i0, i1 = steady_window(t, th, sp)
    # the 50 ms blocks' mean velocities are off by 0.24 rad/s (1.2 %) in [0.1, 0.15] and
    # [0.15, 0.2], by 0.09 rad/s (0.45 %) from 0.2 s on: the window starts at 0.2 s
    assert t[i0] == pytest.approx(0.2, abs=1.5 / fs) and i1 == t.size


def test_steady_window_refuses_a_short_hold():
    t = np.arange(100) / 1000.0
    with pytest.raises(ParameterError, match="constant set-point lasts"):
        steady_window(t, 10 * t, np.full(100, 10.0))
    with pytest.raises(ParameterError, match="zero throughout"):
        steady_window(t, 0 * t, np.zeros(100))


def test_shortfall_fit_and_inverse_on_the_firmware_model():
    v = np.array([2.0, 5, 10, 20, 30, 40, 50, 60])
    s = v - achieved_velocity(v, ALPHA)
    fit = velocity_shortfall_fit(v, s)
    # the shortfall of a constant per-step overhead is v^2 t_o / a / (1 + v t_o / a),
    # a smooth curve; the 4 us timer adds a staircase on top. A low polynomial without
    # constant describes it over 0-60 rad/s to R^2 > 0.995
    assert fit.r_squared > 0.995
    for want in (5.0, 25.0, 55.0):
        cmd = fit.command_for(want)
        # the inverse, through the independent model: within one step of the timer's
        # staircase, v^2 q / alpha (0.39 rad/s at 55 rad/s), which no smooth fit resolves
        assert float(achieved_velocity(cmd, ALPHA)) == pytest.approx(
            want, abs=want**2 * 4e-6 / ALPHA)
    with pytest.raises(ParameterError, match="no set-point up to"):
        fit.command_for(1e4)
    with pytest.raises(ParameterError, match="at least three"):
        velocity_shortfall_fit([1.0, 2.0], [0.0, 0.1])
    with pytest.raises(ParameterError, match="degree must be"):
        velocity_shortfall_fit(v, s, degree=4)
    with pytest.raises(ParameterError, match="one length"):
        velocity_shortfall_fit(v, s[:-1])


def test_vibration_sweep_reuses_modal_estimate(tmp_path):
    from vibelab.modal.estimate import analyse_run as modal_run

    run = ex.vibration_sweep(RIG, "drive", seed=4, start_velocity_rad_s=2.0,
                             end_velocity_rad_s=16.0, dwell_s=0.25)
    recs = read_all(run.write(tmp_path / "s.tdms"), rig=RIG)
    a = analyse_run(recs, experiment=None, system=None, rig=RIG)
    # the bench's file has no set-point: the estimate runs on the rebuilt one
    from vibelab.identify.command import with_command

    rec = next(iter(recs.values()))
    rec, _, _, _ = with_command(rec, "vibration_sweep", rec.meta["file_properties"], RIG)
    ref = modal_run(rec, RIG, angle_channel="motor_angle").to_dict()
    assert a.result["avoid_bands_rad_s"] == ref["avoid_bands_rad_s"]
    assert a.result["resonant_velocities_rad_s"] == ref["resonant_velocities_rad_s"]
    ax = a.plot()
    assert ax.get_xlabel() == "velocity [rad/s]"
    plt.close(ax.figure)
