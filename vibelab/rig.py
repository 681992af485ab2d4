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

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ._hints import near_hint
from .errors import ChannelError, ConfigError
from .experiments import SYSTEMS as _SYSTEMS
from .experiments import names as _experiment_names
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


@dataclass(frozen=True)
class MotorSpec(StepperGeometry):
    """Two-phase hybrid stepper, datasheet values in SI ([motor] of rig.toml).

    ``holding_torque_nm`` is the datasheet holding torque with **two phases at rated
    current**; see :attr:`torque_constant_nm_per_a`.
    """

    steps_per_rev: int  #: full steps per revolution (200 for a 1.8 deg motor)
    rated_current_a: float  #: rated phase current [A]
    resistance_ohm: float  #: phase resistance [ohm]
    inductance_h: float  #: phase inductance [H]
    holding_torque_nm: float  #: holding torque, two phases at rated current [N m]
    supply_voltage_v: float  #: driver supply (bus) voltage [V]
    rotor_inertia_kg_m2: float | None = None  #: rotor inertia [kg m^2]
    damping_nm_s_per_rad: float | None = None  #: viscous friction [N m s/rad]
    detent_torque_nm: float | None = None  #: detent (cogging) torque amplitude [N m]
    coulomb_friction_nm: float | None = None  #: dry friction torque [N m]
    #: cogging component once per tooth pitch (one electrical cycle), ``-T_d1 sin(N_r th)``,
    #: from rotor eccentricity or magnet/tooth asymmetry [N m]; None: 0 (ideal motor)
    detent_electrical_harmonic_nm: float | None = None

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
class DriverSpec:
    """Chopper driver settings ([driver] of rig.toml, optional; TB6560-like)."""

    microsteps: int = 1  #: microsteps per full step: 1, 2, 8 or 16
    standstill_current_fraction: float = 1.0  #: standstill current / set-point (1: none)
    current_a: float | None = None  #: current set-point [A]; None: the motor's rated current
    chopper_frequency_hz: float | None = None  #: PWM chopping frequency [Hz]
    decay: str = "mixed"  #: current decay mode: "slow", "fast" or "mixed"
    fast_decay_fraction: float | None = None  #: share of the off time in fast decay (mixed)
    #: DC offset of phase A's regulated current (sense-amplifier / comparator offset) [A];
    #: None: 0 (ideal driver)
    phase_current_offset_a: float | None = None
    #: gain mismatch of the two phases' current regulation: i_A x (1 + e/2), i_B x
    #: (1 - e/2) [1]; None: 0 (ideal driver)
    phase_current_imbalance: float | None = None
    #: third-harmonic error h of the microstep sine table, ``a = cos + h cos 3 phi``,
    #: ``b = sin - h sin 3 phi``, ``|h| <= 0.2`` [1]; None: 0 (ideal table)
    microstep_table_error: float | None = None
    #: on-resistance of the bridge in the phase circuit (upper + lower switch) [ohm];
    #: None: 0.6 (Toshiba TB6560AHQ datasheet, R_on(U+L) typical)
    bridge_resistance_ohm: float | None = None


@dataclass(frozen=True)
class ScrewSpec:
    """Ball screw ([screw] of rig.toml). Absent: the motor runs alone."""

    lead_m: float  #: lead, travel per revolution [m]
    diameter_m: float  #: nominal diameter [m]
    length_m: float  #: span between the supports [m]
    mounting: str  #: fixed-free | supported-supported | fixed-supported | fixed-fixed
    root_diameter_m: float | None = None  #: thread root (minor) diameter [m]
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA  #: [Pa] (THK, screw steel)
    density_kg_m3: float = STEEL_DENSITY_KG_M3  #: [kg/m^3] (THK catalogue value)
    shear_modulus_pa: float = STEEL_SHEAR_MODULUS_PA  #: [Pa] (steel, E / (2 (1 + 0.3)))
    nut_efficiency: float = 0.9  #: forward efficiency of the nut (typical ball nut)
    carriage_mass_kg: float = 1.0  #: carriage + nut + payload [kg]
    ball_circle_diameter_m: float | None = None  #: ball centre-to-centre diameter, for DN [m]
    nut_axial_stiffness_n_per_m: float | None = None  #: [N/m]
    bearing_axial_stiffness_n_per_m: float | None = None  #: support bearing [N/m]
    coupling_torsional_stiffness_nm_per_rad: float | None = None  #: [N m/rad]
    coupling_inertia_kg_m2: float | None = None  #: [kg m^2]

    @property
    def effective_diameter_m(self) -> float:
        """Diameter for stiffness and bending: the root diameter if given, else nominal. [m]"""
        return self.root_diameter_m if self.root_diameter_m is not None else self.diameter_m

    @property
    def gamma_m_per_rad(self) -> float:
        """Kinematic coupling ``gamma = lead / (2 pi)`` (thesis eq. 3.5). [m/rad]"""
        return kinematic_coupling(self.lead_m)


@dataclass(frozen=True)
class DaqSpec:
    """Acquisition settings ([daq] of rig.toml, optional; NI USB-6341 defaults)."""

    rate_hz: float = 1000.0  #: sample rate per channel [Hz]
    ai_range_v: float = 10.0  #: analogue input range, +/- [V]
    ai_resolution_bits: int = 16  #: ADC resolution [bit]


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
