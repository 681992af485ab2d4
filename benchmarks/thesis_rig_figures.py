"""The thesis rig's simulated figures next to the thesis's (docs/simulator.md, section 7).

    .venv/bin/python benchmarks/thesis_rig_figures.py

Stall velocity on a slow ramp (10 -> 100 rad/s at 2.5 rad/s^2, pulse times on the
firmware's 4 us timer grid), single-step ringing frequency, the screw's first lateral
mode, the lowest modes of the linearised drive, and the max-jump curve (through
``vibelab.drive.experiments.max_jump``).
"""

from __future__ import annotations

import math

import numpy as np

from vibelab.drive import DriveParams, StepSchedule, simulate
from vibelab.drive.ballscrew import (
    first_lateral_frequency,
    screw_axial_stiffness,
    screw_inertia,
    screw_torsional_stiffness,
    series_stiffness,
)
from vibelab.io.rig import thesis_rig


def stall_velocity(p, v0=10.0, v1=100.0, rate=2.5):
    sched = StepSchedule.linear_ramp(v0, v1, rate, p.microstep_angle_rad)
    sched = StepSchedule(np.round(sched.times / 4e-6) * 4e-6, 1)
    tr = simulate(p, sched, sched.times[-1])
    return None if tr.stall_time is None else v0 + rate * tr.stall_time


def ring_frequency(p):
    fs = 50_000.0
    tr = simulate(p, StepSchedule(np.array([0.0]), 1), 0.3, fs_out=fs)
    x = tr.motor_velocity
    zc = np.where(np.diff(np.signbit(x)))[0]
    tz = (zc + x[zc] / (x[zc] - x[zc + 1])) / fs
    amp = np.array([np.max(np.abs(x[zc[i]:zc[i + 1] + 1])) for i in range(len(zc) - 1)])
    f = 1.0 / (2.0 * np.diff(tz))
    late = (amp < 0.1 * amp.max()) & (amp > 0.02 * amp.max()) & (np.arange(amp.size)
                                                                  > np.argmax(amp))
    return float(np.median(f[late]))


def chain_modes(p, detent=True):
    g, x = p.gamma_m_per_rad, p.carriage_start_m
    ksc = series_stiffness(p.coupling_stiffness_nm_per_rad, float(screw_torsional_stiffness(
        x, p.screw_root_diameter_m, p.shear_modulus_pa)))
    kax = series_stiffness(float(screw_axial_stiffness(
        x, p.screw_root_diameter_m, p.youngs_modulus_pa, p.screw_length_m, p.mounting)),
        p.nut_axial_stiffness_n_per_m, p.bearing_axial_stiffness_n_per_m)
    km = p.holding_stiffness_nm_per_rad() if detent else p.rotor_teeth * p.holding_torque_nm
    m = np.diag([p.motor_side_inertia_kg_m2, p.screw_side_inertia_kg_m2, p.carriage_mass_kg])
    k = np.array([[km + ksc, -ksc, 0.0], [-ksc, ksc + kax * g * g, -kax * g],
                  [0.0, -kax * g, kax]])
    return np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(m, k)).real)) / (2 * math.pi)


def main():
    rig = thesis_rig()
    pm = DriveParams.from_rig(rig, system="motor")
    pd = DriveParams.from_rig(rig, system="drive")
    print("stall velocity, slow ramp [rad/s] (thesis: motor 56.7, drive 62.85)")
    for v in (pm.supply_voltage_v, 36.0):
        print(f"  {v:4.0f} V: motor {stall_velocity(pm.replace(supply_voltage_v=v)):.2f}, "
              f"drive {stall_velocity(pd.replace(supply_voltage_v=v)):.2f}")
    fn = math.sqrt(pm.holding_stiffness_nm_per_rad() / pm.rotor_inertia_kg_m2) / (2 * math.pi)
    print(f"single-step ringing [Hz] (thesis: motor 35, BSS 138): motor {ring_frequency(pm):.1f} "
          f"(closed form with detent {fn:.1f}), drive {ring_frequency(pd):.1f}")
    print(f"  drive chain modes [Hz]: with detent {np.round(chain_modes(pd), 1)}, "
          f"without {np.round(chain_modes(pd, detent=False), 1)}")
    js_root = screw_inertia(pd.screw_root_diameter_m, pd.screw_length_m, pd.density_kg_m3)
    j_rigid = (pd.motor_side_inertia_kg_m2 + js_root + 0.5 * pd.coupling_inertia_kg_m2
               + pd.carriage_mass_kg * pd.gamma_m_per_rad ** 2)
    print(f"  rigid chain with the root-diameter screw inertia: "
          f"{math.sqrt(pd.holding_stiffness_nm_per_rad() / j_rigid) / (2 * math.pi):.1f} Hz")
    print(f"  thesis Table 3-1 without N_r: sqrt(K_M I / J_M) / 2 pi = "
          f"{math.sqrt(3.2 * 2.0 / 1.25e-4) / (2 * math.pi):.1f} Hz (I = 2 A)")
    print("screw first lateral mode (thesis critical velocity: 74 rad/s)")
    for mounting in ("fixed-supported", "supported-supported", "fixed-free", "fixed-fixed"):
        f = first_lateral_frequency(pd.screw_root_diameter_m, pd.screw_length_m, mounting,
                                    pd.youngs_modulus_pa, pd.density_kg_m3)
        print(f"  {mounting:20s} {f:6.2f} Hz = {2 * math.pi * f:6.1f} rad/s")
    d = pd.screw_diameter_m
    eq34 = math.pi * math.sqrt(pd.youngs_modulus_pa * math.pi * d**4 / 64
                               / (pd.density_kg_m3 * math.pi * d**2 / 4 * pd.screw_length_m))
    print(f"  thesis eq. 3.4 taken literally with d = {d * 1e3:.0f} mm: {eq34:.1f}")
    try:
        from vibelab.drive.experiments import max_jump
    except ImportError:
        return
    print("max jump [rad/s] from 0, 8, 16, 24, 32 rad/s")
    for system in ("motor", "drive"):
        for v in (24.0, 36.0):
            row = [max_jump(rig, system, v0, drive_overrides={"supply_voltage_v": v}).survived_rad_s
                   for v0 in (0.0, 8.0, 16.0, 24.0, 32.0)]
            print(f"  {system} {v:.0f} V: {row}")


if __name__ == "__main__":
    main()
