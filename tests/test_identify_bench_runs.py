"""Runs as a bench records them: encoders and accelerometers, the command rebuilt.

The independent reference is the same simulated run written with the firmware's
command channels (``SimOptions(with_command=True)``): the same seed gives the same
physics and sensor samples, so an analysis of the encoder-only file must reach what the
analysis of the full file reaches, within the uncertainty the alignment adds.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import vibelab.io as vio
from vibelab.drive import experiments as E
from vibelab.drive import programme as P
from vibelab.errors import ChannelError, ConfigError, ParameterError
from vibelab.identify import analyse_run
from vibelab.identify.command import rebuild_command, with_command
from vibelab.io.manifests import THESIS_RIG_TOML
from vibelab.recording import Recording

RIG = vio.thesis_rig()
COMMAND = ("command_velocity", "command_steps", "control_signal")

CASES = [
    ("max_velocity", "motor", {"start_velocity_rad_s": 30.0, "end_velocity_rad_s": 45.0,
                               "ramp_rate_rad_s2": 5.0}),
    ("max_acceleration", "motor", {"initial_velocity_rad_s": 10.0,
                                   "target_velocity_rad_s": 30.0}),
    ("max_acceleration", "motor", {"initial_velocity_rad_s": 10.0,
                                   "target_velocity_rad_s": 60.0}),
    ("velocity_validation", "motor", {"velocity_rad_s": 20.0}),
    ("vibration_sweep", "drive", {"end_velocity_rad_s": 12.0}),
    ("ppf_tuning", "motor", {"hold_s": 0.6}),
    ("displacement_validation", "motor", {"velocity_rad_s": 5.0, "steps": 20}),
    # closed loop: the controller is rerun on the recorded counts; the first slips (a
    # full scale of 50 rad/s on a motor that pulls out at 37), the second does not
    ("step_response", "motor", {"kp": 5.0, "omega_max_rad_s": 50.0}),
    ("step_response", "drive", {"controller": "pd", "kp": 4.0, "kd": 5.0,
                                "omega_max_rad_s": 26.0}),
]


def _read(run, tmp_path, name="run.tdms"):
    path = run.write(tmp_path / name)
    return vio.read_all(path, rig=RIG), str(path)


def _both(tmp_path, experiment, system, params, seed=3):
    """The analysis of the run with its command channels and of the bench's file."""
    out = []
    for wc in (True, False):
        run = E.run_experiment(experiment, RIG, system, params,
                               E.SimOptions(with_command=wc), seed=seed)
        recs, path = _read(run, tmp_path, f"{experiment}_{wc}.tdms")
        has = {c for r in recs.values() for c in r.channels}
        assert bool(has & set(COMMAND)) is wc  # the bench's file has no command channel
        out.append(analyse_run(recs, experiment=None, system=None, rig=RIG, path=path))
    return out


def _strip(rec: Recording, drop_samples: int = 0) -> Recording:
    """The recording without command channels, its first samples dropped and the clock
    restarted at 0 (a DAQ task started after the firmware)."""
    keep = [i for i, c in enumerate(rec.channels) if c not in COMMAND]
    return Recording(rec.data[drop_samples:, keep], fs=rec.fs,
                     channels=[rec.channels[i] for i in keep],
                     units=[rec.units[i] for i in keep], meta=dict(rec.meta))


# ----------------------------------------------------------------- the rebuilt program
@pytest.mark.parametrize("experiment", E.OPEN_LOOP_EXPERIMENTS)
def test_command_program_is_what_the_simulator_issued(experiment):
    system = "drive" if experiment == "vibration_sweep" else "motor"
    params = {"ppf_tuning": {"hold_s": 0.3}, "vibration_sweep": {"end_velocity_rad_s": 6.0},
              "max_velocity": {"end_velocity_rad_s": 40.0, "ramp_rate_rad_s2": 20.0},
              "daq_validation": {"duration_s": 1.0}}.get(experiment, {})
    run = E.run_experiment(experiment, RIG, system, params, E.SimOptions(noise=False),
                           seed=1)
    props = run.recording.meta["file_properties"]
    pulses, t_end, control = E.command_program(experiment, props, RIG)
    # the same pulses, to the last bit: both come from one program builder
    np.testing.assert_array_equal(pulses.times, run.pulses.times)
    np.testing.assert_array_equal(pulses.command_velocity, run.pulses.command_velocity)
    # the record ends within a sample period of the program's end (two at daq_validation,
    # whose logger keeps every other sample at 1 kHz)
    assert 0 <= t_end - run.sample_times[-1] <= 2.5e-3
    assert (control is not None) is (experiment == "ppf_tuning")


def test_a_closed_loop_program_is_not_rebuilt():
    with pytest.raises(ParameterError, match="'step_response' program cannot be rebuilt"):
        E.command_program("step_response", {}, RIG)


def test_the_bench_file_holds_sensors_and_parameters_only(tmp_path):
    run = E.max_acceleration(RIG, "drive", seed=4, initial_velocity_rad_s=5.0,
                             target_velocity_rad_s=12.0, hold_target_s=0.1)
    assert run.recording.channels == ("Motor Encoder", "Screw Encoder", "Dev1/ai0")
    props = run.recording.meta["file_properties"]
    assert props["target_velocity_rad_s"] == 12.0
    # the firmware's timing, which the program is rebuilt with (FirmwareTiming defaults)
    assert props["timer_resolution_s"] == 4e-6 and props["loop_overhead_s"] == 18e-6
    with pytest.raises(ParameterError, match="with_command must be True or False"):
        E.SimOptions(with_command="yes")
    with pytest.raises(ParameterError, match="with_command must be True or False"):
        P.campaign(None, tmp_path / "c", reduced=True, with_command=1)


# ----------------------------------------------------------------- the same answers
@pytest.mark.parametrize(("experiment", "system", "params"), CASES,
                         ids=[f"{c[0]}-{c[2].get('target_velocity_rad_s', '')}"
                              for c in CASES])
def test_the_bench_file_identifies_as_the_file_with_the_command(tmp_path, experiment,
                                                                 system, params):
    full, bench = _both(tmp_path, experiment, system, params)
    r, b = full.result, bench.result
    assert bench.evidence["command"]["rebuilt_channels"]
    # the simulated DAQ starts with the firmware: the offset is 0, found within its bound
    cmd = bench.evidence["command"]
    assert abs(cmd["offset_s"]) <= cmd["offset_uncertainty_s"]
    if experiment == "max_velocity":
        assert r["stalled"] and b["stalled"]
        # tolerance: the stall set-point's own uncertainty (one sample + the alignment)
        assert b["stall_velocity_rad_s"] == pytest.approx(
            r["stall_velocity_rad_s"], abs=b["stall_velocity_uncertainty_rad_s"])
        assert b["stall_velocity_uncertainty_rad_s"] > r["stall_velocity_uncertainty_rad_s"]
        assert b["stall_methods_agree"] is True
    elif experiment == "max_acceleration":
        assert b["survived"] == r["survived"]
        # a survived jump stays far inside the pole pitch, a stall runs far beyond it:
        # neither is within the alignment's 1 ms x 20 or 50 rad/s / alpha = 0.6-1.6 steps
        assert b["verdict_certain"] is True
        assert r["verdict_certain"] is True
    elif experiment == "velocity_validation":
        # 1 ms of alignment moves the window by a sample: 0.1 % of 20 rad/s
        assert b["measured_velocity_rad_s"] == pytest.approx(r["measured_velocity_rad_s"],
                                                             rel=1e-3)
    elif experiment == "vibration_sweep":
        assert b["resonant_velocities_rad_s"] == pytest.approx(
            r["resonant_velocities_rad_s"], rel=0.03)
    elif experiment == "ppf_tuning":
        for key, value in r.items():
            if isinstance(value, float):
                assert b[key] == pytest.approx(value, rel=0.01, abs=1e-9), key
    elif experiment == "step_response":
        for key in ("stability", "stable", "stall_reason", "steady_state_error_steps"):
            assert b[key] == r[key], key
        for key in ("overshoot_percent", "overshoot_saturation_corrected_percent",
                    "settling_time_s", "rise_time_s"):
            assert (b[key] is None) is (r[key] is None), key
            if r[key] is not None:
                # the same counts drive the same controller: equal to rounding
                assert b[key] == pytest.approx(r[key], rel=1e-6, abs=1e-9), key
    else:
        assert b["outcome"] == r["outcome"]
        assert b["error_steps"] == pytest.approx(r["error_steps"], abs=0.05)


def test_the_alignment_finds_a_daq_started_late(tmp_path):
    """A DAQ started 37 ms after the firmware: the offset is -37 ms (+/- its bound)."""
    run = E.run_experiment("max_velocity", RIG, "motor",
                           {"start_velocity_rad_s": 30.0, "end_velocity_rad_s": 45.0,
                            "ramp_rate_rad_s2": 5.0}, E.SimOptions(with_command=True),
                           seed=5)
    recs, path = _read(run, tmp_path)
    rec = next(iter(recs.values()))
    full = analyse_run(rec, experiment=None, system=None, rig=RIG)
    late = _strip(rec, drop_samples=37)
    prof = rebuild_command(late, "max_velocity", rec.meta["file_properties"], RIG)
    assert prof.offset_s == pytest.approx(-0.037, abs=prof.offset_uncertainty_s)
    # the bound: one sample plus the response delay, halved
    assert prof.offset_uncertainty_s == pytest.approx(0.5 * (1e-3 + 1e-3))
    bench = analyse_run(late, experiment=None, system=None, rig=RIG)
    assert bench.result["stall_velocity_rad_s"] == pytest.approx(
        full.result["stall_velocity_rad_s"], abs=bench.result["stall_velocity_uncertainty_rad_s"])
    assert bench.result["stall_time_s"] == pytest.approx(
        full.result["stall_time_s"] - 0.037, abs=2e-3)


def test_a_recorded_command_that_contradicts_the_parameters_is_named(tmp_path):
    run = E.run_experiment("velocity_validation", RIG, "motor", {"velocity_rad_s": 20.0},
                           E.SimOptions(with_command=True), seed=2)
    recs, _ = _read(run, tmp_path)
    rec = next(iter(recs.values()))
    # the manifest says 25 rad/s where the firmware ran 20: the recorded set-point wins
    params = {**rec.meta["file_properties"], "velocity_rad_s": 25.0}
    out, info, warnings, _ = with_command(rec, "velocity_validation", params, RIG)
    assert out is rec and info["rebuilt_channels"] == []
    assert info["checked_channels"]["command_velocity"] > 0.5
    assert any("recorded command_velocity channel differs" in w for w in warnings)
    # the true parameters: no warning
    _, _, warnings, _ = with_command(rec, "velocity_validation",
                                     rec.meta["file_properties"], RIG)
    assert warnings == []


def test_an_encoder_that_never_moves_cannot_be_aligned():
    rec = Recording(np.zeros((500, 1)), fs=1000.0, channels=["motor_angle"], units=["rad"])
    with pytest.raises(ChannelError, match="never moves"):
        rebuild_command(rec, "velocity_validation", {"velocity_rad_s": 20.0}, RIG)


def test_the_two_stall_criteria_disagreeing_is_a_warning():
    """A rotor that follows its ramp while the recorded step count claims 8 steps more
    from 1 s on: the following error grows by a pole pitch, the velocity never falls."""
    fs, a = 1000.0, 5.0
    t = np.arange(3000) / fs
    v = 30.0 + a * t
    theta = np.cumsum(v) / fs
    alpha = 2 * np.pi / 200
    steps = np.floor(theta / alpha) + np.where(t >= 1.0, 8.0, 0.0)
    rec = Recording(np.column_stack([theta, v, steps]), fs=fs,
                    channels=["motor_angle", "command_velocity", "command_steps"],
                    units=["rad", "rad/s", "step"])
    res = analyse_run(rec, experiment="max_velocity", system="motor", rig=RIG,
                      params={"ramp_rate_rad_s2": a, "start_velocity_rad_s": 30.0})
    assert res.result["stall_time_s"] == pytest.approx(1.0, abs=2e-3)
    assert res.result["stall_methods_agree"] is False
    assert res.result["stall_velocity_collapse_rad_s"] is None
    assert any("two stall criteria disagree" in w for w in res.warnings)


# ----------------------------------------------------------------- the whole pipeline
def test_the_pipeline_gives_the_same_limits_and_ppf_on_both_forms(tmp_path):
    from vibelab import pipeline
    from vibelab.commands.simulate import identify_written_run

    out = {}
    for wc in (True, False):
        camp = tmp_path / f"camp_{wc}"
        P.campaign(None, camp, reduced=True, seed=7, analyse=identify_written_run,
                   with_command=wc)
        res = pipeline.identify_campaign(camp, tmp_path / f"out_{wc}", jobs=1)
        out[wc] = json.loads((tmp_path / f"out_{wc}" / "results.json").read_text())
        assert not res.failed
    for system in ("motor", "drive"):
        full, bench = out[True]["systems"][system], out[False]["systems"][system]
        # within 3 %: the alignment adds at most 2 ramp-rate x 1 ms to a stall
        assert bench["stall_velocity_rad_s"] == pytest.approx(full["stall_velocity_rad_s"],
                                                              rel=0.03)
        jf = {(p["initial_velocity_rad_s"], p["max_survived_jump_rad_s"])
              for p in full["max_jump_curve"]}
        jb = {(p["initial_velocity_rad_s"], p["max_survived_jump_rad_s"])
              for p in bench["max_jump_curve"]}
        assert jf == jb
        for name in ("ppf_motor.toml", "ppf_drive.toml"):
            pf = vio_ppf(tmp_path / "out_True" / name)
            pb = vio_ppf(tmp_path / "out_False" / name)
            for key, value in pf.items():
                if isinstance(value, float):
                    assert pb[key] == pytest.approx(value, rel=0.03), (name, key)


def vio_ppf(path):
    import tomllib

    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    return {k: v for k, v in doc.get("ppf", doc).items() if not isinstance(v, dict)}


# ----------------------------------------------------------------- a folder without manifest
def _bench_folder(tmp_path):
    """Three bench files: one that says everything, one told by its name only (its
    properties stripped but for the parameters), one that says nothing."""
    from vibelab.io import write

    d = tmp_path / "bench"
    d.mkdir()
    (d / "rig.toml").write_text(THESIS_RIG_TOML)
    run = E.max_velocity(RIG, "motor", seed=1, start_velocity_rad_s=30.0,
                         end_velocity_rad_s=45.0, ramp_rate_rad_s2=5.0)
    run.write(d / "max_velocity_motor_01.tdms")
    rec = run.recording
    props = dict(rec.meta["file_properties"])
    named = {k: v for k, v in props.items() if k not in ("experiment", "system")}
    write(rec.replace("properties", meta={"file_properties": named}),
          d / "maxvel_drive_2.tdms")
    write(rec.replace("properties", meta={"file_properties": {}}), d / "run7.tdms")
    return d


def test_manifest_drafts_what_the_files_say_and_names_what_is_missing(tmp_path, capsys):
    import tomllib

    from vibelab.cli import main

    d = _bench_folder(tmp_path)
    assert main(["identify", str(d), "--out", str(tmp_path / "o")]) == 2
    assert f"vibelab manifest {d}" in capsys.readouterr().err
    assert main(["manifest", str(d)]) == 0
    assert "3 runs, 2 told completely" in capsys.readouterr().out
    text = (d / "runs.toml").read_text()
    doc = tomllib.loads(text)
    assert doc["rig"] == "rig.toml"
    by_file = {r["file"]: r for r in doc["runs"]}
    assert set(by_file) == {"max_velocity_motor_01.tdms", "maxvel_drive_2.tdms"}
    assert by_file["max_velocity_motor_01.tdms"]["experiment"] == "max_velocity"
    # the name said the experiment and the system, the properties the parameters
    assert by_file["maxvel_drive_2.tdms"]["experiment"] == "max_velocity"
    assert by_file["maxvel_drive_2.tdms"]["system"] == "drive"
    assert by_file["maxvel_drive_2.tdms"]["params"]["ramp_rate_rad_s2"] == 5.0
    assert "# run7.tdms: missing the experiment" in text
    # the draft is read back, and identifies
    camp = vio.load_runs(d)
    assert len(camp) == 2
    assert main(["identify", str(d), "--out", str(tmp_path / "o")]) == 0
    # a manifest is never replaced
    assert main(["manifest", str(d)]) == 2
    assert "already exists" in capsys.readouterr().err


def test_manifest_names_missing_parameters_of_a_run_without_its_command(tmp_path):
    from vibelab.identify.manifest import draft_manifest
    from vibelab.io import write

    d = tmp_path / "b"
    d.mkdir()
    run = E.velocity_validation(RIG, "motor", seed=1, hold_s=0.3)
    props = {k: v for k, v in run.recording.meta["file_properties"].items()
             if k != "ramp_rate_rad_s2"}
    write(run.recording.replace("p", meta={"file_properties": props}), d / "v.tdms")
    text, runs = draft_manifest(d)
    assert runs[0].experiment == "velocity_validation"
    assert any("ramp_rate_rad_s2" in m and "rebuilt" in m for m in runs[0].missing)
    assert text.count("[[runs]]") == text.count("# [[runs]]") == 1
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="holds no run file"):
        draft_manifest(tmp_path / "empty")
    with pytest.raises(ConfigError, match="campaign folder not found"):
        draft_manifest(tmp_path / "nowhere")


# ----------------------------------------------------------------- a PPF's avoid bands
#: Bands a PPF run is made with: the motor's low-speed band (docs/simulator.md 7.3) and
#: one its ramp to 33 rad/s must also jump over.
BANDS = ((3.0, 7.8), (12.0, 14.0))
#: PPF runs whose ramp crosses both bands (alpha 4: a few levels per jump, so a level
#: inside a band would be held for 10 ms), full scale under the 37 rad/s pull-out.
BAND_CASES = [("ppf_tuning", {"hold_s": 0.6, "omega_max_rad_s": 33.0, "alpha_rate": 4.0,
                              "dead_zone": 35.0}),
              ("step_response", {"kp": 5.0, "omega_max_rad_s": 33.0, "alpha_rate": 4.0,
                                 "dead_zone": 35.0})]


def _banded(tmp_path, experiment, params, with_command, seed=3):
    """The run simulated with the bands, and its motor clock as read back with the rig."""
    run = getattr(E, experiment)(RIG, "motor", E.SimOptions(with_command=with_command),
                                 seed=seed, avoid_bands_rad_s=BANDS, **params)
    recs, path = _read(run, tmp_path, f"{experiment}_{with_command}.tdms")
    rec = next(r for r in recs.values() if "motor_angle" in r.channels)
    return run, rec, path


@pytest.mark.parametrize(("experiment", "params"), BAND_CASES, ids=[c[0] for c in BAND_CASES])
@pytest.mark.parametrize("form", ["text", "pairs_text", "flat", "pairs"])
def test_the_rebuilt_command_honours_the_runs_avoid_bands(tmp_path, experiment, params, form):
    """The pulses rebuilt from the parameters are the simulator's, bit for bit, with the
    bands read from the text property the simulator writes (and the pairs' text older
    runs hold), from the flat array
    [lo1, hi1, ...] a bench logger or a manifest holds, or from a list of pairs.
    Without the bands the PPF ramp dwells a level inside them and the pulses differ."""
    run, rec, _ = _banded(tmp_path, experiment, params, with_command=False)
    props = rec.meta["file_properties"]
    # the simulator writes the flat list's JSON text (a TDMS property holds no list)
    assert json.loads(props["ppf_avoid_bands_rad_s"]) == [x for b in BANDS for x in b]
    given = {"text": props["ppf_avoid_bands_rad_s"],
             "pairs_text": repr([list(b) for b in BANDS]),
             "flat": np.array([x for b in BANDS for x in b]),
             "pairs": [list(b) for b in BANDS]}[form]
    prof = rebuild_command(rec, experiment, {**props, "ppf_avoid_bands_rad_s": given}, RIG)
    np.testing.assert_array_equal(prof.pulses.times, run.pulses.times)
    np.testing.assert_array_equal(prof.pulses.command_velocity, run.pulses.command_velocity)
    # the reference is sensitive to the bands: rebuilt without them, the program differs
    bare = {k: v for k, v in props.items() if k != "ppf_avoid_bands_rad_s"}
    other = rebuild_command(rec, experiment, bare, RIG)
    assert other.pulses.n_pulses != run.pulses.n_pulses or not np.array_equal(
        other.pulses.times, run.pulses.times)


@pytest.mark.parametrize(("experiment", "params"), BAND_CASES, ids=[c[0] for c in BAND_CASES])
def test_stripped_of_its_command_a_banded_run_identifies_the_same(tmp_path, experiment,
                                                                  params):
    """simulate (with the command channels) -> strip them -> identify: the verdict is the
    one the recorded command gives. (Rebuilt without the bands, the step response's
    command runs ahead of the rotor that skipped the band and reads as a pole slip.)"""
    _, rec, path = _banded(tmp_path, experiment, params, with_command=True)
    assert set(COMMAND) & set(rec.channels)
    full = analyse_run(rec, experiment=None, system=None, rig=RIG, path=path).result
    bench = analyse_run(_strip(rec), experiment=None, system=None, rig=RIG, path=path)
    assert bench.evidence["command"]["rebuilt_channels"]
    b = bench.result
    if experiment == "ppf_tuning":
        assert b["stalled"] is full["stalled"] is False
        for key in ("measured_max_velocity_rad_s", "measured_acceleration_rad_s2", "k_ppf"):
            # the same encoder samples and the same program: equal to rounding
            assert b[key] == pytest.approx(full[key], rel=1e-9), key
    else:
        for key in ("stability", "stable", "stall_reason"):
            assert b[key] == full[key], key
        assert full["stall_reason"] is None  # the bands held it: no slip to agree on
        for key in ("settling_time_s", "rise_time_s", "overshoot_percent"):
            # None (a response that has not settled in its record) on both sides, or equal
            assert (b[key] is None) is (full[key] is None), key
            if full[key] is not None:
                assert b[key] == pytest.approx(full[key], rel=1e-6, abs=1e-9), key


@pytest.mark.parametrize("value, match", [
    ("[[3.0, 7.8], [12.0]]", "not a list of"),
    ("3.0 to 7.8", "not a list of"),
    ([3.0, 7.8, 12.0], "not a list of"),
    ([[7.8, 3.0]], "not a list of"),
    ([[-1.0, 3.0]], "not a list of"),
    (["a", "b"], "not a list of"),
    ("[[3.0, inf]]", "not a list of"),
])
def test_unreadable_avoid_bands_are_refused_naming_the_property(value, match):
    from vibelab.identify.command import avoid_bands

    with pytest.raises(ParameterError, match=rf"ppf_avoid_bands_rad_s is {match}"):
        avoid_bands({"ppf_avoid_bands_rad_s": value}, path="run.tdms")


def test_avoid_bands_forms_agree():
    from vibelab.identify.command import avoid_bands

    want = ((3.0, 7.8), (12.0, 14.0))
    assert avoid_bands({"ppf_avoid_bands_rad_s": "[[3.0, 7.8], [12.0, 14.0]]"}) == want
    assert avoid_bands({"ppf_avoid_bands_rad_s": [3.0, 7.8, 12.0, 14.0]}) == want
    assert avoid_bands({"ppf_avoid_bands_rad_s": np.array([3.0, 7.8, 12.0, 14.0])}) == want
    assert avoid_bands({"ppf_avoid_bands_rad_s": "[]"}) == ()
    assert avoid_bands({"ppf_avoid_bands_rad_s": []}) == ()
    assert avoid_bands({}) == ()


def test_manifest_takes_a_run_in_every_registered_format(tmp_path):
    """A run saved in any format vibelab reads is drafted (here NumPy .npz, registered in
    vibelab.io.formats after the manifest's own list was written); a TDMS index is not
    a run of its own."""
    from vibelab.identify.manifest import RUN_SUFFIXES, draft_manifest
    from vibelab.io.formats import REGISTRY

    registered = {s for fmt in REGISTRY.values() for s in fmt.suffixes}
    assert set(RUN_SUFFIXES) == registered - {".tdms_index"}
    rec = Recording(np.zeros((64, 2)), 1000.0, ["motor_angle", "screw_angle"],
                    units=["rad", "rad"])
    vio.write(rec, tmp_path / "daq_validation_drive_01.npz")
    text, runs = draft_manifest(tmp_path)
    assert [r.file for r in runs] == ["daq_validation_drive_01.npz"]
    assert 'file = "daq_validation_drive_01.npz"' in text


def test_a_zero_width_band_reads_as_the_firmware_takes_it():
    """The firmware's PpfConfig accepts lo == hi, so a run made with one is identified."""
    from vibelab.drive.firmware import PpfConfig
    from vibelab.identify.command import avoid_bands

    PpfConfig(omega_max_rad_s=30.0, alpha_rate=4.0, avoid_bands_rad_s=((5.0, 5.0),))
    assert avoid_bands({"ppf_avoid_bands_rad_s": "[5.0, 5.0]"}) == ((5.0, 5.0),)
