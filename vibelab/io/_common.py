"""Pieces shared by the TDMS and text readers/writers (not public API).

* :class:`ClockInfo` -- what a file says about one clock (a set of channels that share
  a sample rate, start offset, start time and length), from metadata only;
* ISO 8601 UTC time strings <-> integer nanoseconds <-> TDMS timestamps;
* JSON encoding of ``meta`` values for file properties;
* atomic writing: :func:`atomic_output`, re-exported from :mod:`vibelab.io.output`.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._hints import near_hint, near_names  # noqa: F401  (io's readers use them from here)
from ..errors import FileFormatError, ParameterError
from .output import atomic_output  # noqa: F401  (the readers' writers use it from here)

#: ``meta`` keys that the readers fill in from the file itself; the writers do not store
#: them as vibelab meta (they are re-derived on reading).
READER_KEYS = frozenset({
    "source", "group", "start_time", "file_properties", "group_properties",
    "channel_properties", "channel_sources", "unknown_units", "skipped_channels",
    "timing", "format", "fs_source", "comments", "channel_flags", "channel_skew_s",
    "x_dimension", "spectrum_db",
})

class TimingWarning(UserWarning):
    """A file's stated time base disagrees with its time column or with the ``fs=`` given
    (the message says which one was used)."""


class RigMatchWarning(UserWarning):
    """A rig maps none of a file's channels (the message lists the file's channel names)."""


class FileFormatWarning(UserWarning):
    """A file was read, but something in it is damaged, odd or left out (the message says
    what); also what nptdms logs about a file it reads."""


#: Sample rates vibelab takes as physical. [Hz] The slowest loggers sample about once a
#: day (1.2e-5 Hz) and the fastest digitisers at about 1e11 samples/s; outside
#: ``[FS_MIN_HZ, FS_MAX_HZ]`` a rate is a typo or a damaged file (``fs = 1e-308`` makes
#: every duration infinite), and inside it ``1 / fs`` and ``n / fs`` stay finite for any
#: number of samples a file can hold.
FS_MIN_HZ = 1e-6
FS_MAX_HZ = 1e12


def physical_rate(fs) -> bool:
    """Whether ``fs`` [Hz] is a finite rate within ``[FS_MIN_HZ, FS_MAX_HZ]``."""
    try:
        value = float(fs)
    except (TypeError, ValueError):
        return False
    return math.isfinite(value) and FS_MIN_HZ <= value <= FS_MAX_HZ


def check_regular_file(path, what: str = "data file", error=FileFormatError,
                       folder: str = "folder") -> Path:
    """Refuse a path that is missing, a folder, or not a regular file (a FIFO, a device or a
    socket would block ``open()`` or stream forever), before anything opens it."""
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise error("file not found", path=p, hint="check the path") from None
    except OSError as exc:
        raise error(f"cannot look at the file ({exc.strerror or exc})", path=p,
                    hint="check that it exists and that you may read it") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"is a {folder}, not a {what}", path=p, hint=f"give the {what} itself")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a FIFO (named pipe)" if stat.S_ISFIFO(st.st_mode) else
                "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        raise error(f"is {kind}, not a {what}", path=p,
                    hint=f"copy the data to a regular file and give that {what}")
    return p


# Relative agreement needed between two descriptions of the same sample rate (e.g. the
# exact rate vibelab wrote and 1 / wf_increment): a few float64 ulps.
RATE_RTOL = 1e-12


@dataclass(frozen=True)
class ClockInfo:
    """One clock of a file, as its metadata describes it (no sample data read).

    ``fs`` is ``None`` when the file gives no time base for these channels.
    Times in [s], rates in [Hz].
    """

    key: str  #: key of this clock in :func:`vibelab.io.read_all` (the TDMS group name)
    group: str | None  #: TDMS group, or None for text files
    channels: tuple[str, ...]  #: channel names in the file
    units: tuple[str, ...]  #: units as written in the file ("" if none)
    fs: float | None  #: sample rate [Hz], None without a time base
    t0: float  #: time of the first sample [s]
    n_samples: int  #: samples per channel
    #: absolute (UTC, ISO 8601) time of relative time 0, or None: sample k was taken at
    #: ``start_time + t0 + k / fs`` (as nptdms's ``time_track(absolute_time=True)``)
    start_time: str | None
    channel_properties: Mapping = field(default_factory=dict)
    group_properties: Mapping = field(default_factory=dict)
    skipped: Mapping = field(default_factory=dict)  #: {channel: why not read}
    time_channel: str | None = None  #: a timestamp channel giving the clock, if any
    timing: Mapping | None = None  #: check_timing report of the time channel, as a dict
    kind: str = "tdms"  #: "tdms", "lvm" or "csv"
    #: {channel: what is wrong with its values} (a scale that makes every value NaN ...)
    flags: Mapping = field(default_factory=dict)
    #: {channel: start after the clock's first sample [s]}: channels of one DAQ task
    #: sampled a convert period apart (only the channels that have a skew entry)
    skew: Mapping = field(default_factory=dict)

    @property
    def duration(self) -> float | None:
        """``n_samples / fs`` [s], or None without a time base."""
        return None if self.fs is None else self.n_samples / self.fs


# ----------------------------------------------------------------------------- time
_EPOCH_1904_NS = int(np.datetime64("1904-01-01T00:00:00", "ns").astype(np.int64))


def ns_to_iso(ns: int) -> str:
    """Integer nanoseconds since 1970 (UTC) -> ISO 8601 string with ``Z``.

    The fraction is written with as few digits as keep the value exact (none for whole
    seconds, up to 9), so the same instant always gives the same string.
    """
    ns = int(ns)
    sec, frac = divmod(ns, 1_000_000_000)
    text = str(np.datetime64(sec, "s"))
    if frac:
        text += "." + f"{frac:09d}".rstrip("0")
    return text + "Z"


_OFFSET_RE = re.compile(r"([+-])(\d{2})(?::?(\d{2}))?$")


def iso_to_ns(text: str, *, path=None, what: str = "start_time") -> int:
    """ISO 8601 text (``Z``, ``+hh:mm``, ``+hhmm``, ``+hh``; naive = UTC) -> ns since 1970 UTC."""
    s = str(text).strip()
    offset_ns = 0
    if s.endswith("Z") or s.endswith("z"):
        s = s[:-1]
    else:
        # a trailing UTC offset after the time part (the date's own '-' come before it)
        tpos = s.find("T") if "T" in s else s.find(" ")
        m = _OFFSET_RE.search(s) if tpos >= 0 else None
        if m is not None and m.start() > tpos:
            hh, mm = int(m.group(2)), int(m.group(3) or 0)
            if hh > 23 or mm > 59:
                raise ParameterError(
                    f"{what} {text!r} has a UTC offset out of range", path=path,
                    hint="write the offset as +hh:mm (at most +23:59), or use Z for UTC",
                )
            off = (hh * 3600 + mm * 60) * 1_000_000_000
            offset_ns = off if m.group(1) == "+" else -off
            s = s[:m.start()]
    try:
        value = np.datetime64(s.replace(" ", "T"), "ns")
    except ValueError:
        raise ParameterError(
            f"{what} {text!r} is not an ISO 8601 time", path=path,
            hint="write it like 2024-05-01T12:00:00.5Z",
        ) from None
    return int(value.astype(np.int64)) - offset_ns


def tdms_timestamp_to_ns(ts) -> int:
    """A :class:`nptdms.timestamp.TdmsTimestamp` -> integer ns since 1970 (exact rounding)."""
    frac_ns = (int(ts.second_fractions) * 1_000_000_000 + (1 << 63)) >> 64
    return _EPOCH_1904_NS + int(ts.seconds) * 1_000_000_000 + frac_ns


def ns_to_tdms_timestamp(ns: int):
    """Integer ns since 1970 -> :class:`nptdms.timestamp.TdmsTimestamp` (2^-64 s fractions)."""
    from nptdms.timestamp import TdmsTimestamp

    rel = int(ns) - _EPOCH_1904_NS
    sec, frac_ns = divmod(rel, 1_000_000_000)
    fractions = (frac_ns << 64) // 1_000_000_000
    # round up so that converting back (round to nearest) gives frac_ns exactly
    if ((fractions * 1_000_000_000 + (1 << 63)) >> 64) != frac_ns:
        fractions += 1
    return TdmsTimestamp(sec, fractions)


def datetime64_to_ns(value) -> int:
    """A numpy datetime64 (any unit) -> integer ns since 1970."""
    return int(np.datetime64(value, "ns").astype(np.int64))


# ----------------------------------------------------------------------------- meta <-> JSON
def json_default(obj):
    """``json.dumps`` fallback: numpy scalars/arrays, mappings, tuples, sets, paths."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Mapping):
        return dict(obj)
    if isinstance(obj, set | frozenset):
        return sorted(obj)
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if hasattr(obj, "to_dict"):
        return obj.to_dict()
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def to_json(value) -> str:
    """Compact JSON text of a meta value (NaN/inf allowed, as Python's json writes them)."""
    return json.dumps(value, default=json_default, separators=(",", ":"), sort_keys=False)


def is_scalar_property(value) -> bool:
    """A value a file property can hold as is (str, bool, int, finite or not float)."""
    return isinstance(value, str | bool | int | float) and not isinstance(value, np.generic)


def plain(value):
    """Property values as plain Python (numpy scalars -> Python, timestamps -> ISO text)."""
    from nptdms.timestamp import TdmsTimestamp

    if isinstance(value, TdmsTimestamp):
        return ns_to_iso(tdms_timestamp_to_ns(value))
    if isinstance(value, np.datetime64):
        return ns_to_iso(datetime64_to_ns(value))
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    return value


def fs_applies(clock: ClockInfo, clocks, fs) -> bool:
    """Whether a caller's ``fs=`` is the rate of ``clock`` when every clock of a file is
    read (:func:`vibelab.io.read_all`, :func:`vibelab.io.describe`).

    ``fs`` is the rate of the clock that is read: of a clock without a usable time base
    always, and of a clock with one when it is the file's only clock (a millisecond time
    column read as seconds, a wrong ``wf_increment``). With several timed clocks it cannot
    be the rate of all of them, so it is used only where the file gives none.
    """
    if fs is None:
        return False
    if clock.fs is None or not physical_rate(clock.fs):
        return True
    return sum(1 for c in clocks if c.channels) == 1


def trimmed_match(name: str, candidates) -> str | None:
    """The one candidate equal to ``name`` after trimming padding, or None (none, or more
    than one: ambiguous)."""
    hits = list(dict.fromkeys(c for c in candidates if str(c).strip() == str(name).strip()))
    return hits[0] if len(hits) == 1 else None


def rates_agree(a: float, b: float, rtol: float = RATE_RTOL) -> bool:
    """Whether two sample rates describe the same clock (to a few ulps by default)."""
    return math.isclose(a, b, rel_tol=rtol, abs_tol=0.0)


# ----------------------------------------------------------------------------- writing
def check_target(rec, path: Path) -> None:
    """Refuse to write over a file the recording came from."""
    target = Path(path).resolve()
    sources = []
    src = rec.meta.get("source")
    if src:
        sources.append(src)
    for s in rec.meta.get("sources", ()) or ():
        sources.append(s)
    for s in sources:
        try:
            same = Path(os.fspath(s)).resolve() == target
        except (TypeError, ValueError, OSError):
            same = False
        if same:
            raise ParameterError(
                "refusing to overwrite the file this recording was read from",
                path=path,
                hint="write to another path; vibelab never modifies its input files",
            )
