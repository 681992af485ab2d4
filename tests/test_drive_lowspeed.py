"""Low-speed resonance: the driver's and motor's non-idealities excite the electrical frequency.

Ideal full stepping drives the rotor at the step rate (4 N_r w) and its harmonics; a DC
offset of a phase current, a gain mismatch between the phases, or a once-per-tooth
cogging add torque at the electrical frequency ``N_r w / 2 pi``. Where that meets the
drive line's lowest mode (105.5 Hz on the thesis rig: 13.3 rad/s) the rotor's velocity
rings at it: the thesis's "resonance near 13 rad/s" (414 full steps/s) is of that kind.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vibelab.drive import DriveParams, StepSchedule, simulate
from vibelab.errors import ConfigError, ParameterError
from vibelab.io.manifests import THESIS_RIG_TOML, parse_rig, thesis_rig

RIG = thesis_rig()


def electrical_line(p, v, fs=5000.0):
    """Amplitude of the rotor velocity at the electrical frequency, held at ``v``. [rad/s]"""
    s = StepSchedule.linear_ramp(0.5 * v, v, 50.0, p.microstep_angle_rad, hold_s=1.5)
    s = StepSchedule(np.round(s.times / 4e-6) * 4e-6, 1)
    tr = simulate(p, s, s.times[-1], fs_out=fs)
    assert not tr.stalled
    sel = tr.t > tr.t[-1] - 1.0
    fe = p.rotor_teeth * v / (2 * math.pi)
    # lock-in over 1 s: an integer number of electrical cycles within 1 %
    return 2 * abs(np.mean(tr.motor_velocity[sel] * np.exp(-2j * math.pi * fe * tr.t[sel])))


def test_a_phase_current_offset_rings_the_drive_where_the_electrical_frequency_meets_its_mode():
    ideal = DriveParams.from_rig(RIG, system="drive")
    p = ideal.replace(phase_current_offset_a=0.09)  # 3 % of the set-point
    v_res = 2 * math.pi * p.chain_frequencies()[0] / p.rotor_teeth  # 13.3 rad/s
    at = electrical_line(p, 13.5)
    below = electrical_line(p, 10.0)
    # the ideal drive has almost nothing at the electrical frequency (0.08 rad/s, flat
    # from 10 to 17 rad/s); with the offset the line grows 2x from 10 rad/s to the mode
    # (0.4 -> 0.97 rad/s measured), 12x the ideal drive's
    assert 12.5 < v_res < 14.0
    assert at > 2.0 * below
    assert at > 5.0 * electrical_line(ideal, 13.5)


def test_low_speed_rig_keys_reach_the_simulator():
    text = THESIS_RIG_TOML.replace(
        "standstill_current_fraction = 1.0\n",
        "standstill_current_fraction = 1.0\nphase_current_offset_a = -0.05\n"
        "phase_current_imbalance = 0.04\nbridge_resistance_ohm = 0.75\n").replace(
        "detent_torque_nm = 0.135", "detent_electrical_harmonic_nm = 0.02\ndetent_torque_nm = 0.135")
    p = DriveParams.from_rig(parse_rig(text), system="motor")
    assert (p.phase_current_offset_a, p.phase_current_imbalance, p.bridge_resistance_ohm,
            p.detent_electrical_harmonic_nm) == (-0.05, 0.04, 0.75, 0.02)
    assert p.circuit_resistance_ohm == pytest.approx(1.7 + 0.75)
    # the set-points: i_A = I (1 + e/2) + offset, i_B = I (1 - e/2) at standstill
    tr = simulate(p, StepSchedule.empty(), 0.05)
    assert tr.phase_a_current[-1] == pytest.approx(3.0 * 1.02 - 0.05, rel=1e-6)
    assert tr.phase_b_current[-1] == pytest.approx(3.0 * 0.98, rel=1e-6)
    # the defaults: an ideal driver and motor, the TB6560's typical 0.6 ohm bridge
    q = DriveParams.from_rig(RIG, system="motor")
    assert (q.phase_current_offset_a, q.phase_current_imbalance,
            q.detent_electrical_harmonic_nm, q.bridge_resistance_ohm) == (0.0, 0.0, 0.0, 0.6)


def test_low_speed_rig_keys_are_validated():
    bad = THESIS_RIG_TOML.replace("standstill_current_fraction = 1.0\n",
                                  "standstill_current_fraction = 1.0\n"
                                  "phase_current_imbalance = 0.8\n")
    with pytest.raises(ConfigError, match="phase_current_imbalance"):
        parse_rig(bad)
    bad = THESIS_RIG_TOML.replace("detent_torque_nm = 0.135",
                                  "detent_electrical_harmonic_nm = -1.0\ndetent_torque_nm = 0.135")
    with pytest.raises(ConfigError, match="detent_electrical_harmonic_nm"):
        parse_rig(bad)
    bad = THESIS_RIG_TOML.replace("standstill_current_fraction = 1.0\n",
                                  "standstill_current_fraction = 1.0\n"
                                  "bridge_resistance_ohm = -0.1\n")
    with pytest.raises(ConfigError, match="bridge_resistance_ohm"):
        parse_rig(bad)
    p = DriveParams.from_rig(RIG, system="motor")
    with pytest.raises(ParameterError, match="phase_current_imbalance must be <= 0.5"):
        p.replace(phase_current_imbalance=0.6)


def test_once_per_tooth_cogging_keeps_the_energy_balance():
    # the cogging's potential -T_d1 cos(N_r th) / N_r is in energy_stored: the balance
    # closes as without it (second order in dt; 0.3 % of the mechanical work at 50 us)
    p = DriveParams.from_rig(RIG, system="motor", detent_electrical_harmonic_nm=0.1,
                             motor_viscous_nm_s_per_rad=1e-2)
    sched = StepSchedule.linear_ramp(10.0, 20.0, 20.0, p.microstep_angle_rad, hold_s=0.2)
    tr = simulate(p, sched, sched.times[-1])
    mech = tr.energy_friction[-1] + tr.energy_kinetic[-1] - tr.energy_kinetic[0]
    assert abs(tr.energy_residual()[-1]) < 5e-3 * mech


def test_max_jump_looks_past_a_resonance_band():
    # At 36 V a jump from rest to 8 rad/s fails (the step rate 255/s sits in the motor's
    # resonance band at 7-7.5 rad/s: 239 Hz), while jumps to 16-45 rad/s survive; the
    # search must report the largest survived jump, not the edge of the band (0.5 rad/s)
    from vibelab.drive.experiments import SimOptions, max_acceleration, max_jump

    over = SimOptions(noise=False, drive_overrides={"supply_voltage_v": 36.0})
    assert not max_acceleration(RIG, "motor", over, target_velocity_rad_s=8.0).holds_target()
    mj = max_jump(RIG, "motor", 0.0, over)
    assert mj.survived_rad_s > 40.0 and mj.stalled_rad_s - mj.survived_rad_s <= 0.5


def test_microstep_table_error_is_a_third_harmonic_and_reaches_the_currents():
    from vibelab.drive.driver import current_table, distorted_table

    a, b = distorted_table(16, 0.05)
    phi = np.arange(64) * math.pi / 32
    np.testing.assert_allclose(a, np.cos(phi) + 0.05 * np.cos(3 * phi), atol=1e-12)
    # |i| = sqrt(1 + h^2 + 2 h cos 4 phi): a ripple at 4x the electrical frequency
    np.testing.assert_allclose(np.hypot(a, b), np.sqrt(1 + 0.05**2 + 0.1 * np.cos(4 * phi)),
                               atol=1e-12)
    full = distorted_table(1, 0.05)
    assert all(np.array_equal(x, y) for x, y in zip(full, current_table(1), strict=True))
    text = THESIS_RIG_TOML.replace("microsteps = 1", "microsteps = 16\nmicrostep_table_error = 0.05")
    p = DriveParams.from_rig(parse_rig(text), system="motor")
    assert p.microstep_table_error == 0.05
    # three microsteps at once; no decay droop (g = 0), so the set-points themselves
    tr = simulate(p.replace(decay_conductance_s=0.0), StepSchedule(np.full(3, 0.001), 1), 0.05)
    assert tr.phase_a_current[-1] == pytest.approx(3.0 * a[3], rel=1e-6)
    assert tr.phase_b_current[-1] == pytest.approx(3.0 * b[3], rel=1e-6)
    with pytest.raises(ConfigError, match="microstep_table_error"):
        parse_rig(text.replace("microstep_table_error = 0.05", "microstep_table_error = 0.5"))
