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

**The package** is split along the reader's seams: :mod:`~vibelab.io.tdms.scan` (the
segment walk, the damage checks, opening a file through nptdms),
:mod:`~vibelab.io.tdms.metadata` (a file's clocks from its metadata),
``_fastread`` (the sample data into one array), :mod:`~vibelab.io.tdms.reader`
(:func:`read_tdms`, :func:`read_tdms_all`, :func:`iter_tdms`) and
:mod:`~vibelab.io.tdms.writer` (:func:`write_tdms`). Every name is imported from
:mod:`vibelab.io.tdms` as before.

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

from ._fastread import (  # noqa: F401  (the names of the former single module)
    _BLOCK,
    _FALLBACK,
    _VERIFIED_WARNINGS,
    _group_plans,
    _plan_of,
    _read_blocks,
    _read_columns,
    _read_extents,
    _read_group_through_nptdms,
    _read_rows,
    _read_through_nptdms,
    _verified_library_warnings,
)
from .metadata import (  # noqa: F401
    _FS_PROPERTY,
    _HISTORY_PROPERTY,
    _JSON_KEYS_PROPERTY,
    _META_PREFIX,
    _after,
    _check_declared_length,
    _file_meta,
    _group_clocks,
    _one_clock_per_task,
    _plain_props,
    _prop,
    _rate,
    _same_task,
    _scale_flag,
    _skip_reason,
    _start_ns,
    _strip_vibelab,
    _timestamps_seconds,
    tdms_clocks,
)
from .reader import (  # noqa: F401
    _file_clocks,
    _open_clock,
    _read_range,
    iter_tdms,
    read_tdms,
    read_tdms_all,
)
from .scan import (  # noqa: F401
    _LEAD_IN,
    _LOG_FILTER,
    _TOC_BIG_ENDIAN,
    _TOC_META,
    _TYPE_SIZES,
    _TYPE_STRING,
    _U32,
    _UNKNOWN_LENGTH,
    TdmsScan,
    TruncatedFileWarning,
    _LimitedFile,
    _metadata_problem,
    _nptdms_errors,
    _nptdms_logging,
    _NptdmsLogFilter,
    _opened,
    _opened_quietly,
    _oversized_segment,
    scan_segments,
)
from .writer import _WAVEFORM_PROPS, _is_scaling, _property_value, write_tdms  # noqa: F401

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
