"""Batch simulation: many runs in one compiled loop, each exactly as a single run.

The independent reference is :func:`vibelab.drive.simulate` itself, run one call per
run: the batch must give the same floating-point numbers (``np.array_equal``, no
tolerance: the same kernel integrates the same state). The early exit is checked
against the full single run: the stopped record is its prefix, the stall time is the
same, and the stop comes within one check interval of the condition.
"""

from __future__ import annotations

import numpy as np
import pytest

from vibelab.drive import DriveParams, StepSchedule, simulate, simulate_batch
from vibelab.errors import ParameterError, SimulationError
from vibelab.io.manifests import thesis_rig

RIG = thesis_rig()
MOTOR = DriveParams.from_rig(RIG, system="motor")
DRIVE = DriveParams.from_rig(RIG, system="drive")
ALPHA = MOTOR.microstep_angle_rad
FIELDS = ("t", "motor_angle", "motor_velocity", "commanded_angle", "commanded_microsteps",
          "phase_a_current", "phase_b_current", "phase_a_voltage", "phase_b_voltage",
          "motor_torque", "accel_structure", "energy_electrical", "energy_copper",
          "energy_friction", "energy_kinetic", "energy_stored")
DRIVE_FIELDS = ("screw_angle", "screw_velocity", "carriage_position", "carriage_velocity",
                "lateral_displacement")


def ramp(v1, rate=40.0, hold_s=0.0):
    return StepSchedule.linear_ramp(0.0, v1, rate, ALPHA, t0=0.05, hold_s=hold_s)


def jump(v1, t_jump=0.05, duration=1.0):
    """Pulses at ``v1`` from rest from ``t_jump`` on: above ~30 rad/s the rotor slips."""
    return StepSchedule(t_jump + np.arange(int(duration * v1 / ALPHA)) * ALPHA / v1)


def assert_same(batch, single, n=None):
    """Every array of ``batch`` equals the first ``n`` samples of ``single``, bit for bit."""
    names = FIELDS + (DRIVE_FIELDS if single.system == "drive" else ())
    for name in names:
        b, s = getattr(batch, name), getattr(single, name)
        s = s if n is None else s[:n]
        assert np.array_equal(b, s, equal_nan=True), name
    if batch.system == "motor":
        assert all(getattr(batch, name) is None for name in DRIVE_FIELDS)
    assert batch.stall_time == single.stall_time


@pytest.mark.parametrize("chopper", ["averaged", "switching"])
@pytest.mark.parametrize("params", [MOTOR, DRIVE], ids=["motor", "drive"])
def test_a_suite_of_motions_is_bit_identical_to_single_runs(params, chopper):
    scheds = [ramp(10.0), ramp(30.0, hold_s=0.3), jump(45.0)]
    t_ends = [0.6, 0.8, 0.5]
    batch = simulate_batch(params, scheds, t_ends, chopper=chopper)
    assert len(batch) == 3
    for b, sched, t_end in zip(batch, scheds, t_ends, strict=True):
        single = simulate(params, sched, t_end, chopper=chopper)
        assert_same(b, single)
        assert not b.stopped_early
        assert b.t_end == single.t_end
        assert np.array_equal(b.final_state.values, single.final_state.values,
                              equal_nan=True)
        assert b.final_state.microstep_index == single.final_state.microstep_index
        assert b.final_state.modes == single.final_state.modes


def test_a_population_of_rigs_is_bit_identical_and_threads_change_nothing():
    pop = [DRIVE.replace(supply_voltage_v=v, rotor_inertia_kg_m2=j)
           for v, j in ((18.0, 4.0e-5), (24.0, 5.4e-5), (36.0, 8.0e-5))]
    sched = ramp(35.0, rate=60.0, hold_s=0.2)
    one = simulate_batch(pop, sched, 1.0, threads=1)
    two = simulate_batch(pop, sched, 1.0, threads=3)
    for p, a, b in zip(pop, one, two, strict=True):
        single = simulate(p, sched, 1.0)
        assert_same(a, single)
        assert_same(b, single)
    # the population differs: the runs are not copies of one another
    assert not np.array_equal(one[0].motor_angle, one[2].motor_angle)


def test_a_batch_continues_from_final_states_like_simulate():
    first = simulate_batch(MOTOR, [ramp(20.0), ramp(25.0)], 0.3)
    second = simulate_batch(MOTOR, [ramp(20.0), ramp(25.0)], 0.6,
                            initial_states=[f.final_state for f in first],
                            t_start=[f.t_end for f in first])
    for v, a, b in zip((20.0, 25.0), first, second, strict=True):
        whole = simulate(MOTOR, ramp(v), 0.6)
        n = a.t.size
        assert np.array_equal(b.motor_angle, whole.motor_angle[n:])
        assert np.array_equal(a.motor_angle, whole.motor_angle[:n])


def test_stop_on_stall_ends_a_slipping_run_within_one_check_and_keeps_the_rest():
    scheds = [jump(60.0), ramp(15.0, hold_s=0.5)]
    full = [simulate(MOTOR, s, 1.0) for s in scheds]
    assert full[0].stalled and not full[1].stalled  # the premise: one slips, one holds
    check = 0.02
    b = simulate_batch(MOTOR, scheds, 1.0, stop_on_stall=True, check_every_s=check)
    assert b[0].stopped_early and not b[1].stopped_early
    # the stall is the single run's, and the record ends within one check after it
    assert b[0].stall_time == full[0].stall_time
    assert full[0].stall_time <= b[0].t_end <= full[0].stall_time + check + 1e-9
    assert b[0].final_state.t == b[0].t_end
    assert_same(b[0], full[0], n=b[0].t.size)
    assert_same(b[1], full[1])


def test_stop_lag_steps_ends_a_run_when_its_lag_first_reaches_the_threshold():
    sched = jump(60.0)
    full = simulate(MOTOR, sched, 1.0)
    lag = np.abs(full.commanded_angle - full.motor_angle) / MOTOR.step_angle_rad
    # in step the lag stays under 3 full steps (tests/test_drive_synchronism.py); a run
    # that slips passes it on its way to the 4-step pole slip
    threshold = 3.0
    first = int(np.flatnonzero(lag >= threshold)[0])  # the first sample at the threshold
    rows = 10  # check_every_s * fs_out
    (b,) = simulate_batch(MOTOR, sched, 1.0, stop_lag_steps=threshold,
                          check_every_s=rows / 1000.0)
    assert b.stopped_early
    # it stops at the end of the block holding that sample
    assert b.t.size == (first // rows + 1) * rows
    assert_same(b, full, n=b.t.size)
    # a threshold never reached lets the run go to its end
    slow = simulate(MOTOR, ramp(15.0), 0.5)
    assert np.abs(slow.commanded_angle - slow.motor_angle).max() < threshold * MOTOR.step_angle_rad
    (held,) = simulate_batch(MOTOR, ramp(15.0), 0.5, stop_lag_steps=threshold)
    assert not held.stopped_early and held.t.size == 500
    assert_same(held, slow)


def test_a_diverging_run_is_named():
    bad = MOTOR.replace(rotor_inertia_kg_m2=1e-12)
    with pytest.raises(SimulationError, match="run 1 of the batch"):
        simulate_batch([MOTOR, bad], ramp(10.0), 0.2, dt=1e-3)


def test_a_batch_over_a_process_pool_is_bit_identical_and_names_runs_in_the_whole_batch():
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    pop = [MOTOR.replace(supply_voltage_v=v) for v in (18.0, 22.0, 26.0, 30.0, 34.0)]
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else None)
    with ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool:
        got = simulate_batch(pop, jump(45.0), 0.4, executor=pool, chunks=3,
                             stop_on_stall=True)
        assert len(got) == len(pop)
        for p, b in zip(pop, got, strict=True):
            full = simulate(p, jump(45.0), 0.4)
            assert_same(b, full, n=b.t.size)
            assert b.stopped_early == (full.stalled and b.t.size < full.t.size)
        bad = [MOTOR, MOTOR, MOTOR, MOTOR.replace(rotor_inertia_kg_m2=1e-12)]
        with pytest.raises(SimulationError, match="run 3 of the batch"):
            simulate_batch(bad, ramp(10.0), 0.2, dt=1e-3, executor=pool, chunks=2)


@pytest.mark.parametrize("kwargs, match", [
    (dict(params=[MOTOR, MOTOR], schedules=[ramp(5.0)] * 3), "different lengths"),
    (dict(params=[], schedules=ramp(5.0)), "empty batch"),
    (dict(params="motor", schedules=ramp(5.0)), "params must be a DriveParams"),
    (dict(params=[MOTOR, "drive"], schedules=ramp(5.0)), "run 1 of the batch: params must"),
    (dict(params=MOTOR, schedules=ramp(5.0), t_end=[0.1, -1.0]), "run 1 of the batch: t_end"),
    (dict(params=MOTOR, schedules=ramp(5.0), stop_lag_steps=0.0), "stop_lag_steps must"),
    (dict(params=MOTOR, schedules=ramp(5.0), stop_lag_steps=True), "stop_lag_steps must"),
    (dict(params=MOTOR, schedules=ramp(5.0), check_every_s=0), "check_every_s must"),
    (dict(params=MOTOR, schedules=ramp(5.0), threads=0), "threads must be a positive"),
    (dict(params=MOTOR, schedules=ramp(5.0), threads=2.0), "threads must be a positive"),
    (dict(params=MOTOR, schedules=ramp(5.0), stop_on_stall="yes"), "stop_on_stall must"),
    (dict(params=MOTOR, schedules=ramp(5.0), chunks=0), "chunks must be a positive"),
    (dict(params=MOTOR, schedules=ramp(5.0), executor=object()), "executor must have a submit"),
])
def test_bad_batches_are_refused(kwargs, match):
    kwargs.setdefault("t_end", 0.1)
    with pytest.raises(ParameterError, match=match):
        simulate_batch(kwargs.pop("params"), kwargs.pop("schedules"), kwargs.pop("t_end"),
                       **kwargs)


# --------------------------------------------------------------------------- experiments
SPECS = [
    {"experiment": "single_step", "seed": 1},
    {"experiment": "max_acceleration", "system": "drive", "seed": 2,
     "params": {"initial_velocity_rad_s": 5.0, "target_velocity_rad_s": 30.0,
                "hold_initial_s": 0.1, "hold_target_s": 0.2}},
    {"experiment": "daq_validation", "seed": 3, "params": {"duration_s": 1.0}},
    {"experiment": "step_response", "seed": 4, "params": {"duration_s": 0.3}},
    {"experiment": "ppf_tuning", "seed": 5, "params": {"hold_s": 0.2}},
    {"experiment": "max_acceleration", "seed": 6,
     "params": {"target_velocity_rad_s": 60.0, "hold_target_s": 0.2}},
]


def test_run_experiments_gives_what_run_experiment_gives_run_by_run(tmp_path):
    from vibelab.drive import SimOptions, run_experiment, run_experiments

    options = SimOptions(include_truth=True)
    seen = []
    batch = run_experiments(SPECS, options=options.replace(progress=seen.append),
                            threads=2)
    assert seen == [pytest.approx((i + 1) / len(SPECS)) for i in range(len(SPECS))]
    stalls = []
    for i, (spec, got) in enumerate(zip(SPECS, batch, strict=True)):
        want = run_experiment(spec["experiment"], None, spec.get("system", "motor"),
                              spec.get("params"), options, seed=spec["seed"])
        assert got.experiment == want.experiment and got.system == want.system
        assert np.array_equal(got.recording.data, want.recording.data)
        assert got.recording.channels == want.recording.channels
        assert dict(got.params) == dict(want.params)
        assert got.stall_time == want.stall_time
        for name, values in want.truth.items():
            assert np.array_equal(got.truth[name], values), name
        # written, the files are the same bytes
        a, b = got.write(tmp_path / f"b{i}.tdms"), want.write(tmp_path / f"s{i}.tdms")
        assert a.read_bytes() == b.read_bytes()
        stalls.append(got.stalled)
    assert any(stalls) and not all(stalls)  # both outcomes are in the comparison


@pytest.mark.parametrize("specs, match", [
    ({"experiment": "single_step"}, "specs must be a sequence"),
    (["single_step"], "spec 0 is a str"),
    ([{"experiment": "single_step"}, {"params": {}}], "spec 1 has no 'experiment'"),
    ([{"experiment": "single_step", "noise": False}], r"spec 0 has unknown key\(s\) \['noise'\]"),
    ([{"experiment": "single_step", "params": {"duration_s": 0.1}}], "spec 0: parameter duration_s"),
])
def test_run_experiments_refuses_bad_specs(specs, match):
    from vibelab.drive import run_experiments

    with pytest.raises(ParameterError, match=match):
        run_experiments(specs)


def test_run_experiments_stop_on_stall_cuts_a_stalled_ramp_after_its_slip():
    from vibelab.drive import SimOptions, run_experiment, run_experiments

    exact = SimOptions(noise=False, include_truth=True)
    ramp_spec = {"experiment": "max_velocity",
                 "params": {"start_velocity_rad_s": 30.0, "end_velocity_rad_s": 70.0,
                            "ramp_rate_rad_s2": 10.0}}
    held_spec = {"experiment": "single_step"}
    full = run_experiment("max_velocity", None, "motor", ramp_spec["params"], exact)
    assert full.stalled  # the premise: the ramp passes the stall
    check = 0.05
    cut, held = run_experiments([ramp_spec, held_spec], options=exact, stop_on_stall=True,
                                check_every_s=check)
    assert cut.stall_time == full.stall_time
    t_full, t_cut = full.truth["t"], cut.truth["t"]
    assert t_cut[-1] < t_full[-1] - 1.0  # most of the ramp is not simulated
    assert full.stall_time <= t_cut[-1] + 1e-3 <= full.stall_time + check + 2e-3
    n = t_cut.size
    assert np.array_equal(cut.truth["motor_angle"], full.truth["motor_angle"][:n])
    # exact sensors: the recording is the full run's, cut at the same place
    m = cut.recording.n_samples
    assert m < full.recording.n_samples
    assert np.array_equal(cut.recording.data, full.recording.data[:m])
    # a run that does not slip is the whole run
    alone = run_experiment("single_step", None, "motor", None, exact)
    assert np.array_equal(held.recording.data, alone.recording.data)


# --------------------------------------------------------------------------- compiled PPF
def _random_ppf(rng):
    """A PPF configuration drawn over the ranges identification and the twin check use,
    with 0-3 avoid bands (possibly overlapping, possibly beyond full scale)."""
    from vibelab.drive.firmware import FirmwareTiming, PpfConfig

    w = float(rng.uniform(5.0, 90.0))
    bands = tuple(tuple(sorted(rng.uniform(0.0, 1.1 * w, 2))) for _ in range(rng.integers(0, 4)))
    cfg = PpfConfig(omega_max_rad_s=w,
                    alpha_rate=float(rng.choice([1.0, rng.uniform(1.0, 40.0),
                                                 float(rng.integers(1, 40))])),
                    dead_zone=float(rng.choice([0.0, rng.uniform(0.0, 3000.0)])),
                    k_ppf=float(rng.uniform(0.5, 1.5)),
                    ramp_period_s=float(rng.choice([0.01, rng.uniform(0.002, 0.03)])),
                    avoid_bands_rad_s=bands)
    timing = FirmwareTiming() if rng.random() < 0.6 else FirmwareTiming(
        timer_resolution_s=float(rng.choice([0.0, 8e-6])),
        loop_overhead_s=float(rng.uniform(0.0, 4e-5)))
    return cfg, timing


def test_the_compiled_run_ppf_equals_the_python_reference_on_random_configurations():
    # the reference is the plain-Python PPF (PpfRunner._advance_python): every pulse time,
    # direction and knot must be the same float, no tolerance
    from vibelab.drive.firmware import _run_ppf_python, mippf_signal, run_ppf

    rng = np.random.default_rng(2214)
    banded = pulses = 0
    for _ in range(60):
        cfg, timing = _random_ppf(rng)
        t_end = float(rng.uniform(0.3, 2.0))
        t0 = float(rng.choice([0.0, rng.uniform(0.0, 0.2)]))
        changes = [(float(rng.uniform(0.0, 1.5)), float(rng.integers(-32767, 32768)))
                   for _ in range(rng.integers(1, 6))]
        st, u = mippf_signal(t_end, changes, float(rng.choice([0.01, rng.uniform(0.003, 0.02)])),
                             t_start=t0)
        alpha = 2.0 * np.pi / float(rng.choice([200, 400, 1600]))
        got, (gst, gu) = run_ppf(st, u, cfg, alpha, t_end, timing, t0)
        want, _ = _run_ppf_python(st, u, cfg, alpha, t_end, timing, t0)
        for name in ("times", "directions", "command_times", "command_velocity"):
            assert np.array_equal(getattr(got, name), getattr(want, name)), name
        assert got.t_end == want.t_end and got.alpha == want.alpha
        assert np.array_equal(gst, st) and np.array_equal(gu, u)
        banded += bool(cfg.avoid_bands_rad_s)
        pulses += got.n_pulses
    assert banded >= 20 and pulses > 10_000  # the draw exercised bands and many pulses


def test_the_compiled_ppf_runner_equals_the_python_one_chunk_by_chunk_in_a_closed_loop():
    from vibelab.drive.firmware import PpfRunner

    rng = np.random.default_rng(7)
    for _ in range(12):
        cfg, timing = _random_ppf(rng)
        fast, ref = PpfRunner(cfg, ALPHA, timing), PpfRunner(cfg, ALPHA, timing)
        t = 0.0
        for k in range(60):  # a controller's updates at 50 Hz: new input each chunk
            fast.u_in = ref.u_in = int(rng.integers(-32767, 32768)) if k % 5 else 0
            got, want = fast.advance(t, t + 0.02), ref._advance_python(t, t + 0.02)
            assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
            assert (fast.state, fast.t_last, fast.next_tick) == \
                (ref.state, ref.t_last, ref.next_tick)
            t += 0.02


def test_a_non_finite_ppf_input_is_refused_as_by_the_python_path():
    from vibelab.drive.firmware import PpfConfig, PpfRunner, run_ppf

    with pytest.raises(ParameterError, match="u_in must be finite"):
        run_ppf([0.0, 0.01], [1000.0, np.nan], PpfConfig(), ALPHA, 0.1)
    runner = PpfRunner(PpfConfig(), ALPHA)
    runner.u_in = float("inf")
    with pytest.raises(ParameterError, match="u_in must be finite"):
        runner.advance(0.0, 0.05)


# --------------------------------------------------------------------------- lean batch
@pytest.mark.parametrize("params", [MOTOR, DRIVE], ids=["motor", "drive"])
def test_lean_outputs_are_the_full_runs_arrays_exactly_and_nothing_else(params):
    scheds, t_ends = [ramp(20.0, hold_s=0.2), jump(60.0)], [0.6, 0.5]
    keep = ("motor_angle", "commanded_angle", "screw_angle")
    lean = simulate_batch(params, scheds, t_ends, fs_out=2000.0, outputs=keep,
                          stop_on_stall=True)
    for b, sched, t_end in zip(lean, scheds, t_ends, strict=True):
        full = simulate(params, sched, t_end, fs_out=2000.0)
        n = b.t.size
        assert np.array_equal(b.t, full.t[:n])
        assert np.array_equal(b.motor_angle, full.motor_angle[:n])
        assert np.array_equal(b.commanded_angle, full.commanded_angle[:n])
        assert b.stall_time == full.stall_time
        if params.system == "drive":
            assert np.array_equal(b.screw_angle, full.screw_angle[:n])
        else:
            assert b.screw_angle is None  # the motor alone has no screw
        assert b.motor_velocity is None and b.phase_a_current is None
        assert b.energy_electrical is None and b.carriage_position is None
    assert lean[1].stopped_early  # the jump slips, and the lean run stops there too


@pytest.mark.parametrize("outputs, match", [
    ("motor_angle", "outputs must be a sequence of array names"),
    (("motor_angle", "rotor_angle"), r"outputs \['rotor_angle'\]: not array"),
    ((), r"outputs \[\]: not array"),
])
def test_bad_outputs_are_refused(outputs, match):
    with pytest.raises(ParameterError, match=match):
        simulate_batch(MOTOR, ramp(5.0), 0.1, outputs=outputs)


def test_run_motions_batches_the_open_loop_motions_and_gives_what_simulate_gives():
    # the reference: each motion's pulses (the firmware's) simulated alone by simulate
    from vibelab.drive.firmware import FfcProgram, PpfConfig, mippf_signal, run_ppf
    from vibelab.twin.verify import TWIN_FS_HZ, Motion, Twin, motion_suite, run_motions

    twin = Twin.of(RIG, "motor")
    cfg = PpfConfig(omega_max_rad_s=34.0, alpha_rate=4.0, dead_zone=35.0,
                    avoid_bands_rad_s=((3.0, 7.8),))
    opened = [m for m in motion_suite(cfg) if not m.closed_loop]
    holds = [Motion(f"dwell_{v}", 0.32, hold_velocity_rad_s=v) for v in (3.3, 7.4, 12.0)]
    runs = run_motions(twin, [(cfg, m) for m in opened] + [(None, m) for m in holds])
    assert len(runs) == len(opened) + len(holds)
    for r in runs:
        if r.motion.hold_velocity_rad_s is None:
            st, u = mippf_signal(r.motion.t_end, r.motion.changes, cfg.ramp_period_s)
            train, _ = run_ppf(st, u, cfg, twin.pulse_angle_rad, r.motion.t_end, twin.timing)
            t_end = r.motion.t_end
        else:
            train = FfcProgram(twin.pulse_angle_rad, twin.timing).rest(0.02).hold(
                r.motion.hold_velocity_rad_s, r.motion.t_end - 0.02).build()
            t_end = train.t_end
        alone = simulate(twin.params, train.to_schedule(), t_end, fs_out=TWIN_FS_HZ,
                         chopper=twin.chopper)
        assert np.array_equal(r.t, alone.t)
        assert np.array_equal(r.motor_angle, alone.motor_angle)
        assert np.array_equal(r.commanded_angle, alone.commanded_angle)
        assert r.stall_time == alone.stall_time
        assert np.array_equal(r.pulses.times, train.times)
    assert any(r.stall_time for r in runs) and not all(r.stall_time for r in runs)


def test_the_kernel_arrays_kept_per_params_object_follow_replace():
    # simulate keeps the parameter vector on the (frozen) DriveParams object: a replaced
    # copy must get its own, and the kept one must not change the result of a rerun
    sched = ramp(20.0)
    first = simulate(MOTOR, sched, 0.4)
    other = simulate(MOTOR.replace(supply_voltage_v=12.0), sched, 0.4)
    again = simulate(MOTOR, sched, 0.4)
    assert np.array_equal(first.phase_a_voltage, again.phase_a_voltage)
    assert not np.array_equal(first.phase_a_current, other.phase_a_current)
    fresh = DriveParams.from_rig(RIG, system="motor")  # nothing kept yet
    assert np.array_equal(simulate(fresh, sched, 0.4).motor_angle, first.motor_angle)


@pytest.mark.parametrize("name", ["ppf_tuning_motor_01.tdms", "ppf_tuning_drive_01.tdms",
                                  "single_step_motor_01.tdms",
                                  # closed loops, recorded with the chunked loop: now one
                                  # compiled call (vibelab.drive.closed_loop)
                                  "step_response_motor_01.tdms",
                                  "step_response_drive_01.tdms",
                                  "step_response_drive_08.tdms"])
def test_the_example_campaigns_recordings_are_regenerated_sample_for_sample(name):
    # the pin of "today's runs": data/example-campaign was recorded before the PPF was
    # compiled and simulate's set-up was cached; the same experiment with the seed in the
    # file must give the same samples (the accelerometer channel is the kernel's float
    # truth plus seeded noise, so a changed bit of the physics shows; the ppf_tuning runs
    # go through run_ppf). Like the campaign's own byte-identical regeneration, this
    # holds on the machine the data was made on (fast-math code can differ per CPU).
    import tomllib
    from pathlib import Path

    import vibelab.io as vio
    from vibelab.drive import SimOptions, run_experiment

    camp = Path(__file__).resolve().parents[1] / "data" / "example-campaign"
    spec = next(r for r in tomllib.loads((camp / "runs.toml").read_text())["runs"]
                if r["file"] == name)
    stored = vio.read(camp / name)
    params = dict(spec["params"])
    seed = stored.meta["file_properties"]["seed"]
    if spec["experiment"] == "step_response":  # its PPF's bands are recorded flat
        from vibelab.drive.experiments import step_response

        flat = params.pop("ppf_avoid_bands_rad_s", [])
        run = step_response(vio.load_runs(camp).rig, spec["system"], SimOptions(), seed=seed,
                            avoid_bands_rad_s=tuple(zip(flat[0::2], flat[1::2], strict=True)),
                            **params)
    else:
        run = run_experiment(spec["experiment"], vio.load_runs(camp).rig, spec["system"],
                             params, SimOptions(), seed=seed)
    assert run.recording.channels == stored.channels
    assert np.array_equal(run.recording.data, stored.data)


def test_kernel_cached_is_false_while_the_compiled_ppf_is_not_in_the_cache(monkeypatch):
    # the compiled PPF is the second thing a first identify compiles (~6 s of CPU): the
    # compile notice must come when either is missing
    from vibelab.drive import _ppf_kernel, firmware, kernel_cached
    from vibelab.drive.experiments import step_response

    firmware.run_ppf([0.0], [1000.0], firmware.PpfConfig(), ALPHA, 0.05)
    simulate(MOTOR, StepSchedule.empty(), 0.002)
    step_response(duration_s=0.05)  # the compiled closed loop, the third kernel
    assert kernel_cached()
    monkeypatch.setattr(_ppf_kernel._ppf_run_core._cache._cache_file, "_load_index", dict)
    assert not kernel_cached()


def test_kernel_cached_is_false_while_the_compiled_closed_loop_is_not_in_the_cache(
        monkeypatch):
    # a first step response or PPF check compiles the closed loop (~20 s of CPU)
    from types import SimpleNamespace

    from vibelab.drive import _closed_loop_kernel, kernel_cached
    from vibelab.drive.experiments import step_response

    simulate(MOTOR, StepSchedule.empty(), 0.002)
    step_response(duration_s=0.05)
    assert kernel_cached()
    empty = SimpleNamespace(_cache=SimpleNamespace(_cache_file=SimpleNamespace(
        _load_index=dict)))
    monkeypatch.setattr(_closed_loop_kernel, "cache_probe", lambda: empty)
    assert not kernel_cached()


def test_unsorted_pulses_are_still_refused_by_the_cheaper_checks():
    # StepSchedule and PulseTrain check their times with array methods now (one of each
    # per feedback period of a closed loop); the refusals are the same
    from vibelab.drive.firmware import PulseTrain

    with pytest.raises(ParameterError, match="pulse times must be sorted"):
        PulseTrain([0.1, 0.3, 0.2], [1, 1, 1], [0.0], [1.0], ALPHA, 1.0)
    with pytest.raises(ParameterError, match="StepSchedule times must be sorted"):
        StepSchedule([0.1, 0.05])
    with pytest.raises(ParameterError, match="StepSchedule times must be finite"):
        StepSchedule([0.1, np.nan])
    with pytest.raises(ParameterError, match="directions must be"):
        StepSchedule([0.1, 0.2], [1, 2])
    assert PulseTrain([0.1, 0.1, 0.2], [1, -1, 1], [0.0], [1.0], ALPHA, 1.0).n_pulses == 3
