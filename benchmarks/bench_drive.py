"""Speed of the drive simulator: simulated seconds per wall second, compiled vs pure Python.

A ``max_velocity``-like run (thesis section 4.2: a slow linear ramp of the step rate until
the rotor loses synchronism and beyond) on the thesis rig, ``system="drive"``, averaged
chopper, default step (``vibelab.drive.DEFAULT_DT_S``). The baseline is the *same* model:
the integrator's source (``vibelab.drive._kernel.run_py``) executed by CPython
(``_kernel.run_python``) instead of its numba compilation (``_kernel.run``), timed in the
same run on a shorter piece of the same ramp (it is ~1000x slower).

Targets: >= 500x real time and >= 10x the pure-Python loop.

    .venv/bin/python benchmarks/bench_drive.py

CPU time (``time.process_time``) is reported next to wall time: on a shared machine the
wall time also counts other processes.
"""

from __future__ import annotations

import time

import numpy as np

from vibelab.drive import DriveParams, StepSchedule, simulate
from vibelab.drive import _kernel as K
from vibelab.io.manifests import thesis_rig


def timed(repeat, *args, **kwargs):
    """Best wall and CPU time of ``simulate(*args, **kwargs)`` over ``repeat`` runs."""
    best_wall = best_cpu = np.inf
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        out = simulate(*args, **kwargs)
        best_wall = min(best_wall, time.perf_counter() - w0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    return out, best_wall, best_cpu


def main():
    rig = thesis_rig()
    print(f"{'system':7s} {'chopper':10s} {'kernel':8s} {'sim [s]':>8s} {'wall [s]':>9s} "
          f"{'x real time (wall)':>19s} {'x real time (cpu)':>18s}")
    results = {}
    for system, chopper in (("drive", "averaged"), ("motor", "averaged"),
                            ("drive", "switching")):
        p = DriveParams.from_rig(rig, system=system)
        sched = StepSchedule.linear_ramp(10.0, 100.0, 5.0, p.microstep_angle_rad)
        t_end = sched.times[-1] if chopper == "averaged" else 2.0
        simulate(p, sched, 0.01, chopper=chopper)  # compile / load the cache
        tr, wall, cpu = timed(3, p, sched, t_end, chopper=chopper)
        if (system, chopper) == ("drive", "averaged"):
            dt_main = tr.dt
        sim = tr.t_end - tr.t_start
        print(f"{system:7s} {chopper:10s} {'numba':8s} {sim:8.2f} {wall:9.3f} "
              f"{sim / wall:19.0f} {sim / cpu:18.0f}")
        results[(system, chopper, "numba")] = (sim / wall, sim / cpu)
        if chopper != "averaged":
            continue
        # the same model, same ramp, run by CPython on its first 0.1 s
        original = K.run
        K.run = K.run_python
        try:
            t_py = 0.1
            _, wall_py, cpu_py = timed(1, p, sched, t_py, chopper=chopper)
        finally:
            K.run = original
        # compiled on the same 0.1 s, for a like-for-like ratio
        _, wall_nb, cpu_nb = timed(5, p, sched, t_py, chopper=chopper)
        print(f"{system:7s} {chopper:10s} {'python':8s} {t_py:8.2f} {wall_py:9.3f} "
              f"{t_py / wall_py:19.2f} {t_py / cpu_py:18.2f}")
        print(f"{'':7s} {'':10s} compiled / pure Python on the same 0.1 s: "
              f"{cpu_py / cpu_nb:.0f}x (cpu), {wall_py / wall_nb:.0f}x (wall)")
        results[(system, chopper, "ratio")] = cpu_py / cpu_nb
    rt = results[("drive", "averaged", "numba")][1]
    ratio = results[("drive", "averaged", "ratio")]
    print()
    print(f"drive, averaged chopper, dt = {dt_main * 1e6:.0f} us: {rt:.0f}x real time (cpu) "
          f"[target >= 500], {ratio:.0f}x the pure-Python loop [target >= 10]")


if __name__ == "__main__":
    main()
