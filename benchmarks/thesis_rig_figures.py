"""The thesis rig's simulated figures next to the thesis's (docs/simulator.md, section 7).

    .venv/bin/python benchmarks/thesis_rig_figures.py            # tables and the figures
    .venv/bin/python benchmarks/thesis_rig_figures.py --no-jump  # without the max-jump table

Prints: the stall velocity (first pole slip) on a slow ramp (10 -> 150 rad/s at
2.5 rad/s^2, pulse times on the firmware's 4 us timer grid) at 18, 24 and 36 V, and the
ramp-then-hold check of it; the firmware's ``max_velocity``; the single-step ringing
against the drive line's modes; the slip band of 2 s holds at low speed; the
electrical-frequency line with a phase current offset; the screw's lateral modes and the
thesis's eq. 3.4; the 35 Hz account; the max-jump curve. Writes the figures
``docs/figures/synchronism_holds.png`` and ``docs/figures/low_speed.png``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from vibelab.drive import DriveParams, StepSchedule, simulate
from vibelab.drive.ballscrew import first_lateral_frequency
from vibelab.io.manifests import thesis_rig
from vibelab.io.output import save_figure
from vibelab.mechanics.beam import lateral_frequencies
from vibelab.mechanics.screw import screw_inertia
from vibelab.rig import SYSTEMS

RIG = thesis_rig()
FIG_DIR = Path(__file__).resolve().parents[1] / "docs" / "figures"
VOLTS = (18.0, 24.0, 36.0)


def _q(sched):
    return StepSchedule(np.round(sched.times / 4e-6) * 4e-6, 1)


def stall_velocity(p, v0=10.0, v1=150.0, rate=2.5):
    sched = _q(StepSchedule.linear_ramp(v0, v1, rate, p.microstep_angle_rad))
    tr = simulate(p, sched, sched.times[-1])
    return None if tr.stall_time is None else v0 + rate * tr.stall_time


def hold(p, v, rate=2.5, v0=10.0, hold_s=2.0):
    sched = _q(StepSchedule.linear_ramp(v0, v, rate, p.microstep_angle_rad, hold_s=hold_s))
    tr = simulate(p, sched, sched.times[-1])
    return tr, (tr.commanded_angle - tr.motor_angle) / p.step_angle_rad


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


def electrical_line(p, v, fs=5000.0):
    s = _q(StepSchedule.linear_ramp(0.5 * v, v, 50.0, p.microstep_angle_rad, hold_s=1.5))
    tr = simulate(p, s, s.times[-1], fs_out=fs)
    sel = tr.t > tr.t[-1] - 1.0
    fe = p.rotor_teeth * v / (2 * math.pi)
    line = 2 * abs(np.mean(tr.motor_velocity[sel] * np.exp(-2j * math.pi * fe * tr.t[sel])))
    return line, tr.stalled


def holds_low(p, v):
    s = _q(StepSchedule.linear_ramp(0.0, v, 200.0, p.microstep_angle_rad, hold_s=2.0))
    return not simulate(p, s, s.times[-1]).stalled


def main(argv=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    argv = sys.argv[1:] if argv is None else argv
    pm = DriveParams.from_rig(RIG, system="motor")
    pd = DriveParams.from_rig(RIG, system="drive")

    print("stall velocity = first pole slip on a slow ramp [rad/s] (thesis: motor 56.7, "
          "drive 62.85); 2 s holds at 0.97 / 1.03 of it: held? slipped?")
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for ax, p in zip(axes, (pm, pd), strict=True):
        for v in VOLTS:
            q = p.replace(supply_voltage_v=v)
            vs = stall_velocity(q)
            below, lag_b = hold(q, 0.97 * vs)
            above, lag_a = hold(q, 1.03 * vs)
            print(f"  {p.system:5s} {v:4.0f} V: {vs:6.2f}   hold {0.97 * vs:6.2f}: "
                  f"{'slipped' if below.stalled else 'held'} (max lag "
                  f"{np.abs(lag_b).max():.2f} steps)   hold {1.03 * vs:6.2f}: "
                  f"{'slipped' if above.stalled else 'held'}")
            if v == 24.0:
                ax.plot(below.t, lag_b, lw=0.6, label=f"held at 0.97 x {vs:.1f} rad/s")
                ax.plot(above.t, lag_a, lw=0.6, label=f"1.03 x {vs:.1f} rad/s: slips")
        ax.axhline(4.0, color="k", ls="--", lw=0.8, label="pole slip (4 full steps)")
        ax.set_ylim(-1, 8)
        ax.set_ylabel("lag [full steps]")
        ax.set_title(f"{p.system}, 24 V: ramp at 2.5 rad/s^2, then a 2 s hold")
        ax.legend(loc="upper left", fontsize=7)
    axes[-1].set_xlabel("t [s]")
    FIG_DIR.mkdir(parents=True, exist_ok=True)
    save_figure(fig, FIG_DIR / "synchronism_holds.png", dpi=110)
    plt.close(fig)

    try:
        from vibelab.drive.experiments import SimOptions, max_jump, max_velocity
    except ImportError:
        max_jump = max_velocity = None
    if max_velocity is not None:
        for p in (pm, pd):
            run = max_velocity(RIG, p.system, SimOptions(noise=False))
            v = None if run.stall_time is None else float(run.pulses.command_at(run.stall_time))
            print(f"  firmware max_velocity (approach 100 rad/s^2 to 30, then 2.5 rad/s^2), "
                  f"{p.system}: set-point at the slip {v}")

    modes = pd.chain_frequencies()
    fn = math.sqrt(pm.holding_stiffness_nm_per_rad() / pm.rotor_inertia_kg_m2) / (2 * math.pi)
    print(f"single-step ringing [Hz] (thesis: motor 35, BSS 138): motor {ring_frequency(pm):.1f} "
          f"(closed form with detent {fn:.1f}), drive {ring_frequency(pd):.1f}")
    print(f"  drive line modes [Hz] (mechanics.screw.drive_chain_frequencies): "
          f"{np.round(modes, 1)}")
    js_root = screw_inertia(pd.screw_root_diameter_m, pd.screw_length_m, pd.density_kg_m3)
    j_rigid = (pd.motor_side_inertia_kg_m2 + js_root + 0.5 * pd.coupling_inertia_kg_m2
               + pd.carriage_mass_kg * pd.gamma_m_per_rad ** 2)
    print(f"  rigid chain with the root-diameter screw inertia: "
          f"{math.sqrt(pd.holding_stiffness_nm_per_rad() / j_rigid) / (2 * math.pi):.1f} Hz")
    k1 = 50 * 2.4 / 4.5
    print("  thesis Appendix constants (km = 2.4/4.5, Jm = 1.5e-3, n = 50): "
          + ", ".join(f"{math.sqrt(k1 * i / 1.5e-3) / (2 * math.pi):.1f} Hz at {lab}"
                      for i, lab in ((3.0, "one phase 3 A"), (2.72, "2.72 A"),
                                     (3.0 * math.sqrt(2), "two-phase-on 3 A"))))

    print("2 s holds after a 200 rad/s^2 ramp, 1 to 10 rad/s in 0.25 (S = slipped):")
    vs = np.arange(1.0, 10.01, 0.25)
    bands = {}
    for name, p in (("motor", pm), ("drive", pd),
                    ("drive B=0.02", pd.replace(motor_viscous_nm_s_per_rad=0.02))):
        bands[name] = [holds_low(p, v) for v in vs]
        print(f"  {name:13s} " + "".join("." if h else "S" for h in bands[name]))
    print(f"  step rate = drive line mode {modes[0]:.1f} Hz at "
          f"{2 * math.pi * modes[0] / pd.steps_per_rev:.2f} rad/s; motor rotor "
          f"{ring_frequency(pm):.0f} Hz at {2 * math.pi * ring_frequency(pm) / 200:.2f} rad/s")

    print("rotor velocity at the electrical frequency N_r w / 2 pi, drive, 2 s hold [rad/s]:")
    sweep = np.arange(10.0, 17.01, 0.5)
    lines = {}
    for name, p in (("ideal", pd), ("offset 0.09 A", pd.replace(phase_current_offset_a=0.09)),
                    ("once-per-tooth cogging 1 % T_H",
                     pd.replace(detent_electrical_harmonic_nm=0.027))):
        lines[name] = [electrical_line(p, v)[0] for v in sweep]
        print(f"  {name:31s} " + " ".join(f"{a:.2f}" for a in lines[name]))
    v_res = 2 * math.pi * modes[0] / pd.rotor_teeth
    print(f"  (set-points {sweep[0]:g} ... {sweep[-1]:g}; electrical frequency = "
          f"{modes[0]:.1f} Hz mode at {v_res:.2f} rad/s)")

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6))
    for name, ok in bands.items():
        a1.plot(vs, np.where(ok, 0, 1) + 0.02 * list(bands).index(name), "o-", ms=3,
                label=name)
    a1.axvline(2 * math.pi * modes[0] / pd.steps_per_rev, color="k", ls="--", lw=0.8,
               label="step rate = drive line mode")
    a1.axvline(2 * math.pi * ring_frequency(pm) / 200, color="gray", ls=":", lw=0.8,
               label="step rate = motor rotor mode")
    a1.set_yticks([0, 1], ["held 2 s", "slipped"])
    a1.set_xlabel("set-point [rad/s]")
    a1.legend(fontsize=7)
    for name, amp in lines.items():
        a2.plot(sweep, amp, "o-", ms=3, label=name)
    a2.axvline(v_res, color="k", ls="--", lw=0.8, label="electrical frequency = mode")
    a2.set_xlabel("set-point [rad/s]")
    a2.set_ylabel("velocity line at N_r w [rad/s]")
    a2.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, FIG_DIR / "low_speed.png", dpi=110)
    plt.close(fig)

    print("screw first lateral mode (thesis critical velocity: 74 rad/s)")
    for mounting in ("fixed-supported", "supported-supported", "fixed-free", "fixed-fixed"):
        f = first_lateral_frequency(pd.screw_root_diameter_m, pd.screw_length_m, mounting,
                                    pd.youngs_modulus_pa, pd.density_kg_m3)
        print(f"  {mounting:20s} {f:6.2f} Hz = {2 * math.pi * f:6.1f} rad/s")
    d = pd.screw_diameter_m
    eq34 = math.pi * math.sqrt(pd.youngs_modulus_pa * math.pi * d**4 / 64
                               / (pd.density_kg_m3 * math.pi * d**2 / 4 * pd.screw_length_m))
    print(f"  thesis eq. 3.4 taken literally with d = {d * 1e3:.0f} mm: {eq34:.2f}")
    print(f"  second bending mode, fixed-supported Ø20: "
          f"{lateral_frequencies(0.02, 1.22, 'fixed-supported')[1]:.1f} Hz")

    if max_jump is None or "--no-jump" in argv:
        return
    print("max jump (largest target survived) [rad/s] from 0, 8, 16, 24, 32 rad/s")
    for system in SYSTEMS:
        for v in (24.0, 36.0):
            row = [max_jump(RIG, system, v0,
                            SimOptions(drive_overrides={"supply_voltage_v": v})).survived_rad_s
                   for v0 in (0.0, 8.0, 16.0, 24.0, 32.0)]
            print(f"  {system} {v:.0f} V: {row}")


if __name__ == "__main__":
    main()
