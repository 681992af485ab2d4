"""The file formats vibelab reads and writes, registered in one table.

Each format is a :class:`Format`: its name, suffixes, a ``sniff`` of the file's content,
and what reads it -- ``clocks`` (what the file holds, from its metadata:
:class:`FileClocks`), ``read`` (one clock as a :class:`~vibelab.recording.Recording`),
``read_all`` (every clock), ``iter_chunks`` (one clock in pieces) -- and, if vibelab
writes it, ``write``. Every reader returns the same shapes: ``FileClocks`` and
Recordings. :mod:`vibelab.io.core` dispatches through :data:`REGISTRY` only.

A file's format is the first registered format whose ``sniff`` recognises its first
bytes; else the one whose suffix it has; else CSV (delimited text), which reads any
text. A format whose files are parsed whole (text, MAT-file, ``.npz``) needs only its
parser, ``parse(path, time_unit, *, fs_given) -> (clocks, arrays, file_info)``, made
into a Format by :func:`parsed_format`.

=======  ==================  =================================  =====
name     suffixes            content                            write
=======  ==================  =================================  =====
tdms     .tdms .tdms_index   ``TDSm`` / ``TDSh`` lead-in        yes
lvm      .lvm                ``LabVIEW Measurement`` header     no
mat      .mat                ``MATLAB ... MAT-file`` header     no
npz      .npz                zip with data/channels/fs_hz.npy   yes
csv      .csv .txt           (anything else)                    yes
=======  ==================  =================================  =====

References
----------
.. [1] M. Beyreuther et al., "ObsPy: A Python Toolbox for Seismology", Seismological
   Research Letters 81(3), 2010 (a registry of formats, each with ``isFormat`` and
   ``readFormat``, chosen by content).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from ..errors import FileFormatError, ParameterError
from ..recording import Recording
from . import matlab as _matlab
from . import npz as _npz
from . import tdms as _tdms
from . import text as _text
from ._clock import clock_rate
from ._common import check_regular_file, fs_applies

__all__ = ["FALLBACK", "HEAD_BYTES", "REGISTRY", "FileClocks", "Format", "detect",
           "parsed_format", "register", "writer_for"]

#: Bytes of a file's start that ``sniff`` is given.
HEAD_BYTES = 64


@dataclass(frozen=True)
class FileClocks:
    """What a file holds, from its metadata: the same shape for every format.

    ``values`` holds each clock's parsed values (file units) for a format parsed whole
    (text, MAT-file, ``.npz``), None for one read on demand (TDMS).
    """

    clocks: list  #: ClockInfo per clock, in file order
    info: dict  #: ``file_properties``, ``meta``, ``history`` (TDMS: also ``scan``)
    values: dict | None = None  #: ``{clock key: (n, channels) float64}`` or None


@dataclass(frozen=True)
class Format:
    """One file format: how to recognise it and how to read and write it.

    ``sniff(path, head) -> bool`` is given the file's first :data:`HEAD_BYTES` bytes;
    ``clocks(path, *, time_unit, fs_given, with_timing) -> FileClocks``;
    ``read(path, *, chooser, fs, rig, db_ref, time_unit) -> Recording``, where
    ``chooser(clocks) -> (clock, file channel names)`` picks what to read;
    ``read_all(path, *, fs, rig, db_ref, time_unit) -> {clock key: Recording}``;
    ``iter_chunks(path, *, chooser, chunk_samples, fs, rig, db_ref, time_unit)`` yields
    Recordings of at most ``chunk_samples`` samples; ``write(rec, path) -> Path`` (None:
    vibelab does not write the format). ``time_column``: the format may hold a time
    column whose unit ``time_unit=`` states (else only seconds are accepted).
    ``time_base``: what states a clock's rate, for ``vibelab info``.
    """

    name: str
    suffixes: tuple
    sniff: Callable
    clocks: Callable
    read: Callable
    iter_chunks: Callable
    write: Callable | None = None
    read_all: Callable | None = None
    time_column: bool = False
    description: str = ""
    #: what states a clock's rate when the reader records no timing of its own
    #: (``vibelab info``'s ``timing.source``)
    time_base: str = "fs_hz header"


#: ``{name: Format}``, in the order content is sniffed.
REGISTRY: dict[str, Format] = {}
#: The format of a file that no format's ``sniff`` or suffix claims (any text).
FALLBACK = "csv"


def register(fmt: Format) -> Format:
    """Add a format to :data:`REGISTRY` (its content sniffed after those already there).

    Parameters
    ----------
    fmt : Format
        The format; its name must be new.

    Returns
    -------
    Format
        ``fmt``.

    Raises
    ------
    ParameterError
        Not a Format, or a format of that name is registered already.
    """
    if not isinstance(fmt, Format):
        raise ParameterError(f"register needs a Format, got {type(fmt).__name__}")
    if fmt.name in REGISTRY:
        raise ParameterError(f"a format named {fmt.name!r} is registered already",
                             hint="give the new format another name")
    REGISTRY[fmt.name] = fmt
    return fmt


def detect(path) -> Format:
    """The format of a file: by its first bytes, then its suffix, else CSV.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    Format
        The first registered format whose ``sniff`` recognises the content, else the
        one with the file's suffix, else the fallback (``csv``).

    Raises
    ------
    FileFormatError
        The file does not exist, is a folder, is not a regular file (a FIFO or a device
        would block reading), or cannot be opened.
    """
    p = check_regular_file(path)
    try:
        with open(p, "rb") as fh:
            head = fh.read(HEAD_BYTES)
    except OSError as exc:  # permissions, a device that fails: the user's to fix, no bug
        raise FileFormatError(
            f"cannot open the file ({exc.strerror or exc})", path=p,
            hint="check that it exists and that you may read it",
        ) from None
    for fmt in REGISTRY.values():
        if fmt.sniff(p, head):
            return fmt
    suffix = p.suffix.lower()
    for fmt in REGISTRY.values():
        if suffix in fmt.suffixes:
            return fmt
    return REGISTRY[FALLBACK]


def writer_for(path, format: str | None = None) -> Format:
    """The format to write ``path`` in: ``format`` by name, else by the suffix.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    format : str, optional
        A registered format name that vibelab writes (``"tdms"``, ``"csv"``, ``"npz"``).

    Returns
    -------
    Format
        A format with a ``write``.

    Raises
    ------
    ParameterError
        No writable format has that name, or (without ``format``) that suffix.
    """
    p = Path(path)
    writable = [f for f in REGISTRY.values() if f.write is not None]
    if isinstance(format, str) and format.strip():
        fmt = REGISTRY.get(format.strip().lower())
        if fmt is not None and fmt.write is not None:
            return fmt
        raise ParameterError(
            f"format={format!r} is not a format vibelab writes", path=p,
            hint=f"give one of {', '.join(repr(f.name) for f in writable)}")
    suffix = p.suffix.lower()
    for fmt in writable:
        if suffix in fmt.suffixes:
            return fmt
    suffixes = " / ".join(s for f in writable for s in f.suffixes)
    raise ParameterError(
        f"cannot tell the format to write from {p.name!r}", path=p,
        hint=f"use a {suffixes} suffix, or format= one of "
             f"{', '.join(repr(f.name) for f in writable)}",
    )


# ============================================================================ parsed whole
def parsed_format(name: str, suffixes, *, sniff, parse, write=None, time_column=False,
                  description: str = "", time_base: str = "fs_hz header") -> Format:
    """A :class:`Format` for files parsed whole into arrays (text, MAT-file, ``.npz``).

    Parameters
    ----------
    name : str
        The format's name (``FileSummary.format``, ``meta["format"]`` of its clocks).
    suffixes : sequence of str
        Lower-case suffixes with the dot (``".npz"``).
    sniff : callable
        ``sniff(path, head) -> bool``: whether the content is this format.
    parse : callable
        ``parse(path, time_unit, *, fs_given) -> (clocks, arrays, file_info)``: a
        ClockInfo per clock, ``{clock key: (n, channels) float64}`` in file units, and
        ``{"file_properties", "meta", "history"}``.
    write : callable, optional
        ``write(rec, path) -> Path``, atomically through :mod:`vibelab.io.output`.
    time_column : bool
        ``time_unit=`` applies (the format may hold a time column).
    description : str
        One line for the documentation.
    time_base : str
        What states a clock's rate when ``parse`` records no timing (``vibelab info``).

    Returns
    -------
    Format
        Reading a clock converts its values to SI (and by a rig) in a new array; chunks
        are views of one Recording of the whole clock.
    """

    def clocks(path, *, time_unit=None, fs_given=False, with_timing=True):
        found, arrays, info = parse(path, time_unit, fs_given=fs_given)
        return FileClocks(list(found), info, arrays)

    def one(path, parsed, clock, names, fs, rig, db_ref):
        return _text.text_recording(path, clock, parsed.values[clock.key], names,
                                    clock_rate(clock, fs, path), parsed.info,
                                    fs_given=fs is not None, rig=rig, db_ref=db_ref)

    def read(path, *, chooser, fs=None, rig=None, db_ref=None, time_unit=None):
        parsed = clocks(path, time_unit=time_unit, fs_given=fs is not None)
        clock, names = chooser(parsed.clocks)
        return one(path, parsed, clock, names, fs, rig, db_ref)

    def read_all(path, *, fs=None, rig=None, db_ref=None, time_unit=None):
        parsed = clocks(path, time_unit=time_unit, fs_given=fs is not None)
        out = {}
        for clock in parsed.clocks:
            if clock.channels:
                given = fs if fs_applies(clock, parsed.clocks, fs) else None
                out[clock.key] = one(path, parsed, clock, list(clock.channels), given,
                                     rig, db_ref)
        return out

    def iter_chunks(path, *, chooser, chunk_samples, fs=None, rig=None, db_ref=None,
                    time_unit=None) -> Iterator[Recording]:
        rec = read(path, chooser=chooser, fs=fs, rig=rig, db_ref=db_ref,
                   time_unit=time_unit)
        step = int(chunk_samples)
        for a in range(0, rec.n_samples, step):
            b = a + step
            yield rec.replace(f"chunk[{a}:{b}]", data=rec.data[a:b],
                              t0=rec.t0 + a / rec.fs)

    return Format(name=name, suffixes=tuple(s.lower() for s in suffixes), sniff=sniff,
                  clocks=clocks, read=read, iter_chunks=iter_chunks, write=write,
                  read_all=read_all, time_column=time_column, description=description,
                  time_base=time_base)


# ============================================================================ TDMS
def _tdms_clocks(path, *, time_unit=None, fs_given=False, with_timing=True) -> FileClocks:
    found, info = _tdms.tdms_clocks(path, with_timing=with_timing)
    return FileClocks(list(found), info, None)


def _tdms_read(path, *, chooser, fs=None, rig=None, db_ref=None, time_unit=None):
    return _tdms.read_tdms(path, fs=fs, chooser=chooser, rig=rig, db_ref=db_ref)


def _tdms_read_all(path, *, fs=None, rig=None, db_ref=None, time_unit=None):
    return _tdms.read_tdms_all(path, fs=fs, rig=rig, db_ref=db_ref)


def _tdms_chunks(path, *, chooser, chunk_samples, fs=None, rig=None, db_ref=None,
                 time_unit=None):
    return _tdms.iter_tdms(path, chunk_samples=int(chunk_samples), fs=fs, rig=rig,
                           chooser=chooser, db_ref=db_ref)


def _text_parse(path, time_unit, *, fs_given=False):
    return _text.text_clocks(path, time_unit, fs_given=fs_given)


def _never(path, head) -> bool:
    return False


# ============================================================================ the table
register(Format(
    "tdms", (".tdms", ".tdms_index"), lambda p, head: head[:4] in (b"TDSm", b"TDSh"),
    _tdms_clocks, _tdms_read, _tdms_chunks, _tdms.write_tdms, read_all=_tdms_read_all,
    description="NI TDMS (LabVIEW, DAQmx, nptdms): groups, channels, wf_increment",
    time_base="wf_increment"))
register(parsed_format(
    "lvm", (".lvm",), sniff=lambda p, head: _text.is_labview_text(p), parse=_text_parse,
    time_column=True, description="LabVIEW measurement text (Delta_X headers)",
    time_base="Delta_X header"))
register(parsed_format(
    "mat", (".mat",), sniff=lambda p, head: _matlab.is_mat_file(p),
    parse=_matlab.mat_clocks, time_column=True,
    description="MATLAB MAT-file v4-v7: one vector per channel, fs / dt / t variables"))
register(parsed_format(
    "csv", (".csv", ".txt"), sniff=_never, parse=_text_parse, write=_text.write_csv,
    time_column=True, description="delimited text with a header row (any other file)"))
# A new reader is one module and one line here, e.g. NumPy .npz recordings:
register(parsed_format(
    "npz", (".npz",), sniff=lambda p, head: _npz.is_npz_recording(p),
    parse=_npz.npz_clocks, write=_npz.write_npz,
    description="NumPy .npz recording: data, channels, fs_hz (+ units, t0_s, meta_json)"))

