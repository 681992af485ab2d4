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
    try:
        return loadmat(path, squeeze_me=False, struct_as_record=True,
                       chars_as_strings=True, simplify_cells=False)
    except MemoryError:
        raise
    except Exception as exc:  # scipy's MatReadError, ValueError, TypeError on damage
        raise FileFormatError(
            f"cannot read the MAT-file ({type(exc).__name__}: {exc})", path=path,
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
