"""DriveParams is built from the rig's specs through one mapping (SPEC_FIELDS).

Each test checks the mapping against the specs themselves: every field of MotorSpec,
DriverSpec and ScrewSpec must reach its DriveParams field, or be listed as unused by the
simulator with the reason, and a value the rig gives must arrive unchanged.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from vibelab.drive import DriveParams
from vibelab.drive.experiments import SimOptions
from vibelab.drive.rig import DERIVED_FIELDS, SPEC_FIELDS, UNSIMULATED_SPEC_FIELDS
from vibelab.io.manifests import thesis_rig
from vibelab.rig import DriverSpec, MotorSpec, ScrewSpec, StepperGeometry

THESIS = thesis_rig()
#: every optional spec field set, each to a value unlike its default and its neighbours',
#: so a value copied into the wrong field cannot pass
FULL = dataclasses.replace(
    THESIS,
    motor=dataclasses.replace(THESIS.motor, rotor_inertia_kg_m2=5.1e-5,
                              damping_nm_s_per_rad=3.3e-5, detent_torque_nm=0.11,
                              coulomb_friction_nm=2.2e-3, detent_electrical_harmonic_nm=0.013),
    driver=dataclasses.replace(THESIS.driver, microsteps=8, standstill_current_fraction=0.55,
                               current_a=2.4, chopper_frequency_hz=27e3, decay="slow",
                               fast_decay_fraction=0.31, phase_current_offset_a=0.047,
                               phase_current_imbalance=0.021, microstep_table_error=0.033,
                               bridge_resistance_ohm=0.41),
    screw=dataclasses.replace(THESIS.screw, root_diameter_m=0.0105, ball_circle_diameter_m=0.0125,
                              nut_axial_stiffness_n_per_m=1.1e8,
                              bearing_axial_stiffness_n_per_m=3.3e8,
                              coupling_torsional_stiffness_nm_per_rad=810.0,
                              coupling_inertia_kg_m2=6.1e-6, youngs_modulus_pa=2.0e11,
                              density_kg_m3=7800.0, shear_modulus_pa=7.9e10,
                              nut_efficiency=0.85, carriage_mass_kg=2.3),
)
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


@pytest.mark.parametrize("rig", [THESIS, FULL], ids=["thesis", "every-optional-field"])
def test_every_given_spec_value_reaches_its_drive_params_field(rig):
    p = DriveParams.from_rig(rig, system="drive")
    defaults = {f.name: f.default for f in dataclasses.fields(DriveParams)}
    for row in SPEC_FIELDS:
        spec = getattr(rig, row.section)
        given = getattr(spec, row.spec)
        got = getattr(p, row.param)
        if row.spec == "holding_torque_nm":
            # through the motor constant K_m = T_H / (sqrt(2) I_rated) and back: rounding
            assert p.holding_torque_nm == pytest.approx(given, rel=1e-12)
            assert got == pytest.approx(given / (math.sqrt(2) * spec.rated_current_a),
                                        rel=1e-12)
        elif given is not None:
            assert got == given, row
        elif row.fallback is None:
            assert got == defaults[row.param], row  # the field's documented assumed value
        else:
            assert got == row.fallback(rig), row
    # the derived fields follow the chopper frequency and the span
    f_chop = p.chopper_frequency_hz
    assert p.current_loop_time_constant_s == 1.0 / f_chop and p.off_time_s == 0.5 / f_chop
    assert p.carriage_start_m == 0.5 * rig.screw.length_m


def test_the_full_rig_leaves_no_fallback_and_the_thesis_rig_its_documented_ones():
    full = DriveParams.from_rig(FULL, system="drive")
    assert full.detent_electrical_harmonic_nm == 0.013 and full.microsteps == 8
    assert full.screw_root_diameter_m == 0.0105 and full.coupling_stiffness_nm_per_rad == 810.0
    thesis = DriveParams.from_rig(THESIS, system="drive")
    # the thesis rig gives no driver current set-point: the motor's rated current
    assert THESIS.driver.current_a is None and thesis.current_a == THESIS.motor.rated_current_a
    assert THESIS.driver.chopper_frequency_hz is None and thesis.chopper_frequency_hz == 20e3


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
