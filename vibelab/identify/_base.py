"""What every identification module shares: the run's channels, parameters and results.

A run is analysed from a :class:`~vibelab.recording.Recording` (or the ``{clock:
Recording}`` dict that :func:`vibelab.io.read_all` gives) in SI units with canonical
channel names. :class:`RunAnalysis` is the one result type of a run: the numbers
(``result``), what they were found from (``evidence``), ``warnings``, and a figure.

Each experiment's numbers are a typed :class:`RunResult`, declared beside its analyser
(``class MaxVelocityResult(RunResult, experiment="max_velocity")``): a frozen dataclass
whose fields are the keys the analyser writes (SI, the unit in each name), read as
attributes (``a.result.stall_velocity_rad_s``) and still a read-only mapping
(``a.result["stall_velocity_rad_s"]``, ``dict(a.result)``) in the order the analyser
wrote them, so :meth:`RunAnalysis.to_dict` and every JSON file are unchanged. A key
its type does not declare is refused (:class:`~vibelab.errors.ParameterError`).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .._display import Summarised, Summary, fmt
from .._json import json_safe
from ..errors import ChannelError, ParameterError
from ..recording import Recording

__all__ = ["RunAnalysis", "RunResult", "KeyedResult", "unit_of", "fit_title",
           "json_safe", "channel", "pick_recording", "number_param", "step_angle",
           "counts_per_rev"]

#: The unit a key's name ends in, longest suffix first (``unit_of``).
_UNIT_SUFFIXES = (
    ("_nm_s_per_rad", "N m s/rad"), ("_per_rad2", "1/rad^2"), ("_kg_m2", "kg m^2"),
    ("_rad_s2", "rad/s^2"), ("_rad_s_per_step", "rad/s"), ("_rad_s", "rad/s"),
    ("_rad", "rad"), ("_percent", "%"), ("_steps", "step"), ("counts", "count"),
    ("_hz", "Hz"), ("_s", "s"),
)


def unit_of(name: str) -> str:
    """The SI unit a result key's name ends in (``stall_velocity_rad_s`` -> ``rad/s``).

    Parameters
    ----------
    name : str
        A key of a result (the unit is the end of the name, docs/formats.md).

    Returns
    -------
    str
        The unit (``rad/s``, ``rad/s^2``, ``s``, ``Hz``, ``%``, ``step``...), or ``""``
        for a name without one (a ratio, a flag, a text).
    """
    for suffix, unit in _UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return ""


def _cell(value) -> str:
    """One value of a result for its table: no arrays, no nested dumps."""
    if isinstance(value, Mapping):
        keys = list(value)
        return "{" + ", ".join(map(str, keys[:3])) + (", ..." if len(keys) > 3 else "") + "}"
    if isinstance(value, list | tuple | np.ndarray):
        seq = list(np.asarray(value, dtype=object).ravel()) if isinstance(
            value, np.ndarray) else list(value)
        if len(seq) <= 4 and all(v is None or isinstance(v, numbers.Number | str)
                                 for v in seq):
            return "[" + ", ".join(fmt(v) for v in seq) + "]"
        return f"{len(seq)} values"
    return fmt(value)


#: The typed result of each experiment, by name (:class:`RunResult` subclasses).
_RESULT_TYPES: dict[str, type] = {}


class KeyedResult(Mapping, Summarised):
    """Named numbers read two ways: as attributes, and as a read-only mapping.

    A subclass is made a frozen dataclass whose fields (every one defaulting to None)
    are the keys a result may hold, SI with the unit in the name. Built from a dict
    (:meth:`from_mapping`), the mapping holds that dict's keys in its order, so
    ``dict(result)`` and :func:`~vibelab._json.json_safe` give what the dict gave; a
    field the dict left out reads None as an attribute and is not a key, and a key the
    type does not declare is refused. A subclass without fields holds any keys.
    """

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        for name in cls.__dict__.get("__annotations__", {}):
            if name.startswith("_"):
                raise ParameterError(f"{cls.__name__}.{name}: a result field cannot start "
                                     "with an underscore", hint="name it as its JSON key")
            if callable(getattr(KeyedResult, name, None)):
                raise ParameterError(f"{cls.__name__}.{name}: a result field cannot take the "
                                     "name of a mapping method",
                                     hint="give the key its unit, e.g. values_rad_s")
            if name not in cls.__dict__:
                setattr(cls, name, None)  # a key the dict did not hold reads None
        dataclasses.dataclass(frozen=True, eq=False, repr=False)(cls)

    def __post_init__(self):
        object.__setattr__(self, "_keys", tuple(f.name for f in dataclasses.fields(self)))
        object.__setattr__(self, "_extra", {})

    @classmethod
    def _drift_hint(cls) -> str:
        return f"declare every key it is given as a field of {cls.__module__}.{cls.__name__}"

    @classmethod
    def fields(cls) -> tuple[str, ...]:
        """The keys the type declares, in field order.

        Returns
        -------
        tuple of str
            The field names (empty for a type that holds any keys).
        """
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_mapping(cls, values: Mapping, *, path=None) -> KeyedResult:
        """The result of a dict of keys, their order kept.

        Parameters
        ----------
        values : mapping
            Key -> value, as the analysis wrote them (a result of this type is
            returned as it is).
        path : str, optional
            The run's file, for the message.

        Returns
        -------
        KeyedResult
            Of this type; its mapping holds exactly ``values``' keys, in their order.

        Raises
        ------
        ParameterError
            A key the type does not declare (the analysis and its type drifted apart).
        """
        if type(values) is cls:
            return values
        if not isinstance(values, Mapping):
            raise ParameterError(f"a result must be a mapping of its keys, got "
                                 f"{type(values).__name__}", path=path)
        values = dict(values)
        names = set(cls.fields())
        if not names:  # holds any keys
            obj = cls()
            object.__setattr__(obj, "_extra", {str(k): v for k, v in values.items()})
            object.__setattr__(obj, "_keys", tuple(obj._extra))
            return obj
        unknown = [k for k in values if k not in names]
        if unknown:
            raise ParameterError(
                f"{cls.__name__} has no field {', '.join(map(repr, unknown))}", path=path,
                hint=cls._drift_hint())
        obj = cls(**values)
        object.__setattr__(obj, "_keys", tuple(values))
        return obj

    def __getattr__(self, name):  # only the generic holder's keys reach here
        if not name.startswith("_"):
            extra = self.__dict__.get("_extra") or {}
            if name in extra:
                return extra[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __setattr__(self, name, value):
        raise dataclasses.FrozenInstanceError(f"cannot assign to field {name!r}")

    def __getitem__(self, key):
        if key not in self._keys:
            raise KeyError(key)
        return self._extra[key] if key in self._extra else getattr(self, key)

    def __iter__(self) -> Iterator[str]:
        return iter(self._keys)

    def __len__(self) -> int:
        return len(self._keys)

    def __contains__(self, key) -> bool:
        return key in self._keys

    def __reduce__(self):
        return (_rebuild_result, (type(self), dict(self)))

    def to_dict(self) -> dict:
        """The keys the analyser wrote and their values, JSON-safe, in its order.

        Returns
        -------
        dict
            As ``RunAnalysis.to_dict()["result"]``.
        """
        return json_safe(dict(self))

    def _summary(self, title=None) -> Summary:
        rows = [(k, _cell(v), unit_of(k)) for k, v in self.items()]
        return Summary(title or f"{type(self).__name__}", columns=("key", "value", "unit"),
                       rows=rows, max_rows=40)


class RunResult(KeyedResult):
    """The numbers of one run: attributes, and a read-only mapping of the same keys.

    A subclass declares one experiment's result, beside its analyser::

        class RoundTripResult(RunResult, experiment="round_trip"):
            out_steps: float | None = None
            kept_step: bool | None = None

    and is made a frozen dataclass (every field defaults to None) registered for the
    experiment: :class:`RunAnalysis` turns the analyser's dict into it
    (:meth:`~KeyedResult.from_mapping`). The fields are the keys the analyser may
    write, SI with the unit in the name; the mapping holds the keys it did write, in
    its order (a field it left out reads None as an attribute and is not a key).
    ``RunResult`` itself holds the result of an experiment without a declared type,
    any keys, read the same two ways.
    """

    #: The experiment whose result this is (None: the generic holder).
    experiment = None

    def __init_subclass__(cls, *, experiment: str | None = None, **kwargs):
        super().__init_subclass__(**kwargs)
        if experiment is not None:
            old = _RESULT_TYPES.get(experiment)
            if old is not None and (old.__module__, old.__qualname__) != (
                    cls.__module__, cls.__qualname__):
                raise ParameterError(
                    f"experiment {experiment!r} already has a result type: "
                    f"{old.__module__}.{old.__qualname__}", hint="declare one per experiment")
            cls.experiment = experiment
            _RESULT_TYPES[experiment] = cls

    @classmethod
    def _drift_hint(cls) -> str:
        return (f"declare every key the {cls.experiment} analyser writes as a field of "
                f"{cls.__module__}.{cls.__name__}")


def _rebuild_result(cls, values):
    return cls.from_mapping(values)


@dataclass(frozen=True, eq=False, repr=False)
class RunAnalysis(Summarised):
    """The identification of one run.

    Attributes
    ----------
    experiment, system : str
        Experiment name and ``"motor"`` or ``"drive"``.
    result : RunResult
        The numbers, SI, the unit in each key's name: the experiment's typed result
        (:func:`vibelab.identify.result_type`; a mapping given is turned into the type
        declared for the experiment), read as attributes or as a mapping.
    evidence : mapping
        Which samples, thresholds and intermediate values gave them.
    warnings : tuple of str
        Valid-but-odd things about the run (a fallback used, a short record).
    file : str or None
        The file analysed.
    plotter : callable, optional
        ``plotter(ax)`` draws the evidence (the run's arrays stay in the closure, out of
        :meth:`to_dict`).
    """

    experiment: str
    system: str
    result: Mapping
    evidence: Mapping = field(default_factory=dict)
    warnings: tuple = ()
    file: str | None = None
    plotter: Callable | None = None

    def __post_init__(self):
        res = self.result
        if not isinstance(res, RunResult):  # the analyser's dict: into its declared type
            res = _RESULT_TYPES.get(self.experiment, RunResult).from_mapping(res,
                                                                            path=self.file)
        object.__setattr__(self, "result", res)
        object.__setattr__(self, "evidence", MappingProxyType(dict(self.evidence)))
        object.__setattr__(self, "warnings", tuple(str(w) for w in self.warnings))

    def to_dict(self) -> dict:
        """``{"file", "experiment", "system", "result", "evidence", "warnings"}``, JSON-safe."""
        return {"file": self.file, "experiment": self.experiment, "system": self.system,
                "result": json_safe(self.result), "evidence": json_safe(self.evidence),
                "warnings": list(self.warnings)}

    def _summary(self) -> Summary:
        name = self.file.replace("\\", "/").rsplit("/", 1)[-1] if self.file else None
        title = f"RunAnalysis of {self.experiment} ({self.system})" + (
            f": {name}" if name else "")
        return Summary(title, facts=[("warnings", len(self.warnings))],
                       columns=("key", "value", "unit"),
                       rows=[(k, _cell(v), unit_of(k)) for k, v in self.result.items()],
                       max_rows=40)

    def to_frame(self):
        """The result as a one-row DataFrame (list values kept as objects)."""
        import pandas as pd

        row = {"file": self.file, "experiment": self.experiment, "system": self.system}
        row.update(json_safe(self.result))
        return pd.DataFrame([row])

    def plot(self, ax=None):
        """The run's evidence figure, titled with the file and the experiment.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
            Axes to draw on. None (default): a new 8 x 4.5 in figure.

        Returns
        -------
        matplotlib.axes.Axes
            The axes, with what :attr:`plotter` draws (nothing without one), the title
            ``"<file name>: <experiment> (<system>)"`` and a legend if anything is
            labelled.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4.5))
        if self.plotter is not None:
            self.plotter(ax)
        name = self.file.replace("\\", "/").rsplit("/", 1)[-1] if self.file else "run"
        fit_title(ax, f"{name}: {self.experiment} ({self.system})")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
        return ax


#: Average advance of a character of DejaVu Sans (matplotlib's default), in ems, with
#: a little to spare: underscores and lower case run at 0.55-0.62 em.
_EM_PER_CHAR = 0.64


def fit_title(ax, text: str, *, fontsize: float = 11.0, min_fontsize: float = 6.5):
    """Set ``text`` as the axes' title at a size that keeps it inside the axes' width.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes (its position in the figure must be final).
    text : str
        The title; when one line would need less than ``min_fontsize``, it is broken
        after its first ``": "`` into two lines.
    fontsize : float, optional
        The largest size used [pt].
    min_fontsize : float, optional
        The smallest size used [pt].

    Returns
    -------
    matplotlib.text.Text
        The title.

    Notes
    -----
    The width of a line of ``n`` characters at size ``s`` is taken as
    ``0.64 n s`` [pt] (DejaVu Sans averages 0.55-0.62 em per character), so the size is
    ``min(fontsize, w / (0.64 n))`` for an axes ``w`` points wide; two lines are also
    kept inside the margin above the axes (line height 1.25 em, 6 pt pad).
    """
    fig = ax.figure
    pos = ax.get_position()
    width_pt = pos.width * fig.get_figwidth() * 72.0
    top_pt = (1.0 - pos.y1) * fig.get_figheight() * 72.0

    def size_for(lines):
        return width_pt / (_EM_PER_CHAR * max(1, max(len(line) for line in lines)))

    lines = [text]
    size = size_for(lines)
    if size < min_fontsize and ": " in text:
        lines = text.split(": ", 1)
        lines[0] += ":"
        size = min(size_for(lines), (top_pt - 6.0) / (2 * 1.25))
    return ax.set_title("\n".join(lines), fontsize=max(min_fontsize, min(fontsize, size)))


def pick_recording(recordings, needed: tuple[str, ...], path=None) -> Recording:
    """The recording (clock) that holds the ``needed`` channels.

    Raises
    ------
    ChannelError
        No clock holds them all; the message lists what the run has.
    """
    if isinstance(recordings, Recording):
        recs = {"": recordings}
    elif isinstance(recordings, Mapping):
        recs = dict(recordings)
    else:
        raise ParameterError(
            f"recordings must be a Recording or a dict of them, got {type(recordings).__name__}",
            hint="pass vibelab.io.read(...) or vibelab.io.read_all(...)")
    for rec in recs.values():
        if all(c in rec.channels for c in needed):
            return rec
    have = sorted({c for r in recs.values() for c in r.channels})
    missing = sorted({c for c in needed if not any(c in r.channels for r in recs.values())})
    if missing:
        raise ChannelError(f"the run has no {', '.join(missing)} channel", path=path,
                           hint=f"it has {have}; map the file's channels with a rig.toml")
    raise ChannelError(f"no clock of the run holds all of {list(needed)}", path=path,
                       hint="they must be sampled on one clock (resample one explicitly)")


def channel(rec: Recording, name: str, path=None) -> np.ndarray:
    """A channel's samples as a float array, or a ChannelError naming what there is."""
    if name not in rec.channels:
        raise ChannelError(f"the run has no {name} channel", path=path,
                           hint=f"it has {list(rec.channels)}")
    return np.asarray(rec[name], dtype=np.float64)


def number_param(params: Mapping, name: str, default=None, *, required=False,
                 positive=False, path=None) -> float | None:
    """A numeric run parameter, checked."""
    v = params.get(name, default)
    if v is None:
        if required:
            raise ParameterError(f"the run needs the parameter {name}", path=path,
                                 hint=f"give it with --param {name}=VALUE or in runs.toml")
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ParameterError(f"parameter {name} must be a number, got {v!r}",
                             path=path) from None
    if not math.isfinite(x) or (positive and x <= 0):
        need = "a finite number > 0" if positive else "a finite number"
        raise ParameterError(f"parameter {name} must be {need}, got {v!r}", path=path)
    return x


def step_angle(rig) -> float:
    """One full step of the rig's motor (200 steps/rev without a motor). [rad]"""
    spr = rig.motor.steps_per_rev if rig is not None and rig.motor is not None else 200
    return 2.0 * math.pi / spr


def counts_per_rev(rig, name: str = "motor_angle") -> float | None:
    """Counts per revolution of the rig's encoder channel ``name`` (None: unknown)."""
    if rig is None:
        return None
    spec = rig.channels.get(name)
    return float(spec.counts_per_rev) if spec is not None and spec.counts_per_rev else None


def check_length(rec: Recording, min_samples: int, what: str, path=None) -> None:
    """Refuse a record shorter than ``min_samples``."""
    if rec.n_samples < min_samples:
        raise ParameterError(
            f"the run is too short for {what}: {rec.n_samples} samples, "
            f"needs at least {min_samples}", path=path,
            hint="record longer, or check the file is complete")
