"""Reading TDMS files into :class:`~vibelab.recording.Recording` s: one clock, all, in chunks.

The clocks come from :mod:`vibelab.io.tdms.metadata`, the samples from
:mod:`vibelab.io.tdms._fastread`; :func:`vibelab.io._clock.new_recording` converts them
in place (units, :meth:`vibelab.rig.Rig.apply`) and makes the Recording.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ...recording import Recording
from .._clock import clock_meta, clock_rate, default_chooser, new_recording
from .._common import fs_applies
from ._fastread import _read_columns, _verified_library_warnings
from .metadata import _file_meta, _group_clocks
from .scan import _nptdms_errors, _opened

__all__ = ["read_tdms", "read_tdms_all", "iter_tdms"]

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

