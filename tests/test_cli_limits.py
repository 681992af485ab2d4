"""Bounded simulations and the minor CLI refusals: each before any work, one line, exit 2.

Before the fix ``simulate daq_validation --param duration_s=1e9`` (or
``step_interval_s=1e-12``) ran on for minutes; ``velocity --out x.txt`` and
``--counts-per-rev 1.5`` were accepted; ``simulate ppf_tuning --ppf SOMEDIR`` ended in
an IsADirectoryError traceback.
"""

from __future__ import annotations

import math
import os
import re
import time

import pytest

from vibelab.cli import main
from vibelab.drive import experiments as E
from vibelab.errors import ConfigError, ParameterError

FULL_STEP = 2 * math.pi / 200  # the thesis rig's full step [rad]


def one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("vibelab: error: ")
    return err


@pytest.mark.parametrize("experiment, param, value, what", [
    ("daq_validation", "duration_s", "1e9", "a record of 1e+12 samples"),
    ("daq_validation", "step_interval_s", "1e-12", "2.5e+12 step pulses"),
    ("max_velocity", "ramp_rate_rad_s2", "1e-9", "samples"),
    ("step_response", "feedback_rate_hz", "1e9", "2e+09 feedback updates"),
    ("displacement_validation", "steps", "100000000000", "a record of 3.14e+12 samples"),
    ("vibration_sweep", "velocity_step_rad_s", "1e-9", "a record of 2.4e+13 samples"),
])
def test_an_oversized_run_is_refused_before_any_work(experiment, param, value, what, tmp_path,
                                                     capsys, monkeypatch):
    monkeypatch.setattr("vibelab.drive.experiments.simulate",
                        lambda *a, **k: pytest.fail("simulated"))
    system = "drive" if experiment == "vibration_sweep" else "motor"
    out = tmp_path / "r.tdms"
    t0 = time.perf_counter()
    code = main(["simulate", experiment, "--system", system, "--param", f"{param}={value}",
                 "--out", str(out)])
    # refused from the parameters alone: no pulse train is built (a 2.5e12-pulse one
    # would take hours); 5 s is a bound for a loaded 2-core machine, not a timing test
    assert code == 2 and time.perf_counter() - t0 < 5.0
    err = one_line(capsys)
    assert f"parameter {param}={float(value):g} asks for" in err and what in err
    assert not out.exists()


def test_the_sample_count_is_duration_times_rate_and_the_limit_is_stated():
    # closed form: 60 s at 1 kHz is 6e4 samples; a limit of 5.9e4 refuses it, 6.1e4 not
    opts = E.SimOptions(max_samples=5.9e4)
    with pytest.raises(ParameterError, match=r"duration_s=60 asks for a record of 6e\+04 "
                                             r"samples \(60 s at daq_rate_hz=1000\), more "
                                             r"than the limit of 5\.9e\+04"):
        E.daq_validation(None, "motor", opts, duration_s=60.0, step_interval_s=10.0)
    # the step count: 200 full steps of displacement validation, a limit of 199 refuses
    with pytest.raises(ParameterError, match=r"steps=200 asks for 200 step pulses"):
        E.displacement_validation(None, "motor", E.SimOptions(max_steps=199), steps=200,
                                  velocity_rad_s=10.0)
    # a ramp 0 -> 60 rad/s at 20 rad/s^2 turns 60^2 / 40 = 90 rad = 90 / step pulses
    with pytest.raises(ParameterError, match=re.escape(f"asks for {90 / FULL_STEP:.3g} step "
                                                           "pulses")):
        E.max_velocity(None, "motor", E.SimOptions(max_steps=2000),
                       start_velocity_rad_s=0.0, end_velocity_rad_s=60.0,
                       ramp_rate_rad_s2=20.0)
    # a sweep of 4.8e10 plateaus of 1e-12 s is short but would loop over every plateau
    with pytest.raises(ParameterError, match=r"velocity_step_rad_s=1e-09 asks for .* "
                                             r"plateaus, more than the limit"):
        E.vibration_sweep(None, "drive", None, velocity_step_rad_s=1e-9, dwell_s=1e-12)
    assert E.SimOptions().max_samples == E.MAX_SAMPLES == 5e7
    assert E.SimOptions().max_steps == E.MAX_STEPS == 1e7


def test_every_default_run_and_the_campaign_programme_fit_the_default_limits():
    # the limits must not refuse what the thesis programme runs (the longest: the
    # max_velocity ramp, 30 -> 100 rad/s at 2.5 rad/s^2, 28 s)
    from vibelab.drive.programme import _programme

    for system in ("motor", "drive"):
        for experiment, params in _programme(system, reduced=False):
            p = E._check_params(experiment, params)
            E._check_size(experiment, p, 1000.0, FULL_STEP, 1, E.SimOptions())


def test_max_samples_flag(tmp_path, capsys):
    out = tmp_path / "r.tdms"
    assert main(["simulate", "single_step", "--max-samples", "100", "--out", str(out)]) == 2
    err = one_line(capsys)
    assert "limit of 100" in err and "--max-samples" in err and not out.exists()
    for bad in ("0", "-5", "nan", "inf"):
        assert main(["simulate", "single_step", "--max-samples", bad, "--out", str(out)]) == 2
        assert "max_samples must be a positive number" in one_line(capsys)
    assert main(["simulate", "campaign", "--max-steps", "10", "--out", str(tmp_path / "c")]) == 2
    assert "simulate campaign takes no --max-steps" in one_line(capsys)
    # a limit above the run lets it run
    assert main(["simulate", "single_step", "--max-samples", "1e6", "--no-noise",
                 "--out", str(out)]) == 0
    assert out.is_file()


def test_velocity_out_must_be_tdms_or_csv_and_counts_per_rev_whole(tmp_path, capsys):
    run = tmp_path / "run.tdms"
    assert main(["simulate", "velocity_validation", "--param", "hold_s=0.2", "--no-noise",
                 "--out", str(run)]) == 0
    capsys.readouterr()
    rig = str(__import__("pathlib").Path(__file__).resolve().parents[1] / "data" / "rig.toml")
    base = ["velocity", str(run), "--channel", "motor_angle", "--rig", rig]
    assert main([*base, "--out", str(tmp_path / "x.txt")]) == 2  # before: written as CSV
    assert "must end in .tdms or .csv" in one_line(capsys)
    assert not (tmp_path / "x.txt").exists()
    for bad in ("1.5", "0", "-2400", "nan", "inf"):
        assert main([*base, "--counts-per-rev", bad]) == 2
        assert "--counts-per-rev must be a whole number >= 1" in one_line(capsys)
    assert main([*base, "--counts-per-rev", "2400", "--json"]) == 0


def test_ppf_that_is_a_folder_or_a_fifo_is_a_one_line_error(tmp_path, capsys):
    from vibelab.identify.ppf import load_ppf

    folder = tmp_path / "ppfdir"
    folder.mkdir()
    out = str(tmp_path / "c.tdms")
    assert main(["simulate", "ppf_tuning", "--ppf", str(folder), "--out", out]) == 2
    assert "ppfdir: is a folder, not a PPF configuration" in one_line(capsys)
    fifo = tmp_path / "ppf.fifo"
    os.mkfifo(fifo)  # opening it would block for ever
    with pytest.raises(ConfigError, match="is not a regular file"):
        load_ppf(fifo)
    big = tmp_path / "big.toml"
    big.write_text("#" * (1 << 20) + "\n[ppf]\n")
    with pytest.raises(ConfigError, match="larger than 1 MB"):
        load_ppf(big)
