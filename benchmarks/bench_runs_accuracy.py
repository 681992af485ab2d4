"""Runs as a bench records them: the encoder-only campaign against the one with its command.

Writes the thesis campaign twice with the same seed (``vibelab simulate campaign``,
with and without ``--with-command``: the same physics and sensor samples), identifies
both (``vibelab identify``) and prints, per system, the stall, the max-jump points and
the PPF parameters of each with their relative difference, and the wall time of each
identification. The encoder-only form must be within 3 % of the other.

Usage (from the repository root)::

    .venv/bin/python benchmarks/bench_runs_accuracy.py            # ~1 min
    .venv/bin/python benchmarks/bench_runs_accuracy.py --seed 7
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

from vibelab.rig import SYSTEMS

VIBELAB = [sys.executable, "-m", "vibelab"]
PPF_KEYS = ("omega_max_rad_s", "k_ppf", "alpha_rate", "dead_zone",
            "acceleration_rad_s_per_step", "acceleration_rad_s2")


def _run(args):
    subprocess.run([*VIBELAB, *args], check=True, stdout=subprocess.DEVNULL)


def _rel(a, b):
    if a is None or b is None:
        return "-" if a == b else "differs"
    return f"{100 * abs(a - b) / max(abs(b), 1e-12):.2f} %"


def main(argv=None) -> int:
    """Simulate, identify and compare; exit 1 when a figure differs by more than 3 %."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=2014)
    ap.add_argument("--rig", default="data/rig.toml")
    a = ap.parse_args(argv)
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        out = {}
        for form, flag in (("command", ["--with-command"]), ("bench", [])):
            camp = tmp / f"camp_{form}"
            _run(["simulate", "campaign", "--rig", a.rig, "--out", str(camp),
                  "--seed", str(a.seed), *flag])
            t0 = time.perf_counter()
            _run(["identify", str(camp), "--out", str(tmp / f"out_{form}")])
            wall = time.perf_counter() - t0
            res = json.loads((tmp / f"out_{form}" / "results.json").read_text())
            ppf = {s: tomllib.loads((tmp / f"out_{form}" / f"ppf_{s}.toml").read_text())
                   .get("ppf", {}) for s in SYSTEMS
                   if (tmp / f"out_{form}" / f"ppf_{s}.toml").is_file()}
            out[form] = (res, ppf, wall)
        print(f"identify wall time: with command {out['command'][2]:.1f} s, encoder only "
              f"{out['bench'][2]:.1f} s")
        for system in SYSTEMS:
            full, bench = (out[f][0]["systems"][system] for f in ("command", "bench"))
            print(f"\n{system}")
            rows = [("stall_velocity_rad_s", full["stall_velocity_rad_s"],
                     bench["stall_velocity_rad_s"])]
            jf = {p["initial_velocity_rad_s"]: p["max_survived_jump_rad_s"]
                  for p in full["max_jump_curve"]}
            jb = {p["initial_velocity_rad_s"]: p["max_survived_jump_rad_s"]
                  for p in bench["max_jump_curve"]}
            rows += [(f"max jump at v0 = {v:g}", jf[v], jb.get(v)) for v in sorted(jf)]
            pf, pb = (out[f][1].get(system, {}) for f in ("command", "bench"))
            rows += [(f"ppf {k}", pf.get(k), pb.get(k)) for k in PPF_KEYS if k in pf]
            for name, x, y in rows:
                print(f"  {name:36s} {x!s:>22s} {y!s:>22s}  {_rel(y, x)}")
                if isinstance(x, int | float) and isinstance(y, int | float) and x:
                    worst = max(worst, abs(y - x) / abs(x))
                elif x != y:
                    worst = float("inf")
    print(f"\nlargest relative difference: {100 * worst:.2f} % (target <= 3 %)")
    return 0 if worst <= 0.03 else 1


if __name__ == "__main__":
    raise SystemExit(main())
