"""Max velocity and max acceleration: synthetic answers and simulate -> identify round trips."""

import math

import numpy as np
import pytest
from identify_scenarios import random_rigs

from vibelab.drive import _kernel
from vibelab.drive import experiments as ex
from vibelab.errors import ChannelError, ParameterError
from vibelab.identify import analyse_run
from vibelab.identify.limits import (
    following_error,
    loss_of_synchronism,
    max_jump_curve,
    max_velocity,
)
from vibelab.io import read_all, thesis_rig
from vibelab.recording import Recording

ALPHA = 2 * math.pi / 200


#: Whether the simulator's own ``stall_time`` is the pole slip (4 full steps from the
#: command); before that definition it flagged a 2-step lag, which a rotor in step
#: reaches at speed, so the truth is then taken from the true angles the same way.
SIM_POLE_SLIP = getattr(_kernel, "SLIP_STEPS", None) == 4.0


def _true_pole_slip(run):
    """The simulator's truth: first time the true rotor is 4 full steps off the command."""
    e = np.abs(np.asarray(run.truth["commanded_angle"]) - np.asarray(run.truth["motor_angle"]))
    k = np.flatnonzero(e > 4 * run.step_angle_rad)
    ts = None if k.size == 0 else float(run.truth["t"][k[0]])
    if SIM_POLE_SLIP:
        # the simulator's field, integrated at its internal step, is the same event
        assert run.stall_time == pytest.approx(ts, abs=2e-3)
        return run.stall_time
    return ts


def _read(run, tmp_path, name):
    return read_all(run.write(tmp_path / name), rig=thesis_rig())


def test_following_error_and_slip_on_a_synthetic_slip():
    # a rotor that follows the steps with a constant 1-step lag, then loses 5 steps
    # at once at t = 0.5 s: the pole-slip detector fires at that sample exactly
    fs = 1000.0
    t = np.arange(1000) / fs
    steps = np.floor(40.0 * t / ALPHA)
    angle = steps * ALPHA - ALPHA * (t > 0.01)
    angle[500:] -= 5 * ALPHA
    err = following_error(t, angle, None, steps, ALPHA)
    assert loss_of_synchronism(t, err, step_angle_rad=ALPHA) == 500


def test_following_error_without_steps_integrates_the_setpoint():
    t = np.arange(101) / 100.0
    v = np.full(101, 2.0)
    e = following_error(t, np.zeros(101), v)
    # trapezoidal integral of a constant is exact
    assert e[-1] == pytest.approx(2.0, rel=1e-12)


@pytest.fixture(scope="module")
def ramp_runs():
    """Max-velocity ramps on three rigs drawn at random (seeded) within physical ranges."""
    out = []
    for rig, truth in random_rigs(3):
        run = ex.max_velocity(rig, "motor", ex.SimOptions(with_command=True), seed=7,
                              start_velocity_rad_s=40.0,
                              end_velocity_rad_s=160.0, ramp_rate_rad_s2=20.0,
                              approach_rate_rad_s2=50.0)
        out.append((rig, truth, run))
    return out


def _true_ramp_pull_out(run, start_rad_s):
    """The truth of the pull-out: the first sample on the slow ramp (set-point at or
    above its start) where the true rotor is 4 full steps off the pole it ran the
    ramp's first 20 ms at (a rotor that slipped on the approach and locked in again
    runs the ramp a whole number of pole pitches behind). [s] (None: no pull-out)"""
    t = np.asarray(run.truth["t"])
    e = (np.asarray(run.truth["commanded_angle"]) - np.asarray(run.truth["motor_angle"])) \
        / run.step_angle_rad
    cmd = run.pulses.command_at(t)
    kr = int(np.flatnonzero(cmd >= start_rad_s)[0])
    n = int(round(0.02 / (t[1] - t[0])))
    pole = 4 * round(float(np.mean(e[kr:kr + n])) / 4)
    hit = np.flatnonzero((np.abs(e[kr:] - pole) > 4) & (cmd[kr:] > 0))
    return None if hit.size == 0 else float(t[kr + hit[0]])


def test_stall_velocity_round_trip_within_3_percent(ramp_runs, tmp_path):
    approach_slips = 0
    for i, (rig, _, run) in enumerate(ramp_runs):
        ts = _true_ramp_pull_out(run, 40.0)
        assert ts is not None, "the ramp must reach the stall for the test to mean anything"
        truth_v = float(run.pulses.command_at(ts))
        a = analyse_run(_read(run, tmp_path, f"mv{i}.tdms"), experiment=None, system=None,
                        rig=rig)
        r = a.result
        assert r["stalled"] and r["slip_phase"] == "ramp"
        first = _true_pole_slip(run)
        if first < ts - 0.01:  # (the same event on the two time grids otherwise)
            # the rotor slipped on the approach (a low-speed resonance), locked in again
            # and pulled out on the ramp: the approach slip is reported, with the
            # set-point there to one ramp sample (50 rad/s^2 x 1 ms), not taken as the stall
            approach_slips += 1
            slip = r["approach_slip"]
            assert slip["velocity_rad_s"] == pytest.approx(
                float(run.pulses.command_at(first)), abs=0.1)
            assert slip["band_rad_s"][0] <= slip["velocity_rad_s"] <= slip["band_rad_s"][1]
            assert any("slipped on the approach" in w for w in a.warnings)
        else:
            assert r["approach_slip"] is None
        # 3 %: the acceptance figure; the detector works on the same pole-slip
        # definition at the DAQ's 1 ms resolution (20 rad/s^2 x 1 ms = 0.02 rad/s)
        assert r["stall_velocity_rad_s"] == pytest.approx(truth_v, rel=0.03)
        # and in fact within the stated uncertainty plus one sample of the truth's grid
        assert abs(r["stall_velocity_rad_s"] - truth_v) <= 2 * r[
            "stall_velocity_uncertainty_rad_s"] + 1e-9
        assert r["practical_max_velocity_rad_s"] == pytest.approx(0.95 * r["stall_velocity_rad_s"])
        # the encoder velocity is below the set-point by the firmware's shortfall
        assert 0.9 * truth_v < r["measured_velocity_at_stall_rad_s"] < truth_v
    assert approach_slips == 1  # the third rig slips at 6.3 rad/s on its approach


def test_stall_without_command_steps_uses_velocity_collapse(ramp_runs, tmp_path):
    rig, _, run = ramp_runs[0]
    recs = _read(run, tmp_path, "mv_nosteps.tdms")
    rec = next(iter(recs.values()))
    rec = rec.select([c for c in rec.channels if c != "command_steps"])
    a = max_velocity(rec, system="motor", params=dict(run.params), rig=rig)
    ts = _true_pole_slip(run)
    truth_v = float(run.pulses.command_at(ts))
    assert any("velocity collapses" in w for w in a.warnings)
    # 3 %: the collapse follows the slip by a few ms (tens of ms at most) on a 20 rad/s^2 ramp
    assert a.result["stall_velocity_rad_s"] == pytest.approx(truth_v, rel=0.03)


def test_no_stall_reports_how_far_it_went():
    fs = 1000.0
    t = np.arange(2000) / fs
    v = 10 + 5 * t
    steps = np.floor(np.cumsum(v) / fs / ALPHA)
    rec = Recording(np.column_stack([steps * ALPHA, v, steps]), fs,
                    ["motor_angle", "command_velocity", "command_steps"],
                    ["rad", "rad/s", "step"])
    a = max_velocity(rec, system="motor", params={"ramp_rate_rad_s2": 5.0})
    assert a.result["stalled"] is False and a.result["stall_velocity_rad_s"] is None
    assert a.result["max_setpoint_reached_rad_s"] == pytest.approx(v.max())


def test_missing_encoder_is_one_clear_error():
    rec = Recording(np.zeros((100, 1)), 1000.0, ["command_velocity"], ["rad/s"])
    with pytest.raises(ChannelError, match="no motor_angle channel"):
        max_velocity(rec, system="motor", params={})


def test_short_run_is_refused():
    rec = Recording(np.zeros((5, 2)), 1000.0, ["motor_angle", "command_velocity"],
                    ["rad", "rad/s"])
    with pytest.raises(ParameterError, match="too short"):
        max_velocity(rec, system="motor", params={})
    with pytest.raises(ParameterError, match="margin"):
        max_velocity(rec, system="motor", params={}, margin=1.5)


@pytest.mark.parametrize("which", ["thesis", "random"])
def test_max_jump_bounds_equal_the_simulators_grid(which, tmp_path):
    """The max_jump bisection's bracket, written as two runs, is judged the same way."""
    rig = thesis_rig() if which == "thesis" else random_rigs(1, seed=5)[0][0]
    rows = []
    for v0 in ((0.0, 12.0) if which == "thesis" else (8.0,)):
        mj = ex.max_jump(rig, "motor", v0, tolerance_rad_s=2.0)
        for v1 in (mj.survived_rad_s, mj.stalled_rad_s):
            if v1 is None or v1 <= v0:
                continue
            run = ex.max_acceleration(rig, "motor", seed=3, initial_velocity_rad_s=v0,
                                      target_velocity_rad_s=v1)
            a = analyse_run(_read(run, tmp_path, f"j{v0}_{v1}.tdms"), experiment=None,
                            system=None, rig=rig)
            assert a.result["survived"] == run.holds_target()
            rows.append((v0, a.result["jump_rad_s"], a.result["survived"], mj))
    assert len(rows) >= 2 * (2 if which == "thesis" else 1)  # both bounds were written
    curve = max_jump_curve([r[0] for r in rows], [r[1] for r in rows], [r[2] for r in rows])
    for row in curve.to_rows():
        mj = next(r[3] for r in rows if r[0] == row["initial_velocity_rad_s"])
        v0 = mj.initial_velocity_rad_s
        # exact: the same runs, the same verdict (float sums of v0 + jump aside)
        assert row["max_survived_jump_rad_s"] == pytest.approx(mj.survived_rad_s - v0,
                                                               abs=1e-9)
        assert row["min_stalled_jump_rad_s"] == pytest.approx(mj.stalled_rad_s - v0,
                                                              abs=1e-9)


def test_max_jump_curve_fits_a_known_parabola():
    v0 = np.array([0, 4, 8, 12, 16, 20, 24.0])
    jump = 30 + 0.5 * v0 - 0.03 * v0**2
    c = max_jump_curve(v0, jump, np.ones(7, bool))
    assert c.degree == 2
    # exact data: least squares returns the coefficients to rounding
    np.testing.assert_allclose(c.coefficients, [-0.03, 0.5, 30], atol=1e-9)
    assert c.safe_jump_rad_s == pytest.approx(jump.min())
    y, h = c.predict([10.0])
    assert y[0] == pytest.approx(30 + 5 - 3) and h[0] == pytest.approx(0, abs=1e-6)
    with pytest.raises(ParameterError, match="one length"):
        max_jump_curve([0.0], [1.0, 2.0], [True])
    with pytest.raises(ParameterError, match="confidence"):
        max_jump_curve([0.0], [1.0], [True], confidence=1.0)


def test_max_jump_curve_two_points_has_no_fit_but_bounds():
    c = max_jump_curve([0, 0, 4, 4], [30, 32, 28, 31], [True, False, True, False])
    assert c.degree is None
    assert [r["max_survived_jump_rad_s"] for r in c.to_rows()] == [30, 28]
    assert [r["min_stalled_jump_rad_s"] for r in c.to_rows()] == [32, 31]
