"""NumPy ``.npz`` recordings: one clock in a zip of ``.npy`` arrays (read, write, sniff).

The layout (all arrays; only ``data``, ``channels`` and ``fs_hz`` are required, so a
file made by hand with :func:`numpy.savez` reads too)::

    data          (n_samples, n_channels) real numbers, SI or the units below
    channels      (n_channels,) str        channel names
    fs_hz         ()  float                sample rate [Hz]
    units         (n_channels,) str        unit of each channel ("" when unknown)
    t0_s          ()  float                time of the first sample [s] (default 0)
    start_time    ()  str                  ISO 8601 UTC of relative time 0 ("" = none)
    meta_json     ()  str                  JSON object: the Recording's ``meta``
    history_json  ()  str                  JSON list: its ``history``

``read(write(rec, "run.npz"))`` gives back the same values (bit for bit), ``fs``,
``t0``, units, channel names and ``meta`` (JSON-representable values). Nothing is
unpickled (``allow_pickle=False``), and each array's declared size is checked against
the bytes the zip holds for it before it is read, so a damaged header cannot make
anything allocate more than the file holds.

This module is the worked example of a reader in ``docs/architecture.md``: it
describes the file as :class:`~vibelab.io._common.ClockInfo` (:func:`npz_clocks`), and
one line of :mod:`vibelab.io.formats` registers it.

References
----------
.. [1] NumPy, "numpy.lib.format: the .npy and .npz binary formats" (NEP 1, "A Simple
   File Format for NumPy Arrays"), https://numpy.org/doc/stable/reference/generated/numpy.lib.format.html
"""

from __future__ import annotations

import json
import math
import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np

from ..errors import FileFormatError
from ..recording import Recording
from ._common import (
    READER_KEYS,
    ClockInfo,
    atomic_output,
    check_regular_file,
    check_target,
    to_json,
)

__all__ = ["NPZ_REQUIRED", "is_npz_recording", "npz_clocks", "write_npz"]

#: The arrays an ``.npz`` recording must hold.
NPZ_REQUIRED = ("data", "channels", "fs_hz")
_KNOWN = {*NPZ_REQUIRED, "units", "t0_s", "start_time", "meta_json", "history_json"}
_ZIP_MAGIC = b"PK\x03\x04"
# What zipfile and zlib raise on a damaged archive (a bad CRC, a cut stream, an unknown
# compression method, a name that is not text, a size field that does not fit).
_ZIP_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError,
               NotImplementedError, struct.error, OverflowError, KeyError)
# Largest expansion of DEFLATE (RFC 1951 stored/fixed blocks: 258 bytes from ~2 bits,
# about 1032:1); bzip2 and LZMA members are bounded by it too here.
_MAX_RATIO = 1032


def is_npz_recording(path) -> bool:
    """Whether a file is a zip holding the arrays of an ``.npz`` recording.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    bool
        True for a zip archive whose members include ``data.npy``, ``channels.npy`` and
        ``fs_hz.npy`` (:data:`NPZ_REQUIRED`); False for anything else, a damaged zip
        included (its suffix then decides).
    """
    try:
        with open(path, "rb") as fh:
            if fh.read(4) != _ZIP_MAGIC:
                return False
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
    except _ZIP_ERRORS:
        return False
    return all(f"{k}.npy" in names for k in NPZ_REQUIRED)


def _array(z: zipfile.ZipFile, key: str, path, archive_bytes: int) -> np.ndarray:
    """One member of the zip as an array, its declared size checked first against what
    the archive can hold for it (numpy allocates the whole array before reading)."""
    info = z.getinfo(f"{key}.npy")
    try:
        with z.open(info) as fh:
            version = np.lib.format.read_magic(fh)
            if version == (1, 0):
                shape, _fortran, dtype = np.lib.format.read_array_header_1_0(fh)
            else:
                shape, _fortran, dtype = np.lib.format.read_array_header_2_0(fh)
    except _ZIP_ERRORS as exc:
        raise FileFormatError(f"array {key!r} has no valid .npy header ({exc})",
                              path=path, hint="the file is damaged") from None
    if dtype.hasobject:
        raise FileFormatError(
            f"array {key!r} holds Python objects, which vibelab does not unpickle",
            path=path, hint="save numbers and strings only (numpy.savez of arrays)")
    need = math.prod(int(d) for d in shape) * dtype.itemsize
    packed = min(int(info.compress_size), archive_bytes)
    held = min(int(info.file_size), packed if info.compress_type == zipfile.ZIP_STORED
               else _MAX_RATIO * packed)
    if need > held:
        raise FileFormatError(
            f"array {key!r} declares {need} bytes of data but the file holds {held}",
            path=path, hint="the file is damaged or cut short")
    try:
        with z.open(info) as fh:
            return np.lib.format.read_array(fh, allow_pickle=False)
    except _ZIP_ERRORS as exc:
        raise FileFormatError(f"cannot read array {key!r} ({exc})", path=path,
                              hint="the file is damaged") from None


def _text(value: np.ndarray, key: str, path) -> str:
    if value.dtype.kind not in "US" or value.size != 1:
        raise FileFormatError(f"{key!r} must be one string, got a {value.dtype} array of "
                              f"shape {value.shape}", path=path,
                              hint=f"save {key} as a 0-d string array")
    item = value.reshape(-1)[0]
    return item.decode("utf-8", "replace") if isinstance(item, bytes) else str(item)


def _number(value: np.ndarray, key: str, path) -> float:
    if value.dtype.kind not in "biuf" or value.size != 1:
        raise FileFormatError(f"{key!r} must be one real number, got a {value.dtype} array "
                              f"of shape {value.shape}", path=path,
                              hint=f"save {key} as a scalar")
    return float(value.reshape(-1)[0])


def _json(value: np.ndarray, key: str, path, kind: type):
    try:
        out = json.loads(_text(value, key, path))
    except ValueError as exc:
        raise FileFormatError(f"{key!r} is not JSON ({exc})", path=path,
                              hint="the file is damaged") from None
    if not isinstance(out, kind):
        raise FileFormatError(f"{key!r} must be a JSON {kind.__name__}", path=path,
                              hint="the file is damaged")
    return out


def npz_clocks(path, time_unit: str | None = None, *, fs_given: bool = False):
    """The clock of an ``.npz`` recording and its values (see the module docs).

    Parameters
    ----------
    path : str or os.PathLike
        The ``.npz`` file.
    time_unit : {"s"}, optional
        Accepted for the common reader's signature; an ``.npz`` recording states its
        rate in ``fs_hz`` [Hz], so only seconds apply.
    fs_given : bool
        The caller gives the sample rate (it overrides ``fs_hz``, as for every format).

    Returns
    -------
    clocks : list of ClockInfo
        One clock, keyed by the file's stem.
    arrays : dict
        ``{clock key: (n_samples, n_channels) float64}`` in the file's units.
    file_info : dict
        ``file_properties``, ``meta`` (the stored ``meta_json`` without the keys the
        reader fills in) and ``history``.

    Raises
    ------
    FileFormatError
        Not a zip of ``.npy`` arrays, a required array missing (the message lists those
        there are), arrays of the wrong shape or kind, damaged JSON.
    """
    del time_unit, fs_given  # checked and applied by the common reader
    p = check_regular_file(path)
    try:
        z = zipfile.ZipFile(p)
    except _ZIP_ERRORS as exc:
        raise FileFormatError(f"not a .npz archive ({exc})", path=p,
                              hint="give a file written by numpy.savez or vibelab") from None
    with z:
        have = sorted({n[:-4] for n in z.namelist() if n.endswith(".npy")})
        missing = [k for k in NPZ_REQUIRED if k not in have]
        if missing:
            raise FileFormatError(
                f"a .npz recording needs the arrays {list(NPZ_REQUIRED)}; this file has "
                f"no {missing} (it holds {have or 'no arrays'})", path=p,
                hint="save data=(n_samples, n_channels), channels=[names], fs_hz=rate")
        size = p.stat().st_size
        arr = {k: _array(z, k, p, size) for k in have if k in _KNOWN}
    data = arr["data"]
    if data.ndim == 1:
        data = data.reshape(-1, 1)
    if data.ndim != 2 or data.dtype.kind not in "biuf":
        raise FileFormatError(
            f"'data' must be a 2-D array of real numbers (n_samples, n_channels), got a "
            f"{data.dtype} array of shape {data.shape}", path=p,
            hint="save one column per channel")
    channels = arr["channels"].reshape(-1)
    if channels.dtype.kind not in "US" or channels.size != data.shape[1]:
        raise FileFormatError(
            f"'channels' must be {data.shape[1]} names (one per column of 'data'), got a "
            f"{channels.dtype} array of {channels.size}", path=p,
            hint="save channels as a list of strings")
    names = tuple(str(c) for c in channels)
    if len(set(names)) != len(names) or not all(n.strip() for n in names):
        raise FileFormatError(f"'channels' must be distinct, non-empty names, got "
                              f"{list(names)}", path=p, hint="rename the channels")
    units = ("",) * len(names)
    if "units" in arr:
        u = arr["units"].reshape(-1)
        if u.dtype.kind not in "US" or u.size != len(names):
            raise FileFormatError(f"'units' must be {len(names)} strings, one per channel",
                                  path=p, hint="save units as a list of strings")
        units = tuple(str(x) for x in u)
    fs = _number(arr["fs_hz"], "fs_hz", p)
    t0 = _number(arr["t0_s"], "t0_s", p) if "t0_s" in arr else 0.0
    start = _text(arr["start_time"], "start_time", p) if "start_time" in arr else ""
    stored = _json(arr["meta_json"], "meta_json", p, dict) if "meta_json" in arr else {}
    history = (tuple(_json(arr["history_json"], "history_json", p, list))
               if "history_json" in arr else ())
    fprops = stored.pop("file_properties", None) or {}
    cprops = stored.pop("channel_properties", None) or {}
    meta = {k: v for k, v in stored.items() if k not in READER_KEYS}
    clock = ClockInfo(
        key=p.stem, group=None, channels=names, units=units, fs=fs, t0=t0,
        n_samples=int(data.shape[0]), start_time=start or None,
        channel_properties={n: dict(cprops.get(n) or {}) for n in names},
        timing={"source": "fs_hz array", "uniform": True, "fs_hz": fs}, kind="npz")
    values = np.asarray(data, dtype=np.float64)
    return ([clock], {clock.key: values},
            {"file_properties": dict(fprops), "meta": meta, "history": history})


def write_npz(rec: Recording, path) -> Path:
    """Write a Recording as an ``.npz`` recording (atomically), readable back exactly.

    Parameters
    ----------
    rec : Recording
        The recording (any number of channels and samples, values in SI).
    path : str or os.PathLike
        The ``.npz`` file to write; never the file ``rec`` was read from.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ParameterError
        ``path`` is the file ``rec`` was read from.
    """
    p = Path(path)
    check_target(rec, p)
    meta = {k: v for k, v in rec.meta.items() if k not in READER_KEYS}
    for k in ("file_properties", "channel_properties"):
        if rec.meta.get(k):
            meta[k] = rec.meta[k]
    arrays = {
        "data": np.asarray(rec.data, dtype=np.float64),
        "channels": np.array(rec.channels, dtype=str),
        "units": np.array(rec.units, dtype=str),
        "fs_hz": np.float64(rec.fs),
        "t0_s": np.float64(rec.t0),
        "start_time": np.array(str(rec.meta.get("start_time") or "")),
        "meta_json": np.array(to_json(meta)),
        "history_json": np.array(to_json(list(rec.history))),
    }
    with atomic_output(p, "wb") as fh:
        np.savez(fh, **arrays)
    return p
