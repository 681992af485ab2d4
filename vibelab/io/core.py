"""Reading and writing recorded runs: the public entry points of :mod:`vibelab.io`.

* :func:`read` -- one clock of a file as a :class:`~vibelab.recording.Recording`;
* :func:`read_all` -- every clock (one Recording per TDMS group / clock);
* :func:`iter_chunks` -- a long file in pieces, with bounded memory;
* :func:`write` -- a Recording to TDMS or CSV, so that reading it back is exact;
* :func:`describe` -- what a file holds, from its metadata (``vibelab info``).

The format is chosen by the file's first bytes (``TDSm``: TDMS; ``LabVIEW
Measurement``: LabVIEW text; ``MATLAB ... MAT-file``: MATLAB, :mod:`vibelab.io.matlab`;
a zip of ``data``/``channels``/``fs_hz`` arrays: NumPy ``.npz``), then by its suffix
(``.tdms``, ``.lvm``, ``.mat``, ``.npz``; anything else is read as CSV). Every format
is an entry of :data:`vibelab.io.formats.REGISTRY`, and this module reaches the readers
and writers only through it.
With a rig (:mod:`vibelab.io.manifests`), channels get their canonical
names and SI values (:meth:`Rig.apply`); ``channels=`` are then canonical names, and
only the file channels they map to are read.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .._validation import check_fs
from ..errors import FileFormatError, ParameterError, TimebaseError
from ..recording import Recording
from ..rig import Rig
from ..units import TIME_UNITS, normalize_unit
from . import formats as _formats
from ._clock import find_clock, group_pool, select_names
from ._common import (
    FS_MAX_HZ,
    FS_MIN_HZ,
    ClockInfo,
    RigMatchWarning,
    fs_applies,
    physical_rate,
    rates_agree,
)
from ._spectrum import is_spectrum_axis, parse_db_ref
from .manifests import load_rig
from .run import Run

__all__ = ["read", "read_all", "iter_chunks", "write", "describe", "file_format",
           "FileSummary", "ClockSummary"]


# ============================================================================ format
def file_format(path) -> str:
    """The name of a file's format, by its first bytes then its suffix.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    str
        ``"tdms"`` (``TDSm`` or ``TDSh`` first, or a ``.tdms`` suffix), ``"lvm"``
        (``LabVIEW Measurement`` first, or ``.lvm``), ``"mat"`` (a ``MATLAB ... MAT-file``
        header, or ``.mat``), ``"npz"`` (a zip holding ``data.npy``, ``channels.npy``
        and ``fs_hz.npy``, or ``.npz``), else ``"csv"``
        (:func:`vibelab.io.formats.detect`).

    Raises
    ------
    FileFormatError
        If the file does not exist, is a folder, or is not a regular file (a FIFO or a
        device would block reading).
    """
    return _formats.detect(path).name


def _clocks(path, *, with_timing: bool = True, time_unit=None, fs_given: bool = False):
    """(Format, clocks, parsed values or None, file_info) for any supported file."""
    fmt = _format_for(path, time_unit)
    found = fmt.clocks(path, time_unit=time_unit, fs_given=fs_given,
                       with_timing=with_timing)
    return fmt, found.clocks, found.values, found.info


def _check_time_unit(time_unit):
    """``time_unit=`` as one of ``TIME_UNITS`` (``"s"``, ``"ms"``, ``"us"``, ``"ns"``) or None."""
    if time_unit is None:
        return None
    if not isinstance(time_unit, str) or time_unit.strip() not in TIME_UNITS:
        raise ParameterError(
            f"time_unit={time_unit!r} is not a time unit",
            hint=f"give one of {', '.join(TIME_UNITS)} (the unit of the time column's values)",
        )
    return time_unit.strip()


def _format_for(path, time_unit) -> _formats.Format:
    """The file's :class:`~vibelab.io.formats.Format`; a time unit other than seconds is
    refused for a format without a time column (TDMS: its times are seconds,
    ``wf_increment``, or timestamps by definition)."""
    fmt = _formats.detect(path)
    if not fmt.time_column and time_unit not in (None, "s"):
        raise ParameterError(
            f"time_unit={time_unit!r} is for a text file's time column; a "
            f"{fmt.name.upper()} file gives its times in seconds (its own time base)",
            path=path,
            hint="leave time_unit out (--time-unit), or pass fs= (--fs HZ) for the rate",
        )
    return fmt


# ============================================================================ rig helpers
def _rig(rig) -> Rig | None:
    return None if rig is None else load_rig(rig)


def _ni_name(clock: ClockInfo, name: str):
    return (clock.channel_properties.get(name) or {}).get("NI_ChannelName")


def _available(clocks) -> list[str]:
    out = []
    for c in clocks:
        for n in c.channels:
            out.append(f"{c.group}/{n}" if c.group else n)
    return out


def _rig_missing(rig: Rig, clocks) -> dict:
    """``{canonical name: source}`` of the rig channels no channel of ``clocks`` matches."""
    found = set()
    for c in clocks:
        for ch in c.channels:
            spec = rig.match(ch, c.group, _ni_name(c, ch))
            if spec is not None:
                found.add(spec.name)
            elif ch.strip() in rig.channels:  # already the canonical name (vibelab wrote it)
                found.add(ch.strip())
    return {n: s.source for n, s in rig.channels.items() if n not in found}


def _no_rig_match_text(rig: Rig, clocks) -> str:
    sources = [s.source for s in rig.channels.values()]
    return (f"none of the rig's channels (sources {sources}) is in this file, so no "
            f"channel is renamed or converted; the file's channels are {_available(clocks)}")


def _clocks_of(recs) -> list[ClockInfo]:
    """Just enough of a ClockInfo per Recording read (file names, group, NI names) for the
    rig checks."""
    out = []
    for rec in recs:
        out.append(ClockInfo(
            key=str(rec.meta.get("group")), group=rec.meta.get("group"),
            channels=tuple(rec.channels), units=tuple(rec.units), fs=rec.fs, t0=rec.t0,
            n_samples=rec.n_samples, start_time=None,
            channel_properties=dict(rec.meta.get("channel_properties") or {})))
    return out


def _warn_if_rig_matches_nothing(rig: Rig, clocks, path) -> None:
    """One warning when a rig maps none of a file's channels (a typo in ``source``, a
    truncated LabVIEW name, a group-qualified source for another group)."""
    import warnings

    if rig.channels and len(_rig_missing(rig, clocks)) == len(rig.channels):
        warnings.warn(f"{path}: {_no_rig_match_text(rig, clocks)}", RigMatchWarning,
                      stacklevel=4)


def _resolve(rig: Rig, clocks: Sequence[ClockInfo], wanted: Sequence[str], path):
    """Canonical names -> (clock, file channel names in the same order)."""
    found = []
    missing = []
    for name in wanted:
        spec = rig.channels.get(name)
        hits = []
        for c in clocks:
            for ch in c.channels:
                match = rig.match(ch, c.group, _ni_name(c, ch))
                if (spec is not None and match is spec) or (
                        spec is None and match is None and ch == name):
                    hits.append((c, ch))
                    break
        if not hits:
            missing.append(name)
        elif len(hits) > 1:
            # the rule without a rig: a channel several clocks hold is not picked quietly
            raise TimebaseError(
                f"channel {name!r} is on {len(hits)} clocks (groups "
                f"{[c.key for c, _ in hits]})", path=path,
                hint="pass group= (or --group) to choose one, or use vibelab.io.read_all",
            )
        else:
            found.append(hits[0])
    if missing:
        raise rig.missing_channels_error(missing, _available(clocks), path=path)
    keys = {c.key for c, _ in found}
    if len(keys) > 1:
        raise TimebaseError(
            f"channels {list(wanted)} are on different clocks ({sorted(keys)})",
            path=path,
            hint="read each clock separately (group=), or vibelab.io.read_all",
        )
    return found[0][0], [ch for _, ch in found]


def _check_fs(fs):
    """``fs=`` as a float [Hz], or None; refuses what is not a physical sample rate
    (finite, within ``[FS_MIN_HZ, FS_MAX_HZ]``)."""
    if fs is None:
        return None
    return check_fs(fs, minimum=FS_MIN_HZ, maximum=FS_MAX_HZ,
                    hint=f"give fs= (or --fs HZ) as samples per second, between {FS_MIN_HZ:g} "
                         f"and {FS_MAX_HZ:g} Hz")


def _as_list(channels):
    if channels is None:
        return None
    names = [channels] if isinstance(channels, str) else list(channels)
    if not names:
        raise ParameterError("channels= is empty", hint="leave it out to read every channel")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ParameterError(f"channels= names {twice} more than once",
                             hint="name each channel once")
    return names


# ============================================================================ reading
def _check_db_ref(db_ref):
    """``db_ref=`` parsed (:func:`vibelab.io._spectrum.parse_db_ref`), or None."""
    return None if db_ref is None else parse_db_ref(db_ref)


def _check_db_used(db_ref, recs, path) -> None:
    """A ``db_ref=`` that converted nothing is a mistake: say so."""
    if db_ref is not None and not any(r.meta.get("spectrum_db") for r in recs):
        raise ParameterError(
            f"db_ref={db_ref!r} was given, but no channel read is a stored spectrum in dB",
            path=path,
            hint="leave db_ref (--db-ref) out for a time series or a linear spectrum",
        )


def _chooser(path, rig, group, channels):
    """``clocks -> (clock, file channel names)`` for group/channels, rig-resolved."""
    names = _as_list(channels)

    def choose(clocks):
        pool = clocks
        if rig is not None and names is None:
            _warn_if_rig_matches_nothing(rig, clocks, path)
        if group is not None:
            pool = group_pool(clocks, group)
            if not pool:
                find_clock(clocks, group, None, path)  # raises, listing the groups
        if rig is not None and names is not None:
            return _resolve(rig, [c for c in pool if c.channels], names, path)
        clock = find_clock(clocks, group, names, path)
        return clock, select_names(clock, names, path)

    return choose


def read(path, rig=None, group=None, channels=None, fs=None, *,
         time_unit=None, db_ref=None) -> Recording:
    """Read one clock of a TDMS, LabVIEW text, CSV or MATLAB (``.mat``) file.

    Parameters
    ----------
    path : str or os.PathLike
        The file (format by content, then suffix).
    rig : str, os.PathLike or Rig, optional
        ``rig.toml`` (or a :class:`Rig`) mapping file channels to canonical names
        and converting them to SI (encoder counts -> rad, V -> m/s^2 ...).
    group : str, optional
        TDMS group (or clock key, see :func:`describe`). Needed when the file
        holds more than one clock, unless ``channels`` all belong to one.
    channels : sequence of str, optional
        Channels to read, in this order: file names, or canonical names with a rig.
        Only these are read from the file.
    fs : float, optional
        The sample rate of the clock read. [Hz] For data without a usable time base;
        it also overrides the file's own (a :class:`~vibelab.io.TimingWarning` says so
        when the two disagree), for a clock that is wrong in the file.
    time_unit : {"s", "ms", "us", "ns"}, optional
        Unit of a text file's time column when its header does not say it (a header
        ``time_ms``, ``t [ms]`` or ``Time (us)`` is read as such). Default seconds.
    db_ref : str, optional
        The level 0 dB stands for, with its unit (``"1g"``, ``"1 V"``,
        ``"1e-6 m/s^2"``), for a stored spectrum in dB: an LVM or TDMS whose X axis
        is frequency (``meta["x_dimension"] == "frequency"``) with ``dB`` in a
        channel's unit or name, or with negative values in an amplitude unit (a
        magnitude cannot be negative: LabVIEW's dB display keeps the unit label
        ``g``). Its channels become ``db_ref * 10 ** (dB / 20)`` in SI. Without it
        such a channel is refused unless its unit states the reference (``dB re 1
        g``, ``dBg``, ``dB(V)``); with it, every amplitude channel of the spectrum is
        read as dB. Listed in ``meta["spectrum_db"]``.

    Returns
    -------
    Recording
        SI values, read-only; ``meta`` as in :mod:`vibelab.recording`. With a rig
        the reader's own buffer is converted in place before the Recording is made,
        so the rig adds no copy. Peak memory: TDMS values are read straight into
        the Recording's array (one copy of the data). A text file is parsed whole:
        while ``read`` runs it holds the file's lines as strings, the parsed values
        of every column (time included) and the Recording's array of the chosen
        ones -- many times the data (about 17x for a two-column CSV, most of it the
        lines); after it returns, only the Recording's array is left.

    Raises
    ------
    TimebaseError
        Several clocks and no ``group``; no time base and no ``fs``; a time column
        that is not uniform (resample it with ``vibelab.signal.resample``).
    ChannelError
        A channel the file does not hold (the message lists those it does).
    FileFormatError
        The file cannot be read; a stored spectrum in dB without a stated reference
        (pass ``db_ref``).
    ParameterError
        A ``db_ref`` that is not a level with an amplitude unit, is of another kind
        than the channel's unit, or converts no channel.

    Notes
    -----
    A stored spectrum in dB re ``A_ref``: ``A = A_ref 10^(L / 20)`` [same unit as
    ``A_ref``], the field-quantity level of IEC 60027-3 (a power spectrum's
    ``10 log10(P / A_ref^2)`` gives the RMS amplitude by the same rule).

    References
    ----------
    .. [1] IEC 60027-3:2002, "Letter symbols to be used in electrical technology --
       Part 3: Logarithmic and related quantities, and their units".
    .. [2] National Instruments, "FFT Spectrum (Mag-Phase) VI" (LabVIEW Help): the
       magnitude in dB is ``20 log10(magnitude)`` of the signal in its own unit.

    Examples
    --------
    >>> rec = read("data/example/run.tdms", rig="data/rig.toml",
    ...            channels=["motor_angle", "screw_angle"])  # doctest: +SKIP
    """
    fs = _check_fs(fs)
    time_unit = _check_time_unit(time_unit)
    ref = _check_db_ref(db_ref)
    rig = _rig(rig)
    choose = _chooser(path, rig, group, channels)
    # The rig converts the reader's own buffer before the Recording is made: no copy
    # of its own (text files still hold the parsed values besides that buffer).
    fmt = _format_for(path, time_unit)
    rec = fmt.read(path, chooser=choose, fs=fs, rig=rig, db_ref=ref, time_unit=time_unit)
    _check_db_used(db_ref, [rec], path)
    return rec


def read_all(path, rig=None, *, fs=None, time_unit=None, db_ref=None) -> Run:
    """Every clock of a file, as a :class:`~vibelab.io.Run` ``{key: Recording}`` (TDMS:
    keyed by group name).

    A group holding several clocks gives keys ``"<group> (<fs> Hz)"``.

    Parameters
    ----------
    path : str or os.PathLike
        The file (format by content, then suffix).
    rig : str, os.PathLike or Rig, optional
        As for :func:`read`: every clock's channels get canonical names and SI values.
    fs : float, optional
        Sample rate [Hz] of the clocks without a usable time base, and of the file's
        only clock when it has one (overriding it, as in :func:`read`); with several
        timed clocks those keep the file's rates.
    time_unit : {"s", "ms", "us", "ns"}, optional
        As for :func:`read`.
    db_ref : str, optional
        As for :func:`read`.

    Returns
    -------
    Run
        A read-only mapping ``{clock key: Recording}`` (TDMS: keyed by group name), as
        the ``dict`` this returned before; also the file's properties, each channel's
        :class:`~vibelab.rig.ChannelSpec` (the rig's, or ``kind="direct"``) and
        :meth:`~vibelab.io.Run.channel`, :meth:`~vibelab.io.Run.recording`,
        :meth:`~vibelab.io.Run.select`, :meth:`~vibelab.io.Run.resample_to`.

    Raises
    ------
    TimebaseError
        A clock without a time base and no ``fs`` (the message names it).
    FileFormatError
        The file cannot be read, or holds no numeric channel with samples.
    """
    fs = _check_fs(fs)
    time_unit = _check_time_unit(time_unit)
    ref = _check_db_ref(db_ref)
    rig = _rig(rig)
    fmt = _format_for(path, time_unit)
    out = fmt.read_all(path, fs=fs, rig=rig, db_ref=ref, time_unit=time_unit)
    if rig is not None:
        _warn_if_rig_matches_nothing(rig, _clocks_of(out.values()), path)
    if not out:
        raise FileFormatError("the file holds no numeric channel with samples", path=path,
                              hint="see `vibelab info` for what it contains")
    _check_db_used(db_ref, out.values(), path)
    return Run(out, path=os.fspath(path), format=fmt.name,
               specs=None if rig is None else dict(rig.channels))


def iter_chunks(path, channels=None, chunk_samples: int = 1 << 20, *, rig=None,
                group=None, fs=None, time_unit=None, db_ref=None) -> Iterator[Recording]:
    """Read a long file in pieces of ``chunk_samples`` samples.

    Each piece is a :class:`Recording` (same channels, ``t0`` of its first sample);
    for TDMS only one piece is in memory at a time, so a file larger than memory can
    be processed channel subset by channel subset. Text files are parsed whole first.

    Parameters
    ----------
    path : str or os.PathLike
    channels : sequence of str, optional
        As for :func:`read`.
    chunk_samples : int
        Samples per piece (the last one may be shorter).
    rig, group, fs, time_unit, db_ref
        As for :func:`read`.
    """
    if int(chunk_samples) < 1:
        raise ParameterError(f"chunk_samples must be >= 1, got {chunk_samples}")
    fs = _check_fs(fs)
    time_unit = _check_time_unit(time_unit)
    ref = _check_db_ref(db_ref)
    rig = _rig(rig)
    fmt = _format_for(path, time_unit)
    first = True
    for rec in fmt.iter_chunks(path, chooser=_chooser(path, rig, group, channels),
                               chunk_samples=int(chunk_samples), fs=fs, rig=rig,
                               db_ref=ref, time_unit=time_unit):
        if first:
            _check_db_used(db_ref, [rec], path)
            first = False
        yield rec


# ============================================================================ writing
def write(rec: Recording, path, *, format: str | None = None) -> Path:
    """Write a Recording to TDMS (``.tdms``), CSV (``.csv``, ``.txt``) or NumPy ``.npz``,
    atomically.

    ``read(write(rec, path))`` gives back the same values (bit for bit), ``fs``,
    ``t0``, units, channel names and ``meta`` (JSON-representable values; tuples
    come back as lists). The file is written to a temporary file in the same folder
    and renamed over ``path`` only when complete; the file ``rec`` was read from is
    never overwritten. See :func:`vibelab.io.tdms.write_tdms`,
    :func:`vibelab.io.text.write_csv` and :func:`vibelab.io.npz.write_npz` for the
    layouts.

    Parameters
    ----------
    rec : Recording
    path : str or os.PathLike
    format : {"tdms", "csv", "npz"}, optional
        Default: from the suffix (the formats of :mod:`vibelab.io.formats` that have a
        writer).
    """
    if not isinstance(rec, Recording):
        raise ParameterError(f"write needs a Recording, got {type(rec).__name__}")
    p = Path(path)
    if rec.n_samples == 0:
        raise ParameterError(
            "the recording has no samples; a file of it would not read back", path=p,
            hint="write a recording with at least one sample",
        )
    return _formats.writer_for(p, format).write(rec, p)


# ============================================================================ describe
@dataclass(frozen=True)
class ClockSummary:
    """One clock of a file, for ``vibelab info`` (times [s], rates [Hz])."""

    group: str
    fs_hz: float | None
    t0_s: float
    samples: int
    duration_s: float | None
    start_time: str | None
    #: ({"name", "source", "unit", "file_unit", "ni_channel", "flag", "skew_s"}, ...);
    #: ``skew_s`` [s] the channel's start after the clock's (one DAQ task), else None
    channels: tuple
    timing: dict
    skipped: dict = field(default_factory=dict)
    #: a stored spectrum's axis, ``{"start_hz", "step_hz", "bins", "span_hz"}``, or None
    #: for a time series (a spectrum has no sample rate or duration: those are None)
    frequency_axis: dict | None = None

    def to_dict(self) -> dict:
        """The JSON form of one clock in ``vibelab info --json`` (the names the text uses:
        ``skipped``, ``frequency_axis``, and per channel ``file_unit``, ``ni_channel``,
        ``flag`` and ``skew_s``)."""
        return {
            "group": self.group,
            "fs_hz": self.fs_hz,
            "t0_s": self.t0_s,
            "samples": self.samples,
            "duration_s": self.duration_s,
            "start_time": self.start_time,
            "channels": [{k: c.get(k) for k in ("name", "source", "unit", "file_unit",
                                                 "ni_channel", "flag", "skew_s")}
                         for c in self.channels],
            "timing": dict(self.timing),
            "skipped": dict(self.skipped),
            "frequency_axis": None if self.frequency_axis is None else dict(
                self.frequency_axis),
        }


@dataclass(frozen=True)
class FileSummary:
    """What a file holds: its format, clocks and file properties."""

    path: str
    format: str
    recordings: tuple  #: ClockSummary per clock
    file_properties: dict
    notes: tuple = ()  #: e.g. truncation, an fs= that overrides the file's rate
    #: rig channels whose source this file does not hold, ``{name: source}`` (with a rig)
    rig_missing: dict | None = None

    def to_dict(self) -> dict:
        """The JSON of ``vibelab info --json``: ``path``, ``format``, ``recordings`` (see
        :meth:`ClockSummary.to_dict`), ``file_properties``, ``notes`` and, with a rig,
        ``rig_missing``."""
        out = {"path": self.path, "format": self.format,
               "recordings": [r.to_dict() for r in self.recordings],
               "file_properties": dict(self.file_properties), "notes": list(self.notes)}
        if self.rig_missing is not None:
            out["rig_missing"] = dict(self.rig_missing)
        return out

    def to_frame(self):
        """One row per channel: group, fs, samples, name, source, unit."""
        import pandas as pd

        rows = []
        for r in self.recordings:
            for c in r.channels:
                rows.append({"group": r.group, "fs_hz": r.fs_hz, "samples": r.samples,
                             **{k: c[k] for k in ("name", "source", "unit")}})
        return pd.DataFrame(rows)


def _describe_unit(clock, j, name, unit, ref, arrays, path, notes) -> str:
    """The SI unit ``describe`` shows for a channel; a stored spectrum in dB that the
    reader would refuse gets a note saying what to pass (nothing is raised)."""
    from ._spectrum import MagnitudeConversion, channel_conversion

    try:
        conv = channel_conversion(name, unit, clock.channel_properties.get(name), ref,
                                  path, clock.kind)
    except (FileFormatError, ParameterError) as exc:
        notes.append(exc.one_line())
        return normalize_unit(unit).unit
    if conv.ambiguous:
        where = name if clock.group is None else f"{clock.group}/{name}"
        notes.append(f"channel '{where}': unit {unit!r} {conv.ambiguous}")
    if isinstance(conv, MagnitudeConversion) and arrays is not None:
        values = arrays.get(clock.key)
        if values is not None and values.size and values.shape[1] > j and bool(
                (values[:, j] < 0).any()):
            notes.append(f"channel {name!r} of a stored spectrum has negative values in "
                         f"{unit!r}: they are dB, and reading it needs their reference "
                         "(--db-ref 1g for dB re 1 g)")
    return conv.unit


def _empty_reason(info: dict) -> str:
    """Why a file gave no clock at all (for the error that says so)."""
    scan = info.get("scan")
    if scan is not None:  # a TDMS scan (io.tdms.TdmsScan)
        why = f"its {scan.segments} segment(s) hold no group or channel"
        if scan.versions:
            why += (f"; it declares TDMS version {', '.join(map(str, scan.versions))}, "
                    "not 4712 or 4713 (an invalid version: the metadata is not laid out "
                    "as TDMS)")
        return why
    return "the file holds no channel"


def describe(path, rig=None, fs=None, *, time_unit=None, db_ref=None) -> FileSummary:
    """Summarise a file from its metadata (TDMS: no sample data is read).

    Parameters
    ----------
    path : str or os.PathLike
    rig : str, os.PathLike or Rig, optional
        Show canonical names and SI units of mapped channels, and list the rig's
        channels that this file does not hold (``rig_missing``).
    fs : float, optional
        Sample rate [Hz], as for :func:`read_all`: of clocks without a usable time
        base, and of the file's only clock (a note says when it overrides the file's).
    time_unit : {"s", "ms", "us", "ns"}, optional
        As for :func:`read`.
    db_ref : str, optional
        As for :func:`read`: the SI unit a stored spectrum in dB is read in. Without
        it, a note says which channels need it.

    Returns
    -------
    FileSummary
        A stored spectrum (X axis in Hz) has ``frequency_axis`` and no ``fs_hz``,
        ``t0_s`` or ``duration_s``.
    """
    import warnings

    fs = _check_fs(fs)
    time_unit = _check_time_unit(time_unit)
    ref = _check_db_ref(db_ref)
    rig = _rig(rig)
    notes = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fmt, clocks, _arrays, info = _clocks(path, time_unit=time_unit,
                                             fs_given=fs is not None)
    for w in caught:
        text = str(w.message)
        if text not in notes:
            notes.append(text)
    out = []
    for c in clocks:
        given = fs_applies(c, clocks, fs)
        rate = fs if given else c.fs
        if given and c.fs is not None and not rates_agree(fs, c.fs, rtol=1e-9):
            notes.append(f"{c.key!r}: using fs={fs:g} Hz as given; the file's time base "
                         f"says {c.fs:.9g} Hz")
        elif rate is not None and not physical_rate(rate):
            notes.append(f"{c.key!r}: the file's time base gives {rate:.3g} Hz, not a "
                         "physical sample rate (pass --fs HZ)")
        chans = []
        spectrum = bool(c.channels) and all(
            is_spectrum_axis(n, c.channel_properties.get(n), c.kind) for n in c.channels)
        for j, (name, unit) in enumerate(zip(c.channels, c.units, strict=True)):
            ni = _ni_name(c, name)
            spec = rig.match(name, c.group, ni) if rig is not None else None
            source = f"{c.group}/{name}" if c.group else name
            si = _describe_unit(c, j, name, unit, ref, _arrays, path, notes)
            chans.append({
                "name": spec.name if spec else name,
                "source": source,
                "unit": spec.si_unit if spec else si,
                "file_unit": unit,
                "ni_channel": ni,
                "flag": c.flags.get(name),
                "skew_s": c.skew.get(name),
            })
        if c.timing is not None:
            timing = dict(c.timing)
        elif c.fs is not None:
            # what states the rate of a clock of that kind (a .lvm that is plain CSV
            # inside gives "csv" clocks)
            source = _formats.REGISTRY.get(c.kind, fmt).time_base
            timing = {"source": source, "uniform": True, "fs_hz": c.fs}
        elif given:
            timing = {"source": "fs given", "uniform": True, "fs_hz": fs}
        else:
            timing = {"source": None}
        axis = None
        if spectrum and rate is not None:
            step = 1.0 / rate
            axis = {"start_hz": c.t0, "step_hz": step, "bins": c.n_samples,
                    "span_hz": (c.n_samples - 1) * step if c.n_samples else 0.0}
        out.append(ClockSummary(
            group=c.key,
            fs_hz=None if axis is not None else rate,
            t0_s=None if axis is not None else c.t0,
            samples=c.n_samples,
            duration_s=None if rate is None or axis is not None else c.n_samples / rate,
            start_time=c.start_time,
            channels=tuple(chans),
            timing=timing,
            skipped=dict(c.skipped),
            frequency_axis=axis,
        ))
    missing = None
    if rig is not None:
        missing = _rig_missing(rig, clocks)
        if len(missing) == len(rig.channels) and rig.channels:
            notes.append(_no_rig_match_text(rig, clocks))
    if not clocks:
        raise FileFormatError(
            f"nothing was read: {_empty_reason(info)}", path=path,
            hint="the file is damaged or not a data file vibelab reads",
        )
    return FileSummary(path=os.fspath(path), format=fmt.name, recordings=tuple(out),
                       file_properties=dict(info.get("file_properties", {})),
                       notes=tuple(notes), rig_missing=missing)
