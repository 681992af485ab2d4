"""The drive in software: parameters, step schedule, state, trajectory and :func:`simulate`.

``system="motor"`` is the stepper alone (the thesis's "PMSM" runs); ``system="drive"``
the stepper with coupling, ball screw and carriage (the "FDS"). The models are in
:mod:`vibelab.drive.stepper`, :mod:`vibelab.drive.driver` and
:mod:`vibelab.drive.ballscrew`; the integrator in :mod:`vibelab.drive._kernel` (a
numba-compiled fixed-step loop; the step size is justified in ``docs/simulator.md``).

Typical use, closed loop in chunks of the feedback period::

    params = DriveParams.from_rig(thesis_rig(), system="drive")
    traj = simulate(params, sched, 0.01)
    traj2 = simulate(params, sched2, 0.02, initial_state=traj.final_state, t_start=traj.t_end)

Chunked simulation equals one long run to floating-point precision: the integrator
works on the global grid ``k dt`` and carries its whole state (including the chopper's
PWM state and the energy counters) in :class:`DriveState`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from ..errors import ParameterError, SimulationError
from ..mechanics.beam import balance_grade_eccentricity
from ..mechanics.materials import (
    STEEL_DENSITY_KG_M3,
    STEEL_SHEAR_MODULUS_PA,
    STEEL_YOUNGS_MODULUS_PA,
)
from ..mechanics.screw import (
    axial_chain,
    drive_chain_frequencies,
    kinematic_coupling,
    lateral_modal_mass,
    screw_inertia,
    shaft_polar_moment,
)
from ..mechanics.stepper import holding_torque, motor_stiffness, peak_static_torque
from ..rig import MICROSTEPS, SYSTEMS, StepperGeometry
from ..rig import SPECS as _RIG_SPECS
from . import _kernel as K
from .ballscrew import first_lateral_frequency
from .driver import (
    CHOPPER_MODES,
    CHOPPERS,
    DECAYS,
    distorted_table,
    rest_electrical_angle,
)

__all__ = [
    "SYSTEMS",
    "DEFAULT_DT_S",
    "DriveParams",
    "MotorParams",
    "DriverParams",
    "ScrewParams",
    "WhirlParams",
    "StructureParams",
    "PARAM_GROUPS",
    "SpecField",
    "SPEC_FIELDS",
    "spec_fields",
    "DERIVED_FIELDS",
    "UNSIMULATED_SPEC_FIELDS",
    "StepSchedule",
    "DriveState",
    "Trajectory",
    "simulate",
    "simulate_batch",
    "kernel_cached",
]


#: Default integration step of the averaged / ideal / none choppers [s]. The convergence
#: study of ``docs/simulator.md`` gives, against a 1 us reference: single-step angle
#: error < 0.8 % of a full step, ringing frequency < 0.05 %, stall velocity < 1 %,
#: energy balance < 0.04 % of the electrical input (all second order in dt).
DEFAULT_DT_S = 50e-6
#: Steps per PWM period of the switching chopper.
SWITCHING_STEPS_PER_PERIOD = 40

_CHOPPER_CODES = {"averaged": K.CH_AVERAGED, "switching": K.CH_SWITCHING,
                  "ideal": K.CH_IDEAL, "none": K.CH_NONE}


# --------------------------------------------------------------------------- rig -> params
@dataclass(frozen=True)
class SpecField:
    """How one value of the rig's specs becomes a :class:`DriveParams` field.

    A view of the spec field's metadata (:func:`vibelab.rig.spec_field` ``sim=``,
    ``fallback=``, ``convert=``), where each rule is written once; :data:`SPEC_FIELDS`
    lists one per simulated key.

    Parameters
    ----------
    section : {"motor", "driver", "screw"}
        The :class:`~vibelab.rig.Rig` attribute that holds the spec
        (:class:`~vibelab.rig.MotorSpec`, :class:`~vibelab.rig.DriverSpec`,
        :class:`~vibelab.rig.ScrewSpec`).
    spec : str
        The spec's field.
    param : str
        The :class:`DriveParams` field it sets.
    fallback : callable, optional
        ``fallback(rig)``: the value when the spec's is None. None: the
        :class:`DriveParams` field's own (documented, assumed) default.
    convert : callable, optional
        ``convert(spec)``: the value when it is not the spec's field itself (the motor
        constant from the holding torque, say). None: the field as it is.
    """

    section: str
    spec: str
    param: str
    fallback: Callable | None = None
    convert: Callable | None = None

    def read(self, spec):
        """The value this row takes from ``spec`` (None: the spec leaves it out).

        Parameters
        ----------
        spec : MotorSpec, DriverSpec or ScrewSpec
            The rig's section named by :attr:`section` (``getattr(rig, row.section)``).

        Returns
        -------
        object or None
            ``spec``'s :attr:`spec` field, or ``convert(spec)`` when the row has a
            ``convert``, in the SI unit of the :class:`DriveParams` field it sets. None:
            the rig does not give it, and :meth:`DriveParams.from_rig` uses ``fallback``
            or the field's default.
        """
        return getattr(spec, self.spec) if self.convert is None else self.convert(spec)


#: The rig's specs the simulator reads (the :class:`~vibelab.rig.Rig` attributes); the
#: ``[daq]`` reaches the sensor model whole (:mod:`vibelab.drive.sensors`).
_SIMULATED_SECTIONS = ("motor", "driver", "screw")

@functools.cache
def spec_fields(spec_cls: type) -> tuple[SpecField, ...]:
    """The rows of one spec dataclass the simulator uses, from its fields' metadata.

    Parameters
    ----------
    spec_cls : type
        A spec dataclass of :mod:`vibelab.rig` (:class:`~vibelab.rig.MotorSpec`, a
        subclass of it ...), whose fields are declared with
        :func:`~vibelab.rig.spec_field`.

    Returns
    -------
    tuple of SpecField
        One per field declared with ``sim=``, in field order: the spec's section and
        field, the :class:`DriveParams` field it sets, its fallback and conversion.
    """
    return tuple(SpecField(p.section, p.name, p.sim, p.fallback, p.convert)
                 for p in spec_cls.parameters() if p.sim is not None)


#: Every rig value the simulator uses, and the :class:`DriveParams` field it sets (the
#: one mapping :meth:`DriveParams.from_rig` applies), in the specs' field order:
#: derived from the fields' metadata (``spec_field(..., sim=, fallback=, convert=)``
#: in :mod:`vibelab.rig`), where each is written once.
SPEC_FIELDS: tuple[SpecField, ...] = tuple(
    row for section in _SIMULATED_SECTIONS for row in spec_fields(_RIG_SPECS[section]))

#: Fields that follow from another field the rig set: ``name: (source, rule)``, applied
#: by :meth:`DriveParams.from_rig` before its overrides. The averaged chopper's current
#: loop responds in one PWM period and the fixed-off-time chopper's off time is half of
#: one (both assumed); the carriage starts mid-span.
DERIVED_FIELDS = MappingProxyType({
    "current_loop_time_constant_s": ("chopper_frequency_hz", lambda f: 1.0 / f),
    "off_time_s": ("chopper_frequency_hz", lambda f: 0.5 / f),
    "carriage_start_m": ("screw_length_m", lambda length: 0.5 * length),
})

#: Rig values the simulator does not use, and why (``(section, field): reason``), from
#: the fields' metadata (``spec_field(..., unsimulated=reason)``).
UNSIMULATED_SPEC_FIELDS = MappingProxyType({
    (p.section, p.name): p.unsimulated
    for section in _SIMULATED_SECTIONS for p in _RIG_SPECS[section].parameters()
    if p.unsimulated is not None})


# --------------------------------------------------------------------------- parameters
# The parameters in groups, one frozen dataclass per part of the rig; DriveParams is
# their union (the fields of each, in this order) and gives each back as an attribute
# (``params.motor``, ``params.screw`` ...). Each group checks its own fields
# (``_validate``); the rules across groups are DriveParams' own.
@dataclass(frozen=True)
class MotorParams(StepperGeometry):
    """The stepper's parameters in the simulator (rig ``[motor]``), in SI.

    A part of :class:`DriveParams` (``params.motor``); its fields are DriveParams' fields
    of the same names, and making one checks them as DriveParams does.
    """

    steps_per_rev: int  #: full steps per revolution [1]
    resistance_ohm: float  #: phase resistance R [ohm]
    inductance_h: float  #: phase inductance L [H]
    torque_constant_nm_per_a: float  #: K_m = T_H / (sqrt(2) I_rated) [N m/A]
    rated_current_a: float  #: rated phase current [A]
    supply_voltage_v: float  #: driver bus voltage; the phase voltage saturates at it [V]
    #: rotor inertia [kg m^2]; assumed 4.8e-5 (480 g cm^2, 382 oz-in NEMA 23 datasheets)
    rotor_inertia_kg_m2: float = 4.8e-5
    #: rotor viscous friction B [N m s/rad]; assumed 2.1e-5: the SKF rolling frictional
    #: moment of two 608-2Z rotor bearings, linearised over 10-100 rad/s
    #: (:mod:`vibelab.mechanics.bearing`; no iron loss). The thesis's simulation used
    #: Cm = .01 (Appendix, for a 1.5e-3 kg m^2 rotor), its Table 3-1 gives 1e-3
    motor_viscous_nm_s_per_rad: float = 2.1e-5
    #: rotor bearing Coulomb friction [N m]; assumed 1.2e-3: the intercept of that line
    #: plus SKF's load moment 0.5 mu P d (mu = 0.0015) of both bearings
    motor_coulomb_nm: float = 1.2e-3
    #: detent torque amplitude T_d [N m]; assumed 5 % of T_H (Zribi & Chiasson: 5-10 %)
    detent_torque_nm: float = 0.135
    #: cogging once per tooth pitch ``-T_d1 sin(N_r th)`` [N m]; 0 (ideal motor; rotor
    #: eccentricity or magnet asymmetry make it, no value for this motor)
    detent_electrical_harmonic_nm: float = 0.0
    load_torque_nm: float = 0.0  #: constant external torque on the motor shaft [N m]
    #: width of the smooth sign of every Coulomb term (stepper.smooth_sign) [rad/s]
    coulomb_smoothing_rad_s: float = 0.05

    def __post_init__(self):
        self._validate()

    def _validate(self) -> None:
        if (isinstance(self.steps_per_rev, bool) or int(self.steps_per_rev) != self.steps_per_rev
                or self.steps_per_rev < 4 or self.steps_per_rev % 4):
            raise ParameterError(
                f"steps_per_rev = {self.steps_per_rev!r} must be a positive multiple of 4",
                hint="a two-phase hybrid stepper has 4 full steps per rotor tooth (200, 400)",
            )
        for name in ("resistance_ohm", "inductance_h", "torque_constant_nm_per_a",
                     "rated_current_a", "supply_voltage_v", "rotor_inertia_kg_m2",
                     "coulomb_smoothing_rad_s"):
            _check(name, getattr(self, name), lower=0.0, strict=True)
        for name in ("motor_viscous_nm_s_per_rad", "motor_coulomb_nm", "detent_torque_nm",
                     "detent_electrical_harmonic_nm"):
            _check(name, getattr(self, name), lower=0.0)
        _check("load_torque_nm", self.load_torque_nm)


@dataclass(frozen=True)
class DriverParams:
    """The chopper driver's parameters in the simulator (rig ``[driver]``), in SI.

    A part of :class:`DriveParams` (``params.driver``); its fields are DriveParams'
    fields of the same names, and making one checks them as DriveParams does.
    """

    microsteps: int = 1  #: microsteps per full step; one STEP pulse = one microstep
    current_a: float = 3.0  #: current set-point I (DriverSpec.current_a, else rated) [A]
    standstill_current_fraction: float = 1.0  #: set-point factor at standstill (1: none)
    #: time without pulses after which the standstill reduction applies [s]; assumed 0.5
    standstill_delay_s: float = 0.5
    #: driver enabled; False: bridge off (high impedance), currents decay to 0 via the diodes
    enabled: bool = True
    #: PWM chopping frequency [Hz]; assumed 20 kHz (TB6560 boards: tens of kHz)
    chopper_frequency_hz: float = 20e3
    decay: str = "mixed"  #: "slow", "fast" or "mixed" (switching chopper)
    #: share of the off time in fast decay for "mixed"; assumed 0.25 (TB6560 DCY 25 %)
    fast_decay_fraction: float = 0.25
    chopper_mode: str = "fixed_frequency"  #: "fixed_frequency" (TB6560) or "fixed_off_time"
    off_time_s: float = 25e-6  #: off time of the fixed-off-time chopper [s]
    #: time constant of the averaged chopper's current loop [s]; default 1 PWM period
    current_loop_time_constant_s: float = 50e-6
    #: bridge on-resistance in series with the winding (upper + lower switch) [ohm];
    #: 0.6, Toshiba TB6560AHQ datasheet (R_on(U+L), typical)
    bridge_resistance_ohm: float = 0.6
    #: DC offset of phase A's current set-point [A]; 0 (ideal driver; no value is known
    #: for the thesis's board: a study parameter for low-speed resonance)
    phase_current_offset_a: float = 0.0
    #: phase gain mismatch e: set-points I a (1 + e/2), I b (1 - e/2) [1]; 0 (ideal)
    phase_current_imbalance: float = 0.0
    #: third-harmonic error h of the microstep table (driver.distorted_table) [1]; 0
    #: (the ideal sine table; the TB6560's own table is not published)
    microstep_table_error: float = 0.0
    #: back-EMF conductance of the averaged chopper's decay [S]: the regulated mean
    #: current droops by ``g e`` (electrical damping ``K_m^2 g``); None: derived from the
    #: decay (:attr:`averaged_decay_conductance_s`); 0 turns it off
    decay_conductance_s: float | None = None

    def __post_init__(self):
        self._validate()

    def _validate(self) -> None:
        if self.microsteps not in MICROSTEPS or isinstance(self.microsteps, bool):
            raise ParameterError(f"microsteps = {self.microsteps!r} is not a driver step mode",
                                 hint=f"use one of {list(MICROSTEPS)}")
        if self.decay not in DECAYS:
            raise ParameterError(f"decay = {self.decay!r} is not a decay mode",
                                 hint=f"use one of {list(DECAYS)}")
        if self.chopper_mode not in CHOPPER_MODES:
            raise ParameterError(f"chopper_mode = {self.chopper_mode!r} is not known",
                                 hint=f"use one of {list(CHOPPER_MODES)}")
        for name in ("standstill_delay_s", "chopper_frequency_hz", "off_time_s",
                     "current_loop_time_constant_s"):
            _check(name, getattr(self, name), lower=0.0, strict=True)
        if self.decay_conductance_s is not None:
            _check("decay_conductance_s", self.decay_conductance_s, lower=0.0)
        _check("phase_current_offset_a", self.phase_current_offset_a)
        _check("phase_current_imbalance", self.phase_current_imbalance, lower=-0.5, upper=0.5)
        _check("microstep_table_error", self.microstep_table_error, lower=-0.2, upper=0.2)
        for name in ("bridge_resistance_ohm", "current_a"):
            _check(name, getattr(self, name), lower=0.0)
        _check("standstill_current_fraction", self.standstill_current_fraction, lower=0.0,
               upper=1.0)
        _check("fast_decay_fraction", self.fast_decay_fraction, lower=0.0, upper=1.0)


@dataclass(frozen=True)
class ScrewParams:
    """The coupling, ball screw and carriage in the simulator (rig ``[screw]``), in SI.

    A part of :class:`DriveParams` (``params.screw``); its fields are DriveParams'
    fields of the same names. All ``None`` geometry (the default): no screw, nothing
    checked; with a lead, making one checks the fields as DriveParams does and computes
    ``screw_inertia_kg_m2`` when it is None.
    """

    lead_m: float | None = None  #: lead [m]
    screw_length_m: float | None = None  #: span between supports [m]
    mounting: str | None = None  #: fixed-free | supported-supported | fixed-supported | fixed-fixed
    screw_diameter_m: float | None = None  #: nominal diameter (inertia, mass) [m]
    screw_root_diameter_m: float | None = None  #: root diameter (stiffness, bending) [m]
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA  #: [Pa] (THK, screw steel)
    density_kg_m3: float = STEEL_DENSITY_KG_M3  #: [kg/m^3] (THK catalogue value)
    shear_modulus_pa: float = STEEL_SHEAR_MODULUS_PA  #: [Pa] (steel, E / (2 (1 + 0.3)))
    screw_inertia_kg_m2: float | None = None  #: rho pi d^4 L / 32 of the nominal d [kg m^2]
    #: coupling inertia, split half to rotor, half to screw [kg m^2]; assumed 5e-6
    coupling_inertia_kg_m2: float = 5e-6
    #: coupling torsional stiffness K_C (eq. 3.1) [N m/rad]; assumed 1000 (small jaw /
    #: bellows coupling catalogue order of magnitude)
    coupling_stiffness_nm_per_rad: float = 1000.0
    #: damping ratio of the torsional (coupling + screw) spring [1]; assumed 0.02 (the
    #: thesis assumes 0; a little keeps the torsional mode from ringing forever)
    torsional_damping_ratio: float = 0.02
    #: screw bearing viscous damping C_BB (eq. 3.3) [N m s/rad]; assumed 5e-4
    screw_bearing_viscous_nm_s_per_rad: float = 5e-4
    #: screw bearing + seal dry drag [N m]; assumed 0.01 (preloaded thrust pair)
    screw_bearing_coulomb_nm: float = 0.01
    nut_efficiency: float = 0.9  #: forward nut efficiency eta (eq. 3.7) [1]
    #: nut axial stiffness [N/m]; assumed 1.5e8 (150 N/um, small ball nut)
    nut_axial_stiffness_n_per_m: float = 1.5e8
    #: thrust bearing axial stiffness [N/m]; assumed 2e8 (angular-contact pair)
    bearing_axial_stiffness_n_per_m: float = 2.0e8
    axial_damping_ratio: float = 0.05  #: damping ratio of the axial spring [1]; assumed
    carriage_mass_kg: float | None = None  #: carriage + nut + payload M_C (eq. 3.6) [kg]
    #: linear bearing damping C_LB (eq. 3.6) [N s/m]; assumed 20
    linear_bearing_damping_n_s_per_m: float = 20.0
    linear_bearing_friction_n: float = 1.0  #: linear bearing dry friction [N]; assumed
    carriage_start_m: float | None = None  #: nut distance from the motor-end bearing at t=0 [m]

    def __post_init__(self):
        self._validate()

    def _validate(self) -> None:
        if self.lead_m is None:
            return  # no screw
        for name in ("lead_m", "screw_length_m", "screw_diameter_m",
                     "screw_root_diameter_m", "youngs_modulus_pa", "density_kg_m3",
                     "shear_modulus_pa", "carriage_mass_kg", "coupling_inertia_kg_m2",
                     "coupling_stiffness_nm_per_rad", "nut_axial_stiffness_n_per_m",
                     "bearing_axial_stiffness_n_per_m"):
            _check(name, getattr(self, name), lower=0.0, strict=True)
        for name in ("torsional_damping_ratio", "screw_bearing_viscous_nm_s_per_rad",
                     "screw_bearing_coulomb_nm", "axial_damping_ratio",
                     "linear_bearing_damping_n_s_per_m", "linear_bearing_friction_n"):
            _check(name, getattr(self, name), lower=0.0)
        _check("nut_efficiency", self.nut_efficiency, lower=0.0, upper=1.0, strict=True)
        _check("carriage_start_m", self.carriage_start_m, lower=0.0,
               upper=self.screw_length_m)
        if self.screw_inertia_kg_m2 is None:
            object.__setattr__(self, "screw_inertia_kg_m2", screw_inertia(
                self.screw_diameter_m, self.screw_length_m, self.density_kg_m3))
        _check("screw_inertia_kg_m2", self.screw_inertia_kg_m2, lower=0.0, strict=True)


@dataclass(frozen=True)
class WhirlParams:
    """The screw's first bending mode and the frame it shakes, in the simulator, in SI.

    A part of :class:`DriveParams` (``params.whirl``); its fields are DriveParams'
    fields of the same names. The values left None (frequency, modal mass,
    eccentricity) follow from the screw, so DriveParams computes them; making one
    checks the fields as DriveParams does (only with a screw there).
    """

    lateral_frequency_hz: float | None = None  #: first bending mode (mechanics.beam) [Hz]
    #: damping ratio of the first bending mode [1]; assumed 0.02 (no measured value for
    #: this rig, none in the thesis): a bare steel shaft in rolling bearings is lightly
    #: damped; amplification factor 1/(2 zeta) = 25, far above API 684's 2.5 below
    #: which a critical speed counts as critically damped
    lateral_damping_ratio: float = 0.02
    #: unbalance eccentricity / bow e [m]; None: the residual unbalance of balance grade
    #: ``balance_grade_mm_s`` at the first critical speed, ``e = G / w_1``
    #: (ISO 21940-11; thesis rig: 6.3 mm/s / 232 rad/s = 27 um)
    unbalance_eccentricity_m: float | None = None
    #: ISO 21940-11 balance quality grade ``G = e w`` [mm/s]; 6.3 (G6.3: general machinery,
    #: machine-tool parts); used only when ``unbalance_eccentricity_m`` is None
    balance_grade_mm_s: float = 6.3
    lateral_modal_mass_kg: float | None = None  #: rho A L / 2 [kg]
    #: share of the modal elastic force ``m_q w_1^2 q`` the instrumented support reacts [1];
    #: 2/pi: the end shear of the supported-supported sine mode
    #: (``EI (pi/L)^3 q = (2/pi) m_q w_1^2 q``, ballscrew.support_reaction)
    support_force_fraction: float = 2.0 / math.pi
    #: effective mass the support reaction accelerates at the whirl frequency [kg]: the
    #: frame carrying the supports on its feet, above their mount frequency (mass line);
    #: assumed 15 kg: the thesis's frame is steel, chosen for its mass (section 4.1.1),
    #: about 2.9x (7850/2700 kg/m^3) an aluminium frame of the same size (~5 kg for a
    #: 1-2 m bench; the mass itself is not in the thesis). ``inf``: a rigidly grounded
    #: frame (the whirl then reaches the accelerometer only through the bearing block's
    #: own stiff mode)
    whirl_structure_mass_kg: float = 15.0

    def __post_init__(self):
        self._validate()

    def _validate(self) -> None:
        for name in ("lateral_damping_ratio", "support_force_fraction"):
            _check(name, getattr(self, name), lower=0.0)
        _check("balance_grade_mm_s", self.balance_grade_mm_s, lower=0.0)
        _check_mass("whirl_structure_mass_kg", self.whirl_structure_mass_kg)
        for name in ("lateral_frequency_hz", "lateral_modal_mass_kg"):
            if getattr(self, name) is not None:
                _check(name, getattr(self, name), lower=0.0, strict=True)
        if self.unbalance_eccentricity_m is not None:
            _check("unbalance_eccentricity_m", self.unbalance_eccentricity_m, lower=0.0)


@dataclass(frozen=True)
class StructureParams:
    """The bearing block the accelerometer sits on, in the simulator, in SI.

    A part of :class:`DriveParams` (``params.structure``); its fields are DriveParams'
    fields of the same names, and making one checks them as DriveParams does.
    """

    #: bearing block / frame mode seen by the accelerometer [Hz]; assumed 300
    structure_frequency_hz: float = 300.0
    structure_damping_ratio: float = 0.05  #: [1]; assumed
    structure_mass_kg: float = 1.0  #: effective mass of the bearing block [kg]; assumed
    #: force on the block per N m of motor reaction torque [N/(N m)]; assumed 5 (0.2 m lever)
    reaction_force_per_torque_n_per_nm: float = 5.0

    def __post_init__(self):
        self._validate()

    def _validate(self) -> None:
        for name in ("structure_frequency_hz", "structure_mass_kg"):
            _check(name, getattr(self, name), lower=0.0, strict=True)
        for name in ("structure_damping_ratio", "reaction_force_per_torque_n_per_nm"):
            _check(name, getattr(self, name), lower=0.0)


#: The groups of :class:`DriveParams`, by the attribute that gives each, in field order.
PARAM_GROUPS = MappingProxyType({"motor": MotorParams, "driver": DriverParams,
                                 "screw": ScrewParams, "whirl": WhirlParams,
                                 "structure": StructureParams})


@dataclass(frozen=True)
class _System:
    system: str  #: "motor" (stepper alone) or "drive" (stepper + screw + carriage)


# the bases in reverse: a dataclass takes its bases' fields from the last in the MRO to
# the first, so the fields stay in the order system, motor, driver, screw, whirl,
# structure (what the positional order and repr have always been)
@dataclass(frozen=True)
class DriveParams(StructureParams, WhirlParams, ScrewParams, DriverParams, MotorParams,
                  _System):
    """Every physical parameter of the simulated drive, in SI.

    Build it with :meth:`from_rig`; change any field with ``overrides`` there or with
    :meth:`replace`. Values the rig does not give take the typical values documented
    per field (marked *assumed*, with their source); they are what the thesis does not
    report. Screw fields are ``None`` when the rig has no ``[screw]``; they are unused
    when ``system == "motor"``.

    The fields come in groups, one frozen dataclass per part of the rig
    (:data:`PARAM_GROUPS`): :class:`MotorParams`, :class:`DriverParams`,
    :class:`ScrewParams`, :class:`WhirlParams` and :class:`StructureParams`, each
    defining and checking its own fields. ``params.motor`` ... give each group as
    its own object, :meth:`compose` builds the parameters from them, and every field
    is also an attribute of DriveParams itself (``params.rotor_inertia_kg_m2``), as
    :meth:`replace`, ``overrides`` and ``drive_overrides`` name them; the kernel's
    vector (:meth:`_vector`) is built from the fields.
    """

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_rig(cls, rig, system: str = "drive", **overrides) -> DriveParams:
        """Parameters of a rig (``vibelab.rig.Rig`` or a path to a rig.toml).

        Parameters
        ----------
        rig : Rig or str or os.PathLike
            The apparatus; its ``[motor]`` is required, ``[screw]`` for ``"drive"``.
        system : str
            ``"motor"`` or ``"drive"``.
        **overrides
            Any field of :class:`DriveParams`, in SI (e.g. ``supply_voltage_v=36.0``).

        Returns
        -------
        DriveParams

        Raises
        ------
        ParameterError
            ``rig`` is not a Rig or a path, the rig has no ``[motor]``, an unknown
            system or override, ``"drive"`` without a ``[screw]``, or a spec field
            whose ``sim=`` names a field this class does not have.

        Notes
        -----
        Each rig value reaches its field through one row of :data:`SPEC_FIELDS` (the
        rows of the rig's own spec classes, :func:`spec_fields`, from the metadata of
        their fields); a value the rig leaves out takes the row's fallback (a rule of
        the rig) or the field's documented *assumed* default; :data:`DERIVED_FIELDS`
        then sets the fields that follow from others; ``overrides`` come last. The rig
        values the
        simulator does not use are :data:`UNSIMULATED_SPEC_FIELDS`.
        """
        from ..io.manifests import load_rig
        from ..rig import Rig

        if not isinstance(rig, Rig):
            if not isinstance(rig, str | os.PathLike):
                raise ParameterError(
                    f"rig must be a vibelab.rig.Rig or a path, got {type(rig).__name__}",
                    hint="pass a Rig, or the path of a rig.toml")
            rig = load_rig(rig)
        if system not in SYSTEMS:
            raise ParameterError(f"system = {system!r} is not 'motor' or 'drive'",
                                 hint="use system='motor' (stepper alone) or 'drive'")
        if rig.motor is None:
            raise ParameterError("the rig has no [motor] section", path=rig.path,
                                 hint="add the motor's datasheet values under [motor]")
        if rig.screw is None and system == "drive":
            raise ParameterError(
                "system='drive' needs the rig's [screw] section", path=rig.path,
                hint="add [screw] to the rig.toml, or simulate system='motor'",
            )
        cls.check_fields(overrides)
        defaults = {f.name: f.default for f in dataclasses.fields(cls)}
        kw = {"system": system}
        for section in _SIMULATED_SECTIONS:
            spec = getattr(rig, section)
            if spec is None:
                continue  # no [screw]: its fields keep their None defaults
            # the spec's own rows: a subclass's new field reaches its DriveParams field
            for row in spec_fields(type(spec)):
                if row.param not in defaults:
                    raise ParameterError(
                        f"rig parameter [{section}] {row.spec} sets {cls.__name__} field "
                        f"{row.param!r}, which {cls.__name__} does not have",
                        hint=f"add the field {row.param} to {cls.__name__}, or correct "
                             f"spec_field(sim=...) of {type(spec).__name__}.{row.spec}")
                value = row.read(spec)
                if value is None:
                    value = (defaults[row.param] if row.fallback is None
                             else row.fallback(rig))
                kw[row.param] = value
        for name, (source, rule) in DERIVED_FIELDS.items():
            if source in kw:
                kw[name] = rule(kw[source])
        kw.update(overrides)
        return cls(**kw)

    @classmethod
    def check_fields(cls, names) -> None:
        """Refuse names that are not fields of :class:`DriveParams`.

        Parameters
        ----------
        names : iterable of str
            Field names, e.g. the keys of ``overrides`` or of ``drive_overrides``.

        Raises
        ------
        ParameterError
            Some name is not a string, or not a field (the message lists the valid ones).
        """
        valid = sorted(f.name for f in dataclasses.fields(cls))
        names = list(names)
        odd = [n for n in names if not isinstance(n, str)]
        if odd:
            raise ParameterError(f"DriveParams field names must be strings, got {odd!r}",
                                 hint=f"name the fields as strings, e.g. {valid[0]!r}")
        unknown = sorted(set(names) - set(valid))
        if unknown:
            raise ParameterError(f"unknown DriveParams field(s) {unknown}",
                                 hint=f"valid fields are {valid}")

    def replace(self, **changes) -> DriveParams:
        """A copy with ``changes`` (fields of :class:`DriveParams`), validated again.

        Derived screw values (screw inertia, lateral frequency, modal mass) are
        recomputed from the geometry unless given in ``changes``.

        Parameters
        ----------
        **changes
            New values of :class:`DriveParams` fields, by name, in the fields' SI units
            (e.g. ``supply_voltage_v=36.0``); the other fields keep this object's
            values. Changing the screw geometry (``screw_diameter_m``,
            ``screw_root_diameter_m``, ``screw_length_m``, ``mounting``,
            ``youngs_modulus_pa``, ``density_kg_m3``) resets the derived
            ``screw_inertia_kg_m2``, ``lateral_frequency_hz``,
            ``lateral_modal_mass_kg`` and ``unbalance_eccentricity_m`` to None
            (recomputed); changing ``lateral_frequency_hz`` or ``balance_grade_mm_s``
            resets ``unbalance_eccentricity_m``. A derived value given in ``changes``
            is kept as given. A group by its name (``driver=DriverParams(...)``, see
            :data:`PARAM_GROUPS`) changes the fields of it that differ from this
            object's.

        Returns
        -------
        DriveParams
            The new parameters; this object is unchanged.

        Raises
        ------
        ParameterError
            A name that is not a field (:meth:`check_fields`) or a group, a group of
            another class, a field given both by name and in its group, or a value the
            constructor refuses.
        """
        for name in [n for n in changes if n in PARAM_GROUPS]:
            part, group_cls = changes.pop(name), PARAM_GROUPS[name]
            if not isinstance(part, group_cls):
                raise ParameterError(
                    f"{name} must be a {group_cls.__name__}, got {type(part).__name__}",
                    hint=f"change params.{name} with dataclasses.replace and pass that")
            for f in dataclasses.fields(group_cls):
                value = getattr(part, f.name)
                if f.name in changes:
                    raise ParameterError(f"{f.name} is given both by name and in {name}=",
                                         hint=f"give {f.name} once")
                if value != getattr(self, f.name):
                    changes[f.name] = value
        self.check_fields(changes)
        derived = ("screw_inertia_kg_m2", "lateral_frequency_hz", "lateral_modal_mass_kg",
                   "unbalance_eccentricity_m")
        base = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        geometry = {"screw_diameter_m", "screw_root_diameter_m", "screw_length_m", "mounting",
                    "youngs_modulus_pa", "density_kg_m3"}
        if geometry & set(changes):
            for name in derived:
                base[name] = None
        if {"lateral_frequency_hz", "balance_grade_mm_s"} & set(changes):
            # the eccentricity of a balance grade follows the critical speed
            base["unbalance_eccentricity_m"] = None
        base.update(changes)
        return type(self)(**base)

    @classmethod
    def compose(cls, system: str, motor: MotorParams, driver: DriverParams | None = None,
                screw: ScrewParams | None = None, whirl: WhirlParams | None = None,
                structure: StructureParams | None = None) -> DriveParams:
        """The parameters made of their groups (the inverse of ``params.motor`` ...).

        Parameters
        ----------
        system : {"motor", "drive"}
            The motor alone, or with coupling, screw and carriage.
        motor : MotorParams
            The stepper.
        driver, screw, whirl, structure : group, optional
            The other groups (:class:`DriverParams`, :class:`ScrewParams`,
            :class:`WhirlParams`, :class:`StructureParams`); None (default): the
            group's defaults (no screw, for ``screw``).

        Returns
        -------
        DriveParams
            Every field of the groups, checked together (``system="drive"`` needs the
            screw; the bending mode follows from it where the whirl leaves it None).

        Raises
        ------
        ParameterError
            A group that is not of its class, or values the constructor refuses.
        """
        given = {"motor": motor, "driver": driver, "screw": screw, "whirl": whirl,
                 "structure": structure}
        kw = {"system": system}
        for name, group_cls in PARAM_GROUPS.items():
            part = given[name]
            if part is None and name != "motor":
                part = group_cls()
            if not isinstance(part, group_cls):
                raise ParameterError(
                    f"{name} must be a {group_cls.__name__}, got {type(part).__name__}",
                    hint=f"build it as {group_cls.__name__}(...), or take params.{name}")
            kw.update({f.name: getattr(part, f.name) for f in dataclasses.fields(group_cls)})
        return cls(**kw)

    def _group(self, group_cls):
        return group_cls(**{f.name: getattr(self, f.name)
                            for f in dataclasses.fields(group_cls)})

    @property
    def motor(self) -> MotorParams:
        """The stepper's fields as their own group (:class:`MotorParams`)."""
        return self._group(MotorParams)

    @property
    def driver(self) -> DriverParams:
        """The driver's fields as their own group (:class:`DriverParams`)."""
        return self._group(DriverParams)

    @property
    def screw(self) -> ScrewParams:
        """The coupling's, screw's and carriage's fields as a group (:class:`ScrewParams`)."""
        return self._group(ScrewParams)

    @property
    def whirl(self) -> WhirlParams:
        """The bending mode's and frame's fields as their own group (:class:`WhirlParams`)."""
        return self._group(WhirlParams)

    @property
    def structure(self) -> StructureParams:
        """The bearing block's fields as their own group (:class:`StructureParams`)."""
        return self._group(StructureParams)

    def __post_init__(self):
        if self.system not in SYSTEMS:
            raise ParameterError(f"system = {self.system!r} is not 'motor' or 'drive'")
        MotorParams._validate(self)
        DriverParams._validate(self)
        StructureParams._validate(self)
        if self.system == "drive":
            needed = ("lead_m", "screw_length_m", "mounting", "screw_diameter_m",
                      "screw_root_diameter_m", "carriage_mass_kg", "carriage_start_m")
            missing = [n for n in needed if getattr(self, n) is None]
            if missing:
                raise ParameterError(
                    f"system='drive' needs the screw field(s) {missing}",
                    hint="build the parameters with DriveParams.from_rig from a rig with [screw]",
                )
        if self.lead_m is not None:
            ScrewParams._validate(self)  # computes the screw inertia when None
            # the bending mode follows from the screw's geometry
            if self.lateral_frequency_hz is None:
                object.__setattr__(self, "lateral_frequency_hz", first_lateral_frequency(
                    self.screw_root_diameter_m, self.screw_length_m, self.mounting,
                    self.youngs_modulus_pa, self.density_kg_m3))
            if self.lateral_modal_mass_kg is None:
                object.__setattr__(self, "lateral_modal_mass_kg", lateral_modal_mass(
                    self.screw_diameter_m, self.screw_length_m, self.density_kg_m3))
            WhirlParams._validate(self)
            if self.unbalance_eccentricity_m is None:
                object.__setattr__(self, "unbalance_eccentricity_m", balance_grade_eccentricity(
                    self.balance_grade_mm_s, 2.0 * math.pi * self.lateral_frequency_hz))
                _check("unbalance_eccentricity_m", self.unbalance_eccentricity_m, lower=0.0)

    # ------------------------------------------------------------------ derived values
    # rotor_teeth and step_angle_rad: vibelab.rig.StepperGeometry
    @property
    def microstep_angle_rad(self) -> float:
        """Motor angle of one STEP pulse. [rad]"""
        return self.step_angle_rad / self.microsteps

    @property
    def holding_torque_nm(self) -> float:
        """``sqrt(2) K_m I_rated``: the two-phase-on peak static torque at rated current. [N m]"""
        return holding_torque(self.torque_constant_nm_per_a, self.rated_current_a)

    @property
    def peak_static_torque_nm(self) -> float:
        """Peak of the static torque-angle curve at the set-point, without detent. [N m]

        ``sqrt(2) K_m I`` in full step (two-phase-on), ``K_m I`` in microstep modes
        (:func:`vibelab.mechanics.stepper.peak_static_torque`).
        """
        return peak_static_torque(self.holding_torque_nm, self.microsteps,
                                  self.current_a / self.rated_current_a)

    @property
    def averaged_decay_conductance_s(self) -> float:
        """Back-EMF conductance ``g`` the averaged chopper uses. [S]

        ``decay_conductance_s`` if given, else ``g = t_slow / (2 L)`` with the slow-decay
        time per PWM period at standstill ``t_slow = (1 - f_fast) (1 - R I / V) / f_pwm``
        (``f_fast`` = 1 for fast decay, 0 for slow, ``fast_decay_fraction`` for mixed).

        Notes
        -----
        A fixed-frequency peak-current chopper regulates the peak; in slow decay the
        shorted winding's current falls by ``(R i + e) t_slow / L``, so the mean current
        is ``i_pk - (R i + e) t_slow / (2 L)``: it droops by ``e t_slow / (2 L)`` with the
        back EMF. In the two-phase torque this is ``-K_m^2 g w``, a viscous electrical
        damping (thesis rig, mixed decay 25 %: ``g`` = 2.1e-3 S, 8.5e-4 N m s/rad; the
        switching model's single-step ring-down decays at ``sigma`` = 11-14 1/s, i.e.
        9.5e-4 to 1.3e-3 N m s/rad less the bearings, tests/test_drive_physics.py).
        Fast decay through the diodes has no such droop (``g`` = 0): its ripple is set
        by the supply, not the back EMF.
        """
        if self.decay_conductance_s is not None:
            return self.decay_conductance_s
        fast = {"slow": 0.0, "fast": 1.0}.get(self.decay, self.fast_decay_fraction)
        duty = min(1.0, self.circuit_resistance_ohm * self.current_a / self.supply_voltage_v)
        t_slow = (1.0 - fast) * (1.0 - duty) / self.chopper_frequency_hz
        return t_slow / (2.0 * self.inductance_h)

    @property
    def circuit_resistance_ohm(self) -> float:
        """Phase circuit resistance: winding plus bridge on-resistance. [ohm]"""
        return self.resistance_ohm + self.bridge_resistance_ohm

    @property
    def circuit_time_constant_s(self) -> float:
        """``L / (R + R_bridge)`` of the phase circuit (winding + bridge). [s]

        Not :attr:`vibelab.rig.MotorSpec.electrical_time_constant_s`, the winding's
        own ``L / R``: the driver's bridge adds its on-resistance in series.
        """
        return self.inductance_h / self.circuit_resistance_ohm

    @property
    def gamma_m_per_rad(self) -> float | None:
        """Kinematic coupling ``gamma = lead / 2 pi`` (thesis eq. 3.5). [m/rad]"""
        return None if self.lead_m is None else kinematic_coupling(self.lead_m)

    @property
    def motor_side_inertia_kg_m2(self) -> float:
        """Inertia on the rotor node: rotor (+ half the coupling for the drive). [kg m^2]"""
        if self.system == "drive":
            return self.rotor_inertia_kg_m2 + 0.5 * self.coupling_inertia_kg_m2
        return self.rotor_inertia_kg_m2

    @property
    def screw_side_inertia_kg_m2(self) -> float | None:
        """Screw + half the coupling. [kg m^2]"""
        if self.screw_inertia_kg_m2 is None:
            return None
        return self.screw_inertia_kg_m2 + 0.5 * self.coupling_inertia_kg_m2

    @property
    def total_inertia_kg_m2(self) -> float:
        """All inertia seen by the rotor in the stiff limit (carriage reflected). [kg m^2]"""
        j = self.motor_side_inertia_kg_m2
        if self.system == "drive":
            j += self.screw_side_inertia_kg_m2 + self.carriage_mass_kg * self.gamma_m_per_rad**2
        return j

    def axial_chain(self, nut_position_m: float | None = None) -> tuple[float, float]:
        """Axial stiffness at the carriage [N/m] and the screw's effective axial mass [kg].

        :func:`vibelab.mechanics.screw.axial_chain` (shaft on the root diameter, thrust
        bearing(s) and nut in series; the shaft's mass on the nominal diameter, by
        Rayleigh) at ``nut_position_m`` (default: the carriage start), as the
        simulator uses it.

        Parameters
        ----------
        nut_position_m : float, optional
            Nut distance from the motor-end bearing. [m] None (default):
            :attr:`carriage_start_m`. Clipped to ``[x_min, L - x_min]`` with
            ``x_min = min(0.02 m, L / 4)`` of the screw length ``L``, so that no
            shaft segment has zero length.

        Returns
        -------
        k_ax : float
            Axial stiffness of shaft, bearing(s) and nut in series, at the carriage.
            [N/m]
        m_e : float
            Effective axial mass of the screw referred to the carriage. [kg]

        Raises
        ------
        ParameterError
            ``system="motor"``: the motor alone has no axial chain.
        """
        if self.system != "drive":
            raise ParameterError("the motor alone has no axial chain",
                                 hint="use DriveParams.from_rig(rig, system='drive')")
        x = self.carriage_start_m if nut_position_m is None else float(nut_position_m)
        xmin = min(0.02, 0.25 * self.screw_length_m)
        x = min(max(x, xmin), self.screw_length_m - xmin)
        ea = self.youngs_modulus_pa * math.pi * self.screw_root_diameter_m**2 / 4
        mpl = self.density_kg_m3 * math.pi * self.screw_diameter_m**2 / 4
        return axial_chain(x, self.screw_length_m, self.mounting == "fixed-fixed", ea,
                           self.nut_axial_stiffness_n_per_m,
                           self.bearing_axial_stiffness_n_per_m, mpl)

    def chain_frequencies(self, nut_position_m: float | None = None) -> np.ndarray:
        """The three natural frequencies of the simulated drive line, ascending. [Hz]

        :func:`vibelab.mechanics.screw.drive_chain_frequencies` of the rotor on its
        magnetic spring about the rest position (:meth:`holding_stiffness_nm_per_rad`),
        coupling and screw twist to the nut, screw and carriage with the screw's axial
        mass: the modes the simulator's drive has, small-signal.

        Parameters
        ----------
        nut_position_m : float, optional
            Nut distance from the motor-end bearing. [m] None (default):
            :attr:`carriage_start_m`. It sets the twisted length of the screw (coupling
            and shaft torsion in series) and, clipped as in :meth:`axial_chain`, the
            axial stiffness and mass.

        Returns
        -------
        ndarray, shape (3,)
            The natural frequencies, ascending. [Hz]

        Raises
        ------
        ParameterError
            ``system="motor"`` (:meth:`axial_chain`).
        """
        kax, me = self.axial_chain(nut_position_m)
        x = self.carriage_start_m if nut_position_m is None else float(nut_position_m)
        ksc = 1.0 / (1.0 / self.coupling_stiffness_nm_per_rad + x / (
            self.shear_modulus_pa * shaft_polar_moment(self.screw_root_diameter_m)))
        return drive_chain_frequencies(
            self.motor_side_inertia_kg_m2, self.screw_side_inertia_kg_m2,
            self.carriage_mass_kg, self.holding_stiffness_nm_per_rad(), ksc, kax,
            self.gamma_m_per_rad, me)

    def holding_stiffness_nm_per_rad(self) -> float:
        """Electromagnetic stiffness about the rest position of index 0. [N m/rad]

        ``N_r (T_pk - 4 T_d)`` two-phase-on (full step), ``N_r (T_pk + 4 T_d)`` at the
        one-phase-on index 0 of the microstep tables
        (:func:`vibelab.mechanics.stepper.motor_stiffness`).
        """
        return motor_stiffness(self.rotor_teeth, self.peak_static_torque_nm,
                                      self.detent_torque_nm, two_phase_on=self.microsteps == 1)

    # ------------------------------------------------------------------ kernel vector
    def _vector(self) -> np.ndarray:
        p = np.zeros(K.N_P)
        p[K.P_R] = self.circuit_resistance_ohm
        p[K.P_IOFF] = self.phase_current_offset_a
        p[K.P_IMB] = self.phase_current_imbalance
        p[K.P_TD1] = self.detent_electrical_harmonic_nm
        p[K.P_L] = self.inductance_h
        p[K.P_KM] = self.torque_constant_nm_per_a
        p[K.P_NR] = self.rotor_teeth
        p[K.P_THOFF] = rest_electrical_angle(self.microsteps) / self.rotor_teeth
        p[K.P_ISET] = self.current_a
        p[K.P_V] = self.supply_voltage_v
        p[K.P_JM] = self.motor_side_inertia_kg_m2
        p[K.P_BM] = self.motor_viscous_nm_s_per_rad
        p[K.P_TCM] = self.motor_coulomb_nm
        p[K.P_TDET] = self.detent_torque_nm
        p[K.P_TLOAD] = self.load_torque_nm
        p[K.P_EPS] = self.coulomb_smoothing_rad_s
        p[K.P_SSFRAC] = self.standstill_current_fraction
        p[K.P_SSDELAY] = self.standstill_delay_s
        p[K.P_ENABLED] = 1.0 if self.enabled else 0.0
        p[K.P_TAUC] = self.current_loop_time_constant_s
        p[K.P_TPWM] = 1.0 / self.chopper_frequency_hz
        p[K.P_FF] = {"slow": 0.0, "fast": 1.0}.get(self.decay, self.fast_decay_fraction)
        p[K.P_TOFF] = self.off_time_s
        p[K.P_FIXEDOFF] = 1.0 if self.chopper_mode == "fixed_off_time" else 0.0
        p[K.P_STEPANG] = self.step_angle_rad
        p[K.P_USTEPANG] = self.microstep_angle_rad
        # safe placeholders for the motor system (never used there)
        p[K.P_JS] = p[K.P_KC] = p[K.P_GJP] = p[K.P_EA] = 1.0
        p[K.P_KNUT] = p[K.P_KB] = p[K.P_LSCREW] = p[K.P_ETA] = p[K.P_GAMMA] = 1.0
        p[K.P_MC] = p[K.P_WL] = p[K.P_MQ] = 1.0
        p[K.P_XMIN] = 0.1
        if self.system == "drive":
            p[K.P_JS] = self.screw_side_inertia_kg_m2
            p[K.P_KC] = self.coupling_stiffness_nm_per_rad
            p[K.P_GJP] = self.shear_modulus_pa * shaft_polar_moment(self.screw_root_diameter_m)
            p[K.P_EA] = self.youngs_modulus_pa * math.pi * self.screw_root_diameter_m**2 / 4
            p[K.P_KNUT] = self.nut_axial_stiffness_n_per_m
            p[K.P_MPL] = self.density_kg_m3 * math.pi * self.screw_diameter_m**2 / 4
            p[K.P_KB] = self.bearing_axial_stiffness_n_per_m
            p[K.P_FIXFIX] = 1.0 if self.mounting == "fixed-fixed" else 0.0
            p[K.P_LSCREW] = self.screw_length_m
            p[K.P_XMIN] = min(0.02, 0.25 * self.screw_length_m)
            p[K.P_ZT] = self.torsional_damping_ratio
            p[K.P_ZA] = self.axial_damping_ratio
            p[K.P_CBB] = self.screw_bearing_viscous_nm_s_per_rad
            p[K.P_TCB] = self.screw_bearing_coulomb_nm
            p[K.P_ETA] = self.nut_efficiency
            p[K.P_GAMMA] = self.gamma_m_per_rad
            p[K.P_MC] = self.carriage_mass_kg
            p[K.P_CLB] = self.linear_bearing_damping_n_s_per_m
            p[K.P_FCL] = self.linear_bearing_friction_n
            p[K.P_X0] = self.carriage_start_m
            p[K.P_WL] = 2.0 * math.pi * self.lateral_frequency_hz
            p[K.P_ZL] = self.lateral_damping_ratio
            p[K.P_ECC] = self.unbalance_eccentricity_m
            p[K.P_MQ] = self.lateral_modal_mass_kg
            p[K.P_SUPFRAC] = self.support_force_fraction
            p[K.P_INVMW] = 1.0 / self.whirl_structure_mass_kg  # 0 for inf: grounded
        p[K.P_WB] = 2.0 * math.pi * self.structure_frequency_hz
        p[K.P_ZB] = self.structure_damping_ratio
        p[K.P_MB] = self.structure_mass_kg
        p[K.P_REACT] = self.reaction_force_per_torque_n_per_nm
        p[K.P_GDEC] = self.averaged_decay_conductance_s
        return p


def _check_mass(name, value):
    """A positive mass [kg]; ``inf`` allowed (rigid ground)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    if not value > 0 or math.isnan(value):
        raise ParameterError(f"{name} must be > 0 (or inf for a grounded frame), got {value!r}",
                             hint="DriveParams values are SI")


def _check(name, value, lower=None, upper=None, strict=False):
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    if lower is not None and (value <= lower if strict else value < lower):
        raise ParameterError(f"{name} must be {'>' if strict else '>='} {lower}, got {value!r}",
                             hint="DriveParams values are SI")
    if upper is not None and value > upper:
        raise ParameterError(f"{name} must be <= {upper}, got {value!r}")


# --------------------------------------------------------------------------- schedule
@dataclass(frozen=True)
class StepSchedule:
    """The STEP/DIR pulses the firmware sends to the driver.

    Parameters
    ----------
    times : array_like
        Pulse times, sorted (non-decreasing). [s]
    directions : array_like or int
        +1 or -1 per pulse (DIR line); a scalar applies to every pulse. [1]

    Notes
    -----
    One pulse advances the driver by one microstep (``DriveParams.microsteps``), i.e.
    the motor by ``DriveParams.microstep_angle_rad``. The simulator applies each pulse
    exactly at its time (the integration step is split there).
    """

    times: np.ndarray
    directions: np.ndarray = 1

    def __post_init__(self):
        # array methods, not np.all/np.diff: a closed loop builds one schedule per
        # feedback period, and the function wrappers cost more than the checks
        t = np.array(self.times, dtype=np.float64).ravel()
        if t.size and not np.isfinite(t).all():
            raise ParameterError("StepSchedule times must be finite",
                                 hint="remove NaN/inf pulse times")
        if t.size > 1 and (t[1:] < t[:-1]).any():
            raise ParameterError("StepSchedule times must be sorted",
                                 hint="sort the pulse times (np.sort) before building the schedule")
        d = np.asarray(self.directions)
        if d.ndim == 0:
            d = np.full(t.size, int(d), dtype=np.int64)
        d = np.array(d, dtype=np.int64).ravel()
        if d.size != t.size:
            raise ParameterError(
                f"StepSchedule has {t.size} time(s) but {d.size} direction(s)",
                hint="give one direction per pulse, or one for all")
        if d.size and (np.abs(d) != 1).any():
            raise ParameterError("StepSchedule directions must be +1 or -1",
                                 hint="the DIR line is +1 (forward) or -1 (reverse)")
        t.flags.writeable = False
        d.flags.writeable = False
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "directions", d)

    def __len__(self) -> int:
        return self.times.size

    @classmethod
    def empty(cls) -> StepSchedule:
        """No pulses (the motor holds its position)."""
        return cls(np.zeros(0), np.zeros(0, dtype=np.int64))

    @classmethod
    def linear_ramp(cls, v0_rad_s: float, v1_rad_s: float, ramp_rate_rad_s2: float,
                    pulse_angle_rad: float, t0: float = 0.0,
                    hold_s: float = 0.0) -> StepSchedule:
        """Ideal pulses of a linear velocity ramp (exact times, no firmware effects).

        Parameters
        ----------
        v0_rad_s, v1_rad_s : float
            Start and end velocity, ``0 <= v0 < v1``. [rad/s]
        ramp_rate_rad_s2 : float
            Acceleration. [rad/s^2]
        pulse_angle_rad : float
            Motor angle per pulse (``DriveParams.microstep_angle_rad``). [rad]
        t0 : float
            Time of the ramp start. [s]
        hold_s : float
            Time to continue at ``v1`` after the ramp. [s]

        Notes
        -----
        Pulse ``n`` (1-based) at ``t_n = (-f0 + sqrt(f0^2 + 2 a n)) / a`` with
        ``f0 = v0 / alpha`` and ``a`` the ramp in pulses/s^2 (Atmel AVR446). The
        firmware's timer and loop effects are in ``vibelab.drive.firmware``.
        """
        if not (0 <= v0_rad_s < v1_rad_s) or ramp_rate_rad_s2 <= 0 or pulse_angle_rad <= 0:
            raise ParameterError(
                "linear_ramp needs 0 <= v0_rad_s < v1_rad_s, ramp_rate_rad_s2 > 0 and "
                f"pulse_angle_rad > 0, got {v0_rad_s}, {v1_rad_s}, {ramp_rate_rad_s2}, "
                f"{pulse_angle_rad}")
        f0 = v0_rad_s / pulse_angle_rad
        f1 = v1_rad_s / pulse_angle_rad
        a = ramp_rate_rad_s2 / pulse_angle_rad
        n_ramp = int(math.floor((f1 * f1 - f0 * f0) / (2 * a)))
        n = np.arange(1, n_ramp + 1, dtype=np.float64)
        t = (-f0 + np.sqrt(f0 * f0 + 2 * a * n)) / a
        if hold_s > 0:
            # then one pulse every 1/f1 after the last ramp pulse
            last = t[-1] if t.size else 0.0
            t = np.concatenate([t, last + np.arange(1, int(hold_s * f1) + 1) / f1])
        return cls(t0 + t, 1)


# --------------------------------------------------------------------------- state
_STATE_NAMES = ("motor_angle", "motor_velocity", "phase_a_current", "phase_b_current",
                "screw_angle", "screw_velocity", "carriage_position", "carriage_velocity",
                "whirl_displacement", "whirl_velocity", "structure_displacement",
                "structure_velocity", "energy_electrical", "energy_copper", "energy_friction",
                "last_pulse_time", "_stall", "phase_a_voltage", "phase_b_voltage",
                "accel_structure", "_toff_a", "_toff_b", "_am", "_as", "_ac", "_qa", "_ya",
                "motor_torque", "_dm", "_dc", "_da", "_ds", "_dl", "_fsal")
assert len(_STATE_NAMES) == K.N_S


@dataclass(frozen=True)
class DriveState:
    """The complete state of the simulated drive at time ``t``.

    Pass ``traj.final_state`` as ``initial_state`` (with ``t_start=traj.t_end``) to
    continue a simulation; the result equals one long run. Physical values are
    available as attributes (``motor_angle`` [rad], ``motor_velocity`` [rad/s],
    ``phase_a_current`` [A], ``screw_angle``, ``carriage_position`` [m], the cumulative
    ``energy_*`` terms [J] ...); ``microstep_index`` is the driver's counter (the
    cumulative pulses with their DIR sign).
    """

    t: float  #: time [s]
    step_index: int  #: integration step count: t = step_index * dt
    dt: float  #: integration step [s]
    system: str
    chopper: str
    microstep_index: int
    values: np.ndarray = field(repr=False)  #: float state vector (read-only)
    modes: tuple = (0, 0, -1)  #: switching chopper: phase A/B modes, PWM period index

    def __getattr__(self, name):
        # only called when normal lookup fails: the named state values
        values = self.__dict__.get("values")
        if values is not None and name in _STATE_NAMES and not name.startswith("_"):
            return float(values[_STATE_NAMES.index(name)])
        raise AttributeError(f"DriveState has no attribute {name!r}")

    @property
    def stall_time(self) -> float | None:
        """First pole slip, ever: the rotor 4 full steps from the command. [s]"""
        v = float(self.values[_STATE_NAMES.index("_stall")])
        return None if math.isnan(v) else v

    def commanded(self, params: DriveParams) -> float:
        """Commanded motor angle ``microstep_index * params.microstep_angle_rad``. [rad]

        Parameters
        ----------
        params : DriveParams
            The parameters the state is simulated with (their microstep angle [rad]).

        Returns
        -------
        float
            The angle the pulses issued so far command, from the rest position of
            index 0. [rad]
        """
        return self.microstep_index * params.microstep_angle_rad

    @classmethod
    def at_rest(cls, params: DriveParams, *, t: float = 0.0, dt: float | None = None,
                chopper: str = "averaged", currents: str = "setpoint",
                microstep_index: int = 0, fs_out: float = 1000.0) -> DriveState:
        """The drive at rest in the equilibrium of ``microstep_index``.

        Parameters
        ----------
        params : DriveParams
        t : float
            Time of the state (on the integration grid ``k dt``). [s]
        dt : float, optional
            Integration step (default: as :func:`simulate` chooses for ``fs_out``). [s]
        chopper : str
            Chopper the state will be simulated with.
        currents : str
            ``"setpoint"`` (the phase currents already at their set-points) or ``"zero"``
            (driver just enabled: currents start at 0 A).
        microstep_index : int
            Driver counter; the rotor rests at ``microstep_index * microstep angle``
            (detent ignored, exact without it).
        fs_out : float
            Output rate used to choose the default ``dt``. [Hz]
        """
        _check_chopper(chopper)
        if currents not in ("setpoint", "zero"):
            raise ParameterError(f"currents = {currents!r} is not 'setpoint' or 'zero'")
        dt = _choose_dt(params, chopper, fs_out, dt)
        k = _grid_index(t, dt, "t")
        x = np.zeros(K.N_S)
        x[K.S_TH] = microstep_index * params.microstep_angle_rad
        if params.system == "drive":
            x[K.S_THS] = x[K.S_TH]
            x[K.S_XC] = params.carriage_start_m + params.gamma_m_per_rad * x[K.S_THS]
        if currents == "setpoint" and params.enabled:
            a, b = distorted_table(params.microsteps, params.microstep_table_error)
            kk = microstep_index % a.size
            x[K.S_IA] = params.current_a * a[kk]
            x[K.S_IB] = params.current_a * b[kk]
        x[K.S_VA] = params.circuit_resistance_ohm * x[K.S_IA]
        x[K.S_VB] = params.circuit_resistance_ohm * x[K.S_IB]
        x[K.S_TLAST] = k * dt
        x[K.S_STALL] = np.nan
        x[K.S_TOFFA] = x[K.S_TOFFB] = -np.inf
        x[K.S_FSAL] = 0.0
        x.flags.writeable = False
        return cls(t=k * dt, step_index=k, dt=dt, system=params.system, chopper=chopper,
                   microstep_index=int(microstep_index), values=x)


# --------------------------------------------------------------------------- trajectory
_ARRAYS = ("t", "motor_angle", "motor_velocity", "commanded_angle", "commanded_microsteps",
           "phase_a_current", "phase_b_current", "phase_a_voltage", "phase_b_voltage",
           "motor_torque", "screw_angle", "screw_velocity", "carriage_position",
           "carriage_velocity", "lateral_displacement", "accel_structure",
           "energy_electrical", "energy_copper", "energy_friction", "energy_kinetic",
           "energy_stored")

_UNITS = {"t": "s", "motor_angle": "rad", "motor_velocity": "rad/s", "commanded_angle": "rad",
          "commanded_microsteps": "step", "phase_a_current": "A", "phase_b_current": "A",
          "phase_a_voltage": "V", "phase_b_voltage": "V", "motor_torque": "N m",
          "screw_angle": "rad", "screw_velocity": "rad/s", "carriage_position": "m",
          "carriage_velocity": "m/s", "lateral_displacement": "m", "accel_structure": "m/s^2",
          "energy_electrical": "J",
          "energy_copper": "J", "energy_friction": "J", "energy_kinetic": "J",
          "energy_stored": "J"}


@dataclass(frozen=True)
class Trajectory:
    """The simulated truth, sampled at ``fs_out`` (instantaneous samples, like a DAQ).

    Sample ``j`` is the state at ``t[j] = t_start + j / fs_out``, ``t_start <= t < t_end``.
    Arrays (read-only, SI): ``motor_angle`` [rad] (from the rest position of index 0),
    ``motor_velocity`` [rad/s], ``commanded_angle`` [rad] (pulses x microstep angle),
    ``commanded_microsteps`` [step], ``phase_a/b_current`` [A], ``phase_a/b_voltage``
    [V] (the bridge voltage being applied at that instant; PWM levels for the
    switching chopper), ``motor_torque`` [N m] (electromagnetic incl. detent), and for
    ``system="drive"`` ``screw_angle``, ``screw_velocity``, ``carriage_position`` [m]
    (nut distance from the motor-end bearing), ``carriage_velocity`` [m/s] (``None``
    for the motor alone), and ``lateral_displacement`` [m] (the first bending mode's
    modal coordinate: the screw's whirl deflection at its antinode).
    ``accel_structure`` [m/s^2] is the true structural acceleration at the bearing
    accelerometer (whirl + the motor's reaction; motor alone: reaction only).
    Energies [J], cumulative since the first state of the chain
    (``DriveState.at_rest``): ``energy_electrical`` (``int v i``),
    ``energy_copper`` (``int R i^2``), ``energy_friction`` (every mechanical loss and
    the load's work), and instantaneous ``energy_kinetic`` and ``energy_stored``
    (magnetic, detent and elastic potential).
    """

    params: DriveParams
    chopper: str
    fs_out: float
    dt: float
    t_start: float
    t_end: float
    t: np.ndarray
    motor_angle: np.ndarray
    motor_velocity: np.ndarray
    commanded_angle: np.ndarray
    commanded_microsteps: np.ndarray
    phase_a_current: np.ndarray
    phase_b_current: np.ndarray
    phase_a_voltage: np.ndarray
    phase_b_voltage: np.ndarray
    motor_torque: np.ndarray
    screw_angle: np.ndarray | None
    screw_velocity: np.ndarray | None
    carriage_position: np.ndarray | None
    carriage_velocity: np.ndarray | None
    lateral_displacement: np.ndarray | None
    accel_structure: np.ndarray
    energy_electrical: np.ndarray
    energy_copper: np.ndarray
    energy_friction: np.ndarray
    energy_kinetic: np.ndarray
    energy_stored: np.ndarray
    #: first time in this run |commanded - actual| >= 4 full steps (a pole slip) [s]
    stall_time: float | None
    final_state: DriveState = field(repr=False)
    #: True when :func:`simulate_batch` stopped the run early (its ``stop_on_stall`` or
    #: ``stop_lag_steps``): the arrays and ``t_end`` end where it stopped
    stopped_early: bool = False

    @property
    def system(self) -> str:
        return self.params.system

    @property
    def stalled(self) -> bool:
        """True if the rotor lost synchronism in this run (a pole slip, 4 full steps)."""
        return self.stall_time is not None

    def energy_residual(self) -> np.ndarray:
        """Energy balance residual since the first sample. [J]

        ``dE_el - dE_cu - dE_friction - dE_kinetic - dE_stored``: zero for an exact
        integrator; see ``docs/simulator.md``.
        """
        d = lambda a: a - a[0]  # noqa: E731
        return (d(self.energy_electrical) - d(self.energy_copper) - d(self.energy_friction)
                - d(self.energy_kinetic) - d(self.energy_stored))

    def to_frame(self):
        """A pandas DataFrame indexed by ``t`` [s], one column per array (units in ``attrs``)."""
        import pandas as pd

        cols = {n: getattr(self, n) for n in _ARRAYS[1:] if getattr(self, n) is not None}
        frame = pd.DataFrame(cols, index=pd.Index(self.t, name="t"))
        frame.attrs["units"] = {n: _UNITS[n] for n in cols}
        frame.attrs["stall_time"] = self.stall_time
        return frame

    def plot(self, ax=None):
        """Commanded and actual motor (and screw) angle, and the phase currents, vs time.

        Without ``ax``: a new figure with two axes (angle above, currents below). With
        ``ax``: the angles on it and the currents on a twin axis. Returns the angle axes.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw the angles [rad] on; the phase currents [A] go on a twin axis
            (``ax.twinx()``). None (default): a new figure, angles above, currents
            below.

        Returns
        -------
        matplotlib.axes.Axes
            The axes of the angles.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, (ax, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
        else:
            ax2 = ax.twinx()
        ax.plot(self.t, self.commanded_angle, label="commanded", lw=1)
        ax.plot(self.t, self.motor_angle, label="motor", lw=1)
        if self.screw_angle is not None:
            ax.plot(self.t, self.screw_angle, label="screw", lw=1)
        if self.stall_time is not None:
            ax.axvline(self.stall_time, color="r", ls="--", label="stall")
        ax.set_ylabel("angle [rad]")
        ax.legend(loc="best")
        ax2.plot(self.t, self.phase_a_current, lw=0.8, label="i_A")
        ax2.plot(self.t, self.phase_b_current, lw=0.8, label="i_B")
        ax2.set_ylabel("current [A]")
        ax2.set_xlabel("t [s]")
        return ax


# --------------------------------------------------------------------------- simulate
def kernel_cached() -> bool:
    """Whether numba's on-disk cache holds the simulator's compiled kernel.

    Returns
    -------
    bool
        True when the integrator (:mod:`vibelab.drive._kernel`), the compiled PPF
        (:func:`vibelab.drive.firmware.run_ppf`) and the compiled closed loop
        (:func:`vibelab.drive.closed_loop.run_closed_loop`) have been compiled for this source
        before (in ``__pycache__`` next to them, or ``NUMBA_CACHE_DIR``), so the first
        simulation loads them in about a second; False when it will compile one first
        (kernel 10-30 s, PPF ~6 s of CPU on a 2-core machine). True as well when numba's
        cache cannot be inspected (nothing known to announce).

    Notes
    -----
    Reads numba's cache index of each without compiling anything; an index is empty
    when the source changed since it was written (numba's own staleness test). For
    the command line to say once that it is compiling: library code prints nothing.
    """
    from . import _closed_loop_kernel, _ppf_kernel

    try:
        return all(bool(f._cache._cache_file._load_index())
                   for f in (K.run, _ppf_kernel._ppf_run_core,
                             _closed_loop_kernel.cache_probe()))
    except Exception:  # numba's cache layout is not public API: do not guess
        return True


def _check_chopper(chopper):
    if chopper not in CHOPPERS:
        raise ParameterError(f"chopper = {chopper!r} is not a chopper model",
                             hint=f"use one of {list(CHOPPERS)}")


def _choose_dt(params: DriveParams, chopper: str, fs_out: float, dt: float | None) -> float:
    """The integration step: ``dt`` checked, or the default; it divides ``1/fs_out``."""
    period = 1.0 / fs_out
    if dt is None:
        dt_max = DEFAULT_DT_S
        if chopper == "switching":
            dt_max = min(dt_max, 1.0 / (params.chopper_frequency_hz * SWITCHING_STEPS_PER_PERIOD))
        m = max(1, math.ceil(period / dt_max - 1e-9))
        return period / m
    if isinstance(dt, bool) or not isinstance(dt, int | float) or not (dt > 0) \
            or not math.isfinite(dt):
        raise ParameterError(f"dt must be a positive step in s, got {dt!r}")
    m = period / dt
    if abs(m - round(m)) > 1e-6 * m or round(m) < 1:
        m_ok = max(1, math.ceil(m))
        raise ParameterError(
            f"dt = {dt!r} s does not divide the output period 1/fs_out = {period!r} s",
            hint=f"use dt = {period / m_ok!r} (or any 1/(fs_out n))")
    return period / round(m)


def _grid_index(t: float, dt: float, name: str) -> int:
    k = round(t / dt)
    if abs(k * dt - t) > 1e-9 * max(dt, abs(t)):
        raise ParameterError(f"{name} = {t!r} s is not on the integration grid k*dt (dt = {dt!r})",
                             hint="start at a multiple of the output period 1/fs_out")
    return int(k)


def simulate(params: DriveParams, schedule: StepSchedule, t_end: float, *,
             fs_out: float = 1000.0, dt: float | None = None, chopper: str = "averaged",
             initial_state: DriveState | None = None, t_start: float = 0.0,
             progress: Callable[[float], None] | None = None) -> Trajectory:
    """Simulate the drive under a STEP/DIR pulse schedule.

    Parameters
    ----------
    params : DriveParams
        The drive (:meth:`DriveParams.from_rig`).
    schedule : StepSchedule
        Pulses; those before ``t_start`` (already in ``initial_state``) and from the
        end of the run on are ignored.
    t_end : float
        End time; rounded **up** to the output grid ``t_start + n / fs_out``
        (``Trajectory.t_end`` is the value used). [s]
    fs_out : float
        Output sample rate (instantaneous samples). [Hz]
    dt : float, optional
        Integration step; it must divide ``1 / fs_out``. Default ``DEFAULT_DT_S``
        (50 us) for the averaged, ideal and "none" choppers, and 1/40 of the PWM
        period for the switching chopper, each reduced to divide ``1/fs_out``. [s]
    chopper : str
        ``"averaged"``, ``"switching"``, ``"ideal"`` or ``"none"``
        (:mod:`vibelab.drive.driver`).
    initial_state : DriveState, optional
        State to start from (``traj.final_state`` of a previous run, same ``dt``,
        chopper and system). Default: at rest at index 0, currents at set-point.
    t_start : float
        Start time; must equal ``initial_state.t`` when that is given. [s]
    progress : callable, optional
        Called with the fraction done (0..1) as the run proceeds (for a progress bar).

    Returns
    -------
    Trajectory

    Raises
    ------
    ParameterError
        Bad arguments, or an ``initial_state`` that does not fit.
    SimulationError
        The integration diverged (non-finite state).

    Notes
    -----
    Models: :mod:`vibelab.drive.stepper`, :mod:`vibelab.drive.driver`,
    :mod:`vibelab.drive.ballscrew`; integrator: :mod:`vibelab.drive._kernel` (phase
    circuits solved in closed form with the back EMF held over each step, velocity
    Verlet mechanics, pulses applied at their times). Loss of synchronism
    (``Trajectory.stall_time``) is the first pole slip: the rotor a whole electrical
    cycle (4 full steps) from the commanded angle.
    """
    run = _prepare(params, schedule, t_end, fs_out=fs_out, dt=dt, chopper=chopper,
                   initial_state=initial_state, t_start=t_start)
    # run in blocks (progress), the state carried exactly: same result as one call
    block = run.n_out if progress is None else max(1, min(run.n_out, 2000))
    out, n_out = _integrate(run, block, progress=progress)
    _check_finite(run)
    # the columns at once: one transposed copy, then a read-only view per array
    cols = np.ascontiguousarray(out.T)
    cols.flags.writeable = False
    return _trajectory(run, n_out, cols.__getitem__)


def _per_run(name: str, value, kind, what: str):
    """``(values, is_sequence)``: a sequence as given, or one ``kind`` (or None) for all."""
    if value is None or isinstance(value, kind):
        return [value], False
    if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
        raise ParameterError(
            f"{name} must be {what} or a sequence of them, got {type(value).__name__}",
            hint="pass one value per run, or one for all runs")
    return list(value), True


def simulate_batch(params, schedules, t_end, *, fs_out: float = 1000.0,
                   dt: float | None = None, chopper: str = "averaged",
                   initial_states=None, t_start=0.0, stop_on_stall: bool = False,
                   stop_lag_steps: float | None = None, check_every_s: float = 0.05,
                   threads: int | None = None, executor=None,
                   chunks: int | None = None, outputs=None) -> list[Trajectory]:
    """Simulate many runs at once, in parallel; each exactly as :func:`simulate` would.

    A population of rigs (one :class:`DriveParams` per run), the motions of a suite (one
    :class:`StepSchedule` per run), or both: an argument given once applies to every run,
    a sequence gives one value per run (all sequences of one length). The Python set-up
    of a run (parameter vector, microstep tables, rest state) is paid once per distinct
    ``params`` object, and the compiled kernel integrates the runs on ``threads`` threads
    side by side (it releases the GIL). A run that has lost synchronism can stop there
    (``stop_on_stall``, ``stop_lag_steps``) instead of simulating the rest of its record.

    Parameters
    ----------
    params : DriveParams or sequence of DriveParams
        The drive of each run (:meth:`DriveParams.from_rig`).
    schedules : StepSchedule or sequence of StepSchedule
        The pulses of each run (``PulseTrain.to_schedule()`` for the firmware's).
    t_end : float or sequence of float
        End time of each run, rounded up to its output grid as in :func:`simulate`. [s]
    fs_out : float
        Output sample rate, the same for every run. [Hz]
    dt : float, optional
        Integration step, as in :func:`simulate` (the same for every run). [s]
    chopper : str
        Chopper model of every run (:func:`simulate`).
    initial_states : DriveState or sequence of DriveState or None, optional
        State each run starts from (None: at rest at ``t_start``), as ``initial_state``
        of :func:`simulate`.
    t_start : float or sequence of float
        Start time of each run; must equal its initial state's ``t`` when one is given. [s]
    stop_on_stall : bool
        Stop a run once it has lost synchronism (a pole slip, :attr:`Trajectory.stall_time`)
        instead of simulating the rest of its record. Off by default. Only where the
        first slip is the answer: a jump that slips in its transient can lock in again
        at its target (which the thesis counted as survived), and a drive's ramp can
        slip crossing a low-speed resonance long before its stall velocity.
    stop_lag_steps : float, optional
        Stop a run once, at an output sample, its rotor is this many full steps or more
        from the commanded angle (a verification motion that has failed). [step]
        None (default): no such stop.
    check_every_s : float
        How often (simulated time) the stop conditions are checked; a stopped run ends at
        most this long after its condition was met. Used only with a stop condition. [s]
    threads : int, optional
        Threads integrating runs side by side. None: one per core this process may use
        (``os.sched_getaffinity``); with an ``executor``, threads per chunk (default 1).
    executor : concurrent.futures.Executor or distributed.Client, optional
        Spread the runs over processes or machines: the batch is cut into ``chunks``
        consecutive pieces, each submitted as ``executor.submit(simulate_batch, ...)``
        (a ``ProcessPoolExecutor``, the pool :mod:`vibelab.pipeline` uses, or a Dask
        ``Client``: the scheduler ``identify --scheduler`` uses). None: this process.
    chunks : int, optional
        Pieces the batch is cut into for the ``executor`` (default: 4 per core of this
        machine, at most one per run).
    outputs : sequence of str, optional
        Lean results: only these arrays of each :class:`Trajectory` (names of its
        fields, e.g. ``("motor_angle", "commanded_angle")``; :data:`OUTPUTS`), the others
        None; ``t``, ``stall_time`` and ``final_state`` are always there. None
        (default): every array.

    Returns
    -------
    list of Trajectory
        One per run, in order. Without a stop condition each is bit-identical to
        ``simulate(params_i, schedules_i, t_end_i, ...)``; a run stopped early has
        ``stopped_early`` True, and its arrays, ``t_end`` and ``final_state`` end where it
        stopped (identical to :func:`simulate` up to that ``t_end``). A run's arrays are
        read-only views of one array of its own (one copy for all its columns, or for
        the ``outputs`` asked for, which equal the full run's bit for bit).

    Raises
    ------
    ParameterError
        Sequences of different lengths, an empty batch, a bad ``stop_on_stall``,
        ``stop_lag_steps``, ``check_every_s``, ``threads``, ``chunks``, ``outputs`` (a
        name that is not an array of :class:`Trajectory`) or ``executor`` (no
        ``submit``), or any argument :func:`simulate` refuses (the message names the
        run).
    SimulationError
        A run's integration diverged (non-finite state); the message names the run.

    Notes
    -----
    Each run is integrated by the very function :func:`simulate` calls (the compiled
    kernel of :mod:`vibelab.drive._kernel`, the same machine code), in blocks of
    ``check_every_s`` when a stop condition is set, the state carried exactly between
    blocks. That is what makes the results bit-identical: a copy of the kernel inlined
    into a compiled ``prange`` loop is optimised again under its fast-math flags and
    was measured to differ from single runs (by ~1e-34 rad at rest). Runs are
    independent, so the threads change no result. A stop condition only ends a record
    sooner: what was simulated is unchanged. ``stop_lag_steps = 4`` approximates the
    pole slip at the output samples; ``stop_on_stall`` uses the kernel's own test at
    every step.
    """
    number = int | float | np.floating
    p_list, p_seq = _per_run("params", params, DriveParams, "a DriveParams")
    s_list, s_seq = _per_run("schedules", schedules, StepSchedule, "a StepSchedule")
    te_list, te_seq = _per_run("t_end", t_end, number, "a time in s")
    is_list, is_seq = _per_run("initial_states", initial_states, DriveState, "a DriveState")
    ts_list, ts_seq = _per_run("t_start", t_start, number, "a time in s")
    lengths = {name: len(v) for name, v, seq in (
        ("params", p_list, p_seq), ("schedules", s_list, s_seq), ("t_end", te_list, te_seq),
        ("initial_states", is_list, is_seq), ("t_start", ts_list, ts_seq)) if seq}
    if len(set(lengths.values())) > 1:
        raise ParameterError(
            f"simulate_batch got sequences of different lengths {lengths}",
            hint="give one value per run in every sequence, or one value for all runs")
    n = next(iter(lengths.values())) if lengths else 1
    if n == 0:
        raise ParameterError("simulate_batch got an empty batch",
                             hint="pass at least one DriveParams and StepSchedule")

    def each(values):
        return values if len(values) == n else values * n

    p_list, s_list, te_list, is_list, ts_list = map(each, (p_list, s_list, te_list, is_list,
                                                           ts_list))
    for name, flag in (("stop_on_stall", stop_on_stall),):
        if not isinstance(flag, bool | np.bool_):
            raise ParameterError(f"{name} must be True or False, got {flag!r}")
    lag_steps = 0.0
    if stop_lag_steps is not None:
        if isinstance(stop_lag_steps, bool) or not isinstance(stop_lag_steps, int | float) \
                or not (math.isfinite(stop_lag_steps) and stop_lag_steps > 0):
            raise ParameterError(
                f"stop_lag_steps must be a positive number of full steps, got "
                f"{stop_lag_steps!r}", hint="e.g. stop_lag_steps=2.0, or None for no stop")
        lag_steps = float(stop_lag_steps)
    if isinstance(check_every_s, bool) or not isinstance(check_every_s, int | float) \
            or not (math.isfinite(check_every_s) and check_every_s > 0):
        raise ParameterError(f"check_every_s must be a positive time in s, got "
                             f"{check_every_s!r}", hint="e.g. check_every_s=0.01")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int)
                                or threads < 1):
        raise ParameterError(f"threads must be a positive integer, got {threads!r}",
                             hint="e.g. threads=2, or None for one per core")
    if chunks is not None and (isinstance(chunks, bool) or not isinstance(chunks, int)
                               or chunks < 1):
        raise ParameterError(f"chunks must be a positive integer, got {chunks!r}",
                             hint="e.g. chunks=8, or None for 4 per core")
    columns = _output_columns(outputs)
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise ParameterError(
            f"executor must have a submit method, got {type(executor).__name__}",
            hint="pass a concurrent.futures.ProcessPoolExecutor or a distributed.Client")
    cache: dict = {}
    runs = []
    for i in range(n):
        try:
            runs.append(_prepare(p_list[i], s_list[i], te_list[i], fs_out=fs_out, dt=dt,
                                 chopper=chopper, initial_state=is_list[i],
                                 t_start=ts_list[i], cache=cache))
        except ParameterError as exc:
            raise ParameterError(f"run {i} of the batch: {exc.message}",
                                 hint=exc.hint) from None
    if executor is not None:
        # every run checked here (the errors name the run); the workers integrate
        n_chunks = min(n, chunks or 4 * _cpu_count())
        bounds = np.linspace(0, n, n_chunks + 1).round().astype(int)
        futures = [executor.submit(
            _batch_chunk, int(a), p_list[a:b], s_list[a:b], te_list[a:b],
            dict(fs_out=fs_out, dt=dt, chopper=chopper, initial_states=is_list[a:b],
                 t_start=ts_list[a:b], stop_on_stall=stop_on_stall,
                 stop_lag_steps=stop_lag_steps, check_every_s=check_every_s,
                 threads=threads or 1, outputs=outputs))
            for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]
        return [traj for fut in futures for traj in fut.result()]
    stopping = stop_on_stall or lag_steps > 0.0
    block = max(1, round(check_every_s * fs_out)) if stopping else None

    def one(run):
        return _integrate(run, block or run.n_out, stop_stall=bool(stop_on_stall),
                          stop_lag=lag_steps * run.params.step_angle_rad)

    workers = min(threads or _cpu_count(), n)
    if workers > 1:
        # the kernel releases the GIL (nogil): the threads integrate runs side by side
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(one, runs))
    else:
        results = [one(run) for run in runs]
    trajectories = []
    for i, (run, (out, n_done)) in enumerate(zip(runs, results, strict=True)):
        try:
            _check_finite(run)
        except SimulationError as exc:
            raise SimulationError(f"run {i} of the batch: {exc.message}",
                                  hint=exc.hint) from None
        # the columns at once: one transposed copy, then a read-only view per array
        if columns is None:
            cols = np.ascontiguousarray(out[:n_done].T)
            cols.flags.writeable = False
            col = cols.__getitem__
        else:
            cols = np.ascontiguousarray(out[:n_done, columns].T)
            cols.flags.writeable = False
            row = {c: cols[j] for j, c in enumerate(columns)}
            col = row.get
        trajectories.append(_trajectory(run, n_done, col, stopped_early=n_done < run.n_out))
    return trajectories


#: The arrays of a :class:`Trajectory` a lean :func:`simulate_batch` can return
#: (``outputs``), and the kernel's output column of each.
OUTPUTS = {
    "motor_angle": K.O_TH, "motor_velocity": K.O_OM, "commanded_angle": K.O_CMD,
    "commanded_microsteps": K.O_IDX, "phase_a_current": K.O_IA,
    "phase_b_current": K.O_IB, "phase_a_voltage": K.O_VA, "phase_b_voltage": K.O_VB,
    "motor_torque": K.O_TQ, "accel_structure": K.O_ACC,
    "energy_electrical": K.O_EEL, "energy_copper": K.O_ECU, "energy_friction": K.O_EFR,
    "energy_kinetic": K.O_EKIN, "energy_stored": K.O_ESTO, "screw_angle": K.O_THS,
    "screw_velocity": K.O_OMS, "carriage_position": K.O_XC, "carriage_velocity": K.O_VC,
    "lateral_displacement": K.O_Q,
}


def _output_columns(outputs) -> list[int] | None:
    """The kernel columns of ``outputs`` (None: all), checked."""
    if outputs is None:
        return None
    if isinstance(outputs, str | bytes) or not hasattr(outputs, "__iter__"):
        raise ParameterError(f"outputs must be a sequence of array names, got {outputs!r}",
                             hint='e.g. outputs=("motor_angle", "commanded_angle")')
    names = list(outputs)
    bad = [n for n in names if n not in OUTPUTS]
    if bad or not names:
        raise ParameterError(
            f"outputs {bad or names!r}: not array(s) of a Trajectory",
            hint=f"name some of {sorted(OUTPUTS)}, or None for all")
    return sorted({OUTPUTS[n] for n in names})



def _batch_chunk(offset: int, params, schedules, t_end, kwargs) -> list[Trajectory]:
    """One piece of a batch, in a worker: :func:`simulate_batch` with the runs numbered
    as in the whole batch (``offset`` is the piece's first run)."""
    try:
        return simulate_batch(params, schedules, t_end, **kwargs)
    except SimulationError as exc:
        import re

        def renumber(m):
            return f"run {int(m.group(1)) + offset} of the batch"

        raise SimulationError(re.sub(r"^run (\d+) of the batch", renumber, exc.message),
                              hint=exc.hint) from None

@dataclass
class _Run:
    """One run ready for the kernel: the arrays it reads and the state it updates."""

    params: DriveParams
    chopper: str
    fs_out: float
    dt: float
    m_dec: int
    k0: int
    n_out: int
    pt: np.ndarray
    pd: np.ndarray
    tab_a: np.ndarray
    tab_b: np.ndarray
    p: np.ndarray
    s: np.ndarray
    si: np.ndarray
    is_drive: bool
    code: int
    stall_before: float


def _prepare(params, schedule, t_end, *, fs_out, dt, chopper, initial_state, t_start,
             cache=None) -> _Run:
    """Check one run's arguments and build what the kernel reads (:func:`simulate`).

    ``cache`` (a dict) keeps the parameter vector, the microstep tables and the rest
    state per ``params`` object across the runs of a batch.
    """
    if not isinstance(params, DriveParams):
        raise ParameterError(f"params must be DriveParams, got {type(params).__name__}",
                             hint="build them with DriveParams.from_rig(rig, system=...)")
    if not isinstance(schedule, StepSchedule):
        raise ParameterError(f"schedule must be a StepSchedule, got {type(schedule).__name__}")
    _check_chopper(chopper)
    for name, value in (("fs_out", fs_out), ("t_end", t_end), ("t_start", t_start)):
        if isinstance(value, bool) or not isinstance(value, int | float | np.floating) \
                or not math.isfinite(value):
            raise ParameterError(f"{name} must be a finite number, got {value!r}")
    if fs_out <= 0:
        raise ParameterError(f"fs_out must be positive, got {fs_out!r} Hz")
    if not t_end > t_start:
        raise ParameterError(f"t_end = {t_end!r} must be after t_start = {t_start!r}")
    fs_out = float(fs_out)
    shared = None
    if cache is not None:
        shared = cache.get((id(params), t_start if initial_state is None else None))
    if initial_state is None:
        if shared is not None:
            state = shared[3]
        else:
            state = DriveState.at_rest(params, t=t_start, dt=dt, chopper=chopper,
                                       fs_out=fs_out)
    else:
        state = initial_state
        if not isinstance(state, DriveState):
            raise ParameterError("initial_state must be a DriveState (traj.final_state)")
        if state.system != params.system or state.chopper != chopper:
            raise ParameterError(
                f"initial_state is for system={state.system!r}, chopper={state.chopper!r}, "
                f"not {params.system!r}, {chopper!r}",
                hint="continue with the same system and chopper")
        dt_here = _choose_dt(params, chopper, fs_out, dt if dt is not None else state.dt)
        if dt_here != state.dt:
            raise ParameterError(f"initial_state has dt = {state.dt!r}, this run {dt_here!r}",
                                 hint="continue with the same fs_out and dt")
        if abs(t_start - state.t) > 1e-9 * max(1.0, abs(state.t)):
            raise ParameterError(f"t_start = {t_start!r} is not initial_state.t = {state.t!r}",
                                 hint="pass t_start=traj.t_end with initial_state=traj.final_state")
    dt = state.dt
    m_dec = round(1.0 / (fs_out * dt))
    k0 = state.step_index
    t0 = k0 * dt
    n_out = max(1, math.ceil((t_end - t0) * fs_out - 1e-9))
    n_steps = n_out * m_dec
    t_stop = (k0 + n_steps) * dt

    i0 = np.searchsorted(schedule.times, t0, side="left")
    i1 = np.searchsorted(schedule.times, t_stop, side="left")
    pt = np.ascontiguousarray(schedule.times[i0:i1])
    pd_ = np.ascontiguousarray(schedule.directions[i0:i1])
    if shared is None:
        tab_a, tab_b, p = _kernel_arrays(params)
        if cache is not None:
            cache[(id(params), t_start if initial_state is None else None)] = (
                params, tab_a, tab_b, state, p)
    else:
        _, tab_a, tab_b, _, p = shared
    s = np.array(state.values, dtype=np.float64)
    si = np.array([state.microstep_index, state.modes[0], state.modes[1], state.modes[2]],
                  dtype=np.int64)
    return _Run(params=params, chopper=chopper, fs_out=fs_out, dt=dt, m_dec=m_dec, k0=k0,
                n_out=n_out, pt=pt, pd=pd_, tab_a=tab_a, tab_b=tab_b, p=p, s=s, si=si,
                is_drive=params.system == "drive", code=_CHOPPER_CODES[chopper],
                stall_before=float(s[K.S_STALL]))


def _kernel_arrays(params: DriveParams):
    """``(tab_a, tab_b, p)``: the microstep tables and parameter vector of ``params``,
    built once per object (a frozen ``DriveParams`` cannot change, and ``replace`` makes
    a new object; the kernel only reads them, and they stay writeable so that it runs
    its one compiled signature). A closed loop calls :func:`simulate` once per feedback
    period with the same ``params``."""
    got = params.__dict__.get("_kernel_arrays")
    if got is None:
        tab_a, tab_b = distorted_table(params.microsteps, params.microstep_table_error)
        got = (tab_a, tab_b, params._vector())
        object.__setattr__(params, "_kernel_arrays", got)
    return got


def _cpu_count() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def _integrate(run: _Run, block: int, *, progress=None, stop_stall: bool = False,
               stop_lag: float = 0.0) -> tuple[np.ndarray, int]:
    """Integrate ``run`` in blocks of ``block`` output rows: ``(out, rows done)``.

    The state is carried exactly between blocks (the same numbers as one call of the
    kernel). After a block the run stops when ``stop_stall`` and it slipped in this run,
    or when ``stop_lag > 0`` and at one of the block's rows the rotor is ``stop_lag``
    [rad] or more from the commanded angle.
    """
    n_out, m_dec = run.n_out, run.m_dec
    out = np.empty((n_out, K.N_O))
    s, si = run.s, run.si
    stop_stall = stop_stall and math.isnan(run.stall_before)
    j = 0
    ip = 0
    while j < n_out:
        nb = min(block, n_out - j)
        ip += K.run(run.p, run.tab_a, run.tab_b, s, si, run.pt[ip:], run.pd[ip:],
                    run.k0 + j * m_dec, nb * m_dec, m_dec, run.dt, out[j:j + nb],
                    run.is_drive, run.code)
        j += nb
        if progress is not None:
            progress(j / n_out)
        if stop_stall and not math.isnan(s[K.S_STALL]):
            break
        if stop_lag > 0.0 and np.any(np.abs(out[j - nb:j, K.O_CMD] - out[j - nb:j, K.O_TH])
                                     >= stop_lag):
            break
    return out, j


def _check_finite(run: _Run) -> None:
    s = run.s
    if not np.isfinite(s[:K.S_TLAST]).all() or not np.isfinite(s[K.S_AM:]).all():
        raise SimulationError(
            "the integration diverged (non-finite state)",
            hint=f"reduce dt (now {run.dt!r} s) or check the parameters for extreme values")


def _trajectory(run: _Run, n_done: int, col, stopped_early: bool = False) -> Trajectory:
    """The :class:`Trajectory` of ``run`` after ``n_done`` output rows; ``col(c)`` gives
    output column ``c`` (read-only)."""
    params, dt, m_dec, k0 = run.params, run.dt, run.m_dec, run.k0
    s, si = run.s, run.si
    t_stop = (k0 + n_done * m_dec) * dt
    s.flags.writeable = False
    final = DriveState(t=t_stop, step_index=k0 + n_done * m_dec, dt=dt, system=params.system,
                       chopper=run.chopper, microstep_index=int(si[K.I_IDX]), values=s,
                       modes=(int(si[K.I_MODEA]), int(si[K.I_MODEB]), int(si[K.I_PERIOD])))
    stall = s[K.S_STALL]
    stall_time = None if (math.isnan(stall) or not math.isnan(run.stall_before)) \
        else float(stall)
    t_arr = (k0 + np.arange(n_done) * m_dec) * dt
    t_arr.flags.writeable = False
    is_drive = run.is_drive
    drive = {}
    for name, c in (("screw_angle", K.O_THS), ("screw_velocity", K.O_OMS),
                    ("carriage_position", K.O_XC), ("carriage_velocity", K.O_VC),
                    ("lateral_displacement", K.O_Q)):
        drive[name] = col(c) if is_drive else None
    return Trajectory(
        params=params, chopper=run.chopper, fs_out=run.fs_out, dt=dt, t_start=k0 * dt,
        t_end=t_stop, t=t_arr, motor_angle=col(K.O_TH), motor_velocity=col(K.O_OM),
        commanded_angle=col(K.O_CMD), commanded_microsteps=col(K.O_IDX),
        phase_a_current=col(K.O_IA), phase_b_current=col(K.O_IB),
        phase_a_voltage=col(K.O_VA), phase_b_voltage=col(K.O_VB), motor_torque=col(K.O_TQ),
        accel_structure=col(K.O_ACC), energy_electrical=col(K.O_EEL),
        energy_copper=col(K.O_ECU), energy_friction=col(K.O_EFR),
        energy_kinetic=col(K.O_EKIN), energy_stored=col(K.O_ESTO),
        stall_time=stall_time, final_state=final, stopped_early=stopped_early, **drive,
    )
