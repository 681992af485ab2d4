"""Batch simulation: runs per second of single calls and of one batch, and the first run.

A population of simulated rigs (the thesis motor with its inertia, supply voltage and
viscous damping varied, as a calibration varies them) each runs a suite of short
motions (1-2 s, as a PPF check runs them): a ramp and hold, a jump from rest, a
reversal, and a ramp past the stall, sampled at the twin check's 2 kHz. Timed back to
back in this process, alternately, so every row sees the same machine load:

* ``single``: one :func:`vibelab.drive.simulate` call per run, on one thread, and on two
  threads (a thread pool of single calls: the kernel releases the GIL);
* ``batch``: one :func:`vibelab.drive.simulate_batch` call for all runs, ``threads=1``
  and ``threads=2``;
* ``batch, stop``: the same with ``stop_on_stall=True`` (a run that slipped ends there);
* ``lean``: the same with ``outputs=("motor_angle", "commanded_angle")`` (what the twin
  check reads).

Then the twin check's own runs (``--only ppf``): the open-loop motions of the PPF check's
suite for a population of PPF configurations, the firmware model included, as before
(the PPF in Python, :func:`vibelab.drive.firmware._run_ppf_python`, and one
``simulate`` per motion) against :func:`vibelab.twin.run_motions` now (the compiled
PPF and one batch); its closed-loop P and PD moves on both systems, the chunked loop (one
``simulate`` per feedback period, ``verify._closed_loop(..., _compiled=False)``) against
one compiled call per move, and ``step_response`` likewise; and the wall time of the
example campaign's whole PPF check
(:func:`vibelab.twin.verify_ppf` for both systems, from the proposals of
``vibelab identify data/example-campaign``), before and after, with the verdicts
compared.

Then whole experiments (firmware pulses, physics, sensors, recording): one
``run_experiment`` call per run against one ``run_experiments`` call; and the
campaign's two ``max_velocity`` ramps whole and with ``stop_on_stall``.

Every batch is checked bit for bit against the single runs (the trajectories of the
runs the stop does not cut). Then the first command: ``vibelab simulate single_step``
in a fresh process with an empty ``NUMBA_CACHE_DIR`` (cold: the kernel is compiled)
and again with that cache (warm). ``--spectrum 1e7,5e7`` also runs
``bench_commands.py`` for the spectrum command (ratios against the bare script).

Usage (from the repository root)::

    .venv/bin/python benchmarks/bench_batch.py                 # ~3-5 min
    .venv/bin/python benchmarks/bench_batch.py --rigs 8 --repeat 2 --no-cold
    .venv/bin/python benchmarks/bench_batch.py --only ppf --details OUT/details.json
    .venv/bin/python benchmarks/bench_batch.py --only closed     # the closed loops, ~20 s
    .venv/bin/python benchmarks/bench_batch.py --spectrum 1e7,5e7

The machine's load (``os.getloadavg()``) is printed with every figure: the machine is
shared, and wall-time ratios mean something only at the same load. CPU time
(``time.process_time``, all threads of this process) is printed beside wall time.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from vibelab.drive import DriveParams, StepSchedule, simulate, simulate_batch
from vibelab.io.manifests import thesis_rig
from vibelab.rig import SYSTEMS

ROOT = Path(__file__).resolve().parents[1]


def load() -> str:
    return "load " + " ".join(f"{v:.2f}" for v in os.getloadavg())


def population(n: int) -> list[DriveParams]:
    """``n`` motor rigs: inertia x0.8-1.2, supply 20-28 V, viscous damping x0.5-2."""
    base = DriveParams.from_rig(thesis_rig(), system="motor")
    rng = np.random.default_rng(22)
    return [base.replace(rotor_inertia_kg_m2=base.rotor_inertia_kg_m2 * rng.uniform(0.8, 1.2),
                         supply_voltage_v=rng.uniform(20.0, 28.0),
                         motor_viscous_nm_s_per_rad=base.motor_viscous_nm_s_per_rad
                         * rng.uniform(0.5, 2.0))
            for _ in range(n)]


def suite(alpha: float) -> list[tuple[str, StepSchedule, float]]:
    """(name, pulses, t_end [s]) of the motions, 1-2 s each."""
    def steady(v, t0, duration, direction=1):
        k = np.arange(int(duration * v / alpha))
        return t0 + (k + 1) * alpha / v, np.full(k.size, direction)

    ramp = StepSchedule.linear_ramp(0.0, 20.0, 40.0, alpha, t0=0.05, hold_s=1.0)
    t_j, d_j = steady(25.0, 0.05, 1.0)
    jump = StepSchedule(t_j, d_j)
    t_a, d_a = steady(10.0, 0.05, 0.6)
    t_b, d_b = steady(10.0, t_a[-1] + 0.05, 0.6, -1)
    reversal = StepSchedule(np.concatenate([t_a, t_b]), np.concatenate([d_a, d_b]))
    past = StepSchedule.linear_ramp(0.0, 80.0, 60.0, alpha, t0=0.05)
    return [("ramp+hold", ramp, 1.6), ("jump", jump, 1.1), ("reversal", reversal, 1.4),
            ("ramp past stall", past, 1.4)]


def timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def same(a, b) -> bool:
    n = a.t.size
    return all(getattr(a, f) is None
               or np.array_equal(getattr(a, f), getattr(b, f)[:n], equal_nan=True)
               for f in ("motor_angle", "commanded_angle", "motor_velocity",
                         "phase_a_current", "energy_electrical", "accel_structure"))


LEAN = ("motor_angle", "commanded_angle")


def runs_per_second(n_rigs: int, repeat: int, fs: float = 2000.0) -> None:
    pop = population(n_rigs)
    motions = suite(pop[0].microstep_angle_rad)
    params = [p for p in pop for _ in motions]
    scheds = [m[1] for _ in pop for m in motions]
    t_ends = [m[2] for _ in pop for m in motions]
    n = len(params)
    sim_s = sum(t_ends)
    simulate_batch(params[:2], scheds[:2], 0.01)  # load the kernel (or compile it)

    def singles():
        return [simulate(p, s, t, fs_out=fs)
                for p, s, t in zip(params, scheds, t_ends, strict=True)]

    def singles2():
        with ThreadPoolExecutor(max_workers=2) as pool:
            return list(pool.map(lambda a: simulate(*a, fs_out=fs),
                                 zip(params, scheds, t_ends, strict=True)))

    def batch(threads, **kw):
        return lambda: simulate_batch(params, scheds, t_ends, fs_out=fs, threads=threads, **kw)

    cases = {
        "single, 1 thread": singles,
        "single, 2 threads": singles2,
        "batch, 1 thread": batch(1),
        "batch, 2 threads": batch(2),
        "batch, 1 thread, lean": batch(1, outputs=LEAN),
        "batch, 2 threads, lean": batch(2, outputs=LEAN),
        "batch, 1 thread, stop": batch(1, stop_on_stall=True),
        "batch, 2 threads, stop": batch(2, stop_on_stall=True),
        "batch, 2 threads, lean+stop": batch(2, stop_on_stall=True, outputs=LEAN),
    }
    walls = {k: [] for k in cases}
    cpus = {k: [] for k in cases}
    outs = {}
    print(f"{n} runs ({n_rigs} rigs x {len(motions)} motions of "
          f"{min(t_ends):.1f}-{max(t_ends):.1f} s, {sim_s:.0f} s simulated, {fs:.0f} Hz out); "
          f"{load()}")
    for _ in range(repeat):
        for name, fn in cases.items():
            outs[name], w, c = timed(fn)
            walls[name].append(w)
            cpus[name].append(c)
    ref = outs["single, 1 thread"]
    stalled = sum(r.stalled for r in ref)
    for name, got in outs.items():
        ok = all(same(g, r) for g, r in zip(got, ref, strict=True))
        assert ok, f"{name}: not bit-identical to the single runs"
    print(f"{stalled} of {n} runs stall; every batch bit-identical to the single runs")
    base_w = statistics.median(walls["single, 1 thread"])
    print(f"{'':28s} {'wall s':>8s} {'runs/s':>8s} {'x single':>9s} {'cpu s':>8s} "
          f"{'runs/cpu-s':>11s} {'x real time':>12s}")
    for name in cases:
        w = statistics.median(walls[name])
        c = statistics.median(cpus[name])
        print(f"{name:28s} {w:8.3f} {n / w:8.0f} {base_w / w:9.2f} {c:8.3f} {n / c:11.0f} "
              f"{sim_s / w:12.0f}")
    cut = sum(r.t_end - r.t_start for r in outs["batch, 1 thread, stop"])
    print(f"with the stop: {cut:.0f} s of the {sim_s:.0f} s simulated; {load()}")


# --------------------------------------------------------------------------- the twin check
def _run_motions_before(twin, jobs):
    """``run_motions`` as it was: one ``simulate`` call per motion, in order."""
    from vibelab.twin import verify as V

    def one(train, t_end):
        traj = simulate(twin.params, train.to_schedule(), t_end, fs_out=V.TWIN_FS_HZ,
                        chopper=twin.chopper)
        return (np.asarray(traj.t), np.asarray(traj.commanded_angle),
                np.asarray(traj.motor_angle), train, None, traj.stall_time)

    out = []
    for config, motion in jobs:
        if motion.hold_velocity_rad_s is not None:
            run = one(*V._ffc_train(twin, motion))
        elif motion.closed_loop:  # the chunked loop: one simulate per feedback period
            run = V._closed_loop(twin, V._firmware(config), motion, _compiled=False)
        else:
            run = one(*V._open_loop_train(twin, V._firmware(config), motion))
        t, cmd, mot, train, sp, stall = run
        out.append(V.MotionRun(motion=motion, config=config, t=t, commanded_angle=cmd,
                               motor_angle=mot, command_velocity=train.command_at(t),
                               pulses=train, setpoint_angle=sp, stall_time=stall))
    return out


@contextmanager
def before():
    """The twin check as it was: the PPF in Python, one ``simulate`` per motion (and per
    feedback period of a closed-loop move), and the kernel's parameter vector and tables
    built on every call."""
    from vibelab.drive import firmware as F
    from vibelab.drive import rig as R
    from vibelab.twin import verify as V

    def kernel_arrays(params):
        tab_a, tab_b = R.distorted_table(params.microsteps, params.microstep_table_error)
        return tab_a, tab_b, params._vector()

    saved = V.run_ppf, F.PpfRunner.advance, V.run_motions, R._kernel_arrays
    V.run_ppf, F.PpfRunner.advance = F._run_ppf_python, F.PpfRunner._advance_python
    V.run_motions, R._kernel_arrays = _run_motions_before, kernel_arrays
    try:
        yield
    finally:
        V.run_ppf, F.PpfRunner.advance, V.run_motions, R._kernel_arrays = saved


@contextmanager
def cores(n: int):
    """Run on ``n`` of this process's cores (``simulate_batch`` then uses ``n`` threads)."""
    mine = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, mine[:n])
    try:
        yield
    finally:
        os.sched_setaffinity(0, mine)


def twin_motions(n_configs: int, repeat: int) -> None:
    """The PPF check's motions on the motor's twin: before against now, on 1 and 2 cores."""
    from vibelab.drive.firmware import PpfConfig
    from vibelab.twin import verify as V

    twin = V.Twin.of(thesis_rig(), "motor")
    rng = np.random.default_rng(22)
    cfgs = [PpfConfig(omega_max_rad_s=float(rng.uniform(25.0, 40.0)),
                      alpha_rate=float(rng.uniform(2.0, 25.0)), dead_zone=35.0,
                      avoid_bands_rad_s=((3.0, 7.8),)) for _ in range(n_configs)]
    suites = [(c, V.motion_suite(c)) for c in cfgs]
    opened = [(c, m) for c, ms in suites for m in ms if not m.closed_loop]
    closed = [(c, m) for c, ms in suites[:max(1, n_configs // 4)] for m in ms if m.closed_loop]
    V.run_motions(twin, opened[:3] + closed[:1])  # compile / load

    def old(jobs):
        def fn():
            with before():
                return _run_motions_before(twin, jobs)
        return fn

    def new(jobs, n_cores):
        def fn():
            with cores(n_cores):
                return V.run_motions(twin, jobs)
        return fn

    for label, jobs in (("open-loop (reversals, start)", opened),
                        ("closed-loop (P move, 50 Hz chunks)", closed)):
        cases = {"before (Python PPF, simulate each)": old(jobs),
                 "now, 1 core": new(jobs, 1), "now, 2 cores": new(jobs, 2)}
        walls = {k: [] for k in cases}
        cpus = {k: [] for k in cases}
        outs = {}
        for _ in range(repeat):
            for name, fn in cases.items():
                outs[name], w, c = timed(fn)
                walls[name].append(w)
                cpus[name].append(c)
        ref = outs["before (Python PPF, simulate each)"]
        for name, got in outs.items():
            assert all(np.array_equal(a.motor_angle, b.motor_angle)
                       and np.array_equal(a.pulses.times, b.pulses.times)
                       for a, b in zip(got, ref, strict=True)), name
        sim_s = sum(float(r.t[-1]) for r in ref)
        base = statistics.median(walls["before (Python PPF, simulate each)"])
        base_c = statistics.median(cpus["before (Python PPF, simulate each)"])
        print(f"twin check, {label}: {len(jobs)} motions, {sim_s:.0f} s simulated, every "
              f"one identical before and now; {load()}")
        for name in cases:
            w, c = statistics.median(walls[name]), statistics.median(cpus[name])
            print(f"  {name:36s} {w:7.3f} s wall {len(jobs) / w:7.1f} motions/s  "
                  f"x{base / w:5.2f}   cpu {c:7.3f} s  x{base_c / c:5.2f}")


def closed_loop_moves(repeat: int) -> None:
    """Closed-loop moves (P and PD, motor and drive): the chunked loop (one controller
    update, ``PpfRunner.advance`` and ``simulate`` per feedback period) against the
    compiled loop (one call per move), bit for bit; and the same for ``step_response``."""
    from vibelab.drive import experiments as E
    from vibelab.drive.firmware import ControllerConfig
    from vibelab.identify import PpfConfig
    from vibelab.twin import verify as V

    slow = PpfConfig(omega_max_rad_s=15.0, alpha_rate=25.0, dead_zone=35.0)
    fast = PpfConfig(omega_max_rad_s=30.0, alpha_rate=10.0, dead_zone=35.0)
    cases_ = {"P kp 1, omega 15": (ControllerConfig("p", kp=1.0), slow),
              "PD kp 1 kd 5, omega 15": (ControllerConfig("pd", kp=1.0, kd=5.0), slow),
              "P kp 5, omega 30": (ControllerConfig("p", kp=5.0), fast),
              "PD kp 3 kd 10, omega 30": (ControllerConfig("pd", kp=3.0, kd=10.0), fast)}
    print(f"closed-loop moves of the PPF check's suite (out 20 rad and back at 50 Hz "
          f"feedback, {V.TWIN_FS_HZ:.0f} Hz out, data/rig.toml); {load()}")
    for system in SYSTEMS:
        twin = V.Twin.of(ROOT / "data" / "rig.toml", system)
        for label, (ctrl, cfg) in cases_.items():
            move = next(m for m in V.motion_suite(cfg, ctrl) if m.closed_loop)
            fw = V._firmware(cfg)
            V._closed_loop(twin, fw, move)  # compile / load
            cases = {"chunked": lambda t=twin, f=fw, m=move: V._closed_loop(t, f, m,
                                                                             _compiled=False),
                     "compiled": lambda t=twin, f=fw, m=move: V._closed_loop(t, f, m)}
            walls = {k: [] for k in cases}
            cpus = {k: [] for k in cases}
            outs = {}
            for _ in range(repeat):
                for name, fn in cases.items():
                    outs[name], w, c = timed(fn)
                    walls[name].append(w)
                    cpus[name].append(c)
            a, b = outs["chunked"], outs["compiled"]
            assert all(np.array_equal(x, y) for x, y in zip(a[:3], b[:3], strict=True))
            assert np.array_equal(a[3].times, b[3].times) and a[5] == b[5]
            n_chunks = int(round(move.t_end * ctrl.feedback_rate_hz))
            w0, w1 = statistics.median(walls["chunked"]), statistics.median(walls["compiled"])
            c0, c1 = statistics.median(cpus["chunked"]), statistics.median(cpus["compiled"])
            slip = "slips" if a[5] is not None else "holds"
            print(f"  {system:5s} {label:24s} {move.t_end:5.2f} s ({n_chunks} chunks, {slip}):"
                  f" chunked {w0 * 1e3:7.1f} ms, compiled {w1 * 1e3:6.1f} ms wall, "
                  f"x{w0 / w1:5.2f}; cpu x{c0 / c1:5.2f}; "
                  f"{(w0 - w1) / n_chunks * 1e3:.3f} ms saved per chunk; identical")
    for system in SYSTEMS:
        def sr(flag, system=system):
            E._COMPILED_CLOSED_LOOP = flag
            try:
                return E.step_response(None, system, E.SimOptions(include_truth=True),
                                       seed=1)
            finally:
                E._COMPILED_CLOSED_LOOP = True
        sr(True)
        walls = {False: [], True: []}
        outs = {}
        for _ in range(repeat):
            for flag in (False, True):
                outs[flag], w, _c = timed(lambda flag=flag: sr(flag))
                walls[flag].append(w)
        assert np.array_equal(outs[False].recording.data, outs[True].recording.data)
        w0, w1 = statistics.median(walls[False]), statistics.median(walls[True])
        print(f"  step_response {system:5s} (2 s, P kp 5, sensors and recording included): "
              f"chunked {w0 * 1e3:6.1f} ms, compiled {w1 * 1e3:6.1f} ms, x{w0 / w1:4.2f}; "
              f"recording identical; {load()}")


def ppf_check(details: Path | None, repeat: int) -> None:
    """The example campaign's PPF check (both systems), before and now, verdicts compared."""
    from vibelab.identify import PpfConfig
    from vibelab.twin import verify as V

    if details is None:
        out = Path(tempfile.mkdtemp(prefix="bench_batch_identify_"))
        w0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "vibelab.cli", "identify",
                        str(ROOT / "data" / "example-campaign"), "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True, check=True)
        print(f"vibelab identify data/example-campaign (now, fresh process): "
              f"{time.perf_counter() - w0:.1f} s wall; {load()}")
        details = out / "details.json"
    systems = json.loads(Path(details).read_text())["systems"]
    rig = ROOT / "data" / "example-campaign" / "rig.toml"
    args = []
    for system, entry in systems.items():
        summary = entry["summary"]
        prop = summary["ppf_check"]["evidence"]["proposal"]
        config = PpfConfig(system=system, omega_max_rad_s=prop["omega_max_rad_s"],
                           alpha_rate=prop["alpha_rate"], dead_zone=prop["dead_zone"],
                           k_ppf=prop["k_ppf"], ramp_period_s=prop["ramp_period_s"],
                           avoid_bands_rad_s=tuple(map(tuple, prop["avoid_bands_rad_s"])),
                           practical_max_velocity_rad_s=prop["omega_max_rad_s"])
        args.append((system, config, dict(
            controller=summary.get("best_controller"),
            natural_frequency_hz=(summary.get("rotor") or {}).get("natural_frequency_hz"))))

    def check_all():
        out = {}
        for system, config, kw in args:
            c = V.verify_ppf(config, rig, system, **kw).to_dict()
            c["evidence"].pop("elapsed_s", None)
            out[system] = json.dumps(c, sort_keys=True, default=str)
        return out

    def old():
        with before():
            return check_all()

    check_all()  # compile / load
    walls = {"before": [], "now": []}
    cpus = {"before": [], "now": []}
    outs = {}
    for _ in range(repeat):
        for name, fn in (("before", old), ("now", check_all)):
            outs[name], w, c = timed(fn)
            walls[name].append(w)
            cpus[name].append(c)
    same = outs["before"] == outs["now"]
    b, n = statistics.median(walls["before"]), statistics.median(walls["now"])
    bc, nc = statistics.median(cpus["before"]), statistics.median(cpus["now"])
    print(f"PPF check of the example campaign ({', '.join(outs['now'])}; verify_ppf in "
          f"this process): before {b:.2f} s, now {n:.2f} s wall, x{b / n:.2f}; cpu "
          f"{bc:.2f} s vs {nc:.2f} s, x{bc / nc:.2f} (medians of {repeat}); every verdict, "
          f"limit and adjustment {'the same' if same else 'DIFFERENT'}; {load()}")
    assert same, "the PPF check changed"


def experiments(n_each: int, repeat: int) -> None:
    """``run_experiment`` per spec against one ``run_experiments`` call (same runs)."""
    from vibelab.drive import SimOptions, run_experiment, run_experiments

    specs = []
    for i in range(n_each):
        specs += [
            {"experiment": "single_step", "seed": i},
            {"experiment": "max_acceleration", "seed": i,
             "params": {"target_velocity_rad_s": 20.0 + 4.0 * i, "hold_target_s": 0.5}},
            {"experiment": "displacement_validation", "seed": i,
             "params": {"velocity_rad_s": 2.0 + i, "steps": 100}},
            {"experiment": "velocity_validation", "seed": i,
             "params": {"velocity_rad_s": 10.0 + 2.0 * i, "hold_s": 0.5}},
        ]
    options = SimOptions(include_truth=True)

    def singles():
        return [run_experiment(s["experiment"], None, "motor", s.get("params"), options,
                               seed=s["seed"]) for s in specs]

    cases = {"run_experiment per run": singles,
             "run_experiments, 1 thread": lambda: run_experiments(specs, options=options,
                                                                  threads=1),
             "run_experiments, 2 threads": lambda: run_experiments(specs, options=options,
                                                                   threads=2)}
    walls = {k: [] for k in cases}
    cpus = {k: [] for k in cases}
    singles()  # warm-up
    for _ in range(repeat):
        for name, fn in cases.items():
            out, w, c = timed(fn)
            walls[name].append(w)
            cpus[name].append(c)
    sim_s = sum(r.truth["t"][-1] for r in out)
    print(f"{len(specs)} experiments (single_step, max_acceleration, displacement and "
          f"velocity validation; {sim_s:.0f} s simulated, sensors and recordings "
          f"included); {load()}")
    base = statistics.median(walls["run_experiment per run"])
    for name in cases:
        w, c = statistics.median(walls[name]), statistics.median(cpus[name])
        print(f"{name:28s} {w:7.3f} s wall {len(specs) / w:6.0f} runs/s  x{base / w:5.2f}  "
              f"cpu {c:7.3f} s")


def max_velocity_stop() -> None:
    """The campaign's max_velocity ramps (both systems), whole and stopped at the stall."""
    from vibelab.drive import SimOptions, run_experiments

    specs = [{"experiment": "max_velocity", "system": s, "seed": 1} for s in SYSTEMS]
    options = SimOptions(include_truth=True)
    for stop in (False, True):
        runs, w, c = timed(lambda stop=stop: run_experiments(specs, options=options,
                                                             stop_on_stall=stop))
        sim = sum(float(r.truth["t"][-1]) for r in runs)
        stalls = ", ".join(f"{r.system} {r.stall_time:.3f} s" for r in runs)
        print(f"max_velocity x2, stop_on_stall={stop!s:5s}: {w:6.2f} s wall, cpu {c:6.2f} s, "
              f"{sim:5.1f} s simulated; stall at {stalls}; {load()}")


def first_command() -> None:
    cache = Path(tempfile.mkdtemp(prefix="bench_batch_numba_"))
    out = Path(tempfile.mkdtemp(prefix="bench_batch_out_"))
    try:
        env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
        cmd = [sys.executable, "-m", "vibelab.cli", "simulate", "single_step", "--out"]
        rows = []
        for i, what in enumerate(("cold (empty NUMBA_CACHE_DIR)", "warm (cache written)",
                                  "warm again")):
            w0 = time.perf_counter()
            res = subprocess.run([*cmd, str(out / f"s{i}.tdms")], env=env, cwd=ROOT,
                                 capture_output=True, text=True, check=True)
            rows.append((what, time.perf_counter() - w0, res.stderr.strip(), load()))
        for what, wall, err, ld in rows:
            said = "says: " + err if err else "says nothing on stderr"
            print(f"first `vibelab simulate single_step`, {what}: {wall:.2f} s ({ld}); {said}")
    finally:
        shutil.rmtree(cache, ignore_errors=True)
        shutil.rmtree(out, ignore_errors=True)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rigs", type=int, default=16, help="rigs in the population (16)")
    ap.add_argument("--repeat", type=int, default=3, help="timed rounds (3), medians shown")
    ap.add_argument("--no-cold", action="store_true", help="skip the cold/warm first command")
    ap.add_argument("--spectrum", metavar="SIZES",
                    help="also run bench_commands.py for spectrum at these sizes, e.g. 1e7,5e7")
    ap.add_argument("--only", choices=("runs", "ppf", "closed"),
                    help="only the simulator's runs/s (runs), only the twin check (ppf) or "
                         "only its closed-loop moves and step_response (closed)")
    ap.add_argument("--details", type=Path, metavar="DETAILS_JSON",
                    help="details.json of `vibelab identify data/example-campaign` (the "
                         "PPF proposals); default: run identify first (~1 min)")
    args = ap.parse_args(argv)
    print(f"{os.cpu_count()} cores; {load()}")
    if args.only == "closed":
        closed_loop_moves(args.repeat)
        return
    if args.only != "ppf":
        runs_per_second(args.rigs, args.repeat)
        print()
    if args.only != "runs":
        twin_motions(args.rigs, args.repeat)
        closed_loop_moves(args.repeat)
        ppf_check(args.details, args.repeat)
        print()
    if args.only:
        return
    experiments(max(1, args.rigs // 4), args.repeat)
    max_velocity_stop()
    if not args.no_cold:
        print()
        first_command()
    if args.spectrum:
        print()
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import bench_commands

        bench_commands.main(["--sizes", args.spectrum, "--commands", "spectrum"])


if __name__ == "__main__":
    main()
