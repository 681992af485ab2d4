"""Firmware: FFC step timing, PPF/MIPPF mapping and ramp, P/PD controller updates."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vibelab.drive.firmware import (
    U_MAX,
    ControllerConfig,
    ControllerState,
    FfcProgram,
    FirmwareTiming,
    PpfConfig,
    PpfState,
    PulseTrain,
    achieved_velocity,
    concatenate_trains,
    controller_update,
    ffc_constant_velocity,
    ffc_jump,
    ffc_ramp,
    ffc_steps,
    mippf_signal,
    ppf_pulse_frequency,
    ppf_pulses,
    ppf_ramp_update,
    ppf_velocity,
    pulse_angle,
    ramp_pulse_times,
    realise_intervals,
    run_ppf,
)
from vibelab.errors import ParameterError

FULL = 2 * math.pi / 200  # one full step of a 200 step/rev motor [rad]
IDEAL = FirmwareTiming.ideal()


# ----------------------------------------------------------------------------- timing
def test_achieved_velocity_reproduces_thesis_table_5_1():
    # Thesis Table 5-1: FFC set-point and the difference to the measured velocity (full
    # steps, ATmega FFC). The "Experimental Value" column is rounded to 3 figures (19.8 for
    # a difference of 0.25), so the "Difference" column is the reference.
    setpoint = np.array([2, 5, 10, 20, 30, 40.0])
    difference = np.array([1e-4, 1e-3, 0.03, 0.25, 0.53, 0.83])
    shortfall = setpoint - achieved_velocity(setpoint, FULL)
    # a one-parameter overhead model (plus the 4 us timer) of a filtered-derivative
    # measurement: within 0.025 rad/s at every set-point (the worst is 10 rad/s)
    assert np.max(np.abs(shortfall - difference)) < 0.025
    # the shortfall grows with the square of the speed: omega^2 t_o / alpha (eq. 5.1's growth)
    assert np.all(np.diff(shortfall) > 0)
    # closed form v - alpha / (alpha / v + t_o + dq), the timer rounding dq within +/- 2 us
    v = setpoint
    lo = v - FULL / (FULL / v + 18e-6 - 2e-6)
    hi = v - FULL / (FULL / v + 18e-6 + 2e-6)
    assert np.all((lo - 1e-12 <= shortfall) & (shortfall <= hi + 1e-12))


def test_achieved_velocity_is_odd_and_exact_without_overhead():
    v = np.array([-40.0, -3.0, 0.0, 3.0, 40.0])
    got = achieved_velocity(v, FULL)
    assert got[2] == 0.0
    np.testing.assert_allclose(got[:2], -got[:-3:-1])
    np.testing.assert_allclose(achieved_velocity(v, FULL, IDEAL), v, rtol=1e-15)


def test_realise_intervals_rounds_to_the_timer_and_adds_the_overhead():
    t = np.linspace(1e-4, 1e-2, 997)
    timing = FirmwareTiming(timer_resolution_s=4e-6, loop_overhead_s=18e-6)
    real = realise_intervals(t, timing)
    ticks = (real - 18e-6) / 4e-6
    np.testing.assert_allclose(ticks, np.round(ticks), atol=1e-6)  # whole timer ticks
    assert np.max(np.abs(real - 18e-6 - t)) <= 2e-6 + 1e-15  # rounding: within half a tick


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: realise_intervals([-1e-3]), "finite and >= 0"),
        (lambda: FirmwareTiming(timer_resolution_s=-1), "timer_resolution_s"),
        (lambda: FirmwareTiming(loop_overhead_s=float("nan")), "loop_overhead_s"),
        (lambda: pulse_angle(0), "positive"),
        # 2.5 microsteps used to be int()-truncated to 2 silently; "x" was a bare ValueError
        (lambda: pulse_angle(200, 2.5), r"microsteps must be a positive whole number, got 2\.5"),
        (lambda: pulse_angle("x"), "steps_per_rev must be a positive whole number"),
        # NaN inputs: a bare 'cannot convert float NaN to integer', or a NaN PPF state
        (lambda: controller_update(ControllerConfig(), ControllerState(), float("nan"), 0),
         "setpoint_counts must be finite"),
        (lambda: controller_update(ControllerConfig(), ControllerState(), 0, float("inf")),
         "measured_counts must be finite"),
        (lambda: ppf_ramp_update(PpfState(), float("nan"), PpfConfig()), "u_in must be finite"),
        (lambda: mippf_signal(float("nan"), []), "t_end must be finite"),
        # a manual value beyond the 16-bit range was clipped silently (the MIPPF's
        # `z + 32768` cannot carry it at all)
        (lambda: mippf_signal(1.0, [(0.1, 40000)]), r"outside the control range"),
        (lambda: mippf_signal(1.0, [(0.1, float("inf"))]), r"outside the control range"),
        (lambda: mippf_signal(1.0, [(float("nan"), 5)]), "change time must be finite"),
        (lambda: ramp_pulse_times(0, 10, 0, FULL), "ramp rate"),
        (lambda: ramp_pulse_times(-1, 10, 5, FULL), "v0"),
        (lambda: FfcProgram(FULL).hold(1.0), "exactly one of"),
        (lambda: FfcProgram(FULL).hold(1.0, 1.0, steps=3), "exactly one of"),
        (lambda: FfcProgram(FULL).hold(1.0, steps=2.5), "whole number"),
        (lambda: FfcProgram(FULL).hold(0.0, steps=2), "rest"),
        (lambda: FfcProgram(FULL).hold("x", 1.0), "velocity must be a number"),
        (lambda: FfcProgram(FULL).hold(5, 0.1).ramp(-5, 100), "passes through zero"),
        (lambda: FfcProgram(FULL).rest(-1), "duration"),
        (lambda: FfcProgram(0.0), "alpha"),
        (lambda: FfcProgram(FULL, t_start=float("nan")), "t_start must be finite"),
        (lambda: concatenate_trains([]), "at least one train"),
        # a full-step and a 1/16 train joined took the first alpha for all pulses, so
        # angle_at() of the 1/16 part was 16x too large
        (lambda: concatenate_trains([ffc_steps(2, 1.0, FULL), ffc_steps(2, 1.0, FULL / 16,
                                                                         t_start=1.0)]),
         "same pulse angle"),
        (lambda: PulseTrain([1.0, 0.5], [1, 1], [], [], FULL, 1.0), "sorted"),
        (lambda: PulseTrain([1.0], [1, 1], [], [], FULL, 1.0), "same length"),
    ],
)
def test_ffc_errors_name_the_parameter(call, match):
    with pytest.raises(ParameterError, match=match):
        call()


# ----------------------------------------------------------------------------- FFC
def test_pulse_angle_divides_the_full_step():
    assert pulse_angle(200) == pytest.approx(math.radians(1.8))
    for m in (1, 2, 8, 16):
        assert pulse_angle(200, m) * m == pytest.approx(math.radians(1.8))


def test_ffc_steps_moves_n_steps_at_the_set_point():
    # thesis displacement validation: 200 steps at 1 rad/s = one revolution, 2 pi rad
    train = ffc_steps(200, 1.0, FULL, IDEAL)
    assert train.n_pulses == 200
    assert train.angle_at(train.t_end) == pytest.approx(2 * math.pi)
    np.testing.assert_allclose(np.diff(train.times), FULL / 1.0, rtol=1e-12)
    # the command is 1 rad/s while moving, 0 after the last interval
    assert train.command_at(0.5 * train.t_end) == 1.0
    assert train.command_at(train.t_end + 1e-9) == 0.0
    assert train.t_end == pytest.approx(200 * FULL)


def test_ffc_constant_velocity_real_timing_is_slower_by_the_overhead():
    train = ffc_constant_velocity(40.0, 0.5, FULL)
    rate = FULL / np.diff(train.times)
    np.testing.assert_allclose(rate, achieved_velocity(40.0, FULL), rtol=1e-12)
    assert train.command_at(0.1) == 40.0  # the set-point, not the achieved velocity


def test_ramp_pulse_times_match_avr446_exact_counter_values():
    # AVR446 appendix 5.1: a = 1000 steps/s^2, 1 MHz timer:
    # exact counter values 44721, 18524, 14214, 11983, 10557
    t = ramp_pulse_times(0.0, 1000.0, 1000.0, 1.0)
    c = np.round(np.diff(t[:6]) * 1e6)
    np.testing.assert_array_equal(c, [44721, 18524, 14214, 11983, 10557])


def test_ramp_pulses_lie_on_the_ideal_parabola_and_reach_the_end_velocity():
    v0, v1, a = 5.0, 30.0, 200.0
    t = ramp_pulse_times(v0, v1, a, FULL)
    n = np.arange(t.size)
    np.testing.assert_allclose(v0 * t + 0.5 * a * t**2, n * FULL, rtol=1e-10, atol=1e-12)
    # the ramp lasts (v1 - v0) / a to within one pulse interval at v1
    assert (v1 - v0) / a - FULL / v1 <= t[-1] <= (v1 - v0) / a
    # deceleration: the same parabola with a < 0
    td = ramp_pulse_times(v1, v0, a, FULL)
    nd = np.arange(td.size)
    np.testing.assert_allclose(v1 * td - 0.5 * a * td**2, nd * FULL, rtol=1e-10, atol=1e-12)


def test_ffc_ramp_command_follows_the_linear_profile():
    train = ffc_ramp(0.0, 40.0, 100.0, FULL, IDEAL, hold_s=0.2)
    t = np.linspace(0.05, 0.39, 50)
    # the command is the mean velocity of the interval in progress: within one interval's
    # velocity change (a * alpha / v, at most ~0.2 rad/s here... 1 rad/s at the slow start)
    np.testing.assert_allclose(train.command_at(t), 100.0 * t, atol=1.0)
    assert train.command_at(0.5) == 40.0
    # angle: a^2 t^2 / 2 on the ramp, to within one pulse
    assert abs(train.angle_at(0.3) - 0.5 * 100 * 0.3**2) <= FULL


def test_ffc_ramp_down_to_rest_and_negative_direction():
    train = FfcProgram(FULL, IDEAL).hold(-20.0, 0.1).ramp(0.0, 200.0).build()
    assert set(train.directions) == {-1.0}
    assert train.command_velocity[-1] == 0.0
    # stopping distance v^2 / (2 a) = 1 rad after the hold, to within one pulse
    hold_angle = -round(0.1 * 20 / FULL) * FULL
    assert abs(train.angle_at(train.t_end) - (hold_angle - 1.0)) <= FULL


def test_ffc_jump_changes_the_interval_in_one_step():
    train = ffc_jump(5.0, 25.0, FULL, hold0_s=0.1, hold1_s=0.1, timing=IDEAL)
    v = FULL / np.diff(train.times)
    n0 = round(0.1 * 5 / FULL)
    np.testing.assert_allclose(v[: n0 - 1], 5.0)
    np.testing.assert_allclose(v[n0 - 1:], 25.0)  # the interval after the last v0 pulse
    # from rest: the first two pulses are already alpha / v1 apart
    train0 = ffc_jump(0.0, 25.0, FULL, hold0_s=0.05, hold1_s=0.1, timing=IDEAL)
    assert train0.times[0] == pytest.approx(0.05)
    np.testing.assert_allclose(FULL / np.diff(train0.times), 25.0)


def test_ffc_jump_with_approach_ramp_and_direction_change_stops_first():
    train = ffc_jump(10.0, 20.0, FULL, hold0_s=0.1, hold1_s=0.1, timing=IDEAL,
                     approach_rate=100.0)
    assert train.command_at(0.05) < 10.0 and train.command_at(0.15) == 10.0
    rev = FfcProgram(FULL, IDEAL).hold(10.0, 0.05).hold(-10.0, 0.05).build()
    gap = np.diff(rev.times)[np.argmax(np.diff(rev.directions) != 0)]
    assert gap == pytest.approx(FULL / 10.0)  # the reversal waits one interval, then reverses
    assert rev.steps_at(rev.t_end) == 0


def test_pulse_train_frame_and_plot():
    import matplotlib

    matplotlib.use("Agg")
    train = ffc_steps(10, 2.0, FULL, IDEAL)
    df = train.to_frame()
    assert list(df.columns) == ["time_s", "direction", "command_velocity"]
    assert len(df) == 10
    import matplotlib.pyplot as plt

    ax = train.plot()
    assert ax.get_ylabel() == "velocity [rad/s]" and len(ax.lines) == 2
    plt.close("all")


# ----------------------------------------------------------------------------- PPF
def test_ppf_velocity_is_linear_with_a_dead_zone_and_saturates():
    cfg = PpfConfig(omega_max_rad_s=60.0, dead_zone=500.0, k_ppf=1.0)
    u = np.array([-40000, -U_MAX, -501, -500, 0, 500, 501, U_MAX / 2, U_MAX, 40000])
    v = ppf_velocity(u, cfg)
    np.testing.assert_allclose(v[[3, 4, 5]], 0.0)  # inside the dead-zone
    assert v[6] == pytest.approx(60.0 * 501 / U_MAX)  # the line through the origin
    assert v[7] == pytest.approx(30.0)
    assert v[8] == v[9] == 60.0 and v[0] == v[1] == -60.0  # saturation
    np.testing.assert_allclose(ppf_pulse_frequency(U_MAX, cfg, FULL), 60.0 / FULL)
    # K_PPF scales the whole line
    assert ppf_velocity(U_MAX, PpfConfig(omega_max_rad_s=60.0, k_ppf=0.5)) == pytest.approx(30)


def test_ppf_ramp_spreads_a_jump_over_alpha_rate_updates():
    cfg = PpfConfig(alpha_rate=25.0)
    st = PpfState()
    trace = []
    for _ in range(30):
        st = ppf_ramp_update(st, 30000, cfg)
        trace.append(st.u)
    trace = np.array(trace)
    np.testing.assert_allclose(trace[:25], 30000 * np.arange(1, 26) / 25)  # linear
    assert np.all(trace[24:] == 30000)
    # reversing mid-ramp: a new increment from where the ramp is
    st = ppf_ramp_update(PpfState(u=10000, target=30000, increment=1200), -30000, cfg)
    assert st.increment == pytest.approx(-40000 / 25) and st.u == pytest.approx(10000 - 1600)


@pytest.mark.parametrize(
    "omega_ppf, v_meas, alpha_rate, a_meas",
    [(80.0, 58.0, 25.0, 400.0),  # Table 5-4 (motor alone)
     (60.0, 64.0, 35.0, 300.0)],  # Table 5-5 (drive)
)
def test_ppf_ramp_of_the_mippf_switch_against_thesis_tables_5_4_and_5_5(
        omega_ppf, v_meas, alpha_rate, a_meas):
    # The tuning procedure (thesis 4.2.3): MIPPF at +30000 to steady state, then -30000.
    # The PPF value of omega_max with K_PPF = measured / PPF value (eq. 3.13, "determined
    # experimentally") makes the full-scale velocity the measured one. The ramp is run
    # through the real PPF program (mippf_signal -> run_ppf), not recomputed.
    cfg = PpfConfig(omega_max_rad_s=omega_ppf, k_ppf=v_meas / omega_ppf, alpha_rate=alpha_rate,
                    dead_zone=500.0)
    assert ppf_velocity(U_MAX, cfg) == pytest.approx(v_meas, rel=1e-12)
    t_switch = 0.5
    t, u = mippf_signal(1.5, [(0.0, 30000), (t_switch, -30000)])
    train, _ = run_ppf(t, u, cfg, FULL, 1.5, IDEAL)
    kt = train.command_times
    v_hi = v_meas * 30000 / U_MAX
    assert train.command_at(t_switch - 1e-6) == pytest.approx(v_hi, rel=1e-12)
    ticks = np.unique(np.round(kt[(kt >= t_switch - 1e-9) & (kt < 1.4)], 9))
    kv_tick = train.command_at(ticks + 1e-6)
    # eq. 3.14: the jump of 60000 is spread over alpha_rate updates of 60000 / alpha_rate,
    # the first at the switch, the last reaching -v_hi
    reached = np.flatnonzero(np.isclose(kv_tick, -v_hi, rtol=1e-12))
    assert reached[0] == alpha_rate - 1
    ticks, kv_tick = ticks[:int(alpha_rate)], kv_tick[:int(alpha_rate)]
    np.testing.assert_allclose(np.diff(ticks), cfg.ramp_period_s, rtol=1e-9)
    # staircase: a least-squares line through its knots has the ramp's slope
    # 2 v_hi / (alpha_rate T) (exact for equal steps of 60000 / alpha_rate)
    slope = -np.polyfit(ticks, kv_tick, 1)[0]
    expected = 2 * v_hi / (alpha_rate * cfg.ramp_period_s)
    # exact up to rounding: the steps of 2400 and 1714 step over the dead-zone of 500
    # (1200 -> -1200, 857 -> -857), so no knot is zeroed
    assert np.all(kv_tick != 0.0)
    assert slope == pytest.approx(expected, rel=1e-9)
    # against the measured accelerations (filtered, differentiated encoder data; the
    # thesis blames timing issues of the three-stage chain): within 15 %
    assert slope == pytest.approx(a_meas, rel=0.15)


def test_ppf_pulses_fire_when_the_current_period_is_reached():
    p, last = ppf_pulses(0.0, 0.1, 10.0, None, FULL, IDEAL)
    np.testing.assert_allclose(np.diff(p), FULL / 10.0)
    assert p[0] == 0.0 and last == p[-1]
    # faster command: the pending pulse fires at once if its new period has passed
    p2, _ = ppf_pulses(last + 0.004, 0.2, 20.0, last, FULL, IDEAL)
    assert p2[0] == pytest.approx(last + 0.004)
    # slower command: it waits the new period from the last pulse
    p3, _ = ppf_pulses(last + 0.001, 0.2, 5.0, last, FULL, IDEAL)
    assert p3[0] == pytest.approx(last + FULL / 5.0)
    assert ppf_pulses(0.0, 1.0, 0.0, None, FULL)[0].size == 0


def test_run_ppf_integrates_the_ramped_velocity():
    cfg = PpfConfig(omega_max_rad_s=50.0, alpha_rate=10.0, dead_zone=0.0)
    t, u = mippf_signal(1.0, [(0.1, 20000), (0.6, -20000)])
    assert t[1] - t[0] == pytest.approx(0.01)
    train, (st, uv) = run_ppf(t, u, cfg, FULL, 1.0, IDEAL)
    # the pulses integrate the PPF's velocity: the angle equals the integral of the command
    # to within one pulse per velocity change (each change restarts a partial interval)
    grid = np.linspace(0, 1.0, 200001)
    integral = np.trapezoid(train.command_at(grid), grid)
    changes = np.count_nonzero(np.diff(train.command_velocity))
    assert abs(train.angle_at(1.0) - integral) <= FULL * (changes + 1)
    assert train.command_at(0.5) == pytest.approx(50.0 * 20000 / U_MAX)
    assert train.command_at(0.95) == pytest.approx(-50.0 * 20000 / U_MAX)
    with pytest.raises(ParameterError, match="same length"):
        run_ppf([0.0, 0.1], [1.0], cfg, FULL, 1.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"alpha_rate": 0.5}, "alpha_rate must be >= 1"),
        ({"dead_zone": 40000}, "dead_zone must be below"),
        ({"omega_max_rad_s": 0}, "omega_max_rad_s"),
        ({"ramp_period_s": -1}, "ramp_period_s"),
    ],
)
def test_ppf_config_errors(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        PpfConfig(**kwargs)


def test_mippf_signal_holds_values_between_changes():
    t, u = mippf_signal(0.1, [(0.05, 123.4)], send_period_s=0.01)
    assert t.size == 10
    np.testing.assert_array_equal(u, [0] * 5 + [123] * 5)
    with pytest.raises(ParameterError, match="send_period_s"):
        mippf_signal(1.0, [], send_period_s=0)


# ----------------------------------------------------------------------------- FBC
def test_p_controller_is_proportional_and_saturates():
    cfg = ControllerConfig(kind="p", kp=2.5)
    u, st = controller_update(cfg, ControllerState(), 1000, 200)
    assert u == 2000 and st.previous_error == 800
    u, _ = controller_update(cfg, st, 100000, 0)
    assert u == U_MAX
    u, _ = controller_update(cfg, st, -100000, 0)
    assert u == -U_MAX


def test_pd_controller_adds_the_change_of_error():
    cfg = ControllerConfig(kind="pd", kp=2.0, kd=5.0)
    u1, st = controller_update(cfg, ControllerState(), 1000, 0)
    assert u1 == 2000  # no derivative on the first update
    u2, st = controller_update(cfg, st, 1000, 300)
    assert u2 == round(2.0 * 700 + 5.0 * (700 - 1000))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"kind": "pid"}, "'p' or 'pd'"),
        ({"kind": "p", "kd": 1.0}, "no derivative gain"),
        ({"kp": -1}, "kp"),
        ({"feedback_rate_hz": 0}, "feedback_rate_hz"),
    ],
)
def test_controller_config_errors(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        ControllerConfig(**kwargs)


# ----------------------------------------------------------------------------- properties

_segment = st.one_of(
    st.tuples(st.just("hold"), st.floats(-60, 60).filter(lambda v: abs(v) > 0.5),
              st.floats(0.0, 0.05)),
    # ramp targets: rest, or a set-point the firmware can time (tiny ones are refused,
    # see test_set_points_too_slow_to_time_are_refused)
    st.tuples(st.just("ramp"), st.one_of(st.just(0.0), st.floats(1e-3, 60)), st.floats(50, 2000)),
    st.tuples(st.just("rest"), st.floats(0, 0.05), st.just(0.0)),
)


@settings(max_examples=80, deadline=None)
@given(st.lists(_segment, min_size=1, max_size=6), st.booleans())
def test_ffc_program_is_consistent_for_any_segment_chain(segments, ideal):
    prog = FfcProgram(FULL, IDEAL if ideal else FirmwareTiming())
    for kind, a, b in segments:
        if kind == "hold":
            prog.hold(a, b)
        elif kind == "ramp":
            # a ramp keeps the current direction (through zero is two ramps)
            v = prog.velocity
            prog.ramp(math.copysign(a, v) if v != 0 else a, b)
        else:
            prog.rest(a)
    train = prog.build()
    assert np.all(np.diff(train.times) >= 0)
    assert np.all(np.diff(train.command_times) >= 0)
    assert train.t_end >= (train.times[-1] if train.n_pulses else 0.0)
    assert set(np.unique(train.directions)) <= {-1.0, 1.0}
    # the angle is alpha times the signed pulse count, and the command is 0 at the end
    assert train.angle_at(train.t_end) == pytest.approx(FULL * train.directions.sum())
    assert train.command_at(train.t_end + 1.0) == 0.0
    # consecutive pulses in one direction are never closer than the fastest commanded
    # interval (the firmware cannot issue pulses faster than it was asked)
    if train.n_pulses > 1 and ideal:
        vmax = np.max(np.abs(train.command_velocity))
        same = np.diff(train.directions) == 0
        assert np.all(np.diff(train.times)[same] >= FULL / max(vmax, 1e-9) * (1 - 1e-9))


def test_a_hold_after_a_ramp_to_rest_does_not_pulse_on_top_of_the_ramps_last_pulse():
    # Found by the property test above: hold(2, 0 s) -> ramp to 0 at 50 rad/s^2 -> hold(1)
    # issued the new chain's first pulse at the same instant as the ramp's last one.
    prog = FfcProgram(FULL, IDEAL)
    prog.hold(2.0, 0.0).ramp(0.0, 50.0).hold(1.0, 0.0)
    train = prog.build()
    gaps = np.diff(train.times)
    assert gaps.min() >= FULL / 2.0 * (1 - 1e-9)  # never faster than the fastest command
    # the stop lasts the ramp's last interval, as a stop from a hold lasts its period
    assert gaps[-1] == pytest.approx(gaps[-2])


def test_a_ramp_to_rest_shorter_than_one_pulse_still_stops_the_chain():
    # From 1 rad/s at 1000 rad/s^2 the stop takes v^2 / (2 a) = 0.5 mrad, less than one
    # full step: the ramp has no pulse of its own. Before the fix it then changed
    # nothing, so the program still ran at 1 rad/s and the next hold was a *jump* 1 -> 5
    # (its first pulse alpha / 5 after the last one) instead of a start from rest.
    prog = FfcProgram(FULL, IDEAL).hold(1.0, steps=3).ramp(0.0, 1000.0)
    assert prog.velocity == 0.0
    train = prog.hold(5.0, steps=3).build()
    gaps = np.diff(train.times)
    # stopped: the last 1 rad/s interval runs out, then the new chain starts at once
    assert gaps[2] == pytest.approx(FULL / 1.0)
    np.testing.assert_allclose(gaps[3:], FULL / 5.0)
    # the command: 1 rad/s to the end of that interval, 0 (the stop), then 5 rad/s
    assert list(train.command_velocity) == [1.0, 1.0, 1.0, 0.0, 5.0, 5.0, 5.0, 0.0]
    # a ramp between two set-points too close for a pulse moves the set-point all the same
    prog = FfcProgram(FULL, IDEAL).hold(10.0, steps=2).ramp(10.001, 100.0)
    assert prog.velocity == 10.001
    # from rest, a ramp too short for a pulse issues nothing and stays at rest
    assert FfcProgram(FULL, IDEAL).ramp(1e-3, 50.0).velocity == 0.0


@pytest.mark.parametrize("segment", ["hold", "ramp"])
def test_set_points_too_slow_to_time_are_refused(segment):
    prog = FfcProgram(FULL, IDEAL).hold(2.0, 0.1)
    with pytest.raises(ParameterError, match="too slow to issue pulses"):
        if segment == "hold":
            prog.hold(5e-324, 1.0)
        else:
            prog.ramp(5e-324, 50.0)


# --------------------------------------------------------------------------- avoid bands
def _levels(cfg, u_in, n=None, start=0.0):
    from vibelab.drive.firmware import PpfState, ppf_ramp_update, ppf_velocity

    st, out = PpfState(u=start, target=start), []
    for _ in range(n or int(cfg.alpha_rate) + 2):
        st = ppf_ramp_update(st, u_in, cfg)
        out.append(float(ppf_velocity(st.u, cfg)))
    return out


def test_ramp_jumps_over_an_avoid_band_and_still_ends_on_time():
    from vibelab.drive.firmware import PpfConfig

    # omega_max 20 rad/s, alpha 25: levels of 0.8 rad/s; 7.2 falls in the band
    plain = PpfConfig(omega_max_rad_s=20.0, alpha_rate=25.0, dead_zone=0.0)
    banded = PpfConfig(omega_max_rad_s=20.0, alpha_rate=25.0, dead_zone=0.0,
                       avoid_bands_rad_s=((6.5, 7.6),))
    lv = _levels(plain, 32767)
    assert any(6.5 < v < 7.6 for v in lv)  # the thesis's ramp dwells there
    lb = _levels(banded, 32767)
    assert not any(6.5 < v < 7.6 for v in lb)
    assert 7.6 in [round(v, 9) for v in lb]  # jumped to the far edge
    assert lb[24] == pytest.approx(20.0) and lv[24] == pytest.approx(20.0)  # same end
    down = _levels(banded, 0, start=32767.0)  # decelerating: to the near-zero edge
    assert not any(6.5 < v < 7.6 for v in down)
    assert 6.5 in [round(v, 9) for v in down] and down[-1] == 0.0
    rev = _levels(banded, -32767, n=30, start=32767.0)  # reversal: both signs avoided
    assert not any(6.5 < abs(v) < 7.6 for v in rev) and rev[-1] == pytest.approx(-20.0)


def test_ramp_serves_an_input_inside_a_band_at_the_edge_it_came_from():
    from vibelab.drive.firmware import PpfConfig

    cfg = PpfConfig(omega_max_rad_s=20.0, alpha_rate=25.0, dead_zone=0.0,
                    avoid_bands_rad_s=((6.5, 7.6),))
    u7 = 7.0 * 32767 / 20.0
    assert _levels(cfg, u7, n=40)[-1] == pytest.approx(6.5)  # from below: the low edge
    assert _levels(cfg, u7, n=40, start=32767.0)[-1] == pytest.approx(7.6)  # from above


def test_pulses_of_a_banded_ppf_never_dwell_in_the_band():
    from vibelab.drive.firmware import PpfConfig, mippf_signal, run_ppf

    cfg = PpfConfig(omega_max_rad_s=30.0, alpha_rate=50.0, avoid_bands_rad_s=((3.0, 8.0),))
    st, su = mippf_signal(2.0, [(0.1, 32767), (0.8, -32767), (1.5, 0)])
    train, _ = run_ppf(st, su, cfg, 2 * np.pi / 200, 2.0)
    v = np.abs(train.command_velocity)
    assert v.max() == pytest.approx(30.0) and not np.any((v > 3.0) & (v < 8.0))


def test_avoid_bands_are_checked_and_merged():
    from vibelab.drive.firmware import PpfConfig

    assert PpfConfig(avoid_bands_rad_s=((5, 6), (1, 2), (5.5, 7))).avoid_bands_rad_s == (
        (1.0, 2.0), (5.0, 7.0))
    with pytest.raises(ParameterError, match="0 <= low <= high"):
        PpfConfig(avoid_bands_rad_s=((3.0, 2.0),))
    with pytest.raises(ParameterError, match=r"\(low, high\) pair"):
        PpfConfig(avoid_bands_rad_s=((1.0, 2.0, 3.0),))
    with pytest.raises(ParameterError, match="sequence of"):
        PpfConfig(avoid_bands_rad_s=5.0)
