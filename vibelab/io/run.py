"""`Run`: every clock of one recorded file, with the file's properties and channel specs.

:func:`vibelab.io.read_all` returns a Run. It is a read-only ``dict`` ``{clock key:
Recording}`` (TDMS: the group name) -- a subclass whose mutating methods raise
``TypeError`` -- so code written for the ``dict`` that ``read_all`` used to return keeps
working (``len(run)``, ``run["Encoders"]``, ``run.values()``, ``isinstance(run, dict)``),
and it adds what a notebook needs without reloading
the rig: :meth:`Run.channel`, :meth:`Run.recording` (the clock holding some channels),
:meth:`Run.select`, :meth:`Run.resample_to` (every channel on one clock) and, per
channel, the :class:`~vibelab.rig.ChannelSpec` it was read with (kind, counts per
revolution, sensitivity, unit).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from .._hints import near_hint
from ..errors import ChannelError, ParameterError, TimebaseError
from ..recording import Recording, on_clock
from ..rig import ChannelSpec

__all__ = ["Run"]


class Run(dict):
    """The clocks of one file: a read-only ``dict`` ``{clock key: Recording}``.

    Parameters
    ----------
    recordings : mapping of str to Recording
        One Recording per clock, in file order; channel names need not be unique
        across clocks (:meth:`channel` then asks for the clock).
    path : str, optional
        The file read.
    format : str, optional
        Its format (:data:`vibelab.io.formats.REGISTRY` name).
    specs : mapping of str to ChannelSpec, optional
        Per channel name, the rig's spec it was read with; channels without one get a
        ``kind="direct"`` spec of their unit.

    Examples
    --------
    >>> run = vibelab.io.read_all("data/example/run.tdms", rig="data/rig.toml")  # doctest: +SKIP
    >>> run.spec("motor_angle").counts_per_rev  # doctest: +SKIP
    2400.0
    >>> run.resample_to(1000.0).channels  # doctest: +SKIP
    """

    def __init__(self, recordings: Mapping, *, path=None, format: str | None = None,
                 specs: Mapping | None = None):
        recs = dict(recordings)
        bad = [k for k, r in recs.items() if not isinstance(r, Recording)]
        if bad:
            raise ParameterError(f"a Run holds Recordings; {bad} are not",
                                 hint="pass {clock key: Recording}")
        super().__init__(recs)
        self._recs = MappingProxyType(recs)
        self.path = None if path is None else str(path)
        self.format = format
        given = dict(specs or {})
        out = {}
        for rec in recs.values():
            sources = rec.meta.get("channel_sources") or {}
            for name in rec.channels:
                spec = given.get(name)
                if spec is None:
                    spec = ChannelSpec(name=name, source=str(sources.get(name, name)),
                                       kind="direct", unit=rec.unit(name))
                out.setdefault(name, spec)
        self._specs = MappingProxyType(out)

    # ------------------------------------------------------------------ dict
    def __getitem__(self, key: str) -> Recording:
        try:
            return self._recs[key]
        except KeyError:
            raise ChannelError(f"the run has no clock {key!r}", path=self.path,
                               hint=near_hint([str(key)], list(self._recs), "clocks")
                               ) from None

    def _read_only(self, *args, **kwargs):
        """Refuse to change the run (``run[k] = ...``, ``del``, ``pop``, ``update`` ...).

        Parameters
        ----------
        *args, **kwargs
            Whatever the ``dict`` method takes; nothing is changed.

        Raises
        ------
        TypeError
            Always: a Run is read-only, as the Recordings it holds.
        """
        raise TypeError("a Run is read-only: make a new one (Run({**run, key: rec}) or "
                        "run.select(...))")

    __setitem__ = __delitem__ = __ior__ = _read_only
    clear = pop = popitem = setdefault = update = _read_only

    def __repr__(self) -> str:
        clocks = ", ".join(f"{k!r}: {len(r.channels)} ch at {r.fs:g} Hz, {r.n_samples} "
                           "samples" for k, r in self._recs.items())
        where = f" of {self.path!r}" if self.path else ""
        return f"Run{where} {{{clocks}}}"

    # ------------------------------------------------------------------ what it holds
    @property
    def clocks(self) -> tuple:
        """The clock keys, in file order (``tuple(run)``)."""
        return tuple(self._recs)

    @property
    def channels(self) -> tuple:
        """Every channel name, clock by clock (a name on two clocks appears twice)."""
        return tuple(c for r in self._recs.values() for c in r.channels)

    @property
    def file_properties(self) -> Mapping:
        """The file's own properties (``meta["file_properties"]`` of its first clock that
        has any), read-only."""
        for rec in self._recs.values():
            props = rec.meta.get("file_properties")
            if props:
                return MappingProxyType(dict(props))
        return MappingProxyType({})

    @property
    def specs(self) -> Mapping:
        """``{channel name: ChannelSpec}``, read-only (see :meth:`spec`)."""
        return self._specs

    def spec(self, name: str) -> ChannelSpec:
        """The :class:`~vibelab.rig.ChannelSpec` a channel was read with.

        Parameters
        ----------
        name : str
            A channel name (canonical with a rig).

        Returns
        -------
        ChannelSpec
            The rig's entry (``kind``, ``counts_per_rev``, ``sensitivity_v_per_g``,
            ``unit``, ``source``), or ``kind="direct"`` with the channel's SI unit for a
            channel no rig entry mapped.

        Raises
        ------
        ChannelError
            No clock holds the channel (the message lists those there are).
        """
        try:
            return self._specs[name]
        except KeyError:
            raise self._no_channel([name]) from None

    def _no_channel(self, missing) -> ChannelError:
        return ChannelError(f"the run has no channel {list(missing)}", path=self.path,
                            hint=near_hint(list(missing), list(self.channels), "channels"))

    def clock_of(self, name: str) -> str:
        """The key of the clock holding a channel.

        Parameters
        ----------
        name : str
            A channel name.

        Returns
        -------
        str
            The clock key.

        Raises
        ------
        ChannelError
            No clock holds it.
        TimebaseError
            Several clocks hold a channel of that name.
        """
        keys = [k for k, r in self._recs.items() if name in r.channels]
        if not keys:
            raise self._no_channel([name])
        if len(keys) > 1:
            raise TimebaseError(f"channel {name!r} is on {len(keys)} clocks ({keys})",
                                path=self.path,
                                hint="pick the clock: run[key].select([...])")
        return keys[0]

    # ------------------------------------------------------------------ picking
    def recording(self, channels=None) -> Recording:
        """The one clock holding all the named channels, with only those channels.

        Parameters
        ----------
        channels : str or sequence of str, optional
            Channel names, in the order wanted; default: the run's only clock whole.

        Returns
        -------
        Recording
            The channels of one clock (the clock itself when ``channels`` is None or
            names all of its channels in order).

        Raises
        ------
        ChannelError
            A channel no clock holds (the message lists those there are).
        TimebaseError
            No ``channels`` and several clocks, or the channels are on different clocks
            (put them on one with :meth:`resample_to`).
        """
        if channels is None:
            if len(self._recs) != 1:
                raise TimebaseError(
                    f"the run has {len(self._recs)} clocks ({list(self._recs)})",
                    path=self.path,
                    hint="name the channels, pick run[key], or run.resample_to(fs)")
            return next(iter(self._recs.values()))
        names = [channels] if isinstance(channels, str) else list(channels)
        if not names:
            raise ParameterError("channels= is empty", hint="name at least one channel")
        missing = [n for n in names if n not in self._specs]
        if missing:
            raise self._no_channel(missing)
        holding = [r for r in self._recs.values() if all(n in r.channels for n in names)]
        if len(holding) > 1:
            raise TimebaseError(f"channels {names} are on {len(holding)} clocks",
                                path=self.path, hint="pick the clock: run[key]")
        if not holding:
            where = {n: self.clock_of(n) for n in names}
            raise TimebaseError(
                f"channels {names} are on different clocks ({where})", path=self.path,
                hint="put them on one clock with run.resample_to(fs), or read one clock")
        rec = holding[0]
        return rec if tuple(names) == rec.channels else rec.select(names)

    def channel(self, name: str) -> Recording:
        """One channel as a one-channel Recording (its name, unit, ``fs``, ``t0`` and
        ``meta`` travel with the samples).

        Parameters
        ----------
        name : str
            A channel name.

        Returns
        -------
        Recording
            ``rec.select([name])`` of the clock holding it.

        Raises
        ------
        ChannelError
            No clock holds it.
        TimebaseError
            Several clocks hold a channel of that name.
        """
        return self._recs[self.clock_of(name)].select([name])

    def select(self, channels=None, *, clocks=None) -> Run:
        """A Run of only some clocks and channels.

        Parameters
        ----------
        channels : str or sequence of str, optional
            Channel names to keep (each on whichever clock holds it); default all.
        clocks : str or sequence of str, optional
            Clock keys to keep; default all.

        Returns
        -------
        Run
            The clocks that keep a channel, each with the named channels in the order
            given; the same path, format and specs.

        Raises
        ------
        ChannelError
            An unknown clock key or channel name.
        ParameterError
            An empty selection.
        """
        keys = list(self._recs) if clocks is None else (
            [clocks] if isinstance(clocks, str) else list(clocks))
        if not keys:
            raise ParameterError("clocks= is empty", hint="leave it out to keep every clock")
        pool = {k: self[k] for k in keys}
        if channels is None:
            return Run(pool, path=self.path, format=self.format, specs=self._specs)
        names = [channels] if isinstance(channels, str) else list(channels)
        if not names:
            raise ParameterError("channels= is empty", hint="leave it out to keep every "
                                                           "channel")
        held = {c for r in pool.values() for c in r.channels}
        missing = [n for n in names if n not in held]
        if missing:
            raise self._no_channel(missing)
        out = {}
        for k, rec in pool.items():
            keep = [n for n in names if n in rec.channels]
            if keep:
                out[k] = rec if tuple(keep) == rec.channels else rec.select(keep)
        return Run(out, path=self.path, format=self.format, specs=self._specs)

    def resample_to(self, fs: float, *, method: str = "linear") -> Recording:
        """Every channel of the run on one uniform clock at ``fs`` (an explicit resample).

        Parameters
        ----------
        fs : float
            The new clock's sample rate. [Hz]
        method : {"linear", "cubic"}
            Interpolation between samples.

        Returns
        -------
        Recording
            :func:`vibelab.recording.on_clock` of the run's clocks: over the span every
            clock covers; clocks faster than ``fs`` anti-alias filtered first, clocks on
            the new instants taken as sampled; ``meta["resampled"]`` says what was done.

        Raises
        ------
        ParameterError
            A channel name on two clocks, ``fs`` not a sample rate, or clocks whose
            spans do not overlap.
        """
        return on_clock(list(self._recs.values()), fs, method=method)

