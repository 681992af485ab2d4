"""`Recording`: uniformly sampled channels that share one clock.

This is the one container that flows between vibelab's stages (docs/architecture.md),
modelled on obspy's ``Trace`` (samples + a header that travels with them) and on
python-control's result objects (raw arrays + ``to_frame`` at the edge).

* ``data`` is ``(n_samples, n_channels)`` float64 and read-only; time is derived as
  ``t0 + arange(n) / fs``, never stored.
* every method returns a **new** Recording and appends what it did to ``history``.
* a file whose channels run on different clocks gives one Recording per clock;
  putting them on one clock is an explicit resample, never implicit.

Conventional ``meta`` keys written by :mod:`vibelab.io` (all optional):

``source``
    path of the file the data came from;
``group``
    TDMS group (or text-file segment) the clock belongs to;
``start_time``
    absolute time of relative time 0 (ISO 8601 UTC string, or ``None``): sample ``k``
    was taken at ``start_time + t0 + k / fs``, as nptdms's ``time_track`` has it;
``file_properties``, ``group_properties``, ``channel_properties``
    the file's, group's and (per channel) channel's own properties;
``channel_sources``
    ``{canonical name: name in the file}``;
``unknown_units``
    ``{channel: unit string}`` for units vibelab did not recognise;
``skipped_channels``
    ``{file channel: why it was not read}``;
``timing``
    the :class:`vibelab.timing.TimingReport` of a time column, as a dict;
``format``
    the file format read: ``"tdms"``, ``"lvm"``, ``"csv"``, ``"mat"`` or ``"npz"``;
``fs_source``
    present when the caller's ``fs=`` supplied the sample rate;
``comments``
    LabVIEW text files' Comment column, ``{row: text}``;
``channel_skew_s``
    ``{file channel: seconds}``: channels of one DAQ task converted in turn (a
    multiplexed ADC) share the clock, and sample ``k`` of channel ``c`` was taken at
    ``t0 + skew[c] + k / fs`` (present only when some skew is not 0; nothing is shifted).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from ._validation import check_fs
from .errors import ChannelError, ParameterError, TimebaseError

__all__ = ["Recording", "on_clock", "on_one_clock"]

# Column names from_frame takes as a time column in seconds, in order of preference.
TIME_COLUMNS = ("time_s", "time", "t", "Time", "Time (s)", "X_Value")


def _freeze_meta(meta) -> Mapping:
    return MappingProxyType(dict(meta or {}))


def _freeze(data: np.ndarray) -> np.ndarray:
    """Make an array made for a new Recording read-only, down to the array that owns its
    memory (fancy indexing returns a view of a new array), so that no view of it can be
    made writable again."""
    a = data
    while isinstance(a, np.ndarray):
        a.flags.writeable = False
        a = a.base
    return data


@dataclass(frozen=True, eq=False, repr=False)
class Recording:
    """Uniformly sampled channels on one clock.

    Parameters
    ----------
    data : array_like, shape (n_samples, n_channels) or (n_samples,)
        Samples in SI units. Stored as a read-only float64 array; a float64 input
        is wrapped without a copy (so keep long recordings cheap): a read-only view
        of it, so the caller's own array stays as writable as it was. Arrays that
        vibelab makes for a Recording (the readers', the methods') are read-only
        themselves, so nothing writes into their samples after they are made.
    fs : float
        Sample rate. [Hz]
    channels : sequence of str
        Channel names, unique (the canonical names of docs/formats.md where known).
    units : sequence of str
        One unit string per channel (SI, e.g. ``"rad"``, ``"m/s^2"``).
    t0 : float
        Time of the first sample. [s]
    meta : mapping
        Provenance: source file, group, start time, properties (see module docs).
    history : sequence of str
        What was done to the data, oldest first.

    Examples
    --------
    >>> import numpy as np
    >>> rec = Recording(np.zeros((1000, 1)), fs=1000.0, channels=["motor_angle"], units=["rad"])
    >>> rec.duration
    1.0
    >>> rec["motor_angle"].shape
    (1000,)
    """

    data: np.ndarray
    fs: float
    channels: tuple[str, ...]
    units: tuple[str, ...]
    t0: float = 0.0
    meta: Mapping = field(default_factory=dict)
    history: tuple[str, ...] = ()

    def __post_init__(self):
        source = self.data
        data = np.asarray(source, dtype=np.float64)
        if isinstance(source, list | tuple) or (
                isinstance(source, np.ndarray) and not np.may_share_memory(data, source)):
            _freeze(data)  # a copy made here (another dtype, a list): this Recording's alone
        if data.ndim == 1:
            data = data[:, np.newaxis]
        if data.ndim != 2:
            raise ParameterError(
                f"data must be 2-D (n_samples, n_channels), got shape {data.shape}"
            )
        if isinstance(self.channels, str) or isinstance(self.units, str):
            raise ParameterError("channels and units must be sequences of str, not one str")
        channels = tuple(str(c) for c in self.channels)
        units = tuple(str(u) for u in self.units)
        if len(channels) != data.shape[1]:
            raise ParameterError(
                f"{len(channels)} channel name(s) for {data.shape[1]} data column(s)"
            )
        if len(units) != len(channels):
            raise ParameterError(f"{len(units)} unit(s) for {len(channels)} channel(s)")
        if len(set(channels)) != len(channels):
            dup = sorted({c for c in channels if channels.count(c) > 1})
            raise ParameterError(f"channel names must be unique, repeated: {dup}")
        fs = check_fs(self.fs, error=TimebaseError)  # the recording's clock
        t0 = float(self.t0)
        if not math.isfinite(t0):
            raise TimebaseError(f"t0 must be finite, got {t0}")
        view = data.view()
        view.flags.writeable = False
        object.__setattr__(self, "data", view)
        object.__setattr__(self, "fs", fs)
        object.__setattr__(self, "t0", t0)
        object.__setattr__(self, "channels", channels)
        object.__setattr__(self, "units", units)
        object.__setattr__(self, "meta", _freeze_meta(self.meta))
        object.__setattr__(self, "history", tuple(str(h) for h in self.history))

    # ------------------------------------------------------------------ derived
    @property
    def n_samples(self) -> int:
        """Number of samples per channel."""
        return self.data.shape[0]

    @property
    def time(self) -> np.ndarray:
        """Sample times ``t0 + arange(n) / fs``. [s]"""
        return self.t0 + np.arange(self.n_samples) / self.fs

    @property
    def dt(self) -> float:
        """Sample step ``1 / fs``. [s]"""
        return 1.0 / self.fs

    @property
    def duration(self) -> float:
        """Length of the record, ``n_samples / fs`` (one step per sample). [s]"""
        return self.n_samples / self.fs

    @property
    def nyquist(self) -> float:
        """Nyquist frequency ``fs / 2``. [Hz]"""
        return self.fs / 2.0

    def __len__(self) -> int:
        return self.n_samples

    def __contains__(self, name) -> bool:
        return name in self.channels

    def index(self, name: str) -> int:
        """Column of channel ``name``; raises :class:`ChannelError` listing the channels.

        Parameters
        ----------
        name : str
            Channel name, one of :attr:`channels`.

        Returns
        -------
        int
            Position of the channel in :attr:`channels` (the column of :attr:`data`).

        Raises
        ------
        ChannelError
            No channel of that name; the hint lists the channels there are.
        """
        try:
            return self.channels.index(name)
        except ValueError:
            raise ChannelError(
                f"no channel {name!r}",
                path=self.meta.get("source"),
                hint=f"channels are {list(self.channels)}",
            ) from None

    def __getitem__(self, name: str) -> np.ndarray:
        """A channel's samples as a read-only 1-D array (a view, no copy)."""
        if not isinstance(name, str):
            raise TypeError(
                f"index a Recording by channel name, got {type(name).__name__}; "
                "use .data for positional access"
            )
        return self.data[:, self.index(name)]

    def unit(self, name: str) -> str:
        """Unit string of channel ``name``.

        Parameters
        ----------
        name : str
            Channel name, one of :attr:`channels` (an unknown name raises
            :class:`ChannelError`, as :meth:`index`).

        Returns
        -------
        str
            The channel's entry in :attr:`units` (e.g. ``"rad"``).
        """
        return self.units[self.index(name)]

    def __repr__(self) -> str:
        chans = ", ".join(f"{c} [{u}]" for c, u in zip(self.channels, self.units, strict=True))
        return (
            f"Recording({self.n_samples} samples at {self.fs:g} Hz, t0={self.t0:g} s, "
            f"{self.duration:g} s: {chans})"
        )

    # ------------------------------------------------------------------ new objects
    def replace(self, step: str, **changes) -> Recording:
        """A copy with ``changes`` applied (dataclass fields) and ``step`` appended to history.

        This is how every method (and :mod:`vibelab.signal`) derives a new Recording;
        ``meta`` given in ``changes`` is merged into the old one.

        Parameters
        ----------
        step : str
            What was done, appended to :attr:`history` (e.g. ``"select(['x'])"``).
        **changes
            New values of the dataclass fields (``data``, ``fs``, ``channels``, ``units``,
            ``t0``, ``meta``, ``history``); the fields not given are the old ones. A
            ``meta`` mapping is merged over the old meta (its keys win); a ``history``
            given replaces the old one and ``step`` is then not appended. Any other name
            raises :class:`TypeError`. The new fields are checked as in construction
            (:class:`ParameterError`, :class:`TimebaseError`).

        Returns
        -------
        Recording
            The new recording; this one is unchanged.
        """
        if "meta" in changes:
            changes["meta"] = {**self.meta, **changes["meta"]}
        fields = {
            "data": self.data,
            "fs": self.fs,
            "channels": self.channels,
            "units": self.units,
            "t0": self.t0,
            "meta": self.meta,
            "history": self.history + (step,),
        }
        fields.update(changes)
        return Recording(**fields)

    def select(self, channels: str | Iterable[str]) -> Recording:
        """Only the named channels, in the order given.

        Parameters
        ----------
        channels : str or iterable of str
            Channel name(s). An unknown name raises :class:`ChannelError`.
        """
        names = [channels] if isinstance(channels, str) else list(channels)
        if not names:
            raise ParameterError("select needs at least one channel name")
        cols = [self.index(n) for n in names]
        data = _freeze(self.data[:, cols])  # a new array (fancy indexing)
        return self.replace(
            f"select({names})",
            data=data,
            channels=tuple(names),
            units=tuple(self.units[c] for c in cols),
        )

    def _first_index_at_or_after(self, t: float) -> int:
        # 1e-9 of a step absorbs rounding, so a time exactly on a sample keeps it.
        k = math.ceil((t - self.t0) * self.fs - 1e-9)
        return int(min(max(k, 0), self.n_samples))

    def slice_time(self, start: float | None = None, stop: float | None = None) -> Recording:
        """Samples with ``start <= t < stop``. [s]

        ``None`` means the beginning or the end. The new ``t0`` is the time of the
        first kept sample, so absolute time is preserved. The data is a view.

        Parameters
        ----------
        start : float, optional
            First time kept, absolute (on the same axis as :attr:`time`); the first
            sample at or after it is kept. Default None: from the first sample. [s]
        stop : float, optional
            First time no longer kept (exclusive). Default None: to the last sample.
            A window outside the record gives zero samples. [s]

        Returns
        -------
        Recording
            The samples in ``[start, stop)``, same channels, ``t0`` the first kept
            sample's time.

        Raises
        ------
        ParameterError
            ``stop`` before ``start``.
        """
        n = self.n_samples
        i0 = 0 if start is None else self._first_index_at_or_after(start)
        i1 = n if stop is None else self._first_index_at_or_after(stop)
        if start is not None and stop is not None and stop < start:
            raise ParameterError(f"slice_time: stop ({stop} s) is before start ({start} s)")
        i1 = max(i1, i0)
        return self.replace(
            f"slice_time(start={start}, stop={stop})",
            data=self.data[i0:i1],
            t0=self.t0 + i0 / self.fs,
        )

    def filter(self, cutoff, btype: str = "lowpass", order: int = 4, *, zero_phase: bool = True,
               correct_cutoff: bool = False, channels=None) -> Recording:
        """Butterworth-filter channels (all by default); names and units stay.

        Delegates to :func:`vibelab.signal.butter_filter` (see it for the parameters
        and the cutoff of a zero-phase filter). [Hz]

        Parameters
        ----------
        cutoff : float or (float, float)
            -3 dB frequency of one pass (of the whole filter with ``correct_cutoff``);
            (low, high) for ``"bandpass"`` and ``"bandstop"``. Below :attr:`nyquist`. [Hz]
        btype : {"lowpass", "highpass", "bandpass", "bandstop"}, optional
            Filter type; default ``"lowpass"``.
        order : int, optional
            Butterworth order per pass; default 4 (the thesis's filter).
        zero_phase : bool, optional
            Default True: forward-backward (no phase shift, ``|H|^2``); False: one causal
            pass from a zero initial state.
        correct_cutoff : bool, optional
            Default False: ``cutoff`` is the design frequency of one pass; True: the
            design frequency is moved so the filter as applied is -3 dB at ``cutoff``.
        channels : str or iterable of str, optional
            Channels to filter (each once, however often named); default None: all. The
            others are copied unchanged. An unknown name raises :class:`ChannelError`.

        Returns
        -------
        Recording
            Same channels, units, clock and ``t0``; the named columns filtered and the
            filter appended to :attr:`history`.

        Raises
        ------
        ParameterError
            From :func:`vibelab.signal.butter_filter`: a cutoff at or above Nyquist, a
            bad ``btype`` or ``order``, non-finite samples, a record too short for the
            edge padding.
        """
        from .signal import butter_filter

        if channels is None:
            channels = self.channels
        names = [channels] if isinstance(channels, str) else list(channels)
        cols = list(dict.fromkeys(self.index(n) for n in names))  # each column once
        data = np.array(self.data)  # the new recording's array: the only full copy
        for c in cols:
            col = data[:, c]
            out = butter_filter(col, self.fs, cutoff, btype, order, zero_phase, axis=0,
                                correct_cutoff=correct_cutoff, overwrite_x=True)
            if out is not col:  # one causal pass returns a new column
                col[:] = out
        _freeze(data)
        return self.replace(
            f"filter({names}, cutoff={cutoff!r} Hz, btype={btype}, order={order}, "
            f"zero_phase={zero_phase}, correct_cutoff={correct_cutoff})",
            data=data,
        )

    def differentiate(self, channels=None, method: str = "central", order: int = 1,
                      **options) -> Recording:
        """Time-derivative of channels (all by default), renamed and re-united.

        ``*_angle`` -> ``*_velocity`` -> ``*_acceleration`` (``carriage_position`` ->
        ``carriage_velocity``), units through :func:`vibelab.units.derivative_unit`
        (rad -> rad/s -> rad/s^2); other names get ``_rate``. ``order=2`` applies the
        renaming twice. Delegates to :func:`vibelab.kinematics.differentiate`
        (``method``, ``window``, ``polyorder``, ``counts_per_rev``...; ``"central"`` and
        ``"savgol"`` are :func:`vibelab.signal.differentiate`).

        Parameters
        ----------
        channels : str or iterable of str, optional
            Channels to differentiate (each once, however often named); default None:
            all. The others are copied unchanged, name and unit kept. An unknown name
            raises :class:`ChannelError`.
        method : {"central", "savgol", "encoder"}, optional
            Differentiator of :func:`vibelab.kinematics.differentiate`; default
            ``"central"``. ``"encoder"`` needs ``counts_per_rev`` in ``options``.
        order : {1, 2}, optional
            Derivative order; default 1. Each order renames the channel once and divides
            its unit by s once.
        **options
            Keywords of :func:`vibelab.kinematics.differentiate`: ``window``,
            ``polyorder`` (``"savgol"``), ``counts_per_rev`` and the options of
            :func:`vibelab.kinematics.encoder_velocity` (``"encoder"``). They are also
            written into :attr:`history`.

        Returns
        -------
        Recording
            The derivatives in [unit / s^order] under their new names and units; the
            clock, ``t0`` and the other channels unchanged.

        Raises
        ------
        ChannelError
            A new name would repeat a channel name (e.g. ``motor_angle`` differentiated
            while ``motor_velocity`` is kept gives ``motor_velocity`` twice); select the
            channels first.
        ParameterError
            From :func:`vibelab.kinematics.differentiate`: an unknown ``method``, an
            ``order`` other than 1 or 2, ``"encoder"`` without ``counts_per_rev``.
        """
        from .kinematics import differentiate
        from .units import derivative_unit

        def renamed(name):
            for old, new in (("_angle", "_velocity"), ("_velocity", "_acceleration"),
                             ("_position", "_velocity")):
                if name.endswith(old):
                    return name[: -len(old)] + new
            return f"{name}_rate"

        if channels is None:
            channels = self.channels
        names = [channels] if isinstance(channels, str) else list(channels)
        names = list(dict.fromkeys(names))  # a channel named twice is differentiated once
        new_names = list(self.channels)
        new_units = list(self.units)
        data = np.array(self.data)  # the new recording's array: the only full copy
        for name in names:
            i = self.index(name)
            col = data[:, i]
            # central first differences run in place in the column; other methods
            # return a new column (copied in, then dropped)
            out = differentiate(col, self.fs, method, order, overwrite_x=True, **options)
            if out is not col:
                col[:] = out
            for _ in range(order):
                new_names[i] = renamed(new_names[i])
                new_units[i] = derivative_unit(new_units[i])
        dup = sorted({n for n in new_names if new_names.count(n) > 1})
        if dup:
            raise ChannelError(
                f"differentiating {names} would give channel name(s) {dup} twice",
                path=self.meta.get("source"),
                hint="select the channels first, e.g. rec.select(['motor_angle'])",
            )
        _freeze(data)
        changed = ", ".join(
            f"{name} [{self.units[self.index(name)]}] -> {new_names[self.index(name)]} "
            f"[{new_units[self.index(name)]}]" for name in names)
        return self.replace(
            f"differentiate({names}, method={method}, order={order}"
            + "".join(f", {k}={v!r}" for k, v in options.items()) + f"): {changed}",
            data=data,
            channels=tuple(new_names),
            units=tuple(new_units),
        )

    def to_frame(self):
        """A pandas DataFrame: index ``time_s`` [s], one column per channel.

        Units and the sample rate go in ``df.attrs`` (``units``: {channel: unit},
        ``fs``, ``t0``), so :meth:`from_frame` can take the frame back.
        """
        import pandas as pd

        df = pd.DataFrame(
            np.array(self.data),
            index=pd.Index(self.time, name="time_s"),
            columns=list(self.channels),
        )
        df.attrs["units"] = dict(zip(self.channels, self.units, strict=True))
        df.attrs["fs"] = self.fs
        df.attrs["t0"] = self.t0
        return df

    @classmethod
    def from_frame(
        cls,
        df,
        units: Mapping[str, str] | Sequence[str] | None = None,
        fs: float | None = None,
        *,
        meta: Mapping | None = None,
        rtol: float = 0.01,
    ) -> Recording:
        """Build a Recording from a DataFrame.

        Parameters
        ----------
        df : pandas.DataFrame
            One column per channel. Time comes from ``fs`` if given; else from a
            time column in seconds (one of ``time_s``, ``time``, ``t``...), or from
            a numeric, ``DatetimeIndex`` or ``TimedeltaIndex`` index.
        units : mapping or sequence of str, optional
            Unit per channel; defaults to ``df.attrs["units"]`` if present.
        fs : float, optional
            Sample rate. [Hz] Given, the time column/index is ignored (``t0 = 0``).
        meta : mapping, optional
            Provenance to keep.
        rtol : float
            Allowed timestamp deviation from a uniform clock, as a fraction of a step.

        Returns
        -------
        Recording
            Read-only data. When ``DataFrame.to_numpy`` can give a view of the
            frame's own float64 memory (channels stored as one float64 block), the
            Recording wraps that view without a copy, as the constructor wraps a
            float64 array: the frame stays writable and what is later written into
            it shows in the Recording (pass ``df.copy()`` for a snapshot). When it
            has to copy (integer or mixed dtypes, several blocks), the copy is the
            Recording's alone and read-only itself.

        Raises
        ------
        TimebaseError
            If the time is not uniform (the message says how far off it is and
            points to :func:`vibelab.signal.resample`), or there is no time at all.
        """
        import pandas as pd

        from .timing import check_timing

        frame = df
        time = None
        start_time = None
        if fs is None:
            time_col = next((c for c in TIME_COLUMNS if c in frame.columns), None)
            if time_col is not None:
                time = frame[time_col].to_numpy(dtype=np.float64)
                frame = frame.drop(columns=[time_col])
            elif isinstance(frame.index, pd.DatetimeIndex):
                idx = frame.index
                if idx.tz is not None:
                    idx = idx.tz_convert("UTC").tz_localize(None)
                time = (idx - idx[0]) / pd.Timedelta(seconds=1)
                time = np.asarray(time, dtype=np.float64)
                start_time = idx[0].isoformat() + "Z" if len(idx) else None
            elif isinstance(frame.index, pd.TimedeltaIndex):
                time = np.asarray(frame.index / pd.Timedelta(seconds=1), dtype=np.float64)
            elif pd.api.types.is_numeric_dtype(frame.index) and not isinstance(
                frame.index, pd.RangeIndex
            ):
                time = frame.index.to_numpy(dtype=np.float64)
            else:
                raise TimebaseError(
                    "the frame has no time column or time index",
                    hint=f"add a column named one of {list(TIME_COLUMNS[:3])} in seconds, "
                    "or pass fs=",
                )
        names = [str(c) for c in frame.columns]
        if units is None:
            attrs_units = frame.attrs.get("units", df.attrs.get("units"))
            if attrs_units is None:
                raise ParameterError(
                    "from_frame needs units", hint="pass units={channel: unit, ...}"
                )
            units = attrs_units
        if isinstance(units, Mapping):
            missing = [n for n in names if n not in units]
            if missing:
                raise ParameterError(f"no unit given for channel(s) {missing}")
            unit_list = [units[n] for n in names]
        else:
            unit_list = list(units)
        t0 = 0.0
        info = dict(meta or {})
        if time is not None:
            report = check_timing(time, rtol=rtol)
            if not report.uniform:
                raise TimebaseError(
                    f"time is not uniform ({report.summary()}; allowed deviation "
                    f"{report.tolerance_s:.3g} s)",
                    hint="resample it onto a uniform clock first with "
                    "vibelab.signal.resample(time, values, fs)",
                )
            fs = report.fs_hz
            t0 = float(time[0])
            info["timing"] = report.to_dict()
            if start_time is not None:
                info.setdefault("start_time", start_time)
        values = frame.to_numpy(dtype=np.float64)
        if not any(np.may_share_memory(values, frame.iloc[:, j].to_numpy())
                   for j in range(frame.shape[1])):
            _freeze(values)  # a copy to_numpy made: this Recording's alone
        return cls(
            values,
            fs=fs,
            channels=names,
            units=unit_list,
            t0=t0,
            meta=info,
            history=("from_frame",),
        )



def _start_ns(rec) -> int | None:
    """``meta["start_time"]`` (ISO 8601 UTC) in ns since the epoch, None if absent."""
    text = rec.meta.get("start_time")
    if not text:
        return None
    try:
        return int(np.datetime64(str(text).rstrip("Zz"), "ns").astype(np.int64))
    except ValueError:
        return None


def _distinct_channels(recs, hint: str) -> list:
    """The channel names of all ``recs`` in order; ParameterError (with ``hint``) if a
    name stands on more than one clock."""
    names = [c for r in recs for c in r.channels]
    if len(set(names)) != len(names):
        dup = sorted({c for c in names if names.count(c) > 1})
        raise ParameterError(f"channels {dup} are on more than one clock", hint=hint)
    return names


def _aligned_spans(recs):
    """The fastest recording, each one's offset onto it [s] and the span all cover [s].

    Offsets come from ``meta["start_time"]`` (:func:`_start_ns`) relative to the
    fastest recording, all 0 unless every recording has one. ``lo`` is the latest
    first sample and ``hi`` the earliest last sample on the fastest recording's
    relative time axis (``t0 + offset`` of each); the caller decides whether
    ``hi > lo`` is enough.
    """
    fast = max(recs, key=lambda r: r.fs)
    starts = [_start_ns(r) for r in recs]
    ref = starts[recs.index(fast)]
    offset = [0.0 if (s is None or ref is None) else (s - ref) * 1e-9 for s in starts]
    if any(s is None for s in starts):
        offset = [0.0] * len(recs)
    lo = max(r.t0 + o for r, o in zip(recs, offset, strict=True))
    hi = min(r.t0 + o + (r.n_samples - 1) / r.fs for r, o in zip(recs, offset, strict=True))
    return fast, offset, lo, hi


def on_one_clock(recordings: Sequence[Recording], *, method: str = "linear") -> Recording:
    """The channels of several clocks of one file on the fastest clock, for one analysis.

    Parameters
    ----------
    recordings : sequence of Recording
        One per clock (e.g. :func:`vibelab.io.read_all`'s values); channel names must
        not repeat across them.
    method : {"linear", "cubic"}
        Interpolation of the slower clocks' samples (:func:`vibelab.signal.resample`'s).

    Returns
    -------
    Recording
        On the clock with the highest sample rate, cut to the time span every clock
        covers; the slower clocks' channels interpolated at its sample times. ``meta``
        is the fastest recording's, with ``"resampled"``: ``{"onto": group, "fs_hz",
        "interpolated": {group: fs_hz}, "method", "span_s": [start, stop]}``; the step
        is in :attr:`Recording.history`.

    Raises
    ------
    ParameterError
        No recording, repeated channel names, or clocks whose spans do not overlap.

    Notes
    -----
    The clocks are aligned by absolute time, ``start_time + t0 + k / fs`` of each
    (``meta["start_time"]``; without it on every clock, by ``t0`` alone). Sample
    ``k`` of the fast clock at time ``t_k`` takes each slow channel's value
    interpolated at ``t_k``. Interpolation adds no frequency content above the slow
    clock's Nyquist frequency but does not recreate any either: it suits slowly
    varying channels (an encoder angle, a command) next to a fast vibration channel,
    which is left as sampled.
    """
    recs = list(recordings)
    if not recs:
        raise ParameterError("on_one_clock needs at least one recording")
    _distinct_channels(recs, "rename them, or read one clock (group) at a time")
    if len(recs) == 1:
        return recs[0]
    from .signal import resample

    fast, offset, lo, hi = _aligned_spans(recs)
    if not hi > lo:
        raise ParameterError("the clocks' time spans do not overlap: nothing to put on one "
                             "clock", path=fast.meta.get("source"),
                             hint="read one clock with --group")
    k0 = int(math.ceil((lo - fast.t0) * fast.fs - 1e-9))
    k1 = int(math.floor((hi - fast.t0) * fast.fs + 1e-9)) + 1
    t = fast.t0 + np.arange(k0, k1) / fast.fs
    cols = [fast.data[k0:k1, j] for j in range(fast.data.shape[1])]
    channels, units = list(fast.channels), list(fast.units)
    interpolated = {}
    for r, o in zip(recs, offset, strict=True):
        if r is fast:
            continue
        tr = r.t0 + o + np.arange(r.n_samples) / r.fs
        # k0 rounds within 1e-9 of a fast sample, so t[0] may fall an ulp before the
        # slow clock's first sample, which resample refuses: start there instead
        _, vals = resample(tr, r.data, fast.fs, method=method,
                           t0=max(float(t[0]), float(tr[0])))
        vals = vals.reshape(vals.shape[0], -1)
        if vals.shape[0] < t.size:  # the last fast sample at the slow span's very end
            vals = np.concatenate([vals, vals[-1:].repeat(t.size - vals.shape[0], 0)])
        cols += [vals[: t.size, j] for j in range(vals.shape[1])]
        channels += list(r.channels)
        units += list(r.units)
        interpolated[str(r.meta.get("group", "?"))] = float(r.fs)
    data = np.empty((t.size, len(cols)))
    for j, c in enumerate(cols):
        data[:, j] = c
    group = str(fast.meta.get("group", "?"))
    info = {"onto": group, "fs_hz": float(fast.fs), "interpolated": interpolated,
            "method": method, "span_s": [float(t[0]), float(t[-1])]}
    step = (f"on_one_clock(onto {group} at {fast.fs:g} Hz; "
            + ", ".join(f"{g} at {f:g} Hz" for g, f in interpolated.items())
            + f" interpolated, {method})")
    return Recording(_freeze(data), fast.fs, channels, units, t0=float(t[0]),
                     meta={**fast.meta, "resampled": info}, history=fast.history + (step,))


def on_clock(recordings: Sequence[Recording], fs: float, *,
             method: str = "linear") -> Recording:
    """The channels of one or more clocks of one file on a new uniform clock at ``fs``.

    Parameters
    ----------
    recordings : sequence of Recording
        One per clock (e.g. a :class:`vibelab.io.Run`'s values); channel names must not
        repeat across them.
    fs : float
        The new clock's sample rate. [Hz]
    method : {"linear", "cubic"}
        Interpolation between samples (:func:`vibelab.signal.resample`'s).

    Returns
    -------
    Recording
        Sampled at ``t0 + k / fs`` over the time span every clock covers, ``t0`` the
        latest first sample; ``meta`` is the fastest recording's, with ``"resampled"``:
        ``{"fs_hz", "method", "clocks": {group: fs_hz}, "decimated": {group: [up,
        down]}, "span_s": [start, stop]}``; the step is in :attr:`Recording.history`.

    Raises
    ------
    ParameterError
        No recording, repeated channel names, ``fs`` not a sample rate, clocks whose
        spans do not overlap, or fewer than two samples of a clock in the span.

    Notes
    -----
    A clock sampled faster than ``fs`` is first resampled by the rational factor
    ``up / down ~= fs / fs_clock`` (denominator at most 1000) with a polyphase
    anti-aliasing FIR filter (:func:`scipy.signal.resample_poly`, Kaiser window
    ``beta = 5``, cut-off at the new Nyquist frequency ``fs / 2``), so content above
    ``fs / 2`` is attenuated instead of folding onto lower frequencies. A clock whose
    samples fall on the new clock's instants (same rate, offset a whole number of
    samples) is taken as sampled, bit for bit; any other is interpolated at the new
    instants, which low-passes a little (linear interpolation halfway between samples
    scales a frequency ``f`` by ``cos(pi f / fs_clock)``) and adds no content above the
    clock's own Nyquist frequency. Clocks are aligned by ``start_time + t0`` as in
    :func:`on_one_clock`; the first and last ``~10 * down`` samples of a decimated clock
    carry the FIR filter's edge transient.

    References
    ----------
    .. [1] R. E. Crochiere and L. R. Rabiner, *Multirate Digital Signal Processing*,
       Prentice-Hall, 1983, ch. 4 (polyphase sample-rate conversion by ``up / down``).
    """
    from fractions import Fraction

    from scipy.signal import resample_poly

    from .signal import resample

    recs = list(recordings)
    if not recs:
        raise ParameterError("on_clock needs at least one recording")
    fs = check_fs(fs, hint="give the new clock's sample rate in Hz")
    names = _distinct_channels(recs, "rename them, or select one clock's channels")
    fast, offset, lo, hi = _aligned_spans(recs)
    if not hi >= lo:
        raise ParameterError("the clocks' time spans do not overlap: nothing to put on one "
                             "clock", path=fast.meta.get("source"),
                             hint="select one clock's channels")
    n = int(math.floor((hi - lo) * fs + 1e-9)) + 1
    t = lo + np.arange(n) / fs
    data = np.empty((n, len(names)))
    clocks, decimated = {}, {}
    col = 0
    for r, o in zip(recs, offset, strict=True):
        group = str(r.meta.get("group", "?"))
        clocks[group] = float(r.fs)
        values, rate, first = r.data, r.fs, r.t0 + o
        if rate > fs * (1 + 1e-9):
            ratio = Fraction(fs / rate).limit_denominator(1000)
            up, down = ratio.numerator, ratio.denominator
            values = resample_poly(r.data, up, down, axis=0)
            rate = rate * up / down
            decimated[group] = [up, down]
        pos = (t - first) * rate
        whole = np.rint(pos)
        if (math.isclose(rate, fs, rel_tol=1e-12) and np.all(np.abs(pos - whole) < 1e-6)
                and whole[-1] < values.shape[0]):
            block = values[whole.astype(np.int64)]
        else:
            if values.shape[0] < 2:
                raise ParameterError(f"clock {group!r} has fewer than two samples to "
                                     "interpolate", path=r.meta.get("source"))
            tr = first + np.arange(values.shape[0]) / rate
            _, block = resample(tr, values, fs, method=method, t0=float(t[0]))
            block = np.asarray(block).reshape(np.shape(block)[0], -1)
            if block.shape[0] < n:  # the last instant at the clock's very end
                block = np.concatenate([block, block[-1:].repeat(n - block.shape[0], 0)])
            block = block[:n]
        data[:, col:col + r.data.shape[1]] = block
        col += r.data.shape[1]
    units = [u for r in recs for u in r.units]
    info = {"fs_hz": fs, "method": method, "clocks": clocks, "decimated": decimated,
            "span_s": [float(t[0]), float(t[-1])]}
    step = (f"on_clock({fs:g} Hz; " + ", ".join(
        f"{g} at {f:g} Hz" + (f" decimated {decimated[g][0]}/{decimated[g][1]}"
                               if g in decimated else "") for g, f in clocks.items())
            + f", {method})")
    return Recording(_freeze(data), fs, names, units, t0=float(t[0]),
                     meta={**fast.meta, "resampled": info}, history=fast.history + (step,))
