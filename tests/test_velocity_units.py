"""``vibelab velocity`` on counts, metres and files of several clocks (one rule with and
without a rig)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from nptdms import ChannelObject, TdmsWriter

from vibelab import io as vio
from vibelab.cli import main
from vibelab.io.manifests import THESIS_RIG_TOML
from vibelab.recording import Recording

FS = 1000.0
CPR = 2400


def profile(n=4000):
    """A smooth angle 0.5 (1 - cos(2 pi 0.5 t)) x 20 rad and its velocity [rad/s]."""
    t = np.arange(n) / FS
    w = 2 * math.pi * 0.5
    return 10.0 * (1 - np.cos(w * t)), 10.0 * w * np.sin(w * t)


def test_counts_become_an_angle_with_counts_per_rev(tmp_path, capsys):
    theta, v = profile()
    counts = np.floor(theta * CPR / (2 * math.pi))
    path = tmp_path / "enc.tdms"
    vio.write(Recording(counts[:, None], FS, ["Motor Encoder"], ["count"]), path)
    out = tmp_path / "v.csv"
    assert main(["velocity", str(path), "--channel", "Motor Encoder", "--counts-per-rev",
                 str(CPR), "--cutoff", "20", "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["unit"] == "rad/s" and doc["velocity_error_bound_rad_s"] > 0
    rec = vio.read(out)
    assert rec.units == ("rad", "rad/s")
    # quantised 2400-count encoder, 20 Hz low-pass: within 0.05 rad/s of the closed
    # form away from the filter's start-up, and within the reported bound
    err = rec["Motor Encoder_velocity"][300:-300] - v[300:-300]
    assert np.max(np.abs(err)) < min(0.05, doc["velocity_error_bound_rad_s"])
    # without the resolution the counts cannot be an angle: refused naming the flag
    assert main(["velocity", str(path), "--channel", "Motor Encoder"]) == 2
    err = capsys.readouterr().err
    assert "is in counts" in err and "--counts-per-rev N" in err
    assert main(["velocity", str(path), "--channel", "Motor Encoder",
                 "--counts-per-rev", "0"]) == 2
    assert "--counts-per-rev must be a whole number >= 1" in capsys.readouterr().err


def test_a_position_in_metres_gives_metres_per_second(tmp_path, capsys):
    theta, v = profile()
    lead = 0.02  # m per rev: the carriage position of the thesis screw
    x = theta * lead / (2 * math.pi)
    path = tmp_path / "lin.tdms"
    vio.write(Recording(x[:, None], FS, ["carriage_position"], ["m"]), path)
    assert main(["velocity", str(path), "--channel", "carriage_position", "--cutoff", "20",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["channel"] == "carriage_velocity" and doc["unit"] == "m/s"
    assert doc["velocity_error_bound_rad_s"] is None
    out = tmp_path / "v.tdms"
    assert main(["velocity", str(path), "--channel", "carriage_position", "--cutoff", "20",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "carriage_velocity [m/s]" in text and "counts_per_rev" not in text
    rec = vio.read(out)
    assert rec.units == ("m", "m/s")
    # an unquantised smooth position: the central difference of a 0.5 Hz sine errs by
    # (w dt)^2 / 6 = 1.6e-6 of it, the 20 Hz zero-phase low-pass by less: 1e-5 inside
    ref = v * lead / (2 * math.pi)
    np.testing.assert_allclose(rec["carriage_velocity"][300:-300], ref[300:-300],
                               atol=1e-5 * np.max(np.abs(ref)))
    assert main(["velocity", str(path), "--channel", "carriage_position",
                 "--counts-per-rev", "2400"]) == 2
    assert "drop --counts-per-rev" in capsys.readouterr().err


def five_tasks(path):
    """Five DAQmx-like groups, each holding the same encoder channel."""
    counts = np.floor(profile(2000)[0] * CPR / (2 * math.pi)).astype(np.int32)
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject(f"Task{g}", "Motor Encoder", counts,
                                       {"wf_increment": 1 / FS, "wf_start_offset": 0.0,
                                        "unit_string": "counts",
                                        "NI_ChannelName": "Dev1/ctr0"})
                         for g in range(5)])
    return path


@pytest.mark.parametrize("with_rig", [False, True])
def test_one_channel_on_five_clocks_asks_for_group_with_or_without_rig(tmp_path, capsys,
                                                                       with_rig):
    path = five_tasks(tmp_path / "five.tdms")
    rig = tmp_path / "rig.toml"
    rig.write_text(THESIS_RIG_TOML, encoding="utf-8")
    flags = (["--channel", "motor_angle", "--rig", str(rig)] if with_rig
             else ["--channel", "Motor Encoder", "--counts-per-rev", str(CPR)])
    assert main(["velocity", str(path), *flags]) == 2
    err = capsys.readouterr().err
    assert "['Task0', 'Task1', 'Task2', 'Task3', 'Task4']" in err
    assert "--group" in err and err.count("\n") == 1
    # with --group the same command reads that one
    assert main(["velocity", str(path), *flags, "--group", "Task3", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["unit"] == "rad/s"
