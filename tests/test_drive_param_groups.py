"""DriveParams is composed of its groups (motor, driver, screw, whirl, structure).

The references are independent of the code under test: the example campaign's README
lists, field by field, the DriveParams the code before the groups made for its rig
(``repr`` of each value, in field order), and its recordings were simulated by that code;
both must come out the same, bit for bit (exact comparisons: a refactoring changes no
number). The groups are checked against the field list, written out here per part.
"""

from __future__ import annotations

import ast
import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest

import vibelab.io as vio
from vibelab.drive import SimOptions, run_experiment
from vibelab.drive.rig import (
    PARAM_GROUPS,
    DriveParams,
    DriverParams,
    MotorParams,
    ScrewParams,
    StructureParams,
    WhirlParams,
)
from vibelab.errors import ParameterError
from vibelab.io.manifests import load_rig, thesis_rig

CAMPAIGN = Path(__file__).resolve().parents[1] / "data" / "example-campaign"
RIG = load_rig(CAMPAIGN / "rig.toml")


def _readme_params() -> dict[str, dict]:
    """system -> the DriveParams fields the README's dump gives (None fields left out)."""
    text = (CAMPAIGN / "README.md").read_text(encoding="utf-8")
    out = {}
    for block in text.split("True drive parameters (`DriveParams.from_rig`, SI):")[1:]:
        body = block.split("```")[1]
        values = {}
        for line in body.strip().splitlines():
            key, _, value = line.partition(" = ")
            values[key] = ast.literal_eval(value)
        out[values["system"]] = values
    return out


README = _readme_params()


def test_the_readme_lists_both_systems():
    assert sorted(README) == ["drive", "motor"]


@pytest.mark.parametrize("system", ["motor", "drive"])
def test_from_rig_gives_the_fields_the_code_before_the_groups_gave(system):
    p = DriveParams.from_rig(RIG, system)
    given = {f.name: getattr(p, f.name) for f in dataclasses.fields(DriveParams)
             if getattr(p, f.name) is not None}
    # the same fields in the same order (positional order and repr unchanged), each
    # value exactly (floats through their repr round-trip)
    assert list(given) == list(README[system])
    assert given == README[system]
    # the kernel's vector of the parameters rebuilt from that list is the same, bit for bit
    rebuilt = DriveParams(**README[system])
    assert rebuilt == p
    assert p._vector().tobytes() == rebuilt._vector().tobytes()


@pytest.mark.parametrize("name", ["daq_validation_motor_01.tdms",
                                  "daq_validation_drive_01.tdms"])
def test_the_first_runs_of_the_example_campaign_are_simulated_bit_for_bit(name):
    # the campaign's first run per system, written by the code before the groups: the
    # accelerometer channel is the kernel's float truth plus seeded noise, so any bit of
    # the kernel's vector that moved shows (on the machine the data was made on, as
    # test_drive_batch's regeneration test)
    spec = next(r for r in tomllib.loads((CAMPAIGN / "runs.toml").read_text())["runs"]
                if r["file"] == name)
    stored = vio.read(CAMPAIGN / name)
    run = run_experiment(spec["experiment"], RIG, spec["system"], dict(spec["params"]),
                         SimOptions(), seed=stored.meta["file_properties"]["seed"])
    assert run.recording.channels == stored.channels
    assert np.array_equal(run.recording.data, stored.data)


#: the fields of each part, written out (the contract: field names do not change)
GROUPS = {
    "motor": ["steps_per_rev", "resistance_ohm", "inductance_h", "torque_constant_nm_per_a",
              "rated_current_a", "supply_voltage_v", "rotor_inertia_kg_m2",
              "motor_viscous_nm_s_per_rad", "motor_coulomb_nm", "detent_torque_nm",
              "detent_electrical_harmonic_nm", "load_torque_nm", "coulomb_smoothing_rad_s"],
    "driver": ["microsteps", "current_a", "standstill_current_fraction",
               "standstill_delay_s", "enabled", "chopper_frequency_hz", "decay",
               "fast_decay_fraction", "chopper_mode", "off_time_s",
               "current_loop_time_constant_s", "bridge_resistance_ohm",
               "phase_current_offset_a", "phase_current_imbalance", "microstep_table_error",
               "decay_conductance_s"],
    "screw": ["lead_m", "screw_length_m", "mounting", "screw_diameter_m",
              "screw_root_diameter_m", "youngs_modulus_pa", "density_kg_m3",
              "shear_modulus_pa", "screw_inertia_kg_m2", "coupling_inertia_kg_m2",
              "coupling_stiffness_nm_per_rad", "torsional_damping_ratio",
              "screw_bearing_viscous_nm_s_per_rad", "screw_bearing_coulomb_nm",
              "nut_efficiency", "nut_axial_stiffness_n_per_m",
              "bearing_axial_stiffness_n_per_m", "axial_damping_ratio", "carriage_mass_kg",
              "linear_bearing_damping_n_s_per_m", "linear_bearing_friction_n",
              "carriage_start_m"],
    "whirl": ["lateral_frequency_hz", "lateral_damping_ratio", "unbalance_eccentricity_m",
              "balance_grade_mm_s", "lateral_modal_mass_kg", "support_force_fraction",
              "whirl_structure_mass_kg"],
    "structure": ["structure_frequency_hz", "structure_damping_ratio", "structure_mass_kg",
                  "reaction_force_per_torque_n_per_nm"],
}


def test_the_groups_partition_the_fields_in_order():
    assert {k: [f.name for f in dataclasses.fields(c)] for k, c in PARAM_GROUPS.items()} \
        == GROUPS
    flat = [f.name for f in dataclasses.fields(DriveParams)]
    assert flat == ["system"] + [n for names in GROUPS.values() for n in names]


def test_each_group_is_its_own_object_and_compose_puts_them_back():
    p = DriveParams.from_rig(RIG, "drive")
    parts = {name: getattr(p, name) for name in PARAM_GROUPS}
    for name, cls in PARAM_GROUPS.items():
        assert type(parts[name]) is cls
        assert all(getattr(parts[name], n) == getattr(p, n) for n in GROUPS[name])
    q = DriveParams.compose("drive", **parts)
    assert q == p and q._vector().tobytes() == p._vector().tobytes()
    # a group changed on its own gives the parameters with that change only
    faster = dataclasses.replace(parts["driver"], chopper_frequency_hz=40e3)
    r = DriveParams.compose("drive", **{**parts, "driver": faster})
    assert r == p.replace(chopper_frequency_hz=40e3)
    # the motor alone: no screw group needed, its fields None as from a rig without one
    m = DriveParams.compose("motor", p.motor)
    bare = DriveParams.from_rig(dataclasses.replace(thesis_rig(), screw=None), "motor")
    assert m.lead_m is None and m == bare  # the thesis rig's motor is the example's
    assert m.motor == p.motor and m.screw == ScrewParams()


def test_flat_attributes_replace_and_overrides_still_name_the_fields():
    p = DriveParams.from_rig(RIG, "drive", supply_voltage_v=36.0, structure_mass_kg=2.0)
    assert p.supply_voltage_v == 36.0 and p.motor.supply_voltage_v == 36.0
    assert p.structure.structure_mass_kg == 2.0
    q = p.replace(rotor_inertia_kg_m2=6e-5)
    assert q.rotor_inertia_kg_m2 == 6e-5 and q.motor.rotor_inertia_kg_m2 == 6e-5
    # derived values still follow the screw geometry through replace
    longer = p.replace(screw_length_m=1.5)
    assert longer.lateral_frequency_hz < p.lateral_frequency_hz
    assert longer.screw_inertia_kg_m2 > p.screw_inertia_kg_m2
    assert isinstance(p, MotorParams) and isinstance(p, DriverParams)  # a union of them


def test_replace_takes_a_group_and_changes_what_differs_in_it():
    p = DriveParams.from_rig(RIG, "drive")
    faster = dataclasses.replace(p.driver, chopper_frequency_hz=40e3)
    assert p.replace(driver=faster) == p.replace(chopper_frequency_hz=40e3)
    # a longer screw through its group: the derived inertia and bending mode follow, as
    # when the length is given by name (the group still holds the old inertia)
    longer = dataclasses.replace(p.screw, screw_length_m=1.5)
    assert longer.screw_inertia_kg_m2 == p.screw_inertia_kg_m2
    q = p.replace(screw=longer)
    assert q == p.replace(screw_length_m=1.5) and q.screw_inertia_kg_m2 > p.screw_inertia_kg_m2
    assert p.replace(motor=p.motor, structure=p.structure) == p  # nothing differs
    with pytest.raises(ParameterError, match=r"^driver must be a DriverParams, got "
                                             "ScrewParams"):
        p.replace(driver=longer)
    with pytest.raises(ParameterError, match=r"^chopper_frequency_hz is given both by name "
                                             "and in driver="):
        p.replace(driver=faster, chopper_frequency_hz=30e3)


def test_a_group_checks_its_own_fields_as_drive_params_does():
    motor = DriveParams.from_rig(RIG, "motor").motor
    with pytest.raises(ParameterError, match=r"^resistance_ohm must be > 0.0, got -1.0"):
        dataclasses.replace(motor, resistance_ohm=-1.0)
    with pytest.raises(ParameterError, match=r"^steps_per_rev = 201 must be a positive "
                                             "multiple of 4"):
        dataclasses.replace(motor, steps_per_rev=201)
    with pytest.raises(ParameterError, match=r"^microsteps = 4 is not a driver step mode"):
        DriverParams(microsteps=4)
    with pytest.raises(ParameterError, match=r"^carriage_start_m must be <= 1.0, got 2.0"):
        ScrewParams(lead_m=0.02, screw_length_m=1.0, mounting="fixed-free",
                    screw_diameter_m=0.02, screw_root_diameter_m=0.02, carriage_mass_kg=1.0,
                    carriage_start_m=2.0)
    with pytest.raises(ParameterError, match=r"^whirl_structure_mass_kg must be > 0"):
        WhirlParams(whirl_structure_mass_kg=0.0)
    with pytest.raises(ParameterError, match=r"^structure_mass_kg must be > 0.0, got 0.0"):
        StructureParams(structure_mass_kg=0.0)
    # and DriveParams refuses the same values by the same messages
    with pytest.raises(ParameterError, match=r"^resistance_ohm must be > 0.0, got -1.0"):
        DriveParams.from_rig(RIG, "motor", resistance_ohm=-1.0)
    # a standalone screw computes its inertia as DriveParams does
    p = DriveParams.from_rig(RIG, "drive")
    assert dataclasses.replace(p.screw, screw_inertia_kg_m2=None).screw_inertia_kg_m2 \
        == p.screw_inertia_kg_m2


def test_compose_refuses_a_group_of_another_kind():
    p = DriveParams.from_rig(RIG, "drive")
    with pytest.raises(ParameterError, match=r"^driver must be a DriverParams, got "
                                             "MotorParams") as err:
        DriveParams.compose("drive", p.motor, driver=p.motor)
    assert "params.driver" in err.value.hint
    with pytest.raises(ParameterError, match=r"^motor must be a MotorParams, got NoneType"):
        DriveParams.compose("motor", None)
    with pytest.raises(ParameterError, match=r"system='drive' needs the screw field"):
        DriveParams.compose("drive", p.motor)
