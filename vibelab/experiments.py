"""The experiment registry: each experiment of the programme once, and who handles it.

An experiment is one entry of :data:`REGISTRY` (name -> :class:`Experiment`): its name,
a frozen dataclass of its parameters (SI, the unit in each field's name, defaults,
ranges and what each one means: what ``vibelab simulate --param KEY=VALUE`` and a
``runs.toml``'s ``[runs.params]`` map onto), its default system and a line each on
what it does and what identification concludes from it. The layers above register
their part against the name (:func:`register`):

* ``role="simulate"`` in :mod:`vibelab.drive.experiments`: the procedure on the
  simulated rig, ``f(rig, system, options, *, seed, **params) -> SimulatedRun``;
* ``role="analyse"`` in :mod:`vibelab.identify`: what a run concludes,
  ``f(recordings, *, system, params, rig, path) -> RunAnalysis``;
* ``role="programme"`` in :mod:`vibelab.drive.programme`: the grid the thesis's campaign
  runs it over, ``f(system, reduced) -> list of params dicts``.

Everything else is derived from the registry: the vocabulary ``vibelab.rig.EXPERIMENTS``,
``vibelab.drive.EXPERIMENT_PARAMS``, the simulators by name
(``vibelab.drive.experiments.EXPERIMENTS``), identification's analysers, the default
system of ``vibelab simulate`` and the tables of ``docs/experiments.md``
(``tests/test_experiment_registry.py`` checks they agree). ``docs/architecture.md``
shows how a new experiment is added.

The module is a foundation: it imports only :mod:`vibelab.errors`, so the command
line's parser and the rig model read the names without importing the simulator.

References
----------
J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a Stepper Motor
with Feedback*, MSc thesis, University of Guelph, 2014: procedures section 4.2,
results Tables 5-1 to 5-9.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, NamedTuple

from .errors import ParameterError

__all__ = [
    "SYSTEMS",
    "ROLES",
    "Parameter",
    "ExperimentParams",
    "Experiment",
    "REGISTRY",
    "COMMON_PARAMETERS",
    "param",
    "define",
    "register",
    "names",
    "get",
    "role_table",
    "markdown_experiments",
    "markdown_parameters",
    "DaqValidationParams",
    "DisplacementValidationParams",
    "VelocityValidationParams",
    "MaxVelocityParams",
    "MaxAccelerationParams",
    "VibrationSweepParams",
    "SingleStepParams",
    "PpfTuningParams",
    "StepResponseParams",
    "CONTROL_FULL_SCALE",
    "PPF_DEFAULTS",
    "range_text",
]

#: Full scale of the 16-bit signed control signal the PPF reads over I2C (thesis
#: Fig. 3-23): ``u`` in ``[-32767, 32767]``. Its one home, the lowest layer that needs
#: it (the PPF's ``dead_zone`` range below); the firmware model and its compiled loop
#: (:mod:`vibelab.drive`) import it. [1]
CONTROL_FULL_SCALE = 32767

#: The PPF's settings when none are given (thesis section 3.3, the campaign's Table 5-4
#: centre): full-scale velocity [rad/s], ramp updates from 0 to full scale, dead zone
#: of the control signal, gain K_PPF. Their one home: the experiments' parameters and
#: :class:`vibelab.drive.firmware.PpfConfig` both default to them.
PPF_DEFAULTS = MappingProxyType({"omega_max_rad_s": 50.0, "alpha_rate": 25.0,
                                 "dead_zone": 500.0, "k_ppf": 1.0})

#: The systems an experiment runs on: the motor alone (the thesis's "PMSM" runs) or the
#: motor with coupling, ball screw and carriage.
SYSTEMS = ("motor", "drive")

#: What the layers register against an experiment (:func:`register`).
ROLES = ("simulate", "analyse", "programme")


def range_text(choices=(), gt=None, ge=None, lt=None, le=None) -> str:
    """A parameter's or rig key's allowed values in words (``> 0``, ``p, pd``; ``any``).

    Parameters
    ----------
    choices : sequence, optional
        The allowed values (empty: any); when given, they are the text.
    gt, ge, lt, le : float or None, optional
        The bounds ``>``, ``>=``, ``<``, ``<=`` (None: none). [the quantity's unit]

    Returns
    -------
    str
        The choices joined by ``,``, else the bounds joined by ``,`` (e.g. ``>= 0, <
        32767``), else ``any``.
    """
    if choices:
        return ", ".join(str(c) for c in choices)
    parts = [f"{op} {bound:g}" for op, bound in ((">", gt), (">=", ge), ("<", lt), ("<=", le))
             if bound is not None]
    return ", ".join(parts) or "any"


class Parameter(NamedTuple):
    """One parameter of an experiment, as its dataclass field declares it.

    ``gt``/``ge``/``lt``/``le`` are the bounds (None: none), ``choices`` the allowed
    texts of a text parameter (empty: any), ``hint`` why a bound is there (the error's
    hint).
    """

    name: str
    default: Any
    unit: str
    doc: str
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple = ()
    hint: str | None = None

    def range_text(self) -> str:
        """The range in words for the tables (``> 0``, ``>= 1``, ``p, pd``; ``any``).

        Returns
        -------
        str
            The bounds joined by ``,`` (e.g. ``>= 0, < 32767``), or ``any``.
        """
        return range_text(self.choices, self.gt, self.ge, self.lt, self.le)

    def _need(self) -> str:
        if self.choices:
            *head, last = [repr(c) for c in self.choices]
            return f"{', '.join(head)} or {last}" if head else last
        if isinstance(self.default, str):
            return "a text"
        return "a number" + ("" if self.range_text() == "any" else f" {self.range_text()}")

    def check(self, value, *, path=None) -> None:
        """Refuse a value outside the range (None only where the default is None).

        Parameters
        ----------
        value : float or str or None
            The value. [the parameter's unit]
        path : str, optional
            The file the value came from, for the message.

        Raises
        ------
        ParameterError
            A value not a finite number (a number parameter), out of its bounds, or
            not one of the choices; the message names the parameter.
        """
        if value is None:
            if self.default is None:
                return  # "not given": the default applies
            raise ParameterError(f"parameter {self.name} must be {self._need()}, got None",
                                 path=path)
        if self.choices:
            if value not in self.choices:
                raise ParameterError(
                    f"parameter {self.name} must be {self._need()}, got {value!r}", path=path)
            return
        if isinstance(self.default, str):
            return
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"parameter {self.name} must be a number, got {value!r}",
                                 path=path) from None
        if not math.isfinite(v):
            raise ParameterError(f"parameter {self.name} must be finite, got {value!r}",
                                 path=path)
        if isinstance(self.default, int) and not v.is_integer():
            raise ParameterError(
                f"parameter {self.name} must be a whole number, got {value!r}", path=path)
        if self.gt is not None and not v > self.gt:
            raise ParameterError(f"parameter {self.name} must be > {self.gt:g}, got {value!r}",
                                 path=path, hint=self.hint)
        if self.ge is not None and not v >= self.ge:
            need = ">= 0" if self.ge == 0 else f"at least {self.ge:g}"
            unit = "" if self.unit in ("1", "") or self.ge == 0 else f" {self.unit}"
            raise ParameterError(f"parameter {self.name} must be {need}{unit}, got {value!r}",
                                 path=path, hint=self.hint)
        if self.lt is not None and not v < self.lt:
            raise ParameterError(
                f"parameter {self.name} must be below {self.lt:g}, got {value!r}", path=path,
                hint=self.hint)
        if self.le is not None and not v <= self.le:
            raise ParameterError(
                f"parameter {self.name} must be <= {self.le:g}, got {value!r}", path=path,
                hint=self.hint)


def param(default, doc: str, *, unit: str, gt: float | None = None,
          ge: float | None = None, lt: float | None = None, le: float | None = None,
          choices: tuple = (), hint: str | None = None):
    """A field of an experiment's parameters dataclass: default, unit, range and meaning.

    Parameters
    ----------
    default : float or int or str
        The default value (an ``int`` default makes the parameter a whole number).
        [unit]
    doc : str
        What the parameter is, one sentence (the tables of the docs show it).
    unit : str
        The SI unit (``"1"`` dimensionless, ``"step"`` full steps, ``"1/count"``).
    gt, ge, lt, le : float, optional
        Bounds: greater than, at least, less than, at most. [unit]
    choices : tuple of str
        The allowed values of a text parameter.
    hint : str, optional
        Why the bounds are there: the hint of the error a value out of them gives.

    Returns
    -------
    dataclasses.Field
        The field, with the unit, bounds and doc in its metadata.
    """
    meta = {"unit": unit, "doc": doc, "gt": gt, "ge": ge, "lt": lt, "le": le,
            "choices": tuple(choices), "hint": hint}
    return dataclasses.field(default=default, metadata=MappingProxyType(meta))


def _parameter(f: dataclasses.Field) -> Parameter:
    m = f.metadata
    if "unit" not in m:
        raise ParameterError(f"parameter field {f.name} is not declared with param()",
                             hint="declare it as name: float = param(default, doc, unit=...)")
    return Parameter(f.name, f.default, m["unit"], m["doc"], m["gt"], m["ge"], m["lt"],
                     m["le"], m["choices"], m["hint"])


@dataclass(frozen=True)
class ExperimentParams:
    """Base of the experiments' parameters dataclasses: checks each field's range.

    A subclass is a frozen dataclass whose fields are declared with :func:`param`;
    making one refuses a value out of range (``MaxVelocityParams(ramp_rate_rad_s2=-1)``
    raises :class:`~vibelab.errors.ParameterError`).
    """

    def __post_init__(self):
        for p in self.parameters():
            p.check(getattr(self, p.name))

    @classmethod
    def parameters(cls) -> tuple[Parameter, ...]:
        """The parameters, in field order.

        Returns
        -------
        tuple of Parameter
            Name, default, unit, doc and bounds of each field.
        """
        return tuple(_parameter(f) for f in dataclasses.fields(cls))

    def to_dict(self) -> dict:
        """The values by name (what ``params`` of a run holds).

        Returns
        -------
        dict
            ``{field name: value}``.
        """
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


#: Parameters every experiment takes besides its own (None: the rig's ``[daq] rate_hz``).
COMMON_PARAMETERS = (Parameter(
    "daq_rate_hz", None, "Hz",
    "sample rate of the DAQ (default: the rig's [daq] rate_hz; at most 500 kS/s over "
    "the rig's accelerometer channels, the NI USB-6341's aggregate)", gt=0.0),)


@dataclass(frozen=True)
class Experiment:
    """One experiment: its name, parameters, default system and what it is for.

    Attributes
    ----------
    name : str
        The name (``runs.toml``'s ``experiment``, ``vibelab simulate NAME``).
    params : type
        Its parameters, a frozen :class:`ExperimentParams` dataclass.
    default_system : str
        ``"motor"`` or ``"drive"``: the system ``vibelab simulate`` and identification
        assume when none is given.
    section : str
        Where the thesis describes it (Cloutier 2014).
    summary : str
        What the run does, one line.
    concludes : str
        What identification makes of it, one line.
    """

    name: str
    params: type
    default_system: str
    section: str
    summary: str
    concludes: str

    def __post_init__(self):
        if not (isinstance(self.name, str) and self.name.isidentifier()
                and self.name.islower()):
            raise ParameterError(f"experiment name {self.name!r} must be a lower-case "
                                 "identifier", hint="e.g. 'max_velocity'")
        # the dataclass decorator of the class itself (a subclass left undecorated
        # inherits the base's flags but makes its attributes no fields)
        if not (isinstance(self.params, type) and issubclass(self.params, ExperimentParams)
                and "__dataclass_params__" in vars(self.params)
                and self.params.__dataclass_params__.frozen):
            raise ParameterError(f"the parameters of {self.name!r} must be a frozen "
                                 "dataclass derived from ExperimentParams",
                                 hint="@dataclass(frozen=True) class P(ExperimentParams)")
        if self.default_system not in SYSTEMS:
            raise ParameterError(f"default_system of {self.name!r} must be one of "
                                 f"{list(SYSTEMS)}, got {self.default_system!r}")
        common = {p.name for p in COMMON_PARAMETERS}
        for p in self.params.parameters():  # a bad field is refused when it is defined
            if p.name in common:
                raise ParameterError(f"{p.name} is a parameter of every experiment",
                                     hint=f"leave it out of {self.params.__name__}")
            p.check(p.default)

    def parameters(self) -> tuple[Parameter, ...]:
        """Its own parameters (:data:`COMMON_PARAMETERS` not included).

        Returns
        -------
        tuple of Parameter
            In field order.
        """
        return self.params.parameters()

    def defaults(self) -> dict:
        """Its own parameters' defaults.

        Returns
        -------
        dict
            ``{name: default}``, a fresh dict.
        """
        return {p.name: p.default for p in self.parameters()}

    def check(self, values: Mapping, *, path=None) -> None:
        """Refuse a value out of its parameter's range (names it does not know pass).

        Parameters
        ----------
        values : mapping
            Parameters by name (its own and the common ones).
        path : str, optional
            The file they came from, for the message.

        Raises
        ------
        ParameterError
            The first value out of range, in field order.
        """
        for p in (*self.parameters(), *COMMON_PARAMETERS):
            if p.name in values:
                p.check(values[p.name], path=path)

    def role(self, role: str) -> Callable:
        """The function registered for ``role`` (:func:`register`).

        Parameters
        ----------
        role : str
            One of :data:`ROLES`.

        Returns
        -------
        callable
            The simulator, analyser or programme grid.

        Raises
        ------
        ParameterError
            An unknown role, or none registered for this experiment.
        """
        table = role_table(role)
        if self.name not in table:
            raise ParameterError(f"no {role} registered for experiment {self.name!r}",
                                 hint=f"experiments with one: {sorted(table)}")
        return table[self.name]

    def roles(self) -> tuple[str, ...]:
        """The roles registered for it so far, in :data:`ROLES` order.

        Returns
        -------
        tuple of str
            E.g. ``("simulate", "analyse", "programme")``.
        """
        return tuple(r for r in ROLES if self.name in _ROLES[r])


_ENTRIES: dict[str, Experiment] = {}
_ROLES: dict[str, dict[str, Callable]] = {r: {} for r in ROLES}
_FROZEN = [False]

#: Every experiment by name, in programme order (read-only; :func:`define` adds).
REGISTRY: Mapping[str, Experiment] = MappingProxyType(_ENTRIES)


def define(name: str, params: type, *, default_system: str = "motor", section: str,
           summary: str, concludes: str) -> Experiment:
    """Add an experiment to :data:`REGISTRY` (in this module, before anything reads it).

    Parameters
    ----------
    name : str
        A lower-case identifier, new.
    params : type
        Its parameters: a frozen dataclass derived from :class:`ExperimentParams` whose
        fields are :func:`param` s.
    default_system : {"motor", "drive"}
        The system assumed when none is given.
    section : str
        Where the thesis (or another source) describes the procedure.
    summary, concludes : str
        What the run does, and what identification concludes from it (one line each).

    Returns
    -------
    Experiment
        The entry.

    Raises
    ------
    ParameterError
        A name already defined, a bad entry (:class:`Experiment`), or a definition after
        the vocabularies were derived (:func:`names` was called: ``vibelab.rig`` was
        imported), which they would not see.
    """
    if name in _ENTRIES:
        raise ParameterError(f"experiment {name!r} is already defined",
                             hint="choose a new name")
    if _FROZEN[0]:
        raise ParameterError(
            f"experiment {name!r} is defined after the experiment names were read "
            "(vibelab.rig.EXPERIMENTS)",
            hint="define it in vibelab/experiments.py, next to the others")
    entry = Experiment(name, params, default_system, section, summary, concludes)
    _ENTRIES[name] = entry
    return entry


def register(name: str, *, role: str) -> Callable[[Callable], Callable]:
    """Decorator: register a function as ``role`` of experiment ``name``.

    Parameters
    ----------
    name : str
        A defined experiment (:data:`REGISTRY`).
    role : str
        One of :data:`ROLES`.

    Returns
    -------
    callable
        The decorator; it returns the function unchanged.

    Raises
    ------
    ParameterError
        An unknown experiment or role, or a second, different function for the same
        experiment and role.
    """
    get(name)
    table = _table(role)

    def decorate(fn: Callable) -> Callable:
        old = table.get(name)
        if old is not None and (old.__module__, old.__qualname__) != (fn.__module__,
                                                                      fn.__qualname__):
            raise ParameterError(
                f"experiment {name!r} already has a {role}: "
                f"{old.__module__}.{old.__qualname__}", hint="register one per role")
        table[name] = fn  # the same function again (a module reloaded) replaces it
        return fn

    return decorate


def names() -> tuple[str, ...]:
    """The experiments' names, in programme order (the vocabulary ``rig.EXPERIMENTS``).

    After this call no experiment can be defined (:func:`define`), so what was derived
    from the names stays complete.

    Returns
    -------
    tuple of str
        The names of :data:`REGISTRY`.
    """
    _FROZEN[0] = True
    return tuple(_ENTRIES)


def get(name: str, *, path=None) -> Experiment:
    """The entry of an experiment.

    Parameters
    ----------
    name : str
        The experiment's name.
    path : str, optional
        The file that named it, for the message.

    Returns
    -------
    Experiment
        Its entry.

    Raises
    ------
    ParameterError
        An unknown name (the message lists the experiments).
    """
    try:
        return _ENTRIES[name]
    except (KeyError, TypeError):
        raise ParameterError(f"unknown experiment {name!r}", path=path,
                             hint=f"experiments are {list(_ENTRIES)}") from None


def _table(role: str) -> dict[str, Callable]:
    if role not in _ROLES:
        raise ParameterError(f"unknown role {role!r}", hint=f"roles are {list(ROLES)}")
    return _ROLES[role]


class _RoleTable(Mapping):
    """A live, read-only view: experiment name -> the function of one role."""

    def __init__(self, role: str):
        self._role = role
        self._fns = _table(role)

    def __getitem__(self, name: str) -> Callable:
        return self._fns[name]

    def __iter__(self) -> Iterator[str]:
        # programme order, whatever order the layers registered in
        return iter([n for n in _ENTRIES if n in self._fns])

    def __len__(self) -> int:
        return len(self._fns)

    def __repr__(self) -> str:
        return f"role_table({self._role!r}): {list(self)}"


def role_table(role: str) -> Mapping[str, Callable]:
    """The functions of one role by experiment name (a live, read-only view).

    Parameters
    ----------
    role : str
        One of :data:`ROLES`.

    Returns
    -------
    Mapping of str to callable
        The experiments that have one (so far: a layer's registrations appear when it
        is imported), in programme order.

    Raises
    ------
    ParameterError
        An unknown role.
    """
    return _RoleTable(role)


# --------------------------------------------------------------------- the tables
def _cell(text) -> str:
    return str(text).replace("|", "\\|")


def _value(v) -> str:
    if v is None:
        return "rig"
    if isinstance(v, str):
        return f'"{v}"'
    return f"{v:g}" if isinstance(v, float) else str(v)


def markdown_experiments() -> str:
    """The table of the experiments (name, default system, parameters, what it gives).

    Returns
    -------
    str
        A Markdown table, one row per experiment of :data:`REGISTRY`.
    """
    rows = ["| experiment | default system | thesis | what it does | parameters | "
            "identification concludes |", "|---|---|---|---|---|---|"]
    for e in _ENTRIES.values():
        ps = ", ".join(f"`{p.name}`" for p in e.parameters())
        rows.append(f"| `{e.name}` | {e.default_system} | {_cell(e.section)} | "
                    f"{_cell(e.summary)} | {ps} | {_cell(e.concludes)} |")
    return "\n".join(rows) + "\n"


def markdown_parameters() -> str:
    """The table of every experiment's parameters (unit, default, range, meaning).

    Returns
    -------
    str
        A Markdown table, one row per parameter, grouped by experiment, then the
        parameters every experiment takes.
    """
    rows = ["| experiment | parameter | unit | default | range | meaning |",
            "|---|---|---|---|---|---|"]
    for e in _ENTRIES.values():
        for p in e.parameters():
            rows.append(f"| `{e.name}` | `{p.name}` | {p.unit} | {_value(p.default)} | "
                        f"{_cell(p.range_text())} | {_cell(p.doc)} |")
    for p in COMMON_PARAMETERS:
        rows.append(f"| every one | `{p.name}` | {p.unit} | {_value(p.default)} | "
                    f"{_cell(p.range_text())} | {_cell(p.doc)} |")
    return "\n".join(rows) + "\n"


# --------------------------------------------------------------- the nine experiments
@dataclass(frozen=True)
class DaqValidationParams(ExperimentParams):
    """``daq_validation``: one full step every ``step_interval_s``, logged at a rate."""

    step_interval_s: float = param(0.5, "time between the full steps", unit="s", gt=0.0)
    duration_s: float = param(2.5, "length of the record", unit="s", gt=0.0)
    throughput_limit_hz: float = param(
        500.0, "simulated logger: above this rate it loses samples evenly and the file "
        "runs fast (0: no limit)", unit="Hz", ge=0.0)


@dataclass(frozen=True)
class DisplacementValidationParams(ExperimentParams):
    """``displacement_validation``: ``steps`` full steps at ``velocity_rad_s``."""

    steps: int = param(200, "full steps of the move (200: one revolution)", unit="step",
                       gt=0.0)
    velocity_rad_s: float = param(1.0, "velocity of the move (the thesis ranged 1 to 60)",
                                  unit="rad/s", gt=0.0)
    settle_s: float = param(0.5, "recorded after the move", unit="s", ge=0.0)


@dataclass(frozen=True)
class VelocityValidationParams(ExperimentParams):
    """``velocity_validation``: a ramp to a constant FFC set-point, then a hold."""

    velocity_rad_s: float = param(20.0, "the set-point (the thesis used 0 to 40)",
                                  unit="rad/s", gt=0.0)
    ramp_rate_rad_s2: float = param(200.0, "ramp from rest to the set-point (a jump above "
                                    "~30 rad/s would stall)", unit="rad/s^2", gt=0.0)
    hold_s: float = param(1.0, "hold at the set-point; the record ends at speed", unit="s",
                          gt=0.0)


@dataclass(frozen=True)
class MaxVelocityParams(ExperimentParams):
    """``max_velocity``: an approach, then a slow ramp until the rotor stalls."""

    start_velocity_rad_s: float = param(30.0, "where the slow ramp starts (reached from "
                                        "rest at approach_rate_rad_s2)", unit="rad/s",
                                        ge=0.0)
    end_velocity_rad_s: float = param(100.0, "where the ramp ends (above the start), then "
                                      "the pulses stop", unit="rad/s", gt=0.0)
    ramp_rate_rad_s2: float = param(2.5, "the slow ramp (2.5: the thesis's 30 -> 100 rad/s "
                                    "in about 30 s)", unit="rad/s^2", gt=0.0)
    approach_rate_rad_s2: float = param(100.0, "from rest to the start velocity",
                                        unit="rad/s^2", gt=0.0)


@dataclass(frozen=True)
class MaxAccelerationParams(ExperimentParams):
    """``max_acceleration``: a jump in one step from an initial to a target velocity."""

    initial_velocity_rad_s: float = param(0.0, "velocity before the jump", unit="rad/s",
                                          ge=0.0)
    target_velocity_rad_s: float = param(30.0, "velocity after the jump (one step)",
                                         unit="rad/s", gt=0.0)
    approach_rate_rad_s2: float = param(100.0, "ramp from rest to the initial velocity",
                                        unit="rad/s^2", gt=0.0)
    hold_initial_s: float = param(0.3, "hold at the initial velocity before the jump",
                                  unit="s", ge=0.0)
    hold_target_s: float = param(0.3, "hold at the target; the record ends at speed",
                                 unit="s", gt=0.0)


@dataclass(frozen=True)
class VibrationSweepParams(ExperimentParams):
    """``vibration_sweep``: constant-velocity plateaus across a velocity range."""

    start_velocity_rad_s: float = param(2.0, "first plateau", unit="rad/s", gt=0.0)
    end_velocity_rad_s: float = param(50.0, "last plateau (not below the first)",
                                      unit="rad/s", gt=0.0)
    velocity_step_rad_s: float = param(2.0, "between the plateaus", unit="rad/s", gt=0.0)
    dwell_s: float = param(0.5, "hold of each plateau", unit="s", gt=0.0)
    ramp_rate_rad_s2: float = param(100.0, "ramps joining the plateaus", unit="rad/s^2",
                                    gt=0.0)


@dataclass(frozen=True)
class SingleStepParams(ExperimentParams):
    """``single_step``: one full step from rest and the rotor's ring-down."""

    duration_s: float = param(0.5, "recorded after the step (at least 0.5 s: the rotor's "
                              "settling)", unit="s", gt=0.0, ge=0.5,
                              hint="the rotor needs about half a second to settle after a "
                                   "step")
    step_time_s: float = param(0.02, "when the step is issued", unit="s", ge=0.0)


def _ppf_fields():
    """The PPF's settings (:class:`vibelab.drive.firmware.PpfConfig`'s ranges)."""
    return {
        "omega_max_rad_s": param(PPF_DEFAULTS["omega_max_rad_s"], "PPF full-scale velocity",
                                 unit="rad/s", gt=0.0),
        "alpha_rate": param(PPF_DEFAULTS["alpha_rate"], "PPF ramp updates from 0 to full "
                            "scale", unit="1", ge=1.0),
        "dead_zone": param(PPF_DEFAULTS["dead_zone"], "PPF dead zone of the control signal",
                           unit="1", ge=0.0, lt=float(CONTROL_FULL_SCALE)),
        "ppf_gain": param(PPF_DEFAULTS["k_ppf"], "PPF gain K_PPF", unit="1", gt=0.0),
    }


@dataclass(frozen=True)
class PpfTuningParams(ExperimentParams):
    """``ppf_tuning``: the MIPPF's +u, then -u, then 0 through the PPF."""

    omega_max_rad_s: float = _ppf_fields()["omega_max_rad_s"]
    alpha_rate: float = _ppf_fields()["alpha_rate"]
    dead_zone: float = _ppf_fields()["dead_zone"]
    ppf_gain: float = _ppf_fields()["ppf_gain"]
    control_signal: float = param(30000.0, "the MIPPF's control signal, held +u then -u "
                                  "(full scale 32767)", unit="1", gt=0.0)
    hold_s: float = param(1.0, "hold of each sign (then 0 for 0.5 s)", unit="s", gt=0.0)


@dataclass(frozen=True)
class StepResponseParams(ExperimentParams):
    """``step_response``: a position step under P or PD feedback through the PPF."""

    controller: str = param("p", "controller kind", unit="1", choices=("p", "pd"))
    kp: float = param(5.0, "proportional gain (the thesis: 0 to 10)", unit="1/count",
                      ge=0.0)
    kd: float = param(0.0, "derivative gain (0 for a P controller)", unit="1/count", ge=0.0)
    feedback_rate_hz: float = param(50.0, "how often the controller reads the encoder",
                                    unit="Hz", gt=0.0)
    setpoint_rad: float = param(20.0, "the step of the motor angle", unit="rad")
    duration_s: float = param(2.0, "length of the record", unit="s", gt=0.0)
    omega_max_rad_s: float = _ppf_fields()["omega_max_rad_s"]
    alpha_rate: float = _ppf_fields()["alpha_rate"]
    dead_zone: float = _ppf_fields()["dead_zone"]
    ppf_gain: float = _ppf_fields()["ppf_gain"]


define("daq_validation", DaqValidationParams, section="4.2.1, 5.1.1",
       summary="one full step every step_interval_s, recorded at daq_rate_hz",
       concludes="timing error per rate, the largest clean rate")
define("displacement_validation", DisplacementValidationParams, section="4.2.1",
       summary="N full steps at a velocity",
       concludes="displacement error; perfect / fails bands against velocity")
define("velocity_validation", VelocityValidationParams, section="4.2.1, Table 5-1",
       summary="a constant FFC set-point, held",
       concludes="measured against commanded velocity, the shortfall's polynomial and R^2")
define("max_velocity", MaxVelocityParams, section="4.2.2, Fig. 5-8",
       summary="a slow ramp until the rotor stalls",
       concludes="stall velocity, practical maximum (5 % margin)")
define("max_acceleration", MaxAccelerationParams, section="4.2.2, Tables 5-2/5-3",
       summary="a jump in one step from an initial velocity",
       concludes="survived or stalled; the max jump per initial velocity, its curve")
define("vibration_sweep", VibrationSweepParams, default_system="drive", section="4.2",
       summary="constant-velocity plateaus across a range",
       concludes="vibration level against velocity, resonances, bands to avoid")
define("single_step", SingleStepParams, section="Figs. 3-21, 5-10",
       summary="one full step from rest, and the ring-down",
       concludes="rotor natural frequency and damping, inertia and friction")
define("ppf_tuning", PpfTuningParams, section="4.2.3, Tables 5-4/5-5",
       summary="the MIPPF's +u then -u through the PPF",
       concludes="measured maximum velocity and acceleration under the PPF, K_PPF")
define("step_response", StepResponseParams, section="4.2.3, Tables 5-6 to 5-9",
       summary="a position step under P or PD feedback through the PPF",
       concludes="time to peak, settling time, overshoot, stable")
