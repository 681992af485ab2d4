"""Is each system's ``best_controller`` a step response whose rotor truly held?

For an identified campaign (``vibelab identify CAMPAIGN --out OUT``), re-simulates every
``step_response`` run from its parameters and seed (file properties and ``runs.toml``,
the PPF it ran with included: ``ppf_avoid_bands_rad_s``) and judges it from the true
rotor angle, independently of the verdict code: held = no pole slip of the simulator
and the true angle never 4 full steps from the commanded steps, and within one full step
of the set-point at the end. Prints one row per run (the verdict ``identify`` gave next
to the truth) and the ``best_controller`` of each system with its true outcome.

    .venv/bin/python benchmarks/best_controller_truth.py CAMPAIGN OUT

A few seconds per run (16 in the example campaign).
"""

from __future__ import annotations

import argparse
import json
import tomllib
from pathlib import Path

import numpy as np

from vibelab.rig import SYSTEMS


def _truth(campaign: Path, entry: dict) -> dict:
    import vibelab.io as vio
    from vibelab.drive import experiments as ex

    rig = str(campaign / "rig.toml")
    params = dict(entry["params"])
    rec = vio.read(campaign / entry["file"], rig=rig)
    rec = rec if not isinstance(rec, dict) else next(iter(rec.values()))
    seed = int(rec.meta["file_properties"]["seed"])
    flat = params.pop("ppf_avoid_bands_rad_s", None)
    if isinstance(flat, str):
        flat = json.loads(flat)
    if flat:
        params["avoid_bands_rad_s"] = tuple(zip(flat[::2], flat[1::2], strict=True))
    params.pop("daq_rate_hz", None)
    run = ex.run_experiment("step_response", rig, entry["system"], params, seed=seed)
    a = run.step_angle_rad
    t = np.asarray(run.truth["t"])
    th = np.asarray(run.truth["motor_angle"])
    lag = float(np.max(np.abs(run.pulses.steps_at(t) * run.pulses.alpha - th)) / a)
    final = float((params.get("setpoint_rad", 20.0) - th[-1]) / a)
    slipped = run.stall_time is not None or lag >= 4.0
    held = not slipped and abs(final) <= 1.0
    return {"lag": lag, "final": final, "slip": run.stall_time, "held": held,
            "what": "held" if held else "slipped" if slipped else "in step, short"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign", type=Path)
    ap.add_argument("out", type=Path, help="the identify --out folder (results.json)")
    args = ap.parse_args(argv)
    runs = tomllib.loads((args.campaign / "runs.toml").read_text())["runs"]
    details = json.loads((args.out / "details.json").read_text())
    results = json.loads((args.out / "results.json").read_text())
    truths = {}
    print(f"{'file':30s} {'kp':>5} {'kd':>5} {'dz':>5} {'verdict':12s} {'settle_s':>8} | "
          f"{'true lag':>8} {'final':>7} truth")
    for system in SYSTEMS:
        table = {r["file"]: r for r in (details["systems"].get(system, {}).get(
            "summary", {}).get("controller_table") or [])}
        for e in runs:
            if e["experiment"] != "step_response" or e["system"] != system:
                continue
            tr = truths[e["file"]] = _truth(args.campaign, e)
            row = table.get(e["file"], {})
            ts = row.get("settling_time_s")
            print(f"{e['file']:30s} {e['params']['kp']:5g} {e['params'].get('kd', 0):5g} "
                  f"{e['params'].get('dead_zone', 500):5g} {str(row.get('stability')):12s} "
                  f"{'-' if ts is None else f'{ts:.3f}':>8} | {tr['lag']:8.2f} "
                  f"{tr['final']:7.2f} {tr['what']}")
    for system, entry in results["systems"].items():
        best = entry.get("best_controller")
        if best is None:
            print(f"{system}: best_controller none")
            continue
        tr = truths.get(best["file"])
        print(f"{system}: best_controller {best['file']} ({best['controller']}, kp "
              f"{best['kp']:g}, kd {best['kd']:g}, settling {best['settling_time_s']:.3f} s):"
              f" {'HELD' if tr and tr['held'] else 'NOT HELD'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
