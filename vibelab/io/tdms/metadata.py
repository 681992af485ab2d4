"""TDMS metadata: a file's clocks (:class:`~vibelab.io._common.ClockInfo`), no sample data.

Channels of a group that share sample step, start offset, start time and length are one
clock (one DAQ task's channels a convert period apart too); units, properties, skipped
channels and the timing diagnostics of a timestamp channel come with it. What each
waveform property means is in the module docstring of :mod:`vibelab.io.tdms`.

References
----------
.. [1] A. Reeve et al., npTDMS documentation, "Reading TDMS files",
   https://nptdms.readthedocs.io/en/stable/reading.html (repository adamreeve/npTDMS).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from fractions import Fraction

import numpy as np

from ...errors import TimebaseError
from ...timing import check_timing
from .._common import (
    ClockInfo,
    datetime64_to_ns,
    ns_to_iso,
    physical_rate,
    plain,
    rates_agree,
    tdms_timestamp_to_ns,
)
from .scan import TruncatedFileWarning, _nptdms_errors, _opened

__all__ = ["tdms_clocks"]

# Properties vibelab writes itself, and the prefix of stored ``meta`` keys.
_FS_PROPERTY = "vibelab.fs_hz"
_HISTORY_PROPERTY = "vibelab.history"
_JSON_KEYS_PROPERTY = "vibelab.json_meta_keys"
_META_PREFIX = "meta."


# ============================================================================ metadata
def _plain_props(props: Mapping) -> dict:
    return {str(k): plain(v) for k, v in props.items()}


def _strip_vibelab(props: dict) -> dict:
    return {k: v for k, v in props.items()
            if not (k.startswith("vibelab.") or k.startswith(_META_PREFIX))}


def _skip_reason(channel, group=None, file_props=None) -> str | None:
    from nptdms import types

    dt = channel.data_type
    if len(channel) == 0:
        return "empty channel (no samples)"
    scales = _prop(channel, group, "NI_Number_Of_Scales") if group is not None else None
    if scales is not None:
        # each scale needs its own properties: a count above them is a damaged value
        # (nptdms would allocate a list of that many scales first)
        held = len(channel.properties) + len(group.properties) + len(file_props or {})
        try:
            bad = not 0 <= int(scales) <= held
        except (TypeError, ValueError, OverflowError):
            bad = True
        if bad:
            return (f"NI_Number_Of_Scales is {scales!r}, more scales than the "
                    f"{held} properties there are (a damaged value)")
    if dt is types.String:
        return "string channel"
    if dt is types.TimeStamp:
        return "timestamp channel (used for timing diagnostics)"
    if dt is None or dt is types.DaqMxRawData:  # DAQmx raw data: nptdms scales it
        return None
    if dt.nptype is None:
        return f"data type {dt.__name__} cannot be read as numbers"
    if dt.nptype.kind == "c":
        return "complex data"
    if dt.nptype.kind not in "biuf":
        return f"data type {dt.__name__} is not numeric"
    return None


def _scale_flag(channel, group) -> str | None:
    """What is wrong with a channel's NI scaling, or None: a scale property that is not a
    finite number (``inf`` made every value of a real DAQmx channel NaN)."""
    for where in (channel.properties, group.properties):
        for key, value in where.items():
            if not str(key).startswith("NI_Scale"):
                continue
            if isinstance(value, float | np.floating) and not math.isfinite(float(value)):
                return (f"scale property {key} is {float(value)!r}: its values are not "
                        "finite numbers")
    return None


def _check_declared_length(chans, group, n: int, path) -> None:
    """Warn when the writer stored more samples than the file holds: a file cut exactly
    at a segment boundary reads as complete otherwise. ``wf_samples`` is the length where
    a writer stores the whole record (vibelab does; DAQmx writes 1 and LabVIEW the
    samples of one write, both at most the length, so only a larger value says
    something is missing)."""
    declared = []
    for c in chans:
        value = c.properties.get("wf_samples")
        try:
            declared.append(int(value))
        except (TypeError, ValueError, OverflowError):
            continue
    most = max(declared, default=0)
    if most > n:
        warnings.warn(
            f"{path}: group {group.name!r}: the writer stored wf_samples = {most} but the "
            f"file holds {n} sample(s): {most - n} are missing (a file cut at a segment "
            "boundary?)", TruncatedFileWarning, stacklevel=6,
        )


def _prop(channel, group, name):
    if name in channel.properties:
        return channel.properties[name]
    return group.properties.get(name)


def _start_ns(value) -> int | None:
    from nptdms.timestamp import TdmsTimestamp

    if value is None:
        return None
    if isinstance(value, TdmsTimestamp):
        if int(value.seconds) == 0 and int(value.second_fractions) == 0:
            return None  # a zero timestamp (1904-01-01, the TDMS epoch): no start time
        return tdms_timestamp_to_ns(value)
    if isinstance(value, np.datetime64):
        return datetime64_to_ns(value)
    return None


def _rate(increment, exact) -> float | None:
    """fs from wf_increment; vibelab's exact stored rate when it agrees."""
    try:
        inc = float(increment)
    except (TypeError, ValueError):
        return None
    if not (math.isfinite(inc) and inc > 0):
        return None
    fs = 1.0 / inc
    # A writer stores wf_increment = 1 / fs rounded to float64; when a whole rate
    # reproduces the stored step exactly, it is the rate that was set (1 / 2e-5 gives
    # 49999.99999999999, but 1 / 50000 is exactly 2e-5).
    whole = float(round(fs))
    if whole > 0 and whole != fs and 1.0 / whole == inc:
        fs = whole
    if exact is not None:
        try:
            ex = float(exact)
        except (TypeError, ValueError):
            ex = None
        if ex is not None and ex > 0 and rates_agree(1.0 / ex, inc):
            return ex
    return fs


def _timestamps_seconds(channel) -> tuple[np.ndarray, int, Fraction]:
    """A timestamp channel as seconds from its first value, the first value [ns], and the
    exact span from the first to the last value [s] (TDMS ticks are 2^-64 s)."""
    raw = channel.read_data(scaled=False)
    seconds = np.asarray(raw["seconds"], dtype=np.int64)
    fractions = np.asarray(raw["second_fractions"], dtype=np.uint64)
    rel = (seconds - seconds[0]).astype(np.float64) + fractions.astype(np.float64) * 2.0**-64
    first = raw[0]
    first_ns = tdms_timestamp_to_ns(first)
    span_ticks = (((int(seconds[-1]) - int(seconds[0])) << 64)
                  + int(fractions[-1]) - int(fractions[0]))
    return rel - rel[0], first_ns, Fraction(span_ticks, 1 << 64)


def _one_clock_per_task(clocks: dict) -> tuple[dict, dict]:
    """Join the clocks of one group that are one DAQ task's: same rate and length, start
    times within one sample period. ``(clocks, {channel: skew [s]})``.

    A multi-channel NI task on a multiplexed ADC (the USB-6341's one converter) samples
    its channels one convert period apart and stamps each channel's ``wf_start_time``
    with its own first conversion, a few microseconds after the previous channel's.
    Those channels share the task's sample clock: sample ``k`` of each is taken at
    ``start + skew + k / fs`` with a fixed ``skew < 1 / fs``. They are one clock, timed
    by the earliest channel; every other channel's skew is its start minus that one's
    [s] (kept in ``meta["channel_skew_s"]``, nothing is shifted). Channels whose starts
    differ by a sample period or more, or whose rates or lengths differ, stay apart.

    References
    ----------
    .. [1] National Instruments, "NI 6341 Specifications" (multiplexed AI: one ADC,
       channels converted in turn at the convert clock rate), and "Interchannel Delay
       and Sampling Rate" (DAQmx: AI Convert Clock, the delay between the channels of
       one sample).
    """
    joined: list[list] = []  # per clock: [(original key, channels), ...]
    for key, chans in clocks.items():
        home = next((m for m in joined if _same_task(m, key)), None)
        if home is None:
            joined.append([(key, chans)])
        else:
            home.append((key, chans))
    out: dict = {}
    skews: dict = {}
    for members in joined:
        if len(members) == 1:
            out[members[0][0]] = members[0][1]
            continue
        origin = min(k[2] or 0 for k, _ in members)
        first = min((k for k, _ in members), key=lambda k: _after(k, origin))
        out[first] = [c for _, cs in members for c in cs]
        for k, cs in members:
            for c in cs:
                skews[c.name] = _after(k, origin) - _after(first, origin)
    return out, skews


def _after(key, origin_ns: int) -> float:
    """Seconds from ``origin_ns`` to the first sample of a clock key ``(fs, t0, start, n)``."""
    return ((key[2] or 0) - origin_ns) * 1e-9 + key[1]


def _same_task(members, key) -> bool:
    """Whether clock ``key`` joins the clock of ``members``: same physical rate and
    length, start time given in both or neither, all starts within one sample period."""
    fs, _t0, start, n = key
    k0 = members[0][0]
    if fs is None or not physical_rate(fs) or k0[0] != fs or k0[3] != n:
        return False
    if any((k[2] is None) != (start is None) for k, _ in members):
        return False
    keys = [k for k, _ in members] + [key]
    origin = min(k[2] or 0 for k in keys)
    times = [_after(k, origin) for k in keys]
    return max(times) - min(times) < 1.0 / fs


def _group_clocks(tdms, group, *, with_timing: bool = True, path=None) -> list[ClockInfo]:
    gprops = _strip_vibelab(_plain_props(group.properties))
    exact_fs = group.properties.get(_FS_PROPERTY)
    skipped: dict[str, str] = {}
    clocks: dict[tuple, list] = {}
    time_channels = []
    for ch in group.channels():
        why = _skip_reason(ch, group, tdms.properties)
        if why is not None:
            skipped[ch.name] = why
            if why.startswith("timestamp"):
                time_channels.append(ch)
            continue
        inc = _prop(ch, group, "wf_increment")
        fs = _rate(inc, exact_fs)
        offset = _prop(ch, group, "wf_start_offset")
        try:
            t0 = float(offset) if offset is not None else 0.0
        except (TypeError, ValueError):
            t0 = 0.0
        start = _start_ns(_prop(ch, group, "wf_start_time"))
        key = (fs, t0, start, len(ch))
        clocks.setdefault(key, []).append(ch)
    clocks, skews = _one_clock_per_task(clocks)
    out = []
    several = len(clocks) > 1
    for i, ((fs, t0, start, n), chans) in enumerate(clocks.items()):
        if several:
            label = f"{fs:g} Hz" if fs is not None else "no time base"
            key = f"{group.name} ({label})"
            if any(k[0] == fs for j, k in enumerate(clocks) if j != i):
                key = f"{group.name} ({label}, clock {i + 1})"
        else:
            key = group.name
        units = tuple(str(plain(_prop(c, group, "unit_string")) or "") for c in chans)
        _check_declared_length(chans, group, n, path)
        time_channel = None
        timing = None
        time_chan = next((t for t in time_channels if len(t) == n), None)
        report = None
        if time_chan is not None and with_timing and n >= 2:
            rel, first_ns, span = _timestamps_seconds(time_chan)
            try:
                report = check_timing(rel, fs_nominal=fs, span_s=span,
                                      tick_s=Fraction(1, 1 << 64))
            except TimebaseError as exc:
                # constant (a DAQmx digital-line log's Time), damaged: not a clock. Skip
                # it with a note; the clock keeps wf_increment, or needs fs=.
                report = None
                skipped[time_chan.name] = (f"timestamp channel that cannot be a clock "
                                           f"({exc.message})")
                if fs is None:
                    timing = {"source": f"timestamp channel {time_chan.name!r}",
                              "uniform": False, "error": exc.message}
        if report is not None:
            time_channel = time_chan.name
            timing = {"source": f"timestamp channel {time_chan.name!r}", **report.to_dict()}
            if fs is None and report.uniform:
                fs = report.fs_hz
                t0 = 0.0
                start = first_ns
        out.append(ClockInfo(
            key=key,
            group=group.name,
            channels=tuple(c.name for c in chans),
            units=units,
            fs=fs,
            t0=t0,
            n_samples=n,
            start_time=None if start is None else ns_to_iso(start),
            channel_properties={c.name: _plain_props(c.properties) for c in chans},
            group_properties=gprops,
            skipped=dict(skipped),
            time_channel=time_channel,
            timing=timing,
            flags={c.name: f for c in chans if (f := _scale_flag(c, group)) is not None},
            skew={c.name: skews[c.name] for c in chans if c.name in skews},
        ))
    if not clocks and skipped:
        out.append(ClockInfo(
            key=group.name, group=group.name, channels=(), units=(), fs=None, t0=0.0,
            n_samples=0, start_time=None, channel_properties={}, group_properties=gprops,
            skipped=dict(skipped),
        ))
    return out


def _file_meta(tdms) -> tuple[dict, dict, tuple]:
    """(file properties without vibelab's own, restored vibelab meta, stored history)."""
    import json

    props = _plain_props(tdms.properties)
    json_keys = set()
    if _JSON_KEYS_PROPERTY in props:
        try:
            json_keys = set(json.loads(props[_JSON_KEYS_PROPERTY]))
        except (TypeError, ValueError):
            json_keys = set()
    meta = {}
    for k, v in props.items():
        if k.startswith(_META_PREFIX):
            name = k[len(_META_PREFIX):]
            if name in json_keys:
                try:
                    v = json.loads(v)
                except (TypeError, ValueError):
                    pass
            meta[name] = v
    history: tuple = ()
    if _HISTORY_PROPERTY in props:
        try:
            history = tuple(json.loads(props[_HISTORY_PROPERTY]))
        except (TypeError, ValueError):
            history = ()
    return _strip_vibelab(props), meta, history


def tdms_clocks(path, *, with_timing: bool = True) -> tuple[list[ClockInfo], dict]:
    """The clocks of a TDMS file from its metadata (no channel data read).

    Parameters
    ----------
    path : str or os.PathLike
    with_timing : bool
        Also read timestamp channels (only those) for the timing diagnostics.

    Returns
    -------
    clocks : list of ClockInfo
        One per clock, groups in file order.
    file_info : dict
        ``file_properties``, ``meta`` (vibelab meta stored by :func:`write_tdms`),
        ``history``, ``scan`` (:class:`TdmsScan`).
    """
    with _opened(path) as (tdms, _fh, scan):
        clocks = []
        for group in tdms.groups():
            with _nptdms_errors(path, "the TDMS metadata"):
                clocks.extend(_group_clocks(tdms, group, with_timing=with_timing, path=path))
        fprops, meta, history = _file_meta(tdms)
    return clocks, {"file_properties": fprops, "meta": meta, "history": history, "scan": scan}

