"""One model of the drive line: the simulated modes are the predicted ones.

:func:`vibelab.mechanics.screw.axial_chain` (shaft, thrust bearing and nut in series,
the screw's axial mass by Rayleigh) and
:func:`vibelab.mechanics.screw.drive_chain_frequencies` are used by the simulator
(``vibelab.drive``) and by the prediction (``vibelab.modal.predict``). The simulated
drive, rung by a single step, rings at the predicted frequencies.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vibelab.drive import DriveParams, DriveState, StepSchedule, simulate
from vibelab.drive import _kernel as K
from vibelab.io.manifests import thesis_rig
from vibelab.mechanics.screw import axial_chain
from vibelab.modal import predict as T

RIG = thesis_rig()
# the linear, undamped chain: no Coulomb terms (their smooth sign is a large viscous
# damping near standstill), an ideal nut, no modal damping
LINEAR = dict(torsional_damping_ratio=0.0, axial_damping_ratio=0.0, motor_coulomb_nm=0.0,
              screw_bearing_coulomb_nm=0.0, linear_bearing_friction_n=0.0,
              nut_efficiency=1.0, motor_viscous_nm_s_per_rad=0.0,
              screw_bearing_viscous_nm_s_per_rad=0.0, linear_bearing_damping_n_s_per_m=0.0,
              decay_conductance_s=0.0)


def _peak(f, spec, near):
    """Frequency of the largest line within +/-5 % of ``near``, parabolic on the log. [Hz]"""
    sel = np.flatnonzero((f > 0.95 * near) & (f < 1.05 * near))
    k = sel[np.argmax(spec[sel])]
    a, b, c = np.log(spec[k - 1:k + 2])
    return f[k] + 0.5 * (a - c) / (a - 2 * b + c) * (f[1] - f[0])


def test_prediction_and_simulator_use_the_same_chain():
    p = DriveParams.from_rig(RIG, system="drive")
    np.testing.assert_allclose(T.rig_drive_chain_frequencies(RIG), p.chain_frequencies(),
                               rtol=1e-12)
    # the prediction's single-DOF axial mode (screw held in rotation) is the same chain
    kax, me = p.axial_chain()
    f_ax = math.sqrt(kax / (p.carriage_mass_kg + me)) / (2 * math.pi)
    assert float(T.rig_axial_frequencies(RIG, [0.61])[0]) == pytest.approx(f_ax, rel=1e-12)


def test_screw_axial_mass_by_hand():
    # rigid nut and bearings: Rao's spring mass, m' (x/3 + L - x), and m' L/3 fixed-fixed
    k, m = axial_chain(0.4, 1.2, False, 5e7, math.inf, math.inf, 2.0)
    assert (k, m) == (pytest.approx(5e7 / 0.4), pytest.approx(2.0 * (0.4 / 3 + 0.8)))
    assert axial_chain(0.4, 1.2, True, 5e7, math.inf, math.inf, 2.0)[1] == pytest.approx(0.8)
    # a nut as compliant as the shaft segment: the nut point moves half the carriage's
    # deflection, r_s = 1/2, m = m' (x (1/4)/3 + (L - x) / 4)
    k, m = axial_chain(0.4, 1.2, False, 5e7, 5e7 / 0.4, math.inf, 2.0)
    assert k == pytest.approx(5e7 / 0.8)
    assert m == pytest.approx(2.0 * (0.4 * 0.25 / 3 + 0.8 * 0.25))
    assert axial_chain(0.0, 1.2, False, 5e7, math.inf, math.inf, 2.0) == (math.inf, 0.0)


def test_simulated_torsional_and_axial_modes_equal_the_prediction_within_1_percent():
    p = DriveParams.from_rig(RIG, system="drive", **LINEAR)
    predicted = T.rig_drive_chain_frequencies(RIG)
    fs = 20_000.0
    # small-signal: the rotor at rest, struck (0.5 rad/s, a swing of 2 % of a step: a
    # full step would swing on the detent's nonlinearity, 1.6 % stiffer on average)
    st = DriveState.at_rest(p, fs_out=fs)
    v = np.array(st.values)
    v[K.S_OM] = 0.5
    st = DriveState(t=st.t, step_index=st.step_index, dt=st.dt, system=st.system,
                    chopper=st.chopper, microstep_index=0, values=v)
    tr = simulate(p, StepSchedule.empty(), 0.5, fs_out=fs, initial_state=st)
    twist = tr.motor_angle - tr.screw_angle
    axial = p.gamma_m_per_rad * tr.screw_angle - (tr.carriage_position - p.carriage_start_m)
    n = 8 * twist.size  # zero-padded: 0.25 Hz bins

    def spectrum(x):
        x = (x - x.mean()) * np.hanning(x.size)
        return np.fft.rfftfreq(n, 1 / fs), np.abs(np.fft.rfft(x, n))

    f, s_rot = spectrum(tr.motor_angle)
    _, s_tw = spectrum(twist)
    _, s_ax = spectrum(axial)
    found = [_peak(f, s_rot, predicted[0]), _peak(f, s_tw + s_ax, predicted[1]),
             _peak(f, s_tw + s_ax, predicted[2])]
    # 1 %: the bound; Verlet's phase error (w dt)^2/24 is 0.4 % at 674 Hz and
    # 50 us
    np.testing.assert_allclose(found, predicted, rtol=0.01)
