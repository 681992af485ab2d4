"""Each rig parameter defined once: the spec dataclasses' field metadata (``spec_field``).

The dataclasses refuse what the rig.toml parser refuses (they accepted anything before:
``MotorSpec(steps_per_rev=201, rated_current_a=-3, inductance_h=nan)``), the parser's
checks are the metadata's, the rig.toml table of ``docs/formats.md`` lists every field,
and the worked example of ``docs/architecture.md`` adds a parameter with one field.

The bounds are checked against :data:`EXPECTED`, written out here from the parser's
checks as they stood before the metadata (an independent statement of the contract);
every probe value is a number on either side of a bound, so no tolerance is involved.
"""

import dataclasses
import math
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from vibelab import rig as R
from vibelab.drive import rig as drive_rig
from vibelab.errors import ConfigError, ParameterError
from vibelab.io import manifests
from vibelab.io.manifests import parse_rig
from vibelab.mechanics.beam import MOUNTINGS

ROOT = Path(__file__).resolve().parents[1]

MOTOR = dict(steps_per_rev=200, rated_current_a=3.0, resistance_ohm=1.7, inductance_h=7.0e-3,
             holding_torque_nm=2.7, supply_voltage_v=24.0)
SCREW = dict(lead_m=0.02, diameter_m=0.02, length_m=1.22, mounting="fixed-supported")
REQUIRED = {"motor": MOTOR, "driver": {}, "screw": SCREW, "daq": {}}

# (section, key): (type, required, gt, ge, le, choices), from the parser before the
# metadata (``positive`` -> gt 0, ``minimum`` -> ge, ``maximum`` -> le)
EXPECTED = {
    ("motor", "steps_per_rev"): ("int", True, 0, None, None, ()),
    ("motor", "rated_current_a"): ("float", True, 0, None, None, ()),
    ("motor", "resistance_ohm"): ("float", True, 0, None, None, ()),
    ("motor", "inductance_h"): ("float", True, 0, None, None, ()),
    ("motor", "holding_torque_nm"): ("float", True, 0, None, None, ()),
    ("motor", "supply_voltage_v"): ("float", True, 0, None, None, ()),
    ("motor", "rotor_inertia_kg_m2"): ("float", False, 0, None, None, ()),
    ("motor", "damping_nm_s_per_rad"): ("float", False, None, 0, None, ()),
    ("motor", "detent_torque_nm"): ("float", False, None, 0, None, ()),
    ("motor", "coulomb_friction_nm"): ("float", False, None, 0, None, ()),
    ("motor", "detent_electrical_harmonic_nm"): ("float", False, None, 0, None, ()),
    ("driver", "microsteps"): ("int", False, None, None, None, (1, 2, 8, 16)),
    ("driver", "standstill_current_fraction"): ("float", False, 0, None, 1, ()),
    ("driver", "current_a"): ("float", False, 0, None, None, ()),
    ("driver", "chopper_frequency_hz"): ("float", False, 0, None, None, ()),
    ("driver", "decay"): ("str", False, None, None, None, ("slow", "fast", "mixed")),
    ("driver", "fast_decay_fraction"): ("float", False, None, 0, 1, ()),
    ("driver", "phase_current_offset_a"): ("float", False, None, None, None, ()),
    ("driver", "phase_current_imbalance"): ("float", False, None, -0.5, 0.5, ()),
    ("driver", "microstep_table_error"): ("float", False, None, -0.2, 0.2, ()),
    ("driver", "bridge_resistance_ohm"): ("float", False, None, 0, None, ()),
    ("screw", "lead_m"): ("float", True, 0, None, None, ()),
    ("screw", "diameter_m"): ("float", True, 0, None, None, ()),
    ("screw", "length_m"): ("float", True, 0, None, None, ()),
    ("screw", "mounting"): ("str", True, None, None, None, tuple(MOUNTINGS)),
    ("screw", "root_diameter_m"): ("float", False, 0, None, None, ()),
    ("screw", "youngs_modulus_pa"): ("float", False, 0, None, None, ()),
    ("screw", "density_kg_m3"): ("float", False, 0, None, None, ()),
    ("screw", "shear_modulus_pa"): ("float", False, 0, None, None, ()),
    ("screw", "nut_efficiency"): ("float", False, 0, None, 1, ()),
    ("screw", "carriage_mass_kg"): ("float", False, 0, None, None, ()),
    ("screw", "ball_circle_diameter_m"): ("float", False, 0, None, None, ()),
    ("screw", "nut_axial_stiffness_n_per_m"): ("float", False, 0, None, None, ()),
    ("screw", "bearing_axial_stiffness_n_per_m"): ("float", False, 0, None, None, ()),
    ("screw", "coupling_torsional_stiffness_nm_per_rad"): ("float", False, 0, None, None, ()),
    ("screw", "coupling_inertia_kg_m2"): ("float", False, 0, None, None, ()),
    ("screw", "bearing_viscous_nm_s_per_rad"): ("float", False, None, 0, None, ()),
    ("daq", "rate_hz"): ("float", False, 0, None, None, ()),
    ("daq", "ai_range_v"): ("float", False, 0, None, None, ()),
    ("daq", "ai_resolution_bits"): ("int", False, 0, None, 32, ()),
}


def _probes(kind, gt, ge, le, choices):
    """(value, ok) pairs on either side of each bound, from EXPECTED alone."""
    if choices:
        bad = "glued" if kind == "str" else 4
        return [(c, True) for c in choices] + [(bad, False)]
    if kind == "str":
        return [("x", True), (1.0, False)]
    out = [("low", False), (True, False), (math.nan, False), (math.inf, False)]
    if gt is not None:
        out += [(gt, False), (gt + (1 if kind == "int" else 1e-9), True)]
    if ge is not None:
        out += [(ge, True), (ge - (1 if kind == "int" else 1e-9), False)]
    if le is not None:
        out += [(le, True), (le + (1 if kind == "int" else 1e-9), False)]
    if kind == "int":
        out.append((16.5, False))
    return out


CASES = [(sec, key, v, ok) for (sec, key), (kind, _, gt, ge, le, ch) in EXPECTED.items()
         for v, ok in _probes(kind, gt, ge, le, ch)
         # steps_per_rev's accepted probe near the bound (1) breaks its own rule (a
         # multiple of 4, tested on its own): 200 instead
         if not (key == "steps_per_rev" and ok)] + [("motor", "steps_per_rev", 200, True)]


def test_metadata_states_the_contract_of_every_key():
    got = {(p.section, p.name): (p.kind, p.required, p.gt, p.ge, p.le, tuple(p.choices))
           for cls in R.SPECS.values() for p in cls.parameters()}
    assert got == EXPECTED
    # and every dataclass field is a key: nothing undeclared
    for cls in R.SPECS.values():
        assert [p.name for p in cls.parameters()] == [f.name for f in dataclasses.fields(cls)]
    assert list(R.SPECS) == ["motor", "driver", "screw", "daq"]


def _rig_text(section, table):
    lines = []
    for sec, req in REQUIRED.items():
        t = dict(req)
        if sec == section:
            t.update(table)
        lines.append(f"[{sec}]")
        lines += [f"{k} = {manifests.toml_value(v)}" for k, v in t.items()]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(("section", "key", "value", "ok"), CASES,
                         ids=[f"{s}.{k}={v!r}" for s, k, v, _ in CASES])
def test_dataclass_and_parser_refuse_the_same_values(section, key, value, ok):
    cls = R.SPECS[section]
    kwargs = {**REQUIRED[section], key: value}
    toml_ok = not (isinstance(value, float) and not math.isfinite(value))  # TOML: nan/inf
    if ok:
        spec = cls(**kwargs)
        assert getattr(spec, key) == value
        parsed = getattr(parse_rig(_rig_text(section, {key: value}), "bench.toml"), section)
        assert getattr(parsed, key) == value
        return
    with pytest.raises(ParameterError, match=rf"^{cls.__name__}\.{key} (must|=)"):
        cls(**kwargs)
    if toml_ok:
        with pytest.raises(ConfigError, match=rf"^bench.toml: \[{section}\] {key} (must|=)"):
            parse_rig(_rig_text(section, {key: value}), "bench.toml")


def test_the_issue_example_is_refused_naming_field_unit_and_bound():
    # accepted before: the range checks lived only in the parser and DriveParams
    with pytest.raises(ParameterError, match=r"MotorSpec.steps_per_rev = 201 is not a "
                                             r"multiple of 4 \(a two-phase"):
        R.MotorSpec(**{**MOTOR, "steps_per_rev": 201})
    with pytest.raises(ParameterError,
                       match=r"^MotorSpec.rated_current_a must be > 0 \[A\], got -3$"):
        R.MotorSpec(**{**MOTOR, "rated_current_a": -3})
    with pytest.raises(ParameterError, match=r"MotorSpec.inductance_h must be finite, got nan"):
        R.MotorSpec(**{**MOTOR, "inductance_h": math.nan})
    with pytest.raises(ParameterError, match=r"MotorSpec.resistance_ohm must be given, got None"):
        R.MotorSpec(**{**MOTOR, "resistance_ohm": None})
    with pytest.raises(ParameterError, match=r"DaqSpec.ai_resolution_bits must be <= 32 "
                                             r"\[bit\], got 33"):
        R.DaqSpec(ai_resolution_bits=33)
    with pytest.raises(ParameterError, match=r"DriverSpec.microsteps = 4 is not one of "
                                             r"\[1, 2, 8, 16\] \(the TB6560"):
        R.DriverSpec(microsteps=4)
    # dataclasses.replace runs the checks again
    with pytest.raises(ParameterError, match=r"ScrewSpec.root_diameter_m = 0.03 is larger "
                                             r"than diameter_m = 0.02"):
        dataclasses.replace(R.ScrewSpec(**SCREW), root_diameter_m=0.03)
    with pytest.raises(ConfigError, match=r"\[screw\] root_diameter_m = 0.03 is larger"):
        parse_rig(_rig_text("screw", {"root_diameter_m": 0.03}))


def test_numbers_are_stored_as_the_fields_type():
    m = R.MotorSpec(**{**MOTOR, "steps_per_rev": 200.0, "rated_current_a": np.float64(3),
                       "resistance_ohm": 2})
    assert type(m.steps_per_rev) is int and m.steps_per_rev == 200
    assert type(m.rated_current_a) is float and type(m.resistance_ohm) is float
    assert m == R.MotorSpec(**{**MOTOR, "resistance_ohm": 2.0})
    assert repr(m) == repr(R.MotorSpec(**{**MOTOR, "resistance_ohm": 2.0}))
    assert type(R.DaqSpec(ai_resolution_bits=np.int64(12)).ai_resolution_bits) is int


def test_a_field_without_spec_field_is_refused():
    @dataclasses.dataclass(frozen=True)
    class Loose(R.DaqSpec):
        extra: float = 1.0

    with pytest.raises(ParameterError, match=r"Loose.extra is not declared with spec_field"):
        Loose()


def test_every_spec_key_is_in_the_docs_table():
    text = (ROOT / "docs/formats.md").read_text(encoding="utf-8")
    block = text.split("<!-- generated: rig-parameters (docs/generate.py) -->")[1]
    block = block.split("<!-- end generated: rig-parameters -->")[0]
    rows = re.findall(r"^\| `\[(\w+)\]` \| `(\w+)` \|", block, re.M)
    want = [(cls.section, f.name) for cls in R.SPECS.values() for f in dataclasses.fields(cls)]
    assert rows == want


def test_the_docs_rig_example_parses():
    text = (ROOT / "docs/formats.md").read_text(encoding="utf-8")
    example = text.split("### `rig.toml`")[1].split("```toml\n")[1].split("```")[0]
    rig = parse_rig(example)
    assert rig.motor.steps_per_rev == 200 and rig.screw.mounting == "fixed-supported"


# ------------------------------------------------------------------ the worked example
def _example_block(doc, name):
    blocks = re.findall(rf"<!-- rig parameter example: {name} -->\n```python\n(.*?)```",
                        doc, re.S)
    assert len(blocks) == 1
    return textwrap.indent(textwrap.dedent(blocks[0]), "    ")


def _worked_example():
    doc = (ROOT / "docs/architecture.md").read_text(encoding="utf-8")
    src = ("@dataclass(frozen=True)\nclass MotorWithTempco(MotorSpec):\n"
           + _example_block(doc, "MotorSpec"))
    ns = dict(vars(R))
    exec(compile(src, "docs/architecture.md", "exec"), ns)  # a test-local subclass only
    return ns["MotorWithTempco"], doc


def _worked_example_params(doc):
    # the field added to the motor's group of DriveParams: a test-local MotorParams with
    # it, and DriveParams made of that group
    src = ("@dataclass(frozen=True)\nclass MotorParamsWithTempco(MotorParams):\n"
           + _example_block(doc, "MotorParams")
           + "\n\n@dataclass(frozen=True)\n"
             "class ParamsWithTempco(DriveParams, MotorParamsWithTempco):\n    pass\n")
    ns = {"dataclass": dataclasses.dataclass, "DriveParams": drive_rig.DriveParams,
          "MotorParams": drive_rig.MotorParams}
    exec(compile(src, "docs/architecture.md", "exec"), ns)  # test-local subclasses only
    return ns["ParamsWithTempco"]


def test_the_worked_example_adds_a_rig_parameter_with_one_field(tmp_path):
    cls, doc = _worked_example()
    key = "phase_resistance_tempco_per_k"
    p = cls.parameters()[-1]
    assert (p.section, p.name, p.unit, p.required, p.default, p.ge) == (
        "motor", key, "1/K", False, None, 0.0)
    # the dataclass checks it
    assert getattr(cls(**MOTOR), key) is None
    assert getattr(cls(**MOTOR, **{key: 0.00393}), key) == 0.00393
    with pytest.raises(ParameterError,
                       match=rf"^MotorWithTempco.{key} must be >= 0 \[1/K\], got -1$"):
        cls(**MOTOR, **{key: -1})
    # the parser reads it (and refuses a bad value naming the key and the file)
    path = str(tmp_path / "rig.toml")
    assert getattr(manifests._parse_spec(path, cls, {**MOTOR, key: 0.00393}), key) == 0.00393
    with pytest.raises(ConfigError, match=rf"rig.toml: \[motor\] {key} must be >= 0 \[1/K\], "
                                          "got -1"):
        manifests._parse_spec(path, cls, {**MOTOR, key: -1})
    with pytest.raises(ConfigError, match=rf"\[motor\] {key} must be a number, got 'x'"):
        manifests._parse_spec(path, cls, {**MOTOR, key: "x"})
    with pytest.raises(ConfigError, match=r"\[motor\] has unknown key\(s\) \['tempco'\]"):
        manifests._parse_spec(path, cls, {**MOTOR, "tempco": 1.0})
    # the docs' table gets its row
    table = R.markdown_rig_parameters([cls])
    assert f"| `[motor]` | `{key}` | 1/K | - | >= 0 | temperature coefficient" in table
    # the messages the doc quotes are the ones raised
    flat = " ".join(doc.split())
    assert f"`[motor] {key} must be >= 0 [1/K], got -1`" in flat
    assert f"`MotorSpec.{key} must be >= 0 [1/K], got -1`" in flat
    # the simulator's steps it names exist
    for name in ("SPEC_FIELDS", "UNSIMULATED_SPEC_FIELDS"):
        assert name in doc and hasattr(drive_rig, name)
    assert "docs/generate.py" in doc and (ROOT / "docs/generate.py").is_file()


def test_the_worked_example_reaches_the_simulator_with_one_more_field():
    # the simulated parameter is the spec field (sim=) plus the DriveParams field: no row
    # written anywhere else
    cls, doc = _worked_example()
    params_cls = _worked_example_params(doc)
    key = "phase_resistance_tempco_per_k"
    rows = drive_rig.spec_fields(cls)
    assert (rows[-1].section, rows[-1].spec, rows[-1].param) == ("motor", key, key)
    assert rows[:-1] == drive_rig.spec_fields(R.MotorSpec)  # the others unchanged
    # the rig's value reaches the field exactly; left out, the field's default (0)
    thesis = manifests.thesis_rig()
    given = dataclasses.replace(thesis, motor=cls(**MOTOR, **{key: 0.00393}))
    assert getattr(params_cls.from_rig(given, "motor"), key) == 0.00393
    left_out = dataclasses.replace(thesis, motor=cls(**MOTOR))
    assert getattr(params_cls.from_rig(left_out, "motor"), key) == 0.0
    # the field sits with the motor's, and the rest are what the plain classes give
    names = [f.name for f in dataclasses.fields(params_cls)]
    assert names.index(key) == names.index("coulomb_smoothing_rad_s") + 1
    plain = drive_rig.DriveParams.from_rig(
        dataclasses.replace(thesis, motor=R.MotorSpec(**MOTOR)), "motor")
    got = params_cls.from_rig(given, "motor")
    assert all(getattr(got, f.name) == getattr(plain, f.name)
               for f in dataclasses.fields(drive_rig.DriveParams))
    # the docs table names the field and its value when left out
    table = R.markdown_rig_parameters([cls], sim_defaults={key: 0.0})
    assert f"| `[motor]` | `{key}` |" in table
    assert table.splitlines()[-1].endswith(f"| `{key}`; None: 0 |")
    # DriveParams without the field refuses the rig, naming the key and the fix
    with pytest.raises(ParameterError, match=rf"^rig parameter \[motor\] {key} sets "
                                             rf"DriveParams field '{key}', which "
                                             "DriveParams does not have") as err:
        drive_rig.DriveParams.from_rig(given, "motor")
    assert "MotorWithTempco" in err.value.hint


def test_spec_fields_metadata_is_the_table_of_the_simulator():
    # the rows the metadata gives, against the mapping written out (section, key ->
    # DriveParams field) as it stood in drive/rig.py before the metadata
    renamed = {("motor", "holding_torque_nm"): "torque_constant_nm_per_a",
               ("motor", "damping_nm_s_per_rad"): "motor_viscous_nm_s_per_rad",
               ("motor", "coulomb_friction_nm"): "motor_coulomb_nm",
               ("screw", "length_m"): "screw_length_m",
               ("screw", "diameter_m"): "screw_diameter_m",
               ("screw", "root_diameter_m"): "screw_root_diameter_m",
               ("screw", "coupling_torsional_stiffness_nm_per_rad"):
                   "coupling_stiffness_nm_per_rad",
               ("screw", "bearing_viscous_nm_s_per_rad"):
                   "screw_bearing_viscous_nm_s_per_rad"}
    unused = {("screw", "ball_circle_diameter_m")}
    want = {(s, k): renamed.get((s, k), k) for (s, k) in EXPECTED
            if s != "daq" and (s, k) not in unused}
    assert {(r.section, r.spec): r.param for r in drive_rig.SPEC_FIELDS} == want
    assert set(drive_rig.UNSIMULATED_SPEC_FIELDS) == unused
    assert {(r.section, r.spec) for r in drive_rig.SPEC_FIELDS if r.fallback} == {
        ("motor", "detent_torque_nm"), ("driver", "current_a"), ("screw", "root_diameter_m")}
    assert [(r.section, r.spec) for r in drive_rig.SPEC_FIELDS if r.convert] == [
        ("motor", "holding_torque_nm")]
    # the docs table's last column says the same, from the same metadata
    table = R.markdown_rig_parameters()
    assert ("| `[motor]` | `detent_torque_nm` |" in table
            and "| `detent_torque_nm`; None: 5 % of [motor] holding_torque_nm" in table)
    assert "not simulated: enters only the DN speed limit" in table


def _assumed(rig):
    """a rule with a docstring"""
    return 1.0


def test_spec_field_refuses_a_simulator_rule_it_cannot_apply_or_document():
    with pytest.raises(ParameterError, match=r"spec_field\(fallback=...\) needs sim="):
        R.spec_field("x", unit="1", default=None, fallback=_assumed)
    with pytest.raises(ParameterError, match=r"spec_field\(convert=...\) needs sim="):
        R.spec_field("x", unit="1", convert=_assumed)
    with pytest.raises(ParameterError, match=r"spec_field fallback=\S*<lambda> is not a "
                                             "function with a docstring"):
        R.spec_field("x", unit="1", default=None, sim="x", fallback=lambda rig: 1.0)
    with pytest.raises(ParameterError, match=r"spec_field convert=2.0 is not a function"):
        R.spec_field("x", unit="1", sim="x", convert=2.0)
    with pytest.raises(ParameterError, match=r"needs default=None, got 1.0"):
        R.spec_field("x", unit="1", default=1.0, sim="x", fallback=_assumed)
    with pytest.raises(ParameterError, match=r"spec_field\(sim='x'\) cannot also be "
                                             "unsimulated"):
        R.spec_field("x", unit="1", sim="x", unsimulated="a rating")
    # a documented rule is taken, and the docs show its docstring's first line
    f = R.spec_field("x", unit="1", default=None, sim="x", fallback=_assumed)
    assert f.metadata["fallback"] is _assumed and f.metadata["sim"] == "x"


def test_the_screw_bearing_damping_reaches_the_simulator():
    # C_BB (thesis eq. 3.3): without the key the simulator's assumed 5e-4 N m s/rad
    # (the DriveParams default, written out); with it, the rig's value, exactly
    key = "bearing_viscous_nm_s_per_rad"
    plain = parse_rig(_rig_text("screw", {}), "bench.toml")
    assert plain.screw.bearing_viscous_nm_s_per_rad is None
    assert drive_rig.DriveParams.from_rig(plain, "drive").screw_bearing_viscous_nm_s_per_rad \
        == 5e-4
    rig = parse_rig(_rig_text("screw", {key: 0.0117}), "bench.toml")
    assert drive_rig.DriveParams.from_rig(rig, "drive").screw_bearing_viscous_nm_s_per_rad \
        == 0.0117
    # zero is allowed (an undamped screw, the thesis's own assumption), negative is not
    zero = parse_rig(_rig_text("screw", {key: 0.0}), "bench.toml")
    assert drive_rig.DriveParams.from_rig(zero, "drive").screw_bearing_viscous_nm_s_per_rad \
        == 0.0
    with pytest.raises(ConfigError, match=rf"^bench.toml: \[screw\] {key} must be >= 0 "
                                          r"\[N m s/rad\], got -0.001"):
        parse_rig(_rig_text("screw", {key: -1e-3}), "bench.toml")
    with pytest.raises(ConfigError, match=rf"\[screw\] {key} must be a number, got 'high'"):
        parse_rig(_rig_text("screw", {key: "high"}), "bench.toml")
