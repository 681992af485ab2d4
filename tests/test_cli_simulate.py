"""`vibelab simulate`: experiments and the campaign from the command line."""

import re

import numpy as np
import pytest

import vibelab.io as vio
from vibelab.cli import main
from vibelab.io.manifests import THESIS_RIG_TOML


@pytest.fixture()
def rig_toml(tmp_path):
    p = tmp_path / "rig.toml"
    p.write_text(THESIS_RIG_TOML)
    return p


def test_simulate_writes_a_run_the_rig_reads(tmp_path, rig_toml, capsys):
    out = tmp_path / "jump.tdms"
    rc = main(["simulate", "max_acceleration", "--rig", str(rig_toml), "--system", "drive",
               "--param", "initial_velocity_rad_s=4", "--param", "target_velocity_rad_s=10",
               "--param", "hold_target_s=0.1", "--param", "daq_rate_hz=500",
               "--seed", "3", "--with-command", "--out", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "wrote" in text and "max_acceleration (drive)" in text
    rec = vio.read(out, rig=rig_toml)
    assert rec.fs == 500.0
    assert {"motor_angle", "screw_angle", "accel_bearing_y", "command_velocity"} <= set(
        rec.channels)
    props = rec.meta["file_properties"]
    assert props["initial_velocity_rad_s"] == 4.0 and props["target_velocity_rad_s"] == 10.0
    assert props["daq_rate_hz"] == 500.0


def test_simulate_same_seed_same_file_and_csv_by_suffix(tmp_path):
    args = ["simulate", "single_step", "--seed", "5", "--param", "duration_s=0.5"]
    for suffix in (".csv", ".tdms"):
        assert main(args + ["--out", str(tmp_path / f"a{suffix}")]) == 0
        assert main(args + ["--out", str(tmp_path / f"b{suffix}")]) == 0
        assert (tmp_path / f"a{suffix}").read_bytes() == (tmp_path / f"b{suffix}").read_bytes()
    # ...and the seed is really used: another seed gives other noise, so other bytes
    # (without this the equality above would also hold for a seed that is ignored)
    other = ["simulate", "single_step", "--seed", "6", "--param", "duration_s=0.5"]
    assert main(other + ["--out", str(tmp_path / "c.csv")]) == 0
    assert (tmp_path / "c.csv").read_bytes() != (tmp_path / "a.csv").read_bytes()
    assert vio.read(tmp_path / "a.tdms").meta["file_properties"]["seed"] == 5
    rec = vio.read(tmp_path / "a.csv")
    assert "Motor Encoder" in rec.channels  # no rig: the file's own (source) names


def test_simulate_truth_and_no_noise(tmp_path):
    out = tmp_path / "t.tdms"
    assert main(["simulate", "single_step", "--no-noise", "--truth", "--out", str(out)]) == 0
    rec = vio.read(out)
    assert "true_motor_angle" in rec.channels
    q = 2 * np.pi / 2400
    err = rec["true_motor_angle"] - rec["Motor Encoder"] * q
    assert np.all((err > -1e-9) & (err < q))


@pytest.mark.parametrize(
    "argv, match",
    [
        (["simulate", "max_velocity", "--param", "bogus=1", "--out", "x.tdms"],
         r"unknown parameter\(s\) \['bogus'\].*valid parameters are \['approach_rate_rad_s2', "
         r"'daq_rate_hz', 'end_velocity_rad_s', 'ramp_rate_rad_s2', 'start_velocity_rad_s'\]"),
        (["simulate", "single_step", "--param", "duration_s", "--out", "x.tdms"],
         "is not KEY=VALUE"),
        (["simulate", "single_step", "--out", "x.h5"], "must end in .tdms or .csv"),
        (["simulate", "campaign", "--param", "a=1", "--out", "d"], "takes no --param"),
        (["simulate", "single_step", "--rig", "/no/such/rig.toml", "--out", "x.tdms"],
         "rig file not found"),
    ],
)
def test_simulate_errors_are_one_line_exit_2(argv, match, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("vibelab: error:") and len(err.strip().splitlines()) == 1
    assert re.search(match, err)


def test_simulate_unknown_experiment_is_a_usage_error(capsys):
    assert main(["simulate", "warp_drive", "--out", "x.tdms"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_simulate_campaign_cli(tmp_path, monkeypatch, capsys):
    # the full campaign is the CLI's job; the reduced one keeps this test short
    from vibelab.drive import programme

    real = programme.campaign
    monkeypatch.setattr(programme, "campaign",
                        lambda *a, **k: real(*a, **{**k, "reduced": True}))
    rc = main(["simulate", "campaign", "--format", "csv", "--out", str(tmp_path / "c")])
    assert rc == 0
    assert "runs.toml" in capsys.readouterr().out
    camp = vio.load_runs(tmp_path / "c")
    assert all(r.file.endswith(".csv") for r in camp)
    assert (tmp_path / "c" / "README.md").exists()


@pytest.mark.parametrize("argv", [["simulate", "single_step", "--seed", "-1", "--out", "x.tdms"],
                                  ["simulate", "campaign", "--seed", "-3", "--out", "c"]])
def test_a_negative_seed_is_a_one_line_error_not_a_traceback(argv, capsys, tmp_path,
                                                             monkeypatch):
    # numpy's generators take non-negative seeds only; before the fix -1 reached
    # np.random.default_rng and left a ValueError traceback (exit 1)
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("vibelab: error:") and len(err.strip().splitlines()) == 1
    assert re.search(r"--seed must be a whole number >= 0, got -\d", err)
    assert not any(tmp_path.iterdir())  # nothing written, no campaign folder made


def test_simulate_refuses_to_overwrite_its_rig_file(tmp_path, capsys):
    # the rig is the run's input: a rig file that happens to carry a .csv suffix must not
    # be replaced by the simulated run (before the fix it was, silently)
    rig = tmp_path / "bench.csv"
    rig.write_text(THESIS_RIG_TOML)
    assert main(["simulate", "single_step", "--rig", str(rig), "--out", str(rig)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "refusing to overwrite the rig file" in err
    assert rig.read_text() == THESIS_RIG_TOML


@pytest.mark.parametrize("where, match", [("missing/run.tdms", "folder to write into does "
                                                               "not exist"),
                                          ("adir.tdms", "is a folder")])
def test_simulate_checks_the_output_path_before_simulating(where, match, tmp_path,
                                                           monkeypatch, capsys):
    # a bad --out used to be found only when writing, after the whole simulation (minutes
    # for a slow max_velocity ramp); now nothing is simulated
    from vibelab.drive import experiments

    (tmp_path / "adir.tdms").mkdir()

    def never(*a, **k):
        raise AssertionError("simulated although --out cannot be written")

    monkeypatch.setattr(experiments, "run_experiment", never)
    assert main(["simulate", "single_step", "--out", str(tmp_path / where)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vibelab: error:") and len(err.strip().splitlines()) == 1
    assert match in err


def test_simulate_campaign_out_must_be_a_folder(tmp_path, monkeypatch, capsys):
    from vibelab.drive import programme

    monkeypatch.setattr(programme, "campaign", lambda *a, **k: pytest.fail("ran"))
    f = tmp_path / "rig.toml"
    f.write_text(THESIS_RIG_TOML)
    # before the fix: FileExistsError traceback from mkdir, exit 1
    assert main(["simulate", "campaign", "--rig", str(f), "--out", str(f)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "is a file, not a folder" in err
    assert f.read_text() == THESIS_RIG_TOML


def test_a_run_too_large_for_memory_is_one_line(monkeypatch, tmp_path, capsys):
    # `--param daq_rate_hz=1e9` asked numpy for 77 GiB and ended in a MemoryError
    # traceback; an over-sized request is the user's to change, not a bug. (Monkeypatched:
    # really allocating would depend on the machine's memory.)
    from vibelab.drive import experiments

    def huge(*a, **k):
        raise MemoryError("Unable to allocate 77.5 GiB")

    monkeypatch.setattr(experiments, "run_experiment", huge)
    rc = main(["simulate", "single_step", "--param", "daq_rate_hz=1e9",
               "--out", str(tmp_path / "x.tdms")])
    assert rc == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert re.search(r"too large for memory.*Unable to allocate 77.5 GiB", err)
    assert not (tmp_path / "x.tdms").exists()


@pytest.mark.parametrize(
    "param, match",
    [
        # Python's float() reads "0_5" as 5 and "１" (full-width) as 1: a typo of 0.5 ran
        # silently at ten times the duration. Only plain decimal numbers are numbers here.
        ("duration_s=0_5", r"parameter duration_s must be a number, got '0_5'"),
        ("duration_s=\uff11", "parameter duration_s must be a number"),
        ("duration_s=0x10", "parameter duration_s must be a number, got '0x10'"),
        ("duration_s=-0.5", "parameter duration_s must be > 0, got -0.5"),
    ],
)
def test_simulate_param_values_must_be_plain_numbers(param, match, tmp_path, capsys):
    assert main(["simulate", "single_step", "--param", param,
                 "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and re.search(match, err)
    assert not (tmp_path / "x.csv").exists()


def test_simulate_param_given_twice_is_an_error(tmp_path, capsys):
    # the last one used to win silently
    assert main(["simulate", "single_step", "--param", "duration_s=0.5",
                 "--param", "duration_s=0.6", "--out", str(tmp_path / "x.csv")]) == 2
    assert "--param duration_s given twice" in capsys.readouterr().err


def test_simulate_string_and_numeric_params_parse(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert main(["simulate", "step_response", "--param", "controller=pd",
                 "--param", "kd=1", "--param", "kp=2.5e0", "--param", "duration_s=.1",
                 "--param", "daq_rate_hz=500", "--out", str(out)]) == 0
    props = vio.read(out).meta["file_properties"]
    assert props["controller"] == "pd" and props["kp"] == 2.5 and props["kd"] == 1.0
    assert props["duration_s"] == 0.1 and props["daq_rate_hz"] == 500.0


# progress bars: tests/test_cli_hardening.py (terminal, and a log that gets none)


@pytest.mark.parametrize(
    "argv, match",
    [
        # options that do not apply were silently dropped ("never silently change what
        # was asked"): a campaign runs both systems, with noise, and writes no truth
        (["simulate", "campaign", "--system", "drive", "--out", "c"], "--system"),
        (["simulate", "campaign", "--truth", "--out", "c"], "--truth"),
        (["simulate", "campaign", "--no-noise", "--out", "c"], "--no-noise"),
        # a single run's format is its suffix; a contradicting --format was ignored
        (["simulate", "single_step", "--format", "csv", "--out", "x.tdms"],
         "--format csv contradicts the suffix of --out"),
    ],
)
def test_simulate_refuses_options_that_do_not_apply(argv, match, tmp_path, monkeypatch,
                                                    capsys):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and match in err
    assert not any(tmp_path.iterdir())


def test_simulate_campaign_will_not_overwrite_a_recorded_campaign(tmp_path, monkeypatch,
                                                                   capsys):
    # --out pointing at the bench's own data folder replaced its runs.toml and rig.toml
    # (the inputs of every later `vibelab identify`) with the simulated ones
    from vibelab.drive import programme

    monkeypatch.setattr(programme, "campaign", lambda *a, **k: pytest.fail("ran"))
    bench = tmp_path / "bench"
    bench.mkdir()
    manifest = '[[runs]]\nfile = "maxvel_motor_01.tdms"\nexperiment = "max_velocity"\n'
    (bench / "runs.toml").write_text(manifest)
    (bench / "rig.toml").write_text(THESIS_RIG_TOML)
    assert main(["simulate", "campaign", "--out", str(bench)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "holds 2 file(s) that are not part of a simulated campaign (rig.toml, runs.toml)" in err
    assert (bench / "runs.toml").read_text() == manifest
    # a rig.toml alone (a bench folder before its manifest) is protected too
    (bench / "runs.toml").unlink()
    assert main(["simulate", "campaign", "--out", str(bench)]) == 2
    assert "holds 1 file(s) that are not part of a simulated campaign (rig.toml)" in (
        capsys.readouterr().err)
    # ...unless that rig.toml is the --rig itself (copied onto itself unchanged)
    from vibelab.errors import ParameterError

    def ran(*a, **k):
        raise ParameterError("the campaign ran")

    monkeypatch.setattr(programme, "campaign", ran)
    assert main(["simulate", "campaign", "--rig", str(bench / "rig.toml"),
                 "--out", str(bench)]) == 2
    assert "the campaign ran" in capsys.readouterr().err


def test_simulate_campaign_may_rewrite_a_simulated_campaign(tmp_path, monkeypatch):
    from vibelab.drive import programme

    real = programme.campaign
    monkeypatch.setattr(programme, "campaign",
                        lambda *a, **k: real(*a, **{**k, "reduced": True,
                                                    "systems": ("motor",)}))
    out = tmp_path / "sim"
    assert main(["simulate", "campaign", "--out", str(out)]) == 0
    first = (out / "runs.toml").read_bytes()
    assert main(["simulate", "campaign", "--out", str(out)]) == 0  # its own output: fine
    assert (out / "runs.toml").read_bytes() == first  # same seed, same manifest


@pytest.mark.parametrize("cached", [False, True])
def test_simulate_says_once_on_stderr_when_it_compiles_the_kernel(tmp_path, monkeypatch,
                                                                 capsys, cached):
    import vibelab.drive as drive

    monkeypatch.setattr(drive, "kernel_cached", lambda: cached)
    rc = main(["simulate", "single_step", "--param", "duration_s=0.5", "--out",
               str(tmp_path / "s.tdms")])
    assert rc == 0
    captured = capsys.readouterr()
    lines = [ln for ln in captured.err.splitlines() if "compiling" in ln]
    assert len(lines) == (0 if cached else 1)
    assert "compiling" not in captured.out  # stdout keeps only the summary


def test_kernel_cached_reads_numba_s_cache_without_compiling(tmp_path):
    import os
    import subprocess
    import sys

    from vibelab.drive import DriveParams, StepSchedule, kernel_cached, simulate
    from vibelab.io.manifests import thesis_rig

    # this process has run (so cached) the kernel: its cache index has an entry
    simulate(DriveParams.from_rig(thesis_rig(), system="motor"), StepSchedule.empty(), 0.002)
    from vibelab.drive.experiments import step_response

    step_response(duration_s=0.05)  # and the compiled closed loop
    assert kernel_cached()
    # a fresh cache folder holds nothing: the first simulation there would compile
    code = "from vibelab.drive import kernel_cached; print(kernel_cached())"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, timeout=120, check=True)
    assert res.stdout.strip() == "False"
