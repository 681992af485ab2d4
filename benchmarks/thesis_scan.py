"""Which damping and phase current bring the sourced twin to the thesis's measurements.

    .venv/bin/python benchmarks/thesis_scan.py          # the table of docs/simulator.md 7.8
    .venv/bin/python benchmarks/thesis_scan.py --quick  # the stall scans only

The forward side of calibrating the twin to the thesis (``data/rig.toml``, the sourced
values): three parameters the datasheet does not give are varied on
``vibelab.io.manifests.thesis_rig()``:

* ``motor_viscous_nm_s_per_rad`` B, the rotor's viscous drag: the bearings' 2.1e-5 plus
  an iron-loss-like (eddy current) term the sourced twin leaves out;
* ``screw_bearing_viscous_nm_s_per_rad`` C_BB, the screw side's viscous drag (eq. 3.3;
  the nut, seals and linear bearings reflected to the screw), sourced 5e-4 (assumed);
* ``current_a``, the driver's phase current set-point (the TB6560's switches; the motor
  is rated 3 A).

1. Motor: for each phase current, the stall velocity (commanded velocity at the first
   pole slip of a 10 -> 110 rad/s ramp at 2.5 rad/s^2, pulses on the firmware's 4 us
   grid, averaged chopper) over a grid of B, then B bisected on the branch above the
   mid-band cliff (docs/simulator.md section 4) to the thesis's 56.7 rad/s.
2. Drive: with each motor solution, C_BB bisected to the thesis's 62.85 rad/s.
3. At each solution, the displacement validation (200 full steps from rest at each
   velocity, thesis Fig. 5-4: perfect below 22.8, fails above 28.6 rad/s) and the
   max-jump curve (``vibelab.drive.experiments.max_jump``, 0.5 rad/s bisection) against
   Tables 5-2 and 5-3.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from vibelab.drive import DriveParams, StepSchedule, simulate
from vibelab.drive.experiments import SimOptions, max_jump
from vibelab.io.manifests import thesis_rig
from vibelab.thesis_data import FIG_5_4_BANDS, STALL_VELOCITY, TABLE_5_2, TABLE_5_3

RIG = thesis_rig()
V0, V1, RATE = 10.0, 110.0, 2.5
CURRENTS = (3.0, 2.5, 2.0)
B_GRID = (2.1e-5, 1e-3, 2e-3, 3e-3, 4e-3, 5e-3, 6e-3, 8e-3, 1e-2, 1.25e-2, 1.5e-2, 2e-2,
          3e-2)
CBB_GRID = (1e-4, 5e-4, 2e-3, 5e-3, 1e-2, 2e-2, 4e-2)
#: Rotor drags at which the drive is scanned: the sourced, around the motor's cliff
#: (section 1's table), and the motor's fit.
DRIVE_B = (2.1e-5, 3e-3, 4.5e-3, 7e-3, 1e-2, 1.49e-2)
JUMP_FROM = {"motor": (0.0, 8.0, 16.0, 24.0), "drive": (0.0, 8.0, 16.0, 24.0, 32.0)}
DISPLACEMENT_V = tuple(np.arange(1.0, 40.01, 1.0))


def _q(sched: StepSchedule) -> StepSchedule:
    return StepSchedule(np.round(sched.times / 4e-6) * 4e-6, 1)


def stall(system: str, **ov) -> float:
    """Commanded velocity at the first pole slip of the slow ramp [rad/s] (inf: none)."""
    p = DriveParams.from_rig(RIG, system=system, **ov)
    s = _q(StepSchedule.linear_ramp(V0, V1, RATE, p.microstep_angle_rad))
    tr = simulate(p, s, s.times[-1])
    return float("inf") if tr.stall_time is None else V0 + RATE * tr.stall_time


def solve(f, lo: float, hi: float, target: float, tol: float = 0.1) -> tuple[float, float]:
    """Bisection of a decreasing ``f`` on [lo, hi] to ``f = target`` within ``tol``
    (geometric: the parameters span decades). Returns (x, f(x))."""
    f_lo, f_hi = f(lo), f(hi)
    if not f_lo >= target >= f_hi:
        return float("nan"), float("nan")
    x, fx = lo, f_lo
    for _ in range(30):
        x = float(np.sqrt(lo * hi))
        fx = f(x)
        if abs(fx - target) <= tol:
            break
        lo, hi = (x, hi) if fx > target else (lo, x)
    return x, fx


def displacement_bands(**ov) -> tuple[float | None, float | None]:
    """Fig. 5-4 on the twin: (the first velocity whose 200-step move from rest loses a
    step, the velocity from which every move does) [rad/s]; None: none on the grid."""
    p = DriveParams.from_rig(RIG, system="motor", **ov)
    lost = []
    for v in DISPLACEMENT_V:
        times = 0.05 + np.arange(200) * p.step_angle_rad / v
        s = _q(StepSchedule(times, 1))
        tr = simulate(p, s, times[-1] + 0.3)
        lost.append(bool(tr.stalled))
    lost = np.array(lost)
    first = float(DISPLACEMENT_V[int(np.argmax(lost))]) if lost.any() else None
    tail = np.flatnonzero(~lost)
    fails = None if tail.size and tail[-1] == lost.size - 1 else \
        float(DISPLACEMENT_V[tail[-1] + 1]) if tail.size else float(DISPLACEMENT_V[0])
    return first, fails


def jumps(system: str, **ov) -> list:
    """Largest jump survived from each initial velocity (Tables 5-2/5-3's difference)."""
    out = []
    for v0 in JUMP_FROM[system]:
        m = max_jump(RIG, system, v0, SimOptions(drive_overrides=ov or None))
        out.append(m.max_jump_rad_s)
    return out


def _table_jumps(system: str) -> list:
    t = TABLE_5_2 if system == "motor" else TABLE_5_3
    v, d = t["initial_velocity_rad_s"], t["difference_rad_s"]
    return [d[v.index(x)] if x in v else None for x in JUMP_FROM[system]]


def _fmt(x, spec=".1f"):
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "none" if x is None or np.isnan(x) else "> 110"
    return format(x, spec)


def main(argv=None) -> int:
    quick = "--quick" in (argv if argv is not None else sys.argv[1:])
    t0 = time.perf_counter()
    target_m = STALL_VELOCITY["motor"]["stall_rad_s"]
    target_d = STALL_VELOCITY["drive"]["stall_rad_s"]
    print(f"sourced twin: motor stall {stall('motor'):.1f}, drive {stall('drive'):.1f} rad/s "
          f"(thesis {target_m}, {target_d})\n")
    print("1. motor stall [rad/s] over B [N m s/rad] and phase current [A]\n")
    print("| B | " + " | ".join(f"{i:g} A" for i in CURRENTS) + " |")
    print("|---|" + "---|" * len(CURRENTS))
    grid = {i: [stall("motor", motor_viscous_nm_s_per_rad=b, current_a=i) for b in B_GRID]
            for i in CURRENTS}
    for k, b in enumerate(B_GRID):
        print(f"| {b:g} | " + " | ".join(_fmt(grid[i][k]) for i in CURRENTS) + " |")
    solutions = []
    for i in CURRENTS:
        s = np.array(grid[i])
        # the branch above the cliff: from the largest stall on, decreasing with B
        top = int(np.argmax(np.where(np.isfinite(s), s, 1e9)))
        below = [k for k in range(top, len(B_GRID)) if s[k] < target_m]
        if not below or s[top] < target_m:
            continue
        k = below[0]
        b, v = solve(lambda x, i=i: stall("motor", motor_viscous_nm_s_per_rad=x, current_a=i),
                     B_GRID[k - 1], B_GRID[k], target_m)
        solutions.append({"current_a": i, "motor_viscous_nm_s_per_rad": b, "motor_stall": v})
    print("\n2. drive stall [rad/s] over B and C_BB [N m s/rad] (3 A), and the C_BB that "
          "gives 62.85 on the branch above the drive's cliff\n")
    print("| B | motor stall | " + " | ".join(f"C_BB {c:g}" for c in CBB_GRID)
          + " | C_BB for 62.85 | drive stall |")
    print("|---|---|" + "---|" * len(CBB_GRID) + "---|---|")
    drive_fits = []
    for b in DRIVE_B:
        row = [stall("drive", motor_viscous_nm_s_per_rad=b, screw_bearing_viscous_nm_s_per_rad=c)
               for c in CBB_GRID]
        arr = np.array(row)
        c, v = float("nan"), float("nan")
        top = int(np.argmax(np.where(np.isfinite(arr), arr, 1e9)))
        below = [k for k in range(top, len(CBB_GRID)) if arr[k] < target_d]
        if below and arr[top] >= target_d and below[0] > 0:
            k = below[0]
            c, v = solve(lambda x, b=b: stall("drive", motor_viscous_nm_s_per_rad=b,
                                              screw_bearing_viscous_nm_s_per_rad=x),
                         CBB_GRID[k - 1], CBB_GRID[k], target_d)
            drive_fits.append({"current_a": 3.0, "motor_viscous_nm_s_per_rad": b,
                               "screw_bearing_viscous_nm_s_per_rad": c, "drive_stall": v})
        print(f"| {b:.3g} | {_fmt(stall('motor', motor_viscous_nm_s_per_rad=b))} | "
              + " | ".join(_fmt(x) for x in row) + f" | {_fmt(c, '.3g')} | {_fmt(v)} |")
    for sol in solutions:  # the motor's fits on the drive, at the sourced C_BB
        sol["screw_bearing_viscous_nm_s_per_rad"] = float("nan")
    if quick:
        print(f"\n{time.perf_counter() - t0:.0f} s")
        return 0
    print("\n3. at each solution: displacement bands (Fig. 5-4) and max jumps (Tables 5-2/5-3)"
          "\n")
    print("| twin | perfect below / fails above [rad/s] | motor jump from "
          + "/".join(f"{v:g}" for v in JUMP_FROM["motor"]) + " | drive jump from "
          + "/".join(f"{v:g}" for v in JUMP_FROM["drive"]) + " |")
    print("|---|---|---|---|")
    rows = [("thesis", (FIG_5_4_BANDS["perfect_below_rad_s"], FIG_5_4_BANDS["fails_above_rad_s"]),
             _table_jumps("motor"), _table_jumps("drive")),
            ("sourced", displacement_bands(), jumps("motor"), jumps("drive"))]
    for sol in solutions[:1] + drive_fits[:1]:
        ov = {"motor_viscous_nm_s_per_rad": sol["motor_viscous_nm_s_per_rad"],
              "current_a": sol["current_a"]}
        dov = dict(ov)
        if np.isfinite(sol["screw_bearing_viscous_nm_s_per_rad"]):
            dov["screw_bearing_viscous_nm_s_per_rad"] = sol["screw_bearing_viscous_nm_s_per_rad"]
        rows.append((f"I {sol['current_a']:g} A, B {sol['motor_viscous_nm_s_per_rad']:.3g}, "
                     f"C_BB {_fmt(sol['screw_bearing_viscous_nm_s_per_rad'], '.3g')}",
                     displacement_bands(**ov), jumps("motor", **ov), jumps("drive", **dov)))
    for name, (lo, hi), jm, jd in rows:
        print(f"| {name} | {_fmt(lo)} / {_fmt(hi)} | {' / '.join(_fmt(x) for x in jm)} | "
              f"{' / '.join(_fmt(x) for x in jd)} |")
    print(f"\n{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
