"""``vibelab info``: text and JSON output, exit codes, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import tdms_scenarios as S

from vibelab.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = str(ROOT / "data" / "example" / "run.tdms")
RIG = str(ROOT / "data" / "rig.toml")


def test_info_main_job(capsys):
    assert main(["info", EXAMPLE, "--rig", RIG]) == 0
    out = capsys.readouterr().out
    assert "[Encoders]  1000 Hz, 6000 samples, duration 6 s" in out
    assert "motor_angle" in out and "Encoders/Motor Encoder" in out
    assert "accel_bearing_y" in out and "[Dev1/ai0]" in out and "m/s^2  (file: Volts)" in out
    assert "2014-03-12T14:05:00.25Z" in out
    assert "setpoint_velocity_rad_s" in out  # file properties


def test_info_json_keys_exactly(capsys):
    assert main(["info", EXAMPLE, "--rig", RIG, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # what the text shows is in the JSON under the same names: file properties, skipped
    # channels, file units, NI channel names, flags, notes, the rig's missing channels
    assert set(doc) == {"path", "format", "recordings", "file_properties", "notes",
                        "rig_missing"}
    assert doc["path"] == EXAMPLE and doc["format"] == "tdms"
    first = doc["recordings"][0]
    assert set(first) == {"group", "fs_hz", "t0_s", "samples", "duration_s", "start_time",
                          "channels", "timing", "skipped", "frequency_axis"}
    assert first["group"] == "Encoders" and first["fs_hz"] == 1000.0
    assert first["samples"] == 6000 and first["duration_s"] == 6.0 and first["t0_s"] == 0.0
    assert first["channels"][0] == {"name": "motor_angle", "source": "Encoders/Motor Encoder",
                                    "unit": "rad", "file_unit": "counts", "ni_channel": "Dev1/ctr0",
                                    "flag": None, "skew_s": None}
    assert doc["recordings"][1]["channels"] == [
        {"name": "accel_bearing_y", "source": "Analog/Accel Bearing Y", "unit": "m/s^2",
         "file_unit": "Volts", "ni_channel": "Dev1/ai0", "flag": None, "skew_s": None}]
    assert "setpoint_velocity_rad_s" in doc["file_properties"]
    assert doc["rig_missing"] == {}  # the example's rig maps every channel it names


def test_info_group_without_time_base(tmp_path, capsys):
    path, _ = S.no_time_base(tmp_path)
    assert main(["info", str(path), "--json"]) == 0
    recs = {r["group"]: r for r in json.loads(capsys.readouterr().out)["recordings"]}
    assert recs["Untimed"]["fs_hz"] is None and recs["Untimed"]["duration_s"] is None
    assert recs["Timed"]["fs_hz"] == 10.0
    assert main(["info", str(path), "--fs", "4", "--json"]) == 0
    recs = {r["group"]: r for r in json.loads(capsys.readouterr().out)["recordings"]}
    assert recs["Untimed"]["fs_hz"] == 4.0 and recs["Untimed"]["duration_s"] == 5.0
    assert main(["info", str(path)]) == 0
    assert "no time base (pass --fs HZ)" in capsys.readouterr().out


def test_info_timing_of_a_time_column(tmp_path, capsys):
    p = tmp_path / "t.csv"
    t = np.arange(20) / 100.0
    p.write_text("time_s,v\n" + "\n".join(f"{float(x)!r},{k}" for k, x in enumerate(t)))
    assert main(["info", str(p), "--json"]) == 0
    timing = json.loads(capsys.readouterr().out)["recordings"][0]["timing"]
    assert timing["uniform"] is True and timing["samples"] == 20
    assert timing["source"] == "time column 'time_s'"
    assert main(["info", str(p)]) == 0
    assert "time column 'time_s': uniform, fs 100 Hz" in capsys.readouterr().out


def test_info_truncated_file_notes_it(tmp_path, capsys):
    path, _ = S.truncated(tmp_path)
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "note: " in out and "read the first 2 complete segment(s)" in out
    assert "[G]  1 Hz, 16 samples" in out  # the two complete segments


def test_info_errors_are_one_line_exit_2(tmp_path, capsys):
    assert main(["info", str(tmp_path / "missing.tdms")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("vibelab: error: ") and "missing.tdms: file not found" in err
    bad = tmp_path / "bad.tdms"
    bad.write_bytes(b"x" * 40)
    assert main(["info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a TDMS file" in err
    assert main(["info", EXAMPLE, "--rig", str(tmp_path / "none.toml")]) == 2
    assert "rig file not found" in capsys.readouterr().err


def test_info_fs_zero_is_a_one_line_error(tmp_path, capsys):
    path, _ = S.no_time_base(tmp_path)
    assert main(["info", str(path), "--fs", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "fs=0.0 is not a sample rate" in err


def test_info_names_the_header_that_gave_the_rate(tmp_path, capsys):
    p = tmp_path / "h.csv"
    p.write_text("# fs_hz: 100\na\n1\n2\n3\n")
    assert main(["info", str(p), "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)["recordings"][0]
    # exact: fs as written; 3 / 100 is one IEEE division on both sides
    assert rec["fs_hz"] == 100.0 and rec["duration_s"] == 0.03
    assert rec["timing"]["source"] == "fs_hz header"


# ----------------------------------------------------------------------------- --fs, --time-unit
def _ms_log(tmp_path):
    """A 200 Hz microcontroller log with a millisecond time column called just 'time'."""
    p = tmp_path / "mcu.csv"
    t_ms = np.arange(400) * 5
    angle = np.cumsum(np.full(400, 0.01))  # 0.01 rad per 5 ms sample: 2 rad/s
    p.write_text("time,angle [rad]\n" + "".join(f"{a},{float(b)!r}\n"
                                                for a, b in zip(t_ms, angle, strict=True)))
    return p


def test_info_fs_overrides_a_clock_read_in_the_wrong_unit(tmp_path, capsys):
    """`info --fs 200` was silently ignored (0.2 Hz shown)."""
    p = _ms_log(tmp_path)
    assert main(["info", str(p), "--fs", "200", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["recordings"][0]["fs_hz"] == 200.0
    assert any("using fs=200 Hz as given; the file's time base says 0.2 Hz" in n
               for n in doc["notes"])
    assert main(["info", str(p), "--time-unit", "ms", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["recordings"][0]["fs_hz"] == 200.0


def test_velocity_spectrum_and_modes_take_fs_and_time_unit(tmp_path, capsys):
    """`velocity --fs 200` was refused on a ms log read as seconds."""
    import warnings

    p = _ms_log(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for flags in (["--fs", "200"], ["--time-unit", "ms"]):
            assert main(["velocity", str(p), "--channel", "angle", "--cutoff", "none",
                         "--json", *flags]) == 0
            doc = json.loads(capsys.readouterr().out)
            assert doc["fs_hz"] == 200.0
            assert main(["spectrum", str(p), "--channel", "angle", "--json", *flags]) == 0
            assert json.loads(capsys.readouterr().out)["fs_hz"] == 200.0
    ns = [a.dest for a in _parser_of("modes")._actions]
    assert "fs" in ns and "time_unit" in ns


def _parser_of(command):
    import argparse

    from vibelab.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[command]


def test_info_lists_rig_channels_missing_from_the_file(tmp_path, capsys):
    path, _ = S.two_groups_rates_units(tmp_path)
    rig = tmp_path / "rig.toml"
    rig.write_text('[rig]\nname = "r"\n[channels.motor_angle]\nsource = "Fast/counts"\n'
                   'kind = "encoder"\ncounts_per_rev = 2400\n[channels.screw_angle]\n'
                   'source = "Fast/screw "\nkind = "encoder"\ncounts_per_rev = 2400\n')
    assert main(["info", str(path), "--rig", str(rig)]) == 0
    out = capsys.readouterr().out
    assert "rig channels not in this file\n  screw_angle  source 'Fast/screw '" in out
    assert main(["info", str(path), "--rig", str(rig), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["rig_missing"] == {"screw_angle": "Fast/screw "}


def test_an_empty_group_is_not_told_to_pass_fs(tmp_path, capsys):
    from nptdms import ChannelObject, TdmsWriter

    empty = tmp_path / "empty_group.tdms"
    with TdmsWriter(empty) as w:
        w.write_segment([ChannelObject("Words", "label", np.array(["a", "b"]), {}),
                         ChannelObject("Data", "x", np.arange(3.0), {"wf_increment": 1.0})])
    assert main(["info", str(empty)]) == 0
    out = capsys.readouterr().out
    words = out[out.index("[Words]"):]
    assert "timing      none: the group is empty" in words and "--fs" not in words


def test_info_says_why_a_time_column_cannot_be_a_clock(tmp_path, capsys):
    p = tmp_path / "flat.csv"
    p.write_text("time_s,v\n5,1\n5,2\n5,3\n")
    assert main(["info", str(p)]) == 0
    out = capsys.readouterr().out
    assert ("timing      time column 'time_s' cannot be a clock: the time column never "
            "increases (pass --fs HZ)") in out
    assert "t0 0 s" in out


def test_info_names_repeated_timestamps_and_drift_for_what_they_are(tmp_path, capsys):
    # 25.6 kHz printed to 1 us, one row stamped twice: a repeated timestamp (not a
    # backward step), and no drift (the median step 39 us is the printed rounding)
    t = [f"{round(k / 25_600, 6):.6f}" for k in range(2000)]
    t[1000] = t[999]
    path = tmp_path / "log.csv"
    path.write_text("time_s,a\n" + "".join(f"{x},{k % 5}\n" for k, x in enumerate(t)))
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "1 repeated timestamp(s), 0 backward step(s)" in out
    assert "drift below" in out and "ppm (the timestamps' resolution)" in out
    assert main(["info", str(path), "--json"]) == 0
    timing = json.loads(capsys.readouterr().out)["recordings"][0]["timing"]
    assert timing["repeated_timestamps"] == 1 and timing["backward_steps"] == 0
    assert timing["non_monotonic_steps"] == 1 and timing["drift_ppm"] == 0.0
