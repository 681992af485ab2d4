"""Convergence study of the drive integrator's step size (docs/simulator.md, section 4).

Runs the thesis rig with decreasing ``dt`` and compares each run with a reference at
``dt = 1 us``: a single full step from rest (motor alone and drive), and a slow ramp to
loss of synchronism (both systems, averaged chopper). Prints one table row per dt.

    .venv/bin/python benchmarks/convergence_drive.py
"""

from __future__ import annotations

import time

import numpy as np

from vibelab.drive import DriveParams, StepSchedule, simulate
from vibelab.io.manifests import thesis_rig
from vibelab.rig import SYSTEMS

DTS = (100e-6, 50e-6, 25e-6, 10e-6, 5e-6)
DT_REF = 1e-6
FS = 10_000.0


def single_step(params, dt):
    sched = StepSchedule(np.array([0.0101]), 1)
    return simulate(params, sched, 0.3, fs_out=FS, dt=dt)


V0, V1, RATE = 10.0, 120.0, 20.0


def ramp(params, dt):
    # pulse times on the firmware's 4 us timer grid (vibelab.drive.firmware), which seeds
    # the instabilities physically instead of by the integrator's rounding
    sched = StepSchedule.linear_ramp(V0, V1, RATE, params.microstep_angle_rad)
    sched = StepSchedule(np.round(sched.times / 4e-6) * 4e-6, 1)
    return simulate(params, sched, sched.times[-1], fs_out=1000.0, dt=dt)


def stall_velocity(tr):
    """Commanded velocity at the stall (the ramp's, exactly). [rad/s]"""
    return float("nan") if tr.stall_time is None else V0 + RATE * tr.stall_time


def ring_frequency(tr, params):
    """Median ring-down frequency of the motor velocity at 2-10 % of its peak (small, but
    well above the Coulomb smoothing width). [Hz]"""
    x = tr.motor_velocity
    zc = np.where(np.diff(np.signbit(x)))[0]
    tz = (zc + x[zc] / (x[zc] - x[zc + 1])) / tr.fs_out
    amp = np.array([np.max(np.abs(x[zc[i]:zc[i + 1] + 1])) for i in range(len(zc) - 1)])
    f = 1.0 / (2.0 * np.diff(tz))
    late = (amp < 0.1 * amp.max()) & (amp > 0.02 * amp.max()) & (np.arange(amp.size)
                                                                  > np.argmax(amp))
    return float(np.median(f[late]))


def main():
    rig = thesis_rig()
    print(f"{'system':7s} {'dt [us]':>8s} {'step: max|dth| [% step]':>24s} "
          f"{'ring f [Hz]':>12s} {'ramp: stall v [rad/s]':>22s} "
          f"{'ramp: energy resid [% of E_mech]':>33s} {'wall [s]':>9s}")
    for system in SYSTEMS:
        p = DriveParams.from_rig(rig, system=system)
        ref_step = single_step(p, DT_REF)
        ref_ramp = ramp(p, DT_REF)
        for dt in DTS + (DT_REF,):
            t0 = time.perf_counter()
            st = single_step(p, dt)
            rp = ramp(p, dt)
            wall = time.perf_counter() - t0
            err = np.max(np.abs(st.motor_angle - ref_step.motor_angle)) / p.step_angle_rad
            n = len(rp.t) if rp.stall_time is None else int(rp.stall_time * rp.fs_out) - 5
            r = rp.energy_residual()[n - 1]
            mech = (rp.energy_friction[n - 1] - rp.energy_friction[0]
                    + rp.energy_kinetic[n - 1] - rp.energy_kinetic[0])
            print(f"{system:7s} {dt * 1e6:8.1f} {100 * err:24.3f} {ring_frequency(st, p):12.3f} "
                  f"{stall_velocity(rp):22.3f} {100 * r / mech:33.4f} {wall:9.2f}")
        print(f"{system:7s} reference stall velocity at dt = {DT_REF * 1e6:.0f} us: "
              f"{stall_velocity(ref_ramp):.2f} rad/s")


if __name__ == "__main__":
    main()
