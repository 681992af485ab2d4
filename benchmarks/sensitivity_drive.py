"""Sensitivity of the thesis rig's stall velocity and max-jump curve to its assumptions.

    .venv/bin/python benchmarks/sensitivity_drive.py          # the table of docs/simulator.md
    .venv/bin/python benchmarks/sensitivity_drive.py --quick  # stall velocities only

Each row changes one assumed value of ``vibelab.io.manifests.thesis_rig()`` (rotor viscous
friction B, rotor inertia J, supply voltage, detent amplitude, Coulomb friction, the
full-step current, the decay mode) and prints, for the motor alone and the drive:

* the stall velocity: the commanded velocity at the first pole slip (the rotor 4 full
  steps from the command) on a ramp 10 -> 150 rad/s at 2.5 rad/s^2, pulse times on the
  firmware's 4 us grid, averaged chopper (the decay rows: also the switching chopper);
* the max-jump curve: ``vibelab.drive.experiments.max_jump`` (largest target survived,
  0.5 rad/s bisection) from 0, 8, 16 and 24 rad/s.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from vibelab.drive import DriveParams, StepSchedule, simulate
from vibelab.drive.experiments import SimOptions, max_jump
from vibelab.io.manifests import thesis_rig

RIG = thesis_rig()
V0, V1, RATE = 10.0, 150.0, 2.5
JUMP_FROM = (0.0, 8.0, 16.0, 24.0)


def stall_velocity(system: str, chopper: str = "averaged", **overrides) -> float | None:
    """Commanded velocity at the first pole slip of the slow ramp [rad/s] (None: none)."""
    p = DriveParams.from_rig(RIG, system=system, **overrides)
    sched = StepSchedule.linear_ramp(V0, V1, RATE, p.microstep_angle_rad)
    sched = StepSchedule(np.round(sched.times / 4e-6) * 4e-6, 1)
    tr = simulate(p, sched, sched.times[-1], chopper=chopper)
    return None if tr.stall_time is None else V0 + RATE * tr.stall_time


def jump_curve(system: str, **overrides) -> list:
    return [max_jump(RIG, system, v0, SimOptions(drive_overrides=overrides or None)).survived_rad_s
            for v0 in JUMP_FROM]


def rows():
    base = DriveParams.from_rig(RIG, system="motor")
    b, j, v = base.motor_viscous_nm_s_per_rad, base.rotor_inertia_kg_m2, base.supply_voltage_v
    td, tc, i = base.detent_torque_nm, base.motor_coulomb_nm, base.current_a
    out = [("baseline (B 2.1e-5, J 4.8e-5, 24 V, T_d 5 %, mixed decay)", {}, "averaged")]
    for f in (0.9, 1.1):
        out.append((f"B x {f}", dict(motor_viscous_nm_s_per_rad=f * b), "averaged"))
    for bb in (1e-3, 4e-3, 5e-3, 1e-2):
        out.append((f"B = {bb:g} (iron loss or another drag)",
                    dict(motor_viscous_nm_s_per_rad=bb), "averaged"))
    for f in (0.9, 1.1, 2.0):
        out.append((f"J x {f}", dict(rotor_inertia_kg_m2=f * j), "averaged"))
    for vv in (0.9 * v, 1.1 * v, 18.0, 30.0, 36.0):
        out.append((f"supply {vv:.1f} V", dict(supply_voltage_v=vv), "averaged"))
    for f, what in ((0.9, "x 0.9"), (1.1, "x 1.1"), (0.0, "= 0"), (2.0, "= 10 % of T_H")):
        out.append((f"detent {what}", dict(detent_torque_nm=f * td), "averaged"))
    for f in (0.9, 1.1):
        out.append((f"Coulomb x {f}", dict(motor_coulomb_nm=f * tc), "averaged"))
    out.append(("full step 71/71 % (not 100/100 %)", dict(current_a=i / np.sqrt(2)),
                "averaged"))
    for decay in ("slow", "fast"):
        out.append((f"decay {decay} (averaged)", dict(decay=decay), "averaged"))
    for decay in ("slow", "mixed", "fast"):
        out.append((f"decay {decay} (switching chopper)", dict(decay=decay), "switching"))
    return out


def _fmt(v):
    return "none" if v is None else f"{v:.1f}"


def main(argv=None):
    quick = "--quick" in (argv if argv is not None else sys.argv[1:])
    t0 = time.perf_counter()
    head = "| change | stall, motor [rad/s] | stall, drive [rad/s] |"
    if not quick:
        head += " max jump motor from 0/8/16/24 | max jump drive from 0/8/16/24 |"
    print(head)
    print("|---" * (3 if quick else 5) + "|")
    for name, ov, chopper in rows():
        sm, sd = stall_velocity("motor", chopper, **ov), stall_velocity("drive", chopper, **ov)
        line = f"| {name} | {_fmt(sm)} | {_fmt(sd)} |"
        if not quick:
            if chopper == "averaged":
                jm = " / ".join(_fmt(x) for x in jump_curve("motor", **ov))
                jd = " / ".join(_fmt(x) for x in jump_curve("drive", **ov))
            else:
                jm = jd = "-"
            line += f" {jm} | {jd} |"
        print(line, flush=True)
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
