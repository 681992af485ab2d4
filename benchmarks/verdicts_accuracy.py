"""Accuracy of the identification's verdicts against the simulated rotor's truth.

* ``jump``: max_acceleration runs around the max-jump edge of the thesis rig's motor
  (every initial velocity of the campaign's grid, targets 3 below to 1 above the edge),
  judged by :func:`vibelab.identify.limits.max_acceleration` from the encoder file, and by
  the end-sample rule it replaced (:func:`end_sample_rule`), each against the
  truth: the true rotor angle's lag behind the commanded angle moved a whole electrical
  period (4 full steps) from its pole before the jump.
* ``inertia``: the single step's rotor inertia over a grid of rotor inertias and supply
  voltages, against the simulated rig's.

Run from the repository root: ``.venv/bin/python benchmarks/verdicts_accuracy.py``
(``--only jump`` or ``--only inertia``).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from vibelab.drive import experiments as ex
from vibelab.identify import analyse_run
from vibelab.io import read_all, thesis_rig


def true_slip_after(run, t_from: float) -> bool:
    """Whether the true lag moved 4 full steps from its pole at ``t_from`` [s]."""
    t = np.asarray(run.truth["t"])
    lag = (np.asarray(run.truth["commanded_angle"]) - np.asarray(run.truth["motor_angle"])) \
        / run.step_angle_rad
    k = int(np.searchsorted(t, t_from))
    pre = lag[max(0, k - int(0.02 / (t[1] - t[0]))):k + 1]
    pole = 4 * round(float(np.mean(pre)) / 4)
    return bool(np.any(np.abs(lag[k:] - pole) >= 4))


def end_sample_rule(run) -> bool:
    """The verdict the identification and the simulator used before: over the second
    half of the hold, the rotor's advance between the two end samples within two full
    steps of the commanded advance."""
    t = np.asarray(run.truth["t"])
    k = int(np.searchsorted(t, t[-1] - 0.5 * run.params["hold_target_s"]))
    cmd = np.asarray(run.truth["commanded_angle"])
    rot = np.asarray(run.truth["motor_angle"])
    return abs((cmd[-1] - cmd[k]) - (rot[-1] - rot[k])) < 2.0 * run.step_angle_rad


def jump_grid(tmp: Path) -> None:
    rig = thesis_rig()
    opts = ex.SimOptions(include_truth=True)
    rows = []
    t0 = time.perf_counter()
    for v0 in (0.0, 4.0, 8.0, 12.0, 16.0, 20.0, 24.0):
        for v1 in np.arange(33.0, 38.5, 1.0):
            run = ex.max_acceleration(rig, "motor", opts, seed=3, initial_velocity_rad_s=v0,
                                      target_velocity_rad_s=float(v1))
            p = run.params
            t_jump = 0.05 + (v0 / p["approach_rate_rad_s2"] if v0 > 0 else 0.0) \
                + p["hold_initial_s"]
            truth = not true_slip_after(run, t_jump)
            a = analyse_run(read_all(run.write(tmp / f"j{v0}_{v1}.tdms"), rig=rig),
                            experiment=None, system=None, rig=rig)
            rows.append((v0, float(v1), truth, a.result["survived"], end_sample_rule(run)))
    print(f"jump: {len(rows)} runs in {time.perf_counter() - t0:.1f} s")
    print(f"{'v0':>5} {'v1':>5} {'truth':>6} {'new':>6} {'end-sample':>10}")
    for v0, v1, tr, new, old in rows:
        flag = "" if new == tr else "  <- new wrong"
        flag += "" if old == tr else "  <- end-sample wrong"
        print(f"{v0:5.0f} {v1:5.0f} {tr!s:>6} {new!s:>6} {old!s:>10}{flag}")
    n_new = sum(r[2] == r[3] for r in rows)
    n_old = sum(r[2] == r[4] for r in rows)
    print(f"agree with the truth: new {n_new}/{len(rows)}, end-sample {n_old}/{len(rows)}")


def fine_encoder_rig(rotor_inertia_kg_m2: float, supply_voltage_v: float):
    """The thesis rig with the given rotor and supply and a 40000-count motor encoder
    (a full step's ring-down spans 4 counts of the thesis's 2400: no estimator resolves
    it; a ring-down is measured with a finer encoder or a vibrometer)."""
    import dataclasses

    base = thesis_rig()
    motor = dataclasses.replace(base.motor, rotor_inertia_kg_m2=rotor_inertia_kg_m2,
                                supply_voltage_v=supply_voltage_v)
    ch = dict(base.channels)
    ch["motor_angle"] = dataclasses.replace(ch["motor_angle"], counts_per_rev=40000.0)
    return dataclasses.replace(base, motor=motor, channels=ch)


INERTIAS = (2e-5, 4.8e-5, 7.2e-5, 1.5e-4, 3e-4)
VOLTAGES = (18.0, 24.0, 30.0, 36.0)


def inertia_grid(tmp: Path, inertias=INERTIAS, voltages=VOLTAGES) -> list:
    rows = []
    t0 = time.perf_counter()
    for j in inertias:
        for volts in voltages:
            rig = fine_encoder_rig(j, volts)
            run = ex.single_step(rig, "motor", seed=1, daq_rate_hz=20000.0)
            try:
                a = analyse_run(read_all(run.write(tmp / f"s{j}_{volts}.tdms"), rig=rig),
                                experiment=None, system=None, rig=rig)
            except Exception as exc:  # a refusal is a result of the grid too
                rows.append((j, volts, None, None, str(exc)))
                continue
            est = a.result["rotor_inertia_kg_m2"]
            rows.append((j, volts, est, est / j - 1, a.result["natural_frequency_hz"]))
    print(f"inertia: {len(rows)} runs in {time.perf_counter() - t0:.1f} s")
    print(f"{'J true':>9} {'V':>4} {'J est':>10} {'error':>8} {'f_n [Hz]':>9}")
    for j, volts, est, err, extra in rows:
        if est is None:
            print(f"{j:9.2e} {volts:4.0f} refused: {extra}")
        else:
            print(f"{j:9.2e} {volts:4.0f} {est:10.3e} {100 * err:7.2f} % {extra:9.1f}")
    errs = [abs(r[3]) for r in rows if r[3] is not None]
    if errs:
        print(f"worst |error|: {100 * max(errs):.2f} %")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=("jump", "inertia"))
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        if args.only in (None, "jump"):
            jump_grid(Path(d))
        if args.only in (None, "inertia"):
            inertia_grid(Path(d))
    return 0


if __name__ == "__main__":
    sys.exit(main())
