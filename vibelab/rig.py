"""The rig model: motor, driver, screw, DAQ, channel map and a campaign's runs, in SI.

Frozen dataclasses with no file format (:mod:`vibelab.io.manifests` reads and writes
them as ``rig.toml`` and ``runs.toml``), and the vocabularies every layer shares:
:data:`MOUNTINGS` (from :mod:`vibelab.mechanics.beam`), :data:`MICROSTEPS`,
:data:`SYSTEMS`, :data:`EXPERIMENTS` and :data:`CHANNEL_KINDS`.

Channel kinds and their conversion to SI (:meth:`ChannelSpec.scale`):

``encoder``
    counts -> rad: ``angle = counts * 2 pi / counts_per_rev`` (a 600 PPR encoder
    decoded X4 has ``counts_per_rev = 2400``, thesis Table 4-5). A channel the file
    already gives as an angle (DAQmx angular encoder in degrees) is converted by unit.
``accelerometer``
    V -> m/s^2: ``a = v / sensitivity_v_per_g * 9.80665`` (Dytran 3225F1: 9.77 mV/g,
    thesis Table 4-4). A channel already in an acceleration unit is converted by unit.
``direct``
    the value is in ``unit`` (any unit :func:`vibelab.units.normalize_unit` knows,
    converted to SI: ``rpm`` -> rad/s, ``mm`` -> m ...).

``holding_torque_nm`` is the datasheet holding torque **with two phases energised
at rated current** (the usual NEMA datasheet convention). The motor constant follows
as ``K_m = T_H / (sqrt(2) * I_rated)`` (:func:`vibelab.mechanics.stepper.torque_constant`).

References
----------
.. [1] J. Cloutier, MSc thesis, University of Guelph, 2014, Tables 4-3 to 4-5.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np

from ._hints import near_hint
from .errors import ChannelError, ConfigError, ParameterError
from .experiments import SYSTEMS as _SYSTEMS
from .experiments import names as _experiment_names
from .experiments import range_text as _range_text
from .mechanics.beam import MOUNTINGS
from .mechanics.materials import (
    STEEL_DENSITY_KG_M3,
    STEEL_SHEAR_MODULUS_PA,
    STEEL_YOUNGS_MODULUS_PA,
)
from .mechanics.screw import kinematic_coupling
from .mechanics.stepper import rotor_teeth, step_angle, torque_constant
from .recording import Recording
from .units import STANDARD_GRAVITY, normalize_unit

__all__ = [
    "MOUNTINGS",
    "EXPERIMENTS",
    "SYSTEMS",
    "CHANNEL_KINDS",
    "MICROSTEPS",
    "StepperGeometry",
    "RigParameter",
    "spec_field",
    "SPECS",
    "markdown_rig_parameters",
    "MotorSpec",
    "DriverSpec",
    "ScrewSpec",
    "DaqSpec",
    "ChannelSpec",
    "ChannelMapping",
    "Rig",
    "RunSpec",
    "Campaign",
]

#: The experiments' names, in programme order (thesis section 4.2): derived from the
#: registry (:data:`vibelab.experiments.REGISTRY`), where each is defined once.
EXPERIMENTS = _experiment_names()

#: The systems: the motor alone, or the motor with the ball screw (one home:
#: :data:`vibelab.experiments.SYSTEMS`).
SYSTEMS = _SYSTEMS


CHANNEL_KINDS = ("encoder", "accelerometer", "direct")


MICROSTEPS = (1, 2, 8, 16)


class StepperGeometry:
    """What follows from a two-phase stepper's ``steps_per_rev`` alone.

    A mixin for the classes that hold ``steps_per_rev`` (:class:`MotorSpec`, the
    simulator's :class:`vibelab.drive.DriveParams`), so each derived value is defined
    once; the formulas are :mod:`vibelab.mechanics.stepper`'s.
    """

    __slots__ = ()
    steps_per_rev: int  #: full steps per revolution (200 for a 1.8 deg motor)

    @property
    def rotor_teeth(self) -> int:
        """Rotor teeth ``N_r = steps_per_rev / 4`` (50 for 200 steps/rev). [1]"""
        return rotor_teeth(self.steps_per_rev)

    @property
    def step_angle_rad(self) -> float:
        """Full-step angle ``2 pi / steps_per_rev``. [rad]"""
        return step_angle(self.steps_per_rev)


# --------------------------------------------------------------- rig parameters
class RigParameter(NamedTuple):
    """One key of ``rig.toml``, as its spec dataclass field declares it (:func:`spec_field`).

    ``kind`` is ``"int"``, ``"float"`` or ``"str"`` (from the field's annotation),
    ``required`` whether the key must be given, ``default`` the value when it is not
    (None: what ``none`` says applies), ``gt``/``ge``/``lt``/``le`` the bounds (None:
    none), ``choices`` the allowed values (empty: any), ``hint`` why they are there.
    ``sim`` is the simulator's field the value sets (None: not simulated, and
    ``unsimulated`` says why), ``fallback(rig)`` its value when the key is None and
    ``convert(spec)`` the value when it is computed from the spec (:func:`spec_field`).
    """

    section: str
    name: str
    kind: str
    required: bool
    default: Any
    unit: str
    doc: str
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple = ()
    hint: str | None = None
    sim: str | None = None
    fallback: Callable | None = None
    convert: Callable | None = None
    unsimulated: str | None = None

    def simulator_text(self, defaults: Mapping | None = None) -> str:
        """What the simulator makes of the key, in words (the docs table's last column).

        Parameters
        ----------
        defaults : mapping, optional
            Simulator field -> its default (``DriveParams``' own), to name the value a
            key left out gives; None (default): said as "its default".

        Returns
        -------
        str
            ``not simulated: <why>``; or the simulator field, ``= <conversion>`` if the
            value is computed, and ``; None: <fallback>`` for a key that may be None;
            ``-`` for a key the simulator neither uses nor explains.
        """
        if self.sim is None:
            return f"not simulated: {self.unsimulated}" if self.unsimulated else "-"
        text = f"`{self.sim}`"
        if self.convert is not None:
            text += f" = {_rule_text(self.convert)}"
        if not self.required and self.default is None:
            if self.fallback is not None:
                text += f"; None: {_rule_text(self.fallback)}"
            elif defaults is not None and defaults.get(self.sim) is not None:
                text += f"; None: {defaults[self.sim]:g}"
            else:
                text += "; None: its default"
        return text

    def range_text(self) -> str:
        """The allowed values in words (``> 0``, ``>= -0.5, <= 0.5``, ``1, 2, 8, 16``; ``any``).

        Returns
        -------
        str
            The choices, or the bounds joined by ``,``, or ``any``.
        """
        return _range_text(self.choices, self.gt, self.ge, self.lt, self.le)

    def _unit(self) -> str:
        return "" if self.unit in ("", "1") else f" [{self.unit}]"

    def check(self, value, where: str | None = None):
        """The value, refused when it is not of the key's type or out of its range.

        Parameters
        ----------
        value : int or float or str or None
            The value, as given (a TOML value or a Python one). [the key's unit]
        where : str, optional
            How the message names the key (``"[motor] resistance_ohm"``); None
            (default): ``section.name``.

        Returns
        -------
        int or float or str or None
            The value as stored: a whole number as ``int`` for an ``int`` key, a number
            as ``float`` for a ``float`` key; None where the key may be left out and
            has no default.

        Raises
        ------
        ParameterError
            Naming the key, the bound and its unit: a value of another type (a bool
            is not a number), not finite, not whole for an ``int`` key, out of its
            bounds or not one of its choices; None for a key that must have a value.
        """
        where = where or f"{self.section}.{self.name}"
        given = value
        if value is None:
            if not self.required and self.default is None:
                return None
            raise ParameterError(f"{where} must be given, got None",
                                 hint=f"give {self.name} a value{self._unit()}")
        if self.kind == "str":
            if not isinstance(value, str):
                raise ParameterError(f"{where} must be a string, got {value!r}")
        else:
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ParameterError(f"{where} must be a number, got {value!r}")
            v = float(value)
            if not math.isfinite(v):
                raise ParameterError(f"{where} must be finite, got {value!r}")
            if self.kind == "int":
                if not v.is_integer():
                    raise ParameterError(f"{where} must be a whole number, got {value!r}")
                value = int(v)
            else:
                value = v
        if self.choices:
            if value not in self.choices:
                raise ParameterError(f"{where} = {given!r} is not one of {list(self.choices)}",
                                     hint=self.hint)
            return value
        if self.kind == "str":
            return value
        for op, bound, ok in ((">", self.gt, lambda b: value > b),
                              (">=", self.ge, lambda b: value >= b),
                              ("<", self.lt, lambda b: value < b),
                              ("<=", self.le, lambda b: value <= b)):
            if bound is not None and not ok(bound):
                raise ParameterError(f"{where} must be {op} {bound:g}{self._unit()}, "
                                     f"got {given!r}", hint=self.hint)
        return value


def spec_field(doc: str, *, unit: str, default=dataclasses.MISSING,
               gt: float | None = None, ge: float | None = None, lt: float | None = None,
               le: float | None = None, choices: tuple = (), hint: str | None = None,
               sim: str | None = None, fallback: Callable | None = None,
               convert: Callable | None = None, unsimulated: str | None = None):
    """A field of a rig spec dataclass: its unit, range, default and meaning, once.

    The spec's ``__post_init__`` checks the value against them, the ``rig.toml``
    parser (:mod:`vibelab.io.manifests`) reads the key with them and the rig.toml
    table of ``docs/formats.md`` is written from them (``docs/generate.py``).

    Parameters
    ----------
    doc : str
        What the key is, one sentence; for a key that may be left out with no default,
        what applies then (``"None: 0, an ideal motor"``).
    unit : str
        The SI unit (``"1"`` dimensionless, ``""`` for a text).
    default : int or float or str or None, optional
        The value when the key is not given; left out: the key is required. [unit]
    gt, ge, lt, le : float, optional
        Bounds: greater than, at least, less than, at most. [unit]
    choices : tuple
        The allowed values (texts, or whole numbers for an ``int`` key).
    hint : str, optional
        Why the bounds are there: the hint of the error a value out of them gives.
    sim : str, optional
        The field of the simulator's parameters (:class:`vibelab.drive.DriveParams`) the
        value sets; None (default): the simulator does not use it (say why in
        ``unsimulated``).
    fallback : callable, optional
        ``fallback(rig)``: the simulator's value when the key is None, a rule of the
        rig (its docstring's first line says which, for the docs). None (default): the
        simulator's field keeps its own documented default. Needs ``sim`` and
        ``default=None``.
    convert : callable, optional
        ``convert(spec)``: the simulator's value when it is not the key's own (the motor
        constant from the holding torque), in the simulator field's SI unit; its
        docstring's first line says what it computes. None (default): the value as it
        is. Needs ``sim``.
    unsimulated : str, optional
        Why the simulator does not use the key (it enters a rating, not the dynamics);
        only without ``sim``.

    Returns
    -------
    dataclasses.Field
        The field, with the unit, bounds, doc and simulator rule in its metadata.

    Raises
    ------
    ParameterError
        ``fallback`` or ``convert`` without ``sim``, or not a function with a
        docstring; ``fallback`` on a key whose default is not None; ``sim`` together
        with ``unsimulated``.
    """
    for name, rule in (("fallback", fallback), ("convert", convert)):
        if rule is None:
            continue
        if sim is None:
            raise ParameterError(f"spec_field({name}=...) needs sim=, the simulator "
                                 "field the value sets",
                                 hint=f'give sim="<DriveParams field>" with {name}=')
        if not callable(rule) or not (getattr(rule, "__doc__", None) or "").strip():
            shown = getattr(rule, "__qualname__", None) or repr(rule)
            raise ParameterError(f"spec_field {name}={shown} is not a function with a "
                                 "docstring",
                                 hint=f"name the {name} rule as a function whose docstring's "
                                      "first line says what it gives (the docs show it)")
    if fallback is not None and default is not None:
        raise ParameterError(f"spec_field(fallback=...) needs default=None, got {default!r}",
                             hint="a fallback applies when the key's value is None")
    if sim is not None and unsimulated is not None:
        raise ParameterError(f"spec_field(sim={sim!r}) cannot also be unsimulated",
                             hint="give sim= (the simulator uses it) or unsimulated= (why not)")
    meta = MappingProxyType({"unit": unit, "doc": doc, "gt": gt, "ge": ge, "lt": lt,
                             "le": le, "choices": tuple(choices), "hint": hint, "sim": sim,
                             "fallback": fallback, "convert": convert,
                             "unsimulated": unsimulated})
    return dataclasses.field(default=default, metadata=meta)


def _rule_text(rule) -> str:
    """The first line of a fallback's or conversion's docstring (what the docs show)."""
    return rule.__doc__.strip().splitlines()[0].strip().rstrip(".")


# ------------------------------------------------------------ the simulator's rules
# What the simulator takes when a spec value is None, or computes from it; named
# functions so the rig.toml table can say what each does (spec_field(fallback=,
# convert=)). They read only the rig model.
def _assumed_detent_torque(rig) -> float:
    """5 % of [motor] holding_torque_nm (assumed; Zribi & Chiasson give 5-10 %)."""
    return 0.05 * rig.motor.holding_torque_nm


def _motor_rated_current(rig) -> float:
    """[motor] rated_current_a."""
    return rig.motor.rated_current_a


def _screw_nominal_diameter(rig) -> float:
    """[screw] diameter_m (stiffness and bending use the root diameter)."""
    return rig.screw.diameter_m


def _motor_torque_constant(motor) -> float:
    """T_H / (sqrt(2) I_rated), the motor constant K_m (holding_torque_nm gives T_H back)."""
    return motor.torque_constant_nm_per_a


def _kind(annotation) -> str:
    # a string under ``from __future__ import annotations``; a type or ``float | None``
    # otherwise
    text = (annotation if isinstance(annotation, str) else annotation.__name__
            if isinstance(annotation, type) else str(annotation))
    head = text.split("|")[0].strip()
    if head not in ("int", "float", "str"):
        raise ParameterError(f"rig parameter type {text!r} is not int, float or str",
                             hint="annotate a spec field as int, float or str (| None)")
    return head


class _Spec:
    """Base of the rig's spec dataclasses: each field checked against its :func:`spec_field`.

    A subclass is a frozen dataclass with a ``section`` (its ``rig.toml`` table) whose
    fields are declared with :func:`spec_field`; making one refuses a value out of range
    (``MotorSpec(..., rated_current_a=-3, ...)`` raises
    :class:`~vibelab.errors.ParameterError`) and stores numbers as the field's type. A
    rule between fields goes in :meth:`_check_fields`.
    """

    __slots__ = ()
    section = ""  #: the spec's table in rig.toml

    def __post_init__(self):
        name = type(self).__name__
        given = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for key, value in self.checked(given, lambda k: f"{name}.{k}").items():
            if value is not given[key]:
                object.__setattr__(self, key, value)

    @classmethod
    def checked(cls, values: Mapping, where: Callable[[str], str]) -> dict:
        """The values checked against the fields' metadata and the rules between fields.

        Parameters
        ----------
        values : mapping
            Field name -> value; a field left out takes its default (a required one
            left out is an error).
        where : callable
            ``where(name)`` names a field in a message (``"[motor] steps_per_rev"`` for
            the rig.toml parser, ``"MotorSpec.steps_per_rev"`` for the class).

        Returns
        -------
        dict
            Every field's value as stored (numbers as the field's type).

        Raises
        ------
        ParameterError
            The first value of the wrong type or out of range, a required field left
            out, or a rule between fields broken; the message names the field.
        """
        out = {}
        for p in cls.parameters():
            if p.name not in values:
                if p.required:
                    raise ParameterError(f"{where(p.name)} is missing",
                                         hint=f"give {p.name}{p._unit()}")
                out[p.name] = p.default
            else:
                out[p.name] = p.check(values[p.name], where(p.name))
        cls._check_fields(out, where)
        return out

    @classmethod
    def _check_fields(cls, values: dict, where: Callable[[str], str]) -> None:
        """Rules between fields (none by default); raise ParameterError naming them."""

    @classmethod
    def parameters(cls) -> tuple[RigParameter, ...]:
        """Its rig.toml keys, in field order.

        Returns
        -------
        tuple of RigParameter
            Section, name, type, default, unit, doc and bounds of each field.
        """
        out = []
        for f in dataclasses.fields(cls):
            m = f.metadata
            if "unit" not in m:
                raise ParameterError(f"rig parameter {cls.__name__}.{f.name} is not "
                                     "declared with spec_field()",
                                     hint="declare it as name: float = spec_field(doc, unit=...)")
            required = f.default is dataclasses.MISSING
            out.append(RigParameter(cls.section, f.name, _kind(f.type), required,
                                    None if required else f.default, m["unit"], m["doc"],
                                    m["gt"], m["ge"], m["lt"], m["le"], m["choices"],
                                    m["hint"], m.get("sim"), m.get("fallback"),
                                    m.get("convert"), m.get("unsimulated")))
        return tuple(out)


@dataclass(frozen=True)
class MotorSpec(_Spec, StepperGeometry):
    """Two-phase hybrid stepper, datasheet values in SI ([motor] of rig.toml).

    ``holding_torque_nm`` is the datasheet holding torque with **two phases at rated
    current**; see :attr:`torque_constant_nm_per_a`. Each field's unit, range and
    meaning is its :func:`spec_field`; ``steps_per_rev`` is also a multiple of 4.
    """

    section = "motor"

    # sim=: the simulator's field (vibelab.drive.DriveParams) the value sets; fallback=:
    # the simulator's value when the key is None (otherwise that field's own default)
    steps_per_rev: int = spec_field(
        "full steps per revolution, a multiple of 4 (200 for a 1.8 deg motor)", unit="step",
        gt=0, sim="steps_per_rev")
    rated_current_a: float = spec_field("rated phase current", unit="A", gt=0.0,
                                        sim="rated_current_a")
    resistance_ohm: float = spec_field("phase resistance", unit="ohm", gt=0.0,
                                       sim="resistance_ohm")
    inductance_h: float = spec_field("phase inductance", unit="H", gt=0.0, sim="inductance_h")
    holding_torque_nm: float = spec_field(
        "datasheet holding torque, TWO phases at rated current", unit="N m", gt=0.0,
        sim="torque_constant_nm_per_a", convert=_motor_torque_constant)
    supply_voltage_v: float = spec_field("driver supply (bus) voltage", unit="V", gt=0.0,
                                         sim="supply_voltage_v")
    rotor_inertia_kg_m2: float | None = spec_field(
        "rotor inertia (None: the simulator's default)", unit="kg m^2", default=None, gt=0.0,
        sim="rotor_inertia_kg_m2")
    damping_nm_s_per_rad: float | None = spec_field(
        "viscous friction of the rotor (None: the simulator's default)", unit="N m s/rad",
        default=None, ge=0.0, sim="motor_viscous_nm_s_per_rad")
    detent_torque_nm: float | None = spec_field(
        "detent (cogging) torque amplitude (None: 5 % of the holding torque)", unit="N m",
        default=None, ge=0.0, sim="detent_torque_nm", fallback=_assumed_detent_torque)
    coulomb_friction_nm: float | None = spec_field(
        "dry friction torque (None: the simulator's default)", unit="N m", default=None,
        ge=0.0, sim="motor_coulomb_nm")
    detent_electrical_harmonic_nm: float | None = spec_field(
        "cogging once per tooth pitch (one electrical cycle), -T_d1 sin(N_r th), from rotor "
        "eccentricity or magnet/tooth asymmetry (None: 0, an ideal motor)", unit="N m",
        default=None, ge=0.0, sim="detent_electrical_harmonic_nm")

    @classmethod
    def _check_fields(cls, values: dict, where: Callable[[str], str]) -> None:
        steps = values["steps_per_rev"]
        if steps % 4:
            raise ParameterError(
                f"{where('steps_per_rev')} = {steps} is not a multiple of 4",
                hint="a two-phase hybrid stepper has 4 full steps per rotor tooth "
                     "(200 for 1.8 deg)")

    @property
    def torque_constant_nm_per_a(self) -> float:
        """Motor constant ``K_m = T_H / (sqrt(2) I_rated)``. [N m/A] (= V s/rad)

        Two phases on at rated current give a current vector of magnitude
        ``sqrt(2) I``, hence a peak static torque ``sqrt(2) K_m I`` equal to the
        datasheet holding torque (Jones, *Stepping Motor Physics*).
        """
        return torque_constant(self.holding_torque_nm, self.rated_current_a)

    @property
    def electrical_time_constant_s(self) -> float:
        """Phase time constant ``L / R``. [s]"""
        return self.inductance_h / self.resistance_ohm


@dataclass(frozen=True)
class DriverSpec(_Spec):
    """Chopper driver settings ([driver] of rig.toml, optional; TB6560-like)."""

    section = "driver"

    microsteps: int = spec_field(
        "microsteps per full step", unit="1", default=1, choices=MICROSTEPS,
        hint="the TB6560 drives full (1), half (2), 1/8 (8) and 1/16 (16) steps",
        sim="microsteps")
    standstill_current_fraction: float = spec_field(
        "standstill current / set-point (1: no reduction)", unit="1", default=1.0, gt=0.0,
        le=1.0, sim="standstill_current_fraction")
    current_a: float | None = spec_field(
        "current set-point (None: the motor's rated current)", unit="A", default=None,
        gt=0.0, sim="current_a", fallback=_motor_rated_current)
    chopper_frequency_hz: float | None = spec_field(
        "PWM chopping frequency (None: the simulator's default)", unit="Hz", default=None,
        gt=0.0, sim="chopper_frequency_hz")
    decay: str = spec_field("current decay mode", unit="", default="mixed",
                            choices=("slow", "fast", "mixed"), sim="decay")
    fast_decay_fraction: float | None = spec_field(
        "share of the off time in fast decay, mixed decay (None: the simulator's default)",
        unit="1", default=None, ge=0.0, le=1.0, sim="fast_decay_fraction")
    phase_current_offset_a: float | None = spec_field(
        "DC offset of phase A's regulated current, sense-amplifier / comparator offset "
        "(None: 0, an ideal driver)", unit="A", default=None, sim="phase_current_offset_a")
    phase_current_imbalance: float | None = spec_field(
        "gain mismatch e of the two phases' current regulation: i_A (1 + e/2), "
        "i_B (1 - e/2) (None: 0, an ideal driver)", unit="1", default=None, ge=-0.5,
        le=0.5, sim="phase_current_imbalance")
    microstep_table_error: float | None = spec_field(
        "third-harmonic error h of the microstep sine table, a = cos + h cos 3 phi, "
        "b = sin - h sin 3 phi (None: 0, an ideal table)", unit="1", default=None,
        ge=-0.2, le=0.2, sim="microstep_table_error")
    bridge_resistance_ohm: float | None = spec_field(
        "on-resistance of the bridge in the phase circuit, upper + lower switch "
        "(None: 0.6, Toshiba TB6560AHQ datasheet R_on(U+L) typical)", unit="ohm",
        default=None, ge=0.0, sim="bridge_resistance_ohm")


@dataclass(frozen=True)
class ScrewSpec(_Spec):
    """Ball screw ([screw] of rig.toml). Absent: the motor runs alone.

    ``root_diameter_m``, when given, is at most ``diameter_m``.
    """

    section = "screw"

    lead_m: float = spec_field("lead, travel per revolution", unit="m", gt=0.0, sim="lead_m")
    diameter_m: float = spec_field("nominal diameter", unit="m", gt=0.0,
                                   sim="screw_diameter_m")
    length_m: float = spec_field("span between the supports", unit="m", gt=0.0,
                                 sim="screw_length_m")
    mounting: str = spec_field("end fixity of the supports", unit="", choices=MOUNTINGS,
                               sim="mounting")
    root_diameter_m: float | None = spec_field(
        "thread root (minor) diameter, at most diameter_m (None: the nominal diameter)",
        unit="m", default=None, gt=0.0, sim="screw_root_diameter_m",
        fallback=_screw_nominal_diameter)
    youngs_modulus_pa: float = spec_field(
        "Young's modulus of the screw (THK, screw steel)", unit="Pa",
        default=STEEL_YOUNGS_MODULUS_PA, gt=0.0, sim="youngs_modulus_pa")
    density_kg_m3: float = spec_field(
        "density of the screw (THK catalogue value)", unit="kg/m^3",
        default=STEEL_DENSITY_KG_M3, gt=0.0, sim="density_kg_m3")
    shear_modulus_pa: float = spec_field(
        "shear modulus of the screw (steel, E / (2 (1 + 0.3)))", unit="Pa",
        default=STEEL_SHEAR_MODULUS_PA, gt=0.0, sim="shear_modulus_pa")
    nut_efficiency: float = spec_field(
        "forward efficiency of the nut (typical ball nut)", unit="1", default=0.9, gt=0.0,
        le=1.0, sim="nut_efficiency")
    carriage_mass_kg: float = spec_field("carriage + nut + payload", unit="kg", default=1.0,
                                         gt=0.0, sim="carriage_mass_kg")
    ball_circle_diameter_m: float | None = spec_field(
        "ball centre-to-centre diameter, for the DN speed limit (None: not checked)",
        unit="m", default=None, gt=0.0,
        unsimulated="enters only the DN speed limit of the catalogue (a rating, not the "
                    "dynamics)")
    nut_axial_stiffness_n_per_m: float | None = spec_field(
        "axial stiffness of the nut (None: the simulator's default)", unit="N/m",
        default=None, gt=0.0, sim="nut_axial_stiffness_n_per_m")
    bearing_axial_stiffness_n_per_m: float | None = spec_field(
        "axial stiffness of the support bearing (None: the simulator's default)",
        unit="N/m", default=None, gt=0.0, sim="bearing_axial_stiffness_n_per_m")
    coupling_torsional_stiffness_nm_per_rad: float | None = spec_field(
        "torsional stiffness of the motor-screw coupling (None: the simulator's default)",
        unit="N m/rad", default=None, gt=0.0, sim="coupling_stiffness_nm_per_rad")
    coupling_inertia_kg_m2: float | None = spec_field(
        "inertia of the coupling (None: the simulator's default)", unit="kg m^2",
        default=None, gt=0.0, sim="coupling_inertia_kg_m2")
    bearing_viscous_nm_s_per_rad: float | None = spec_field(
        "viscous damping C_BB of the screw's bearings, nut and seals, on the screw "
        "(thesis eq. 3.3; None: the simulator's assumed 5e-4)", unit="N m s/rad",
        default=None, ge=0.0, sim="screw_bearing_viscous_nm_s_per_rad")

    @classmethod
    def _check_fields(cls, values: dict, where: Callable[[str], str]) -> None:
        root, nominal = values["root_diameter_m"], values["diameter_m"]
        if root is not None and root > nominal:
            raise ParameterError(
                f"{where('root_diameter_m')} = {root} is larger than diameter_m = {nominal}",
                hint="root_diameter_m is the thread's minor diameter, below the nominal one")

    @property
    def effective_diameter_m(self) -> float:
        """Diameter for stiffness and bending: the root diameter if given, else nominal. [m]"""
        return self.root_diameter_m if self.root_diameter_m is not None else self.diameter_m

    @property
    def gamma_m_per_rad(self) -> float:
        """Kinematic coupling ``gamma = lead / (2 pi)`` (thesis eq. 3.5). [m/rad]"""
        return kinematic_coupling(self.lead_m)


@dataclass(frozen=True)
class DaqSpec(_Spec):
    """Acquisition settings ([daq] of rig.toml, optional; NI USB-6341 defaults)."""

    section = "daq"

    rate_hz: float = spec_field("sample rate per channel", unit="Hz", default=1000.0,
                                gt=0.0)
    ai_range_v: float = spec_field("analogue input range, +/-", unit="V", default=10.0,
                                   gt=0.0)
    ai_resolution_bits: int = spec_field("ADC resolution", unit="bit", default=16, gt=0,
                                         le=32)


#: The spec dataclasses, by their rig.toml table, in the file's order.
SPECS = MappingProxyType({cls.section: cls for cls in (MotorSpec, DriverSpec, ScrewSpec,
                                                       DaqSpec)})


def markdown_rig_parameters(specs=None, sim_defaults: Mapping | None = None) -> str:
    """The table of every ``rig.toml`` key of the specs (unit, default, range, meaning, simulator).

    Parameters
    ----------
    specs : iterable of type, optional
        The spec dataclasses to list; None (default): :data:`SPECS`.
    sim_defaults : mapping, optional
        The simulator's field -> its default (``DriveParams``' own), for the value a
        key left out gives there; None (default): said as "its default".

    Returns
    -------
    str
        A Markdown table, one row per key, in the order of the specs and their
        fields; ``required`` where the key has no default, ``-`` where it may be left
        out (its meaning says what applies then); the last column is the
        ``DriveParams`` field the key sets, from the field's metadata
        (:meth:`RigParameter.simulator_text`).
    """
    rows = ["| table | key | unit | default | range | meaning | `DriveParams` field |",
            "|---|---|---|---|---|---|---|"]
    for cls in (SPECS.values() if specs is None else specs):
        for p in cls.parameters():
            default = ("required" if p.required else "-" if p.default is None
                       else f"`{p.default!r}`" if isinstance(p.default, str)
                       else f"{p.default:g}")
            cells = [p.range_text(), p.doc, p.simulator_text(sim_defaults)]
            rng, meaning, sim = (c.replace("|", chr(92) + "|") for c in cells)
            rows.append(f"| `[{p.section}]` | `{p.name}` | {p.unit or '-'} | {default} | "
                        f"{rng} | {meaning} | {sim} |")
    return "\n".join(rows) + "\n"


@dataclass(frozen=True)
class ChannelSpec:
    """One sensor of the bench ([channels.<name>] of rig.toml)."""

    name: str  #: canonical name (``docs/formats.md``, *File contracts*)
    source: str  #: the channel's name in the files ("group/channel" or "channel")
    kind: str  #: encoder | accelerometer | direct
    counts_per_rev: float | None = None  #: encoder counts per revolution (X4: 4 x PPR)
    sensitivity_v_per_g: float | None = None  #: accelerometer sensitivity [V/g]
    unit: str | None = None  #: unit of a direct channel, as written

    @property
    def si_unit(self) -> str:
        """Unit of the channel after conversion."""
        if self.kind == "encoder":
            return "rad"
        if self.kind == "accelerometer":
            return "m/s^2"
        return normalize_unit(self.unit).unit

    def scale(self, file_unit: str = "") -> tuple[float, str, str]:
        """How file values of this channel become SI: ``si = value * factor``.

        Parameters
        ----------
        file_unit : str
            The SI-normalised unit the reader found for the channel ("" if none).
            An encoder already given as an angle, or an accelerometer already in an
            acceleration unit, is taken as it is.

        Returns
        -------
        factor : float
            Multiplier to SI.
        unit : str
            The SI unit.
        how : str
            A short note of the conversion, for ``history``.
        """
        if self.kind == "encoder":
            if file_unit == "rad":
                return 1.0, "rad", "angle from file unit"
            return (2.0 * math.pi / self.counts_per_rev, "rad",
                    f"counts * 2 pi / {self.counts_per_rev:g}")
        if self.kind == "accelerometer":
            if file_unit == "m/s^2":
                return 1.0, "m/s^2", "acceleration from file"
            return (STANDARD_GRAVITY / self.sensitivity_v_per_g, "m/s^2",
                    f"V / {self.sensitivity_v_per_g:g} V/g * g0")
        conv = normalize_unit(self.unit)
        if file_unit == conv.unit:
            # The reader already converted the file's own unit (e.g. 'rpm') to this SI
            # unit: converting again would apply the factor twice.
            return 1.0, conv.unit, f"{conv.unit} from file unit"
        return conv.factor, conv.unit, f"{self.unit} -> {conv.unit}"

    def convert(self, values: np.ndarray, file_unit: str = "") -> tuple[np.ndarray, str, str]:
        """Convert file values to SI (a new array); see :meth:`scale`.

        Parameters
        ----------
        values : array_like
            The channel's samples as the file gives them (encoder counts, accelerometer
            volts, or the direct channel's unit).
        file_unit : str, optional
            The SI-normalised unit the reader found for the channel; "" (default): none.
            As in :meth:`scale`, a channel already in its SI unit is not scaled again.

        Returns
        -------
        si : ndarray
            ``values * factor`` as a new float64 array; ``values`` is left as it is.
        unit : str
            The SI unit.
        how : str
            A short note of the conversion, for ``history``.
        """
        factor, unit, how = self.scale(file_unit)
        return np.multiply(values, factor, dtype=np.float64), unit, how


@dataclass(frozen=True)
class ChannelMapping:
    """How :meth:`Rig.apply` renames and converts a file's channels (see :meth:`Rig.mapping`).

    ``channels``, ``units`` and ``factors`` are per file channel, in the file's order:
    the SI value is ``value * factor``. ``meta`` is merged into the recording's
    (``rig``, ``channel_sources``) and ``step`` is its ``history`` entry. Immutable
    like the Recording it describes: the sequences are stored as tuples, ``meta`` and
    its nested mappings as read-only mappings (:meth:`meta_dict` gives a plain copy).
    """

    channels: tuple[str, ...]  #: names after mapping (canonical where mapped)
    units: tuple[str, ...]  #: SI units after mapping
    factors: tuple[float, ...]  #: multipliers to SI, 1.0 for unmapped channels
    meta: Mapping  #: ``{"rig": ..., "channel_sources": {...}, "counts_per_rev": {...}}``
    step: str  #: the history entry

    def __post_init__(self):
        object.__setattr__(self, "channels", tuple(self.channels))
        object.__setattr__(self, "units", tuple(self.units))
        object.__setattr__(self, "factors", tuple(float(f) for f in self.factors))
        object.__setattr__(self, "meta", MappingProxyType({
            k: MappingProxyType(dict(v)) if isinstance(v, Mapping) else v
            for k, v in dict(self.meta).items()}))

    def meta_dict(self) -> dict:
        """``meta`` as plain dicts (nested ones too), to merge into a Recording's meta."""
        return {k: dict(v) if isinstance(v, Mapping) else v for k, v in self.meta.items()}


@dataclass(frozen=True)
class Rig:
    """The apparatus: motor, driver, screw, DAQ and the channel map of one bench."""

    name: str
    motor: MotorSpec | None
    driver: DriverSpec
    screw: ScrewSpec | None
    daq: DaqSpec
    channels: Mapping[str, ChannelSpec]
    path: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "channels", MappingProxyType(dict(self.channels)))

    # ---------------------------------------------------------------- mapping
    def match(self, file_channel: str, group: str | None = None,
              ni_name: str | None = None) -> ChannelSpec | None:
        """The rig channel whose ``source`` names this file channel, or None.

        ``source`` may be the channel name, ``"group/channel"``, or the DAQmx
        physical channel in the ``NI_ChannelName`` property (``"Dev1/ai0"``).

        Parameters
        ----------
        file_channel : str
            The channel's name in the file.
        group : str, optional
            The channel's group in the file (TDMS); None (default): none, so only
            ``file_channel`` and ``ni_name`` are matched.
        ni_name : str, optional
            The channel's ``NI_ChannelName`` property (``"Dev1/ai0"``); None or ""
            (default): not matched on.

        Returns
        -------
        ChannelSpec or None
            The first rig channel whose ``source`` is one of these names. Failing
            that, names padded with spaces are compared trimmed, and the one rig
            channel that matches so is returned; None when none does, or when more
            than one does.
        """
        names = {file_channel}
        if group is not None:
            names.add(f"{group}/{file_channel}")
        if ni_name:
            names.add(str(ni_name))
        for spec in self.channels.values():
            if spec.source in names:
                return spec
        # names padded with spaces in the file (" traj_000 "): match trimmed, when only
        # one rig channel does
        trimmed = {str(file_channel).strip()}
        if group is not None:
            trimmed.add(f"{str(group).strip()}/{str(file_channel).strip()}")
        if ni_name:
            trimmed.add(str(ni_name).strip())
        hits = [spec for spec in self.channels.values() if spec.source.strip() in trimmed]
        return hits[0] if len(hits) == 1 else None

    def mapping(self, channels, units, meta=None) -> ChannelMapping:
        """What :meth:`apply` does to channels read from a file, without touching data.

        Parameters
        ----------
        channels : sequence of str
            The channel names as the file gives them.
        units : sequence of str
            Their SI-normalised units as the reader found them ("" if none), one per
            channel.
        meta : mapping, optional
            The recording's ``meta``: ``meta["group"]`` and
            ``meta["channel_properties"][name]["NI_ChannelName"]`` are used for
            matching, ``meta["channel_sources"]`` is carried over.

        Returns
        -------
        ChannelMapping
            New names, SI units and per-channel factors (``si = value * factor``);
            its ``meta`` keeps each mapped encoder's resolution in
            ``meta["counts_per_rev"]`` (canonical name -> counts per revolution), so a
            Recording read with a rig still knows it.

        Raises
        ------
        ConfigError
            If a mapped name would clash with an unmapped file channel.
        """
        meta = meta or {}
        group = meta.get("group")
        props = meta.get("channel_properties", {}) or {}
        sources = dict(meta.get("channel_sources", {}) or {})
        factors, names, new_units, notes = [], [], [], []
        counts = dict(meta.get("counts_per_rev", {}) or {})
        for name, unit in zip(channels, units, strict=True):
            ni_name = (props.get(name) or {}).get("NI_ChannelName")
            spec = self.match(name, group, ni_name)
            if spec is None:
                factors.append(1.0)
                names.append(name)
                new_units.append(unit)
                continue
            factor, si_unit, how = spec.scale(unit)
            factors.append(factor)
            names.append(spec.name)
            new_units.append(si_unit)
            sources[spec.name] = sources.pop(name, name)
            if spec.kind == "encoder" and spec.counts_per_rev:
                counts[spec.name] = float(spec.counts_per_rev)  # the resolution, kept
            notes.append(f"{name}->{spec.name} ({how})")
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ConfigError(
                f"channel name(s) {dup} would appear twice after mapping",
                path=self.path,
                hint="a rig channel's name clashes with an unmapped file channel; rename one",
            )
        return ChannelMapping(
            channels=tuple(names), units=tuple(new_units), factors=tuple(factors),
            meta={"rig": self.path or self.name, "channel_sources": sources,
                  **({"counts_per_rev": counts} if counts else {})},
            step=f"rig({self.name}: {'; '.join(notes) or 'no channel mapped'})",
        )

    def apply(self, rec: Recording) -> Recording:
        """Rename and convert the channels of a Recording read from a file.

        Parameters
        ----------
        rec : Recording
            Channels with the file's names; matched as :meth:`mapping` says.
            Unmapped channels keep their names and values.

        Returns
        -------
        Recording
            A new, read-only Recording; ``rec`` is left as it is. When a channel is
            scaled, the result has one new array, read-only itself. When none is,
            the result shares ``rec``'s data: read-only through either Recording,
            but if ``rec`` wraps a caller's writable array (a Recording made from
            one), the caller can still write into it and both Recordings show the
            change. :func:`vibelab.io.read` with a rig converts the reader's own
            buffer before the Recording is made, so reading costs no second copy.
        """
        m = self.mapping(rec.channels, rec.units, rec.meta)
        if all(f == 1.0 for f in m.factors):
            data = rec.data  # read-only: sharing it is safe, and costs nothing
        else:
            # One output array, filled column by column: peak memory is input + output,
            # column-major like the readers' arrays, so each column is contiguous.
            data = np.empty(rec.data.shape, dtype=np.float64, order="F")
            for j, factor in enumerate(m.factors):
                np.multiply(rec.data[:, j], factor, out=data[:, j])
            data.flags.writeable = False
        return rec.replace(m.step, data=data, channels=m.channels, units=m.units,
                           meta=m.meta_dict())

    def missing_channels_error(self, wanted, available, path=None) -> ChannelError:
        """The error for canonical channels that the file does not hold.

        Parameters
        ----------
        wanted : sequence of str
            The canonical names not found; each rig channel among them is listed with
            its ``source``.
        available : sequence of str
            The channels the file has (``"group/channel"`` or ``"channel"``); the hint
            lists them and those near a wanted name or source.
        path : str or os.PathLike, optional
            The file, named in the message; None (default): no file named.

        Returns
        -------
        ChannelError
            The error, for the caller to raise.
        """
        lines = []
        for name in wanted:
            spec = self.channels.get(name)
            src = f" (source {spec.source!r})" if spec else ""
            lines.append(f"{name!r}{src}")
        sources = [self.channels[n].source for n in wanted if n in self.channels]
        return ChannelError(
            f"the file has no channel {', '.join(lines)}",
            path=path,
            hint=near_hint(list(wanted) + sources, list(available), "channels in the file"),
        )


@dataclass(frozen=True)
class RunSpec:
    """One ``[[runs]]`` entry of a ``runs.toml``."""

    file: str  #: file name as written (relative to the manifest's folder)
    experiment: str  #: one of :data:`EXPERIMENTS`
    system: str  #: "motor" or "drive"
    params: Mapping = field(default_factory=dict)  #: experiment parameters (SI, unit in the key)
    path: str = ""  #: the file's resolved path
    index: int = 0  #: position in the manifest (0-based)
    extra: Mapping = field(default_factory=dict)  #: other keys of the entry, kept as given

    @property
    def run_id(self) -> str:
        """A stable identifier: the file name without its suffix."""
        return Path(self.file).stem

    def merged_params(self, file_properties: Mapping | None = None) -> dict:
        """Parameters from the file's properties, overridden by the manifest's.

        Parameters
        ----------
        file_properties : mapping, optional
            Parameters read from the file (its properties); None (default): none, so
            the result holds only the manifest's :attr:`params`.

        Returns
        -------
        dict
            A new dict: ``file_properties`` updated with :attr:`params`, the manifest
            winning where both give a key.
        """
        return {**(file_properties or {}), **self.params}


@dataclass(frozen=True)
class Campaign:
    """A ``runs.toml``: the runs of a campaign, in manifest order."""

    runs: tuple[RunSpec, ...]
    path: str | None = None
    rig: str | None = None  #: path of the campaign's rig.toml, if the manifest names one

    def __len__(self):
        return len(self.runs)

    def __iter__(self):
        return iter(self.runs)
