"""Every flag a command's error or warning names is one that command takes, and no hint
names a Python keyword (``group=``, ``fs=``) on the command line.

The hints are collected by triggering the errors the readers raise (several clocks, no
time base, a time unit on a TDMS file, an unknown flag) on every command that reads a
run, and each ``--flag`` in the output is looked up in that command's parser.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from nptdms import ChannelObject, TdmsWriter

from vibelab.cli import build_parser, command_line_text, main

READING = {
    "info": [],
    "velocity": ["--channel", "accel"],
    "spectrum": ["--channel", "accel"],
    "levels": [],
    "modes": [],
    "identify-run": ["--experiment", "vibration_sweep"],
}
FLAG = re.compile(r"(?<![\w-])--[a-z][a-z-]*")
KEYWORD = re.compile(r"(?<![\w.])(group|fs|time_unit|channels)=")


def _parsers():
    parser = build_parser()
    sub = next(a for a in parser._subparsers._group_actions if hasattr(a, "choices"))
    return sub.choices


@pytest.fixture(scope="module")
def triggers(tmp_path_factory):
    d = tmp_path_factory.mktemp("hints")
    x = np.sin(2 * np.pi * 50 * np.arange(2000) / 1000.0)
    notime = d / "notime.csv"
    notime.write_text("accel,force\n" + "".join(f"{v},{v}\n" for v in x), encoding="utf-8")
    clocks = d / "clocks.tdms"
    with TdmsWriter(clocks) as w:  # the same channel on three clocks
        w.write_segment([ChannelObject(f"Task{g}", "accel", x,
                                       {"wf_increment": 1e-3, "unit_string": "g"})
                         for g in range(3)])
    return {"notime": (notime, []), "clocks": (clocks, []),
            "tdms-time-unit": (clocks, ["--time-unit", "ms", "--group", "Task0"]),
            "unknown-flag": (notime, ["--no-such-flag"])}


@pytest.mark.parametrize("command", list(READING))
@pytest.mark.parametrize("trigger", ["notime", "clocks", "tdms-time-unit", "unknown-flag"])
def test_every_flag_a_hint_names_is_the_commands(triggers, capsys, command, trigger):
    path, extra = triggers[trigger]
    if command == "info" and "--group" in extra:
        extra = ["--time-unit", "ms"]  # info describes every clock: it has no --group
    code = main([command, str(path), *READING[command], *extra])
    err = capsys.readouterr().err
    flags = set(_parsers()[command]._option_string_actions)
    named = set(FLAG.findall(err)) - set(extra)  # the flag given back is no hint
    assert named <= flags, (command, trigger, err)
    assert not KEYWORD.search(err), err
    if trigger == "unknown-flag":
        assert code == 2 and f"(see 'vibelab {command} --help')" in err
    if trigger == "notime" and command != "info":
        assert code == 2 and "--fs HZ" in err
    if trigger == "clocks" and command in ("velocity", "spectrum", "levels"):
        assert code == 2 and "pass --group" in err


def test_every_reading_command_takes_the_reading_flags():
    parsers = _parsers()
    for command in READING:
        have = set(parsers[command]._option_string_actions)
        assert {"--fs", "--time-unit"} <= have, command
        if command != "info":  # info describes every clock
            assert "--group" in have, command


def test_identify_run_reads_with_fs(triggers, capsys):
    # the hint names --fs: identify-run takes it, and it gets the file past the time base
    path, _ = triggers["notime"]
    assert main(["identify-run", str(path), "--fs", "1000"]) == 2
    err = capsys.readouterr().err
    assert "no time base" not in err and "does not say which experiment" in err


def test_keywords_become_flags_only_where_the_command_has_them():
    parsers = _parsers()
    text = "x (pass group= (or --group) to choose one, or use vibelab.io.read_all)"
    assert command_line_text(text, parsers["velocity"]) == "x (pass --group to choose one)"
    # critical-speed reads no run and has no --group: the text is left as it was
    assert command_line_text(text, parsers["critical-speed"]) == \
        "x (pass group= (or --group) to choose one)"
    assert command_line_text("pass the sample rate with fs= (or --fs HZ on the command "
                             "line)") == "pass the sample rate with --fs HZ"
