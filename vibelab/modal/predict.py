"""Predicted modes of a rig's stepper-driven ball-screw feed drive, in SI.

A thin layer over :mod:`vibelab.mechanics`, where every formula has its one home:
the functions whose names start with ``rig_`` and :func:`drive_modes` take a
:class:`vibelab.rig.Rig` (or its ``ScrewSpec`` / ``MotorSpec``), pick the parameters
each formula needs and call it. The formulas themselves are re-exported here under
their old names for existing callers:

* lateral (bending) modes, Euler-Bernoulli roots for the four mountings, whirl
  speeds: :mod:`vibelab.mechanics.beam`;
* the manufacturers' permissible speed (THK / MISUMI) and the DN limit:
  :mod:`vibelab.mechanics.catalogue`;
* buckling and yield loads, axial stiffness against nut position in series with nut,
  bearing and coupling (thesis eq. 3.1), the axial frequency (thesis eq. 2.1), the
  screw's inertia and the reflected carriage: :mod:`vibelab.mechanics.screw`;
* torsional modes of rotor + coupling + screw + reflected carriage:
  :mod:`vibelab.mechanics.torsion`;
* the stepper's peak static torque, small-signal stiffness, natural frequency and the
  step rates that excite it: :mod:`vibelab.mechanics.stepper`;
* steel constants: :mod:`vibelab.mechanics.materials`.

Mounting names: ``"fixed"`` is a pair of angular-contact bearings (clamped: no
deflection, no slope, takes thrust), ``"supported"`` a single radial bearing
(pinned: no deflection, free slope, axially free), ``"free"`` no bearing.
The first name is the motor end; nut positions ``x`` are measured from it.

Comparison with the thesis
--------------------------
Cloutier (2014, section 6.1) reports that the critical velocity of the drive "was found
to be at a velocity of 74 rad/s" and the motor resonance at 13 rad/s, and that "the
models adapted from the literature identified the natural frequency of the BSS to be
138 Hz and that of the PMSM 35 Hz", without showing how the frequencies were computed.
For the thesis bench (:func:`vibelab.io.manifests.thesis_rig`: fixed-supported, root diameter
17.5 mm assumed, span 1.22 m) :func:`drive_modes` gives a first bending mode of 36.9 Hz,
i.e. a whirl speed of 232 rad/s (permissible 186 rad/s), and a rotor natural frequency
of 112 Hz (rotor 480 g cm^2 and coupling 5 g cm^2 assumed + Ø20 screw + carriage on
``k_m = N_r (T_H - 4 T_d) = 50 (2.70 - 0.54) N m/rad``, the assumed 5 % detent
included), met by the full-step rate at 3.51 rad/s (sub-harmonics 1.76, 1.17 rad/s).
The thesis's numbers, one account each:

* 74 rad/s: the likeliest source is the thesis's eq. 3.4 taken literally,
  ``n pi sqrt(E I / (m L))`` with n = 1, the nominal Ø20 shaft, E = 206 GPa and
  rho = 7850 kg/m^3, evaluates to 72.9 (in m^1.5/s: the formula is not dimensionally consistent,
  the value is not a physical critical speed), 1.5 % from 74. No mounting of the Ø20 (or
  Ø17.5 root) shaft has its first whirl speed there (fixed-free 53-61 rad/s,
  supported-supported 149-170 rad/s). Half the supported-supported whirl speed on the
  root diameter (148.6 rad/s) is near it too, but that needs another mounting than
  the bench's, the root diameter, and a twice-per-revolution excitation, which a round
  shaft does not have.
* 138 Hz: the second bending mode of a fixed-supported Ø20 shaft (136.8 Hz) fits it as
  well as the rotor/drive-line mode, 23 % above the rotor mode here (132 Hz with the
  screw's inertia on its root diameter); which the thesis meant cannot be told from
  its text.
* 35 Hz: the thesis's own simulation constants (Appendix: ``km = 2.4/4.5`` N m/A,
  ``Jm = 1.5e-3`` kg m^2, ``n = 50``) give ``sqrt(N_r K I / J) / 2 pi`` = 36.8 Hz with
  one phase at 3 A (35.0 Hz at 2.72 A, 43.7 Hz two-phase-on): the likelier explanation
  is that appendix's rotor inertia, 31 times the assumed 4.8e-5 kg m^2 of a 382 oz-in
  NEMA 23 (on this stiffness 35 Hz needs 2.2e-3 kg m^2). No missing ``N_r`` is needed
  (that reading needs a 2 A current the thesis nowhere gives).
* 13 rad/s: a full-step rate of 414 Hz, far above the 112 Hz rotor mode; its
  electrical frequency ``N_r omega / 2 pi`` = 103.5 Hz is near the drive line's
  105-112 Hz mode. Ideal full stepping does not excite the electrical frequency; phase
  current imbalance or offset, table errors and detent harmonics do
  (``vibelab.drive``'s optional rig parameters).

References
----------
.. [1] J. Cloutier, *Simulation and Control of a Ball Screw System Actuated by a
   Stepper Motor with Feedback*, MSc thesis, University of Guelph, 2014.
.. [2] THK General Catalog, "Point of Selection: Permissible Rotational Speed",
   eq. (7), and "Buckling Load on the Screw Shaft", eq. (5) (catalogues 510E/513-1E/514E).
.. [3] MISUMI, "Selection of Ball Screws 2", Economy Series e-catalog 2025 p. 1676-1677.
.. [4] W. T. Thomson, *Theory of Vibration with Applications*, Appendix D (beam
   eigenvalues); S. S. Rao, *Mechanical Vibrations*, ch. 8 (beams, rods, shafts).
.. [5] D. W. Jones, *Stepping Motor Physics*, "Resonance".
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .._display import Summarised, Summary
from .._validation import check_nut_position
from ..errors import ConfigError
from ..mechanics.beam import (
    EULER_END_FACTOR,
    MOUNTINGS,
    beam_eigenvalues,
    critical_speeds,
    lateral_frequencies,
)
from ..mechanics.catalogue import (
    THK_ALLOWABLE_STRESS_PA,
    THK_ETA2,
    THK_LAMBDA2,
    THK_PRECISION_DN,
    catalogue_buckling_load,
    catalogue_permissible_speed,
    dn_limit_speed,
    permissible_speed,
    thk_span,
)
from ..mechanics.materials import (
    STEEL_DENSITY_KG_M3,
    STEEL_SHEAR_MODULUS_PA,
    STEEL_YOUNGS_MODULUS_PA,
)
from ..mechanics.screw import (
    axial_chain,
    axial_frequencies,
    axial_frequency,
    axial_moving_mass,
    axial_stiffness,
    buckling_load,
    drive_chain_frequencies,
    kinematic_coupling,
    permissible_axial_load,
    reflected_inertia,
    screw_axial_stiffness,
    screw_inertia,
    screw_mass,
    screw_torsional_stiffness,
    series_stiffness,
    yield_axial_load,
)
from ..mechanics.stepper import (
    motor_natural_frequency,
    motor_resonant_velocities,
    motor_stiffness,
    peak_static_torque,
    resonant_step_rates,
    step_rate_velocity,
)
from ..mechanics.torsion import chain_frequencies, torsional_frequencies
from ..units import RAD_S_PER_RPM

__all__ = [
    "MOUNTINGS",
    "STEEL_YOUNGS_MODULUS_PA",
    "STEEL_DENSITY_KG_M3",
    "STEEL_SHEAR_MODULUS_PA",
    "THK_LAMBDA2",
    "THK_ETA2",
    "EULER_END_FACTOR",
    "THK_ALLOWABLE_STRESS_PA",
    "THK_PRECISION_DN",
    "beam_eigenvalues",
    "lateral_frequencies",
    "critical_speeds",
    "thk_span",
    "catalogue_permissible_speed",
    "permissible_speed",
    "dn_limit_speed",
    "buckling_load",
    "catalogue_buckling_load",
    "yield_axial_load",
    "permissible_axial_load",
    "series_stiffness",
    "screw_axial_stiffness",
    "axial_stiffness",
    "axial_moving_mass",
    "axial_frequency",
    "axial_frequencies",
    "chain_frequencies",
    "torsional_frequencies",
    "screw_inertia",
    "reflected_inertia",
    "peak_static_torque",
    "motor_stiffness",
    "rig_motor_stiffness",
    "motor_natural_frequency",
    "resonant_step_rates",
    "step_rate_velocity",
    "motor_resonant_velocities",
    "rig_lateral_frequencies",
    "rig_peak_static_torque",
    "rig_drive_inertia",
    "rig_motor_natural_frequency",
    "rig_axial_frequencies",
    "rig_drive_chain_frequencies",
    "rig_torsional_frequencies",
    "DriveModes",
    "drive_modes",
]


# --------------------------------------------------------------------------- rig wrappers
def _require_screw(rig):
    screw = getattr(rig, "screw", rig)
    if screw is None:
        raise ConfigError(
            "the rig has no [screw] section: there is no ball screw to analyse",
            path=getattr(rig, "path", None),
            hint="add [screw] with lead_m, diameter_m, length_m and mounting",
        )
    return screw


def _motor(rig):
    """The rig's ``[motor]``; a ConfigError naming the section when there is none."""
    if rig.motor is None:
        raise ConfigError("the rig has no [motor] section", path=rig.path,
                          hint="add [motor] with the datasheet values")
    return rig.motor


def _require_motor(rig):
    motor = _motor(rig)
    if motor.rotor_inertia_kg_m2 is None:
        raise ConfigError(
            "[motor] rotor_inertia_kg_m2 is not given, so the rotor natural frequency "
            "cannot be computed",
            path=rig.path,
            hint="add rotor_inertia_kg_m2 from the motor datasheet",
        )
    return motor


def rig_lateral_frequencies(screw, n_modes: int = 3) -> np.ndarray:
    """:func:`lateral_frequencies` of a ``ScrewSpec`` (or a ``Rig``), on the root diameter.

    The span is ``length_m`` (bearing to bearing); ``effective_diameter_m`` is the
    root diameter when the rig gives one. [Hz]

    Parameters
    ----------
    screw : ScrewSpec or Rig
        The screw (a rig's ``[screw]``).
    n_modes : int
        Number of bending modes.
    """
    s = _require_screw(screw)
    return lateral_frequencies(s.effective_diameter_m, s.length_m, s.mounting,
                               s.youngs_modulus_pa, s.density_kg_m3, n_modes)


def rig_peak_static_torque(rig) -> float:
    """:func:`peak_static_torque` for the rig's motor, microstep mode and current. [N m]

    Parameters
    ----------
    rig : Rig
        The rig (its ``[motor]`` and ``[screw]``).
    """
    motor = _motor(rig)
    driver = rig.driver
    current = driver.current_a if driver.current_a is not None else motor.rated_current_a
    return peak_static_torque(motor.holding_torque_nm, driver.microsteps,
                              current / motor.rated_current_a)


def rig_motor_stiffness(rig) -> float:
    """:func:`motor_stiffness` of the rig's motor in its drive mode. [N m/rad]

    Full step rests at two-phase-on positions, where the detent (``[motor]
    detent_torque_nm``) takes ``4 N_r T_d`` away. Microstepping visits every position
    of the detent cycle, so its stiffness swings by ``+/- 4 N_r T_d`` about
    ``N_r T_pk``; the nominal ``N_r T_pk`` is returned.

    Parameters
    ----------
    rig : Rig
        The rig (its ``[motor]`` and ``[screw]``).
    """
    motor = _motor(rig)
    detent = (motor.detent_torque_nm or 0.0) if rig.driver.microsteps == 1 else 0.0
    return motor_stiffness(motor.rotor_teeth, rig_peak_static_torque(rig), detent)


def rig_drive_inertia(rig) -> float:
    """Inertia turning with the rotor: rotor + coupling + screw + reflected carriage.

    The screw's inertia uses the nominal diameter (the thread removes little of the
    shaft's mass, the root diameter would under-estimate it by 40 %). Without a screw,
    the rotor alone: ``J = J_r + J_c + rho pi d0^4 L / 32 + M gamma^2``
    (:func:`screw_inertia`, :func:`reflected_inertia`; Jones, *Stepping Motor Physics*). [kg m^2]

    Parameters
    ----------
    rig : Rig
        The rig (its ``[motor]``, and its ``[screw]`` when it has one).

    Returns
    -------
    float
        The inertia on the motor shaft. [kg m^2]
    """
    motor = _require_motor(rig)
    j = motor.rotor_inertia_kg_m2
    s = rig.screw
    if s is not None:
        j += (s.coupling_inertia_kg_m2 or 0.0)
        j += screw_inertia(s.diameter_m, s.length_m, s.density_kg_m3)
        j += reflected_inertia(s.carriage_mass_kg, s.lead_m)
    return j


def rig_motor_natural_frequency(rig, with_load: bool = True) -> float:
    """:func:`motor_natural_frequency` of the rig's motor in its drive mode. [Hz]

    ``with_load=False`` gives the bare rotor (the thesis's "motor" system).

    Parameters
    ----------
    rig : Rig
        The rig (its ``[motor]`` and ``[screw]``).
    with_load : bool
        Rotor with the coupling, screw and carriage (:func:`rig_drive_inertia`);
        False: the bare rotor.
    """
    motor = _require_motor(rig)
    j = rig_drive_inertia(rig) if with_load else motor.rotor_inertia_kg_m2
    return math.sqrt(rig_motor_stiffness(rig) / j) / (2.0 * math.pi)


def rig_axial_frequencies(rig, nut_position_m) -> np.ndarray:
    """:func:`axial_frequencies` of the rig's screw and carriage. [Hz]

    Stiffness on the root diameter, moving mass on the nominal diameter; nut and
    bearing stiffness from ``[screw]`` when given, else rigid.

    Parameters
    ----------
    rig : Rig
        The rig; only its ``[screw]`` enters (the motor does not move axially).
    nut_position_m : float or array_like
        Nut position(s) from the motor-end support. [m]
    """
    s = _require_screw(rig)
    return axial_frequencies(
        nut_position_m, s.length_m, s.mounting, s.effective_diameter_m,
        s.carriage_mass_kg, s.youngs_modulus_pa, s.density_kg_m3,
        _or_inf(s.nut_axial_stiffness_n_per_m), _or_inf(s.bearing_axial_stiffness_n_per_m),
        mass_diameter_m=s.diameter_m,
    )


def _or_inf(value):
    return math.inf if value is None else value


def rig_drive_chain_frequencies(rig, nut_position_m=None) -> np.ndarray:
    """The lumped drive line's three natural frequencies, as the simulator has them. [Hz]

    Rotor (+ half the coupling) on the motor's magnetic stiffness
    (:func:`rig_motor_stiffness`, detent included), coupling and screw twist from the
    coupling to the nut in series, screw (+ half the coupling, nominal diameter) and
    carriage joined by the axial chain of :func:`vibelab.mechanics.screw.axial_chain`
    with the screw's Rayleigh axial mass (:func:`vibelab.mechanics.screw.drive_chain_frequencies`).
    ``nut_position_m`` defaults to mid-span (where the simulator starts the carriage).
    The rig must give the coupling's inertia and torsional stiffness and the nut's and
    bearing's axial stiffness (the thesis rig does, as assumed values).

    Parameters
    ----------
    rig : Rig
        The rig (its ``[motor]`` and ``[screw]``).
    nut_position_m : float, optional
        Nut position along the screw; default mid-span. [m]


    Notes
    -----
    This lumps the screw's torsional inertia at one node (the simulator's model);
    :func:`torsional_frequencies` distributes it along the shaft, which moves the
    elastic modes by a few percent.
    """
    s = _require_screw(rig)
    _require_motor(rig)
    needed = ("coupling_inertia_kg_m2", "coupling_torsional_stiffness_nm_per_rad",
              "nut_axial_stiffness_n_per_m", "bearing_axial_stiffness_n_per_m")
    missing = [k for k in needed if getattr(s, k) is None]
    if missing:
        raise ConfigError(f"[screw] has no {missing}", path=getattr(rig, "path", None),
                          hint="give them in the rig.toml (the thesis rig's are assumed values)")
    x = 0.5 * s.length_m if nut_position_m is None else float(nut_position_m)
    x = float(check_nut_position(x, s.length_m))
    jc = s.coupling_inertia_kg_m2
    ea = s.youngs_modulus_pa * math.pi * s.effective_diameter_m**2 / 4.0
    mpl = screw_mass(s.diameter_m, 1.0, s.density_kg_m3)  # of one metre: [kg/m]
    kax, me = axial_chain(x, s.length_m, s.mounting == "fixed-fixed", ea,
                          s.nut_axial_stiffness_n_per_m, s.bearing_axial_stiffness_n_per_m, mpl)
    with np.errstate(divide="ignore"):  # the nut at the coupling: no twist, rigid (inf)
        kscrew = screw_torsional_stiffness(x, s.effective_diameter_m, s.shear_modulus_pa)
    ksc = float(series_stiffness(s.coupling_torsional_stiffness_nm_per_rad, kscrew))
    jr = _require_motor(rig).rotor_inertia_kg_m2 + 0.5 * jc
    js = screw_inertia(s.diameter_m, s.length_m, s.density_kg_m3) + 0.5 * jc
    return drive_chain_frequencies(jr, js, s.carriage_mass_kg, rig_motor_stiffness(rig), ksc,
                                   kax, kinematic_coupling(s.lead_m), me)


def rig_torsional_frequencies(rig, nut_position_m) -> np.ndarray:
    """:func:`torsional_frequencies` for the rig: lowest three modes, rows = nut positions. [Hz]

    ``k_m`` from :func:`rig_motor_stiffness`; the axial path of
    :func:`axial_stiffness` couples the carriage; coupling stiffness and inertia from
    ``[screw]`` (rigid and massless when not given).

    Parameters
    ----------
    rig : Rig
        The rig (its ``[motor]`` and ``[screw]``).
    nut_position_m : float or array_like
        Nut position(s) along the screw. [m]
    """
    s = _require_screw(rig)
    motor = _require_motor(rig)
    km = rig_motor_stiffness(rig)
    kax = axial_stiffness(nut_position_m, s.length_m, s.mounting, s.effective_diameter_m,
                          s.youngs_modulus_pa, _or_inf(s.nut_axial_stiffness_n_per_m),
                          _or_inf(s.bearing_axial_stiffness_n_per_m))
    return torsional_frequencies(
        nut_position_m, s.length_m, s.effective_diameter_m, s.lead_m,
        motor.rotor_inertia_kg_m2, km, s.carriage_mass_kg, s.shear_modulus_pa,
        s.density_kg_m3, _or_inf(s.coupling_torsional_stiffness_nm_per_rad),
        s.coupling_inertia_kg_m2 or 0.0, kax, inertia_diameter_m=s.diameter_m,
    )


@dataclass(frozen=True, repr=False)
class DriveModes(Summarised):
    """Predicted modes and speed limits of a rig (:func:`drive_modes`)."""

    rig_name: str
    mounting: str
    lateral_frequencies_hz: np.ndarray  #: bending modes 1..n [Hz]
    permissible_speed_rad_s: float  #: min(safety factor x first critical, DN limit) [rad/s]
    critical_permissible_speed_rad_s: float  #: safety factor x first critical speed [rad/s]
    dn_limit_speed_rad_s: float  #: [rad/s]
    buckling_load_n: float  #: with its safety factor [N]
    permissible_axial_load_n: float  #: min(buckling, yield) [N]
    nut_positions_m: np.ndarray  #: [m]
    axial_stiffness_n_per_m: np.ndarray  #: at each nut position [N/m]
    axial_frequencies_hz: np.ndarray  #: eq. 2.1 at each nut position [Hz]
    torsional_frequencies_hz: np.ndarray  #: (n_positions, 3) lowest drive-line modes [Hz]
    motor_natural_frequency_hz: float  #: sqrt(k_m / J_total) / 2 pi, k_m with detent [Hz]
    motor_resonant_velocities_rad_s: np.ndarray  #: f_n / k step rates as velocities [rad/s]
    parameters: Mapping = field(default_factory=dict)

    @property
    def critical_speeds_rad_s(self) -> np.ndarray:
        """Undamped whirl speeds ``2 pi f_n``, no safety factor. [rad/s]"""
        return 2.0 * math.pi * self.lateral_frequencies_hz

    @property
    def torsional_elastic_hz(self) -> np.ndarray:
        """The lowest elastic mode at each nut position (chain mode 2; mode 1 is the
        drive line swinging on the motor's stiffness). [Hz]"""
        t = self.torsional_frequencies_hz
        return t[:, 1] if t.shape[1] > 1 else np.full(t.shape[0], np.nan)

    def to_dict(self) -> dict:
        """The ``vibelab critical-speed --json`` document."""
        lateral = [
            {"mode": i + 1, "frequency_hz": float(f),
             "critical_speed_rad_s": float(2 * math.pi * f),
             "critical_speed_rpm": float(2 * math.pi * f / RAD_S_PER_RPM)}
            for i, f in enumerate(self.lateral_frequencies_hz)
        ]
        return {
            "lateral": lateral,
            "permissible_speed_rad_s": float(self.permissible_speed_rad_s),
            "dn_limit_speed_rad_s": float(self.dn_limit_speed_rad_s),
            "buckling_load_n": float(self.buckling_load_n),
            "axial": [{"nut_position_m": float(x), "frequency_hz": _finite(f)}
                      for x, f in zip(self.nut_positions_m, self.axial_frequencies_hz,
                                      strict=True)],
            "torsional": [{"nut_position_m": float(x), "frequency_hz": _finite(f)}
                          for x, f in zip(self.nut_positions_m, self.torsional_elastic_hz,
                                          strict=True)],
            "motor_natural_frequency_hz": _finite(self.motor_natural_frequency_hz),
        }

    def _summary(self) -> Summary:
        rows = [(i + 1, f, 2 * math.pi * f) for i, f in enumerate(self.lateral_frequencies_hz)]
        ax = np.asarray(self.axial_frequencies_hz, dtype=float)
        tor = np.asarray(self.torsional_elastic_hz, dtype=float)

        def span(a):
            a = a[np.isfinite(a)]
            return f"{a.min():.4g}..{a.max():.4g}" if a.size else "-"

        return Summary(f"DriveModes of {self.rig_name} ({self.mounting})",
                       [("permissible speed [rad/s]", self.permissible_speed_rad_s),
                        ("DN limit [rad/s]", self.dn_limit_speed_rad_s),
                        ("axial [Hz]", span(ax)), ("torsional [Hz]", span(tor)),
                        ("motor natural [Hz]", self.motor_natural_frequency_hz)],
                       ("lateral mode", "frequency [Hz]", "critical speed [rad/s]"), rows)

    def to_frame(self):
        """Axial and torsional frequencies against nut position, one row each."""
        import pandas as pd

        data = {
            "nut_position_m": self.nut_positions_m,
            "axial_stiffness_n_per_m": self.axial_stiffness_n_per_m,
            "axial_frequency_hz": self.axial_frequencies_hz,
        }
        for i in range(self.torsional_frequencies_hz.shape[1]):
            data[f"chain_mode_{i + 1}_hz"] = self.torsional_frequencies_hz[:, i]
        return pd.DataFrame(data)

    def plot(self, ax=None):
        """Predicted frequencies against nut position; lateral modes as lines.

        Axial (eq. 2.1) and drive-line torsional frequencies [Hz] against nut position
        [m] on a log frequency axis; the lateral (bending) modes and the rotor's natural
        frequency (when finite), which do not depend on the nut position, as horizontal
        lines.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on; default None: a new figure with one axes
            (:func:`matplotlib.pyplot.subplots`).

        Returns
        -------
        matplotlib.axes.Axes
            ``ax``, or the new axes, drawn on.
        """
        from ..plot.modes import drive_modes_plot

        return drive_modes_plot(self, ax=ax)


def _finite(value):
    value = float(value)
    return value if math.isfinite(value) else None


def drive_modes(
    rig,
    nut_positions_m=None,
    n_modes: int = 3,
    safety_factor: float = 0.8,
    dn_value: float = THK_PRECISION_DN,
    buckling_safety_factor: float = 0.5,
    n_subharmonics: int = 3,
) -> DriveModes:
    """Every prediction for a rig: lateral, limits, axial, torsional, rotor resonance.

    Parameters
    ----------
    rig : vibelab.rig.Rig
        With a ``[screw]``; the motor entries are used when the motor has a rotor
        inertia (otherwise the torsional and rotor results are NaN).
    nut_positions_m : array_like, optional
        Nut positions from the motor-end support; default ten points from L/10 to L
        (fixed-fixed: nine from L/10 to 9L/10, as the far end is a thrust support where
        the axial stiffness is infinite). [m]
    n_modes : int
        Lateral modes.
    safety_factor : float
        Critical-speed safety factor (0.8, applied once). [1]
    dn_value : float
        DN value for :func:`dn_limit_speed`, applied to ``ball_circle_diameter_m`` when
        the rig gives it, else to the nominal diameter (Thomson's convention). [mm rpm]
    buckling_safety_factor : float
        [1]
    n_subharmonics : int
        Sub-harmonics of the rotor resonance to list.

    Returns
    -------
    DriveModes

    Notes
    -----
    Spans: the full bearing-to-bearing length for the critical speed and for buckling
    (the nut is not counted as a support, and for buckling the worst nut position
    is at the far end), which is :func:`thk_span` with the nut position unknown, the
    conservative reading of THK's span rule.

    References
    ----------
    .. [1] Cloutier 2014, sections 3.1.1 and 6.1 (the numbers compared in the module
       note); the functions called name their own sources.
    """
    s = _require_screw(rig)
    length = s.length_m
    if nut_positions_m is None:  # fixed-fixed: x = L is on a thrust support (K = inf)
        x = np.linspace(0.1, 0.9 if s.mounting == "fixed-fixed" else 1.0,
                        9 if s.mounting == "fixed-fixed" else 10) * length
    else:
        x = np.atleast_1d(check_nut_position(nut_positions_m, length))
    d1 = s.effective_diameter_m
    lateral = rig_lateral_frequencies(s, n_modes)
    crit_perm = permissible_speed(d1, length, s.mounting, safety_factor,
                                  s.youngs_modulus_pa, s.density_kg_m3)
    dn_diameter = s.ball_circle_diameter_m or s.diameter_m
    dn = dn_limit_speed(dn_diameter, dn_value)
    buckling = buckling_load(d1, length, s.mounting, buckling_safety_factor,
                             s.youngs_modulus_pa)
    kax = axial_stiffness(x, length, s.mounting, d1, s.youngs_modulus_pa,
                          _or_inf(s.nut_axial_stiffness_n_per_m),
                          _or_inf(s.bearing_axial_stiffness_n_per_m))
    axial = rig_axial_frequencies(s, x)
    motor = rig.motor
    if motor is not None and motor.rotor_inertia_kg_m2 is not None:
        torsional = rig_torsional_frequencies(rig, x)
        fn = rig_motor_natural_frequency(rig)
        velocities = motor_resonant_velocities(fn, motor.steps_per_rev, n_subharmonics)
    else:
        torsional = np.full((x.size, 3), np.nan)
        fn = math.nan
        velocities = np.array([])
    return DriveModes(
        rig_name=rig.name,
        mounting=s.mounting,
        lateral_frequencies_hz=lateral,
        permissible_speed_rad_s=min(crit_perm, dn),
        critical_permissible_speed_rad_s=crit_perm,
        dn_limit_speed_rad_s=dn,
        buckling_load_n=buckling,
        permissible_axial_load_n=min(buckling, yield_axial_load(d1)),
        nut_positions_m=x,
        axial_stiffness_n_per_m=kax,
        axial_frequencies_hz=axial,
        torsional_frequencies_hz=torsional,
        motor_natural_frequency_hz=fn,
        motor_resonant_velocities_rad_s=velocities,
        parameters={"n_modes": n_modes, "safety_factor": safety_factor,
                    "dn_value": dn_value, "dn_diameter_m": dn_diameter,
                    "buckling_safety_factor": buckling_safety_factor,
                    "root_diameter_m": d1, "span_m": length},
    )
