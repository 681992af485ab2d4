"""MATLAB MAT-files (Level 4 and Level 5 / v6 / v7), through :func:`scipy.io.loadmat`.

The thesis's data were analysed in MATLAB, and public vibration data sets are shared as
``.mat`` files holding one variable per sensor. A MAT-file has no sample clock of its
own, so the layout is read as follows:

* every real numeric **vector** (``n x 1``, ``1 x n``) is a channel named after its
  variable; vectors of one length share a clock, one clock per length (key
  ``"<file stem>"``, or ``"<file stem> (<n> samples)"`` when there are several);
* a real scalar named like a **sample rate** (``fs``, ``Fs``, ``fs_hz``,
  ``sample_rate``, ``sampling_rate``, ``SampleRate``, ``srate`` ...) gives the rate
  [Hz], one named like a **sample interval** (``dt``, ``Ts``, ``sample_interval``)
  its reciprocal; a vector named ``t``, ``time`` or ``time_s`` of a clock's length is
  its time column (checked by :func:`vibelab.timing.check_timing`, as a text file's);
* a scalar named like a **shaft speed** (``rpm``, ``*RPM``, ``*_rpm``: the Case Western
  Reserve University bearing data set stores ``X097RPM`` beside ``X097_DE_time``,
  ``X097_FE_time`` and ``X097_BA_time``) is kept as ``meta["shaft_speed_rad_s"]``
  [rad/s]; it is not a sample rate (the CWRU files hold none: their drive-end data are
  12 kHz or 48 kHz, to be given with ``fs=`` / ``--fs``);
* other scalars and strings become file properties; matrices, complex values, cells and
  structs are skipped with the reason (``meta["skipped_channels"]``).

Without a rate variable or a time vector a clock needs ``fs=``. MAT-files carry no
units, so channels are unit-less (``"1"``) unless a rig gives them one. A v7.3 file
is HDF5, which :func:`scipy.io.loadmat` does not read: it is refused with the fix
(re-save with ``save(FILE, '-v7')``), rather than making h5py a dependency.

References
----------
.. [1] The MathWorks, "MAT-File Format" (Level 4, Level 5 and v7.3 layouts), MATLAB
   documentation, https://www.mathworks.com/help/pdf_doc/matlab/matfile_format.pdf
.. [2] Case Western Reserve University Bearing Data Center, "Data file description"
   (``DE_time``, ``FE_time``, ``BA_time``, ``RPM`` variables; 12 kHz and 48 kHz
   sampling), https://engineering.case.edu/bearingdatacenter
"""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np

from ..errors import FileFormatError
from ..timing import check_timing
from ..units import RAD_S_PER_RPM, normalize_unit
from ._common import ClockInfo, TimingWarning

__all__ = ["is_mat_file", "mat_clocks"]

_RATE_NAMES = {"fs", "fs_hz", "fsamp", "fsample", "fsampling", "sample_rate",
               "sample_rate_hz", "samplerate", "sampling_rate", "sampling_frequency",
               "samplingrate", "samplingfrequency", "srate", "sr", "rate_hz"}
_INTERVAL_NAMES = {"dt", "dt_s", "ts", "sample_interval", "sampling_interval",
                   "sample_period", "sampling_period"}
_TIME_NAMES = {"t", "time", "time_s", "t_s", "timestamps"}
_RPM_RE = re.compile(r"(^|_|[a-z0-9])rpm$", re.I)
_V73 = b"MATLAB 7.3 MAT-file"


def is_mat_file(path) -> bool:
    """Whether a file starts with a MAT-file v5+ header (``MATLAB 5.0 MAT-file`` ...).

    Parameters
    ----------
    path : str or os.PathLike
        The file; one that cannot be opened is not a MAT-file.

    Returns
    -------
    bool
    """
    try:
        with open(path, "rb") as fh:
            head = fh.read(20)
    except OSError:
        return False
    return head.startswith(b"MATLAB ") and b"MAT-file" in head


# MAT-file v5 element types: item size [bytes] of the numeric ones (miINT8 ... miUTF32)
_MI_SIZE = {1: 1, 2: 1, 3: 2, 4: 2, 5: 4, 6: 4, 7: 4, 9: 8, 12: 8, 13: 8, 16: 1, 17: 2, 18: 4}
_MI_MATRIX, _MI_COMPRESSED = 14, 15
_NUMERIC_CLASSES = set(range(6, 16))  # mxDOUBLE_CLASS ... mxUINT64_CLASS
_CHAR, _CELL, _STRUCT, _OBJECT, _SPARSE = 4, 1, 2, 3, 5
_OPAQUE = {16, 17}  # function handles, function workspace: read by scipy as opaque
_MAX_DEPTH = 64
#: A compressed variable may inflate to at most this many times the file's size (and at
#: least 256 MiB), so a "zip bomb" cannot fill memory before it is refused.
_INFLATE_FACTOR = 64


class _Damaged(Exception):
    """Where the structure of a v5 MAT-file is inconsistent."""


class _V5Checker:
    """The structure of a MAT-file v5 checked before scipy reads it.

    :func:`scipy.io.loadmat` trusts the sizes an array declares: a ``dims`` field that
    claims more elements than the data that follow makes its C reader run past its
    buffer (a segmentation fault that kills the process, found by mutating files).
    Every element here must lie inside its parent; a numeric or char array's data must
    hold exactly ``prod(dims)`` items; a cell ``prod(dims)`` arrays; a struct
    ``prod(dims) x fields`` arrays; a sparse array ``N + 1`` column pointers and as
    many values as row indices. See the MathWorks "MAT-File Format", chapter 1.
    """

    def __init__(self, path: Path, size: int, endian: str):
        self.path = path
        self.u32 = np.dtype(endian + "u4")
        self.i32 = np.dtype(endian + "i4")
        self.inflate_limit = max(256 << 20, _INFLATE_FACTOR * size)

    def tag(self, b, p: int, end: int):
        """``(type, data start, data end, next element)`` of the element at ``p``."""
        if p + 8 > end:
            raise _Damaged(f"an element header at byte {p} runs past its end ({end})")
        w0 = int(np.frombuffer(b, self.u32, 1, p)[0])
        if w0 >> 16:  # small element: type and size in one word, data in the next
            mtype, n = w0 & 0xFFFF, w0 >> 16
            if n > 4:
                raise _Damaged(f"a small element at byte {p} declares {n} bytes (at most 4)")
            return mtype, p + 4, p + 4 + n, p + 8
        n = int(np.frombuffer(b, self.u32, 1, p + 4)[0])
        if p + 8 + n > end:
            raise _Damaged(f"the element at byte {p} declares {n} bytes, past its end")
        return w0, p + 8, p + 8 + n, min(end, p + 8 + ((n + 7) // 8) * 8)

    def items(self, mtype: int, start: int, stop: int) -> int:
        size = _MI_SIZE.get(mtype)
        if size is None or (stop - start) % size:
            raise _Damaged(f"data of type {mtype} hold {stop - start} bytes")
        return (stop - start) // size

    def file(self, b) -> None:
        p = 128
        while p < len(b):
            mtype, start, stop, _ = self.tag(b, p, len(b))
            if mtype == _MI_COMPRESSED:
                self.compressed(b[start:stop])
            elif mtype == _MI_MATRIX:
                self.matrix(b, start, stop, 0)
            else:
                raise _Damaged(f"a top-level element of type {mtype} at byte {p}")
            p = stop  # top-level elements are not padded

    def compressed(self, data) -> None:
        import zlib

        z = zlib.decompressobj()
        try:
            inner = z.decompress(data, self.inflate_limit)
        except zlib.error as exc:
            raise _Damaged(f"a compressed variable does not inflate ({exc})") from None
        if z.unconsumed_tail:
            raise _Damaged(f"a compressed variable inflates to more than "
                           f"{self.inflate_limit} bytes")
        mtype, start, stop, _ = self.tag(inner, 0, len(inner))
        if mtype != _MI_MATRIX:
            raise _Damaged(f"a compressed element holds type {mtype}, not an array")
        self.matrix(inner, start, stop, 0)

    def matrix(self, b, p: int, end: int, depth: int) -> None:
        if depth > _MAX_DEPTH:
            raise _Damaged(f"arrays nested more than {_MAX_DEPTH} deep")
        if p == end:
            return  # an empty array: no sub-elements at all
        mtype, a, z, p = self.tag(b, p, end)
        if mtype != 6 or z - a != 8:
            raise _Damaged("an array without its array-flags element")
        flags = np.frombuffer(b, self.u32, 2, a)
        cls, cplx = int(flags[0]) & 0xFF, bool(int(flags[0]) & 0x0800)
        if cls in _OPAQUE:
            return
        mtype, a, z, p = self.tag(b, p, end)
        if mtype != 5 or (z - a) % 4 or (z - a) < 8:
            raise _Damaged("an array without a dimensions element of 2 or more int32")
        dims = [int(d) for d in np.frombuffer(b, self.i32, (z - a) // 4, a)]
        if min(dims) < 0:
            raise _Damaged(f"negative dimensions {dims}")
        count = math.prod(dims)
        mtype, a, z, p = self.tag(b, p, end)  # the name
        if mtype not in (1, 2):
            raise _Damaged("an array without its name element")
        if cls in _NUMERIC_CLASSES:
            for _part in range(2 if cplx else 1):
                if count == 0 and p >= end:
                    return
                mtype, a, z, p = self.tag(b, p, end)
                if self.items(mtype, a, z) != count:
                    raise _Damaged(f"a {'x'.join(map(str, dims))} array holds "
                                   f"{self.items(mtype, a, z)} values")
        elif cls == _CHAR:
            if count == 0 and p >= end:
                return
            mtype, a, z, p = self.tag(b, p, end)
            n = self.items(mtype, a, z)
            if (mtype != 16 and n != count) or (mtype == 16 and n < count):
                raise _Damaged(f"a {'x'.join(map(str, dims))} char array holds {n} items")
        elif cls == _CELL:
            self.children(b, p, end, count, depth)
        elif cls in (_STRUCT, _OBJECT):
            if cls == _OBJECT:
                mtype, a, z, p = self.tag(b, p, end)  # class name
            mtype, a, z, p = self.tag(b, p, end)
            if mtype != 5 or z - a != 4:
                raise _Damaged("a struct without its field-name length")
            length = int(np.frombuffer(b, self.i32, 1, a)[0])
            mtype, a, z, p = self.tag(b, p, end)
            if length <= 0 or (z - a) % length:
                raise _Damaged("a struct whose field names do not fit their length")
            self.children(b, p, end, count * ((z - a) // length), depth)
        elif cls == _SPARSE:
            if len(dims) != 2:
                raise _Damaged("a sparse array that is not 2-D")
            mtype, a, z, p = self.tag(b, p, end)
            nnz = self.items(mtype, a, z)
            mtype, a, z, p = self.tag(b, p, end)
            if self.items(mtype, a, z) != dims[1] + 1:
                raise _Damaged("a sparse array whose column pointers do not match its size")
            for _part in range(2 if cplx else 1):
                mtype, a, z, p = self.tag(b, p, end)
                if self.items(mtype, a, z) != nnz:
                    raise _Damaged("a sparse array with more values than row indices")
        else:
            raise _Damaged(f"an array of unknown class {cls}")

    def children(self, b, p: int, end: int, count: int, depth: int) -> None:
        for _ in range(count):
            mtype, a, z, p = self.tag(b, p, end)
            if mtype != _MI_MATRIX:
                raise _Damaged(f"a cell or field holds type {mtype}, not an array")
            self.matrix(b, a, z, depth + 1)


_V4_SIZE = {0: 8, 1: 4, 2: 4, 3: 2, 4: 2, 5: 1}  # Level 4 precision digit P -> bytes


def _check_v4(path: Path, b: bytes) -> None:
    """Refuse a Level 4 MAT-file whose matrices declare more data than the file holds
    (scipy would try to read, and allocate, what a damaged header claims)."""
    p = 0
    while p < len(b):
        if p + 20 > len(b):
            raise FileFormatError(f"the MAT-file (Level 4) is damaged: a matrix header at "
                                  f"byte {p} is cut", path=path,
                                  hint="re-save it from MATLAB")
        head = None
        for endian in ("<", ">"):
            h = [int(v) for v in np.frombuffer(b, np.dtype(endian + "i4"), 5, p)]
            mopt = h[0]
            if 0 <= mopt < 2000 and (mopt // 100) % 10 == 0 and (mopt // 10) % 10 in _V4_SIZE \
                    and mopt % 10 in (0, 1, 2) and min(h[1:]) >= 0 and h[3] in (0, 1):
                head = h
                break
        if head is None:
            raise FileFormatError(f"the MAT-file (Level 4) is damaged: no valid matrix "
                                  f"header at byte {p}", path=path,
                                  hint="re-save it from MATLAB")
        mopt, rows, cols, imag, namlen = head
        size = rows * cols * _V4_SIZE[(mopt // 10) % 10] * (2 if imag else 1)
        end = p + 20 + namlen + size
        if end > len(b):
            raise FileFormatError(
                f"the MAT-file (Level 4) is damaged: a {rows}x{cols} matrix at byte {p} "
                f"needs {size} bytes, the file has {len(b) - p - 20 - namlen} left",
                path=path, hint="re-save it from MATLAB")
        p = end


def _check_v5(path: Path) -> None:
    """Refuse a MAT-file whose structure is inconsistent (:class:`_V5Checker`, and the
    Level 4 sizes)."""
    b = path.read_bytes()
    if len(b) < 128 or b[:4].count(0):  # Level 4: no text header, zeros in its first word
        _check_v4(path, b)
        return
    endian = {b"IM": "<", b"MI": ">"}.get(b[126:128])
    if endian is None:
        raise FileFormatError("the MAT-file header has no endian indicator (IM or MI)",
                              path=path, hint="the file is damaged or not a MAT-file")
    try:
        _V5Checker(path, len(b), endian).file(b)
    except _Damaged as exc:
        raise FileFormatError(
            f"the MAT-file is damaged: {exc}", path=path,
            hint="re-save it from MATLAB; scipy would read past its data",
        ) from None


def _load(path: Path) -> dict:
    from scipy.io import loadmat

    with open(path, "rb") as fh:
        head = fh.read(128)
    if head.startswith(_V73) or head.startswith(b"\x89HDF"):
        raise FileFormatError(
            "a MATLAB v7.3 MAT-file (HDF5), which vibelab reads only through scipy "
            "(MAT-file v4 to v7)", path=path,
            hint="re-save it in MATLAB with save(FILE, '-v7'), or export the vectors "
                 "to CSV (v7.3 would need h5py)",
        )
    _check_v5(path)
    try:
        return loadmat(path, squeeze_me=False, struct_as_record=True,
                       chars_as_strings=True, simplify_cells=False)
    except MemoryError:
        raise
    except Exception as exc:  # scipy's MatReadError, ValueError, TypeError on damage
        why = " ".join(str(exc).split())[:200]  # one line, whatever scipy says
        raise FileFormatError(
            f"cannot read the MAT-file ({type(exc).__name__}: {why})", path=path,
            hint="the file is damaged or not a MATLAB MAT-file",
        ) from None


def _scalar(value) -> float | None:
    """A real finite numeric 1x1 array as a float, or None."""
    if (isinstance(value, np.ndarray) and value.size == 1 and value.dtype.kind in "biuf"):
        x = float(value.reshape(-1)[0])
        return x if math.isfinite(x) else None
    return None


def _vector(value) -> np.ndarray | None:
    """A real numeric vector (n x 1, 1 x n, n >= 2) as float64, or None."""
    if not isinstance(value, np.ndarray) or value.dtype.kind not in "biuf":
        return None
    if value.ndim == 0 or value.size < 2 or sum(d > 1 for d in value.shape) != 1:
        return None
    return np.asarray(value, dtype=np.float64).reshape(-1)


def _why_not(value) -> str:
    if isinstance(value, np.ndarray):
        shape = "x".join(map(str, value.shape))
        if value.dtype.kind == "c":
            return f"complex values ({shape}): vibelab reads real signals"
        if value.dtype.kind in "biuf":
            return (f"a {shape} matrix, not a vector: save each signal as its own "
                    "vector variable" if value.size > 1 else "empty")
        if value.dtype.kind == "O":
            return f"a cell array ({shape}), not a numeric vector"
        if value.dtype.names:
            return f"a struct ({shape}), not a numeric vector"
    return f"not a numeric vector ({type(value).__name__})"


def mat_clocks(path, time_unit: str | None = None, *, fs_given: bool = False):
    """The clocks of a MAT-file and their values (see the module docs for the layout).

    Parameters
    ----------
    path : str or os.PathLike
        The ``.mat`` file.
    time_unit : {"s", "ms", "us", "ns"}, optional
        Unit of a time vector (``t``, ``time``); default seconds.
    fs_given : bool
        The caller gives the sample rate (it then also serves a file with none).

    Returns
    -------
    clocks : list of ClockInfo
        One per vector length, longest first.
    arrays : dict
        ``{clock key: (n, channels) float64}``.
    file_info : dict
        ``file_properties`` (scalars and strings), ``meta`` (``shaft_speed_rad_s``
        when the file has an RPM scalar), ``history``.

    Raises
    ------
    FileFormatError
        Not a MAT-file, damaged, v7.3 (HDF5), or no numeric vector in it.
    """
    del fs_given  # the rate the caller gives is applied by the common reader
    path = Path(path)
    raw = _load(path)
    header = raw.get("__header__")
    variables = {k: v for k, v in raw.items() if not k.startswith("__")}
    vectors: dict[str, np.ndarray] = {}
    props: dict = {}
    skipped: dict[str, str] = {}
    rates: dict[str, float] = {}
    rpm: dict[str, float] = {}
    for name, value in variables.items():
        vec = _vector(value)
        if vec is not None:
            vectors[name] = vec
            continue
        x = _scalar(value)
        low = name.lower()
        if x is not None:
            props[name] = x
            if low in _RATE_NAMES and x > 0:
                rates[name] = x
            elif low in _INTERVAL_NAMES and x > 0:
                rates[name] = 1.0 / x
            elif _RPM_RE.search(name):
                rpm[name] = x
            continue
        if isinstance(value, np.ndarray) and value.dtype.kind == "U":
            props[name] = " ".join(str(s) for s in value.reshape(-1))
            continue
        skipped[name] = _why_not(value)
    if not vectors:
        raise FileFormatError(
            "the MAT-file holds no numeric vector (a signal is an n x 1 or 1 x n "
            f"variable); variables: {sorted(variables) or 'none'}", path=path,
            hint="save each signal as a vector variable",
        )
    if isinstance(header, bytes):
        props["__header__"] = header.decode("latin-1", "replace").strip()
    meta: dict = {}
    if len(rpm) == 1:
        meta["shaft_speed_rad_s"] = next(iter(rpm.values())) * RAD_S_PER_RPM
    elif rpm:
        meta["shaft_speed_rad_s"] = {k: v * RAD_S_PER_RPM for k, v in rpm.items()}
    distinct = sorted(set(rates.values()))
    rate = distinct[0] if len(distinct) == 1 else None
    rate_source = (f"variable {' / '.join(repr(k) for k in rates)}" if rate is not None
                   else None)
    tfactor = normalize_unit(time_unit).factor if time_unit else 1.0
    by_length: dict[int, list[str]] = {}
    for name, vec in vectors.items():
        by_length.setdefault(vec.size, []).append(name)
    lengths = sorted(by_length, reverse=True)
    clocks, arrays = [], {}
    for n in lengths:
        names = by_length[n]
        tname = next((v for v in names if v.lower() in _TIME_NAMES), None)
        fs, t0, timing = rate, 0.0, None
        if rate is not None:
            timing = {"source": rate_source, "uniform": True, "fs_hz": rate}
        if tname is not None:
            names = [v for v in names if v != tname]
            x = vectors[tname] * tfactor
            try:
                report = check_timing(x, rtol=0.01)
            except Exception as exc:  # a time vector that cannot be a clock
                timing = {"source": f"time vector {tname!r}", "uniform": False,
                          "error": getattr(exc, "message", str(exc))}
                fs = rate
            else:
                timing = {"source": f"time vector {tname!r}", **report.to_dict()}
                fs = report.fs_hz if report.uniform else None
                t0 = float(x[0])
                if fs is not None and rate is not None and not math.isclose(
                        fs, rate, rel_tol=1e-6):
                    warnings.warn(
                        f"{path}: {rate_source} says {rate:.9g} Hz but the time vector "
                        f"{tname!r} gives {fs:.9g} Hz; using the time vector",
                        TimingWarning, stacklevel=4)
            if not names:
                continue
        key = path.stem if len(lengths) == 1 else f"{path.stem} ({n} samples)"
        clocks.append(ClockInfo(
            key=key, group=None, channels=tuple(names), units=("",) * len(names), fs=fs,
            t0=t0, n_samples=n, start_time=None, channel_properties={v: {} for v in names},
            group_properties={}, skipped=dict(skipped), time_channel=tname,
            timing=timing, kind="mat"))
        arrays[key] = np.column_stack([vectors[v] for v in names])
    return clocks, arrays, {"file_properties": props, "meta": meta, "history": ()}
