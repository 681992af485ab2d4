"""Typed results of the identification: attributes, a read-only mapping, short displays.

Each experiment's analyser returns its numbers as the :class:`RunResult` subclass
declared beside it. Checked: every analysed experiment has one; the example
campaign's runs of each experiment come back typed, with the keys the analyser wrote
(in its order) and values equal as attributes and as items; a key the type lacks is
refused (no silent drift between an analyser and its type); the displays are a table
with units and no arrays.
"""

from __future__ import annotations

import dataclasses
import json
import pickle

import numpy as np
import pytest

import vibelab.io as vio
from vibelab import identify
from vibelab._json import json_safe
from vibelab.errors import ParameterError
from vibelab.experiments import role_table
from vibelab.identify import RunAnalysis, RunResult, result_type, result_types
from vibelab.identify._base import unit_of

CAMPAIGN = "data/example-campaign"


@pytest.fixture(scope="module")
def one_of_each():
    """The first run of each experiment of the example campaign, analysed."""
    rig = vio.load_rig(f"{CAMPAIGN}/rig.toml")
    out = {}
    for r in vio.load_runs(CAMPAIGN):
        if r.experiment not in out:
            out[r.experiment] = identify.analyse_file(r.path, experiment=r.experiment,
                                                      system=r.system,
                                                      params=dict(r.params), rig=rig)
    return out


def test_every_analysed_experiment_declares_its_result_type():
    types = result_types()
    assert set(role_table("analyse")) <= set(types)
    for name, cls in types.items():
        assert issubclass(cls, RunResult) and cls is not RunResult and cls.experiment == name
        assert dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen
        assert cls.fields() and all(f.default is None for f in dataclasses.fields(cls))
        assert result_type(name) is cls


def test_the_campaign_runs_come_back_typed_with_the_analysers_keys(one_of_each):
    assert set(one_of_each) == set(role_table("analyse"))  # the campaign has each one
    for name, a in one_of_each.items():
        res = a.result
        assert type(res) is result_type(name)
        assert set(res) <= set(type(res).fields())
        # attributes and items are the same values; an undeclared name is no attribute
        for key in res:
            v = getattr(res, key)
            assert v is res[key] or (isinstance(v, float) and np.isnan(v))
        # to_dict's result is the mapping, JSON-safe, in the analyser's key order
        assert list(a.to_dict()["result"]) == list(res) == list(res.to_dict())
        assert a.to_dict()["result"] == json_safe(dict(res))
        json.dumps(a.to_dict(), allow_nan=False)
    mv = one_of_each["max_velocity"].result
    assert mv.stalled is True and mv.stall_velocity_rad_s == mv["stall_velocity_rad_s"]
    # 5 % margin (thesis 5.2.1): the practical maximum is 0.95 x the stall velocity
    assert mv.practical_max_velocity_rad_s == pytest.approx(0.95 * mv.stall_velocity_rad_s)


def test_a_key_the_type_lacks_is_refused(one_of_each):
    a = one_of_each["max_velocity"]
    with pytest.raises(ParameterError, match=r"MaxVelocityResult has no field 'new_key_s'"):
        RunAnalysis(a.experiment, a.system, {**a.result, "new_key_s": 1.0}, file=a.file)
    with pytest.raises(ParameterError, match=r"a result must be a mapping"):
        result_type("max_velocity").from_mapping([("stalled", True)])


def test_a_key_the_analyser_did_not_write_reads_none_and_is_no_key():
    cls = result_type("max_velocity")
    r = cls.from_mapping({"stalled": False, "margin": 0.05})
    assert r.stall_velocity_rad_s is None and "stall_velocity_rad_s" not in r
    assert list(r) == ["stalled", "margin"] and len(r) == 2
    with pytest.raises(KeyError):
        r["stall_velocity_rad_s"]
    assert r == {"stalled": False, "margin": 0.05} and r != {"stalled": True, "margin": 0.05}
    # the order is the analyser's, not the fields'
    assert list(cls.from_mapping({"margin": 0.05, "stalled": False})) == ["margin", "stalled"]
    # built directly, every field is a key
    assert list(cls(stalled=True)) == list(cls.fields())


def test_results_are_frozen_and_pickle(one_of_each):
    r = one_of_each["max_acceleration"].result
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.survived = not r.survived
    back = pickle.loads(pickle.dumps(r))
    assert type(back) is type(r) and list(back) == list(r) and back == r


def test_the_generic_holder_takes_any_keys():
    r = RunResult.from_mapping({"b_s": 2.0, "a": "x"})
    assert r.b_s == 2.0 and r["a"] == "x" and list(r) == ["b_s", "a"]
    with pytest.raises(AttributeError, match="no attribute 'c'"):
        r.c  # noqa: B018
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.a = "y"
    a = RunAnalysis("not_an_experiment", "motor", {"x_hz": 1.0})
    assert type(a.result) is RunResult and a.result.x_hz == 1.0


def test_declaring_a_type_twice_or_a_private_field_is_refused():
    with pytest.raises(ParameterError, match=r"'max_velocity' already has a result type"):
        type("Other", (RunResult,), {"__annotations__": {"x": "float"}},
             experiment="max_velocity")
    with pytest.raises(ParameterError, match=r"cannot start with an underscore"):
        type("Bad", (RunResult,), {"__annotations__": {"_x": "float"}})
    with pytest.raises(ParameterError, match=r"Bad.items: .* name of a mapping method"):
        type("Bad", (RunResult,), {"__annotations__": {"items": "list"}})


@pytest.mark.parametrize(("name", "unit"), [
    ("stall_velocity_rad_s", "rad/s"), ("ramp_rate_rad_s2", "rad/s^2"),
    ("stall_time_s", "s"), ("natural_frequency_hz", "Hz"), ("overshoot_percent", "%"),
    ("error_steps", "step"), ("setpoint_rad", "rad"), ("rotor_inertia_kg_m2", "kg m^2"),
    ("viscous_damping_nm_s_per_rad", "N m s/rad"), ("damping_ratio", ""), ("stalled", "")])
def test_the_unit_is_read_off_the_name(name, unit):
    assert unit_of(name) == unit


def test_the_displays_are_a_short_table_with_units_and_no_arrays(one_of_each):
    for a in one_of_each.values():
        text, page = repr(a.result), a.result._repr_html_()
        assert len(text.splitlines()) == len(a.result) + 2  # title, heading, one row each
        assert "<table>" in page and "<th>unit</th>" in page
        assert len(text) < 3000 and "array(" not in text
        assert repr(a).startswith(f"RunAnalysis of {a.experiment} ({a.system})")
    vs = one_of_each["vibration_sweep"].result
    assert f"{len(vs.modes)} values" in repr(vs) or len(vs.modes) <= 4
    text = repr(one_of_each["max_velocity"].result)
    assert "stall_velocity_rad_s" in text and "rad/s^2" in text


# --------------------------------------------------------------------------- per system
@pytest.fixture(scope="module")
def motor_summary():
    rig = vio.load_rig(f"{CAMPAIGN}/rig.toml")
    dicts = [identify.analyse_file(r.path, experiment=r.experiment, system=r.system,
                                   params=dict(r.params), rig=rig).to_dict()
             for r in vio.load_runs(CAMPAIGN) if r.system == "motor"]
    return dicts, identify.summarise_system("motor", dicts, rig=rig)


def test_the_system_summary_reads_as_attributes(motor_summary):
    from vibelab.identify.step_response import best_controller, controller_table
    from vibelab.identify.system import BestController, DeadZone, SystemLimits

    dicts, s = motor_summary
    assert isinstance(s.limits, SystemLimits) and s.limits is s.values
    assert isinstance(s.best_controller, BestController)
    assert isinstance(s.dead_zone, DeadZone)
    doc = s.to_dict()
    # the attributes are the dict's values; the dict's keys keep their order
    assert list(doc)[:-1] == list(s.limits) and list(doc)[-1] == "ppf"
    for key in ("stall_velocity_rad_s", "practical_max_velocity_rad_s", "acceleration_rad_s2"):
        assert getattr(s.limits, key) == doc[key]
    # independent of the summary: the best controller recomputed from the run dicts
    assert s.best_controller.to_dict() == doc["best_controller"] == best_controller(dicts)
    # ... and it is the stable row with the shortest settling time of the table
    rows = [r for r in controller_table(dicts).to_dict("records") if r["stable"] is True
            and r["stability"] == "stable" and abs(r["steady_state_error_steps"]) <= 1
            and (r["overshoot_saturation_corrected_percent"] or 0) <= 5.0]
    assert s.best_controller.settling_time_s == min(r["settling_time_s"] for r in rows)
    assert s.dead_zone.counts == doc["dead_zone"]["counts"] == s.ppf.dead_zone
    assert s.dead_zone.kp == s.best_controller.kp
    json.dumps(doc, allow_nan=False)


def test_the_system_summary_display_is_short(motor_summary):
    _, s = motor_summary
    text = repr(s)
    assert text.startswith("SystemSummary of motor (runs ") and "omega_max" in text
    assert len(text) < 4000 and "array(" not in text and "stall_velocity_rad_s" in text
    assert "<table>" in s._repr_html_()
    assert repr(s.best_controller).startswith("BestController")


def test_a_system_key_the_type_lacks_is_refused(motor_summary):
    from vibelab.identify.system import SystemLimits, SystemSummary

    _, s = motor_summary
    with pytest.raises(ParameterError, match=r"SystemLimits has no field 'new_limit_rad_s'"):
        SystemSummary("motor", {**s.limits, "new_limit_rad_s": 1.0}, s.ppf)
    assert SystemLimits.from_mapping(dict(s.limits)) == s.limits


def test_the_python_doc_example_runs(monkeypatch):
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    doc = (root / "docs/python.md").read_text(encoding="utf-8")
    (code,) = re.findall(r"<!-- example: typed results -->\n```python\n(.*?)```", doc, re.S)
    assert len(code.strip().splitlines()) <= 12  # a ten-line notebook example
    monkeypatch.chdir(root)
    ns: dict = {}
    exec(compile(code, "docs/python.md", "exec"), ns)
    assert ns["v"] == ns["mv"].result["stall_velocity_rad_s"] and ns["t"] > 0
    s = ns["summary"]
    # thesis 5.2.1: practical maximum = 95 % of the (lowest) stall velocity
    assert s.limits.practical_max_velocity_rad_s == pytest.approx(
        0.95 * s.limits.stall_velocity_rad_s)
    assert s.best_controller.kp == s.to_dict()["best_controller"]["kp"]


@pytest.mark.parametrize("experiment, key, typed", [
    ("single_step", "natural_frequency_hz", "SingleStepResult"),
    ("step_response", "peak_time_s", "StepResponseResult"),
    ("vibration_sweep", "modes", "VibrationSweepResult"),
])
def test_a_result_is_typed_whatever_was_imported_before(experiment, key, typed):
    # a fresh interpreter that imported only vibelab.identify (not the analysers' modules
    # that declare the types): RunAnalysis still turns the dict into the declared type,
    # and still refuses a key that type lacks
    import subprocess
    import sys

    code = (
        "from vibelab.identify import RunAnalysis\n"
        "from vibelab.errors import ParameterError\n"
        f"a = RunAnalysis({experiment!r}, 'motor', {{{key!r}: 1.0}})\n"
        "print(type(a.result).__name__)\n"
        "try:\n"
        f"    RunAnalysis({experiment!r}, 'motor', {{'not_a_key_s': 1.0}})\n"
        "    print('accepted')\n"
        "except ParameterError:\n"
        "    print('refused')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == [typed, "refused"]
