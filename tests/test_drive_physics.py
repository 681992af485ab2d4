"""Physics of the simulated drive: stepper, chopper, ball screw.

Each test states the physics it checks and the independent reference (closed form,
published number, or a second model) next to its tolerance.
"""

from __future__ import annotations

import math

import matplotlib
import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipk

from vibelab.drive import DriveParams, DriveState, StepSchedule, simulate
from vibelab.drive import _kernel as K
from vibelab.drive.ballscrew import first_lateral_frequency, nut_friction_torque
from vibelab.drive.driver import (
    averaged_phase_voltage,
    current_table,
    phase_current_setpoints,
    rest_electrical_angle,
)
from vibelab.drive.stepper import back_emf, electromagnetic_torque, friction_torque
from vibelab.errors import ParameterError, SimulationError, VibelabError
from vibelab.io.manifests import thesis_rig
from vibelab.mechanics.beam import whirl_amplitude
from vibelab.mechanics.screw import (
    screw_axial_stiffness,
    screw_inertia,
    screw_torsional_stiffness,
    series_stiffness,
)
from vibelab.mechanics.stepper import holding_torque, natural_frequency, torque_constant
from vibelab.mechanics.stepper import motor_stiffness as small_signal_stiffness

matplotlib.use("Agg")

RIG = thesis_rig()


def motor(**kw):
    return DriveParams.from_rig(RIG, system="motor", **kw)


#: A heavily damped rotor for the tests that need it to settle within the run: 0.01
#: N m s/rad (the thesis's simulation value) damps the 267 Hz ring-down in ~20 ms; the
#: rig's bearings alone (2.1e-5) take ~5 s. The equilibria checked do not depend on B.
DAMPED = dict(motor_viscous_nm_s_per_rad=1e-2)


def drive(**kw):
    return DriveParams.from_rig(RIG, system="drive", **kw)


def one_step(t=0.0):
    return StepSchedule(np.array([t]), 1)


def ring_analysis(x, fs):
    """Zero crossings of a ring-down ``x`` (about its final value): half-period
    frequencies and the peak |x| of each half cycle."""
    zc = np.where(np.diff(np.signbit(x)))[0]
    tz = (zc + x[zc] / (x[zc] - x[zc + 1])) / fs  # linear interpolation
    freq = 1.0 / (2.0 * np.diff(tz))
    amp = np.array([np.max(np.abs(x[zc[i]:zc[i + 1] + 1])) for i in range(len(zc) - 1)])
    return freq, amp


# ------------------------------------------------------------------ parameters
def test_params_from_thesis_rig_derive_motor_constant_from_holding_torque():
    p = motor()
    # K_m = T_H / (sqrt 2 I): two phases at rated current give the holding torque
    assert p.torque_constant_nm_per_a == pytest.approx(2.6975 / (math.sqrt(2) * 3.0), rel=1e-12)
    assert p.holding_torque_nm == pytest.approx(2.6975, rel=1e-12)
    assert torque_constant(2.6975, 3.0) == pytest.approx(p.torque_constant_nm_per_a, rel=1e-12)
    # holding_torque is its inverse (rel 1e-12: two roundings of sqrt 2)
    assert holding_torque(torque_constant(2.6975, 3.0), 3.0) == pytest.approx(2.6975, rel=1e-12)
    with pytest.raises(ParameterError, match="rated_current_a"):
        holding_torque(0.6, 0.0)
    assert p.rotor_teeth == 50
    # winding 1.7 ohm + the bridge's 0.6 ohm on-resistance (TB6560 datasheet)
    assert p.circuit_time_constant_s == pytest.approx(7e-3 / (1.7 + 0.6))
    d = drive(supply_voltage_v=36.0)
    assert d.supply_voltage_v == 36.0
    assert d.gamma_m_per_rad == pytest.approx(0.020 / (2 * math.pi))
    assert DriveParams.from_rig(RIG, system="drive") == drive()


def test_params_from_a_rig_toml_path(tmp_path):
    from vibelab.io.manifests import THESIS_RIG_TOML

    path = tmp_path / "rig.toml"
    path.write_text(THESIS_RIG_TOML, encoding="utf-8")
    assert DriveParams.from_rig(path, system="drive") == drive()
    assert DriveParams.from_rig(str(path), system="motor") == motor()


def test_drive_params_replace_recomputes_derived_screw_values():
    d = drive()
    d2 = d.replace(screw_length_m=0.61)
    # bending frequency ~ 1/L^2: halving the span quadruples it
    assert d2.lateral_frequency_hz == pytest.approx(4 * d.lateral_frequency_hz, rel=1e-9)
    assert d2.screw_inertia_kg_m2 == pytest.approx(d.screw_inertia_kg_m2 / 2, rel=1e-9)
    assert d.replace(nut_efficiency=0.8).lateral_frequency_hz == d.lateral_frequency_hz


def test_screw_values_match_published_numbers_for_the_thesis_screw():
    # K = G J_p / L [checked numerically]: d1 = 17.5 mm, L = 1.22 m, E = 206 GPa
    assert screw_torsional_stiffness(1.22, 0.0175, 79.3e9) == pytest.approx(598, rel=2e-3)
    assert screw_axial_stiffness(1.22, 1.22, "fixed-supported", 0.0175, 206e9) == \
        pytest.approx(40.6e6, rel=2e-3)
    # fixed-fixed minimum 4 EA / L = 162.5 N/um at mid-span
    assert screw_axial_stiffness(0.61, 1.22, "fixed-fixed", 0.0175, 206e9) == \
        pytest.approx(162.5e6, rel=2e-3)
    assert screw_inertia(0.020, 1.22, 7850) == pytest.approx(1.50e-4, rel=5e-3)
    # Euler-Bernoulli (Thomson App. D): fixed-supported 37.0 Hz, supported-supported 23.65 Hz
    assert first_lateral_frequency(0.0175, 1.22, "fixed-supported", 206e9, 7850) == \
        pytest.approx(37.0, rel=2e-3)
    assert first_lateral_frequency(0.0175, 1.22, "supported-supported", 206e9, 7850) == \
        pytest.approx(23.65, rel=2e-3)
    assert drive().lateral_frequency_hz == pytest.approx(37.0, rel=2e-3)
    assert series_stiffness(2.0, 2.0) == 1.0
    assert series_stiffness(math.inf, 3.0) == 3.0
    assert series_stiffness(math.inf) == math.inf


def test_nut_loss_realises_the_efficiency_of_eq_3_7():
    gamma = 0.02 / (2 * math.pi)
    f = 100.0
    # screw drives the carriage: input torque = gamma F / eta (thesis eq. 3.7)
    loss = nut_friction_torque(f, 50.0, gamma, 0.9, 1e-3)
    assert gamma * f + loss == pytest.approx(gamma * f / 0.9, rel=1e-6)
    # the loss always opposes the rotation (dissipative in every quadrant)
    for force in (-100.0, 100.0):
        for w in (-5.0, 5.0):
            assert nut_friction_torque(force, w, gamma, 0.9, 1e-3) * w > 0


# ------------------------------------------------------------------ static torque
def test_full_step_peak_static_torque_is_the_holding_torque():
    p = motor(detent_torque_nm=0.0)
    km, n = p.torque_constant_nm_per_a, p.rotor_teeth
    theta = np.linspace(0, 4 * p.step_angle_rad, 20001)
    a, b = current_table(1)
    assert set(np.abs(np.r_[a, b])) == {1.0}  # two-phase-on at 100 %/100 %
    torque = electromagnetic_torque(theta, a[0] * 3.0, b[0] * 3.0, km, n)
    # the torque-angle curve's peak (grid 1e-3 of a step: error < 1e-5 relative)
    assert torque.max() == pytest.approx(2.6975, rel=1e-5)
    # microstep vector |i| = I: peak K_m I = T_H / sqrt 2
    a16, b16 = current_table(16)
    assert np.allclose(np.hypot(a16, b16), 1.0, atol=1e-15)
    t16 = electromagnetic_torque(theta, a16[3] * 3.0, b16[3] * 3.0, km, n)
    assert t16.max() == pytest.approx(2.6975 / math.sqrt(2), rel=1e-5)
    assert p.peak_static_torque_nm == pytest.approx(2.6975, rel=1e-12)
    assert motor(microsteps=16).peak_static_torque_nm == pytest.approx(2.6975 / math.sqrt(2))


@pytest.mark.parametrize(("load", "holds"), [(0.6, True), (1.1, False)])
def test_rotor_holds_a_load_below_the_holding_torque_and_slips_above(load, holds):
    # Full-step two-phase-on, no detent: the static curve -T_H sin(N_r d) peaks at T_H,
    # so no load above T_H can be held. The load is applied suddenly at t = 0, so the
    # rotor swings past the static lag: energy conservation T_L x = T_H (1 - cos x)
    # keeps the swing below the unstable point pi - asin(T_L/T_H) for T_L < 0.72 T_H.
    p = motor(detent_torque_nm=0.0, load_torque_nm=load * 2.6975, **DAMPED)
    tr = simulate(p, StepSchedule.empty(), 0.5)
    assert tr.stalled is not holds
    if holds:
        # settled (ring-down e^-(zeta w_n t) ~ 5e-5) at the static lag asin(0.6) / N_r
        assert -tr.motor_angle[-1] == pytest.approx(math.asin(load) / 50, rel=1e-3)


def test_step_angle_is_1_8_degrees_and_microsteps_divide_it():
    for ms in (1, 2, 8, 16):
        # no detent and no Coulomb friction: the rest position is exact
        p = motor(microsteps=ms, detent_torque_nm=0.0, motor_coulomb_nm=0.0, **DAMPED)
        tr = simulate(p, StepSchedule(np.array([0.0, 0.05, 0.10]), 1), 1.0)
        assert p.step_angle_rad == pytest.approx(math.radians(1.8))
        # three pulses: three microsteps; the ring-down after 0.9 s is e^-(zeta w t) < 1e-5
        assert tr.motor_angle[-1] == pytest.approx(3 * math.radians(1.8) / ms, rel=1e-4)
        assert tr.commanded_angle[-1] == pytest.approx(3 * math.radians(1.8) / ms, rel=1e-12)
    # DIR = -1 steps back: index -1 is the table's last entry (two-phase-on A+, B-)
    p = motor(detent_torque_nm=0.0, motor_coulomb_nm=0.0, **DAMPED)
    tr = simulate(p, StepSchedule(np.array([0.0, 0.1, 0.2]), np.array([-1, -1, 1])), 0.5)
    assert list(tr.commanded_microsteps[[50, 150, 250]]) == [-1.0, -2.0, -1.0]
    # the averaged chopper's regulated current droops by g e with the residual motion
    assert (tr.phase_a_current[99], tr.phase_b_current[99]) == pytest.approx((3.0, -3.0),
                                                                             abs=1e-6)
    np.testing.assert_allclose(tr.motor_angle[[99, 199, 499]] / p.step_angle_rad,
                               [-1, -2, -1], atol=1e-4)
    assert rest_electrical_angle(1) == pytest.approx(math.pi / 4)
    ia, ib = phase_current_setpoints([0, 1, 2, 3, 4, -1], 1, 3.0)
    assert list(ia) == [3.0, -3.0, -3.0, 3.0, 3.0, 3.0]
    assert list(ib) == [3.0, 3.0, -3.0, -3.0, 3.0, -3.0]


# ------------------------------------------------------------------ single step
def test_single_step_ringdown_frequency_nonlinearity_and_decay():
    # Linearising T = -T_H sin(N_r d) about rest gives k = N_r T_H, so the small-signal
    # ring-down is at w_n = sqrt(N_r T_H / J) (Jones). Detent and Coulomb
    # friction are switched off to isolate it; the ideal chopper applies the step's
    # currents at once, so the rotor starts one full step (pi/2 electrical) from rest.
    p = motor(detent_torque_nm=0.0, motor_coulomb_nm=0.0, **DAMPED)
    fs = 50_000.0
    tr = simulate(p, one_step(), 0.5, fs_out=fs, chopper="ideal")
    x = tr.motor_angle - p.step_angle_rad
    freq, amp = ring_analysis(x, fs)
    wn = math.sqrt(p.rotor_teeth * p.holding_torque_nm / p.rotor_inertia_kg_m2)
    fn = wn / (2 * math.pi)
    zeta = p.motor_viscous_nm_s_per_rad / (2 * p.rotor_inertia_kg_m2 * wn)
    fd = fn * math.sqrt(1 - zeta**2)
    # small amplitude, but above the floating-point floor of the settled rotor
    late = (amp < 0.05 * p.step_angle_rad) & (amp > 1e-7 * p.step_angle_rad)
    assert late.sum() > 20
    # late, small amplitude: within 3 % (issue); the integrator gives ~0.05 %
    np.testing.assert_allclose(freq[late], fd, rtol=0.03)
    np.testing.assert_allclose(np.median(freq[late]), fd, rtol=2e-3)
    # early, large amplitude: a pendulum's frequency f_n pi / (2 K(sin^2(A/2))) with A
    # the electrical amplitude of the half cycle (exact for the undamped pendulum; the
    # 1.2 % damping per cycle moves A within a half cycle by < 3 %)
    big = amp > 0.5 * p.step_angle_rad
    assert big.sum() >= 2
    a_el = p.rotor_teeth * amp[big]
    expected = fd * math.pi / (2 * ellipk(np.sin(a_el / 2) ** 2))
    np.testing.assert_allclose(freq[big], expected, rtol=0.03)
    assert freq[0] < 0.95 * fd  # the first swing is visibly slower
    # decay follows the viscous damping: log decrement per period = 2 pi zeta / sqrt(1-z^2)
    pk = amp[late]
    delta = np.mean(np.log(pk[:-2] / pk[2:]))
    assert delta / (2 * math.pi) == pytest.approx(zeta, rel=0.02)


def test_single_step_with_detent_and_averaged_chopper_rings_at_the_softened_stiffness():
    # With detent the two-phase-on rest position is an unstable detent point, so the
    # stiffness is N_r (T_H - 4 T_d) (stepper.small_signal_stiffness).
    p = motor(motor_coulomb_nm=0.0)
    fs = 50_000.0
    tr = simulate(p, one_step(), 0.5, fs_out=fs)
    freq, amp = ring_analysis(tr.motor_angle - p.step_angle_rad, fs)
    k = small_signal_stiffness(50, 2.6975, 0.135, two_phase_on=True)
    assert k == pytest.approx(50 * (2.6975 - 0.54))
    fn = natural_frequency(k, p.rotor_inertia_kg_m2)
    # small amplitude, but above the floating-point floor of the settled rotor
    late = (amp < 0.05 * p.step_angle_rad) & (amp > 1e-7 * p.step_angle_rad)
    np.testing.assert_allclose(freq[late], fn, rtol=0.03)


def test_drive_single_step_rings_at_the_lowest_mode_of_the_linearised_chain():
    # Second model: the 3-DOF linear chain rotor - (coupling + screw torsion) - screw -
    # (nut axial, through gamma) - carriage, with the motor's magnetic stiffness to
    # ground; its lowest eigenfrequency is the drive's late ring-down frequency.
    # Dry friction is switched off: it makes the decay linear and, through its smooth
    # sign, stiffens the smallest swings.
    p = drive(detent_torque_nm=0.0, motor_coulomb_nm=0.0, screw_bearing_coulomb_nm=0.0,
              linear_bearing_friction_n=0.0)
    fs = 50_000.0
    tr = simulate(p, one_step(), 0.6, fs_out=fs, chopper="ideal")
    # zero crossings of the velocity: the angle still creeps to its rest (nut friction)
    freq, amp = ring_analysis(tr.motor_velocity, fs)
    g = p.gamma_m_per_rad
    x = p.carriage_start_m
    ksc = series_stiffness(p.coupling_stiffness_nm_per_rad,
                           float(screw_torsional_stiffness(x, p.screw_root_diameter_m,
                                                           p.shear_modulus_pa)))
    kax = series_stiffness(float(screw_axial_stiffness(x, p.screw_length_m, p.mounting,
                                                       p.screw_root_diameter_m,
                                                       p.youngs_modulus_pa)),
                           p.nut_axial_stiffness_n_per_m, p.bearing_axial_stiffness_n_per_m)
    km = p.rotor_teeth * p.holding_torque_nm
    # coordinates: theta_m, theta_s, x_c
    M = np.diag([p.motor_side_inertia_kg_m2, p.screw_side_inertia_kg_m2, p.carriage_mass_kg])
    Kmat = np.array([[km + ksc, -ksc, 0.0],
                     [-ksc, ksc + kax * g * g, -kax * g],
                     [0.0, -kax * g, kax]])
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(M, Kmat)).real)
    f1 = math.sqrt(w2[0]) / (2 * math.pi)
    late = (amp < 0.1 * amp.max()) & (np.arange(amp.size) > np.argmax(amp))
    assert late.sum() > 10
    # 2 %: damping ratios of a few percent and the nut's load-dependent friction (the
    # simulation gives 0.03 %)
    np.testing.assert_allclose(freq[late], f1, rtol=0.02)
    # the screw's compliance puts it well below the rigid-chain value
    f_rigid = math.sqrt(km / p.total_inertia_kg_m2) / (2 * math.pi)
    assert f1 < 0.95 * f_rigid


# ------------------------------------------------------------------ electrical
def test_without_chopper_the_current_rises_with_the_electrical_time_constant():
    # A voltage (L/R) drive: v = R I. With the rotor held (huge inertia) there is no
    # back EMF and i(t) = I (1 - exp(-t R / L)); the phase circuit is integrated
    # exactly, so the only error is the rotor's creep (< 1e-9 rad).
    p = motor(rotor_inertia_kg_m2=1e3)
    st = DriveState.at_rest(p, chopper="none", currents="zero", fs_out=10_000.0)
    tr = simulate(p, StepSchedule.empty(), 0.03, fs_out=10_000.0, chopper="none",
                  initial_state=st)
    tau = p.circuit_time_constant_s
    expected = 3.0 * (1 - np.exp(-tr.t / tau))
    np.testing.assert_allclose(tr.phase_a_current, expected, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(tr.phase_b_current, expected, rtol=1e-6, atol=1e-9)
    i_tau = np.interp(tau, tr.t, tr.phase_a_current)
    assert i_tau / 3.0 == pytest.approx(1 - math.exp(-1), rel=1e-3)  # 63.2 % at t = L/R


@pytest.mark.parametrize("chopper_mode", ["fixed_frequency", "fixed_off_time"])
@pytest.mark.parametrize("decay", ["slow", "fast", "mixed"])
def test_switching_chopper_holds_the_set_point(decay, chopper_mode):
    # From zero current the bridge charges at +V (slope ~ V / L), then the peak-current
    # comparator holds the current just below the set-point: the mean is within the
    # ripple (< 3 %, fast decay's ripple being largest) and the peak exceeds it by at
    # most one integration step of charging (V dt / L = 4 mA).
    p = motor(rotor_inertia_kg_m2=1e3, decay=decay, chopper_mode=chopper_mode)
    st = DriveState.at_rest(p, chopper="switching", currents="zero", fs_out=1e5)
    tr = simulate(p, StepSchedule.empty(), 0.01, fs_out=1e5, chopper="switching",
                  initial_state=st)
    ia = tr.phase_a_current
    rise = 3.0 * p.inductance_h / p.supply_voltage_v  # ~0.9 ms (R i drop neglected)
    after = tr.t > 2 * rise
    assert ia[after].mean() == pytest.approx(3.0, rel=0.03)
    assert ia.max() < 3.0 + p.supply_voltage_v / p.inductance_h * tr.dt * 1.01
    assert np.ptp(ia[after]) < 0.25
    assert set(np.unique(np.round(tr.phase_a_voltage[after], 9))) <= {-24.0, 0.0, 24.0}


def test_averaged_chopper_rises_at_the_supply_slope_then_holds_the_set_point():
    p = motor(rotor_inertia_kg_m2=1e3)
    st = DriveState.at_rest(p, currents="zero", fs_out=1e5)
    tr = simulate(p, StepSchedule.empty(), 0.01, fs_out=1e5, initial_state=st)
    ia = tr.phase_a_current
    # saturated at +V: exactly i = (V/R)(1 - exp(-t R/L)) until the set-point is near
    early = (tr.t > 0) & (tr.t < 0.5e-3)
    r = p.circuit_resistance_ohm  # winding + bridge
    np.testing.assert_allclose(ia[early], 24 / r * (1 - np.exp(-tr.t[early] * r / 7e-3)),
                               rtol=1e-9, atol=1e-12)
    assert np.all(tr.phase_a_voltage[early] == 24.0)
    # then holds I (loop time constant 50 us: settled to 1e-9 after 2 ms)
    np.testing.assert_allclose(ia[tr.t > 3e-3], 3.0, rtol=1e-9)
    v_hold = averaged_phase_voltage(3.0, 3.0, 0.0, r, 7e-3, 24.0, 50e-6)
    assert tr.phase_a_voltage[-1] == pytest.approx(float(v_hold), rel=1e-6)  # = R I


def test_current_amplitude_and_torque_fall_as_the_step_rate_rises():
    # Constant speed, 1/16 step (sine set-points). Above ~15 rad/s the supply cannot
    # drive the phase reactance N_r w L (11 ohm at 30 rad/s) and the back EMF K_m w:
    # the current amplitude falls. (Above ~50 rad/s, where K_m w exceeds the supply,
    # the load angle grows and the d-axis current rises again; not tested.) It stays below the phasor bound
    # (4 V / pi + K_m w) / |R + j N_r w L| (square-wave fundamental plus back EMF).
    p = motor(microsteps=16)
    amps = []
    speeds = (10.0, 20.0, 30.0, 45.0)
    for v in speeds:
        sched = StepSchedule.linear_ramp(0.0, v, 200.0, p.microstep_angle_rad, hold_s=0.4)
        tr = simulate(p, sched, sched.times[-1], fs_out=20_000.0)
        assert not tr.stalled
        tail = slice(len(tr.t) - 4000, None)
        amp = np.mean(np.hypot(tr.phase_a_current[tail], tr.phase_b_current[tail]))
        z = math.hypot(p.resistance_ohm, p.rotor_teeth * v * p.inductance_h)
        bound = (4 * p.supply_voltage_v / math.pi + p.torque_constant_nm_per_a * v) / z
        assert amp <= min(3.0, bound) * 1.01
        amps.append(amp)
    assert amps[0] == pytest.approx(3.0, rel=0.01)  # the chopper still holds I
    assert np.all(np.diff(amps) < 0)
    assert amps[-1] < 0.3 * amps[0]
    torque_capacity = p.torque_constant_nm_per_a * np.array(amps)  # peak of the curve
    assert np.all(np.diff(torque_capacity) < 0)


# ------------------------------------------------------------------ loss of synchronism
def pull_out_velocity(p, v_eff, load_nm, accel):
    """Velocity where the phasor-model pull-out torque K_m i_q,max (Acarnley ch. 4)
    meets friction + acceleration torque, with a phase voltage amplitude ``v_eff``."""
    r, l, km, n = p.resistance_ohm, p.inductance_h, p.torque_constant_nm_per_a, p.rotor_teeth

    def margin(w):
        z2 = r * r + (n * w * l) ** 2
        iq = min(v_eff / math.sqrt(z2) - km * w * r / z2, p.current_a)
        return (km * iq - p.motor_viscous_nm_s_per_rad * w - load_nm
                - p.rotor_inertia_kg_m2 * accel)

    return brentq(margin, 1.0, 5000.0)


def ramp_stall(p, rate, v0=10.0, v1=300.0):
    sched = StepSchedule.linear_ramp(v0, v1, rate, p.microstep_angle_rad)
    tr = simulate(p, sched, sched.times[-1])
    assert tr.stalled, "no loss of synchronism on the ramp"
    return v0 + rate * tr.stall_time, tr


def ramp_stall_velocity(p, rate, v0=10.0, v1=300.0):
    """The commanded velocity where a 1/16-step rotor falls behind the torque it can hold.

    The lag first passing 2 full steps (180 deg electrical behind the sine/cosine
    current vector): from there the rotor falls back, and the pole slip (``stall_time``,
    4 full steps) follows within a time that depends on the inertia, not on the torque
    balance the phasor model describes.
    """
    _, tr = ramp_stall(p, rate, v0, v1)
    lag = np.abs(tr.commanded_angle - tr.motor_angle)
    return v0 + rate * tr.t[np.argmax(lag > 2 * p.step_angle_rad)]


def test_slow_ramp_stalls_at_the_phasor_model_pull_out_velocity():
    # Unloaded, 1/16 step, a slow ramp (50 rad/s^2): the rotor tracks, then loses
    # synchronism where the voltage-limited pull-out torque meets friction. The phasor
    # model brackets it: the phase voltage's fundamental lies between V (sinusoid) and
    # 4 V / pi (square wave); 3 % margin for the rotor's oscillation about the field.
    for supply in (24.0, 36.0):
        # B = 0.01: a drag large enough that the pull-out is the torque balance the
        # phasor model describes (with the bearings alone the rotor falls out earlier,
        # by mid-band instability: docs/simulator.md, tests/test_drive_synchronism.py)
        p = motor(microsteps=16, supply_voltage_v=supply, **DAMPED)
        v, tr = ramp_stall(p, 50.0)
        # before the stall the rotor tracks the command: its lag (the load angle, growing
        # as the torque falls with speed) stays under 1 full step up to half the stall
        # velocity, and under 2 full steps (180 deg electrical, where the torque changes
        # sign) until 20 ms before the slip; the stall is the lag reaching 4 full steps
        lag = np.abs(tr.commanded_angle - tr.motor_angle) / p.step_angle_rad
        n50 = int((0.5 * v - 10.0) / 50.0 * tr.fs_out)
        n_stall = int(tr.stall_time * tr.fs_out)
        assert lag[:n50].max() < 1.0
        assert lag[:n_stall - 20].max() < 2.0
        assert lag[n_stall + 1] >= 4.0
        lo = pull_out_velocity(p, supply, p.motor_coulomb_nm, 50.0)
        hi = pull_out_velocity(p, 4 * supply / math.pi, p.motor_coulomb_nm, 50.0)
        assert 0.97 * lo < v < 1.03 * hi


def test_stall_velocity_rises_with_supply_and_falls_with_inertia_and_friction():
    # Ramp at 200 rad/s^2. Each change moves the stall the way the phasor model moves
    # the pull-out velocity (pull_out_velocity, sinusoidal bound); the ratio of the
    # simulated stall velocities follows the model's ratio within 3 %.
    base = motor(microsteps=16, **DAMPED)  # the torque balance, as above
    rate = 200.0
    v_base = ramp_stall_velocity(base, rate)
    po_base = pull_out_velocity(base, base.supply_voltage_v, base.motor_coulomb_nm, rate)
    changes = (
        (dict(supply_voltage_v=36.0), 1),  # more current at speed
        (dict(rotor_inertia_kg_m2=4.8e-4), -1),  # J dw/dt takes 0.1 N m of the pull-out
        (dict(motor_viscous_nm_s_per_rad=2 * base.motor_viscous_nm_s_per_rad), -1),
        (dict(motor_coulomb_nm=0.1), -1),
    )
    for change, sign in changes:
        p = base.replace(**change)
        v = ramp_stall_velocity(p, rate)
        assert np.sign(v - v_base) == sign, change
        po = pull_out_velocity(p, p.supply_voltage_v, p.motor_coulomb_nm, rate)
        assert v / v_base == pytest.approx(po / po_base, rel=0.03), change


def test_stall_time_is_when_the_lag_first_reaches_a_pole_pitch():
    # loss of synchronism = a pole slip: the rotor 4 full steps (one electrical cycle)
    # from the commanded angle
    p = motor()
    sched = StepSchedule.linear_ramp(10.0, 120.0, 20.0, p.microstep_angle_rad)
    tr = simulate(p, sched, sched.times[-1], fs_out=10_000.0)
    lag = np.abs(tr.commanded_angle - tr.motor_angle)
    first = tr.t[np.argmax(lag >= 4 * p.step_angle_rad)]
    # detected in the integrator on its 50 us grid, sampled here at 100 us
    assert tr.stall_time == pytest.approx(first, abs=1.5e-4)
    assert tr.final_state.stall_time == tr.stall_time


# ------------------------------------------------------------------ ball screw
def test_carriage_travel_is_lead_times_revolutions_in_the_stiff_limit():
    # Two revolutions at 1/16 step, then rest: the nut's axial spring carries only the
    # smooth-Coulomb remainder at rest (-> 0), so x - x0 = lead * theta_s / 2 pi to
    # well under a micrometre; the screw follows the motor through the coupling.
    p = drive(microsteps=16)
    n = 2 * 200 * 16
    sched = StepSchedule(np.arange(1, n + 1) / 3200.0, 1)  # 1 rev/s for 2 s
    tr = simulate(p, sched, 2.5)
    travel = tr.carriage_position[-1] - p.carriage_start_m
    assert tr.screw_angle[-1] == pytest.approx(4 * math.pi, rel=1e-4)
    assert travel == pytest.approx(2 * 0.020, rel=1e-4)
    assert travel == pytest.approx(p.lead_m * tr.screw_angle[-1] / (2 * math.pi), abs=1e-7)
    assert tr.motor_angle[-1] == pytest.approx(tr.screw_angle[-1], abs=1e-4)


@pytest.mark.parametrize("r", [0.5, 0.9, 1.0, 1.3])
def test_lateral_whirl_follows_the_unbalance_response_of_the_first_bending_mode(r):
    # A soft screw (f_1 = 6 Hz, zeta 0.1) so that the stepper reaches r = W / w_1
    # around 1; at constant speed the modal amplitude is e r^2 / |1 - r^2 + 2 j zeta r|
    # (rotating unbalance, Thomson ch. 3). 3 %: the speed ripple of microstepping.
    p = drive(microsteps=16, lateral_frequency_hz=6.0, lateral_damping_ratio=0.1)
    v = r * 2 * math.pi * 6.0
    sched = StepSchedule.linear_ramp(0.0, v, 100.0, p.microstep_angle_rad, hold_s=2.0)
    tr = simulate(p, sched, sched.times[-1])
    q = tr.lateral_displacement[-1000:]
    expected = whirl_amplitude(v, 6.0, 0.1, p.unbalance_eccentricity_m)
    assert np.ptp(q) / 2 == pytest.approx(expected, rel=0.03)


def test_accelerometer_sees_the_step_rate():
    # Full step at 10 rad/s: 318 steps/s; each step's torque pulse reacts on the frame,
    # so the structural acceleration has its largest line at the step rate.
    p = drive()
    v = 10.0
    sched = StepSchedule.linear_ramp(0.0, v, 100.0, p.microstep_angle_rad, hold_s=1.5)
    fs = 5000.0
    tr = simulate(p, sched, sched.times[-1], fs_out=fs)
    a = tr.accel_structure[-5000:]
    spec = np.abs(np.fft.rfft(a - a.mean()))
    f = np.fft.rfftfreq(a.size, 1 / fs)
    assert f[np.argmax(spec)] == pytest.approx(v / p.step_angle_rad, abs=1.0)
    # the motor alone has the reaction part too, and no screw channels
    trm = simulate(motor(), sched, 0.2)
    assert np.std(trm.accel_structure) > 0
    assert trm.screw_angle is None and trm.lateral_displacement is None


# ------------------------------------------------------------------ energy, fidelity
@pytest.mark.parametrize("system", ["motor", "drive"])
def test_energy_balance_closes_over_a_run(system):
    # electrical input = copper loss + mechanical losses + change of kinetic and stored
    # (magnetic, detent, elastic) energy. The phase circuits are integrated exactly and
    # the mechanics by velocity Verlet with trapezoidal loss accounting: the residual is
    # second order in dt: at the default 50 us 0.3 % (motor) and 0.6 % (drive) of the
    # mechanical throughput, falling 4x per halving of dt (docs/simulator.md). Damped
    # (B = 0.01) so that the mechanical side carries 11-16 % of the input: with the
    # bearings alone the motor's is 0.1 % and the ratio below would test nothing.
    p = DriveParams.from_rig(RIG, system=system, **DAMPED)
    sched = StepSchedule.linear_ramp(10.0, 20.0, 20.0, p.microstep_angle_rad, hold_s=0.2)
    tr = simulate(p, sched, sched.times[-1] + 0.2)
    assert not tr.stalled
    resid = tr.energy_residual()[-1]
    e_in = tr.energy_electrical[-1] - tr.energy_electrical[0]
    mech = (tr.energy_friction[-1] - tr.energy_friction[0]
            + tr.energy_kinetic[-1] - tr.energy_kinetic[0])
    assert abs(resid) < 0.01 * e_in  # the 1 %
    assert abs(resid) < 1e-2 * mech
    assert mech > 0.02 * e_in  # the mechanical side is not negligible in this run


def test_energy_balance_closes_with_the_switching_chopper():
    p = motor(microsteps=16)
    sched = StepSchedule.linear_ramp(2.0, 20.0, 40.0, p.microstep_angle_rad)
    tr = simulate(p, sched, sched.times[-1], chopper="switching")
    resid = tr.energy_residual()[-1]
    mech = tr.energy_friction[-1] + tr.energy_kinetic[-1]
    assert abs(resid) < 1e-3 * mech


@pytest.mark.parametrize(("decay", "tol_steps"), [("fast", 0.15), ("mixed", 0.6)])
def test_averaged_and_switching_choppers_agree_on_a_ramp(decay, tol_steps):
    # 1/16 step, ramp 2 -> 25 rad/s. The averaged model assumes a decay fast enough to
    # follow falling set-points: with fast decay the two agree to 0.15 full step (0.05
    # measured), with the TB6560's 25 % mixed decay to 0.6 (0.42 measured; slow decay
    # cannot pull the current down on falling microsteps, so the switching rotor lags
    # more: 0.88 with pure slow decay).
    # Damped (B = 0.01) to compare the current waveforms: with the bearings alone the
    # rotor's own lightly damped swing about the field amplifies any difference
    # (0.40 and 0.91 full step at the rig's B = 2.1e-5).
    p = motor(microsteps=16, decay=decay, **DAMPED)
    sched = StepSchedule.linear_ramp(2.0, 25.0, 25.0, p.microstep_angle_rad)
    ta = simulate(p, sched, sched.times[-1] + 0.1)
    ts = simulate(p, sched, sched.times[-1] + 0.1, chopper="switching")
    assert not ta.stalled and not ts.stalled
    diff = np.abs(ta.motor_angle - ts.motor_angle) / p.step_angle_rad
    assert diff.max() < tol_steps
    assert ts.dt == pytest.approx(1 / (20e3 * 40))


def test_simulation_is_deterministic_and_chunks_equal_one_long_run():
    p = drive()
    sched = StepSchedule.linear_ramp(10.0, 40.0, 30.0, p.microstep_angle_rad)
    t_end = 0.6
    long = simulate(p, sched, t_end)
    again = simulate(p, sched, t_end)
    fields = ("motor_angle", "motor_velocity", "phase_a_current", "phase_b_voltage",
              "screw_angle", "carriage_position", "accel_structure", "energy_electrical",
              "energy_friction", "lateral_displacement")
    for f in fields:
        assert np.array_equal(getattr(long, f), getattr(again, f))
    # closed-loop style: 10 ms chunks, each continuing from the previous final state
    parts = []
    state, t = None, 0.0
    while t < t_end - 1e-12:
        tr = simulate(p, sched, t + 0.01, initial_state=state, t_start=t)
        parts.append(tr)
        state, t = tr.final_state, tr.t_end
    for f in fields + ("t",):
        joined = np.concatenate([getattr(q, f) for q in parts])
        np.testing.assert_array_equal(joined, getattr(long, f))
    # the state survives pickling (process pools) and continues identically
    import pickle

    mid = simulate(p, sched, 0.3)
    rest = simulate(p, sched, t_end, initial_state=pickle.loads(pickle.dumps(mid.final_state)),
                    t_start=mid.t_end)
    np.testing.assert_array_equal(np.r_[mid.motor_angle, rest.motor_angle], long.motor_angle)
    # a progress callback runs the kernel in blocks: same result
    seen = []
    prog = simulate(p, sched, t_end, progress=seen.append)
    assert seen[-1] == 1.0
    assert np.array_equal(prog.motor_angle, long.motor_angle)


def test_switching_chunks_equal_one_long_run():
    p = motor(microsteps=8)
    sched = StepSchedule.linear_ramp(2.0, 20.0, 100.0, p.microstep_angle_rad)
    long = simulate(p, sched, 0.05, chopper="switching")
    a = simulate(p, sched, 0.02, chopper="switching")
    b = simulate(p, sched, 0.05, chopper="switching", initial_state=a.final_state,
                 t_start=a.t_end)
    np.testing.assert_array_equal(np.r_[a.phase_a_current, b.phase_a_current],
                                  long.phase_a_current)


def test_the_pure_python_loop_is_the_same_model():
    # the benchmark's baseline: the kernel's source run by CPython gives the same numbers
    p = drive()
    st = DriveState.at_rest(p)
    sched = StepSchedule(np.array([0.0003, 0.0011]), 1)
    outs = []
    for fn in (K.run, K.run_python):
        s = np.array(st.values)
        si = np.array([0, 0, 0, -1], dtype=np.int64)
        out = np.empty((3, K.N_O))
        fn(p._vector(), *current_table(1), s, si, sched.times, sched.directions, 0, 60, 20,
           st.dt, out, True, K.CH_AVERAGED)
        outs.append(out)
    np.testing.assert_allclose(outs[0], outs[1], rtol=1e-12, atol=1e-15)


def test_standstill_reduction_disable_and_trajectory_helpers():
    p = motor(standstill_current_fraction=0.5, standstill_delay_s=0.05)
    tr = simulate(p, one_step(0.01), 0.2)
    # full current; the regulated current droops by g e while the rotor rings
    # (g = 2.1e-3 S, |e| < 4 V here)
    assert abs(tr.phase_a_current[50]) == pytest.approx(3.0, rel=5e-3)
    assert np.hypot(tr.phase_a_current[-1], tr.phase_b_current[-1]) == \
        pytest.approx(1.5 * math.sqrt(2), rel=1e-4)  # less the droop g e, as above
    off = simulate(motor(enabled=False), one_step(0.01), 0.05)
    assert np.all(np.abs(off.phase_a_current[10:]) < 1e-6)
    assert np.all(off.commanded_angle[20:] > 0) and abs(off.motor_angle[-1]) < 1e-3
    frame = tr.to_frame()
    assert frame.index.name == "t" and "motor_angle" in frame and "screw_angle" not in frame
    assert frame.attrs["units"]["motor_torque"] == "N m"
    import matplotlib.pyplot as plt

    ax = tr.plot()
    assert ax.get_ylabel() == "angle [rad]"
    plt.close("all")
    assert tr.final_state.motor_angle == tr.final_state.values[0]
    assert tr.final_state.commanded(p) == pytest.approx(p.step_angle_rad)
    e_a, e_b = back_emf(0.0, 10.0, 0.5, 50)
    assert (float(e_a), float(e_b)) == (0.0, 5.0)
    assert float(friction_torque(2.0, 0.1, 0.0, 1.0)) == pytest.approx(0.2)


@pytest.mark.parametrize("chopper", ["switching", "none", "averaged", "ideal"])
def test_disabled_driver_does_not_brake_a_spinning_rotor(chopper):
    # A disabled TB6560 turns its bridge off (high impedance): the winding is never
    # shorted. A current left in it decays through the body diodes against the supply
    # (fast decay, L di/dt = -V - R i - e) and then stays at zero while the back EMF
    # k_m w = 0.64 * 30 = 19 V is below the 24 V supply. The decay ends before
    # t0 = (L/R) ln(1 + R i0 / (V - |e|max)) = 4.1 ms * ln(1 + 1.7 * 2 / 4.9) = 2.2 ms;
    # we look from 3 ms on. Before the fix the "none" and "switching" choppers shorted
    # the winding (slow decay / zero voltage) and drove 1-3.7 A of braking current.
    p = drive(enabled=False)
    fs = 20000.0
    st = DriveState.at_rest(p, chopper=chopper, fs_out=fs)
    v = np.array(st.values)
    v[K.S_OM] = v[K.S_OMS] = 30.0
    v[K.S_VC] = 30.0 * p.gamma_m_per_rad
    v[K.S_IA] = 2.0  # a current left in phase A when the driver was disabled
    st = DriveState(t=st.t, step_index=st.step_index, dt=st.dt, system=st.system,
                    chopper=chopper, microstep_index=0, values=v)
    tr = simulate(p, StepSchedule.empty(), 0.01, chopper=chopper, initial_state=st, fs_out=fs)
    late = tr.t >= 0.003
    i = np.hypot(tr.phase_a_current, tr.phase_b_current)[late]
    # bridge models clamp the diode decay at exactly zero; the averaged model's fast
    # current loop relaxes to zero with tau_c, far below 1 uA after 3 ms
    assert np.max(i) < (1e-6 if chopper == "averaged" else 1e-300)
    assert tr.motor_velocity[late][0] > 20.0  # still spinning: the EMF was present
    assert np.all(np.abs(tr.phase_a_voltage) <= p.supply_voltage_v + 1e-9)


def test_linear_ramp_pulses_follow_the_closed_form():
    # pulse n at t_n = (-f0 + sqrt(f0^2 + 2 a n)) / a (AVR446): the commanded
    # velocity (pulse rate) rises linearly from v0 at the ramp rate, then holds v1
    alpha = 0.01
    sched = StepSchedule.linear_ramp(5.0, 25.0, 50.0, alpha, hold_s=0.1)
    t = sched.times
    rate = alpha / np.diff(t)
    mid = 0.5 * (t[1:] + t[:-1])
    ramp = mid < 0.4 - 1e-3
    np.testing.assert_allclose(rate[ramp], 5.0 + 50.0 * mid[ramp], rtol=2e-3)
    np.testing.assert_allclose(rate[-20:], 25.0, rtol=1e-9)
    assert t[-1] == pytest.approx(0.4 + 0.1, abs=alpha / 25.0)
    assert len(StepSchedule.empty()) == 0


def test_t_end_is_rounded_up_to_the_output_grid():
    tr = simulate(motor(), StepSchedule.empty(), 0.0105)
    assert tr.t_end == pytest.approx(0.011) and len(tr.t) == 11
    assert tr.dt == pytest.approx(50e-6)
    # the step is the largest divisor of the output period not above 50 us
    assert simulate(motor(), StepSchedule.empty(), 0.01, fs_out=333.0).dt * 333.0 == \
        pytest.approx(1 / math.ceil(1 / (333.0 * 50e-6)))


# ------------------------------------------------------------------ errors
def test_errors_name_the_parameter_and_the_fix():
    p = motor()
    empty = StepSchedule.empty()
    with pytest.raises(ParameterError, match="unknown DriveParams field"):
        motor(no_such=1.0)
    with pytest.raises(ParameterError, match="unknown DriveParams field"):
        p.replace(no_such=1.0)
    with pytest.raises(ParameterError, match="system = 'bench'"):
        DriveParams.from_rig(RIG, system="bench")
    with pytest.raises(ParameterError, match="system = 'x'"):
        p.replace(system="x")
    with pytest.raises(ParameterError, match="must be a vibelab.rig.Rig or a path"):
        DriveParams.from_rig(3.0)
    import dataclasses

    with pytest.raises(ParameterError, match=r"needs the rig's \[screw\]"):
        DriveParams.from_rig(dataclasses.replace(RIG, screw=None), system="drive")
    with pytest.raises(ParameterError, match=r"has no \[motor\]"):
        DriveParams.from_rig(dataclasses.replace(RIG, motor=None))
    bare = DriveParams.from_rig(dataclasses.replace(RIG, screw=None), system="motor")
    with pytest.raises(ParameterError, match="needs the screw field"):
        bare.replace(system="drive")
    with pytest.raises(ParameterError, match="microsteps = 3"):
        p.replace(microsteps=3)
    with pytest.raises(ParameterError, match="multiple of 4"):
        p.replace(steps_per_rev=201)
    with pytest.raises(ParameterError, match="decay = 'medium'"):
        p.replace(decay="medium")
    with pytest.raises(ParameterError, match="chopper_mode"):
        p.replace(chopper_mode="random")
    with pytest.raises(ParameterError, match="resistance_ohm must be > 0"):
        p.replace(resistance_ohm=0.0)
    with pytest.raises(ParameterError, match="detent_torque_nm must be >= 0"):
        p.replace(detent_torque_nm=-1.0)
    with pytest.raises(ParameterError, match="must be a number"):
        p.replace(inductance_h="7 mH")
    with pytest.raises(ParameterError, match="must be finite"):
        p.replace(load_torque_nm=math.inf)
    with pytest.raises(ParameterError, match="standstill_current_fraction must be <= 1"):
        p.replace(standstill_current_fraction=1.5)
    with pytest.raises(ParameterError, match="carriage_start_m must be <= 1.22"):
        drive(carriage_start_m=2.0)
    with pytest.raises(ParameterError, match="must be sorted"):
        StepSchedule(np.array([0.2, 0.1]))
    with pytest.raises(ParameterError, match="must be finite"):
        StepSchedule(np.array([np.nan]))
    with pytest.raises(ParameterError, match="2 time.* but 1 direction"):
        StepSchedule(np.array([0.1, 0.2]), np.array([1]))
    with pytest.raises(ParameterError, match=r"\+1 or -1"):
        StepSchedule(np.array([0.1]), np.array([2]))
    with pytest.raises(ParameterError, match="linear_ramp needs"):
        StepSchedule.linear_ramp(10.0, 5.0, 1.0, 0.01)
    with pytest.raises(ParameterError, match="chopper = 'pwm'"):
        simulate(p, empty, 0.01, chopper="pwm")
    with pytest.raises(ParameterError, match="currents = 'some'"):
        DriveState.at_rest(p, currents="some")
    with pytest.raises(ParameterError, match="does not divide the output period"):
        simulate(p, empty, 0.01, dt=3e-5)
    with pytest.raises(ParameterError, match="dt must be a positive step"):
        simulate(p, empty, 0.01, dt=-1.0)
    with pytest.raises(ParameterError, match="not on the integration grid"):
        simulate(p, empty, 0.01, t_start=1.234567e-5)
    with pytest.raises(ParameterError, match="params must be DriveParams"):
        simulate(RIG, empty, 0.01)
    with pytest.raises(ParameterError, match="schedule must be a StepSchedule"):
        simulate(p, [0.1], 0.01)
    with pytest.raises(ParameterError, match="t_end must be a finite number"):
        simulate(p, empty, math.nan)
    with pytest.raises(ParameterError, match="fs_out must be positive"):
        simulate(p, empty, 0.01, fs_out=-1.0)
    with pytest.raises(ParameterError, match="must be after t_start"):
        simulate(p, empty, 0.0)
    tr = simulate(p, empty, 0.01)
    with pytest.raises(ParameterError, match="initial_state must be a DriveState"):
        simulate(p, empty, 0.02, initial_state=object(), t_start=0.01)
    with pytest.raises(ParameterError, match="initial_state is for system='motor'"):
        simulate(p, empty, 0.02, initial_state=tr.final_state, t_start=0.01,
                 chopper="ideal")
    with pytest.raises(ParameterError, match="initial_state has dt"):
        simulate(p, empty, 0.02, initial_state=tr.final_state, t_start=0.01, dt=2.5e-5)
    with pytest.raises(ParameterError, match="is not initial_state.t"):
        simulate(p, empty, 0.05, initial_state=tr.final_state, t_start=0.02)
    with pytest.raises(ParameterError, match="microsteps = 3"):
        current_table(3)
    # a step far too coarse for the rotor's 240 Hz ring diverges, and says so
    with pytest.raises(SimulationError, match="diverged"):
        simulate(p, one_step(), 5.0, fs_out=100.0, dt=0.01)
    assert issubclass(ParameterError, VibelabError)


def test_averaged_chopper_step_equals_a_fine_ode_integration():
    # Second implementation: the averaged chopper's continuous law
    # L di/dt = clip(e + R i + L (i_ref - i)/tau_c, -V, V) - R i - e, integrated by
    # scipy's RK45 at tight tolerance, against the kernel's closed-form pieces with their
    # exact switch times (random states, set-points, back EMFs and step lengths).
    from scipy.integrate import solve_ivp

    r, ind, tc, vs = 1.7, 7e-3, 5e-5, 24.0
    lt = ind / tc
    rng = np.random.default_rng(7)
    for _ in range(60):
        i0, iref = rng.uniform(-4, 4), rng.uniform(-3, 3)
        e, h = rng.uniform(-30, 30), rng.uniform(1e-6, 5e-5)

        def f(t, y, iref=iref, e=e):
            return [(np.clip(e + r * y[0] + lt * (iref - y[0]), -vs, vs) - r * y[0] - e) / ind]

        ref = solve_ivp(f, (0, h), [i0], rtol=1e-11, atol=1e-13, max_step=h / 500).y[0, -1]
        i1 = K._averaged_phase_py(i0, iref, e, h, r, ind / r, tc, lt, 1 / r, 1 / (r - lt), vs,
                                  math.exp(-h * r / ind), -math.expm1(-h * r / ind),
                                  math.exp(-h / tc))[0]
        # 1e-6 A: the ODE solver's error at the clip's kink
        assert i1 == pytest.approx(ref, abs=1e-6)


def test_axial_stiffness_follows_the_carriage_position():
    # At constant speed the nut carries, on average, the linear bearing's force
    # F = C_LB v + F_c sgn_eps(v), so its mean axial deflection gamma th_s - (x - x0) is
    # F / k_ax(x) with 1/k_ax = x / (E A) + 1/k_nut + 1/k_bearing (thesis eq. 3.1 applied
    # axially): it grows with the nut's distance from the thrust bearing. The microsteps
    # shake the carriage axially (tens of N), so F is averaged over the sampled velocity
    # (10 kHz, 1.2 s) rather than taken at the mean speed.
    defl = {}
    for x0 in (0.2, 1.0):
        p = drive(microsteps=16, carriage_start_m=x0)
        sched = StepSchedule.linear_ramp(0.0, 2 * math.pi, 20.0, p.microstep_angle_rad,
                                         hold_s=1.5)
        tr = simulate(p, sched, sched.times[-1], fs_out=10_000.0)
        tail = slice(len(tr.t) - 12_000, None)
        x = tr.carriage_position[tail]
        v = tr.carriage_velocity[tail]
        d = p.gamma_m_per_rad * tr.screw_angle[tail] - (x - x0)
        ev = p.gamma_m_per_rad * p.coulomb_smoothing_rad_s
        force = (p.linear_bearing_damping_n_s_per_m * v
                 + p.linear_bearing_friction_n * v / np.sqrt(v * v + ev * ev))
        ea = p.youngs_modulus_pa * math.pi * p.screw_root_diameter_m**2 / 4
        compliance = (x / ea + 1 / p.nut_axial_stiffness_n_per_m
                      + 1 / p.bearing_axial_stiffness_n_per_m)
        # 3 %: the sampled average of the oscillating force
        assert np.mean(d / compliance) == pytest.approx(np.mean(force), rel=0.03)
        defl[x0] = np.mean(d)
    assert defl[1.0] > 1.5 * defl[0.2]
