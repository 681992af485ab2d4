"""Sensors and DAQ of the bench: encoders, accelerometer, NI USB-6341 sampling.

Pure functions on arrays that turn the simulator's true state into what the bench
records, and :func:`build_recording`, which puts the result in a
:class:`~vibelab.recording.Recording` whose channels carry the **rig's source names and
raw units** (encoder counts, accelerometer volts, the set-point in the rig's unit), so a
simulated file written by :func:`vibelab.io.write` reads back through
``vibelab.io.read(path, rig=...)`` exactly as a recorded one.

The chain, per sample (thesis section 4.1.4, Tables 4-4 and 4-5):

1. **DAQ clock** (:func:`daq_sample_times`): sample ``k`` is taken at ``t0 + k / fs``
   plus optional Gaussian jitter; samples may be lost at random (``drop_fraction``) or
   because the logger cannot keep up (``throughput_limit_hz``: above it, a fraction
   ``1 - limit / fs`` is lost). A lost sample is simply missing from the file, whose
   clock still claims ``fs``: the later samples appear early, the timing error the
   thesis saw at 1 kHz and not at 333 Hz (section 5.1.1).
2. **Encoders** (:func:`encoder_counts`): quadrature counts, ``floor(theta N / 2 pi)``.
3. **Accelerometer** (:func:`accelerometer_volts`): ``v = a / g0 * S`` plus noise.
4. **ADC** (:func:`adc_quantise`): clipped to the input range and rounded to the code
   step ``range / (2^(bits-1) - 1)`` (DAQmx's scale, ``10 / 32767`` V for +/-10 V 16 bit).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..recording import Recording
from ..units import STANDARD_GRAVITY, normalize_unit

__all__ = [
    "SensorModel",
    "encoder_counts",
    "accelerometer_volts",
    "adc_quantise",
    "daq_sample_times",
    "sample_at",
    "recorded_channels",
    "build_recording",
    "DAQ_GROUP",
]

#: TDMS group of simulated files (any group works with a rig of bare source names).
DAQ_GROUP = "DAQ"


@dataclass(frozen=True)
class SensorModel:
    """Imperfections of the sensors and the DAQ (all off = exact sampling).

    Parameters
    ----------
    accel_noise_v_rms : float
        White noise at the accelerometer channel's input. [V] The default 0.3 mV
        (about 0.03 g at 9.77 mV/g; one ADC code on +/-10 V) is assumed: the
        conditioner's and cable's broadband noise, not a Dytran catalogue value.
    jitter_rms_s : float
        RMS of the sample-time jitter, clipped to +/- 0.45 of a sample step. [s]
    drop_fraction : float
        Probability that a sample is lost at random. [1]
    throughput_limit_hz : float or None
        Rate the logging loop can sustain; above it samples are lost evenly. [Hz]
    encoder_offset_counts : int
        Count at angle 0 (the counter's initial value). [count]
    """

    accel_noise_v_rms: float = 3e-4
    jitter_rms_s: float = 0.0
    drop_fraction: float = 0.0
    throughput_limit_hz: float | None = None
    encoder_offset_counts: int = 0

    def __post_init__(self):
        for name in ("accel_noise_v_rms", "jitter_rms_s", "drop_fraction"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ParameterError(f"{name} must be a finite number >= 0, got {v!r}")
        if self.drop_fraction >= 1:
            raise ParameterError(f"drop_fraction must be below 1, got {self.drop_fraction}")
        if self.throughput_limit_hz is not None and not self.throughput_limit_hz > 0:
            raise ParameterError(
                f"throughput_limit_hz must be > 0 or None, got {self.throughput_limit_hz}"
            )

    @classmethod
    def exact(cls) -> SensorModel:
        """No noise, no jitter, no lost samples (quantisation stays: it is the sensor)."""
        return cls(accel_noise_v_rms=0.0)


def encoder_counts(angle, counts_per_rev: float, offset_counts: int = 0) -> np.ndarray:
    """Quadrature encoder reading of a shaft angle. [count]

    Parameters
    ----------
    angle : array_like
        True shaft angle. [rad]
    counts_per_rev : float
        Counts per revolution after decoding (600 PPR in X4: 2400, thesis Table 4-5).
    offset_counts : int
        Counter value at angle 0. [count]

    Returns
    -------
    ndarray
        ``floor(theta N / (2 pi) + 1e-9) + offset`` as float64 integers. [count]

    Notes
    -----
    An ideal X4 decoder changes its count at each of the ``N`` edges per revolution,
    so between edges it holds the count of the last edge passed: the floor. The
    ``1e-9`` count guards an angle that sits exactly on an edge against round-off
    (a rotor at rest at 0 reads 0, not -1).
    """
    if not counts_per_rev > 0:
        raise ParameterError(f"counts_per_rev must be > 0, got {counts_per_rev!r}")
    return _encoder_count_law(np.asarray(angle, dtype=np.float64),
                             counts_per_rev / (2.0 * math.pi), float(offset_counts))


def _encoder_count_law(angle, counts_per_rad, offset_counts):
    """The X4 decoder's count of an angle: :func:`encoder_counts` without its checks.

    Plain arithmetic on numbers or arrays, so the compiled closed loop
    (:mod:`vibelab.drive._closed_loop_kernel`) reads the encoder with this same code.

    Parameters
    ----------
    angle : float or ndarray
        True shaft angle. [rad]
    counts_per_rad : float
        ``counts_per_rev / (2 pi)``. [count/rad]
    offset_counts : float
        Counter value at angle 0. [count]

    Returns
    -------
    float or ndarray
        ``floor(theta N / (2 pi) + 1e-9) + offset``. [count]
    """
    return np.floor(angle * counts_per_rad + 1e-9) + offset_counts


def accelerometer_volts(accel, sensitivity_v_per_g: float, noise_v_rms: float = 0.0,
                        rng: np.random.Generator | None = None) -> np.ndarray:
    """Accelerometer output voltage. [V]

    Parameters
    ----------
    accel : array_like
        Acceleration along the sensor axis. [m/s^2]
    sensitivity_v_per_g : float
        Sensitivity (Dytran 3225F1: 0.00977 V/g, thesis Table 4-4). [V/g]
    noise_v_rms : float
        White noise added to the output. [V]
    rng : numpy.random.Generator, optional
        Needed when ``noise_v_rms > 0``.

    Returns
    -------
    ndarray
        ``a / g0 * S + n``, ``g0 = 9.80665 m/s^2``. [V]
    """
    if not sensitivity_v_per_g > 0:
        raise ParameterError(f"sensitivity_v_per_g must be > 0, got {sensitivity_v_per_g!r}")
    v = np.asarray(accel, dtype=np.float64) * (sensitivity_v_per_g / STANDARD_GRAVITY)
    if noise_v_rms > 0:
        if rng is None:
            raise ParameterError("accelerometer noise needs a random generator (rng=)")
        v = v + rng.normal(0.0, noise_v_rms, size=v.shape)
    return v


def adc_quantise(volts, range_v: float = 10.0, bits: int = 16) -> np.ndarray:
    """Analogue input as the ADC returns it: clipped and quantised. [V]

    Parameters
    ----------
    volts : array_like
        Input voltage. [V]
    range_v : float
        Input range +/- (USB-6341: 10, 5, 1 or 0.2 V). [V]
    bits : int
        ADC resolution (USB-6341: 16). [bit]

    Returns
    -------
    ndarray
        ``code * range / (2^(bits-1) - 1)``, code rounded and clipped to
        ``[-2^(bits-1), 2^(bits-1) - 1]``. [V]

    Notes
    -----
    The code step is DAQmx's linear scale slope (``10 / 32767`` V for +/-10 V 16 bit, as in
    the DAQmx-logged ``raw1.tdms`` of the npTDMS test data). The thesis says the DAQ has
    a 12 bit A/D (section 4.1.4); the USB-6341 is a 16 bit device, and the rig's
    ``[daq] ai_resolution_bits`` decides.
    """
    bits = int(bits)
    if not (range_v > 0 and 2 <= bits <= 32):
        raise ParameterError(f"need range_v > 0 and 2 <= bits <= 32, got {range_v}, {bits}")
    full = 2 ** (bits - 1) - 1
    lsb = range_v / full
    code = np.clip(np.round(np.asarray(volts, dtype=np.float64) / lsb), -full - 1, full)
    return code * lsb


def daq_sample_times(n: int, fs: float, model: SensorModel = SensorModel(), t0: float = 0.0,
                     rng: np.random.Generator | None = None) -> np.ndarray:
    """True times of the samples a DAQ run keeps. [s]

    Parameters
    ----------
    n : int
        Samples the run would have at ``fs`` with nothing lost.
    fs : float
        Sample rate the task is set to (and the file claims). [Hz]
    model : SensorModel
        Jitter, random drops and throughput limit.
    t0 : float
        Time of the first sample. [s]
    rng : numpy.random.Generator, optional
        Needed for jitter and random drops.

    Returns
    -------
    ndarray
        Increasing sample times; shorter than ``n`` when samples are lost. [s]

    Notes
    -----
    Throughput loss keeps sample ``k`` when ``floor(k r) > floor((k-1) r)`` with
    ``r = limit / fs`` (evenly spread, deterministic); random loss keeps it with
    probability ``1 - drop_fraction``; the first sample of the task is always kept.
    Jitter adds ``N(0, sigma)`` clipped to ``+/- 0.45 / fs`` so the order is kept.
    """
    if not fs > 0:
        raise ParameterError(f"fs must be > 0, got {fs!r}")
    k = np.arange(int(n))
    t = t0 + k / fs
    keep = np.ones(k.size, dtype=bool)
    needs_rng = model.jitter_rms_s > 0 or model.drop_fraction > 0
    if needs_rng and rng is None:
        raise ParameterError("DAQ jitter or random drops need a random generator (rng=)")
    if model.jitter_rms_s > 0:
        jit = np.clip(rng.normal(0.0, model.jitter_rms_s, k.size), -0.45 / fs, 0.45 / fs)
        t = t + jit
    if model.throughput_limit_hz is not None and model.throughput_limit_hz < fs:
        r = model.throughput_limit_hz / fs
        keep &= np.floor(k * r) > np.floor((k - 1) * r)
    if model.drop_fraction > 0:
        keep &= rng.random(k.size) >= model.drop_fraction
    keep[:1] = True
    return t[keep]


def sample_at(t_src, x_src, t) -> np.ndarray:
    """Values of a sampled signal at times ``t`` (linear interpolation, held at the ends).

    Where ``t`` falls on a source sample (no jitter, the DAQ rate a divisor of the
    simulation's output rate) the value is that sample exactly.

    Parameters
    ----------
    t_src : array_like
        Times of the source samples, increasing. [s]
    x_src : array_like
        The source samples (any unit), one per time.
    t : array_like
        Times to sample at. [s]

    Returns
    -------
    ndarray
        ``x_src`` at ``t``, in its unit.
    """
    t_src = np.asarray(t_src, dtype=np.float64)
    x_src = np.asarray(x_src, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    # exact hits first, so noise-free sampling is exact to the bit
    i = np.searchsorted(t_src, t)
    i = np.clip(i, 0, t_src.size - 1)
    hit = np.abs(t_src[i] - t) <= 1e-9 * np.maximum(1.0, np.abs(t))
    out = np.interp(t, t_src, x_src)
    out[hit] = x_src[i[hit]]
    return out


def recorded_channels(rig, system: str, *, has_accel: bool = True) -> dict:
    """The rig channels a run of ``system`` records, ``{canonical name: ChannelSpec}``.

    The motor encoder and the set-point always; the screw encoder only for
    ``system="drive"`` (the motor alone has no screw); the accelerometers when the
    simulation gives a structural acceleration (for the motor alone, the frame's response
    to the motor's reaction torque).

    Parameters
    ----------
    rig : Rig
        The rig whose channel map (``[channels]``) the run follows.
    system : {"motor", "drive"}
        The motor alone or with the ball screw.
    has_accel : bool
        Whether the run gives an acceleration for the accelerometer channels.

    Returns
    -------
    dict
        ``{canonical name: ChannelSpec}``, in the rig's order.
    """
    out = {}
    for name, spec in rig.channels.items():
        if name == "motor_angle" or name == "command_velocity":
            out[name] = spec
        elif name == "screw_angle" and system == "drive":
            out[name] = spec
        elif spec.kind == "accelerometer" and has_accel:
            out[name] = spec
    return out


def build_recording(rig, system: str, fs: float, sample_times, truth: Mapping[str, np.ndarray],
                    command_velocity, *, extra: Mapping[str, tuple[np.ndarray, str]] | None = None,
                    model: SensorModel = SensorModel(), rng: np.random.Generator | None = None,
                    meta: Mapping | None = None, include_truth: bool = False,
                    truth_units: Mapping[str, str] | None = None) -> Recording:
    """The raw Recording a bench run would log, channels named by the rig's sources.

    Parameters
    ----------
    rig : vibelab.rig.Rig
        Channel map: sources, ``counts_per_rev``, ``sensitivity_v_per_g``, the
        set-point's unit, and the ``[daq]`` input range and resolution.
    system : {"motor", "drive"}
        Which sensors are present (:func:`recorded_channels`).
    fs : float
        The DAQ task's rate, written as the file's clock. [Hz]
    sample_times : array_like
        True times of the kept samples (:func:`daq_sample_times`). [s]
    truth : mapping
        True signals at ``sample_times`` in SI: ``motor_angle`` [rad], ``screw_angle``
        [rad], ``accel`` [m/s^2] (structural acceleration), and any other true signal
        to write when ``include_truth``.
    command_velocity : array_like or None
        The firmware's set-point at ``sample_times``. [rad/s] None: no set-point
        channel (a bench's DAQ does not record the firmware's state).
    extra : mapping, optional
        More channels ``{name: (values, unit)}``, written under their own names
        (``command_steps`` [step], ``control_signal`` [1]).
    model : SensorModel
        Noise and the encoder offset.
    rng : numpy.random.Generator, optional
        For the accelerometer noise.
    meta : mapping, optional
        ``file_properties`` (run parameters) and the rest of the provenance.
    include_truth : bool
        Also write every ``truth`` signal as ``true_<name>`` in SI.
    truth_units : mapping, optional
        Units of the truth signals (default: rad for angles, m/s^2 for ``accel``).

    Returns
    -------
    Recording
        ``t0`` = the nominal (grid) time of the first sample, ``fs`` as given, group
        :data:`DAQ_GROUP`.
    """
    t = np.asarray(sample_times, dtype=np.float64)
    n = t.size
    chans = recorded_channels(rig, system, has_accel="accel" in truth)
    names, units, cols = [], [], []
    for canon, spec in chans.items():
        if spec.kind == "encoder":
            src = truth.get(canon)
            if src is None:
                continue
            values = encoder_counts(src, spec.counts_per_rev, model.encoder_offset_counts)
            unit = "counts"
        elif spec.kind == "accelerometer":
            volts = accelerometer_volts(truth["accel"], spec.sensitivity_v_per_g,
                                        model.accel_noise_v_rms, rng)
            values = adc_quantise(volts, rig.daq.ai_range_v, rig.daq.ai_resolution_bits)
            unit = "V"
        else:  # the set-point, in the rig's unit
            if canon != "command_velocity" or command_velocity is None:
                continue
            conv = normalize_unit(spec.unit)
            values = np.asarray(command_velocity, dtype=np.float64) / conv.factor
            unit = spec.unit
        names.append(spec.source)
        units.append(unit)
        cols.append(np.broadcast_to(values, (n,)))
    for name, (values, unit) in (extra or {}).items():
        names.append(name)
        units.append(unit)
        cols.append(np.broadcast_to(np.asarray(values, dtype=np.float64), (n,)))
    if include_truth:
        tu = {"accel": "m/s^2", **(truth_units or {})}
        for name, values in truth.items():
            names.append(f"true_{name}")
            units.append(tu.get(name, "rad"))
            cols.append(np.broadcast_to(np.asarray(values, dtype=np.float64), (n,)))
    data = np.column_stack(cols) if cols else np.empty((n, 0))
    info = {"group": DAQ_GROUP, **dict(meta or {})}
    # the file's clock starts at the nominal time of the task's first sample
    t0 = float(np.round(t[0] * fs) / fs) if n else 0.0
    # the array is made here for this Recording alone (column_stack copies every column):
    # read-only itself, so no view of it can be made writable again
    data = np.ascontiguousarray(data)
    data.flags.writeable = False
    return Recording(data, fs=fs, channels=names, units=units, t0=t0,
                     meta=info, history=(f"simulated ({system})",))
