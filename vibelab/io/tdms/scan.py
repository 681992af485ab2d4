"""TDMS segments: where a file is complete, damage checks, and opening it through nptdms.

:func:`scan_segments` walks the 28-byte segment lead-ins (and checks every count and
length of each segment's metadata against the bytes that hold it) to find the end of
the last complete segment; ``_opened`` opens the file through nptdms up to there, with
nptdms's exceptions and log lines turned into vibelab's errors and warnings. The
module docstring of :mod:`vibelab.io.tdms` says what a truncated or damaged file reads
as.

References
----------
.. [1] National Instruments, "TDMS File Format Internal Structure",
   https://www.ni.com/en/support/documentation/supplemental/07/tdms-file-format-internal-structure.html
"""

from __future__ import annotations

import logging
import os
import struct
import threading
import warnings
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ...errors import FileFormatError, VibelabError
from .._common import FileFormatWarning
from .._nptdms_fast import TOC_BIG_ENDIAN as _TOC_BIG_ENDIAN
from .._nptdms_fast import TOC_META as _TOC_META
from .._nptdms_fast import oversized_segment as _oversized_segment

__all__ = ["TruncatedFileWarning", "TdmsScan", "scan_segments"]

_LEAD_IN = 28
_UNKNOWN_LENGTH = 0xFFFFFFFFFFFFFFFF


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
