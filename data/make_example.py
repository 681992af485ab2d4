"""Make ``data/example/run.tdms`` and ``data/rig.toml`` (seeded, synthetic; see data/README.md).

The file imitates what LabVIEW/DAQmx logs on the thesis bench (Cloutier 2014, chapter 4)
during a velocity run of the motor and screw, with the channel names of
:data:`vibelab.io.manifests.THESIS_RIG_TOML`:

* group ``Encoders`` at 1 kHz: ``Motor Encoder`` and ``Screw Encoder`` as int32 X4 counts
  (2400 counts/rev), and ``Velocity Setpoint`` in rad/s, with ``wf_increment``,
  ``wf_start_offset``, ``wf_start_time`` and ``unit_string``;
* group ``Analog`` at 5 kHz: ``Accel Bearing Y`` in Volts from physical channel
  ``Dev1/ai0`` (``NI_ChannelName``), quantised like the USB-6341 on +/-10 V (16 bit);
* 12 segments of 0.5 s, as a logging loop writes them.

The motion is a trapezoidal velocity profile (0 -> 60 rad/s in 2 s, 2 s hold, back to 0
in 2 s); the motor angle carries the full-step ripple of a 200-step motor, the screw
angle lags it through a coupling with a lightly damped 180 Hz torsional mode, and the
accelerometer sees the step-rate vibration, a 760 Hz structural resonance it excites,
and noise. Usage: ``python data/make_example.py`` (from the repository root).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

SEED = 2014
DURATION_S = 6.0
FS_ENC_HZ = 1000.0
FS_ACC_HZ = 5000.0
COUNTS_PER_REV = 2400
STEPS_PER_REV = 200
SENSITIVITY_V_PER_G = 0.00977
G0 = 9.80665
START_TIME = np.datetime64("2014-03-12T14:05:00.250", "us")


def velocity_profile(t):
    """Commanded velocity [rad/s]: ramp 2 s, hold 2 s, ramp down 2 s, peak 60 rad/s."""
    peak = 60.0
    return peak * np.clip(np.minimum(t / 2.0, (DURATION_S - t) / 2.0), 0.0, 1.0)


def motor_angle(t):
    """Motor angle [rad]: integral of the profile plus full-step ripple."""
    # closed-form integral of the trapezoid
    peak = 60.0
    a = peak / 2.0
    up = 0.5 * a * np.minimum(t, 2.0) ** 2
    hold = peak * np.clip(t - 2.0, 0.0, 2.0)
    td = np.clip(t - 4.0, 0.0, 2.0)
    down = peak * td - 0.5 * a * td**2
    theta = up + hold + down
    step = 2.0 * math.pi / STEPS_PER_REV
    ripple = 0.15 * step * np.sin(STEPS_PER_REV * theta)  # one ripple cycle per 4 steps
    return theta + ripple


def make(out_dir: Path) -> Path:
    """Write the example run into ``out_dir`` and return its path."""
    from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

    rng = np.random.default_rng(SEED)
    n_enc = int(DURATION_S * FS_ENC_HZ)
    n_acc = int(DURATION_S * FS_ACC_HZ)
    t_enc = np.arange(n_enc) / FS_ENC_HZ
    t_acc = np.arange(n_acc) / FS_ACC_HZ

    theta_m = motor_angle(t_enc)
    # coupling: screw lags by a twist that rings at 180 Hz after each velocity change
    accel = np.gradient(velocity_profile(t_enc), t_enc)
    wn, zeta = 2 * math.pi * 180.0, 0.03
    twist = np.zeros(n_enc)
    x, v = 0.0, 0.0
    dt = 1.0 / FS_ENC_HZ
    sub = 20
    for k in range(n_enc):  # semi-implicit Euler, 20 sub-steps per sample
        for _ in range(sub):
            acc = -2 * zeta * wn * v - wn**2 * (x - 2e-4 * accel[k])
            v += acc * dt / sub
            x += v * dt / sub
        twist[k] = x
    theta_s = theta_m - twist
    motor_counts = np.floor(theta_m * COUNTS_PER_REV / (2 * math.pi)).astype(np.int32)
    screw_counts = np.floor(theta_s * COUNTS_PER_REV / (2 * math.pi)).astype(np.int32)
    setpoint = velocity_profile(t_enc)

    # accelerometer [g]: step-rate vibration + excited resonance + noise
    omega = velocity_profile(t_acc)
    theta_a = motor_angle(t_acc)
    step_vib = 0.05 * (omega / 60.0) * np.sin(STEPS_PER_REV * theta_a)
    f_res = 760.0
    res_amp = 0.4 * np.exp(-(((omega * STEPS_PER_REV / (2 * math.pi)) - f_res) / 120.0) ** 2)
    resonance = res_amp * np.sin(2 * math.pi * f_res * t_acc + 0.3)
    accel_g = step_vib + resonance + 0.01 * rng.standard_normal(n_acc)
    volts = accel_g * SENSITIVITY_V_PER_G + 0.0015  # bias of the conditioner
    lsb = 20.0 / 2**16
    volts = np.round(volts / lsb) * lsb

    root = RootObject({
        "name": "example velocity run",
        "description": "synthetic run made by data/make_example.py (seed 2014); "
                       "not a measurement",
        "experiment": "velocity_validation",
        "setpoint_velocity_rad_s": 60.0,
        "operator": "vibelab",
    })
    enc_props = {"wf_increment": 1.0 / FS_ENC_HZ, "wf_start_offset": 0.0,
                 "wf_start_time": START_TIME, "wf_samples": 1}
    acc_props = {"wf_increment": 1.0 / FS_ACC_HZ, "wf_start_offset": 0.0,
                 "wf_start_time": START_TIME, "wf_samples": 1}
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "run.tdms"
    seg_s = 0.5
    with TdmsWriter(path) as w:
        for i in range(int(DURATION_S / seg_s)):
            e0, e1 = int(i * seg_s * FS_ENC_HZ), int((i + 1) * seg_s * FS_ENC_HZ)
            a0, a1 = int(i * seg_s * FS_ACC_HZ), int((i + 1) * seg_s * FS_ACC_HZ)
            first = i == 0
            objs = []
            if first:
                objs += [root, GroupObject("Encoders", {"counter_decoding": "X4"}),
                         GroupObject("Analog", {"ai_range_v": 10.0})]
            objs += [
                ChannelObject("Encoders", "Motor Encoder", motor_counts[e0:e1],
                              {**enc_props, "unit_string": "counts",
                               "NI_ChannelName": "Dev1/ctr0"} if first else None),
                ChannelObject("Encoders", "Screw Encoder", screw_counts[e0:e1],
                              {**enc_props, "unit_string": "counts",
                               "NI_ChannelName": "Dev1/ctr1"} if first else None),
                ChannelObject("Encoders", "Velocity Setpoint", setpoint[e0:e1],
                              {**enc_props, "unit_string": "rad/s"} if first else None),
                ChannelObject("Analog", "Accel Bearing Y", volts[a0:a1],
                              {**acc_props, "unit_string": "Volts",
                               "NI_ChannelName": "Dev1/ai0"} if first else None),
            ]
            w.write_segment(objs)
    return path


def write_rig(path: Path) -> Path:
    """``data/rig.toml``: exactly :data:`vibelab.io.manifests.THESIS_RIG_TOML`."""
    from vibelab.io.manifests import THESIS_RIG_TOML

    path.write_text(THESIS_RIG_TOML, encoding="utf-8")
    return path


if __name__ == "__main__":
    here = Path(__file__).resolve().parent
    print(make(here / "example"))
    print(write_rig(here / "rig.toml"))
