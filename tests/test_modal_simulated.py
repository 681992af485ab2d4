"""Simulate -> identify: the critical speed of a simulated screw, found as ``vibelab modes``
finds it, and the whirl's path to the accelerometer.

The rig is a long slender screw (12 mm, root 10 mm, 2 m between two simple supports)
whose first whirl speed, 31.6 rad/s, lies inside the stepper's range; 1/8 microstepping
keeps the rotor's low-speed resonance (full-step rate = its ~240 Hz ring) out of the
sweep. The unbalance is the default ISO 21940-11 G6.3 residual at the critical speed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vibelab.drive import DriveParams, StepSchedule, simulate
from vibelab.drive import experiments as ex
from vibelab.errors import ParameterError
from vibelab.io.manifests import parse_rig
from vibelab.mechanics.beam import balance_grade_eccentricity, support_reaction, whirl_amplitude
from vibelab.modal import estimate as es
from vibelab.modal import predict as th

SLENDER_RIG_TOML = """\
[rig]
name = "slender screw bench"

[motor]                       # the thesis's NEMA 23 (Table 4-3)
steps_per_rev = 200
rated_current_a = 3.0
resistance_ohm = 1.7
inductance_h = 7.0e-3
holding_torque_nm = 2.6975
supply_voltage_v = 24.0
rotor_inertia_kg_m2 = 4.8e-5
damping_nm_s_per_rad = 1.0e-2
detent_torque_nm = 0.135

[driver]
microsteps = 8

[screw]
lead_m = 0.010
diameter_m = 0.012
length_m = 2.0
mounting = "supported-supported"
root_diameter_m = 0.010
carriage_mass_kg = 1.0
nut_efficiency = 0.9

[daq]
rate_hz = 1000.0

[channels.motor_angle]
source = "Motor Encoder"
kind = "encoder"
counts_per_rev = 2400

[channels.screw_angle]
source = "Screw Encoder"
kind = "encoder"
counts_per_rev = 2400

[channels.accel_bearing_y]
source = "Dev1/ai0"
kind = "accelerometer"
sensitivity_v_per_g = 0.00977

[channels.command_velocity]
source = "Velocity Setpoint"
kind = "direct"
unit = "rad/s"
"""


@pytest.fixture(scope="module")
def rig():
    return parse_rig(SLENDER_RIG_TOML)


def test_true_critical_speed_is_the_beam_theory_one(rig):
    # the simulator's whirl mode is the Euler-Bernoulli first mode of vibelab.mechanics.beam;
    # pinned-pinned closed form f_1 = pi / (2 L^2) sqrt(EI / m) on the root diameter
    p = DriveParams.from_rig(rig, "drive")
    d, length = 0.010, 2.0
    ei = 206e9 * math.pi * d**4 / 64
    m = 7850.0 * math.pi * d**2 / 4
    f1 = math.pi / (2 * length**2) * math.sqrt(ei / m)
    assert p.lateral_frequency_hz == pytest.approx(f1, rel=1e-9)
    assert 2 * math.pi * p.lateral_frequency_hz == pytest.approx(
        th.lateral_frequencies(d, length, "supported-supported", n_modes=1)[0] * 2 * math.pi,
        rel=1e-12)
    # G6.3 at the critical speed: e = 6.3 mm/s / w_1
    assert p.unbalance_eccentricity_m == pytest.approx(6.3e-3 / (2 * math.pi * f1), rel=1e-12)


def test_vibration_sweep_critical_speed_within_3_percent(rig):
    # Plateaus every 1 rad/s commanded from 22 to 42 rad/s, 3 s each: the whirl's time
    # constant 1 / (zeta w_1) = 1.6 s, so 80 % of a plateau (what the estimator keeps)
    # is 1.5 time constants past the change of speed. The firmware's loop overhead makes
    # the shaft run slower than commanded (19.8 ... 35.7 rad/s): the estimator uses the
    # encoder's speed, as on the bench.
    w_true = 2 * math.pi * DriveParams.from_rig(rig, "drive").lateral_frequency_hz
    # with the command channel: the estimator finds the plateaus on the set-point
    run = ex.vibration_sweep(rig, "drive", ex.SimOptions(with_command=True), seed=0,
                             start_velocity_rad_s=22.0, end_velocity_rad_s=42.0,
                             velocity_step_rad_s=1.0, dwell_s=3.0)
    assert run.stall_time is None
    res = es.analyse_run(rig.apply(run.recording), rig)  # what `vibelab modes` runs
    assert res.runup.parameters["method"] == "plateaus"
    # one resonance, the whirl: found in the 1x order and classified against the theory
    crit = res.runup.resonances
    assert len(crit) == 1
    assert crit[0].kind == "lateral_critical_speed" and crit[0].order == 1.0
    # 3 %: the figure; the measured plateaus are ~3 % apart here (4 us timer
    # ticks at 1/8 step), the parabola through the three round the peak refines it
    assert crit[0].velocity_rad_s == pytest.approx(w_true, rel=0.03)
    assert any(lo <= w_true <= hi for lo, hi in res.runup.avoid_bands_rad_s)
    # and the once-per-rev line stands out of everything else at the critical speed
    speeds = res.runup.speed_rad_s
    amp1 = res.runup.order_amplitudes[:, 0]
    near = np.abs(speeds / w_true - 1) < 0.03
    far = np.abs(speeds / w_true - 1) > 0.2
    assert amp1[near].max() > 5 * amp1[far].max()


def test_whirl_reaches_the_accelerometer_through_the_support(rig):
    # Constant speed at r = W / w_1 = 0.8, noise-free truth: the accelerometer's 1x line
    # is the support reaction over the frame's effective mass,
    # a = f_s m_q w_1^2 |q| / M_w, |q| = e r^2 / |1 - r^2 + 2 j zeta r| (Thomson ch. 3).
    # 3 %: microstepping's speed ripple and the finite record (as the whirl test of
    # test_drive_physics).
    p = DriveParams.from_rig(rig, "drive")
    f1 = p.lateral_frequency_hz
    v = 0.8 * 2 * math.pi * f1
    sched = StepSchedule.linear_ramp(0.0, v, 100.0, p.microstep_angle_rad, hold_s=14.0)
    tr = simulate(p, sched, sched.times[-1])
    # the last 4 s, from 10 s = 6 whirl time constants 1 / (zeta w_1) after the ramp
    # (the start transient is down to exp(-6) = 0.25 %)
    n = 4000
    q_amp = whirl_amplitude(v, f1, p.lateral_damping_ratio, p.unbalance_eccentricity_m)
    assert np.ptp(tr.lateral_displacement[-n:]) / 2 == pytest.approx(q_amp, rel=0.03)
    a = tr.accel_structure[-n:]
    ang = tr.screw_angle[-n:]
    # the 1x component by projection on the screw angle (the once-per-rev reference)
    c = 2 * np.mean(a * np.cos(ang))
    s = 2 * np.mean(a * np.sin(ang))
    expected = float(support_reaction(q_amp, p.lateral_modal_mass_kg, f1,
                                      p.support_force_fraction)) / p.whirl_structure_mass_kg
    assert math.hypot(c, s) == pytest.approx(expected, rel=0.03)
    # a grounded frame (infinite mass) leaves only the stiff 300 Hz bearing block, which
    # passes a 4 Hz force as R / m_b (f / f_b)^2 ~ 4e-5 m/s^2; the bound 10 % leaves room
    # for the projection's leakage of the ~1 m/s^2 step-rate vibration (not a whole
    # number of its periods; 7e-4 m/s^2, 5 % of the 15 kg steel frame's 1x line)
    grounded = simulate(p.replace(whirl_structure_mass_kg=math.inf), sched, sched.times[-1])
    ag = grounded.accel_structure[-n:]
    one_x = math.hypot(2 * np.mean(ag * np.cos(ang)), 2 * np.mean(ag * np.sin(ang)))
    assert one_x < 0.10 * expected


def test_balance_grade_and_support_reaction_closed_forms():
    assert balance_grade_eccentricity(6.3, 100.0) == pytest.approx(63e-6)
    # thesis rig (fixed-supported, 36.9 Hz): G6.3 gives 27 um
    assert balance_grade_eccentricity(6.3, 2 * math.pi * 36.9) == pytest.approx(27.2e-6,
                                                                                rel=1e-2)
    # pinned-pinned end shear EI (pi/L)^3 q equals (2/pi) m_q w_1^2 q
    d, length, q = 0.01, 2.0, 1e-3
    ei = 206e9 * math.pi * d**4 / 64
    m = 7850.0 * math.pi * d**2 / 4
    f1 = math.pi / (2 * length**2) * math.sqrt(ei / m)
    shear = ei * (math.pi / length) ** 3 * q
    assert float(support_reaction(q, m * length / 2, f1)) == pytest.approx(shear, rel=1e-12)


def test_eccentricity_follows_the_critical_speed_unless_given(rig):
    p = DriveParams.from_rig(rig, "drive")
    soft = p.replace(lateral_frequency_hz=3.0)
    assert soft.unbalance_eccentricity_m == pytest.approx(6.3e-3 / (2 * math.pi * 3.0))
    given = DriveParams.from_rig(rig, "drive", unbalance_eccentricity_m=1e-5)
    assert given.unbalance_eccentricity_m == 1e-5
    assert given.replace(carriage_mass_kg=2.0).unbalance_eccentricity_m == 1e-5
    assert p.replace(balance_grade_mm_s=2.5).unbalance_eccentricity_m == pytest.approx(
        2.5 / 6.3 * p.unbalance_eccentricity_m)


def test_whirl_parameter_errors(rig):
    with pytest.raises(ParameterError, match="whirl_structure_mass_kg must be > 0"):
        DriveParams.from_rig(rig, "drive", whirl_structure_mass_kg=0.0)
    with pytest.raises(ParameterError, match="whirl_structure_mass_kg must be a number"):
        DriveParams.from_rig(rig, "drive", whirl_structure_mass_kg="heavy")
    with pytest.raises(ParameterError, match="balance_grade_mm_s must be >= 0"):
        DriveParams.from_rig(rig, "drive", balance_grade_mm_s=-1.0)
    with pytest.raises(ParameterError, match="unbalance_eccentricity_m must be >= 0"):
        DriveParams.from_rig(rig, "drive", unbalance_eccentricity_m=-1e-6)
