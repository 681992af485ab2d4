"""Every public function documents every parameter in a numpydoc "Parameters" section.

Modelled on python-control's ``doc/test/docstrings_test.py``: for each name in a
module's ``__all__`` that is a function defined in vibelab, the parameters of
:func:`inspect.signature` are compared with the names the docstring's ``Parameters``
section lists (``name : type`` lines; ``a, b : type`` documents both; ``*args`` and
``**options`` by their starred or bare name).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

import vibelab

# private modules (a component starting with "_") state no public surface
MODULES = ["vibelab"] + [info.name for info in
                         pkgutil.walk_packages(vibelab.__path__, prefix="vibelab.")
                         if not any(part.startswith("_") for part in info.name.split("."))]

#: Functions not yet documented in full; shortened as they are fixed (the test below
#: fails when a listed function documents every parameter, so the list stays true).
UNDOCUMENTED = frozenset({
    "vibelab.commands.identify.register",
    "vibelab.commands.identify_run.register",
    "vibelab.commands.info.add_clock_arguments",
    "vibelab.commands.info.register",
    "vibelab.commands.levels.register",
    "vibelab.commands.modal.register",
    "vibelab.commands.report.register",
    "vibelab.commands.signal.register",
    "vibelab.drive.ballscrew.first_lateral_frequency",
    "vibelab.drive.driver.rest_electrical_angle",
    "vibelab.drive.experiments.daq_validation",
    "vibelab.drive.experiments.displacement_validation",
    "vibelab.drive.experiments.max_acceleration",
    "vibelab.drive.experiments.max_velocity",
    "vibelab.drive.experiments.ppf_tuning",
    "vibelab.drive.experiments.run_experiment",
    "vibelab.drive.experiments.single_step",
    "vibelab.drive.experiments.step_response",
    "vibelab.drive.experiments.velocity_validation",
    "vibelab.drive.experiments.vibration_sweep",
    "vibelab.drive.firmware.concatenate_trains",
    "vibelab.drive.firmware.ffc_constant_velocity",
    "vibelab.drive.firmware.ffc_ramp",
    "vibelab.drive.firmware.ffc_steps",
    "vibelab.drive.firmware.ppf_pulse_frequency",
    "vibelab.drive.sensors.recorded_channels",
    "vibelab.drive.sensors.sample_at",
    "vibelab.identify.motor.rotor_stiffness",
    "vibelab.identify.ppf.load_ppf",
    "vibelab.identify.ppf.ppf_header",
    "vibelab.identify.ppf.ppf_toml",
    "vibelab.identify.run.analyse_file",
    "vibelab.identify.run.run_properties",
    "vibelab.identify.step_response.controller_table",
    "vibelab.identify.validation.largest_clean_rate",
    "vibelab.io.core.file_format",
    "vibelab.io.core.read_all",
    "vibelab.io.csv.is_labview_text",
    "vibelab.io.csv.read_text",
    "vibelab.io.csv.text_clocks",
    "vibelab.io.csv.text_recording",
    "vibelab.io.csv.write_csv",
    "vibelab.io.manifests.load_rig",
    "vibelab.io.manifests.load_runs",
    "vibelab.io.manifests.parse_rig",
    "vibelab.io.manifests.parse_runs",
    "vibelab.io.manifests.rig_toml_text",
    "vibelab.io.manifests.toml_key",
    "vibelab.io.manifests.toml_value",
    "vibelab.io.tdms.iter_tdms",
    "vibelab.io.tdms.read_tdms_all",
    "vibelab.mechanics.beam.critical_speeds",
    "vibelab.mechanics.beam.whirl_amplitude",
    "vibelab.mechanics.screw.axial_frequencies",
    "vibelab.mechanics.screw.drive_chain_frequencies",
    "vibelab.mechanics.screw.lateral_modal_mass",
    "vibelab.mechanics.screw.permissible_axial_load",
    "vibelab.mechanics.screw.screw_mass",
    "vibelab.mechanics.screw.shaft_polar_moment",
    "vibelab.mechanics.stepper.motor_resonant_velocities",
    "vibelab.report.write_report",
})

_HEADER = re.compile(r"^\s*Parameters\s*\n\s*-{3,}\s*\n", re.M)
_SECTION_END = re.compile(r"^\s*([A-Z][A-Za-z ]+)\s*\n\s*-{3,}\s*$", re.M)


def documented(doc: str) -> set[str] | None:
    """The parameter names the Parameters section lists, or None without a section."""
    m = _HEADER.search(doc or "")
    if not m:
        return None
    body = doc[m.end():]
    end = _SECTION_END.search(body)
    body = body[: end.start()] if end else body
    lines = body.splitlines()
    indent = min((len(ln) - len(ln.lstrip()) for ln in lines if ln.strip()), default=0)
    names = set()
    for ln in lines:
        if not ln.strip() or len(ln) - len(ln.lstrip()) != indent:
            continue  # a description line
        head = ln.strip().split(" : ")[0].rstrip(":")
        for part in head.split(","):
            names.add(part.strip().lstrip("*"))
    return names


def _public_functions():
    seen = {}
    for name in MODULES:
        mod = importlib.import_module(name)
        for attr in getattr(mod, "__all__", ()):
            obj = getattr(mod, attr, None)
            if (inspect.isfunction(obj) and obj.__module__.startswith("vibelab")
                    and not any(p.startswith("_") for p in obj.__module__.split("."))):
                seen.setdefault(f"{obj.__module__}.{obj.__qualname__}", obj)
    return seen


FUNCTIONS = _public_functions()


def missing(func) -> list[str]:
    params = [p for p in inspect.signature(func).parameters if p not in ("self", "cls")]
    if not params:
        return []
    have = documented(inspect.getdoc(func) or "")
    if have is None:
        return ["(no Parameters section)"]
    return [p for p in params if p not in have]


def test_the_functions_are_found():
    # the walk must see the packages' public functions, or the check below is vacuous
    assert len(FUNCTIONS) > 100
    assert "vibelab.signal.butter_filter" in FUNCTIONS
    assert "vibelab.kinematics.velocity" in FUNCTIONS


def test_the_parser_reads_numpydoc():
    doc = """Summary.

    Parameters
    ----------
    x, y : float
        Two. [m]
    *args
        Rest.
    **options : dict
        More.
    flag : bool, optional

    Returns
    -------
    float
    """
    assert documented(doc) == {"x", "y", "args", "options", "flag"}
    assert documented("No section.") is None


@pytest.mark.parametrize("qualname", sorted(set(FUNCTIONS) - UNDOCUMENTED))
def test_every_parameter_is_documented(qualname):
    assert not missing(FUNCTIONS[qualname]), \
        f"{qualname}: undocumented {missing(FUNCTIONS[qualname])}"


@pytest.mark.parametrize("qualname", sorted(UNDOCUMENTED))
def test_listed_offenders_still_offend(qualname):
    assert qualname in FUNCTIONS and missing(FUNCTIONS[qualname]), \
        f"{qualname} is documented now: take it off UNDOCUMENTED"
