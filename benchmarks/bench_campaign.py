"""Wall time of the full simulated campaign (`vibelab simulate campaign`) vs its budget.

Run: ``.venv/bin/python benchmarks/bench_campaign.py``. Prints the wall time of the
whole thesis programme for both systems (files, runs.toml, README) against the
issue's one-minute budget, the simulated seconds per wall second, and, as a baseline
measured in the same run, the wall time of one max_velocity drive run (30 -> 100 rad/s
at 2.5 rad/s^2, the longest single run).
"""

import tempfile
import time

from vibelab.drive import experiments as E
from vibelab.drive import programme


def main():
    E.single_step(None, "motor", E.SimOptions(noise=False))  # numba compile / cache load, not timed
    t = time.perf_counter()
    mv = E.max_velocity(None, "drive", seed=0)
    t_mv = time.perf_counter() - t
    with tempfile.TemporaryDirectory() as d:
        res = programme.campaign(None, d)
    print(f"campaign: {len(res.runs)} runs, {res.simulated_s:.1f} s simulated, "
          f"wall {res.elapsed_s:.2f} s = {res.elapsed_s / 60.0:.3f} of the 60 s budget")
    print(f"campaign: {res.simulated_s / res.elapsed_s:.0f} simulated s per wall s "
          "(incl. max-jump searches and file writing)")
    sim = float(mv.truth["t"][-1])
    print(f"baseline max_velocity drive run: {sim:.1f} s simulated in {t_mv:.3f} s "
          f"({sim / t_mv:.0f}x real time); campaign / baseline = {res.elapsed_s / t_mv:.1f}")
    for system, info in res.truth.items():
        print(f"{system}: stall at set-point {info.get('setpoint_at_stall_rad_s')} rad/s, "
              f"true velocity {info.get('true_velocity_at_stall_rad_s')} rad/s")
        for m in info.get("max_jump", []):
            print(f"  v0 {m.initial_velocity_rad_s:5.1f}  max jump {m.max_jump_rad_s}  "
                  f"(first stall at {m.stalled_rad_s})")


if __name__ == "__main__":
    main()
