"""Constants written once: every other module imports them from their one home."""

import ast
from pathlib import Path

import pytest

import vibelab
from vibelab import pipeline
from vibelab.drive import _kernel
from vibelab.identify import limits, next_runs
from vibelab.mechanics import stepper

PACKAGE = Path(vibelab.__file__).parent


def _code_constants(value):
    """``(file, line)`` of each literal ``value`` in vibelab's code (docstrings are not code)."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        docs = {id(n.body[0].value) for n in ast.walk(tree)
                if isinstance(n, ast.Module | ast.ClassDef | ast.FunctionDef
                              | ast.AsyncFunctionDef)
                and n.body and isinstance(n.body[0], ast.Expr)
                and isinstance(n.body[0].value, ast.Constant)}
        for node in ast.walk(tree):
            if (isinstance(node, ast.Constant) and id(node) not in docs
                    and type(node.value) is type(value) and node.value == value):
                found.append((path.relative_to(PACKAGE).as_posix(), node.lineno))
    return found


def test_the_next_runs_file_name_has_one_home():
    assert pipeline.NEXT_RUNS_FILE == next_runs.NEXT_RUNS_FILE == "next_runs.toml"
    assert [f for f, _ in _code_constants("next_runs.toml")] == ["identify/next_runs.py"]


def test_the_pole_pitch_of_a_two_phase_stepper_has_one_home():
    # four full steps per electrical cycle: the rotor's teeth, the simulator's pole slip
    # and the identification's pole pitch are the one constant of mechanics.stepper
    assert stepper.STEPS_PER_ELECTRICAL_CYCLE == 4
    assert _kernel.SLIP_STEPS == limits.POLE_PITCH_STEPS == stepper.STEPS_PER_ELECTRICAL_CYCLE
    assert stepper.rotor_teeth(200) == 50 and stepper.rotor_teeth(400) == 100
    for name in ("SLIP_STEPS", "_SLIP_STEPS", "POLE_SLIP_STEPS", "POLE_PITCH_STEPS"):
        for path in sorted(PACKAGE.rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if (isinstance(node, ast.Assign) and any(
                        isinstance(t, ast.Name) and t.id == name for t in node.targets)):
                    assert not isinstance(node.value, ast.Constant), (path, name)


@pytest.mark.parametrize("name", ["N_I"])
def test_dead_kernel_constants_are_gone(name):
    assert not hasattr(_kernel, name)


def test_the_control_signal_full_scale_has_one_home():
    from vibelab import experiments
    from vibelab.drive import _ppf_kernel, firmware
    from vibelab.identify import ppf

    assert experiments.CONTROL_FULL_SCALE == 32767  # 2^15 - 1, thesis Fig. 3-23
    assert firmware.U_MAX == ppf.FULL_SCALE == _ppf_kernel._U_MAX == 32767
    dz = next(p for p in experiments.get("ppf_tuning").parameters() if p.name == "dead_zone")
    assert dz.lt == 32767.0 and dz.range_text() == ">= 0, < 32767"
    assert [f for f, _ in _code_constants(32767)] == ["experiments.py"]
    assert _code_constants(32767.0) == []


def test_the_default_ramp_divisor_is_the_ppfs():
    from vibelab.drive import firmware
    from vibelab.identify import system

    assert system.DEFAULT_ALPHA_RATE == firmware.PpfConfig().alpha_rate == 25.0


def test_the_largest_dead_zone_is_derived_from_the_full_scale():
    # the largest dead zone the PPF takes is the full scale less one: no literal 32766
    assert _code_constants(32766) == [] and _code_constants(32766.0) == []


def test_the_compiled_loops_share_one_float_full_scale():
    # the compiled PPF step and the compiled closed loop read the same float constant
    from vibelab.drive import _closed_loop_kernel, _ppf_kernel

    assert not hasattr(_closed_loop_kernel, "U_LIMIT")
    assert _closed_loop_kernel._U_MAX is _ppf_kernel._U_MAX


def test_the_ppf_ramp_acceleration_has_one_home():
    # 2 K_PPF omega_max / (alpha_rate T_ramp) is PpfConfig.ramp_acceleration_rad_s2:
    # neither the PPF check nor the system summary writes the formula again
    from vibelab.twin import verify

    assert not hasattr(verify, "_accel")
    for module in ("twin/verify.py", "identify/system.py"):
        src = (PACKAGE / module).read_text(encoding="utf-8")
        assert "* cfg.ramp_period_s)" not in src and "* RAMP_PERIOD_S)" not in src, module


def test_the_ppf_defaults_have_one_home():
    """PpfConfig's defaults (fields and constructor), the experiments' PPF parameters and
    identification's default ramp divisor all read experiments.PPF_DEFAULTS."""
    import inspect

    from vibelab.drive.firmware import PpfConfig
    from vibelab.experiments import PPF_DEFAULTS, REGISTRY
    from vibelab.identify.system import DEFAULT_ALPHA_RATE

    cfg = PpfConfig()
    sig = inspect.signature(PpfConfig.__init__).parameters
    for name in ("omega_max_rad_s", "alpha_rate", "dead_zone", "k_ppf"):
        assert getattr(cfg, name) == PPF_DEFAULTS[name]
        if name != "k_ppf":  # None in the signature: the deprecated 'gain' may stand in
            assert sig[name].default == PPF_DEFAULTS[name]
        assert PpfConfig.__dataclass_fields__[name].default == PPF_DEFAULTS[name]
    assert DEFAULT_ALPHA_RATE == PPF_DEFAULTS["alpha_rate"]
    seen = 0
    for entry in REGISTRY.values():
        fields = entry.params.__dataclass_fields__
        for name, key in (("omega_max_rad_s", "omega_max_rad_s"), ("alpha_rate", "alpha_rate"),
                          ("dead_zone", "dead_zone"), ("ppf_gain", "k_ppf")):
            if name in fields:
                assert fields[name].default == PPF_DEFAULTS[key], (entry.name, name)
                seen += 1
    assert seen >= 4


def test_identification_reads_the_ppf_defaults_too():
    # the thesis's dead zone (500) and K_PPF (1) are PPF_DEFAULTS': the identification's
    # THESIS_DEAD_ZONE and the next runs' fallbacks for a PPF without them read it
    from vibelab.experiments import PPF_DEFAULTS
    from vibelab.identify import ppf

    assert ppf.THESIS_DEAD_ZONE == PPF_DEFAULTS["dead_zone"]
    assert [f for f, _ in _code_constants(500.0) if f.startswith("identify/")] == []
    grid = next_runs._ppf_grid("motor", {"ppf": {"omega_max_rad_s": 40.0,
                                                 "alpha_rate": 20.0}})
    assert grid and all(g["params"]["dead_zone"] == PPF_DEFAULTS["dead_zone"]
                        and g["params"]["ppf_gain"] == PPF_DEFAULTS["k_ppf"] for g in grid)
    assert '"ppf_gain": 1.0' not in (PACKAGE / "identify/next_runs.py").read_text()


def test_the_default_controller_has_one_home():
    """The P loop a PPF is checked with when no step response chose one (kp 5, 50 Hz) is
    drive.firmware.DEFAULT_CONTROLLER: the twin's motion suite, its controller reader and
    identification's dead zone all take it."""
    from vibelab.drive.firmware import DEFAULT_CONTROLLER, PpfConfig
    from vibelab.identify.system import _closed_loop_dead_zone
    from vibelab.twin import verify

    assert (DEFAULT_CONTROLLER.kind, DEFAULT_CONTROLLER.kp,
            DEFAULT_CONTROLLER.feedback_rate_hz) == ("p", 5.0, 50.0)
    suite = verify.motion_suite(PpfConfig(omega_max_rad_s=30.0))
    assert [m.controller for m in suite if m.closed_loop] == [DEFAULT_CONTROLLER]
    assert verify.controller_config(None) is DEFAULT_CONTROLLER
    assert verify.controller_config({"controller": "p"}) == DEFAULT_CONTROLLER
    got = _closed_loop_dead_zone(None, None, 30.0, None)
    assert "kp 5 at 50 Hz" in got["criterion"]
    assert got["counts"] == _closed_loop_dead_zone({"kp": 5.0}, None, 30.0, None)["counts"]
