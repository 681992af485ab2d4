"""Synthetic modal test scenarios with known answers (seeded, generated on the fly).

* :func:`multimode_response` -- white-noise force through a sum of single-DOF modes
  (one input drives every mode, as an impact-free operating test does), discretised
  exactly (zero-order hold on the state space: poles map as z = exp(s dt), so the
  modal frequencies and damping of the sampled system are the continuous ones).
* :func:`runup` -- a run-up at constant angular acceleration: unbalance forces at
  1x and 2x the shaft angle, proportional to speed^2, through single-DOF modes, plus
  broadband noise rising with speed, with the encoder angle quantised to 2400
  counts/rev. A resonance of order k at f_n is met at the speed 2 pi f_n / k.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from vibelab.recording import Recording


def sdof_acceleration(force, fs, f_n, zeta, gain=1.0, method="zoh"):
    """Acceleration ``x''`` of ``x'' + 2 zeta w x' + w^2 x = gain F`` (F a force per mass)."""
    wn = 2 * np.pi * f_n
    # a / F = gain s^2 / (s^2 + 2 zeta w s + w^2): 0 at DC, gain far above resonance,
    # gain / (2 zeta) at resonance
    num, den, _ = signal.cont2discrete(([gain, 0.0, 0.0], [1.0, 2 * zeta * wn, wn**2]),
                                       1.0 / fs, method=method)
    return signal.lfilter(np.ravel(num), np.ravel(den), np.asarray(force, dtype=np.float64))


def sdof_displacement(force, fs, f_n, zeta, gain=1.0):
    """Displacement response ``gain w^2 / (s^2 + 2 zeta w s + w^2)`` (static gain ``gain``)."""
    wn = 2 * np.pi * f_n
    num, den, _ = signal.cont2discrete(([gain * wn**2], [1.0, 2 * zeta * wn, wn**2]),
                                       1.0 / fs, method="zoh")
    return signal.lfilter(np.ravel(num), np.ravel(den), np.asarray(force, dtype=np.float64))


#: (frequency [Hz], damping ratio, static gain) of the multi-mode scenario
MODES = ((37.0, 0.02, 1.0), (120.0, 0.01, 0.5), (250.0, 0.015, 0.8))


def multimode_response(seed=0, fs=1000.0, duration=120.0, modes=MODES, noise=0.0):
    """(force, response) of the modes to one white-noise force, plus output noise."""
    rng = np.random.default_rng(seed)
    n = int(fs * duration)
    force = rng.standard_normal(n)
    y = sum(sdof_displacement(force, fs, f, z, g) for f, z, g in modes)
    if noise:
        y = y + noise * np.std(y) * rng.standard_normal(n)
    return force, y


#: (frequency [Hz], damping, order, unbalance gain) of the run-up scenario's resonances
RUNUP_RESONANCES = ((35.0, 0.01, 1, 2e-5), (45.0, 0.015, 2, 2e-5))


def runup(seed=0, fs=2000.0, duration=60.0, w0=20.0, w1=300.0,
          resonances=RUNUP_RESONANCES, counts_per_rev=2400, noise=0.3):
    """(time, acceleration, quantised encoder angle, true speed) of a constant-rate run-up."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(fs * duration)) / fs
    alpha = (w1 - w0) / duration
    theta = w0 * t + 0.5 * alpha * t**2
    omega = w0 + alpha * t
    acc = np.zeros_like(t)
    for f_n, zeta, order, gain in resonances:
        force = gain * omega**2 * np.cos(order * theta)
        acc += sdof_acceleration(force, fs, f_n, zeta, method="foh")
    acc += noise * (1 + omega / 100) * rng.standard_normal(t.size)
    q = 2 * np.pi / counts_per_rev
    return t, acc, np.floor(theta / q) * q, omega


def runup_recording(seed=0, with_encoder=True, **kw) -> Recording:
    """The run-up as a Recording (accel_bearing_y [m/s^2], screw_angle [rad])."""
    t, acc, angle, _ = runup(seed, **kw)
    fs = 1.0 / (t[1] - t[0])
    if with_encoder:
        return Recording(np.column_stack([acc, angle]), fs, ["accel_bearing_y", "screw_angle"],
                         ["m/s^2", "rad"], meta={"source": "synthetic run-up"})
    return Recording(acc, fs, ["accel_bearing_y"], ["m/s^2"], meta={"source": "synthetic"})


SWEEP_LEVELS = np.arange(180.0, 262.0, 4.0)  #: plateau speeds of the stepped sweep [rad/s]


def stepped_sweep(seed=0, fs=2000.0, levels=SWEEP_LEVELS, dwell=2.0,
                  ramp=20.0, f_n=35.0, zeta=0.02, gain=2e-5, counts_per_rev=2400,
                  noise=0.3):
    """A ``vibration_sweep``-like run: constant-speed plateaus joined by ramps [rad/s^2],
    1x unbalance through one mode at f_n. Returns (acceleration, angle, speed profile)."""
    rng = np.random.default_rng(seed)
    speeds = [levels[0]]
    for v_prev, v in zip(levels[:-1], levels[1:], strict=True):
        n_ramp = int(abs(v - v_prev) / ramp * fs)
        speeds.append(np.linspace(v_prev, v, n_ramp, endpoint=False))
        speeds.append(np.full(int(dwell * fs), v))
    omega = np.concatenate([np.full(int(dwell * fs), levels[0])] + speeds[1:])
    theta = np.cumsum(omega) / fs
    acc = sdof_acceleration(gain * omega**2 * np.cos(theta), fs, f_n, zeta, method="foh")
    acc += noise * rng.standard_normal(omega.size)
    q = 2 * np.pi / counts_per_rev
    return acc, np.floor(theta / q) * q, omega


def stepped_sweep_recording(seed=0, **kw) -> Recording:
    """:func:`stepped_sweep` as a Recording with the commanded velocity."""
    acc, angle, omega = stepped_sweep(seed, **kw)
    return Recording(np.column_stack([acc, angle, omega]), kw.get("fs", 2000.0),
                     ["accel_bearing_y", "screw_angle", "command_velocity"],
                     ["m/s^2", "rad", "rad/s"], meta={"source": "synthetic stepped sweep"})
