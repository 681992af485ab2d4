"""``vibelab critical-speed`` and ``vibelab modes`` called as ``main([...])``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from modal_scenarios import RUNUP_RESONANCES, runup_recording

from vibelab import cli
from vibelab import io as vio
from vibelab.io.manifests import THESIS_RIG_TOML, thesis_rig
from vibelab.modal.predict import drive_modes

MODE_KEYS = ["frequency_hz", "damping_ratio", "kind", "channel", "amplitude",
             "frequency_std_hz", "damping_std", "damping_ratio_logdec", "method",
             "unit", "note"]
CRITICAL_KEYS = ["lateral", "permissible_speed_rad_s", "dn_limit_speed_rad_s",
                 "buckling_load_n", "axial", "torsional", "motor_natural_frequency_hz"]
# what the text prints besides the library's result (rig, flags, dimensions)
CRITICAL_EXTRA_KEYS = ["rig", "mounting", "critical_permissible_speed_rad_s",
                       "motor_resonant_velocities_rad_s", "parameters"]


@pytest.fixture()
def rig_file(tmp_path):
    p = tmp_path / "rig.toml"
    p.write_text(THESIS_RIG_TOML, encoding="utf-8")
    return p


def test_critical_speed_json(rig_file, capsys):
    assert cli.main(["critical-speed", "--rig", str(rig_file), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert list(doc) == CRITICAL_KEYS + CRITICAL_EXTRA_KEYS
    assert list(doc["lateral"][0]) == ["mode", "frequency_hz", "critical_speed_rad_s",
                                       "critical_speed_rpm"]
    assert list(doc["axial"][0]) == list(doc["torsional"][0]) == ["nut_position_m",
                                                                  "frequency_hz"]
    # the command only formats what the library computes
    expected = drive_modes(thesis_rig()).to_dict()
    assert {k: doc[k] for k in CRITICAL_KEYS} == json.loads(json.dumps(expected))
    lat = doc["lateral"][0]
    assert lat["critical_speed_rad_s"] == pytest.approx(2 * math.pi * lat["frequency_hz"])
    assert lat["critical_speed_rpm"] == pytest.approx(lat["critical_speed_rad_s"] * 30 / math.pi)


def test_critical_speed_options_and_text(rig_file, capsys):
    assert cli.main(["critical-speed", "--rig", str(rig_file), "--modes", "2",
                     "--safety-factor", "0.5", "--dn", "10000", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["lateral"]) == 2
    # DN 10000 / 20 mm = 500 rpm = 52.4 rad/s is now the limit
    assert doc["dn_limit_speed_rad_s"] == pytest.approx(500 * math.pi / 30)
    assert doc["permissible_speed_rad_s"] == doc["dn_limit_speed_rad_s"]
    assert cli.main(["critical-speed", "--rig", str(rig_file)]) == 0
    out = capsys.readouterr().out
    assert "lateral (bending) modes" in out and "permissible speed" in out
    assert "motor natural frequency: 111.8 Hz" in out  # coupling inertia included
    # the DN limit names its value and the diameter it divides (sources differ on which)
    assert "DN limit (366.5 rad/s = 70000 mm rpm / 20 mm)" in out
    # the velocities that excite the rotor: 2 pi f_n / (k 200), k = 1, 2, 3
    v = drive_modes(thesis_rig()).motor_resonant_velocities_rad_s
    assert f"full-step rate at {v[0]:.2f} rad/s, sub-harmonics {v[1]:.2f}, {v[2]:.2f}" in out


def test_critical_speed_errors(tmp_path, capsys):
    assert cli.main(["critical-speed", "--rig", str(tmp_path / "none.toml")]) == 2
    assert "rig file not found" in capsys.readouterr().err
    p = tmp_path / "motor_only.toml"
    p.write_text(THESIS_RIG_TOML.split("[screw]")[0], encoding="utf-8")
    assert cli.main(["critical-speed", "--rig", str(p)]) == 2
    err = capsys.readouterr().err
    assert "no [screw] section" in err and err.count("\n") == 1
    assert cli.main(["critical-speed"]) == 2  # --rig is required
    assert "--rig" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text(THESIS_RIG_TOML.replace("length_m = 1.220", "length_m = -1.22"),
                   encoding="utf-8")
    assert cli.main(["critical-speed", "--rig", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "[screw] length_m must be > 0 [m], got -1.22" in err and str(bad) in err
    assert err.count("\n") == 1


@pytest.mark.parametrize("flags, match", [
    (["--modes", "0"], "--modes must be between 1 and 100, got 0"),
    # before the bound: 170 s of root finding, then a MemoryError traceback
    (["--modes", "100000000"], "--modes must be between 1 and 100, got 100000000"),
    (["--safety-factor", "1.5"], "--safety-factor must be in (0, 1]"),
    (["--safety-factor", "nan"], "--safety-factor must be in (0, 1]"),
    (["--dn", "-5"], "--dn must be positive and finite, got -5 (a DN value in mm x rpm"),
    (["--dn", "inf"], "--dn must be positive and finite"),
])
def test_critical_speed_bad_flag_values_name_the_flag(rig_file, capsys, flags, match):
    # the library's own messages name its parameters (n_modes, dn_value ...); the user
    # typed a flag, so the one-line error names the flag and its unit
    assert cli.main(["critical-speed", "--rig", str(rig_file), *flags]) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1 and err.startswith("vibelab: error:")


@pytest.fixture(scope="module")
def runup_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("runs") / "sweep.tdms"
    vio.write(runup_recording(0), path)
    return path


def test_modes_json_with_encoder(runup_file, rig_file, tmp_path, capsys):
    png = tmp_path / "modes.png"
    assert cli.main(["modes", str(runup_file), "--rig", str(rig_file), "--plot", str(png),
                     "--json"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert list(doc) == ["modes", "resonant_velocities_rad_s", "avoid_bands_rad_s", "tones",
                         "refused", "resonances", "edge_maxima", "threshold_db",
                         "runup_speed_range_rad_s", "lowest_resolved_speed_rad_s"]
    assert all(list(m) == MODE_KEYS for m in doc["modes"])
    truth = sorted(2 * math.pi * f / k for f, _, k, _ in RUNUP_RESONANCES)
    np.testing.assert_allclose(doc["resonant_velocities_rad_s"], truth, rtol=0.03)
    for (lo, hi), v in zip(doc["avoid_bands_rad_s"], truth, strict=True):
        assert lo < v < hi
    assert png.stat().st_size > 1000
    assert captured.err == ""


def test_modes_text(runup_file, capsys):
    assert cli.main(["modes", str(runup_file), "--threshold-db", "9"]) == 0
    out = capsys.readouterr().out
    assert "resonant velocities [rad/s]" in out and "baseline + 9 dB" in out


def test_modes_without_encoder_says_why(tmp_path, capsys):
    path = tmp_path / "accel.csv"
    vio.write(runup_recording(0, with_encoder=False, duration=20.0), path)
    assert cli.main(["modes", str(path), "--json"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert doc["resonant_velocities_rad_s"] == [] and doc["avoid_bands_rad_s"] == []
    assert "no encoder channel" in captured.err
    assert cli.main(["modes", str(path)]) == 0
    assert "mode(s)" in capsys.readouterr().out


@pytest.mark.parametrize("value", ["-5", "0", "nan"])
def test_modes_bad_threshold_is_an_error_not_a_note(runup_file, capsys, value):
    # the run-up analysis reports its own failures as a note (exit 0, no velocities); a
    # bad flag value must not end up there
    assert cli.main(["modes", str(runup_file), "--threshold-db", value, "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("vibelab: error: --threshold-db must be positive")
    assert captured.err.count("\n") == 1


def test_modes_errors(tmp_path, capsys):
    assert cli.main(["modes", str(tmp_path / "missing.tdms")]) == 2
    assert capsys.readouterr().err.startswith("vibelab: error:")
    path = tmp_path / "enc.csv"
    rec = runup_recording(0, duration=5.0).select("screw_angle")
    vio.write(rec, path)
    assert cli.main(["modes", str(path)]) == 2
    assert "no accelerometer channel" in capsys.readouterr().err
