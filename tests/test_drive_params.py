"""DriveParams is built from the rig's specs through one mapping (SPEC_FIELDS).

The mapping is checked against tables written out here, not against itself: a rig whose
every value differs from every other (and from the DriveParams defaults) must give the
literal DriveParams values listed, so a spec value copied into a neighbour's field
fails; and a rig that leaves the optional values out must give the documented
fallbacks, written as numbers.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from vibelab.drive import DriveParams
from vibelab.drive.experiments import SimOptions
from vibelab.drive.rig import DERIVED_FIELDS, SPEC_FIELDS, UNSIMULATED_SPEC_FIELDS
from vibelab.errors import ParameterError
from vibelab.io.manifests import thesis_rig
from vibelab.rig import DriverSpec, MotorSpec, ScrewSpec, StepperGeometry

THESIS = thesis_rig()
#: every spec field set, each to a value unlike every other field's and unlike the
#: DriveParams default, so a value copied into the wrong field cannot pass
FULL = dataclasses.replace(
    THESIS,
    motor=MotorSpec(steps_per_rev=400, rated_current_a=2.8, resistance_ohm=1.9,
                    inductance_h=0.0061, holding_torque_nm=2.45, supply_voltage_v=31.0,
                    rotor_inertia_kg_m2=5.1e-5, damping_nm_s_per_rad=3.3e-5,
                    detent_torque_nm=0.11, coulomb_friction_nm=2.2e-3,
                    detent_electrical_harmonic_nm=0.013),
    driver=DriverSpec(microsteps=8, standstill_current_fraction=0.55, current_a=2.4,
                      chopper_frequency_hz=27e3, decay="slow", fast_decay_fraction=0.31,
                      phase_current_offset_a=0.047, phase_current_imbalance=0.021,
                      microstep_table_error=0.033, bridge_resistance_ohm=0.41),
    screw=ScrewSpec(lead_m=0.016, diameter_m=0.0142, length_m=0.93, mounting="fixed-fixed",
                    root_diameter_m=0.0105, ball_circle_diameter_m=0.0125,
                    nut_axial_stiffness_n_per_m=1.1e8, bearing_axial_stiffness_n_per_m=3.3e8,
                    coupling_torsional_stiffness_nm_per_rad=810.0,
                    coupling_inertia_kg_m2=6.1e-6, youngs_modulus_pa=2.0e11,
                    density_kg_m3=7800.0, shear_modulus_pa=7.7e10, nut_efficiency=0.85,
                    carriage_mass_kg=2.3, bearing_viscous_nm_s_per_rad=7.3e-4),
)
#: what FULL must give, field by field, written out (not read from SPEC_FIELDS)
FULL_EXPECTED = {
    "steps_per_rev": 400, "rated_current_a": 2.8, "resistance_ohm": 1.9,
    "inductance_h": 0.0061, "supply_voltage_v": 31.0, "rotor_inertia_kg_m2": 5.1e-5,
    "motor_viscous_nm_s_per_rad": 3.3e-5, "motor_coulomb_nm": 2.2e-3,
    "detent_torque_nm": 0.11, "detent_electrical_harmonic_nm": 0.013,
    "microsteps": 8, "standstill_current_fraction": 0.55, "current_a": 2.4,
    "chopper_frequency_hz": 27e3, "decay": "slow", "fast_decay_fraction": 0.31,
    "phase_current_offset_a": 0.047, "phase_current_imbalance": 0.021,
    "microstep_table_error": 0.033, "bridge_resistance_ohm": 0.41,
    "lead_m": 0.016, "screw_length_m": 0.93, "mounting": "fixed-fixed",
    "screw_diameter_m": 0.0142, "screw_root_diameter_m": 0.0105,
    "youngs_modulus_pa": 2.0e11, "density_kg_m3": 7800.0, "shear_modulus_pa": 7.7e10,
    "nut_efficiency": 0.85, "carriage_mass_kg": 2.3,
    "nut_axial_stiffness_n_per_m": 1.1e8, "bearing_axial_stiffness_n_per_m": 3.3e8,
    "coupling_stiffness_nm_per_rad": 810.0, "coupling_inertia_kg_m2": 6.1e-6,
    "screw_bearing_viscous_nm_s_per_rad": 7.3e-4,
    # derived: one PWM period, half of one, mid-span
    "current_loop_time_constant_s": 1.0 / 27e3, "off_time_s": 0.5 / 27e3,
    "carriage_start_m": 0.465,
}
#: the thesis rig without the two values that have a rule of the rig as fallback
SPARSE = dataclasses.replace(
    THESIS, motor=dataclasses.replace(THESIS.motor, detent_torque_nm=None),
    screw=dataclasses.replace(THESIS.screw, root_diameter_m=None))
#: what SPARSE must give for every value it (or the thesis rig) leaves out: the
#: fallbacks DriveParams documents, written out
SPARSE_EXPECTED = {
    "detent_torque_nm": 0.05 * 2.6975,  # 5 % of the holding torque
    "screw_root_diameter_m": 0.02,  # the nominal diameter
    "current_a": 3.0,  # the motor's rated current
    "chopper_frequency_hz": 20e3, "fast_decay_fraction": 0.25,
    "phase_current_offset_a": 0.0, "phase_current_imbalance": 0.0,
    "microstep_table_error": 0.0, "bridge_resistance_ohm": 0.6,
    "detent_electrical_harmonic_nm": 0.0,
    "current_loop_time_constant_s": 1.0 / 20e3, "off_time_s": 0.5 / 20e3,
    "carriage_start_m": 0.61,
}
SPECS = {"motor": MotorSpec, "driver": DriverSpec, "screw": ScrewSpec}


def test_every_spec_field_is_mapped_or_said_unused():
    mapped = {(r.section, r.spec) for r in SPEC_FIELDS}
    for section, cls in SPECS.items():
        for f in dataclasses.fields(cls):
            key = (section, f.name)
            assert (key in mapped) != (key in UNSIMULATED_SPEC_FIELDS), key
    params = {f.name for f in dataclasses.fields(DriveParams)}
    assert all(r.param in params for r in SPEC_FIELDS)
    assert all(name in params and source in params
               for name, (source, _) in DERIVED_FIELDS.items())
    # one row per DriveParams field: two spec values cannot fight over one field
    assert len({r.param for r in SPEC_FIELDS}) == len(SPEC_FIELDS)


def test_the_full_rig_gives_the_literal_table():
    # the table is a real check only if no two fields share a value and none is the
    # DriveParams default (a row falling back would then show)
    values = [v for k, v in FULL_EXPECTED.items()]
    assert len(set(values)) == len(values)
    defaults = {f.name: f.default for f in dataclasses.fields(DriveParams)}
    assert all(defaults.get(k) != v for k, v in FULL_EXPECTED.items()), "a default value"
    # every mapped field is in the table (a new SPEC_FIELDS row needs a line here)
    assert {r.param for r in SPEC_FIELDS} - {"torque_constant_nm_per_a"} <= set(FULL_EXPECTED)
    p = DriveParams.from_rig(FULL, system="drive")
    got = {k: getattr(p, k) for k in FULL_EXPECTED}
    assert got == FULL_EXPECTED  # exact: each value is copied, or computed as written
    # K_m = T_H / (sqrt(2) I_rated) and back through holding_torque_nm: rounding only
    assert p.torque_constant_nm_per_a == pytest.approx(2.45 / (math.sqrt(2) * 2.8),
                                                       rel=1e-15)
    assert p.holding_torque_nm == pytest.approx(2.45, rel=1e-15)


def test_a_rig_without_the_optional_values_gives_the_documented_fallbacks():
    assert SPARSE.motor.detent_torque_nm is None and SPARSE.screw.root_diameter_m is None
    assert SPARSE.driver.current_a is None and SPARSE.driver.chopper_frequency_hz is None
    p = DriveParams.from_rig(SPARSE, system="drive")
    got = {k: getattr(p, k) for k in SPARSE_EXPECTED}
    assert got == SPARSE_EXPECTED  # exact: the same products of the same numbers
    # the values SPARSE does give still arrive
    assert p.screw_diameter_m == 0.02 and p.motor_viscous_nm_s_per_rad == 2.1e-5
    assert p.motor_coulomb_nm == 1.2e-3 and p.rotor_inertia_kg_m2 == 4.8e-5


def test_motor_system_ignores_the_screw_and_overrides_come_last():
    p = DriveParams.from_rig(FULL, system="motor", supply_voltage_v=36.0, off_time_s=1e-5)
    assert p.lead_m is not None  # screw values are carried, unused for "motor"
    assert p.supply_voltage_v == 36.0 and p.off_time_s == 1e-5
    no_screw = dataclasses.replace(THESIS, screw=None)
    q = DriveParams.from_rig(no_screw, system="motor")
    assert q.lead_m is None and q.carriage_start_m is None


def test_spec_and_params_share_the_stepper_geometry():
    p = DriveParams.from_rig(THESIS, system="motor")
    assert isinstance(p, StepperGeometry) and isinstance(THESIS.motor, StepperGeometry)
    assert p.rotor_teeth == THESIS.motor.rotor_teeth == 50  # 200 steps/rev: 1.8 deg motor
    assert p.step_angle_rad == THESIS.motor.step_angle_rad == 2 * math.pi / 200


def test_sim_options_keeps_its_overrides_read_only():
    over = {"supply_voltage_v": 36.0}
    opts = SimOptions(drive_overrides=over)
    over["supply_voltage_v"] = 12.0  # the caller's dict changing later changes nothing
    assert opts.drive_overrides["supply_voltage_v"] == 36.0
    with pytest.raises(TypeError):
        opts.drive_overrides["supply_voltage_v"] = 1.0
    assert opts.replace(noise=False).drive_overrides == opts.drive_overrides
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.noise = False


def test_sim_options_refuse_overrides_a_run_cannot_take():
    # "system" is run_experiment's argument: as an override it reached from_rig twice
    with pytest.raises(ParameterError, match="cannot set 'system'") as err:
        SimOptions(drive_overrides={"system": "drive"})
    assert "system='motor' or 'drive'" in err.value.hint
    # names must be strings (a mixed-type key set could not even be sorted)
    with pytest.raises(ParameterError, match="must be strings, got \\[1\\]"):
        SimOptions(drive_overrides={1: 2, "a": 3})
    with pytest.raises(ParameterError, match="must be strings"):
        DriveParams.check_fields([1, "a"])
    with pytest.raises(ParameterError, match="unknown DriveParams field"):
        SimOptions(drive_overrides={"supply_voltage": 36.0})


def test_sim_options_replace_refuses_an_unknown_field_by_name():
    with pytest.raises(ParameterError, match=r"unknown SimOptions field\(s\) \['nosie'\]") as err:
        SimOptions().replace(nosie=False)
    assert "noise" in err.value.hint and "drive_overrides" in err.value.hint
    with pytest.raises(ParameterError, match="noise must be True or False"):
        SimOptions().replace(noise=0)  # the values are checked again too


def test_from_rig_refuses_what_is_not_a_rig_and_a_rig_without_a_motor():
    with pytest.raises(ParameterError, match="must be a vibelab.rig.Rig or a path"):
        DriveParams.from_rig(42)
    with pytest.raises(ParameterError, match=r"no \[motor\] section"):
        DriveParams.from_rig(dataclasses.replace(THESIS, motor=None), system="motor")
