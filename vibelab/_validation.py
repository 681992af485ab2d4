"""The argument checks every layer shares, written once.

Each check returns the value in the form the caller computes with (a float, a float64
array, an int) or raises a :class:`vibelab.errors.VibelabError` subclass naming the
argument, what it got and what it needs. One error class per kind of failure: an
argument a caller passed is a :class:`~vibelab.errors.ParameterError`; a sample rate
that a file or a :class:`~vibelab.recording.Recording` carries is a
:class:`~vibelab.errors.TimebaseError` (``error=TimebaseError``).

Imports only :mod:`vibelab.errors`, so every layer (readers, analysis, the simulator)
may use it.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import ChannelError, ParameterError

__all__ = [
    "as_float",
    "check_array",
    "check_axis",
    "check_count",
    "check_fs",
    "check_fraction",
    "check_int",
    "check_options",
    "check_nut_position",
    "check_positive",
    "check_positive_array",
    "check_range",
    "check_signal",
    "check_window",
    "channel_input",
    "named_channel",
    "is_recording",
    "recording_channel",
]


def check_fs(fs, *, error=ParameterError, minimum=None, maximum=None, hint=None) -> float:
    """A sample rate as a float [Hz]: a real number (not a bool), finite and ``> 0``.

    ``minimum`` and ``maximum`` [Hz], inclusive, bound what is physical for the caller
    (a reader refuses ``1e300 Hz``); ``error`` is the class raised (``TimebaseError``
    for a recording's or a file's clock).

    >>> check_fs(1000)
    1000.0
    """
    if isinstance(fs, bool) or not isinstance(fs, numbers.Real):
        raise error(f"fs={fs!r} is not a sample rate: fs must be a number in Hz", hint=hint)
    value = float(fs)
    if not (math.isfinite(value) and value > 0
            and (minimum is None or value >= minimum)
            and (maximum is None or value <= maximum)):
        within = "" if minimum is None and maximum is None else (
            f" within [{0.0 if minimum is None else minimum:g}, "
            f"{math.inf if maximum is None else maximum:g}]")
        raise error(f"fs={fs!r} is not a sample rate: fs must be a finite positive "
                    f"sample rate in Hz{within}", hint=hint)
    return value


def as_float(x, name="x") -> np.ndarray:
    """``x`` as float64 (no copy when it already is); complex or non-numeric data refused."""
    if np.iscomplexobj(x):
        raise ParameterError(
            f"{name} is complex; these functions take real samples",
            hint="pass the real part, the magnitude or each component explicitly",
        )
    try:
        return np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{name} must hold numbers: {exc}") from None


def _finite(arr, name):
    if not np.all(np.isfinite(arr)):
        raise ParameterError(
            f"{name} contains NaN or inf", hint="remove or interpolate the bad samples first"
        )
    return arr


def check_array(x, name="x") -> np.ndarray:
    """Samples as a finite float64 array of at least one dimension."""
    arr = as_float(x, name)
    if arr.ndim == 0:
        raise ParameterError(f"{name} must be an array of samples, got a scalar")
    return _finite(arr, name)


def check_signal(x, name="x", min_len=2) -> np.ndarray:
    """One channel: a finite 1-D float64 array of at least ``min_len`` samples."""
    arr = as_float(x, name)
    if arr.ndim != 1:
        raise ParameterError(
            f"{name} must be 1-D (one channel), got shape {arr.shape}",
            hint="pass one channel, e.g. rec['motor_angle']",
        )
    if arr.size < min_len:
        raise ParameterError(f"{name} has {arr.size} sample(s); at least {min_len} are needed")
    return _finite(arr, name)


def is_recording(x) -> bool:
    """Whether ``x`` is a :class:`~vibelab.recording.Recording` (or has its interface).

    Parameters
    ----------
    x : object
        Anything an analysis function was given as its data.

    Returns
    -------
    bool
        True when ``x`` has the Recording's ``channels``, ``units``, ``data`` and ``fs``
        (tested by attribute, so the analysis layers need not import the Recording,
        which itself imports them).
    """
    return (not isinstance(x, np.ndarray)
            and all(hasattr(x, a) for a in ("channels", "units", "data", "fs")))


def recording_channel(rec, channel, role="channel") -> tuple[np.ndarray, str, str]:
    """One channel of a Recording: its samples, name and unit.

    Parameters
    ----------
    rec : vibelab.recording.Recording
        The recording.
    channel : str or None
        The channel's name; None or "" takes the recording's only channel.
    role : str
        What the channel is for (``"channel"``, ``"angle"``, ``"input"``), named in
        the error.

    Returns
    -------
    values : ndarray, shape (n_samples,)
        The channel's samples (a read-only view). [unit]
    name : str
        The channel's name.
    unit : str
        The channel's unit.

    Raises
    ------
    ParameterError
        No name given and the recording holds more than one channel, or a name that
        is not a string.
    ChannelError
        The recording has no channel of that name (the hint lists those it has).
    """
    chans = list(rec.channels)
    if channel is None or (isinstance(channel, str) and not channel):
        if len(chans) != 1:
            raise ParameterError(
                f"the recording has {len(chans)} channels; name the {role}",
                hint=f"e.g. one of {chans}")
        channel = chans[0]
    if not isinstance(channel, str):
        raise ParameterError(f"the {role} of a Recording is named by a string, got "
                             f"{type(channel).__name__}", hint=f"one of {chans}")
    if channel not in chans:
        meta = getattr(rec, "meta", None) or {}
        raise ChannelError(f"the recording has no {role} {channel!r}",
                           path=meta.get("source"), hint=f"channels are {chans}")
    i = chans.index(channel)
    return rec.data[:, i], channel, str(rec.units[i])


def named_channel(x, value, role):
    """A second input of an analysis (an angle, an excitation) given beside ``x``.

    Parameters
    ----------
    x : Recording or array_like
        The function's first input.
    value : str or array_like
        With a Recording ``x``: the channel's name (a str), or samples on its clock.
        With an array ``x``: the samples.
    role : str
        The argument's name, in the errors (``"angle"``).

    Returns
    -------
    ndarray or array_like
        The named channel's samples, or ``value`` as given.

    Raises
    ------
    ParameterError
        A channel name given with an array ``x``, or no name for a Recording of more
        than one channel.
    ChannelError
        The recording has no channel of that name.
    """
    if is_recording(x):
        if value is None or isinstance(value, str):
            return recording_channel(x, value, role)[0]
        return value
    if isinstance(value, str):
        raise ParameterError(f"{role}={value!r} names a channel, which needs a Recording",
                             hint=f"pass the Recording first, or the {role}'s samples")
    return value


def channel_input(x, fs=None, channel="", unit="", *, name="x"):
    """The data of an analysis function: a Recording's channel, or an array and its rate.

    A notebook passes ``f(rec, "accel_bearing_y")`` (or ``f(rec, channel=...)``) and
    the result carries the channel's name and unit; a script passes ``f(x, fs,
    channel=..., unit=...)`` as before.

    Parameters
    ----------
    x : Recording or array_like
        The recording, or the samples of one channel. [unit]
    fs : float or str, optional
        With an array, its sample rate [Hz] (required). With a Recording, the channel's
        name (instead of ``channel``) or None: the rate is the recording's.
    channel : str
        The channel's name: with an array, carried into the result; with a Recording,
        the channel taken (when ``fs`` does not name it).
    unit : str
        With an array, its unit, carried into the result. With a Recording, "" (the
        channel's own) or the same unit.
    name : str
        The argument's name in the errors.

    Returns
    -------
    values : ndarray or array_like
        The channel's samples (checked by the caller).
    fs : float
        The sample rate, as given or the recording's. [Hz]
    channel : str
        The channel's name ("" for an unnamed array).
    unit : str
        The channel's unit ("" when not known).

    Raises
    ------
    ParameterError
        An array without ``fs``, a channel name given with an array, a Recording given
        a rate, two different channel names, or a unit that is not the channel's.
    ChannelError
        The recording has no such channel.
    """
    if is_recording(x):
        if fs is not None and not isinstance(fs, str):
            raise ParameterError(
                f"{name} is a Recording, which has its own sample rate; the argument after "
                f"it names the channel, got {fs!r}",
                hint='e.g. welch_psd(rec, "accel_bearing_y")')
        if isinstance(fs, str) and channel and channel != fs:
            raise ParameterError(f"two channel names given, {fs!r} and channel={channel!r}",
                                 hint="name the channel once")
        values, ch, rec_unit = recording_channel(x, fs if isinstance(fs, str) else channel)
        if unit and unit != rec_unit:
            raise ParameterError(
                f"unit={unit!r} given for channel {ch!r}, which the recording holds in "
                f"{rec_unit!r}",
                hint="leave unit out (the recording's is used) or convert the channel first")
        return values, float(x.fs), ch, rec_unit
    if fs is None:
        raise ParameterError(f"{name} is an array and no sample rate fs was given",
                             hint="pass fs in Hz, or a Recording and a channel name")
    if isinstance(fs, str):
        raise ParameterError(f"channel name {fs!r} given with an array; a name picks a "
                             "channel of a Recording",
                             hint=f"pass the Recording, or fs in Hz and channel={fs!r}")
    return x, fs, channel or "", unit or ""


def _whole(value) -> bool:
    """Whether ``value`` is a real number (not a bool) with an integral, finite value."""
    return not isinstance(value, bool) and isinstance(value, numbers.Real) and (
        isinstance(value, numbers.Integral)
        or (math.isfinite(value) and float(value).is_integer()))


def _real(value):
    """``value`` as a float when it is one real number (a 0-d numeric array included;
    a bool, a string, None or an array of several refused), else None."""
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None
    return float(value)


def check_axis(arr, axis) -> int:
    """``axis`` of ``arr`` as a non-negative int."""
    if not _whole(axis):
        raise ParameterError(f"axis must be an integer, got {axis!r}")
    if not -arr.ndim <= axis < arr.ndim:
        raise ParameterError(f"axis {axis!r} is out of range for shape {arr.shape}")
    return int(axis) % arr.ndim


def check_positive(value, name, *, allow_zero=False, allow_inf=False, hint=None) -> float:
    """One finite real number ``> 0`` (``>= 0`` with ``allow_zero``) as a float;
    ``allow_inf`` also takes ``inf`` (a rigid element's stiffness).

    A bool, a string, None and an array of more than one value are refused (a 0-d
    numeric array is one number).

    >>> check_positive(2, "cutoff")
    2.0
    """
    v = _real(value)
    if v is None:
        raise ParameterError(f"{name} must be a number, got {value!r}", hint=hint)
    if not ((math.isfinite(v) or (allow_inf and v == math.inf))
            and (v >= 0 if allow_zero else v > 0)):
        rigid = "; inf for rigid" if allow_inf else ""
        need = f"positive (> 0{rigid})" if allow_inf else ">= 0" if allow_zero else "> 0"
        raise ParameterError(f"{name} must be {need}, got {v}", hint=hint)
    return v


def _numbers(value, name, hint) -> np.ndarray:
    """``value`` as a float64 array; bools (a quantity is not True), strings, None and
    complex values refused."""
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in "iuf":
            raise TypeError(raw.dtype)
        return raw.astype(np.float64, copy=False)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must hold numbers, got {value!r}", hint=hint) from None


def check_positive_array(value, name, *, allow_zero=False, allow_inf=False,
                         hint=None) -> np.ndarray:
    """Finite values ``> 0`` (``>= 0`` with ``allow_zero``) as a float64 array (a scalar
    as a 0-d one), for formulas that broadcast over their arguments; ``allow_inf`` also
    takes ``inf`` (a rigid element's stiffness).

    >>> check_positive_array([0.02, 0.025], "diameter_m")
    array([0.02 , 0.025])
    """
    arr = _numbers(value, name, hint)
    finite = np.isfinite(arr) | (arr == math.inf) if allow_inf else np.isfinite(arr)
    if not np.all(finite) or np.any(arr < 0 if allow_zero else arr <= 0):
        need = ("positive (inf for rigid)" if allow_inf else
                f"{'>= 0' if allow_zero else 'positive'} and finite")
        raise ParameterError(
            f"{name} must be {need}, got {value!r}",
            hint=hint or f"give {name} in SI units (m, Pa, kg/m^3 ...)",
        )
    return arr


def check_options(value, cls, name, *, default, hint, what=None):
    """An option object (``SimOptions``, ``PeakCriteria`` ...) or ``default`` for None.

    Parameters
    ----------
    value : object
        What the caller passed.
    cls : type
        The option class ``value`` must be an instance of.
    name : str
        The argument's name, for the message.
    default : object
        Returned when ``value`` is None (usually ``cls()``, or a module's defaults).
    hint : str
        How to build one, for the message.
    what : str, optional
        The class as the message names it; default ``cls.__name__``.

    Returns
    -------
    object
        ``value``, or ``default``.

    Raises
    ------
    ParameterError
        ``value`` is neither None nor a ``cls``.
    """
    if value is None:
        return default
    if not isinstance(value, cls):
        raise ParameterError(f"{name} must be a {what or cls.__name__} or None, got "
                             f"{type(value).__name__}", hint=hint)
    return value


def check_fraction(value, name, *, hint=None) -> float:
    """A fraction in ``(0, 1]`` (a safety factor, a share) as a float.

    >>> check_fraction(0.8, "safety_factor")
    0.8
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (
            0.0 < float(value) <= 1.0):
        raise ParameterError(f"{name} must be in (0, 1], got {value!r}", hint=hint)
    return float(value)


def check_nut_position(nut_position_m, length_m) -> np.ndarray:
    """The nut's position(s) [m] from the motor-end (fixed) support as a float64 array,
    each within ``[0, length_m]`` (``length_m`` [m] the span between the supports).

    >>> check_nut_position(0.25, 0.5)
    array(0.25)
    """
    length = check_positive(length_m, "length_m",
                            hint="give the span between the supports in m")
    x = _numbers(nut_position_m, "nut_position_m", "give the nut position(s) in m")
    if not np.all(np.isfinite(x)) or np.any(x < 0) or np.any(x > length):
        raise ParameterError(
            f"nut_position_m must lie in [0, length_m = {length}], got {nut_position_m!r}",
            hint="measure the nut position from the motor-end (fixed) support",
        )
    return x


def check_count(value, name, *, minimum=1, hint=None) -> int:
    """A count (of modes, elements, microsteps ...): a whole number ``>= minimum``.

    One message for every way it can be wrong (a bool, a fraction, too small).

    >>> check_count(3.0, "n_modes")
    3
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (
            math.isfinite(value) and float(value).is_integer() and value >= minimum):
        raise ParameterError(f"{name} must be a whole number >= {minimum}, got {value!r}",
                             hint=hint)
    return int(value)


def check_int(value, name, *, minimum=None, hint=None) -> int:
    """An integer (a bool refused; a float that is integral accepted), at least ``minimum``.

    >>> check_int(4.0, "order", minimum=1)
    4
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or (
            not isinstance(value, numbers.Integral)
            and not (math.isfinite(value) and float(value).is_integer())):
        raise ParameterError(f"{name} must be an integer, got {value!r}", hint=hint)
    v = int(value)
    if minimum is not None and v < minimum:
        raise ParameterError(f"{name} must be >= {minimum}, got {v}", hint=hint)
    return v


def check_range(value, name, low, high, *, hint=None) -> float:
    """A finite real number within ``[low, high]`` as a float."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name} must be a number, got {value!r}", hint=hint)
    v = float(value)
    if not (math.isfinite(v) and low <= v <= high):
        raise ParameterError(f"{name} must be within [{low:g}, {high:g}], got {v}", hint=hint)
    return v


def check_window(window, polyorder, deriv, n) -> tuple[int, int]:
    """A Savitzky-Golay window and polynomial order as ints, checked against the data.

    ``window`` [samples] must be an odd integer ``>= 3`` and at most ``n`` (the samples
    along the time axis); ``polyorder`` an integer with ``deriv <= polyorder < window``
    (``deriv`` the derivative the filter gives).

    >>> check_window(21.0, 3, 1, 1000)
    (21, 3)
    """
    if not _whole(window) or window < 3 or window % 2 == 0:
        raise ParameterError(f"window must be an odd integer >= 3 samples, got {window!r}")
    if not _whole(polyorder) or not deriv <= polyorder < window:
        raise ParameterError(
            f"polyorder must be an integer with {deriv} <= polyorder < window ({window}), "
            f"got {polyorder!r}"
        )
    if window > n:
        raise ParameterError(f"window ({window}) is longer than the signal ({n} samples)")
    return int(window), int(polyorder)
