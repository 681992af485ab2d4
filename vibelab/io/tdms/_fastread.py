"""TDMS sample data into the columns of one array: straight from the file, else through nptdms.

Plain contiguous and interleaved data is read from the plans of
:mod:`vibelab.io._nptdms_fast` (the one module that reads nptdms's private segment
index); what nptdms must decode (DAQmx raw data, scaling) goes through its public API,
in one pass over its ``data_chunks`` when whole channels are read.

References
----------
.. [1] A. Reeve et al., npTDMS documentation, "Reading TDMS files",
   https://nptdms.readthedocs.io/en/stable/reading.html (repository adamreeve/npTDMS).
"""

from __future__ import annotations

import warnings
from contextlib import contextmanager

import numpy as np

from ...errors import FileFormatError
from .._nptdms_fast import BLOCK as _BLOCK
from .._nptdms_fast import FALLBACK as _FALLBACK
from .._nptdms_fast import group_plans as _group_plans
from .._nptdms_fast import plan_of as _plan_of
from .._nptdms_fast import read_blocks as _read_blocks
from .._nptdms_fast import read_extents as _read_extents
from .._nptdms_fast import read_rows as _read_rows
from .scan import _nptdms_errors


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

