"""Which clock of a file to read, at what rate, and how it becomes a Recording (not
public API): shared by the TDMS and text readers and :mod:`vibelab.io.core`.

* :func:`group_pool`, :func:`find_clock`, :func:`select_names`, :func:`default_chooser`
  -- the clock and channels that ``group=`` / ``channels=`` name;
* :func:`clock_rate` -- the sample rate to read a clock at (the file's, or ``fs=``);
* :func:`clock_meta`, :func:`new_recording` -- the reader's meta of a clock, and its
  freshly read buffer converted to SI (and by a rig) as a read-only Recording.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping, Sequence

import numpy as np

from .._hints import near_hint
from ..errors import ChannelError, FileFormatError, TimebaseError
from ..recording import Recording
from ._common import (
    ClockInfo,
    FileFormatWarning,
    TimingWarning,
    physical_rate,
    rates_agree,
    trimmed_match,
)
from ._spectrum import DbConversion, apply_conversions, channel_conversion, is_spectrum_axis


def group_pool(clocks: Sequence[ClockInfo], group: str) -> list[ClockInfo]:
    """The clocks of a group (or clock key) by name; names padded with spaces in the file
    (``" traj_000 "``) match after trimming when only one group trims to ``group``."""
    exact = [c for c in clocks if c.key == group or c.group == group]
    if exact:
        return exact
    names = {c.group for c in clocks if c.group} | {c.key for c in clocks}
    hit = trimmed_match(group, names)
    if hit is None:
        return []
    return [c for c in clocks if c.key == hit or c.group == hit]


def find_clock(clocks: Sequence[ClockInfo], group, channels, path) -> ClockInfo:
    """The clock to read: by key/group name, or the one holding all ``channels``."""
    readable = [c for c in clocks if c.channels]
    if group is not None:
        matches = group_pool(readable, group)
        if not matches:
            keys = sorted({c.key for c in clocks} | {c.group for c in clocks if c.group})
            raise ChannelError(
                f"no group {group!r} with readable channels", path=path,
                hint=near_hint([group], keys, "groups"),
            )
        if len(matches) > 1 and channels:
            holding = [c for c in matches if all(n in c.channels for n in channels)]
            if len(holding) == 1:
                return holding[0]
        if len(matches) > 1:
            raise TimebaseError(
                f"group {group!r} holds {len(matches)} clocks", path=path,
                hint=f"pass group= one of {[c.key for c in matches]}",
            )
        return matches[0]
    if channels:
        holding = [c for c in readable if all(n in c.channels for n in channels)]
        if len(holding) == 1:
            return holding[0]
        known = {n for c in readable for n in c.channels}
        missing = [n for n in channels if n not in known and trimmed_match(n, known) is None]
        if missing and len(readable) > 1:
            there = [f"{c.group}/{n}" if c.group else n for c in readable for n in c.channels]
            raise ChannelError(f"the file has no channel {missing}", path=path,
                               hint=near_hint(missing, there, "channels"))
        holding = [c for c in readable
                   if all(trimmed_match(n, c.channels) or n in c.channels for n in channels)]
        if len(holding) == 1:
            return holding[0]
    if len(readable) == 1:
        return readable[0]
    if not readable:
        raise FileFormatError(
            "the file holds no numeric channel with samples", path=path,
            hint="see `vibelab info` for what it contains",
        )
    raise TimebaseError(
        f"the file holds {len(readable)} clocks (groups {[c.key for c in readable]})",
        path=path,
        hint="pass group= (or --group) to choose one, or use vibelab.io.read_all",
    )


def clock_rate(clock: ClockInfo, fs, path) -> float:
    """The sample rate to read a clock at [Hz]: ``fs`` when given (it overrides the file's
    time base, with a :class:`TimingWarning` when the two disagree), else the file's.

    Raises
    ------
    TimebaseError
        No ``fs`` and the clock has no usable time base: none at all, a time column
        that is not uniform or cannot be a clock, or a rate that is not physical.
    """
    timing = clock.timing or {}
    if fs is not None:
        fs = float(fs)
        if clock.fs is not None and not rates_agree(fs, clock.fs, rtol=1e-9):
            source = timing.get("source") or {"tdms": "wf_increment",
                                              "lvm": "Delta_X"}.get(clock.kind, "header")
            warnings.warn(
                f"{path}: {clock.key!r}: using fs={fs:g} Hz as given; the file's time base "
                f"({source}) says {clock.fs:.9g} Hz",
                TimingWarning, stacklevel=4,
            )
        return fs
    if clock.fs is None:
        if timing.get("error"):
            raise TimebaseError(
                f"{clock.key!r}: {timing['source']} cannot be a clock: {timing['error']}",
                path=path,
                hint="pass the sample rate with fs= (or --fs HZ on the command line)",
            )
        if timing and not timing.get("uniform", True):
            raise TimebaseError(
                f"{clock.key!r}: the time is not uniform "
                f"({timing_summary(timing)})",
                path=path,
                hint="resample it onto a uniform clock with "
                     "vibelab.signal.resample(time, values, fs), or pass fs= (--fs)",
            )
        what = (f"group {clock.key!r} has no time base (no wf_increment)"
                if clock.kind == "tdms" else
                f"{clock.key!r}: the MAT-file has no sample rate (no variable fs, Fs, "
                "sample_rate or dt, no time vector t)" if clock.kind == "mat" else
                "the file has no time base (no time column, Delta_X or fs_hz header)")
        raise TimebaseError(
            what, path=path,
            hint="pass the sample rate with fs= (or --fs HZ on the command line)",
        )
    if not physical_rate(clock.fs):
        raise TimebaseError(
            f"{clock.key!r}: the file's time base gives {clock.fs:.3g} Hz, not a physical "
            "sample rate", path=path,
            hint="the time base is damaged or in another unit; pass the sample rate with "
                 "fs= (--fs HZ), or time_unit= (--time-unit) for a time column",
        )
    return clock.fs


def timing_summary(timing: Mapping) -> str:
    """:meth:`TimingReport.summary` of a report stored as a dict, and its tolerance."""
    from dataclasses import fields

    from ..timing import TimingReport

    names = {f.name for f in fields(TimingReport)}
    values = {k: v for k, v in timing.items() if k in names}
    values["gaps"] = tuple(tuple(g) for g in values.get("gaps", ()))
    report = TimingReport(**values)
    return f"{report.summary()}; allowed deviation {report.tolerance_s:.3g} s"


def clock_meta(path, clock: ClockInfo, names, file_info, fs_given: bool, db_ref=None):
    """``(meta, conversions)`` of the named channels of one clock, as every reader gives
    them: ``meta`` as documented in :mod:`vibelab.recording` (``channel_sources`` are
    ``"group/channel"`` for TDMS, the channel name for text), and per channel the
    :func:`vibelab.units.normalize_unit` conversion of its file unit to SI.

    A channel flagged in the file (:attr:`ClockInfo.flags`) is kept in
    ``meta["channel_flags"]`` with a :class:`FileFormatWarning`. A clock whose channels
    all lie on a frequency axis (a stored spectrum, :mod:`vibelab.io._spectrum`) is
    marked ``meta["x_dimension"] = "frequency"``; its channels in dB are converted with
    ``db_ref`` (the parsed reference, or None) or the reference their unit states, and
    listed in ``meta["spectrum_db"]``.
    """
    conv = []
    unknown = {}
    unit_of = dict(zip(clock.channels, clock.units, strict=True))
    props_of = clock.channel_properties
    for name in names:
        unit = unit_of[name]
        c = channel_conversion(name, unit, props_of.get(name), db_ref, path, clock.kind)
        conv.append(c)
        if not c.known:
            unknown[name] = unit
        elif c.ambiguous:
            where = name if clock.group is None else f"{clock.group}/{name}"
            warnings.warn(f"{path}: channel '{where}': unit {unit!r} {c.ambiguous}; "
                          "a rig channel entry with unit = \"...\" says otherwise",
                          FileFormatWarning, stacklevel=5)
    meta = dict(file_info["meta"])
    meta.update({
        "source": os.fspath(path),
        "format": clock.kind,
        "group": clock.group,
        "start_time": clock.start_time,
        "file_properties": dict(file_info["file_properties"]),
        "group_properties": dict(clock.group_properties),
        "channel_properties": {n: dict(clock.channel_properties.get(n, {})) for n in names},
        "channel_sources": {n: n if clock.group is None else f"{clock.group}/{n}"
                            for n in names},
        "unknown_units": unknown,
        "skipped_channels": dict(clock.skipped),
    })
    if clock.timing is not None:
        meta["timing"] = dict(clock.timing)
    if fs_given:
        meta["fs_source"] = "given (fs=)"
    if names and all(is_spectrum_axis(n, props_of.get(n), clock.kind) for n in names):
        meta["x_dimension"] = "frequency"
    db = {n: {"reference": c.reference, "reference_si": c.factor, "unit": c.unit,
              "stated_by": c.stated_by}
          for n, c in zip(names, conv, strict=True) if isinstance(c, DbConversion)}
    if db:
        meta["spectrum_db"] = db
    skew = {n: float(clock.skew[n]) for n in names if n in clock.skew}
    if any(skew.values()):
        # one DAQ task's channels, converted in turn: sample k of channel c was taken at
        # t0 + skew[c] + k / fs (nothing is shifted)
        meta["channel_skew_s"] = skew
    flags = {n: clock.flags[n] for n in names if n in clock.flags}
    if flags:
        meta["channel_flags"] = flags
        for n, why in flags.items():
            where = n if clock.group is None else f"{clock.group}/{n}"
            warnings.warn(f"{path}: channel '{where}': {why}", FileFormatWarning,
                          stacklevel=5)
    return meta, conv


def new_recording(data: np.ndarray, names, conversions, *, fs: float, t0: float,
                  meta: dict, history: tuple, rig=None) -> Recording:
    """A reader's freshly read buffer as a read-only :class:`Recording` in SI.

    ``data`` (``(n_samples, len(names))`` float64) belongs to the reader alone: it is
    converted here in place -- each column by its file unit's factor (``conversions``,
    from :func:`clock_meta`), then by the rig's (:meth:`vibelab.rig.Rig.mapping`),
    which also renames the channels -- and then made read-only, so the Recording wraps
    it without a copy and nothing writes into it afterwards. This is the only place
    vibelab writes into the array of a Recording.
    """
    apply_conversions(data, conversions, meta.get("source"))
    channels = tuple(names)
    units = tuple(c.unit for c in conversions)
    if rig is not None:
        m = rig.mapping(channels, units, meta)
        for j, factor in enumerate(m.factors):
            if factor != 1.0:
                data[:, j] *= factor
        channels, units = m.channels, m.units
        meta = {**meta, **m.meta_dict()}
        history = tuple(history) + (m.step,)
    data.flags.writeable = False
    return Recording(data, fs=fs, channels=channels, units=units, t0=t0, meta=meta,
                     history=history)


def select_names(clock: ClockInfo, channels, path) -> list[str]:
    if channels is None:
        return list(clock.channels)
    names = [channels] if isinstance(channels, str) else list(channels)
    names = [n if n in clock.channels else (trimmed_match(n, clock.channels) or n)
             for n in names]
    missing = [n for n in names if n not in clock.channels]
    if missing:
        raise ChannelError(
            f"group {clock.key!r} has no channel {missing}", path=path,
            hint=near_hint(missing, clock.channels, "channels"),
        )
    return names


def default_chooser(group, channels, path):
    def choose(clocks):
        names = None if channels is None else (
            [channels] if isinstance(channels, str) else list(channels))
        clock = find_clock(clocks, group, names, path)
        return clock, select_names(clock, names, path)
    return choose
