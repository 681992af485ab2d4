"""The experiment registry (vibelab/experiments.py): one entry per experiment, the rest
derived from it.

Three kinds of check: what other layers hold is derived from the registry (the names,
the defaults, the simulators, the analysers, the CLI's default system, the docs' tables);
the ranges the registry documents are the ones the simulator and the firmware's own
types refuse (an independent implementation of each bound); and the worked example of
docs/architecture.md, run as written in a fresh interpreter, adds an experiment that the
CLI simulates and identifies with no other file touched.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import inspect
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

import vibelab.experiments as X
from vibelab.errors import ParameterError

ROOT = Path(__file__).resolve().parents[1]


def _generate():
    spec = importlib.util.spec_from_file_location("docs_generate", ROOT / "docs/generate.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


# ------------------------------------------------------------------ derived from it
def test_the_vocabulary_and_the_defaults_are_the_registry():
    from vibelab.drive.experiments import COMMON_PARAMS, EXPERIMENT_PARAMS
    from vibelab.rig import EXPERIMENTS, SYSTEMS

    assert EXPERIMENTS == tuple(X.REGISTRY) == X.names()
    assert SYSTEMS is X.SYSTEMS
    assert len(EXPERIMENTS) == 9  # the nine procedures of thesis section 4.2
    for name, entry in X.REGISTRY.items():
        assert dict(EXPERIMENT_PARAMS[name]) == entry.defaults() == entry.params().to_dict()
    assert dict(COMMON_PARAMS) == {"daq_rate_hz": None}


def test_every_experiment_is_simulated_and_analysed_by_its_registered_function():
    import vibelab.drive.experiments as E
    from vibelab.identify.run import _analysers

    analysers = _analysers()
    assert list(E.EXPERIMENTS) == list(X.REGISTRY) == list(analysers)
    for name, entry in X.REGISTRY.items():
        sim = entry.role("simulate")
        assert E.EXPERIMENTS[name] is sim is getattr(E, name)
        assert name in E.__all__
        # the simulator's own default system is the registry's
        assert inspect.signature(sim).parameters["system"].default == entry.default_system
        assert analysers[name] is entry.role("analyse")
        assert set(entry.roles()) >= {"simulate", "analyse"}


def test_the_campaign_head_runs_the_registered_grids():
    from vibelab.drive import programme as P

    head = P._programme_head("drive", False)
    names = [n for n, _ in head]
    # each experiment's rows come from its programme role, in the head's order
    expected = [(n, p) for n in P._PROGRAMME_HEAD
                for p in X.get(n).role("programme")("drive", False)]
    assert head == expected
    assert names.count("displacement_validation") == 11 and "vibration_sweep" in names
    assert "vibration_sweep" not in [n for n, _ in P._programme_head("motor", False)]
    # every grid is valid for its experiment: the registry's ranges accept it
    for system in X.SYSTEMS:
        for reduced in (True, False):
            for name, params in P._programme(system, reduced):
                X.get(name).check(params)


def test_the_cli_default_system_is_the_registry_s():
    import argparse

    from vibelab.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    simulate = sub.choices["simulate"]
    flat = " ".join(simulate.format_help().split())
    drive_default = [n for n, e in X.REGISTRY.items() if e.default_system == "drive"]
    assert drive_default == ["vibration_sweep"]
    assert "(default: motor; drive for vibration_sweep)" in flat
    exp = next(a for a in simulate._actions if a.dest == "experiment")
    assert tuple(exp.choices) == (*X.REGISTRY, "campaign")


def test_a_run_without_a_system_is_analysed_as_its_experiment_s_default():
    import numpy as np

    from vibelab.identify import analyse_run
    from vibelab.recording import Recording

    # a vibration_sweep with no system property: the drive's (it was "motor" before)
    t = np.arange(2000) / 1000.0
    rec = Recording(np.column_stack([np.sin(2 * np.pi * 50 * t), 2.0 * t]), 1000.0,
                    ("accel_bearing_y", "motor_angle"), ("m/s^2", "rad"))
    out = analyse_run(rec, experiment="vibration_sweep", system=None,
                      params={"start_velocity_rad_s": 2.0, "end_velocity_rad_s": 2.0,
                              "velocity_step_rad_s": 2.0, "dwell_s": 1.0})
    assert out.system == "drive"
    given = analyse_run(rec, experiment="vibration_sweep", system="motor", params={})
    assert given.system == "motor"  # a system given wins


def test_the_docs_tables_are_generated_from_the_registry():
    gen = _generate()
    assert gen.stale() == [], "run .venv/bin/python docs/generate.py"
    table = gen.current(ROOT / "docs/experiments.md", "experiments")
    for name, entry in X.REGISTRY.items():
        assert f"| `{name}` | {entry.default_system} |" in table
    params = gen.current(ROOT / "docs/experiments.md", "experiment-parameters")
    for entry in X.REGISTRY.values():
        for p in entry.parameters():
            assert f"| `{entry.name}` | `{p.name}` | {p.unit} |" in params


# ------------------------------------------------------------------ the ranges
_UNIT_SUFFIX = {"_rad_s2": "rad/s^2", "_rad_s": "rad/s", "_rad": "rad", "_hz": "Hz", "_s": "s"}


def test_each_unit_is_in_the_field_name_when_it_has_one():
    for entry in X.REGISTRY.values():
        for p in entry.parameters():
            suffix = next((s for s in _UNIT_SUFFIX if p.name.endswith(s)), None)
            if suffix is not None:
                assert p.unit == _UNIT_SUFFIX[suffix], (entry.name, p.name)
            else:  # counts, gains and kinds: no SI unit of their own
                assert p.unit in ("1", "step", "1/count"), (entry.name, p.name)
            assert p.doc.strip(), (entry.name, p.name)


def _outside(p: X.Parameter) -> list:
    """Values just outside each bound (1e-9 relative: far above float rounding)."""
    out = []
    if p.gt is not None:
        out.append(p.gt)
    if p.ge is not None:
        out.append(p.ge - 1e-9 * max(1.0, abs(p.ge)))
    if p.lt is not None:
        out.append(p.lt)
    if p.le is not None:
        out.append(p.le + 1e-9 * max(1.0, abs(p.le)))
    if isinstance(p.default, int) and not isinstance(p.default, bool) and p.gt is not None:
        out.append(p.gt + 0.5)  # not a whole number
    return out


_BOUNDED = [(e.name, p) for e in X.REGISTRY.values() for p in e.parameters()
            if _outside(p) or p.choices]


@pytest.mark.parametrize("experiment, p", _BOUNDED,
                         ids=[f"{e}-{p.name}" for e, p in _BOUNDED])
def test_the_simulator_refuses_what_the_registry_documents(experiment, p):
    from vibelab.drive.experiments import run_experiment

    entry = X.get(experiment)
    values = [*_outside(p), *(["pid"] if p.choices else [])]
    for bad in values:
        with pytest.raises(ParameterError, match=rf"parameter {p.name} must be"):
            entry.params(**{p.name: bad})
        # refused before anything is simulated (microseconds)
        with pytest.raises(ParameterError, match=p.name):
            run_experiment(experiment, None, entry.default_system, {p.name: bad})
    # the bound itself is inside for >=/<=, and the default always is
    entry.params(**{p.name: p.default})
    if p.ge is not None:
        entry.params(**{p.name: type(p.default)(p.ge) if isinstance(p.default, int)
                        else p.ge})


@pytest.mark.parametrize("field, config_name",
                         [("omega_max_rad_s", "omega_max_rad_s"), ("alpha_rate", "alpha_rate"),
                          ("dead_zone", "dead_zone"), ("ppf_gain", "k_ppf")])
def test_the_ppf_ranges_are_the_firmware_s(field, config_name):
    """An independent implementation of the same bounds: the firmware's PpfConfig."""
    from vibelab.drive.firmware import PpfConfig

    for experiment in ("ppf_tuning", "step_response"):
        p = next(q for q in X.get(experiment).parameters() if q.name == field)
        for bad in _outside(p):
            with pytest.raises(ParameterError, match=config_name):
                PpfConfig(**{config_name: bad})
        PpfConfig(**{config_name: p.default})
        if p.ge is not None:
            PpfConfig(**{config_name: p.ge})


def test_the_controller_ranges_are_the_firmware_s():
    from vibelab.drive.firmware import ControllerConfig

    entry = X.get("step_response")
    by_name = {p.name: p for p in entry.parameters()}
    assert by_name["controller"].choices == ("p", "pd")
    with pytest.raises(ParameterError, match="'p' or 'pd'"):
        ControllerConfig(kind="pid")
    for name in ("kp", "kd", "feedback_rate_hz"):
        for bad in _outside(by_name[name]):
            kind = "pd" if name == "kd" else "p"
            with pytest.raises(ParameterError, match=name):
                ControllerConfig(kind=kind, **{name: bad})


@pytest.mark.parametrize("value, match", [
    (None, r"parameter hold_s must be a number > 0, got None"),
    ("fast", r"parameter hold_s must be a number, got 'fast'"),
    (math.inf, r"parameter hold_s must be finite"),
    (math.nan, r"parameter hold_s must be finite"),
    (0.0, r"parameter hold_s must be > 0, got 0.0"),
])
def test_a_parameter_value_is_refused_naming_it(value, match):
    with pytest.raises(ParameterError, match=match):
        X.PpfTuningParams(hold_s=value)


def test_the_bound_messages():
    p = X.Parameter("x_s", 1.0, "s", "a time", le=2.0)
    with pytest.raises(ParameterError, match=r"parameter x_s must be <= 2, got 3"):
        p.check(3.0)
    with pytest.raises(ParameterError, match=r"parameter duration_s must be at least 0.5 s"):
        X.SingleStepParams(duration_s=0.2)
    with pytest.raises(ParameterError, match=r"parameter steps must be a whole number"):
        X.DisplacementValidationParams(steps=2.5)
    with pytest.raises(ParameterError, match=r"parameter dead_zone must be below 32767"):
        X.PpfTuningParams(dead_zone=32767.0)
    with pytest.raises(ParameterError, match=r"parameter controller must be 'p' or 'pd'"):
        X.StepResponseParams(controller="pid")
    assert X.Parameter("u", "a", "1", "text", choices=("a",))._need() == "'a'"
    assert X.COMMON_PARAMETERS[0].range_text() == "> 0"
    X.COMMON_PARAMETERS[0].check(None)  # daq_rate_hz None: the rig's rate


def test_the_params_are_frozen_and_tab_completable():
    p = X.get("max_velocity").params(ramp_rate_rad_s2=5.0)
    assert p.ramp_rate_rad_s2 == 5.0 and p.start_velocity_rad_s == 30.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.ramp_rate_rad_s2 = 1.0
    assert [f.name for f in dataclasses.fields(p)] == list(X.get("max_velocity").defaults())


# ------------------------------------------------------------------ refusals
@dataclasses.dataclass(frozen=True)
class _Good(X.ExperimentParams):
    speed_rad_s: float = X.param(1.0, "a speed", unit="rad/s", gt=0.0)


def test_a_bad_entry_is_refused():
    with pytest.raises(ParameterError, match="'max_velocity' is already defined"):
        X.define("max_velocity", _Good, section="-", summary="-", concludes="-")
    # vibelab.rig read the names on import: a later entry would be missing from them
    with pytest.raises(ParameterError, match="defined after the experiment names were read"):
        X.define("late_one", _Good, section="-", summary="-", concludes="-")
    with pytest.raises(ParameterError, match="must be a lower-case identifier"):
        X.Experiment("Bad Name", _Good, "motor", "-", "-", "-")
    with pytest.raises(ParameterError, match="default_system of 'x' must be one of"):
        X.Experiment("x", _Good, "bench", "-", "-", "-")

    class NotADataclass(X.ExperimentParams):  # no @dataclass: its attributes no fields
        a_s: float = X.param(1.0, "a", unit="s")

    @dataclasses.dataclass(frozen=True)
    class NotDerived:
        a_s: float = X.param(1.0, "a", unit="s")

    for cls in (NotADataclass, NotDerived, dict):
        with pytest.raises(ParameterError, match="must be a frozen dataclass"):
            X.Experiment("x", cls, "motor", "-", "-", "-")

    @dataclasses.dataclass(frozen=True)
    class Plain(X.ExperimentParams):
        a_s: float = 1.0

    with pytest.raises(ParameterError, match="a_s is not declared with param"):
        X.Experiment("x", Plain, "motor", "-", "-", "-")

    @dataclasses.dataclass(frozen=True)
    class Common(X.ExperimentParams):
        daq_rate_hz: float = X.param(1.0, "a rate", unit="Hz")

    with pytest.raises(ParameterError, match="daq_rate_hz is a parameter of every"):
        X.Experiment("x", Common, "motor", "-", "-", "-")

    @dataclasses.dataclass(frozen=True)
    class BadDefault(X.ExperimentParams):
        a_s: float = X.param(-1.0, "a", unit="s", gt=0.0)

    with pytest.raises(ParameterError, match="parameter a_s must be > 0, got -1.0"):
        X.Experiment("x", BadDefault, "motor", "-", "-", "-")


def test_a_bad_registration_is_refused():
    with pytest.raises(ParameterError, match="unknown experiment 'nope'"):
        X.register("nope", role="simulate")
    with pytest.raises(ParameterError, match="unknown role 'plot'"):
        X.register("max_velocity", role="plot")
    with pytest.raises(ParameterError, match="unknown role 'plot'"):
        X.role_table("plot")

    def another(*a, **k):
        return None

    with pytest.raises(ParameterError, match="'max_velocity' already has a simulate"):
        X.register("max_velocity", role="simulate")(another)
    with pytest.raises(ParameterError, match="no programme registered for experiment "
                                             "'ppf_tuning'"):
        X.get("ppf_tuning").role("programme")
    with pytest.raises(ParameterError, match="unknown experiment 'nope'.*experiments are"):
        X.get("nope")
    # the same function again (a module reloaded) is not a second one
    fn = X.get("max_velocity").role("simulate")
    assert X.register("max_velocity", role="simulate")(fn) is fn


# ------------------------------------------------------------------ the worked example
_WORKED = r'''
import contextlib, importlib, io, json, re, sys
from pathlib import Path

root, out = Path(sys.argv[1]), Path(sys.argv[2])
doc = (root / "docs/architecture.md").read_text(encoding="utf-8")
blocks = re.findall(r"<!-- worked example: (\S+) -->\n```python\n(.*?)```", doc, re.S)
for rel, code in blocks:  # each block in the namespace of the module it names
    exec(compile(code, rel, "exec"), vars(importlib.import_module(rel[:-3].replace("/", "."))))

import vibelab.drive.experiments as E
import vibelab.rig
from vibelab import experiments
from vibelab.cli import main
from vibelab.io.manifests import load_runs

res = {"blocks": [b[0] for b in blocks], "names": list(vibelab.rig.EXPERIMENTS),
       "params": dict(E.EXPERIMENT_PARAMS["round_trip"]),
       "table": "round_trip" in experiments.markdown_parameters()}
(out / "runs.toml").write_text('[[runs]]\nfile = "rt_5.tdms"\nexperiment = "round_trip"\n'
                               'system = "motor"\n[runs.params]\nsteps = 50\n')
for v in (5.0, 60.0):
    f = out / f"rt_{v:g}.tdms"
    assert main(["simulate", "round_trip", "--no-noise", "--seed", "1", "--out", str(f),
                 "--param", f"velocity_rad_s={v}"]) == 0
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["identify-run", str(f), "--json"]) == 0
    res[f"{v:g}"] = json.loads(buf.getvalue())["result"]
res["manifest"] = [r.experiment for r in load_runs(out / "runs.toml").runs]
from vibelab import identify
a = identify.analyse_file(out / "rt_5.tdms")
res["result_type"] = [type(a.result).__name__, a.result.kept_step, list(a.result)]
print(json.dumps(res))
'''


def test_the_worked_example_adds_an_experiment_in_three_blocks(tmp_path):
    script = tmp_path / "worked.py"
    script.write_text(_WORKED, encoding="utf-8")
    proc = subprocess.run([sys.executable, str(script), str(ROOT), str(tmp_path)],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    assert res["blocks"] == ["vibelab/experiments.py", "vibelab/drive/experiments.py",
                             "vibelab/identify/validation.py"]
    # derived without another file touched: the vocabulary, the defaults, the docs'
    # table, the manifest's check, the CLI's choices (simulate ran) and the analyser
    assert res["names"][-1] == "round_trip"
    assert res["params"] == {"steps": 50, "velocity_rad_s": 5.0, "pause_s": 0.2}
    assert res["table"] and res["manifest"] == ["round_trip"]
    # the physics, against the thesis: a jump from rest to 5 rad/s keeps step (50 steps
    # out and back within half a step; the encoder resolves 1/12 of one), and one to
    # 60 rad/s, twice the largest jump from rest of Table 5-2 (30 rad/s), loses at least
    # a pole pitch (4 full steps) on the way out
    slow, fast = res["5"], res["60"]
    # the typed result declared beside the analyser: attributes and the same keys
    assert res["result_type"] == ["RoundTripResult", slow["kept_step"], list(slow)]
    assert slow["kept_step"] and abs(slow["out_error_steps"]) < 0.5
    assert abs(slow["return_error_steps"]) < 0.5
    assert not fast["kept_step"] and fast["out_error_steps"] <= -4.0


def test_range_text_one_home_for_experiments_and_rig_keys():
    """Experiment parameters and rig.toml keys word their ranges with one function;
    expected texts written out by hand from the bounds."""
    from vibelab.experiments import range_text
    from vibelab.rig import SPECS

    assert range_text() == "any"
    assert range_text(gt=0) == "> 0"
    assert range_text(ge=0, lt=32767) == ">= 0, < 32767"
    assert range_text(ge=-0.5, le=0.5) == ">= -0.5, <= 0.5"
    assert range_text(choices=("p", "pd"), gt=0) == "p, pd"
    assert range_text(choices=(1, 2, 8, 16)) == "1, 2, 8, 16"
    for cls in SPECS.values():
        for p in cls.parameters():
            assert p.range_text() == range_text(p.choices, p.gt, p.ge, p.lt, p.le)
