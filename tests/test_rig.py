"""rig.toml and runs.toml: parsing into SI dataclasses, channel mapping, and every error path."""

import math

import numpy as np
import pytest

from vibelab import Recording
from vibelab.errors import ChannelError, ConfigError, ParameterError
from vibelab.io import load_rig, load_runs, thesis_rig
from vibelab.io.manifests import THESIS_RIG_TOML, parse_rig, parse_runs

# The rig.toml example of docs/formats.md, File contracts, verbatim.
DESIGN_RIG = """
[rig]
name = "FDS bench"

[motor]                       # datasheet values, SI
steps_per_rev = 200
rated_current_a = 3.0
resistance_ohm = 1.7
inductance_h = 7.0e-3
holding_torque_nm = 2.70
supply_voltage_v = 24.0

[driver]                      # optional
microsteps = 1                # 1, 2, 8 or 16
standstill_current_fraction = 1.0

[screw]
lead_m = 0.020
diameter_m = 0.020
length_m = 1.220              # span between the supports
mounting = "fixed-supported"

[channels.motor_angle]
source = "Dev1/ctr0"
kind = "encoder"
counts_per_rev = 2400

[channels.accel_bearing_y]
source = "Dev1/ai0"
kind = "accelerometer"
sensitivity_v_per_g = 0.00977

[channels.command_velocity]
source = "Velocity Setpoint"
kind = "direct"
unit = "rad/s"
"""


def test_design_example_parses(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text(DESIGN_RIG)
    rig = load_rig(path)
    assert rig.name == "FDS bench"
    assert rig.motor.steps_per_rev == 200 and rig.motor.rotor_teeth == 50
    assert rig.motor.step_angle_rad == pytest.approx(math.radians(1.8))
    # Holding torque is two-phase-on: T_H = sqrt(2) K_m I  ->  K_m = 2.70 / (sqrt(2) * 3.0)
    assert rig.motor.torque_constant_nm_per_a == pytest.approx(0.6364, abs=1e-4)
    assert rig.motor.electrical_time_constant_s == pytest.approx(7e-3 / 1.7)
    assert rig.screw.mounting == "fixed-supported"
    assert rig.screw.gamma_m_per_rad == pytest.approx(0.02 / (2 * math.pi))
    assert rig.screw.effective_diameter_m == 0.020  # no root diameter given
    assert set(rig.channels) == {"motor_angle", "accel_bearing_y", "command_velocity"}
    assert rig.channels["motor_angle"].counts_per_rev == 2400
    assert rig.path == str(path)


def test_thesis_rig_values():
    rig = thesis_rig()
    assert rig.motor.holding_torque_nm == pytest.approx(382 * 0.00706155, rel=1e-5)  # 382 oz-in
    assert rig.screw.root_diameter_m == 0.0175
    assert rig.daq.rate_hz == 1000.0
    assert parse_rig(THESIS_RIG_TOML).channels == rig.channels


def test_motor_alone_has_no_screw():
    rig = parse_rig(DESIGN_RIG.split("[screw]")[0])
    assert rig.screw is None
    assert rig.driver.microsteps == 1


def _rec(channels, units, data=None, meta=None):
    n = 4
    data = np.arange(n * len(channels), dtype=float).reshape(n, -1) if data is None else data
    return Recording(data, fs=100.0, channels=channels, units=units, meta=meta or {})


def test_apply_maps_and_converts_channels():
    rig = parse_rig(DESIGN_RIG)
    counts = np.array([[0.0, 0.00977, 1.0, 5.0]] * 4)
    rec = _rec(
        ["Dev1/ctr0", "ai0", "Velocity Setpoint", "Other"],
        ["", "V", "", "V"],
        data=counts,
        meta={"group": "g", "channel_properties": {"ai0": {"NI_ChannelName": "Dev1/ai0"}}},
    )
    out = rig.apply(rec)
    assert out.channels == ("motor_angle", "accel_bearing_y", "command_velocity", "Other")
    assert out.units == ("rad", "m/s^2", "rad/s", "V")
    # 9.77 mV at 9.77 mV/g is exactly 1 g = 9.80665 m/s^2
    assert out["accel_bearing_y"][0] == pytest.approx(9.80665)
    assert out["Other"][0] == 5.0  # unmapped channels keep name and value
    assert out.meta["channel_sources"]["accel_bearing_y"] == "ai0"
    assert "rig(FDS bench" in out.history[-1]


def test_encoder_counts_to_rad_and_angle_units_pass_through():
    rig = parse_rig(DESIGN_RIG)
    rec = _rec(["Dev1/ctr0"], ["count"], data=np.full((4, 1), 600.0))
    assert rig.apply(rec)["motor_angle"][0] == pytest.approx(math.pi / 2)  # 600 of 2400 counts
    rec = _rec(["Dev1/ctr0"], ["rad"], data=np.full((4, 1), 1.5))
    assert rig.apply(rec)["motor_angle"][0] == 1.5


def test_group_qualified_source():
    rig = parse_rig(DESIGN_RIG.replace('source = "Dev1/ctr0"', 'source = "Counters/ctr0"'))
    rec = _rec(["ctr0"], ["count"], meta={"group": "Counters"})
    assert rig.apply(rec).channels == ("motor_angle",)
    rec = _rec(["ctr0"], ["count"], meta={"group": "Other"})
    assert rig.apply(rec).channels == ("ctr0",)


def test_direct_unit_converted_to_si():
    rig = parse_rig(DESIGN_RIG.replace('unit = "rad/s"', 'unit = "rpm"'))
    rec = _rec(["Velocity Setpoint"], [""], data=np.full((4, 1), 60.0))
    assert rig.apply(rec)["command_velocity"][0] == pytest.approx(2 * math.pi)


def test_mapping_clash_raises():
    rig = parse_rig(DESIGN_RIG)
    rec = _rec(["Dev1/ctr0", "motor_angle"], ["", "rad"])
    with pytest.raises(ConfigError, match=r"\['motor_angle'\] would appear twice"):
        rig.apply(rec)


def test_missing_channels_error_lists_file_channels():
    rig = parse_rig(DESIGN_RIG)
    err = rig.missing_channels_error(["motor_angle"], ["a", "b"], path="run.tdms")
    assert isinstance(err, ChannelError)
    with pytest.raises(ChannelError, match=r"run.tdms: the file has no channel 'motor_angle' "
                       r"\(source 'Dev1/ctr0'\) \(channels in the file are \['a', 'b'\]\)"):
        raise err


@pytest.mark.parametrize(
    "old, new, match",
    [
        ('kind = "encoder"', 'kind = "tachometer"',
         r"\[channels.motor_angle\] kind = 'tachometer' is not a known channel kind \(use one of"),
        ('source = "Dev1/ctr0"\n', "",
         r"\[channels.motor_angle\] source is missing \(add `source"),
        ("counts_per_rev = 2400", "counts_per_rev = 0",
         r"\[channels.motor_angle\] counts_per_rev must be positive"),
        ("counts_per_rev = 2400", "", r"\[channels.motor_angle\] counts_per_rev is missing"),
        ('mounting = "fixed-supported"', 'mounting = "glued"',
         r"\[screw\] mounting = 'glued' is not one of"),
        ("resistance_ohm = 1.7", "resistance_ohm = -1.7", r"\[motor\] resistance_ohm must be > 0 \[ohm\], got -1.7"),
        ("resistance_ohm = 1.7", 'resistance_ohm = "low"', r"\[motor\] resistance_ohm must be a number"),
        ("steps_per_rev = 200", "steps_per_rev = 201", "not a multiple of 4"),
        ("steps_per_rev = 200", "steps_per_rev = 200.5", "must be a whole number"),
        ("steps_per_rev = 200\n", "", r"\[motor\] steps_per_rev is missing"),
        ("microsteps = 1 ", "microsteps = 4 ", r"\[driver\] microsteps = 4 is not one of \[1, 2, 8, 16\]"),
        ("standstill_current_fraction = 1.0", "standstill_current_fraction = 1.5",
         r"\[driver\] standstill_current_fraction must be <= 1, got 1.5"),
        ("inductance_h = 7.0e-3", "inductance_mh = 7.0",
         r"\[motor\] has unknown key\(s\) \['inductance_mh'\] \(valid keys are"),
        ('unit = "rad/s"', 'unit = "furlong/fortnight"', "not a unit vibelab can convert"),
        ("[rig]", "[rigg]", r"unknown section\(s\) \['rigg'\]"),
        ("lead_m = 0.020", "lead_m = 0.020\nroot_diameter_m = 0.03", "root_diameter_m = 0.03 is larger"),
        ('source = "Velocity Setpoint"', 'source = "Dev1/ai0"', "mapped by more than one channel"),
        ("sensitivity_v_per_g = 0.00977", "sensitivity_v_per_g = 0.00977\ngain = 2",
         r"\[channels.accel_bearing_y\] has unknown key\(s\) \['gain'\]"),
    ],
)
def test_rig_errors_name_file_key_and_fix(tmp_path, old, new, match):
    text = DESIGN_RIG.replace(old, new, 1)
    assert text != DESIGN_RIG, "the test's replacement did not apply"
    path = tmp_path / "rig.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match) as info:
        load_rig(path)
    assert str(path) in str(info.value)


def test_rig_file_problems(tmp_path):
    with pytest.raises(ConfigError, match="rig file not found"):
        load_rig(tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match="is a directory"):
        load_rig(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text("[motor\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_rig(bad)
    with pytest.raises(ConfigError, match=r"\[motor\] must be a table"):
        parse_rig("motor = 3")
    with pytest.raises(ConfigError, match=r"\[rig\] name must be a string"):
        parse_rig("[rig]\nname = 3")


DESIGN_RUNS = """
[[runs]]
file = "maxvel_motor_01.tdms"
experiment = "max_velocity"       # one of the experiments in section 6
system = "motor"                  # "motor" (no load) or "drive" (motor + ball screw)
[runs.params]
start_velocity_rad_s = 30.0
end_velocity_rad_s = 100.0
ramp_rate_rad_s2 = 2.5

[[runs]]
file = "step_drive.tdms"
experiment = "single_step"
system = "drive"
"""


def test_runs_manifest(tmp_path):
    (tmp_path / "runs.toml").write_text(DESIGN_RUNS)
    campaign = load_runs(tmp_path)  # a folder means its runs.toml
    assert len(campaign) == 2
    first, second = list(campaign)
    assert first.experiment == "max_velocity" and first.system == "motor"
    assert first.params["ramp_rate_rad_s2"] == 2.5
    assert first.path == str(tmp_path / "maxvel_motor_01.tdms")
    assert first.run_id == "maxvel_motor_01"
    assert second.params == {} and second.index == 1
    # Parameters may come from the file's properties; the manifest wins.
    merged = first.merged_params({"ramp_rate_rad_s2": 9.0, "operator": "JC"})
    assert merged == {"ramp_rate_rad_s2": 2.5, "operator": "JC", "start_velocity_rad_s": 30.0,
                      "end_velocity_rad_s": 100.0}


@pytest.mark.parametrize(
    "text, match",
    [
        ("", r"no \[\[runs\]\] entries"),
        ('[[runs]]\nfile = "a.tdms"\nsystem = "motor"', r"\[\[runs\]\] #1 has no `experiment`"),
        ('[[runs]]\nfile = "a.tdms"\nexperiment = "spin"\nsystem = "motor"',
         r"experiment = 'spin' is not a known experiment \(use one of"),
        ('[[runs]]\nfile = "a.tdms"\nexperiment = "single_step"\nsystem = "car"',
         "system = 'car' is not 'motor' or 'drive'"),
        ('[[runs]]\nfile = 3\nexperiment = "single_step"\nsystem = "motor"', "file must be a string"),
        ('[[runs]]\nfile = "a.tdms"\nexperiment = "single_step"\nsystem = "motor"\nparams = 3',
         "params must be a table"),
        ('[[runs]]\nfile = "a.tdms"\nexperiment = "single_step"\nsystem = "motor"\n' * 2,
         "is listed already as run #1"),
        ("[[runs\n", "not valid TOML"),
    ],
)
def test_runs_errors(text, match):
    with pytest.raises(ConfigError, match=match):
        parse_runs(text, "runs.toml")


def test_runs_missing_manifest(tmp_path):
    with pytest.raises(ConfigError, match="runs manifest not found"):
        load_runs(tmp_path)


def test_apply_returns_a_new_read_only_recording_and_leaves_the_input_alone():
    rig = parse_rig(DESIGN_RIG)
    raw = np.asfortranarray(np.full((4, 2), 600.0))
    rec = Recording(raw, fs=1.0, channels=["Dev1/ctr0", "x"], units=["", "V"])
    out = rig.apply(rec)
    np.testing.assert_allclose(out["motor_angle"], np.pi / 2)  # 600 of 2400 counts
    np.testing.assert_array_equal(out["x"], 600.0)
    # the input and its array are left as they were
    assert not np.shares_memory(out.data, raw) and raw[0, 0] == 600.0
    assert rec.channels == ("Dev1/ctr0", "x") and rec["Dev1/ctr0"][0] == 600.0
    # the new array is read-only itself: neither it nor its view can be written
    with pytest.raises(ValueError, match="read-only"):
        out.data[0, 0] = 1.0
    with pytest.raises(ValueError, match="WRITEABLE"):
        out.data.flags.writeable = True
    # nothing to scale (no channel mapped): the read-only data is shared, not copied
    plain = Recording(raw, fs=1.0, channels=["a", "b"], units=["", "V"])
    same = rig.apply(plain)
    assert np.shares_memory(same.data, plain.data) and same.history[-1].startswith("rig(")


# ----------------------------------------------------------------------------- writing
@pytest.mark.parametrize("value", [
    True, 0, -7, 0.1, 1e-300, "plain", 'quote " and \\ backslash', "tab\tnew\nline\x00nul\x7fdel",
    "µ and 😀", [1, 2.5, "x"], (), {"a": 1, "odd key": [True, "y"]},
])
def test_toml_value_round_trips_through_tomllib(value):
    # the independent check is Python's own TOML parser: what is written reads back equal
    import tomllib

    from vibelab.io.manifests import toml_value

    back = tomllib.loads(f"v = {toml_value(value)}\n")["v"]
    assert back == (list(value) if isinstance(value, tuple) else value)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), object(), {1, 2}])
def test_toml_value_refuses_what_toml_cannot_hold(value):
    from vibelab.io.manifests import toml_value

    with pytest.raises(ParameterError, match="cannot write"):
        toml_value(value)


def test_runs_toml_text_reads_back_as_the_same_campaign(tmp_path):
    from vibelab.io.manifests import parse_runs, runs_toml_text

    entries = [{"file": "a b.tdms", "experiment": "single_step", "system": "motor",
                "params": {"daq_rate_hz": 20000.0, "steps": 3}}]
    text = runs_toml_text(entries, "rig.toml", header="# made by a test")
    camp = parse_runs(text, tmp_path / "runs.toml")
    assert text.startswith("# made by a test\n") and camp.rig.endswith("rig.toml")
    (run,) = camp.runs
    assert (run.file, run.experiment, run.system) == ("a b.tdms", "single_step", "motor")
    assert dict(run.params) == {"daq_rate_hz": 20000.0, "steps": 3}
