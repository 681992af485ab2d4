"""The thesis's experiments on the simulated rig: kinematics, files, reproducibility, campaign.

The physics (vibelab.drive.simulate) is tested in its own files; here the firmware's
pulse programmes, the sensors and the files they make are checked against what the
procedures of thesis section 4.2 must produce.
"""

import math

import numpy as np
import pytest

import vibelab.io as vio
from vibelab.drive import experiments as E
from vibelab.drive import programme as P
from vibelab.drive.firmware import U_MAX, FirmwareTiming, achieved_velocity
from vibelab.drive.sensors import adc_quantise, encoder_counts
from vibelab.errors import ConfigError, ParameterError
from vibelab.io.manifests import THESIS_RIG_TOML, parse_rig

FULL = 2 * math.pi / 200
CPR = 2400
#: exact sampling: no accelerometer noise, no DAQ jitter or loss
EXACT = E.SimOptions(noise=False, with_command=True)


@pytest.fixture(scope="module")
def rig_toml(tmp_path_factory):
    p = tmp_path_factory.mktemp("rig") / "rig.toml"
    p.write_text(THESIS_RIG_TOML)
    return p


# ----------------------------------------------------------------------------- files
def test_simulated_file_reads_like_a_recorded_one(tmp_path, rig_toml):
    run = E.max_acceleration(rig_toml, "drive", E.SimOptions(with_command=True), seed=4,
                             initial_velocity_rad_s=5.0, target_velocity_rad_s=12.0,
                             hold_target_s=0.1)
    # raw channels under the rig's source names, in raw units
    assert run.recording.channels[:4] == ("Motor Encoder", "Screw Encoder", "Dev1/ai0",
                                          "Velocity Setpoint")
    assert run.recording.units[:4] == ("counts", "counts", "V", "rad/s")
    for suffix in (".tdms", ".csv"):
        path = run.write(tmp_path / f"run{suffix}")
        rec = vio.read(path, rig=rig_toml)
        assert rec.channels[:4] == ("motor_angle", "screw_angle", "accel_bearing_y",
                                    "command_velocity")
        assert rec.fs == run.recording.fs and rec.n_samples == run.recording.n_samples
        # counts -> rad by the rig: the true angle, lagging by less than one count
        err = run.truth["motor_angle"][: rec.n_samples] - rec["motor_angle"]
        assert np.all((err > -1e-9) & (err < 2 * np.pi / CPR))
        if suffix == ".tdms":
            props = rec.meta["file_properties"]
            # docs/formats.md, File contracts: parameters as file properties of the same names
            assert props["initial_velocity_rad_s"] == 5.0
            assert props["target_velocity_rad_s"] == 12.0
            assert props["experiment"] == "max_acceleration" and props["system"] == "drive"


def test_same_seed_gives_identical_files_and_noise_off_is_exact(tmp_path):
    kw = {"initial_velocity_rad_s": 3.0, "target_velocity_rad_s": 9.0, "hold_target_s": 0.1}
    a = E.max_acceleration(None, "drive", seed=11, **kw).write(tmp_path / "a.tdms")
    b = E.max_acceleration(None, "drive", seed=11, **kw).write(tmp_path / "b.tdms")
    c = E.max_acceleration(None, "drive", seed=12, **kw).write(tmp_path / "c.tdms")
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()  # the accelerometer noise differs
    # noise off: the channels are exactly the sensors of the true state, whatever the seed
    r1 = E.max_acceleration(None, "drive", EXACT, seed=1, **kw)
    r2 = E.max_acceleration(None, "drive", EXACT, seed=2, **kw)
    np.testing.assert_array_equal(r1.recording.data, r2.recording.data)
    t = r1.sample_times
    np.testing.assert_array_equal(t, np.arange(t.size) / 1000.0)
    i = np.searchsorted(r1.truth["t"], t)  # the DAQ grid is the simulator's output grid
    np.testing.assert_array_equal(r1.recording["Motor Encoder"],
                                  encoder_counts(r1.truth["motor_angle"][i], CPR))
    volts = adc_quantise(r1.truth["accel"][i] / 9.80665 * 0.00977, 10.0, 16)
    np.testing.assert_array_equal(r1.recording["Dev1/ai0"], volts)


def test_jittered_daq_samples_the_truth_at_the_true_sample_times():
    from vibelab.drive.sensors import SensorModel, sample_at

    model = SensorModel(accel_noise_v_rms=0.0, jitter_rms_s=2e-4)
    run = E.single_step(None, "motor", E.SimOptions(sensor=model), seed=3)
    t = run.sample_times
    assert np.std(t - np.round(t * 1000) / 1000) == pytest.approx(2e-4, rel=0.15)
    # the encoder is read at the true (jittered) times; the file still claims 1 kHz
    truth = sample_at(run.truth["t"], run.truth["motor_angle"], t)
    np.testing.assert_array_equal(run.recording["Motor Encoder"], encoder_counts(truth, CPR))
    assert run.recording.fs == 1000.0 and run.recording.t0 == 0.0


def test_include_truth_writes_true_channels():
    run = E.single_step(None, "motor", E.SimOptions(noise=False, include_truth=True,
                                                      with_command=True))
    rec = run.recording
    assert "true_motor_velocity" in rec.channels and rec.unit("true_motor_torque") == "N m"
    np.testing.assert_array_equal(rec["true_motor_angle"], run.truth["motor_angle"][:rec.n_samples])
    assert rec.meta["file_properties"]["true_stall_time_s"] == -1.0
    assert "true_stall_time_s" not in E.single_step(None, "motor").recording.meta[
        "file_properties"]


# ----------------------------------------------------------------------------- kinematics
def test_displacement_validation_moves_one_revolution(rig_toml):
    # thesis 5.1.2: 200 steps at 1 rad/s read 6.283 rad on the encoder, for both systems
    for system in ("motor", "drive"):
        run = E.displacement_validation(rig_toml, system, EXACT)
        rec = vio.read(run.write(rig_toml.parent / f"d_{system}.csv"), rig=rig_toml)
        assert rec["motor_angle"][-1] == pytest.approx(2 * np.pi, abs=2 * np.pi / CPR)
        assert run.recording["command_steps"][-1] == 200
        if system == "drive":
            tr = run.truth
            # the carriage moves lead x screw revolutions (nut kinematics gamma = l / 2 pi);
            # axial compliance at rest under the small friction load is below 1 um
            travel = tr["carriage_position"][-1] - tr["carriage_position"][0]
            revs = (tr["screw_angle"][-1] - tr["screw_angle"][0]) / (2 * np.pi)
            assert travel == pytest.approx(0.020 * revs, abs=1e-6)
            assert revs == pytest.approx(1.0, abs=1e-3)


def test_velocity_validation_falls_short_as_thesis_table_5_1():
    run = E.velocity_validation(None, "motor", EXACT, velocity_rad_s=20.0, hold_s=1.0)
    tr = run.truth
    t = tr["t"]
    i0 = np.searchsorted(t, run.pulses.t_end - 0.6)
    i1 = t.size - 1
    mean = (tr["motor_angle"][i1] - tr["motor_angle"][i0]) / (t[i1] - t[i0])
    # a synchronous rotor averages the pulse rate exactly; the residual ringing over 0.6 s
    # moves the mean by less than 0.02 step / 0.6 s ~ 0.001 rad/s
    assert mean == pytest.approx(float(achieved_velocity(20.0, FULL)), abs=0.005)
    assert 20.0 - mean == pytest.approx(0.25, abs=0.03)  # Table 5-1: 0.25 rad/s short at 20
    # the logged set-point is the FFC's, not the achieved one
    assert run.recording["Velocity Setpoint"][-1] == 20.0


def test_max_velocity_command_is_the_thesis_ramp():
    # ideal firmware timing: the ATmega's overhead stretches every interval by 18 us, so a
    # ramp by step index runs late on the clock (its velocity still follows the pulses)
    run = E.max_velocity(None, "motor", E.SimOptions(noise=False, timing=FirmwareTiming.ideal(),
                                                  with_command=True),
                         start_velocity_rad_s=30.0, end_velocity_rad_s=40.0,
                         ramp_rate_rad_s2=20.0)
    rec = run.recording
    cmd = rec["Velocity Setpoint"]
    t = rec.time
    t_start_ramp = 0.05 + 30.0 / 100.0  # rest, then the approach at 100 rad/s^2
    on_ramp = (t > t_start_ramp + 0.01) & (t < t_start_ramp + 0.49)
    # the command is the mean velocity of the pulse interval in progress: within one
    # interval's change, a * alpha / v < 0.03 rad/s, of the line v0 + a (t - t1)
    np.testing.assert_allclose(cmd[on_ramp], 30.0 + 20.0 * (t[on_ramp] - t_start_ramp),
                               atol=0.05)
    assert run.params["ramp_rate_rad_s2"] == 20.0


def test_max_acceleration_jumps_in_one_step():
    run = E.max_acceleration(None, "motor", EXACT, initial_velocity_rad_s=6.0,
                             target_velocity_rad_s=14.0, hold_target_s=0.1)
    p = run.pulses
    rate = FULL / np.diff(p.times)
    v0, v1 = achieved_velocity([6.0, 14.0], FULL)
    k = np.flatnonzero(np.isclose(rate, v1, rtol=1e-9))[0]
    # every interval before the jump is at v0 (after the approach), every one after at v1
    assert np.allclose(rate[k - 20:k], v0, rtol=1e-9) and np.allclose(rate[k:], v1, rtol=1e-9)
    # the record ends at the end of the hold at v1, still at speed
    assert run.truth["t"][-1] >= p.times[-1] - 1e-3
    assert not run.stalled


def test_single_step_rings_and_settles_one_step_on():
    run = E.single_step(None, "motor", EXACT)
    assert run.recording.duration >= 0.5 + 0.02
    tr = run.truth
    assert tr["motor_angle"][-1] == pytest.approx(FULL, rel=1e-3)  # one full step, 1.8 deg
    after = tr["motor_angle"][tr["t"] > 0.02]
    assert after.max() > FULL * 1.05  # it overshoots (the ringing of Fig. 3-21)
    assert run.recording["Velocity Setpoint"].max() == 0.0  # a step is not a velocity command


def test_daq_validation_loses_samples_above_the_logger_throughput():
    # thesis 5.1.1: timing errors at 1 kHz, clean at 333 Hz (a 500 Hz logger here)
    clean = E.daq_validation(None, "motor", EXACT, daq_rate_hz=333.3)
    fast = E.daq_validation(None, "motor", EXACT, daq_rate_hz=1000.0)

    def step_times(run):
        # file time at which the count first comes within one count of k full steps
        # (12 counts each): the rotor swings there within ~2 ms of its pulse
        c = run.recording["Motor Encoder"]
        return [run.recording.time[np.argmax(c >= 12 * k - 1)] for k in (1, 2, 3, 4)]

    # a step every 0.5 s
    np.testing.assert_allclose(step_times(clean), [0.5, 1.0, 1.5, 2.0], atol=0.01)
    # half the samples lost: the file's clock runs at twice the true time
    np.testing.assert_allclose(step_times(fast), [0.25, 0.5, 0.75, 1.0], atol=0.01)
    assert fast.recording.n_samples == 1250


def test_ppf_tuning_ramps_the_velocity_as_the_ppf_config_says():
    run = E.ppf_tuning(None, "motor", EXACT, omega_max_rad_s=20.0, alpha_rate=10.0,
                       hold_s=0.4)
    rec = run.recording
    v = 20.0 * 30000 / U_MAX
    cmd = rec["Velocity Setpoint"]
    assert cmd.max() == pytest.approx(v) and cmd.min() == pytest.approx(-v)
    # +v -> -v over alpha_rate updates of 10 ms: slope 2 v / 0.1 s
    t = rec.time
    falling = (cmd < 0.9 * v) & (cmd > -0.9 * v) & (t > 0.3) & (t < 0.7)
    slope = np.polyfit(t[falling], cmd[falling], 1)[0]
    assert slope == pytest.approx(-2 * v / (10 * 0.01), rel=0.1)  # sampled staircase: 10 %
    assert set(np.unique(rec["control_signal"])) == {0.0, 30000.0, -30000.0}


def test_p_controller_settles_inside_the_dead_zone():
    run = E.step_response(None, "motor", EXACT, controller="p", kp=5.0,
                          setpoint_rad=2.0, omega_max_rad_s=50.0, duration_s=1.5)
    assert not run.stalled
    sp = encoder_counts(2.0, CPR)
    final = run.recording["Motor Encoder"][-1]
    # it stops once kp |e| is inside the dead-zone (500): |e| <= 100 counts
    assert abs(sp - final) <= 500 / 5.0 + 1
    u = run.recording["control_signal"]
    assert u[0] == round(5.0 * sp) and abs(u[-1]) <= 500
    pd_run = E.step_response(None, "motor", EXACT, controller="pd", kp=5.0, kd=5.0,
                             setpoint_rad=2.0, omega_max_rad_s=50.0, duration_s=0.3)
    assert pd_run.params["kd"] == 5.0 and pd_run.params["controller"] == "pd"


def test_step_response_control_updates_land_on_their_sample():
    # 50 Hz feedback sampled at 1 kHz: update k happens at t_k = k / 50 s = sample 20 k,
    # from the encoder count the controller read at that instant (noise off: the
    # recorded count is that reading), so every change of control_signal is at a
    # multiple of 20 samples and u[20 k] = clip(round(kp (r - y[20 k]))). Before the
    # fix, float chunk ends slightly above k T put 12 of 50 updates one sample late.
    kp = 5.0
    run = E.step_response(None, "motor", EXACT, controller="p", kp=kp,
                          setpoint_rad=2.0, omega_max_rad_s=50.0, duration_s=1.0,
                          feedback_rate_hz=50.0)
    rec = run.recording
    u = rec["control_signal"]
    assert run.params["daq_rate_hz"] == 1000.0 and u.size == 1000
    changes = np.flatnonzero(np.diff(u) != 0) + 1
    assert changes.size > 10 and np.all(changes % 20 == 0)
    y = rec["Motor Encoder"][::20]
    expected = np.clip(np.round(kp * (encoder_counts(2.0, CPR) - y)), -U_MAX, U_MAX)
    np.testing.assert_array_equal(u[::20], expected)


@pytest.mark.parametrize("hold_s", [0.3, 0.7])
def test_ppf_tuning_control_switches_land_on_their_sample(hold_s):
    # the MIPPF sends +u at 0.1 s, -u at 0.1 + h and 0 at 0.1 + 2 h: at 1 kHz samples
    # 100, 100 + 1000 h, 100 + 2000 h, whatever the float sum rounds to
    run = E.ppf_tuning(None, "motor", EXACT, hold_s=hold_s)
    u = run.recording["control_signal"]
    changes = np.flatnonzero(np.diff(u) != 0) + 1
    np.testing.assert_array_equal(changes, [100, 100 + round(1000 * hold_s),
                                            100 + round(2000 * hold_s)])


def test_vibration_sweep_plateaus():
    run = E.vibration_sweep(None, "drive", EXACT, start_velocity_rad_s=2.0,
                            end_velocity_rad_s=6.0, velocity_step_rad_s=2.0, dwell_s=0.2)
    levels = np.unique(run.pulses.command_velocity[run.pulses.command_velocity > 0])
    for v in (2.0, 4.0, 6.0):
        assert v in levels
    assert "Dev1/ai0" in run.recording.channels


def test_run_object_frame_and_plot():
    import matplotlib

    matplotlib.use("Agg")
    run = E.single_step(None, "motor", EXACT)
    df = run.to_frame()
    assert "command_velocity" in df.columns and df.index.name == "time_s"
    assert run.plot() is not None


# ----------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: E.max_velocity(None, "motor", bogus=1.0), r"unknown parameter.*valid parameters"),
        (lambda: E.run_experiment("nope"), "unknown experiment"),
        (lambda: E.max_velocity(None, "motor", ramp_rate_rad_s2="fast"), "must be a number"),
        (lambda: E.max_velocity(None, "motor", ramp_rate_rad_s2=float("inf")), "finite"),
        (lambda: E.max_velocity(None, "motor", ramp_rate_rad_s2=-1), "must be > 0"),
        (lambda: E.max_velocity(None, "motor", start_velocity_rad_s=50, end_velocity_rad_s=40),
         "must exceed"),
        (lambda: E.displacement_validation(None, "motor", steps=2.5), "whole number"),
        (lambda: E.single_step(None, "motor", duration_s=0.2), "at least 0.5"),
        (lambda: E.vibration_sweep(None, "drive", start_velocity_rad_s=9, end_velocity_rad_s=3),
         "must not be below"),
        (lambda: E.single_step(None, "both"), "'motor' or 'drive'"),
        (lambda: E.single_step(None, "motor", daq_rate_hz=-5), "daq_rate_hz"),
        (lambda: E.single_step(None, "motor", daq_rate_hz=0), "daq_rate_hz"),
        (lambda: E.max_jump(None, "motor", 0.0, tolerance_rad_s=0), "tolerance_rad_s"),
        (lambda: P.campaign(None, "/nonexistent/never", suffix=".h5"), "suffix"),
        (lambda: P.campaign(None, "/nonexistent/never", systems=("bench",)), "system"),
        (lambda: E.step_response(None, "motor", controller="pid"), "'p' or 'pd'"),
        # the simulation options: a SimOptions, checked when it is made
        (lambda: E.single_step(None, "motor", noise=False), r"simulation option.*SimOptions"),
        (lambda: E.single_step(None, "motor", {"noise": False}), "must be a SimOptions"),
        (lambda: E.run_experiment("single_step", options="exact"), "must be a SimOptions"),
        # run_experiment gives a keyword the experiment's own check (the same error as
        # calling the experiment), not a TypeError
        (lambda: E.run_experiment("single_step", None, "motor", noise=False),
         r"noise: a simulation option, not a parameter of experiment 'single_step'"
         r" \(pass options=SimOptions\(noise=\.\.\.\)"),
        (lambda: E.run_experiment("single_step", None, "motor", bogus=1),
         r"unknown parameter\(s\) \['bogus'\] for experiment 'single_step'"),
        (lambda: E.run_experiment("single_step", None, "motor", duration_s=1.0),
         r"takes the parameters of 'single_step' in params"),
        # max_jump's messages name max_jump, not the experiment it runs
        (lambda: E.max_jump(None, "motor", 0.0, chopper="ideal"),
         r"chopper: a simulation option, not a parameter of max_jump \(pass options"),
        (lambda: E.max_jump(None, "motor", 0.0, bogus=1),
         r"unknown parameter\(s\) \['bogus'\] for max_jump \(valid.*'limit_rad_s'"),
        (lambda: E.max_jump(None, "motor", 0.0, target_velocity_rad_s=9.0),
         "max_jump searches the target velocity"),
        (lambda: E.max_jump(None, "motor", 0.0, options=1), "must be a SimOptions"),
        (lambda: E.SimOptions(noise="no"), "noise must be True or False"),
        (lambda: E.SimOptions(include_truth=1), "include_truth must be True or False"),
        (lambda: E.SimOptions(chopper="pwm"), "not a chopper model"),
        (lambda: E.SimOptions(sensor={"jitter_rms_s": 1e-4}), "sensor must be a SensorModel"),
        (lambda: E.SimOptions(timing="ideal"), "timing must be a FirmwareTiming"),
        (lambda: E.SimOptions(progress=0.5), "progress must be callable"),
        (lambda: E.SimOptions(drive_overrides=[("supply_voltage_v", 36.0)]),
         "drive_overrides must be a mapping"),
        (lambda: E.SimOptions(drive_overrides={"supply_v": 36.0}),
         r"unknown DriveParams field.*valid fields"),
        (lambda: E.single_step(None, "motor", E.SimOptions(
            drive_overrides={"supply_voltage_v": -1.0})), "supply_voltage_v must be >"),
        (lambda: E.single_step(None, "motor", seed=-1), "seed must be"),
        (lambda: P.campaign(None, "/nonexistent/never", chopper="pwm"), "not a chopper model"),
    ],
)
def test_experiment_errors_name_the_parameter(call, match):
    with pytest.raises(ParameterError, match=match):
        call()


def test_max_jump_lists_its_own_parameters():
    with pytest.raises(ParameterError, match="for max_jump") as err:
        E.max_jump(None, "motor", 0.0, bogus=1)
    assert "'limit_rad_s'" in err.value.hint and "'tolerance_rad_s'" in err.value.hint
    assert "target_velocity_rad_s" not in err.value.hint  # what the search finds


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True])
def test_seed_must_be_none_or_a_non_negative_integer(seed):
    with pytest.raises(ParameterError, match=r"seed must be None or an integer >= 0"):
        E.single_step(None, "motor", seed=seed)
    with pytest.raises(ParameterError, match=r"seed must be an integer >= 0"):
        P.campaign(None, "/nonexistent/never", seed=seed)


def test_daq_rate_is_capped_by_the_usb6341_aggregate_rate():
    # NI X Series User Manual, Table 4-5: 500 kS/s single channel and multi-channel aggregate, so N AI
    # channels get <= 500/N kS/s each; the thesis rig has one AI channel (Dev1/ai0)
    with pytest.raises(ParameterError, match=r"500 kS/s aggregate over 1 AI channel.*= 500000 Hz"):
        E.single_step(None, "motor", daq_rate_hz=500001.0)
    two = parse_rig(THESIS_RIG_TOML + """
[channels.accel_nut_z]
source = "Dev1/ai1"
kind = "accelerometer"
sensitivity_v_per_g = 0.00977
""")
    with pytest.raises(ParameterError, match=r"over 2 AI channel.*= 250000 Hz.*per channel"):
        E.single_step(two, "motor", daq_rate_hz=300e3)
    # a valid seed of numpy's integer type is accepted
    run = E.single_step(None, "motor", seed=np.int64(3), duration_s=0.5)
    assert run.seed == 3


def test_rig_without_motor_and_unwritable_toml_value():
    no_motor = parse_rig(THESIS_RIG_TOML.split("[motor]")[0] + "[driver]" + THESIS_RIG_TOML.split(
        "[driver]", 1)[1])
    assert no_motor.motor is None
    with pytest.raises(ParameterError, match=r"no \[motor\]"):
        E.single_step(no_motor, "motor")
    with pytest.raises(ParameterError, match="cannot write"):
        vio.manifests.toml_value(object())


def test_drive_needs_a_screw():
    motor_only = parse_rig(THESIS_RIG_TOML.split("[screw]")[0] + THESIS_RIG_TOML.split(
        'nut_efficiency = 0.9          # assumed: typical ball nut\n')[1])
    assert motor_only.screw is None
    with pytest.raises(ParameterError, match=r"needs a \[screw\]"):
        E.single_step(motor_only, "drive")
    with pytest.raises(ConfigError, match="not found"):
        E.single_step("/no/such/rig.toml", "motor")


# ----------------------------------------------------------------------------- max jump
def test_max_jump_brackets_the_stall():
    mj = E.max_jump(None, "motor", 0.0, tolerance_rad_s=1.0)
    assert mj.stalled_rad_s is not None and mj.stalled_rad_s - mj.survived_rad_s <= 1.0
    ok = E.max_acceleration(None, "motor", EXACT, target_velocity_rad_s=mj.survived_rad_s)
    bad = E.max_acceleration(None, "motor", EXACT, target_velocity_rad_s=mj.stalled_rad_s)
    assert ok.holds_target() and not bad.holds_target()
    assert bad.stalled
    assert mj.max_jump_rad_s == mj.survived_rad_s
    # an initial velocity far above the pull-out rate of a 24 V supply is not even held
    # (back EMF K_m * 140 = 89 V): there is no jump to find
    none = E.max_jump(None, "motor", 140.0, approach_rate_rad_s2=400.0)
    assert none.survived_rad_s is None and none.max_jump_rad_s is None


def test_true_velocity_at_stall_is_the_achieved_pulse_rate_not_the_setpoint():
    # Until it slips, the rotor runs in synchronism with the pulses: its true velocity at
    # the stall equals the pulse rate the firmware really achieved, alpha N / (t_i - t_{i-N})
    # over the last N = 50 pulses (an independent estimate from the pulse times alone),
    # carried from the window's centre t_c to the stall along the ramp (+ a (t_s - t_c)),
    # which the ATmega's loop overhead keeps ~2 rad/s below the set-point near 60 rad/s.
    # Tolerance 0.25 rad/s: the 4 us timer makes the achieved rate a staircase of
    # v^2 * 4 us / alpha = 0.45 rad/s steps at 60 rad/s; about half a step.
    # B = 0.01 puts the stall near 70 rad/s, where the loop overhead is large; with the
    # rig's bearings alone the rotor falls out at 38 rad/s by mid-band instability, in
    # a swing of +/-1.4 full steps that a quadratic fit cannot average
    run = E.max_velocity(None, "motor",
                         E.SimOptions(noise=False,
                                      drive_overrides={"motor_viscous_nm_s_per_rad": 1e-2}),
                         start_velocity_rad_s=30.0, end_velocity_rad_s=100.0,
                         ramp_rate_rad_s2=20.0)
    assert run.stalled
    ts = run.stall_time
    pt = run.pulses.times
    i = np.searchsorted(pt, ts)
    t_c = 0.5 * (pt[i - 1] + pt[i - 51])
    pulse_rate = FULL * 50 / (pt[i - 1] - pt[i - 51]) + 20.0 * (ts - t_c)
    tv = P._true_velocity_at_stall(run)
    sp = float(run.pulses.command_at(ts))
    assert tv == pytest.approx(pulse_rate, abs=0.25)
    assert 1.0 < sp - tv < 4.0


def test_runs_toml_header_is_what_the_cli_recognises_as_simulated():
    # a campaign folder written before the written list is recognised by its runs.toml
    # starting with this header (programme._campaign_files): it must stay one comment line
    assert P.RUNS_TOML_HEADER.startswith("# Simulated campaign")
    assert P._manifest([], None).splitlines()[0] == P.RUNS_TOML_HEADER
    assert "\n" not in P.RUNS_TOML_HEADER and P.RUNS_TOML_HEADER.startswith("# ")


# ----------------------------------------------------------------------------- campaign
def test_reduced_campaign_writes_a_readable_manifest(tmp_path):
    seen = []
    res = P.campaign(None, tmp_path / "camp", reduced=True, suffix=".csv",
                     progress=lambda f, what: seen.append(f), with_command=True)
    assert seen[-1] == pytest.approx(1.0) and np.all(np.diff(seen) > 0)
    camp = vio.load_runs(tmp_path / "camp")
    assert len(camp) == len(res.runs)
    first = (tmp_path / "camp" / "runs.toml").read_text(encoding="utf-8").splitlines()[0]
    assert first == P.RUNS_TOML_HEADER
    experiments = {r.experiment for r in camp}
    assert experiments == set(E.EXPERIMENTS)  # every experiment of the thesis, 4.2
    assert {r.system for r in camp} == {"motor", "drive"}
    for spec in camp:
        rec = vio.read(spec.path, rig=camp.rig)
        assert "motor_angle" in rec.channels and "command_velocity" in rec.channels
        assert set(spec.params) <= set(E.EXPERIMENT_PARAMS[spec.experiment]) | {"daq_rate_hz"}
    mv = next(r for r in camp if r.experiment == "max_velocity")
    assert {"start_velocity_rad_s", "end_velocity_rad_s", "ramp_rate_rad_s2"} <= set(mv.params)
    ma = [r for r in camp if r.experiment == "max_acceleration"]
    assert ma and all({"initial_velocity_rad_s", "target_velocity_rad_s"} <= set(r.params)
                      for r in ma)
    # the same seed gives the same campaign, file for file
    again = P.campaign(None, tmp_path / "again", reduced=True, suffix=".csv",
                       systems=("motor",), with_command=True)
    for entry in again.runs:
        assert (tmp_path / "again" / entry["file"]).read_bytes() == (
            tmp_path / "camp" / entry["file"]).read_bytes()
    readme = (tmp_path / "camp" / "README.md").read_text()
    assert "max jump" in readme and "torque_constant_nm_per_a" in readme
    # the truth says what the stall is: the first pole slip, 4 full steps
    assert "first pole slip" in readme and "4 full steps" in readme
    assert "electrical damping K_m^2 g" in readme
    # the stall is recorded both as the set-point and as the rotor's true velocity, which
    # the firmware's loop overhead keeps ~2 rad/s lower near 60 rad/s (thesis Table 5-1)
    for system, info in res.truth.items():
        sp, tv = info["setpoint_at_stall_rad_s"], info["true_velocity_at_stall_rad_s"]
        # each system stalls on its ramp, past the start its approach reaches (the drive
        # starts at 20 rad/s, reached at 500 rad/s^2 so that the full-step resonance of
        # its 105 Hz mode at 3.3 rad/s is crossed in a few ms: E.MAX_VELOCITY_APPROACH)
        assert sp > E.MAX_VELOCITY_APPROACH[system]["start_velocity_rad_s"]
        # below the set-point by the firmware's 18 us overhead + 4 us timer per step (about
        # 1 % at 30 rad/s, thesis Table 5-1's trend) and the ramp's lag; far from 10 %
        assert 0 < sp - tv < 0.1 * sp
        assert "set-point at stall (" in readme and f"{sp:.2f} rad/s" in readme
        assert "true velocity at stall (" in readme and f"{tv:.2f} rad/s" in readme
    assert res.to_frame().shape[0] == len(res.runs)


def test_a_jump_that_slips_in_its_transient_and_locks_in_is_not_survived():
    # From 8 rad/s to 34 rad/s on the thesis rig: the rotor slips a pole pitch in the
    # transient (stall_time set: the lag reached 4 full steps), then runs at the target
    # in step with the pulses, four steps short: it did not hold the jump, although over
    # the second half of the hold alone it runs in step. To 50 rad/s it falls out for good.
    locks = E.max_acceleration(None, "motor", EXACT, initial_velocity_rad_s=8.0,
                               target_velocity_rad_s=34.0)
    assert locks.stalled and not locks.holds_target()
    assert locks.holds_target(0.5 * locks.params["hold_target_s"])
    t, w = locks.truth["t"], locks.truth["motor_velocity"]
    lag = (np.asarray(locks.truth["commanded_angle"]) - locks.truth["motor_angle"]) \
        / locks.step_angle_rad
    assert np.abs(lag).max() >= 4.0
    end = t > t[-1] - 0.15
    # mean velocity at the end: the set-point less the firmware's loop-overhead shortfall
    # (Table 5-1: about 1 rad/s at 34 rad/s), not zero
    assert 32.0 < float(np.mean(w[end])) < 34.0
    lost = E.max_acceleration(None, "motor", EXACT, initial_velocity_rad_s=8.0,
                              target_velocity_rad_s=50.0)
    assert lost.stalled and not lost.holds_target()


def test_holds_target_counts_steps_over_the_window():
    t = np.arange(0, 1.0, 1e-3)
    cmd = 10.0 * t
    step = 2 * np.pi / 200
    assert E.holds_target(t, cmd, cmd - 0.5 * step, 0.2, step)  # a steady lag is in step
    # the in-step lag moves by up to ~3 full steps with speed (1.0-2.4 here): still in step
    wobble = cmd - step * np.where(t > 0.9, 2.4, 1.0)
    assert E.holds_target(t, cmd, wobble, 0.2, step)
    slipped = cmd - np.where(t > 0.9, 4 * step, 0.0)  # one pole pitch lost in the window
    assert not E.holds_target(t, cmd, slipped, 0.2, step)
    assert E.holds_target(t, cmd, slipped, 0.05, step)  # the slip is before this window
    with pytest.raises(ParameterError, match="fewer than two samples"):
        E.holds_target(t, cmd, cmd, 1e-4, step)


def test_campaign_plot_draws_only_the_systems_with_a_max_jump_curve(tmp_path):
    # a system without a max-jump list must neither fail nor redraw another system's points
    import matplotlib

    matplotlib.use("Agg")
    from vibelab.drive.experiments import MaxJump
    from vibelab.drive.programme import CampaignResult

    truth = {"motor": {"max_jump": [MaxJump(0.0, 36.0, 37.0, 5), MaxJump(8.0, 40.0, 41.0, 5)]},
             "drive": {}}
    ax = CampaignResult(directory=tmp_path, runs=(), truth=truth, elapsed_s=0.0,
                        simulated_s=0.0).plot()
    assert [line.get_label() for line in ax.get_lines()] == ["motor"]
    assert list(ax.get_lines()[0].get_ydata()) == [36.0, 32.0]  # survived - initial
    empty = CampaignResult(directory=tmp_path, runs=(), truth={"drive": {}}, elapsed_s=0.0,
                           simulated_s=0.0).plot()
    assert empty.get_lines() == [] and empty.get_legend() is None


def test_jump_search_brackets_a_known_edge_and_steps_over_a_narrow_band():
    """The search driven by a survival rule with a known answer: targets held below
    41.3 rad/s except a band at 16-20 rad/s narrower than two coarse steps, which the
    coarse search must step over; the bracket ends within the tolerance of 41.3."""
    from vibelab.drive.experiments import jump_search

    def held(v):
        return v < 41.3 and not 16.0 <= v <= 20.0

    search, tried = jump_search(4.0, tolerance_rad_s=0.25), []
    v = next(search)
    try:
        while True:
            tried.append(v)
            v = search.send(held(v))
    except StopIteration as done:
        lo, hi = done.value
    assert held(lo) and not held(hi) and 0 < hi - lo <= 0.25
    assert lo < 41.3 <= hi
    assert 20.0 in tried and 28.0 in tried  # the band was met, then stepped over
    # the initial velocity not held: no bracket; every target held: no upper edge
    s = jump_search(5.0)
    assert next(s) == 5.0
    with pytest.raises(StopIteration) as stop:
        s.send(False)
    assert stop.value.value == (None, 5.0)
    s = jump_search(0.0, limit_rad_s=30.0)
    v = next(s)
    with pytest.raises(StopIteration) as stop:
        while True:
            v = s.send(True)
    assert stop.value.value == (24.0, None)
