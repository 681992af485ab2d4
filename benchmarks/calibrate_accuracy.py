"""Round trip of the twin's calibration: perturbed rigs -> campaign -> identify -> calibrate.

Three rigs are perturbed from ``data/rig.toml`` (the calibration is not told how); each
writes a reduced simulated campaign (as a bench records it), which ``identify``
analyses; ``calibrate`` fits the twin to those results, starting from
``data/rig.toml``. Printed per rig: the fitted parameters against the truth, and the
fitted twin's stall, ring frequency and max-jump curve against the perturbed rig's own
twin (each measured the same way, :func:`vibelab.twin.calibrate.simulate_targets`;
target: within 5 %); the wall time of each calibration with ``--jobs 2`` (the process
pool ``identify`` uses) and the machine's load; with ``--dask``, the first rig's
calibration again on a Dask ``LocalCluster`` of 2 workers and on 2 threads in this
process, the ratios, and what two processes of pure CPU work gain here at the time.

    .venv/bin/python benchmarks/calibrate_accuracy.py [--rigs 1-3] [--dask] [--quick]

``--quick`` fits with a smaller scan and fewer iterations (a smoke run, not the figure).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_pipeline import machine_speedup  # noqa: E402

from vibelab.drive import campaign  # noqa: E402
from vibelab.io.manifests import load_rig  # noqa: E402
from vibelab.pipeline import identify_campaign, simulation_executor  # noqa: E402
from vibelab.twin.calibrate import (  # noqa: E402
    PARAMETERS,
    _set_key,
    calibrate,
    campaign_targets,
    simulate_targets,
)

BASE = ROOT / "data" / "rig.toml"
#: The perturbations (factors on data/rig.toml's values; current on the rated 3 A).
PERTURBED = (
    {"rotor_inertia_kg_m2": 1.3, "current_a": 0.85, "detent_torque_nm": 1.4,
     "motor_viscous_nm_s_per_rad": 3.0, "carriage_mass_kg": 2.0},
    {"rotor_inertia_kg_m2": 0.8, "current_a": 1.1, "detent_torque_nm": 0.7,
     "motor_viscous_nm_s_per_rad": 0.5, "carriage_mass_kg": 0.6},
    {"rotor_inertia_kg_m2": 1.6, "current_a": 0.7, "detent_torque_nm": 1.0,
     "motor_viscous_nm_s_per_rad": 10.0, "carriage_mass_kg": 1.5},
)


def set_key(text: str, section: str, key: str, value: float) -> str:
    """rig.toml text with ``[section] key = value`` (replaced, or added), written as the
    calibration writes its fitted values."""
    return "\n".join(_set_key(text.splitlines(), section, key, f"{key} = {value!r}")) + "\n"

def load() -> str:
    try:
        return f"load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    except OSError:
        return "load unknown"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rigs", type=int, default=3)
    ap.add_argument("--dask", action="store_true")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    base = load_rig(BASE)
    base_text = BASE.read_text(encoding="utf-8")
    fit_kw = dict(scan_points=16, local_starts=1, max_iterations=4) if args.quick else {}
    worst = 0.0
    walls = []
    for n, factors in enumerate(PERTURBED[:args.rigs], 1):
        truth = {}
        text = base_text
        for name, f in factors.items():
            p = PARAMETERS[name]
            truth[name] = p.start(base) * f
            text = set_key(text, p.section, p.key, truth[name])
        with tempfile.TemporaryDirectory(prefix="vibelab-calbench-") as tmp:
            tmp = Path(tmp)
            rig_path = tmp / "rig.toml"
            rig_path.write_text(text, encoding="utf-8")
            t0 = time.perf_counter()
            campaign(rig_path, tmp / "campaign", seed=100 + n, reduced=True)
            t_sim = time.perf_counter() - t0
            t0 = time.perf_counter()
            res = identify_campaign(tmp / "campaign", tmp / "ident", jobs=2, report=False)
            t_id = time.perf_counter() - t0
            targets = campaign_targets(res.results, tmp / "campaign")
            print(f"\nrig {n}: {factors}")
            print(f"  campaign {t_sim:.0f} s, identify {t_id:.0f} s (--jobs 2), "
                  f"{len(targets)} targets; {load()}")
            t0 = time.perf_counter()
            with simulation_executor(2) as ex:
                cal = calibrate(base, targets, executor=ex, **fit_kw)
            wall = time.perf_counter() - t0
            walls.append(wall)
            print(f"  calibrate --jobs 2: {wall:.0f} s, {cal.evaluations} parameter sets, "
                  f"cost {cal.start_cost:.3g} -> {cal.cost:.3g}; {load()}")
            if args.dask and n == 1:  # the dispatch's overhead, measured once
                t0 = time.perf_counter()
                with simulation_executor(2, "local") as ex:
                    t1 = time.perf_counter()
                    cal_d = calibrate(base, targets, executor=ex, **fit_kw)
                wall_d = time.perf_counter() - t1
                print(f"  calibrate on a Dask LocalCluster (2 workers): {wall_d:.0f} s "
                      f"(+{t1 - t0:.0f} s start-up), speed-up x{wall / wall_d:.2f} over "
                      f"the process pool; same fit: {cal_d.overrides == cal.overrides}; "
                      f"{load()}")
                t0 = time.perf_counter()
                cal_t = calibrate(base, targets, threads=2, **fit_kw)
                wall_t = time.perf_counter() - t0
                print(f"  calibrate on 2 threads in this process: {wall_t:.0f} s, the pool "
                      f"x{wall_t / wall:.2f} and Dask x{wall_t / wall_d:.2f} its speed; same "
                      f"fit: {cal_t.overrides == cal.overrides}; two processes of pure CPU "
                      f"work gain x{machine_speedup(5_000_000):.2f} over one here now; "
                      f"{load()}")
            print(f"  {'parameter':30s} {'truth':>10s} {'fitted':>10s} {'+/- std':>10s} "
                  f"{'fit/truth':>9s}")
            for p in cal.parameters:
                # a parameter not perturbed has the base rig's value
                truth.setdefault(p.name, PARAMETERS[p.name].start(base))
                std = "undeterm." if not math.isfinite(p.std) else f"{p.std:.3g}"
                edge = f" (at {p.at_bound} bound)" if p.at_bound else ""
                print(f"  {p.name:30s} {truth[p.name]:10.4g} {p.value:10.4g} {std:>10s} "
                      f"{p.value / truth[p.name]:9.3f}{edge}")
            # the fitted twin against the perturbed rig's, measured the same way
            checks = [t for t in targets if t.name in ("stall_velocity_rad_s",
                                                       "ring_frequency_hz", "max_jump_rad_s")]
            true_v = simulate_targets(rig_path, checks)
            fit_v = simulate_targets(base, checks, cal.overrides)
            print(f"  {'quantity':44s} {'perturbed':>9s} {'fitted':>9s} {'diff':>7s}")
            for t, a, b in zip(checks, true_v, fit_v, strict=True):
                ref = a if t.name != "max_jump_rad_s" else a + t.at  # the target velocity
                d = (b - a) / abs(ref) if ref else float("nan")
                worst = max(worst, abs(d))
                print(f"  {t.label:44s} {a:9.3f} {b:9.3f} {100 * d:+6.1f}%")
    print(f"\nworst difference {100 * worst:.1f} % (target <= 5 %); calibration wall time "
          f"{min(walls):.0f}-{max(walls):.0f} s per campaign with --jobs 2 (target <= 600 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
