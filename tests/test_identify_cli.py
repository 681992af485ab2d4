"""``vibelab identify-run``: JSON keys, flags over file properties, one-line errors."""

import json

import numpy as np
import pytest

from vibelab import io
from vibelab.cli import main
from vibelab.drive import experiments as ex
from vibelab.recording import Recording

KEYS = {"max_velocity": ("stalled", "stall_velocity_rad_s", "stall_velocity_uncertainty_rad_s",
                         "measured_velocity_at_stall_rad_s", "stall_time_s",
                         "practical_max_velocity_rad_s"),
        "max_acceleration": ("initial_velocity_rad_s", "target_velocity_rad_s", "jump_rad_s",
                             "survived"),
        "step_response": ("peak_time_s", "rise_time_s", "settling_time_s",
                          "overshoot_percent", "overshoot_saturation_corrected_percent",
                          "steady_state_rad", "stable"),
        "velocity_validation": ("setpoint_velocity_rad_s", "measured_velocity_rad_s",
                                "shortfall_rad_s"),
        "ppf_tuning": ("measured_max_velocity_rad_s", "measured_acceleration_rad_s2",
                       "stalled", "k_ppf"),
        "vibration_sweep": ("resonant_velocities_rad_s", "avoid_bands_rad_s"),
        "single_step": ("natural_frequency_hz", "damping_ratio", "rotor_inertia_kg_m2",
                        "viscous_damping_nm_s_per_rad")}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    runs = {
        "max_velocity": ex.max_velocity(None, "motor", seed=1, start_velocity_rad_s=50.0,
                                        end_velocity_rad_s=90.0, ramp_rate_rad_s2=20.0),
        # with its command: the flags test below overrides a parameter the command of a
        # bench file (rebuilt from the parameters) would follow
        "max_acceleration": ex.max_acceleration(None, "motor",
                                                ex.SimOptions(with_command=True), seed=1,
                                                target_velocity_rad_s=20.0),
        "step_response": ex.step_response(None, "motor", seed=1, duration_s=1.0),
        "velocity_validation": ex.velocity_validation(None, "motor", seed=1, hold_s=0.4),
        "ppf_tuning": ex.ppf_tuning(None, "motor", seed=1, hold_s=0.4),
        "vibration_sweep": ex.vibration_sweep(None, "drive", seed=1, end_velocity_rad_s=8.0,
                                              dwell_s=0.2),
        "single_step": ex.single_step(None, "drive", seed=1, daq_rate_hz=20000.0),
    }
    return d, {k: r.write(d / f"{k}.tdms") for k, r in runs.items()}


@pytest.mark.parametrize("experiment", sorted(KEYS))
def test_json_has_the_issue_keys(files, experiment, capsys):
    _, paths = files
    assert main(["identify-run", str(paths[experiment]), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == {"file", "experiment", "system", "result", "evidence", "warnings"}
    assert doc["experiment"] == experiment
    for k in KEYS[experiment]:
        assert k in doc["result"], k


def test_flags_win_over_file_properties(files, capsys):
    _, paths = files
    assert main(["identify-run", str(paths["max_acceleration"]), "--json", "--param",
                 "initial_velocity_rad_s=2", "--system", "drive"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["result"]["initial_velocity_rad_s"] == 2.0 and doc["system"] == "drive"
    assert doc["result"]["jump_rad_s"] == 18.0


def test_text_output_and_plot(files, capsys):
    d, paths = files
    png = d / "mv.png"
    assert main(["identify-run", str(paths["max_velocity"]), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "stall_velocity_rad_s = " in out
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_plot_over_the_input_is_refused(files, capsys):
    _, paths = files
    before = paths["max_velocity"].read_bytes()
    assert main(["identify-run", str(paths["max_velocity"]), "--plot",
                 str(paths["max_velocity"])]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vibelab: error:") and err.count("\n") == 1
    assert paths["max_velocity"].read_bytes() == before


def _one_line(capsys, *needles):
    err = capsys.readouterr().err.strip().splitlines()
    line = [e for e in err if e.startswith("vibelab: error:")]
    assert len(line) == 1
    for n in needles:
        assert n in line[0]


def test_a_run_without_an_encoder_is_one_line(tmp_path, capsys):
    rec = Recording(np.zeros((200, 1)), 1000.0, ["command_velocity"], ["rad/s"])
    p = io.write(rec, tmp_path / "noenc.csv")
    assert main(["identify-run", str(p), "--experiment", "max_velocity", "--rig",
                 "thesis"]) == 2
    _one_line(capsys, "no motor_angle channel")


def test_missing_parameter_and_experiment(files, tmp_path, capsys):
    t = np.arange(300) / 1000.0
    rec = Recording(np.column_stack([t, 0 * t]), 1000.0, ["motor_angle", "command_velocity"],
                    ["rad", "rad/s"])
    p = io.write(rec, tmp_path / "bare.csv")
    assert main(["identify-run", str(p)]) == 2
    _one_line(capsys, "does not say which experiment")
    assert main(["identify-run", str(p), "--experiment", "step_response"]) == 2
    _one_line(capsys, "needs the parameter setpoint_rad")
    assert main(["identify-run", str(p), "--experiment", "max_velocity", "--param",
                 "x"]) == 2
    _one_line(capsys, "is not KEY=VALUE")
    assert main(["identify-run", str(p), "--experiment", "max_velocity", "--param", "a=1",
                 "--param", "a=2"]) == 2
    _one_line(capsys, "given twice")
    short = io.write(Recording(np.zeros((4, 2)), 1000.0, ["motor_angle", "command_velocity"],
                               ["rad", "rad/s"]), tmp_path / "short.csv")
    assert main(["identify-run", str(short), "--experiment", "max_velocity"]) == 2
    _one_line(capsys, "too short")


def test_the_twin_check_line_is_escaped():
    # the reason a PPF was not verified can quote the rig file's text (a key, a name):
    # a line break or a terminal escape in it is printed escaped, the summary one line
    from vibelab.commands.identify import _check

    line = _check({"verified": False, "reason": "rig 'a\nb\x1b[2J' cannot be simulated"})
    assert line == " (NOT verified on the rig's twin: rig 'a\\nb\\x1b[2J' cannot be simulated)"
    assert _check({"verified": True, "summary": "held"}) == " (checked on the rig's twin: held)"
    assert _check(None) == ""
