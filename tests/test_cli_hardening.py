"""Bad input is one line and exit 2; warnings are lines too; small things a user trips on.

Each case failed before its fix: a traceback (exit 1), a silently accepted value, a
Python warning printout with its source line, argparse's multi-line usage, no
``python -m vibelab``, a progress bar's carriage returns in a log.
"""

from __future__ import annotations

import io
import logging
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from test_cli_outputs import RIG, write_run

from vibelab.cli import main

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture()
def bench(tmp_path):
    write_run(tmp_path / "run.tdms")  # 4 s at 2 kHz
    (tmp_path / "rig.toml").write_text(RIG, encoding="utf-8")
    return tmp_path


def one_error_line(capsys, match):
    captured = capsys.readouterr()
    err = captured.err
    assert err.startswith("vibelab: error:") and err.count("\n") == 1, err
    assert re.search(match, err), err
    assert "Traceback" not in err
    return captured


# ----------------------------------------------------------------- flag values
@pytest.mark.parametrize("cutoff, match", [
    ("0", r"--cutoff must be a positive, finite frequency in Hz, got '0'"),  # ZeroDivision
    ("nan", r"--cutoff must be a positive, finite frequency in Hz, got 'nan'"),  # ValueError
    ("-3", r"--cutoff must be a positive, finite frequency"),
    ("inf", r"--cutoff must be a positive, finite frequency"),
    # LinAlgError (singular matrix) before; 3e-6 Hz computed a velocity 27 % off
    ("1e-300", r"--cutoff 1e-300 Hz is below 1 / duration = 0.25 Hz"),
    ("0.1", r"--cutoff 0.1 Hz is below 1 / duration = 0.25 Hz"),
])
def test_velocity_cutoff_out_of_range(bench, cutoff, match, capsys):
    assert main(["velocity", str(bench / "run.tdms"), "--channel", "motor_angle", "--rig",
                 str(bench / "rig.toml"), "--cutoff", cutoff]) == 2
    one_error_line(capsys, match)


def test_velocity_cutoff_of_one_period_is_accepted(bench, capsys):
    # the bound is inclusive: 0.25 Hz x 4 s = one period
    assert main(["velocity", str(bench / "run.tdms"), "--channel", "motor_angle", "--rig",
                 str(bench / "rig.toml"), "--cutoff", "0.25", "--json"]) == 0


@pytest.mark.parametrize("flags, match", [
    (["--fmax", "nan"], r"--fmax must be finite and > 0, got nan"),
    (["--fmax", "0"], r"--fmax must be finite and > 0, got 0"),
    (["--fmin", "nan"], r"--fmin must be finite and >= 0, got nan"),
    (["--fmin", "-5"], r"--fmin must be finite and >= 0, got -5"),
    (["--min-separation", "nan"], r"--min-separation must be finite and >= 0, got nan"),
    (["--min-separation", "-1"], r"--min-separation must be finite and >= 0, got -1"),
    (["--peaks", "0"], r"--peaks must be >= 1, got 0"),  # printed no peaks, exit 0
    (["--kind", "psd", "--resolution", "nan"], r"--resolution must be finite and > 0"),
])
def test_spectrum_flag_values_are_refused(bench, flags, match, capsys):
    assert main(["spectrum", str(bench / "run.tdms"), "--channel", "accel_bearing_y", "--rig",
                 str(bench / "rig.toml"), *flags]) == 2
    one_error_line(capsys, match)


def test_spectrum_edge_values_still_work(bench, capsys):
    import json

    assert main(["spectrum", str(bench / "run.tdms"), "--channel", "accel_bearing_y", "--rig",
                 str(bench / "rig.toml"), "--peaks", "1", "--fmin", "0",
                 "--min-separation", "0", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # the 60 Hz tone at a 0.25 Hz resolution: Hann + parabolic, well within a tenth of a bin
    assert len(doc["peaks"]) == 1 and abs(doc["peaks"][0]["frequency_hz"] - 60.0) < 0.025


@pytest.mark.parametrize("experiment, param, match", [
    # OverflowError traceback from the firmware's pulse count before
    ("velocity_validation", "velocity_rad_s=1e308", r"numbers too large to simulate"),
    # 1e400 reads as inf
    ("single_step", "duration_s=1e400", r"parameter duration_s must be a finite number"),
])
def test_simulate_huge_parameters_are_one_line(tmp_path, experiment, param, match, capsys):
    out = tmp_path / "x.tdms"
    assert main(["simulate", experiment, "--param", param, "--out", str(out)]) == 2
    one_error_line(capsys, match)
    assert not any(tmp_path.iterdir())


# ----------------------------------------------------------------- argparse
@pytest.mark.parametrize("argv, match", [
    (["velocity", "run.tdms"], r"the following arguments are required: --channel "
                               r"\(see 'vibelab velocity --help'\)"),
    (["spectrum", "x", "--channel", "a", "--peaks", "q"],
     r"argument --peaks: invalid int value: 'q' \(see 'vibelab spectrum --help'\)"),
    (["simulate", "warp_drive", "--out", "x.tdms"], r"invalid choice.*\(see 'vibelab simulate"),
    (["modes", "x", "--no-such-flag"], r"unrecognized arguments: --no-such-flag"),
    (["no-such-command"], r"invalid choice: 'no-such-command'.*\(see 'vibelab --help'\)"),
])
def test_usage_errors_are_one_line_with_the_usage_hint(argv, match, capsys):
    # argparse printed its usage block and then the error (several lines)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("vibelab: error:")
    assert re.search(match, err) and "usage:" not in err


# ----------------------------------------------------------------- warnings
def _warning_lines(err):
    return [line for line in err.splitlines() if line.startswith("vibelab: warning:")]


def test_library_warnings_are_lines_one_per_distinct_warning(bench, monkeypatch, capsys):
    from nptdms.log import log_manager

    import vibelab.io as vio

    # npTDMS's own handler holds the stderr of its import time; catch what it prints
    console = io.StringIO()
    monkeypatch.setattr(log_manager.console_handler, "stream", console)

    real = vio.read

    def noisy(path, *a, **k):
        for _ in range(3):  # a reader warning per segment, say
            warnings.warn("segment 4 holds a string the file cannot decode", UserWarning,
                          stacklevel=2)
        warnings.warn(f"{path}: the header says a step of 0.5 ms", UserWarning, stacklevel=2)
        warnings.warn("a deprecated option", DeprecationWarning, stacklevel=2)
        logging.getLogger("nptdms.types").warning("Error decoding string from bytes")
        return real(path, *a, **k)

    monkeypatch.setattr(vio, "read", noisy)
    run = str(bench / "run.tdms")
    assert main(["spectrum", run, "--channel", "accel_bearing_y", "--rig",
                 str(bench / "rig.toml"), "--peaks", "1"]) == 0
    err = capsys.readouterr().err
    # one line each, with the file once (a message that names it keeps its own)
    assert _warning_lines(err) == [
        f"vibelab: warning: {run}: segment 4 holds a string the file cannot decode",
        f"vibelab: warning: {run}: the header says a step of 0.5 ms",
    ]
    assert err.count("\n") == 2  # no source line, no "UserWarning:", no nptdms log line
    assert "Error decoding" not in err and "warnings.warn" not in err
    assert console.getvalue() == ""
    # ...and npTDMS's handler works again after the command
    logging.getLogger("nptdms.types").warning("after the command")
    assert console.getvalue() == "[nptdms.types WARNING] after the command\n"


def test_a_real_reader_warning_goes_through_the_cli(tmp_path, capsys):
    # an LVM whose header step disagrees with its X column: the reader's TimingWarning
    from test_cli_signal import write_lvm

    n = 2000
    path = write_lvm(tmp_path / "a.lvm", [np.sin(np.arange(n) * 0.3)], ["accel"], ["V"], 1e-3)
    text = path.read_text(encoding="utf-8")
    assert "Delta_X\t1.000000E-03" in text
    text = text.replace("Delta_X\t1.000000E-03", "Delta_X\t1.100000E-03")
    path.write_text(text, encoding="utf-8")
    assert main(["spectrum", str(path), "--channel", "accel", "--peaks", "1"]) == 0
    err = capsys.readouterr().err
    lines = _warning_lines(err)
    assert len(lines) == 1 and err.count("\n") == 1
    assert lines[0].startswith(f"vibelab: warning: {path}: the header says a step of")


def test_warnings_come_before_the_error_line(bench, monkeypatch, capsys):
    import vibelab.io as vio

    def bad(path, *a, **k):
        warnings.warn("the file's tail is damaged", UserWarning, stacklevel=2)
        from vibelab.errors import FileFormatError

        raise FileFormatError("no complete segment", path=path, hint="re-export it")

    monkeypatch.setattr(vio, "read", bad)
    run = str(bench / "run.tdms")
    assert main(["spectrum", run, "--channel", "accel_bearing_y"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"vibelab: warning: {run}: the file's tail is damaged",
        f"vibelab: error: {run}: no complete segment (re-export it)",
    ]


def test_the_nptdms_logger_is_restored_after_the_command(bench):
    from nptdms.log import log_manager

    log = logging.getLogger("nptdms")
    state = (list(log.handlers), log.propagate, log_manager.console_handler.level)
    assert main(["critical-speed", "--rig", str(REPO / "data" / "rig.toml"), "--json"]) == 0
    assert (list(log.handlers), log.propagate, log_manager.console_handler.level) == state


# ----------------------------------------------------------------- small things
def test_python_dash_m_vibelab(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run([sys.executable, "-m", "vibelab", "--version"], env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.startswith("vibelab ")
    proc = subprocess.run([sys.executable, "-m", "vibelab", "velocity"], env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1


class _Tty(io.StringIO):
    def isatty(self):
        return True


def _slow_single_step(monkeypatch, seconds=0.7):
    import time

    from vibelab.drive import experiments

    real = experiments.run_experiment

    def slow(*a, **k):
        for f in (0.25, 0.5, 0.75, 1.0):
            time.sleep(seconds / 4)
            a[4].progress(f)  # run_experiment(experiment, rig, system, params, options)
        return real(*a, **k)

    monkeypatch.setattr(experiments, "run_experiment", slow)


def test_progress_bar_on_a_terminal_is_erased_before_the_summary(tmp_path, monkeypatch, capsys):
    # tqdm's delay of 0.5 s: a run of 0.7 s shows the bar; it is erased on close and
    # the cursor left at column 0, so the summary (stdout) gets a line of its own
    _slow_single_step(monkeypatch)
    tty = _Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    assert main(["simulate", "single_step", "--param", "duration_s=0.5",
                 "--out", str(tmp_path / "x.csv")]) == 0
    err = tty.getvalue()
    assert "single_step:" in err and "%|" in err
    assert err.endswith("\r") and err.rsplit("\r", 2)[-2].strip() == ""  # erased
    out = capsys.readouterr().out
    assert out.startswith("wrote ") and len(out.splitlines()) == 1


@pytest.mark.parametrize("argv", [
    ["simulate", "single_step", "--param", "duration_s=0.5"],
    ["simulate", "campaign"],
])
def test_progress_bar_writes_nothing_into_a_log(argv, tmp_path, monkeypatch, capsys):
    # stderr not a terminal (a log file, a pipe): before the fix the bar's carriage
    # returns and redraws ended up in the log, on the summary's line
    from vibelab.drive import programme

    if argv[1] != "campaign":
        _slow_single_step(monkeypatch)
    real = programme.campaign

    def slow_campaign(*a, progress=None, **k):
        import time

        for f in (0.3, 0.6, 1.0):
            time.sleep(0.25)
            progress(f, "run")
        return real(*a, **{**k, "reduced": True, "systems": ("motor",), "progress": progress})

    monkeypatch.setattr(programme, "campaign", slow_campaign)
    # the one line a first run prints while it compiles the kernel is not at issue here
    monkeypatch.setattr("vibelab.drive.kernel_cached", lambda: True)
    out = tmp_path / ("x.csv" if argv[1] != "campaign" else "c")
    assert main([*argv, "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    assert not re.search(r"[\r\x1b\x08]", captured.out)
    assert captured.out.startswith("wrote ") and captured.out.count("\n") == 1


def test_readme_and_help_agree_that_simulate_has_a_default_rig(capsys):
    readme = (REPO / "docs" / "cli.md").read_text(encoding="utf-8")  # the command reference
    # the synopsis rows (`vibelab simulate ...`), not the generated one-line table's
    rows = [line for line in readme.splitlines() if line.startswith("| `vibelab simulate ")]
    assert len(rows) == 2 and all("[--rig R]" in r for r in rows)
    assert main(["simulate", "--help"]) == 0
    assert "default: the thesis rig" in " ".join(capsys.readouterr().out.split())


def test_info_says_an_empty_group_is_empty(tmp_path, capsys):
    from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

    path = tmp_path / "e.tdms"
    with TdmsWriter(str(path)) as w:
        w.write_segment([RootObject({}), GroupObject("Empty"),
                         ChannelObject("Empty", "b", np.array([], dtype=float)),
                         GroupObject("Data"),
                         ChannelObject("Data", "a", np.arange(10.0), {"wf_increment": 1e-3})])
    assert main(["info", str(path)]) == 0
    text = capsys.readouterr().out
    block = text.split("[Empty]")[1].split("[Data]")[0]
    assert "the group is empty" in block and "--fs" not in block
