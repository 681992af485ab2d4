"""NI TDMS files: metadata, fast reading into SI arrays, streaming, writing.

Reading goes through `nptdms <https://nptdms.readthedocs.io>`_ for the file structure
(segments, incremental metadata, DAQmx raw data and its scaling, big-endian and
interleaved layouts). The sample data of a group's plain numeric channels is then read
straight from the file into one preallocated ``(n_samples, n_channels)`` array
(column-major, so each channel is one contiguous block), from a plan made in ONE walk
over the segments for all the channels asked for: contiguous blocks are read into their
columns (a chunk holding several of them is read once and copied out), interleaved rows
are read once for all their channels (:mod:`vibelab.io._nptdms_fast`, the one module that
reads nptdms's private segment index; without it, the same values come through nptdms's
public API). Channels nptdms must decode (DAQmx raw data,
scaling) are read in one pass over its ``data_chunks`` when whole channels are read, or
through ``TdmsChannel.read_data`` for a range. A wide group (1,000 channels) costs what
bare ``TdmsFile.read`` costs, not one pass over the file per channel.

What a file's metadata means ([1]_, [2]_, [3]_):

* ``wf_increment`` is the sample step, ``fs = 1 / wf_increment`` [Hz];
* ``wf_start_offset`` is ``t0`` [s]; it may be missing (SignalExpress files), then
  ``t0 = 0`` (so ``time = t0 + k / fs`` still works where ``TdmsChannel.time_track``
  raises);
* ``wf_start_time`` is the absolute time (UTC) of relative time 0, kept as an ISO 8601
  string in ``meta["start_time"]``: sample ``k`` was taken at ``start_time + t0 + k / fs``
  (as nptdms's ``time_track(absolute_time=True)``), so chunks keep the same start time;
* ``wf_samples`` is **not** the channel length (DAQmx writes 1, LabVIEW the samples of one
  write) and is never used as one; only a value larger than the samples there makes a
  :class:`TruncatedFileWarning` (vibelab writes the whole length: a file cut exactly at a
  segment boundary shows so);
* ``unit_string`` is the unit, normalised to SI by :func:`vibelab.units.normalize_unit`;
* ``NI_ChannelName`` (the DAQmx physical channel, ``"Dev1/ai0"``) is kept in the
  channel properties, where :meth:`vibelab.rig.Rig.match` looks for it.

Channels of one group that differ in sample step, start offset, start time or
length run on different clocks and become different Recordings (keys
``"<group> (<fs> Hz)"``). Empty channels, string channels, timestamp channels and
data types nptdms cannot give as numbers are skipped with a note in
``meta["skipped_channels"]``. A timestamp channel of the same length gives the
clock of a group that has no ``wf_increment`` (if it is uniform, by
:func:`vibelab.timing.check_timing`) and the timing diagnostics otherwise.

**Truncated and damaged files.** A file that ends inside a segment (LabVIEW or the PC
stopped while logging; the segment's declared length runs past the end of the file, its
length is the "unknown" ``0xFFFFFFFFFFFFFFFF``, or the file ends inside a lead-in), or
that is damaged after complete segments (a lead-in that is not ``TDSm``, e.g. a
zero-filled region; metadata whose counts or lengths exceed its bytes; objects declaring
more data per chunk than their segment holds) is read up to the end of the last complete
segment, and a :class:`TruncatedFileWarning` says which bytes were left out. Every length
in the metadata is checked against the bytes that hold it before nptdms reads it, so a
damaged field cannot make anything allocate GiBs. A file with no
complete segment at all raises :class:`~vibelab.errors.FileFormatError`. (nptdms itself
would read a partial last chunk, giving channels of unequal length; leaving the whole
incomplete segment out keeps every channel of a clock the same length.)

References
----------
.. [1] National Instruments, "TDMS File Format Internal Structure",
   https://www.ni.com/en/support/documentation/supplemental/07/tdms-file-format-internal-structure.html
.. [2] A. Reeve et al., npTDMS documentation, "Reading TDMS files",
   https://nptdms.readthedocs.io/en/stable/reading.html (repository adamreeve/npTDMS).
.. [3] npTDMS test data ``nptdms/test/data/raw1.tdms`` (DAQmx raw logging) and
   ``Digital_Input.tdms`` (SignalExpress), repository adamreeve/npTDMS.
"""

from __future__ import annotations

import logging
import math
import os
import struct
import threading
import warnings
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, TimebaseError, VibelabError
from ..recording import Recording
from ..timing import check_timing
from ._clock import clock_meta, clock_rate, default_chooser, new_recording
from ._common import (
    READER_KEYS,
    ClockInfo,
    FileFormatWarning,
    atomic_output,
    check_target,
    datetime64_to_ns,
    fs_applies,
    is_scalar_property,
    iso_to_ns,
    ns_to_iso,
    ns_to_tdms_timestamp,
    physical_rate,
    plain,
    rates_agree,
    tdms_timestamp_to_ns,
    to_json,
)
from ._nptdms_fast import BLOCK as _BLOCK
from ._nptdms_fast import FALLBACK as _FALLBACK
from ._nptdms_fast import TOC_BIG_ENDIAN as _TOC_BIG_ENDIAN
from ._nptdms_fast import TOC_META as _TOC_META
from ._nptdms_fast import group_plans as _group_plans
from ._nptdms_fast import oversized_segment as _oversized_segment
from ._nptdms_fast import plan_of as _plan_of
from ._nptdms_fast import read_blocks as _read_blocks
from ._nptdms_fast import read_extents as _read_extents
from ._nptdms_fast import read_rows as _read_rows

__all__ = [
    "TruncatedFileWarning",
    "TdmsScan",
    "scan_segments",
    "tdms_clocks",
    "read_tdms",
    "read_tdms_all",
    "iter_tdms",
    "write_tdms",
]

_LEAD_IN = 28
_UNKNOWN_LENGTH = 0xFFFFFFFFFFFFFFFF
# Properties vibelab writes itself, and the prefix of stored ``meta`` keys.
_FS_PROPERTY = "vibelab.fs_hz"
_HISTORY_PROPERTY = "vibelab.history"
_JSON_KEYS_PROPERTY = "vibelab.json_meta_keys"
_META_PREFIX = "meta."
# Channel properties that describe the stored data and are re-made on writing.
_WAVEFORM_PROPS = ("wf_increment", "wf_start_offset", "wf_start_time", "wf_samples",
                   "unit_string", "NI_UnitDescription", "NI_Scaling_Status")


class TruncatedFileWarning(FileFormatWarning):
    """The TDMS file ends inside a segment; only the complete segments were read."""


# ============================================================================ segments
@dataclass(frozen=True)
class TdmsScan:
    """Where the complete segments of a TDMS file end (from the segment lead-ins only)."""

    file_size: int  #: size of the file [byte]
    complete_end: int  #: end of the last complete segment [byte]
    segments: int  #: number of complete segments
    reason: str | None  #: why the file is truncated, or None
    versions: tuple = ()  #: TDMS versions of the segments other than 4712/4713
    damaged: bool = False  #: the scan stopped at damage (not at a cut end)

    @property
    def truncated(self) -> bool:
        """Whether bytes after the last complete segment were left out."""
        return self.complete_end < self.file_size


def scan_segments(path) -> TdmsScan:
    """Walk the segment lead-ins of a TDMS file (28 bytes each) to find where it is complete.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.tdms`` file.

    Returns
    -------
    TdmsScan

    Raises
    ------
    FileFormatError
        If the file does not start with a TDMS lead-in (``TDSm``), or a segment
        in the middle of the file has a bad tag.
    """
    path = Path(path)
    size = path.stat().st_size
    pos = 0
    count = 0
    odd_versions: list[int] = []
    damaged = False
    reason = "the file is empty" if size == 0 else None
    with open(path, "rb") as fh:
        while pos < size:
            if size - pos < _LEAD_IN:
                reason = f"the file ends inside the lead-in of segment {count + 1}"
                break
            fh.seek(pos)
            lead = fh.read(_LEAD_IN)
            tag = lead[:4]
            if tag != b"TDSm":
                if pos == 0:
                    if tag == b"TDSh":
                        raise FileFormatError(
                            "this is a TDMS index file, not the data file", path=path,
                            hint="read the .tdms file next to it",
                        )
                    raise FileFormatError(
                        "not a TDMS file (it does not start with 'TDSm')", path=path,
                        hint="give a .tdms file written by LabVIEW, DAQmx or nptdms",
                    )
                # a zero-filled or overwritten region: the segments before it are
                # complete and are read (as for a cut tail), the rest is left out
                reason = (f"segment {count + 1} at byte {pos} does not start with 'TDSm' "
                          "(the file is damaged from there)")
                damaged = True
                break
            toc = struct.unpack("<i", lead[4:8])[0]
            endian = ">" if toc & _TOC_BIG_ENDIAN else "<"
            version = struct.unpack(endian + "i", lead[8:12])[0]
            if version not in (4712, 4713) and version not in odd_versions:
                odd_versions.append(version)
            next_offset, _raw_offset = struct.unpack(endian + "QQ", lead[12:28])
            if next_offset == _UNKNOWN_LENGTH:
                reason = (f"segment {count + 1} has an unknown length (the writer stopped "
                          "before closing the file)")
                break
            end = pos + _LEAD_IN + next_offset
            if end > size:
                reason = (f"segment {count + 1} declares {next_offset} bytes but the file "
                          f"ends {end - size} bytes short")
                break
            if toc & _TOC_META:
                if _raw_offset > next_offset:
                    reason = (f"segment {count + 1} at byte {pos} declares {_raw_offset} "
                              f"bytes of metadata in a segment of {next_offset}")
                    damaged = True
                    break
                fh.seek(pos + _LEAD_IN)
                bad = _metadata_problem(fh.read(_raw_offset), endian)
                if bad is not None:
                    reason = f"segment {count + 1} at byte {pos}: {bad}"
                    damaged = True
                    break
            pos = end
            count += 1
    return TdmsScan(file_size=size, complete_end=pos, segments=count, reason=reason,
                    versions=tuple(odd_versions), damaged=damaged)


# Bytes of a value of each TDMS data type (strings and DAQmx raw data are sized apart).
_TYPE_SIZES = {0: 0, 1: 1, 2: 2, 3: 4, 4: 8, 5: 1, 6: 2, 7: 4, 8: 8, 9: 4, 10: 8, 11: 16,
               0x19: 4, 0x1A: 8, 0x1B: 16, 0x21: 1, 0x44: 16, 0x08000C: 8, 0x10000D: 16}
_TYPE_STRING = 0x20


def _metadata_problem(meta: bytes, e: str) -> str | None:
    """What in a segment's metadata declares more than the metadata holds, or None.

    Walks the object list as the TDMS format lays it out (NI, "TDMS File Format Internal
    Structure": object count, then per object its path, raw data index and properties)
    and checks every count and length against the bytes that are left, so that a damaged
    length field is refused before nptdms allocates for it (a DAQmx raw-data-width count
    of 2^32 is a 16 GiB array). A data type it does not know ends the walk without a
    verdict (nptdms reports it)."""
    u32 = _U32[e].unpack_from
    n = len(meta)
    at = 0

    def word() -> int:
        """The next uint32 (``struct.error`` past the end)."""
        nonlocal at
        (value,) = u32(meta, at)
        at += 4
        return value

    def take(what, count, each) -> str | None:
        """Step over ``count`` items of ``each`` bytes, or say that fewer are left."""
        nonlocal at
        if count * each > n - at:
            return (f"{what} declares {count} x {each} bytes but {n - at} are left in "
                    "the metadata (a damaged length field)")
        at += count * each
        return None

    try:
        for _ in range(word()):  # objects
            bad = take("an object path", word(), 1)
            if bad:
                return bad
            index = word()
            if index == 0xFFFFFFFF or index == 0:
                pass
            elif index == 0x1269 or index == 0x126A:
                at += 16  # data type, dimension, values <Q
                bad = (take("a DAQmx scaler list", word(), 20 if index == 0x1269 else 17)
                       or take("a DAQmx raw data width list", word(), 4))
                if bad:
                    return bad
            else:  # the index's length counts itself; nptdms reads its fields, as here
                kind = word()
                at += 12 + (8 if kind == _TYPE_STRING else 0)  # dim, values [, bytes]
            for _ in range(word()):  # properties
                bad = take("a property name", word(), 1)
                if bad:
                    return bad
                kind = word()
                if kind == _TYPE_STRING:
                    bad = take("a string property", word(), 1)
                    if bad:
                        return bad
                elif kind in _TYPE_SIZES:
                    at += _TYPE_SIZES[kind]
                else:
                    return None
            if at > n:
                raise struct.error
    except struct.error:
        return f"the metadata ends inside an object (at byte {min(at, n)} of {n})"
    return None


_U32 = {"<": struct.Struct("<I"), ">": struct.Struct(">I")}


class _LimitedFile:
    """A read-only view of the first ``limit`` bytes of an open binary file.

    A read is never longer than what is left before ``limit``, so a damaged length
    field (a string "of 4 GiB") cannot make Python allocate its buffer before finding the
    file shorter.
    """

    def __init__(self, fh, limit: int):
        self._fh = fh
        self._limit = limit
        self._pos = 0
        self._at = None  # where the underlying file is, when known

    def tell(self):
        return self._pos

    def seek(self, offset, whence=os.SEEK_SET):
        if whence == os.SEEK_SET:
            pos = offset
        elif whence == os.SEEK_CUR:
            pos = self._pos + offset
        else:
            pos = self._limit + offset
        self._pos = max(0, pos)
        return self._pos

    def read(self, size=-1):
        pos = self._pos
        remaining = self._limit - pos
        if size is None or size < 0 or size > remaining:
            size = remaining if remaining > 0 else 0
        if self._at != pos:
            self._fh.seek(pos)
        data = self._fh.read(size)
        self._pos = self._at = pos + len(data)
        return data

    def readinto(self, buffer):
        view = memoryview(buffer).cast("B")
        remaining = max(0, self._limit - self._pos)
        n = min(len(view), remaining)
        if self._at != self._pos:
            self._fh.seek(self._pos)
        got = self._fh.readinto(view[:n])
        self._pos += got
        self._at = self._pos
        return got

    def close(self):
        pass


@contextmanager
def _nptdms_errors(path, what: str):
    """Turn what nptdms raises on a damaged file (KeyError for a missing scale property,
    NotImplementedError for a type byte it does not know, OSError for a seek past the end,
    ...) into a :class:`FileFormatError`. Wrap only calls into nptdms: vibelab's own bugs
    must keep their traceback."""
    try:
        yield
    except (VibelabError, MemoryError):
        raise
    except Exception as exc:
        inner = f"{type(exc).__name__}: {exc}"
        text = f"{what} {inner})" if what.endswith(";") else f"{what} ({inner})"
        raise FileFormatError(
            f"cannot read {text}", path=path,
            hint="the file is damaged or uses a feature nptdms does not support",
        ) from exc


class _NptdmsLogFilter(logging.Filter):
    """Turns what nptdms logs while vibelab reads a file into a :class:`FileFormatWarning`
    naming the file (nptdms prints its log lines to stderr by itself, which a library
    must not do); outside vibelab's reading nptdms logs as it always does."""

    def __init__(self):
        super().__init__()
        self.local = threading.local()

    def filter(self, record):
        stack = getattr(self.local, "paths", None)
        if not stack:
            return True
        warnings.warn(f"{stack[-1]}: nptdms: {record.getMessage()}", FileFormatWarning,
                      stacklevel=2)
        return False


_LOG_FILTER = _NptdmsLogFilter()


@contextmanager
def _nptdms_logging(path):
    """While open: nptdms's log records become warnings (see :class:`_NptdmsLogFilter`)."""
    import nptdms  # noqa: F401  (creates its loggers)
    from nptdms.log import log_manager

    for name in list(log_manager.loggers) + ["nptdms"]:
        log = logging.getLogger(name)
        if _LOG_FILTER not in log.filters:
            log.addFilter(_LOG_FILTER)
    stack = getattr(_LOG_FILTER.local, "paths", None)
    if stack is None:
        stack = _LOG_FILTER.local.paths = []
    stack.append(os.fspath(path))
    try:
        yield
    finally:
        stack.pop()


@contextmanager
def _opened(path, *, warn: bool = True):
    """``(TdmsFile opened for streaming, raw file handle, TdmsScan)`` for a path."""
    path = Path(path)
    with _nptdms_logging(path):
        with _opened_quietly(path, warn=warn) as opened:
            yield opened


@contextmanager
def _opened_quietly(path, *, warn: bool = True):
    from nptdms import TdmsFile

    scan = scan_segments(path)
    if scan.segments == 0:
        raise FileFormatError(
            f"the file holds no complete TDMS segment ({scan.reason})", path=path,
            hint="the first segment is damaged; there is nothing before it to read"
            if scan.damaged else
            "the file was cut before its first segment was written; nothing to read",
        )
    if scan.truncated and warn:
        warnings.warn(
            f"{path}: {scan.reason}; read the first {scan.segments} complete segment(s) "
            f"and left out the last {scan.file_size - scan.complete_end} byte(s)",
            TruncatedFileWarning,
            stacklevel=4,
        )
    what = "the TDMS metadata"
    if scan.versions:
        what += (f" (TDMS version {', '.join(map(str, scan.versions))}, not 4712 or "
                 "4713;")
    with open(path, "rb") as fh:
        # a cut file: nptdms sees its complete segments only. A whole file goes to nptdms
        # as it is (scan_segments has checked every length in its metadata).
        with _nptdms_errors(path, what):
            tdms = TdmsFile.open(_LimitedFile(fh, scan.complete_end) if scan.truncated
                                 else fh, raw_timestamps=True)
        bad = _oversized_segment(tdms)
        if bad is not None:
            tdms.close()
            index, start, why = bad
            if index == 0:
                raise FileFormatError(
                    f"segment 1 {why}", path=path,
                    hint="a length field of the file is damaged; nothing before it to read",
                )
            if warn:
                warnings.warn(
                    f"{path}: segment {index + 1} at byte {start} {why}; read the first "
                    f"{index} segment(s) and left out the last {scan.file_size - start} "
                    "byte(s)", TruncatedFileWarning, stacklevel=4)
            scan = TdmsScan(file_size=scan.file_size, complete_end=start, segments=index,
                            reason=f"segment {index + 1} {why}", versions=scan.versions)
            with _nptdms_errors(path, what):
                tdms = TdmsFile.open(_LimitedFile(fh, start), raw_timestamps=True)
        try:
            yield tdms, fh, scan
        finally:
            tdms.close()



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


# ============================================================================ data
def _read_through_nptdms(channel, dest: np.ndarray, start: int, path) -> None:
    """Samples ``start .. start + len(dest)`` of one channel by nptdms's ``read_data``."""
    stop = start + len(dest)
    for a in range(start, stop, _BLOCK):
        m = min(_BLOCK, stop - a)
        values = channel.read_data(offset=a, length=m)
        if len(values) != m:
            raise FileFormatError(
                f"channel {channel.name!r} gave {len(values)} of {m} samples at {a}",
                path=path, hint="the file is damaged",
            )
        dest[a - start:a - start + m] = values


def _read_group_through_nptdms(tdms, group: str, columns: dict, n: int, path) -> None:
    """Whole channels ``{name: float64 dest of n values}`` of one group in ONE pass over the
    file's data chunks (nptdms's ``data_chunks``), as ``TdmsFile.read`` reads them: each
    interleaved or DAQmx segment is decoded once for all its channels, not once per
    channel."""
    got = dict.fromkeys(columns, 0)
    for chunk in tdms.data_chunks():
        try:
            gchunk = chunk[group]
        except KeyError:
            continue
        for name, dest in columns.items():
            try:
                part = gchunk[name]
            except KeyError:
                continue
            m = len(part)
            if not m:
                continue
            a = part.offset
            if a + m > n:
                raise FileFormatError(
                    f"channel '{group}/{name}' holds more than its {n} indexed samples",
                    path=path, hint="the file is damaged",
                )
            with _nptdms_errors(path, f"channel '{group}/{name}'"):
                dest[a:a + m] = part[:]
            got[name] = max(got[name], a + m)
    short = {k: v for k, v in got.items() if v != n}
    if short:
        name, count = next(iter(short.items()))
        raise FileFormatError(
            f"channel '{group}/{name}' gave {count} of {n} samples", path=path,
            hint="the file is damaged",
        )


def _read_columns(tdms, fh, clock, names, data: np.ndarray, start: int, path,
                  cache=None) -> None:
    """Samples ``start .. start + len(data)`` of the named channels of a clock into the
    columns of ``data``: plain contiguous data straight from the file, the rest through
    nptdms (in one pass over the file when whole channels are read).

    ``cache`` (a dict kept while the file is open) holds each channel's plan, so reading
    a file chunk by chunk does not walk its segments again for every chunk.
    """
    group_obj = tdms[clock.group]
    cache = {} if cache is None else cache
    todo = [n for n in names if (clock.group, n) not in cache]
    if todo:
        for n, ext in _group_plans(group_obj, todo).items():
            cache[(clock.group, n)] = ext if ext is _FALLBACK else _plan_of(ext)
    slow = {}
    rows: dict = {}
    blocks: dict | None = {} if len(names) > 1 else None
    for j, name in enumerate(names):
        plan = cache[(clock.group, name)]
        if plan is _FALLBACK:
            slow[name] = data[:, j]
            continue
        _read_extents(plan, fh, data[:, j], start, path, rows, blocks)
    _read_blocks(blocks or {}, fh, path)
    _read_rows(rows, fh, path)
    if not slow:
        return
    whole = start == 0 and len(data) == clock.n_samples
    if whole and len(slow) > 1:
        with _nptdms_errors(path, f"the channels of group '{clock.group}'"):
            _read_group_through_nptdms(tdms, clock.group, slow, clock.n_samples, path)
        return
    for name, col in slow.items():
        with _nptdms_errors(path, f"channel '{clock.group}/{name}'"):
            _read_through_nptdms(group_obj[name], col, start, path)




#: Warnings libraries give while vibelab reads a file that say nothing about the values,
#: as ``(message regex, module regex)``. nptdms's RTD scaling (Callendar-Van Dusen)
#: takes the square root of the quadratic form only where the resistance is at or above
#: R0 (``np.sqrt(..., where=positive)``, no ``out=``), so numpy warns of uninitialised
#: memory, and then overwrites every element below 0 degC with the root of the quartic
#: form: no uninitialised value reaches the output (checked against the Callendar-Van
#: Dusen equation from -40 to +60 degC in the tests).
_VERIFIED_WARNINGS = (
    (r"'where' used without 'out', expect uni(ni)?tiali[sz]ed memory", r"nptdms\.scaling"),
)


@contextmanager
def _verified_library_warnings():
    """While open: the :data:`_VERIFIED_WARNINGS` are not shown; every other warning is."""
    with warnings.catch_warnings():
        for message, module in _VERIFIED_WARNINGS:
            warnings.filterwarnings("ignore", message=message, module=module)
        yield


def _read_range(path, tdms, fh, clock, names, rate, file_info, history, fs_given,
                start, stop, cache=None, rig=None, db_ref=None) -> Recording:
    meta, conv = clock_meta(path, clock, names, file_info, fs_given, db_ref)
    data = np.empty((stop - start, len(names)), dtype=np.float64, order="F")
    # a scale that makes NaN/inf is flagged, not a warning; nptdms's own warnings that
    # do not concern the values are not shown (_verified_library_warnings)
    with np.errstate(all="ignore"), _verified_library_warnings():
        _read_columns(tdms, fh, clock, names, data, start, path, cache)
    step = f"read({Path(path).name}, group={clock.group!r})"
    if start or stop != clock.n_samples:
        step += f"[{start}:{stop}]"
    return new_recording(data, names, conv, fs=rate, t0=clock.t0 + start / rate, meta=meta,
                         history=tuple(history) + (step,), rig=rig)


def _file_clocks(tdms, path):
    """``(clocks, file_info, history)`` of an open TDMS file, from its metadata."""
    clocks = []
    for g in tdms.groups():
        with _nptdms_errors(path, "the TDMS metadata"):
            clocks.extend(_group_clocks(tdms, g, path=path))
    fprops, vmeta, history = _file_meta(tdms)
    return clocks, {"file_properties": fprops, "meta": vmeta}, history


def _open_clock(tdms, path, chooser, fs):
    clocks, file_info, history = _file_clocks(tdms, path)
    clock, names = chooser(clocks)
    return clock, names, clock_rate(clock, fs, path), file_info, history


def read_tdms(path, group=None, channels=None, fs=None, *, start: int = 0,
              stop: int | None = None, chooser=None, rig=None, db_ref=None) -> Recording:
    """Read one clock of a TDMS file into a :class:`Recording` (file channel names).

    Parameters
    ----------
    path : str or os.PathLike
        The ``.tdms`` file.
    group : str, optional
        Group name (or clock key, see :func:`tdms_clocks`); needed when the file
        holds more than one clock, unless ``channels`` are all in one.
    channels : sequence of str, optional
        File channel names to read (others are not read); default all.
    fs : float, optional
        Sample rate for a group without ``wf_increment``. [Hz]
    start, stop : int
        Sample range to read (indices of samples, ``stop`` exclusive; default all).
    chooser : callable, optional
        ``chooser(clocks) -> (clock, file channel names)``, replacing ``group`` and
        ``channels`` (used by :mod:`vibelab.io.core` to resolve rig names).
    rig : Rig, optional
        Rename and convert the channels read (:meth:`vibelab.rig.Rig.apply`), in
        the buffer just read (no second copy).
    db_ref : tuple, optional
        The reference of a stored spectrum in dB, as parsed by
        :func:`vibelab.io._spectrum.parse_db_ref` (see :func:`vibelab.io.read`).

    Returns
    -------
    Recording
        Values in SI (unit factors applied), read-only, ``meta`` as documented in
        :mod:`vibelab.recording`.

    Raises
    ------
    TimebaseError
        Several clocks and no ``group``; a group without time base and no ``fs``.
    ChannelError
        Unknown group or channel (the message lists the ones there are).
    FileFormatError
        Not a TDMS file, or damaged.
    """
    chooser = chooser or default_chooser(group, channels, path)
    with _opened(path) as (tdms, fh, _scan):
        clock, names, rate, file_info, history = _open_clock(tdms, path, chooser, fs)
        n = clock.n_samples
        stop = n if stop is None else min(int(stop), n)
        start = max(0, min(int(start), stop))
        return _read_range(path, tdms, fh, clock, names, rate, file_info, history,
                           fs is not None, start, stop, rig=rig, db_ref=db_ref)


def read_tdms_all(path, fs=None, *, rig=None, db_ref=None) -> dict[str, Recording]:
    """Every clock of a TDMS file, ``{clock key: Recording}``, from one pass over its metadata.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.tdms`` file.
    fs : float, optional
        Sample rate [Hz] of the clocks without any time base (no ``wf_increment`` and
        no uniform timestamp channel), and of the file's only clock when it has one
        (see :func:`vibelab.io.read_all`).
    rig : Rig, optional
        Rename and convert every clock's channels, as for :func:`read_tdms`.
    db_ref : tuple, optional
        As for :func:`read_tdms`.

    Returns
    -------
    dict of str to Recording
        One read-only Recording per clock that has channels, in file order.

    Raises
    ------
    TimebaseError
        A clock without a time base and no ``fs``.
    FileFormatError
        Not a TDMS file, or damaged.
    """
    with _opened(path) as (tdms, fh, _scan):
        clocks, file_info, history = _file_clocks(tdms, path)
        out = {}
        for clock in clocks:
            if not clock.channels:
                continue
            given = fs if fs_applies(clock, clocks, fs) else None
            rate = clock_rate(clock, given, path)
            out[clock.key] = _read_range(path, tdms, fh, clock, list(clock.channels), rate,
                                         file_info, history, given is not None, 0,
                                         clock.n_samples, rig=rig, db_ref=db_ref)
    return out


def iter_tdms(path, group=None, channels=None, chunk_samples: int = 1 << 20, fs=None, *,
              chooser=None, rig=None, db_ref=None) -> Iterator[Recording]:
    """Read one clock of a TDMS file in chunks of ``chunk_samples`` samples.

    The file stays open between chunks; each chunk is a read-only :class:`Recording`
    whose ``t0`` is the time of its first sample [s], and only one chunk's data is in
    memory.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.tdms`` file.
    group : str, optional
        As for :func:`read_tdms`.
    channels : sequence of str, optional
        As for :func:`read_tdms`.
    chunk_samples : int
        Samples per chunk (the last one may be shorter).
    fs : float, optional
        Sample rate for a group without ``wf_increment``. [Hz]
    chooser : callable, optional
        As for :func:`read_tdms`.
    rig : Rig, optional
        Rename and convert each chunk's channels in its own buffer.
    db_ref : tuple, optional
        As for :func:`read_tdms`.

    Yields
    ------
    Recording
        The next chunk, values in SI.
    """
    chooser = chooser or default_chooser(group, channels, path)
    step = int(chunk_samples)
    with _opened(path) as (tdms, fh, _scan):
        clock, names, rate, file_info, history = _open_clock(tdms, path, chooser, fs)
        cache: dict = {}
        for a in range(0, clock.n_samples, step):
            b = min(clock.n_samples, a + step)
            yield _read_range(path, tdms, fh, clock, names, rate, file_info, history,
                              fs is not None, a, b, cache, rig=rig, db_ref=db_ref)


# ============================================================================ writing
def _property_value(value):
    """A value a TDMS property can hold: scalars as they are, anything else as JSON."""
    if is_scalar_property(value):
        if isinstance(value, int) and not isinstance(value, bool) and not (
                -(2**63) <= value < 2**63):
            return to_json(value)
        return value
    if isinstance(value, np.generic):
        return value.item()
    return to_json(value)


def _is_scaling(key) -> bool:
    """An NI scaling property: the data is written scaled, so none may be written with it
    (nptdms looks for scaling on the channel, then the group, then the file)."""
    k = str(key)
    return k.startswith("NI_Scale") or k in ("NI_Number_Of_Scales", "NI_Scaling_Status")


def write_tdms(rec: Recording, path, *, segment_samples: int = 1 << 20) -> Path:
    """Write a Recording to a TDMS file (atomically), readable back exactly.

    Layout: one group (``rec.meta["group"]`` or ``"data"``), one float64 channel per
    Recording channel, with ``wf_increment = 1 / fs``, ``wf_start_offset = t0``,
    ``wf_samples``, ``unit_string`` and ``wf_start_time`` (from ``meta["start_time"]``).
    The group property ``vibelab.fs_hz`` keeps ``fs`` exactly (``1 / (1 / fs)`` is not
    always ``fs`` in floating point). ``meta["file_properties"]``,
    ``["group_properties"]`` and ``["channel_properties"]`` become the file's, the
    group's and the channels' properties (scaling properties are dropped: the data
    is written scaled). Every other ``meta`` key ``k`` becomes the file property
    ``meta.k`` (JSON text for values that are not str/bool/int/float; the keys are
    listed in ``vibelab.json_meta_keys``), and ``history`` goes in ``vibelab.history``.

    Parameters
    ----------
    rec : Recording
    path : str or os.PathLike
        The ``.tdms`` file to write; never the file ``rec`` was read from.
    segment_samples : int
        Samples per channel per segment (bounds the memory of writing).

    Returns
    -------
    pathlib.Path
    """
    from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

    path = Path(path)
    check_target(rec, path)
    meta = rec.meta
    group = meta.get("group") or "data"
    if not isinstance(group, str):
        group = str(group)
    root_props = {str(k): _property_value(v)
                  for k, v in dict(meta.get("file_properties") or {}).items()
                  if not _is_scaling(k)}
    json_keys = []
    for k, v in meta.items():
        if k in READER_KEYS:
            continue
        value = _property_value(v)
        if not is_scalar_property(v) or (isinstance(value, str) and not isinstance(v, str)):
            json_keys.append(k)
        root_props[_META_PREFIX + str(k)] = value
    root_props[_JSON_KEYS_PROPERTY] = to_json(json_keys)
    root_props[_HISTORY_PROPERTY] = to_json(list(rec.history))
    group_props = {str(k): _property_value(v)
                   for k, v in dict(meta.get("group_properties") or {}).items()
                   if not str(k).startswith("vibelab.") and not _is_scaling(k)}
    group_props[_FS_PROPERTY] = float(rec.fs)
    start = meta.get("start_time")
    start_ts = None if start is None else ns_to_tdms_timestamp(iso_to_ns(start, path=path))
    chan_meta = dict(meta.get("channel_properties") or {})
    sources = dict(meta.get("channel_sources") or {})
    n = rec.n_samples
    chan_props = []
    for name, unit in zip(rec.channels, rec.units, strict=True):
        own = chan_meta.get(name)
        if own is None and name in sources:
            own = chan_meta.get(str(sources[name]).rsplit("/", 1)[-1])
        props = {str(k): _property_value(v) for k, v in dict(own or {}).items()
                 if k not in _WAVEFORM_PROPS and not _is_scaling(k)}
        props.update({
            "wf_increment": 1.0 / rec.fs,
            "wf_start_offset": float(rec.t0),
            "wf_samples": n,
            "unit_string": unit,
        })
        if start_ts is not None:
            props["wf_start_time"] = start_ts
        chan_props.append(props)
    step = max(1, int(segment_samples))
    with atomic_output(path, "wb") as fh, TdmsWriter(fh) as writer:
        first = True
        for a in range(0, max(n, 1), step):
            b = min(n, a + step)
            objects = []
            if first:
                objects.append(RootObject(root_props))
                objects.append(GroupObject(group, group_props))
            for j, name in enumerate(rec.channels):
                block = np.ascontiguousarray(rec.data[a:b, j])
                objects.append(ChannelObject(group, name, block,
                                             chan_props[j] if first else None))
            writer.write_segment(objects)
            first = False
    return path
